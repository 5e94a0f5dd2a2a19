"""``robocage experiment worlds``: episodes across worlds, resumable, Wilson intervals."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")

from robocage.cli import main  # noqa: E402
from robocage.experiments.claims import wilson_interval  # noqa: E402

pytestmark = pytest.mark.sim


@pytest.mark.slow
def test_worlds_experiment_runs_resumes_and_reports(tmp_path, capsys):
    out = tmp_path / "worlds"
    argv = ["experiment", "worlds", "--worlds", "doorway", "--objects", "paper:b",
            "--controller", "virtual", "--periods", "0.064", "--seeds", "2", "--workers", "1",
            "--out", str(out)]
    assert main(argv) == 0
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    assert {r["spec"]["seed"] for r in rows} == {0, 1}
    report = json.loads((out / "report.json").read_text())
    (cell,) = report["cells"]
    ok = sum(r["result"]["outcome"] == "delivered" for r in rows)
    assert cell["delivered"] == ok and cell["episodes"] == 2
    assert (cell["wilson_low"], cell["wilson_high"]) == pytest.approx(wilson_interval(ok, 2))
    (task,) = report["tasks"]
    assert task["status"] == "planned" and task["eps_star_route"] == cell["eps_star_route"]
    assert task["formation_error"] == 0.02 and {r["spec"]["formation_error"] for r in rows} == {0.02}
    assert (out / "report.md").exists() and (out / "worlds.png").stat().st_size > 1000
    # a rerun runs nothing new and reports the same
    assert main(argv) == 0
    assert len((out / "results.jsonl").read_text().splitlines()) == 2
    assert json.loads((out / "report.json").read_text()) == report
    capsys.readouterr()


def test_worlds_options_belong_to_the_worlds_experiment(capsys):
    assert main(["experiment", "paper", "--worlds", "doorway"]) == 2
    assert "worlds experiment only" in capsys.readouterr().err
