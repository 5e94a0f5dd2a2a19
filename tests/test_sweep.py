"""Sweep engine: configuration, resume, error rows, worker deaths, Dask == local pool.

The faults (security, cluster loss, orphans, results files) are in test_sweep_faults.py.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robocage.errors import ConfigError, InvalidParameterError, ResultsFileError
from robocage.experiments.results import ResultsWriter
from robocage.experiments.sweep import (
    Grid,
    SweepConfig,
    canonical_key,
    expand_tasks,
    load_config,
    load_results,
    read_results,
    row_signature,
)
from robocage.experiments.sweep import run_sweep as _run_sweep

FIXTURES = Path(__file__).parent / "fixtures"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(FIXTURES))  # toy episode functions, importable by spawned workers


def run_sweep(*args, **kwargs):
    """The sweep, trusting the toy configurations' own code (tests/fixtures)."""
    kwargs.setdefault("allow_code", True)
    return _run_sweep(*args, **kwargs)


def expand(cfg, *args, **kwargs):
    return expand_tasks(cfg, *args, allow_code=True, **kwargs)


def toy_config(episode="toy_episodes:toy_episode", seeds=3, **grid) -> SweepConfig:
    data = {"name": "toy", "objects": ["paper:a", "paper:b"], "robots": ["least", "least+1"],
            "periods": [0.064, 0.256], "noises": [0.0, 0.01], "seeds": seeds,
            "episode": episode, "planner": "toy_episodes:toy_plan"}
    data.update(grid)
    return SweepConfig.from_dict(data)


def episode_rows(path) -> list[dict]:
    rows, _ = read_results(path)
    return [r for r in rows if r["type"] == "episode"]


def signatures(path) -> dict[str, str]:
    return {r["key"]: row_signature(r) for r in episode_rows(path)}


# --------------------------------------------------------------------------- configuration


def test_config_parsing_and_grid_expansion():
    cfg = toy_config()
    assert cfg.grids[0].name == "main" and cfg.grids[0].seeds == (0, 1, 2)
    tasks = expand(cfg)
    # 2 objects x 2 robot counts x 2 periods x 2 noises x 3 seeds
    assert len(tasks) == 48 == len({t.key for t in tasks})
    ks = {(t.spec_dict["object"], t.spec_dict["robots"]) for t in tasks}
    assert ks == {("paper:a", 4), ("paper:a", 5), ("paper:b", 3), ("paper:b", 4)}
    # series only for the first seed
    assert {t.spec_dict["seed"] for t in tasks if t.series} == {0}


def test_labels_resolving_to_the_same_count_share_episodes():
    cfg = toy_config(robots=["least", "paper", 4, "paper+1"], objects=["paper:a"])
    tasks = expand(cfg)
    # least = paper = 4 for the toy planner and paper:a; paper+1 = 5
    assert sorted({t.spec_dict["robots"] for t in tasks}) == [4, 5]
    assert len(tasks) == 2 * 2 * 2 * 3


def test_config_from_toml_file(tmp_path):
    cfg_file = tmp_path / "s.toml"
    cfg_file.write_text(
        'name = "t"\nresults = "out/r.jsonl"\nepisode = "toy_episodes:toy_episode"\n'
        'planner = "toy_episodes:toy_plan"\n[defaults]\nrobot_radius = 0.15\n'
        '[[grid]]\nname = "a"\nobjects = ["paper:b"]\nrobots = [3]\nperiods = [0.064]\n'
        'noises = [0.01]\nseeds = [5, 7]\n')
    cfg = load_config(cfg_file)
    assert cfg.results_path == tmp_path / "out" / "r.jsonl"
    assert cfg.grid("a").seeds == (5, 7)
    assert cfg.defaults_dict == {"robot_radius": 0.15}
    assert SweepConfig.from_json(cfg.to_json()).grids == cfg.grids


@pytest.mark.parametrize("change, message", [
    ({"robots": ["most"]}, r"robots\[0\]: must be a robot count"),
    ({"periods": [-0.1]}, "periods"),
    ({"seeds": 0}, "seeds"),
    ({"bogus": 1}, "unknown field"),
    ({"objects": []}, "objects"),
    ({"episode": "no_colon"}, "module:function"),
    ({"robots": [1]}, "robot_count must be at least 3"),
    ({"periods": []}, "periods: must be a non-empty list"),
    ({"controllers": ["pid"]}, r"controllers\[0\]: 'pid': use one of"),
    ({"controllers": []}, "controllers: must be a non-empty list"),
])
def test_config_errors(change, message):
    with pytest.raises(ConfigError, match=message):
        cfg = toy_config(**change)
        expand(cfg)


def test_missing_or_invalid_toml(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("objects = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)
    with pytest.raises(InvalidParameterError):
        run_sweep(toy_config(), tmp_path / "r.jsonl", workers=0)


def test_canonical_key_is_stable_and_distinguishes_specs():
    a = {"object": "paper:a", "robots": 4, "period": 0.064, "noise": 0.01, "seed": 0}
    assert canonical_key(a) == canonical_key(dict(reversed(list(a.items()))))
    assert canonical_key(a) != canonical_key({**a, "seed": 1})


# --------------------------------------------------------------------------- running


def test_run_then_rerun_skips_everything(tmp_path):
    cfg = toy_config(seeds=2)
    path = tmp_path / "r.jsonl"
    s1 = run_sweep(cfg, path, workers=2, progress=False)
    assert (s1.total, s1.ran, s1.ok, s1.errors, s1.skipped) == (32, 32, 32, 0, 0)
    assert s1.complete and s1.plans_computed == 4
    before = path.read_bytes()
    s2 = run_sweep(cfg, path, workers=2, progress=False)
    assert (s2.ran, s2.skipped, s2.plans_computed) == (0, 32, 0)
    rows = episode_rows(path)
    assert len(rows) == 32 == len({r["key"] for r in rows})
    assert path.read_bytes().startswith(before)
    res = load_results(path)
    assert res.counts()["episodes"] == 32 and res.config["name"] == "toy"
    # the toy episode is a deterministic function of the spec: check one row independently
    from toy_episodes import toy_episode, toy_plan

    r = res.episodes[0]
    plan = toy_plan(r["spec"]["object"], r["spec"]["robots"])
    assert r["result"]["success"] == toy_episode(r["spec"], plan)["success"]
    # growing the grid only runs the new episodes
    s3 = run_sweep(toy_config(seeds=3), path, workers=1, progress=False)
    assert (s3.ran, s3.skipped) == (16, 32)


def test_results_do_not_depend_on_worker_count(tmp_path):
    cfg = toy_config(seeds=2)
    run_sweep(cfg, tmp_path / "w1.jsonl", workers=1, progress=False)
    run_sweep(cfg, tmp_path / "w2.jsonl", workers=2, progress=False)
    assert signatures(tmp_path / "w1.jsonl") == signatures(tmp_path / "w2.jsonl")


def test_failing_episode_becomes_error_row(tmp_path):
    cfg = toy_config(episode="toy_episodes:flaky_episode", seeds=3, objects=["paper:b"])
    path = tmp_path / "r.jsonl"
    s = run_sweep(cfg, path, workers=2, progress=False)
    assert s.complete and s.ran == 24 and s.errors == 8  # seed 1 of 2 x 2 x 2 cells
    bad = [r for r in episode_rows(path) if r["status"] == "error"]
    assert {r["spec"]["seed"] for r in bad} == {1}
    assert all("boom: simulated episode failure" in r["error"] for r in bad)
    assert all(r["result"] is None for r in bad)
    # error rows are kept on resume unless asked to retry
    assert run_sweep(cfg, path, workers=1, progress=False).ran == 0
    s = run_sweep(cfg, path, workers=1, progress=False, retry_errors=True)
    assert s.ran == 8 and s.errors == 8
    counts = load_results(path).counts()
    assert {k: counts[k] for k in ("episodes", "ok", "errors", "plans", "skipped_lines",
                                   "duplicate_rows")} == {
        "episodes": 24, "ok": 16, "errors": 8, "plans": 2, "skipped_lines": 0,
        "duplicate_rows": 0}


def test_dying_worker_becomes_error_row_and_sweep_goes_on(tmp_path):
    cfg = toy_config(episode="toy_episodes:dying_episode", seeds=4, objects=["paper:b"],
                     robots=[3], periods=[0.064], noises=[0.01, 0.02])
    path = tmp_path / "r.jsonl"
    s = run_sweep(cfg, path, workers=2, progress=False)
    assert s.complete and s.ran == 8
    rows = episode_rows(path)
    assert len(rows) == 8 == len({r["key"] for r in rows})
    bad = [r for r in rows if r["status"] == "error"]
    assert {r["spec"]["seed"] for r in bad} == {2} and len(bad) == 2
    assert all("worker process died" in r["error"] for r in bad)
    # the exit code is best effort (the pool may not have collected it): when given, it is 7
    codes = [re.search(r"exit code (-?\d+)", r["error"]) for r in bad]
    assert all(m is None or m.group(1) == "7" for m in codes), [r["error"] for r in bad]


def test_failed_plan_is_a_config_error_before_any_episode_runs(tmp_path):
    # robots = [13]: the toy planner cannot cage with 13 robots. That is known without any
    # infrastructure, so the sweep stops before running anything (no error rows).
    cfg = toy_config(robots=[13, 3], objects=["paper:b"], seeds=1)
    path = tmp_path / "r.jsonl"
    with pytest.raises(ConfigError, match=r"1 grid entry cannot be planned: grid 'main', "
                                          r"robots 13: paper:b with 13 robots: ValueError"):
        run_sweep(cfg, path, workers=1, progress=False)
    assert episode_rows(path) == []
    # the plan that worked is kept and reused once the grid is fixed
    s = run_sweep(toy_config(robots=[3], objects=["paper:b"], seeds=1), path, workers=1,
                  progress=False)
    assert s.complete and s.plans_computed == 0 and s.ran == 4


def test_truncated_last_line_is_dropped_and_rerun(tmp_path):
    cfg = toy_config(seeds=1)
    path = tmp_path / "r.jsonl"
    run_sweep(cfg, path, workers=1, progress=False)
    lines = path.read_bytes().splitlines(keepends=True)
    # simulate a run killed while writing its last episode row
    last = lines[-1]
    path.write_bytes(b"".join(lines[:-1]) + last[: len(last) // 2])
    assert read_results(path)[1] == 1
    s = run_sweep(cfg, path, workers=1, progress=False)
    assert s.ran == 1 and s.skipped == 15
    rows = episode_rows(path)
    assert len(rows) == 16 == len({r["key"] for r in rows})
    assert read_results(path)[1] == 0


def test_results_file_is_locked_against_a_second_sweep(tmp_path):
    w = ResultsWriter(tmp_path / "r.jsonl")
    try:
        with pytest.raises(ResultsFileError, match="in use"):
            run_sweep(toy_config(seeds=1), tmp_path / "r.jsonl", workers=1, progress=False)
    finally:
        w.close()


# --------------------------------------------------------------------------- real processes


def _write_cli_config(tmp_path, seeds: int) -> Path:
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(
        'name = "kill"\nresults = "r.jsonl"\nepisode = "toy_episodes:slow_episode"\n'
        'planner = "toy_episodes:toy_plan"\nobjects = ["paper:a", "paper:b"]\n'
        f'robots = ["least"]\nperiods = [0.064, 0.128]\nnoises = [0.01]\nseeds = {seeds}\n')
    return cfg


def _start_cli(cfg: Path, sleep: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FIXTURES), str(ROOT / "src")]),
           "TOY_SLEEP": sleep}
    return subprocess.Popen([sys.executable, "-m", "toy_episodes", str(cfg), "--workers", "2"],
                            env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_default_sigint)


def _default_sigint() -> None:
    # A test runner started in the background (a non-interactive shell's `cmd &`) ignores
    # SIGINT, and the sweep would inherit that; Ctrl-C tests need the default disposition.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_rows(path: Path, n: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(episode_rows(path)) >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"sweep exited early: {proc.stderr.read().decode()}")
        time.sleep(0.05)
    pytest.fail("sweep wrote no rows in time")


def test_killed_sweep_resumes_without_duplicates_or_gaps(tmp_path):
    cfg = _write_cli_config(tmp_path, seeds=10)  # 40 episodes of 0.1 s
    path = tmp_path / "r.jsonl"
    proc = _start_cli(cfg, "0.1")
    try:
        _wait_rows(path, 6, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
        proc.wait(timeout=10)
    n_before = len(episode_rows(path))
    assert 6 <= n_before < 40
    s = run_sweep(load_config(cfg), workers=2, progress=False)
    rows = episode_rows(path)
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)) == 40
    assert s.ran == 40 - n_before and s.skipped == n_before
    assert {k.key for k in expand(load_config(cfg))} == set(keys)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_and_sigterm_stop_cleanly_and_keep_rows(tmp_path, sig):
    cfg = _write_cli_config(tmp_path, seeds=10)
    path = tmp_path / "r.jsonl"
    proc = _start_cli(cfg, "0.1")
    try:
        _wait_rows(path, 4, proc)
        os.kill(proc.pid, sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err and b"Traceback" not in err
    assert read_results(path)[1] == 0  # no half line: the writer finished its row
    n = len(episode_rows(path))
    assert 4 <= n < 40
    s = run_sweep(load_config(cfg), workers=2, progress=False)
    assert s.ran == 40 - n and len({r["key"] for r in episode_rows(path)}) == 40


# --------------------------------------------------------------------------- Dask


def test_dask_local_cluster_gives_the_same_rows_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    cfg = toy_config(episode="toy_episodes:flaky_episode", seeds=2, objects=["paper:b"])
    run_sweep(cfg, tmp_path / "local.jsonl", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        with distributed.Client(cluster) as client:
            s = run_sweep(cfg, tmp_path / "dask.jsonl", scheduler=client, progress=False)
            assert s.complete and s.workers == 0 and s.errors == 8
            # the address form (what --scheduler passes) attaches to the same cluster
            s2 = run_sweep(toy_config(episode="toy_episodes:flaky_episode", seeds=3,
                                      objects=["paper:b"]),
                           tmp_path / "dask.jsonl", scheduler=cluster.scheduler_address,
                           progress=False)
            assert s2.ran == 8 and s2.skipped == 16
    local = signatures(tmp_path / "local.jsonl")
    dask = signatures(tmp_path / "dask.jsonl")
    assert {k: dask[k] for k in local} == local


def test_grid_json_roundtrip():
    g = Grid.from_dict({"objects": "paper:a", "robots": "least + 1", "periods": 0.064,
                        "noises": 0.01, "seeds": [3, 3, 4]})
    assert g.robots == ("least+1",) and g.seeds == (3, 4)
    assert Grid.from_dict(g.to_json()) == g
    assert json.loads(json.dumps(g.to_json())) == g.to_json()


@pytest.mark.slow
def test_dask_worker_death_becomes_error_row(tmp_path):
    distributed = pytest.importorskip("distributed")
    import dask

    cfg = toy_config(episode="toy_episodes:dying_episode", seeds=3, objects=["paper:b"],
                     robots=[3], periods=[0.064], noises=[0.01])
    env = {"PYTHONPATH": os.pathsep.join([str(FIXTURES), os.environ.get("PYTHONPATH", "")])}
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      dashboard_address=None, env=env) as cluster:
            s = run_sweep(cfg, tmp_path / "r.jsonl", scheduler=cluster.scheduler_address,
                          progress=False)
    rows = episode_rows(tmp_path / "r.jsonl")
    assert s.complete and len(rows) == 3
    bad = [r for r in rows if r["status"] == "error"]
    assert [r["spec"]["seed"] for r in bad] == [2]
    assert "worker process died" in bad[0]["error"]


def test_progress_bar_runs(tmp_path, capsys):
    s = run_sweep(toy_config(seeds=1, objects=["paper:b"]), tmp_path / "r.jsonl", workers=1,
                  progress=True)
    assert s.complete and s.ran == 8
    err = capsys.readouterr().err
    assert "8/8" in err and "eta" in err  # rich writes the bar to stderr


def test_grid_defaults_override_the_shared_ones():
    cfg = SweepConfig.from_dict({
        "episode": "toy_episodes:toy_episode", "planner": "toy_episodes:toy_plan",
        "defaults": {"planar_mode": "band", "robot_radius": 0.15},
        "grid": [{"name": "band", "objects": ["paper:c"], "robots": ["least"],
                  "periods": [0.064], "noises": [0.01], "seeds": 1},
                 {"name": "proj", "objects": ["paper:c"], "robots": ["least"],
                  "periods": [0.064], "noises": [0.01], "seeds": 1,
                  "defaults": {"planar_mode": "projection"}}]})
    tasks = expand(cfg)
    assert sorted(t.spec_dict["planar_mode"] for t in tasks) == ["band", "projection"]
    assert len({t.plan_key for t in tasks}) == 2  # planned once per planar mode
    assert all(t.spec_dict["robot_radius"] == 0.15 for t in tasks)
    assert SweepConfig.from_json(cfg.to_json()).grids == cfg.grids
    with pytest.raises(ConfigError, match="cannot set grid field"):
        Grid.from_dict({"objects": ["a"], "periods": [1], "noises": [0], "seeds": 1,
                        "defaults": {"seed": 3}})
