"""The paper experiment: packaged configuration, reduced mode, an end-to-end run on MuJoCo."""

from __future__ import annotations

import json

import pytest

from robocage.config import PAPER
from robocage.errors import ConfigError, InvalidParameterError
from robocage.experiments.paper import REDUCED_HEATMAP, _with_controllers, paper_config
from robocage.experiments.sweep import load_config, load_results, read_results, row_signature, run_sweep


def test_packaged_config_is_the_papers_experiment():
    cfg = paper_config()
    main = cfg.grid("main")
    assert main.objects == ("paper:a", "paper:b", "paper:c", "paper:d")
    assert {"least", "least+1"} <= set(main.robots)
    assert main.periods == PAPER.periods == (0.064, 0.128, 0.256)
    assert main.noises == (PAPER.control_noise,)
    assert main.seeds == tuple(range(10))
    heat = cfg.grid("heatmap")
    assert heat.robots == ("least", "least+1") and len(heat.objects) == 1
    assert len(heat.periods) >= 4 and len(heat.noises) >= 4
    d = cfg.defaults_dict
    assert d["robot_radius"] == PAPER.robot_radius and d["robot_height"] == PAPER.robot_height
    assert cfg.episode == "robocage.experiments.sweep:simulate"


def test_reduced_and_overrides():
    cfg = paper_config(reduced=True)
    assert cfg.grid("main").seeds == (0, 1)
    heat = cfg.grid("heatmap")
    assert (heat.periods, heat.noises, heat.seeds) == (REDUCED_HEATMAP["periods"],
                                                       REDUCED_HEATMAP["noises"], (0,))
    cfg = paper_config(seeds=3, periods=[0.05, 0.1], planar_mode="projection")
    assert cfg.grid("main").seeds == (0, 1, 2) and cfg.grid("main").periods == (0.05, 0.1)
    assert cfg.defaults_dict["planar_mode"] == "projection"
    with pytest.raises(InvalidParameterError):
        paper_config(seeds=0)
    with pytest.raises(InvalidParameterError):
        paper_config(planar_mode="sideways")
    with pytest.raises(InvalidParameterError):
        paper_config(periods=[-1.0])
    with pytest.raises(ConfigError, match="not found"):
        paper_config(config="/nonexistent/paper.toml")
    with pytest.raises(InvalidParameterError, match="controllers"):
        paper_config(controllers=["telepathy"])
    with pytest.raises(InvalidParameterError, match="controllers"):
        paper_config(controllers=[])
    with pytest.raises(InvalidParameterError, match="periods"):
        paper_config(periods=[])


def test_every_cell_runs_under_both_controllers():
    from robocage.experiments.breaking import has_controller_axis

    base = paper_config(controllers=["virtual"])
    assert [g.name for g in base.grids] == ["main", "ball-projection", "heatmap"]
    cfg = _with_controllers(base, ("virtual", "leader"))
    if has_controller_axis():  # the sweep engine's controllers axis
        assert [g.name for g in cfg.grids] == ["main", "ball-projection", "heatmap"]
        assert cfg.grid("main").controllers == ("virtual", "leader")
        assert cfg.grid("heatmap").controllers == ("virtual",)
        return
    names = [g.name for g in cfg.grids]
    assert names == ["main", "main@leader", "ball-projection", "ball-projection@leader",
                     "heatmap"]
    lead = cfg.grid("main@leader")
    assert dict(lead.defaults)["controller"] == "leader"
    assert (lead.objects, lead.robots, lead.periods, lead.seeds) == (
        cfg.grid("main").objects, cfg.grid("main").robots, cfg.grid("main").periods,
        cfg.grid("main").seeds)
    assert "controller" not in dict(cfg.grid("main").defaults)  # virtual keys unchanged
    assert cfg.episode == "robocage.experiments.controlled:simulate_controlled"


TINY = """
name = "tiny"
[defaults]
robot_radius = 0.15
max_time = 60.0
[[grid]]
name = "main"
objects = ["paper:b"]
robots = ["least"]
periods = [0.064]
noises = [0.01]
seeds = 2
series_seeds = 1
[[grid]]
name = "heatmap"
objects = ["paper:b"]
robots = ["least"]
periods = [0.064, 0.256]
noises = [0.0]
seeds = 1
series_seeds = 0
"""


@pytest.mark.slow
@pytest.mark.sim
def test_end_to_end_on_mujoco_cli_resume_and_worker_independence(tmp_path, capsys):
    pytest.importorskip("mujoco")
    from robocage.cli import main
    from robocage.sim import EpisodeSpec

    cfg_file = tmp_path / "tiny.toml"
    cfg_file.write_text(TINY)
    out = tmp_path / "out"
    code = main(["experiment", "paper", "--config", str(cfg_file), "--out", str(out),
                 "--workers", "2", "--seeds", "2", "--periods", "0.064", "--no-progress",
                 "--controller", "virtual"])  # both modes: test_every_cell_runs_under_both
    assert code == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "report.html" in printed and "prism-all-periods" in printed
    rs = load_results(out / "results.jsonl")
    assert rs.counts()["episodes"] == 4 and rs.counts()["errors"] == 0
    for row in rs.episodes:
        assert row["key"] == EpisodeSpec.from_json(row["spec"]).key()
        res = row["result"]
        assert res["outcome"] in ("delivered", "escaped", "jammed", "timeout", "unstable")
        assert res["success"] == (res["outcome"] == "delivered")
        eps = res.get("eps_star", res.get("tolerance"))
        assert eps is not None and eps > 0
    # seed 0 of the main grid keeps its time series for the distance figures
    series = [r for r in rs.episodes if "series" in r["result"]]
    assert [r["spec"]["seed"] for r in series] == [0]
    page = (out / "report.html").read_text()
    assert "src='figures/" in page and (out / "report.css").exists()
    assert "Not tested by these results" in page and "ball-4-256" in page  # named, not tabulated
    analysis = json.loads((out / "analysis.json").read_text())
    assert analysis["controllers"] == ["virtual"]
    verdicts = {v["claim"]["id"]: v["verdict"] for v in analysis["verdicts"]}
    assert verdicts["ball-4-256"] == "untested"  # no ball in this tiny sweep
    # only 64 ms was run, with 2 seeds: never confirmed
    assert verdicts["prism-all-periods"] in ("not enough data", "consistent")
    # rerun: nothing repeated
    cfg = load_config(cfg_file)
    s = run_sweep(cfg, out / "results.jsonl", workers=1, progress=False)
    assert s.ran == 0 and s.skipped == 4 and s.plans_computed == 0
    # the same episodes on one worker give the same rows (keyed, timing fields aside)
    s1 = run_sweep(cfg, tmp_path / "w1.jsonl", workers=1, progress=False)
    assert s1.ran == 4
    a = {r["key"]: row_signature(r) for r in read_results(out / "results.jsonl")[0]
         if r["type"] == "episode"}
    b = {r["key"]: row_signature(r) for r in read_results(tmp_path / "w1.jsonl")[0]
         if r["type"] == "episode"}
    assert a == b
    # and on a Dask cluster, through the CLI's --scheduler
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        code = main(["sweep", str(cfg_file), "--results", str(tmp_path / "dask.jsonl"),
                     "--scheduler", cluster.scheduler_address, "--no-progress", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ran"] == 4 and summary["complete"] and summary["workers"] == 0
    c = {r["key"]: row_signature(r) for r in read_results(tmp_path / "dask.jsonl")[0]
         if r["type"] == "episode"}
    assert c == a
