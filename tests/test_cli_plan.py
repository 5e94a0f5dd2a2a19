"""``robocage plan`` command line."""

from __future__ import annotations

import json

import pytest

from robocage.cli import main


def test_plan_json_fields(capsys):
    rc = main(["plan", "--shape", "paper:b", "--samples", "120", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("robot_count", "contact_points", "robot_positions", "normals", "e_t", "tau_max",
                "tau", "scatter", "verdict", "eps_star", "eps_star_capped", "tried",
                "plan_seconds", "planar_mode", "schema_version", "centroid"):
        assert key in data, key
    assert data["robot_count"] == 3 and data["verdict"] == "caged"
    assert len(data["robot_positions"]) == 3 and data["eps_star"] >= 0.01
    t = data["tried"][0]
    assert {"robot_count", "tau_max", "verdict", "eps_star", "paper_rule", "accepted",
            "reason"} <= set(t)


def test_plan_human_table_and_plot(tmp_path, capsys):
    out = tmp_path / "plan.png"
    rc = main(["plan", "--shape", "circle:0.5", "--samples", "90", "--robots", "3",
               "--plot", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "tau_max" in text and "chosen: k = 3" in text
    assert "planar mode" in text and "units m" in text
    assert out.exists() and out.stat().st_size > 10_000


@pytest.mark.parametrize("argv,msg", [
    (["--alpha", "1.5"], "alpha"),
    (["--robots", "2"], "robots"),
    (["--robot-radius", "-1"], "--robot-radius: must be in (0, 10] m"),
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

    import sys

    # patch the search wherever the planner (a module or a package) looks it up
    for name, mod in list(sys.modules.items()):
        if name.startswith("robocage.planner") and hasattr(mod, "fast_search"):
            monkeypatch.setattr(mod, "fast_search", over_budget)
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
    assert data["robot_count"] == 4 and data["tried"][0]["samples"] == 160
    assert data["params"]["monotone_normals"] is False


@pytest.mark.parametrize("name, needle", [
    ("out.xyz", "unsupported extension"),
    ("/proc/x.png", "/proc is a special file system"),
    ("adir", "is a directory"),
])
def test_plan_bad_plot_path_fails_before_work(tmp_path, capsys, monkeypatch, name, needle):
    import robocage.planner as planner_mod

    def never(*args, **kwargs):
        raise AssertionError("planned before validating the output")

    monkeypatch.setattr(planner_mod, "plan", never)
    (tmp_path / "adir.png").mkdir()
    target = tmp_path / (name + ".png" if name == "adir" else name)
    rc = main(["plan", "--shape", "paper:b", "--plot", str(target)])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "missing").exists()


def test_plan_json_out_falls_back_when_write_fails(tmp_path, capsys, monkeypatch):
    from pathlib import Path

    out = tmp_path / "plan.json"
    real = Path.write_text

    def fail_once(self, *args, **kwargs):
        if self == out:
            raise PermissionError(13, "Permission denied")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", fail_once)
    rc = main(["plan", "--shape", "paper:b", "--samples", "120", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0 and not out.exists()
    fallback = cap.err.split("wrote it to ")[1].split(" instead")[0]
    data = json.loads(Path(fallback).read_text())
    assert data["robot_count"] == 3 and f"json: {fallback}" in cap.out
    Path(fallback).unlink()


def test_eps_star_cap_is_reported_as_the_cap(capsys):
    # paper:b: with the feasible-formation planner its eps* reaches the robot radius 0.15 m,
    # the cap of the sufficient test; whatever the planner gives, JSON and text agree
    rc = main(["plan", "--shape", "paper:b", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0
    res = data["params"]["resolution"]
    assert data["eps_star_capped"] is (data["eps_star"] >= data["robot_radius"] - res)
    assert main(["plan", "--shape", "paper:b"]) == 0
    text = capsys.readouterr().out
    assert ("(cap of the test)" in text) is data["eps_star_capped"]


def test_plan_document_keeps_the_plans_cap_flag():
    # the cap flag is the producer's own (Plan.to_json); the document adds only
    # planar_mode and schema_version
    from types import SimpleNamespace

    from robocage._json import SCHEMA_VERSION
    from robocage.cli.outputs import plan_document
    from robocage.shapes import rectangle

    def fake(eps, capped):
        shape = rectangle(1, 1)
        return SimpleNamespace(shape=shape, to_json=lambda: {
            "robot_count": 3, "eps_star": eps, "eps_star_capped": capped,
            "robot_radius": 0.15, "params": {"resolution": 1e-3}, "shape": shape.to_json()})

    for eps, capped in ((0.15, True), (0.148, False), (None, False)):
        doc = plan_document(fake(eps, capped))
        assert doc["eps_star_capped"] is capped and doc["eps_star"] == eps
        assert doc["schema_version"] == SCHEMA_VERSION and "planar_mode" in doc
