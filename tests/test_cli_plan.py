"""``robocage plan`` command line."""

from __future__ import annotations

import json

import pytest

from robocage.cli import main


def test_plan_json_fields(capsys):
    rc = main(["plan", "--shape", "paper:b", "--samples", "120", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("robots", "contacts", "positions", "normals", "e_t", "tau_max", "tau",
                "scatter", "verdict", "tolerance", "tried", "seconds"):
        assert key in data, key
    assert data["robots"] == 3 and data["verdict"] == "caged"
    assert len(data["positions"]) == 3 and data["tolerance"] >= 0.01
    t = data["tried"][0]
    assert {"k", "tau_max", "verdict", "tolerance", "paper_rule", "accepted",
            "reason"} <= set(t)


def test_plan_human_table_and_plot(tmp_path, capsys):
    out = tmp_path / "plan.png"
    rc = main(["plan", "--shape", "circle:0.5", "--samples", "90", "--robots", "3",
               "--plot", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "tau_max" in text and "chosen: k = 3" in text
    assert out.exists() and out.stat().st_size > 10_000


@pytest.mark.parametrize("argv,msg", [
    (["--alpha", "1.5"], "alpha"),
    (["--robots", "2"], "robots"),
    (["--robot-radius", "-1"], "robot radius"),
    (["--require", "2.0", "--max-robots", "3"], "best found"),
])
def test_plan_errors_are_one_line(argv, msg, capsys):
    rc = main(["plan", "--shape", "paper:b", "--samples", "60", *argv])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robocage: error:") and msg in err and "\n" not in err


def test_plan_bad_shape(capsys):
    assert main(["plan", "--shape", "blob:1"]) == 2
    assert "unknown shape" in capsys.readouterr().err


def test_plan_fixed_robots_search_failure_is_one_line(capsys, monkeypatch):
    # issue 3: `--robots 4` on a 2 m L crashed with an internal TypeError when the
    # search of that k did not finish (tau_max None in the message)
    import robocage.planner as planner_mod

    def over_budget(tables, k, *args, **kwargs):
        raise planner_mod.SearchBudgetError(f"test budget: {tables.n} samples")

    monkeypatch.setattr(planner_mod, "fast_search", over_budget)
    rc = main(["plan", "--shape", "polygon:0,0;2,0;2,1;1,1;1,2;0,2", "--robots", "4",
               "--samples", "200"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robocage: error:") and "\n" not in err
    assert "internal error" not in err and "k=4 not searched" in err


def test_plan_fixed_robots_nonconvex(capsys):
    rc = main(["plan", "--shape", "polygon:0,0;1,0;1,0.5;0.5,0.5;0.5,1;0,1", "--robots",
               "4", "--samples", "160", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robots"] == 4 and data["tried"][0]["samples"] == 160
    assert data["params"]["monotone_normals"] is False
