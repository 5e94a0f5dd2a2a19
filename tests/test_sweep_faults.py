"""Sweep faults: configuration code, grid validation, results files, versions, clusters, orphans.

Every test here reproduces a hole found by trying the sweep as a hostile user would.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from robocage import versions as versions_mod
from robocage.errors import ClusterError, ConfigError, LimitExceededError, ResultsFileError
from robocage.experiments.config import MAX_EPISODES, SweepConfig, load_config
from robocage.experiments.results import load_results, read_results
from robocage.experiments.runner import run_sweep
from robocage.experiments.tasks import expand_tasks

FIXTURES = Path(__file__).parent / "fixtures"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(FIXTURES))  # toy episode functions, importable by spawned workers
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FIXTURES), str(ROOT / "src")])}


def toy(seeds=2, **grid) -> SweepConfig:
    data = {"name": "toy", "objects": ["paper:b"], "robots": [3], "periods": [0.064, 0.256],
            "noises": [0.01], "seeds": seeds, "episode": "toy_episodes:toy_episode",
            "planner": "toy_episodes:toy_plan"}
    data.update(grid)
    return SweepConfig.from_dict(data)


def episodes(path) -> list[dict]:
    return [r for r in read_results(path)[0] if r["type"] == "episode"]


# --------------------------------------------------------------------------- code in configs


EXEC_TOML = """name = "evil"
results = "r.jsonl"
planner = "builtins:exec"
episode = "builtins:exec"
objects = ["open('PWNED','w').write('x')"]
robots = ["least"]
periods = [0.064]
noises = [0.0]
seeds = 1
"""


def test_a_config_cannot_run_code(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "evil.toml").write_text(EXEC_TOML)
    cfg = load_config(tmp_path / "evil.toml")
    with pytest.raises(ConfigError, match=r"'builtins:exec' is neither a built-in name"):
        run_sweep(cfg, progress=False)
    with pytest.raises(ConfigError, match="allow_code"):
        expand_tasks(cfg)
    # the command line refuses it too, with one line and exit 2
    res = subprocess.run([sys.executable, "-m", "robocage", "sweep", "evil.toml"], cwd=tmp_path,
                         env=ENV, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and "neither a built-in name" in res.stderr
    assert not (tmp_path / "PWNED").exists()
    assert episodes(tmp_path / "r.jsonl") == []


def test_builtin_names_and_old_module_paths_are_allowed():
    for episode in ("simulate", "robocage.experiments.sweep:simulate",
                    "robocage.experiments.tasks:simulate"):
        cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
                                     "noises": [0.01], "seeds": 1, "episode": episode,
                                     "planner": ""})
        (task,) = expand_tasks(cfg)
        assert "controller" not in task.spec_dict  # virtual, the default


def test_registered_entry_points_are_allowed(tmp_path, monkeypatch):
    dist = tmp_path / "toyplugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: toyplugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[robocage.episodes]\ntoy = toy_episodes:toy_episode\ntoyplan = toy_episodes:toy_plan\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = toy(seeds=1, episode="toy", planner="toyplan")
    s = run_sweep(cfg, tmp_path / "r.jsonl", workers=1, progress=False)  # no allow_code
    assert s.complete and s.ok == 2
    # by value too; anything else still needs allow_code
    assert len(expand_tasks(toy(seeds=1, episode="toy_episodes:toy_episode",
                                planner="toy_episodes:toy_plan"))) == 2
    with pytest.raises(ConfigError, match="neither a built-in"):
        expand_tasks(toy(seeds=1, episode="toy_episodes:slow_episode", planner="toyplan"))


# --------------------------------------------------------------------------- grid validation


@pytest.mark.parametrize("obj", ["paper:z", "blob"])
def test_unknown_shapes_stop_the_sweep_before_anything_runs(tmp_path, obj):
    cfg = SweepConfig.from_dict({"objects": ["paper:b", obj], "robots": [3], "periods": [0.064],
                                 "noises": [0.01], "seeds": 1})
    with pytest.raises(ConfigError, match=rf"grid 'main': object '{obj}'"):
        run_sweep(cfg, tmp_path / "r.jsonl", progress=False)
    assert read_results(tmp_path / "r.jsonl")[0] == []


def test_huge_grids_are_a_limit_error_not_a_memory_error():
    t0 = time.perf_counter()
    with pytest.raises(LimitExceededError, match=rf"limit of {MAX_EPISODES} .*MAX_EPISODES"):
        toy(seeds=100_000_000)
    with pytest.raises(LimitExceededError, match="MAX_EPISODES"):
        toy(seeds=MAX_EPISODES // 2, periods=[0.1, 0.2, 0.3])
    with pytest.raises(LimitExceededError, match="MAX_EPISODES"):
        toy(seeds=1).replace_grid("main", seeds=100_000_000)
    assert time.perf_counter() - t0 < 5.0  # no list of 10^8 seeds is ever built


@pytest.mark.parametrize("change, words", [
    ({"periods": [11.0]}, r"grid 'main' periods\[0\]: period 11 s is above the limit of 10 s "
                          r"\(the limit of --period\)"),
    ({"defaults": {"max_time": 1e9}}, r"\[defaults\] max_time: max_time 1000000000 s is above "
                                      r"the limit of 3600 s"),
    ({"robots": [1000]}, r"robot_count 1000 is above the limit of 64 \(the limit of --robots\)"),
    ({"robots": [2]}, r"robot_count must be at least 3, got 2"),
    ({"grid": [{"name": "h", "objects": ["paper:b"], "periods": [0.064], "noises": [2.0],
                "seeds": 1}]}, r"grid 'h' noises\[0\]: noise 2 m is above the limit of 1 m"),
    ({"defaults": {"robot_radius": "0.15"}}, r"\[defaults\] robot_radius: robot_radius must be "
                                             r"a number, got '0.15'"),
])
def test_config_values_obey_the_limits_of_their_cli_flags(change, words):
    with pytest.raises(ConfigError, match=words):
        toy(seeds=1, **change)


def test_grids_are_counted_before_they_are_built_and_nesting_is_bounded(tmp_path):
    t0 = time.perf_counter()
    with pytest.raises(LimitExceededError, match=r"grid 'main' has 500000 episodes \(1 object x "
                                                 r"1 robot count x 1 controller x 1000 periods "
                                                 r"x 500 noises x 1 seed\)"):
        toy(seeds=1, periods=[0.01 + i * 1e-4 for i in range(1000)],
            noises=[i * 1e-4 for i in range(500)])
    assert time.perf_counter() - t0 < 2.0
    nested = "[" * 5000 + "0.1" + "]" * 5000
    (tmp_path / "n.toml").write_text(f'objects = ["paper:b"]\nnoises = [0.0]\nseeds = 1\n'
                                     f"periods = {nested}\n")
    with pytest.raises(ConfigError, match="nest more than 32 deep"):
        load_config(tmp_path / "n.toml")
    deep: list = [0.1]
    for _ in range(5000):
        deep = [deep]
    with pytest.raises(ConfigError, match="nest more than 32 deep"):
        toy(periods=deep)


def test_labels_that_resolve_beyond_the_robot_limit_are_config_errors():
    with pytest.raises(ConfigError, match=r"robots 'least\+62': paper:b with 65 robots: "
                                          r"robot_count 65 is above the limit of 64"):
        expand_tasks(toy(seeds=1, robots=["least+62"]), allow_code=True)


def test_empty_lists_are_errors():
    for field in ("periods", "noises", "objects", "robots", "controllers"):
        with pytest.raises(ConfigError, match=field):
            toy(**{field: []})


# --------------------------------------------------------------------------- controllers


def test_controller_axis_doubles_the_episodes_and_rows_record_it(tmp_path):
    one = expand_tasks(toy(seeds=2), allow_code=True)
    both = expand_tasks(toy(seeds=2, controllers=["virtual", "leader"]), allow_code=True)
    assert len(both) == 2 * len(one) == len({t.key for t in both})
    virtual = {t.key for t in both if t.spec_dict.get("controller", "virtual") == "virtual"}
    assert virtual == {t.key for t in one}  # the virtual keys are those of older files
    path = tmp_path / "r.jsonl"
    run_sweep(toy(seeds=2, controllers=["virtual", "leader"]), path, workers=1,
              progress=False, allow_code=True)
    rows = load_results(path).episodes
    assert sorted(r["controller"] for r in rows) == ["leader"] * 4 + ["virtual"] * 4
    assert all(r["spec"].get("controller", "virtual") == r["controller"] for r in rows)
    assert all(r["result"]["controller"] == r["controller"] for r in rows)  # the episode saw it


def test_leader_mode_of_the_simulation_is_checked_before_running():
    from dataclasses import fields

    from robocage.sim.control import ControlConfig

    cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
                                 "noises": [0.01], "seeds": 1, "planner": "",
                                 "controllers": ["virtual", "leader"]})
    if "mode" in {f.name for f in fields(ControlConfig)}:
        tasks = expand_tasks(cfg)
        assert len({t.key for t in tasks}) == 2
        assert sorted(t.key.endswith("-leader") for t in tasks) == [False, True]
        leader = next(t for t in tasks if t.key.endswith("-leader"))
        assert leader.spec_dict["controller"] == "leader"
    else:  # the simulation has no leader mode yet: a config error, nothing runs
        with pytest.raises(ConfigError, match="controller 'leader' is not available"):
            expand_tasks(cfg)


def test_old_rows_load_as_virtual_with_the_new_names(tmp_path):
    old = {"type": "episode", "key": "k1", "status": "ok", "label": "least", "plan_key": "p",
           "spec": {"object": "paper:b", "robots": 3, "period": 0.064, "noise": 0.01,
                    "seed": 0}, "result": {"outcome": "delivered"}, "error": None}
    plan = {"type": "plan", "key": "p", "status": "ok", "object": "paper:b", "k": 3,
            "request": "least", "plan": {}, "error": None}
    path = tmp_path / "old.jsonl"
    path.write_text(json.dumps(old) + "\n" + json.dumps(plan) + "\n")
    rs = load_results(path)
    (row,) = rs.episodes
    assert row["controller"] == "virtual" and row["shape_spec"] == "paper:b"
    assert row["robot_count"] == 3 and row["versions"] is None
    (p,) = rs.plans
    assert p["robot_count"] == 3 and "k" not in dict(p)
    with pytest.warns(DeprecationWarning, match="robot_count"):
        assert p["k"] == 3  # older readers keep working until they move to the new name
    assert rs.versions == [None]
    assert '"k"' not in json.dumps(rs.to_json()["plans"][0])


# --------------------------------------------------------------------------- results files


def test_unusable_results_paths_fail_before_any_episode(tmp_path):
    cfg = toy(seeds=1)
    for bad, message in [("/dev/full", "not a regular file"), (tmp_path, "is a directory")]:
        t0 = time.perf_counter()
        with pytest.raises(ResultsFileError, match=message):
            run_sweep(cfg, bad, progress=False, allow_code=True)
        assert time.perf_counter() - t0 < 10


def test_a_sweep_never_appends_to_a_file_that_is_not_a_results_file(tmp_path):
    other = tmp_path / "notes.txt"
    other.write_text("echo hello\nmore text\n")
    with pytest.raises(ResultsFileError, match="is not a robocage results file"):
        run_sweep(toy(seeds=1), other, progress=False, allow_code=True)
    assert other.read_text() == "echo hello\nmore text\n"
    cut = tmp_path / "cut.jsonl"
    cut.write_text('{"type": "epi')  # a run killed while writing its very first row
    s = run_sweep(toy(seeds=1), cut, workers=1, progress=False, allow_code=True)
    assert s.complete and s.ran == 2


READONLY_SCRIPT = """
import sys
from robocage.errors import ResultsFileError
from robocage.experiments.results import ResultsWriter
for path in sys.argv[1:]:
    try:
        ResultsWriter(path)
    except ResultsFileError as exc:
        print("refused", exc)
    else:
        print("accepted", path)
"""


def test_read_only_file_and_folder_are_refused():
    # root may write anywhere, so the check runs as an unprivileged user when we are root
    d = Path(tempfile.mkdtemp(prefix="robocage-ro-"))
    try:
        d.chmod(0o755)
        ro_file = d / "ro.jsonl"
        ro_file.write_text("")
        ro_file.chmod(0o444)
        ro_dir = d / "ro_dir"
        ro_dir.mkdir(mode=0o555)
        ro_dir.chmod(0o555)
        kw = {"user": 65534} if os.geteuid() == 0 else {}
        try:
            res = subprocess.run([sys.executable, "-c", READONLY_SCRIPT, str(ro_file),
                                  str(ro_dir / "new.jsonl")], env=ENV, capture_output=True,
                                 text=True, timeout=120, **kw)
        except PermissionError:
            pytest.skip("root, and this Python cannot be run by an unprivileged user")
        lines = res.stdout.splitlines()
        assert len(lines) == 2, res.stderr
        assert lines[0].startswith("refused") and "not writable" in lines[0]
        assert lines[1].startswith("refused") and "not writable" in lines[1]
    finally:
        for p in sorted(d.rglob("*"), reverse=True):
            p.chmod(0o755)
        subprocess.run(["rm", "-rf", str(d)], check=False)


FSIZE_SCRIPT = """
import resource, signal, sys
sys.path.insert(0, sys.argv[2])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
from robocage.errors import ResultsFileError
from robocage.experiments.config import SweepConfig
from robocage.experiments.runner import run_sweep
cfg = SweepConfig.from_dict({"objects": ["paper:a", "paper:b"], "robots": ["least"],
                             "periods": [0.064, 0.128, 0.256], "noises": [0.0, 0.01],
                             "seeds": 20, "episode": "toy_episodes:toy_episode",
                             "planner": "toy_episodes:toy_plan"})
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
try:
    run_sweep(cfg, sys.argv[1], workers=1, progress=False, allow_code=True)
except ResultsFileError as exc:
    print("stopped:", exc)
"""


def test_disk_full_mid_run_stops_cleanly_with_rows_intact(tmp_path):
    path = tmp_path / "r.jsonl"
    res = subprocess.run([sys.executable, "-c", FSIZE_SCRIPT, str(path), str(FIXTURES)],
                         env=ENV, capture_output=True, text=True, timeout=300)
    assert res.stdout.startswith("stopped: cannot write results file"), res.stdout + res.stderr
    assert "rerun to resume" in res.stdout and "Traceback" not in res.stderr
    data = path.read_bytes()
    assert data.endswith(b"\n") and len(data) <= 20000
    rows, skipped = read_results(path)
    n = len([r for r in rows if r["type"] == "episode"])
    assert skipped == 0 and 0 < n < 240
    # with room again, the rerun finishes exactly the rest
    s = run_sweep(SweepConfig.from_dict({
        "objects": ["paper:a", "paper:b"], "robots": ["least"], "periods": [0.064, 0.128, 0.256],
        "noises": [0.0, 0.01], "seeds": 20, "episode": "toy_episodes:toy_episode",
        "planner": "toy_episodes:toy_plan"}), path, workers=1, progress=False, allow_code=True)
    assert s.skipped == n and s.ran == 240 - n


def test_a_forged_row_never_replaces_the_real_one(tmp_path):
    path = tmp_path / "r.jsonl"
    run_sweep(toy(seeds=2), path, workers=1, progress=False, allow_code=True)
    real = load_results(path).episodes[0]
    forged = {**real, "result": {**real["result"], "outcome": "escaped", "success": False}}
    with open(path, "a") as fh:
        fh.write(json.dumps(forged) + "\n")
        fh.write("{not json\n")
        fh.write(json.dumps([1, 2]) + "\n")
    with pytest.warns(UserWarning, match="1 row.*first row wins"):
        rs = load_results(path)
    assert rs.duplicate_rows == 1 and rs.skipped_lines == 2
    assert rs.episodes[0]["result"] == real["result"]
    s = run_sweep(toy(seeds=2), path, workers=1, progress=False, allow_code=True)
    assert s.ran == 0 and s.duplicate_rows == 1 and s.skipped_lines == 2


def test_rows_carry_versions_and_other_versions_are_refused(tmp_path, monkeypatch):
    path = tmp_path / "r.jsonl"
    run_sweep(toy(seeds=1), path, workers=1, progress=False, allow_code=True)
    rs = load_results(path)
    assert rs.versions == [versions_mod.versions()]
    assert all(r["versions"]["planner"] == versions_mod.PLANNER_VERSION
               for r in (*rs.episodes, *rs.plans))
    monkeypatch.setattr(versions_mod, "PLANNER_VERSION", "999")
    with pytest.raises(ResultsFileError, match="other versions.*--allow-mixed"):
        run_sweep(toy(seeds=2), path, workers=1, progress=False, allow_code=True)
    s = run_sweep(toy(seeds=2), path, workers=1, progress=False, allow_code=True,
                  allow_mixed=True)
    assert s.plans_computed == 1 and s.ran == 2 and s.skipped == 2  # plans follow the version
    assert len(load_results(path).versions) == 2


# --------------------------------------------------------------------------- Dask


def test_bad_scheduler_addresses_are_clear_cluster_errors(tmp_path):
    pytest.importorskip("distributed")
    cfg = toy(seeds=1)
    with pytest.raises(ClusterError, match="not an address like tcp://HOST:PORT"):
        run_sweep(cfg, tmp_path / "r.jsonl", scheduler="notaurl", progress=False,
                  allow_code=True)
    t0 = time.perf_counter()
    with pytest.raises(ClusterError, match=r"port 99999 is not a TCP port \(1\.\.65535\)"):
        run_sweep(cfg, tmp_path / "r.jsonl", scheduler="tcp://127.0.0.1:99999", progress=False,
                  allow_code=True, timeout=30)
    assert time.perf_counter() - t0 < 1.0  # at once, not after the timeout
    t0 = time.perf_counter()
    with pytest.raises(ClusterError, match="no Dask scheduler answered"):
        run_sweep(cfg, tmp_path / "r.jsonl", scheduler="tcp://127.0.0.1:1", progress=False,
                  allow_code=True, timeout=1.5)
    assert time.perf_counter() - t0 < 15
    assert episodes(tmp_path / "r.jsonl") == []


def _http_server():
    import http.server

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv


def test_http_server_as_scheduler_times_out_and_obeys_sigterm(tmp_path):
    pytest.importorskip("distributed")
    srv = _http_server()
    try:
        addr = f"tcp://127.0.0.1:{srv.server_address[1]}"
        t0 = time.perf_counter()
        with pytest.raises(ClusterError, match="no Dask scheduler answered"):
            run_sweep(toy(seeds=1), tmp_path / "a.jsonl", scheduler=addr, progress=False,
                      allow_code=True, timeout=1.5)
        assert time.perf_counter() - t0 < 15
        cfg = tmp_path / "s.toml"
        cfg.write_text('results = "b.jsonl"\nepisode = "toy_episodes:toy_episode"\n'
                       'planner = "toy_episodes:toy_plan"\nobjects = ["paper:b"]\n'
                       'robots = [3]\nperiods = [0.064]\nnoises = [0.01]\nseeds = 1\n')
        proc = subprocess.Popen([sys.executable, "-m", "toy_episodes", str(cfg), "--scheduler",
                                 addr, "--timeout", "120"], env=ENV, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
        time.sleep(4.0)  # imports, then the handshake that never ends
        assert proc.poll() is None
        t1 = time.perf_counter()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
        assert time.perf_counter() - t1 < 10
        assert proc.returncode == 130, err.decode()
    finally:
        srv.shutdown()


def test_scheduler_without_workers_says_so_and_times_out(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        with pytest.raises(ClusterError, match="no Dask worker joined the scheduler within 2 s"):
            run_sweep(toy(seeds=1), tmp_path / "r.jsonl", scheduler=cluster.scheduler_address,
                      progress=False, allow_code=True, timeout=2)
        assert time.perf_counter() - t0 < 20
    assert "waiting for workers" in capsys.readouterr().err
    assert episodes(tmp_path / "r.jsonl") == []


def test_lost_scheduler_writes_no_rows_for_unrun_episodes(tmp_path, monkeypatch, capfd):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setenv("TOY_SLEEP", "0.2")
    cfg = toy(seeds=10, episode="toy_episodes:slow_episode")  # 20 episodes
    path = tmp_path / "r.jsonl"
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       protocol="tcp", dashboard_address=None)
    seen = []

    def on_row(row):
        seen.append(row)
        if len(seen) == 3:  # the scheduler goes away mid-sweep
            cluster.loop.add_callback(cluster.scheduler.close)

    try:
        t0 = time.perf_counter()
        with pytest.raises(ClusterError, match="cluster lost: .* not run and not recorded"):
            run_sweep(cfg, path, scheduler=cluster.scheduler_address, progress=False,
                      allow_code=True, on_row=on_row, timeout=5)
        assert time.perf_counter() - t0 < 30
        err = capfd.readouterr().err  # Dask's log (36 lines of tracebacks) stays off stderr
        assert "distributed" not in err and "Traceback" not in err, err
    finally:
        with contextlib.suppress(Exception):
            cluster.close(timeout=2)  # its scheduler is gone: do not wait for it
    rows = episodes(path)
    assert 3 <= len(rows) < 20
    assert all(r["status"] == "ok" for r in rows)  # no error row for the unrun episodes
    s = run_sweep(cfg, path, workers=2, progress=False, allow_code=True)
    assert s.skipped == len(rows) and s.ran == 20 - len(rows) and s.errors == 0
    assert len({r["key"] for r in episodes(path)}) == 20 == len(episodes(path))


def test_all_workers_gone_mid_sweep_is_a_lost_cluster(tmp_path, monkeypatch, capsys):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setenv("TOY_SLEEP", "0.2")
    cfg = toy(seeds=10, episode="toy_episodes:slow_episode")  # 20 episodes
    path = tmp_path / "r.jsonl"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        seen = []

        def on_row(row):
            seen.append(row)
            if len(seen) == 3:  # every worker leaves; the scheduler stays
                cluster.scale(0)

        t0 = time.perf_counter()
        with pytest.raises(ClusterError, match="cluster lost: no Dask worker for 2 s"):
            run_sweep(cfg, path, scheduler=cluster.scheduler_address, progress=False,
                      allow_code=True, on_row=on_row, timeout=2)
        assert time.perf_counter() - t0 < 30
    assert "waiting for workers" in capsys.readouterr().err
    rows = episodes(path)
    assert 3 <= len(rows) < 20 and all(r["status"] == "ok" for r in rows)


# --------------------------------------------------------------------------- orphans


def _children(pid: int) -> set[int]:
    out: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        text = (task / "children").read_text() if (task / "children").exists() else ""
        out.update(int(c) for c in text.split())
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_workers_die_with_a_killed_parent(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text('results = "r.jsonl"\nepisode = "toy_episodes:slow_episode"\n'
                   'planner = "toy_episodes:toy_plan"\nobjects = ["paper:b"]\nrobots = [3]\n'
                   'periods = [0.064, 0.128]\nnoises = [0.01]\nseeds = 50\n')
    proc = subprocess.Popen([sys.executable, "-m", "toy_episodes", str(cfg), "--workers", "2"],
                            env={**ENV, "TOY_SLEEP": "0.3"}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120 and len(episodes(tmp_path / "r.jsonl")) < 2:
            assert proc.poll() is None, "sweep exited early"
            time.sleep(0.1)
        kids = _children(proc.pid)
        workers = {k for k in kids if _alive(k)}
        assert len(workers) >= 2, kids  # two pool workers (and the resource tracker)
    finally:
        proc.kill()  # SIGKILL to the parent only: no handler, no cleanup
        proc.wait(timeout=10)
    t1 = time.monotonic()
    while time.monotonic() - t1 < 5 and any(_alive(k) for k in workers):
        time.sleep(0.1)
    left = [k for k in workers if _alive(k)]
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left, f"orphaned workers still alive 5 s after the parent died: {left}"


# --------------------------------------------------------------------------- outputs


ROW_FIELDS = {
    "episode": {"type", "key", "status", "spec", "shape_spec", "robot_count", "controller",
                "period", "noise", "seed", "label", "grid", "plan_key", "result", "error",
                "wall_seconds", "versions"},
    "plan": {"type", "key", "status", "shape_spec", "request", "robot_count", "plan",
             "planar_mode", "plan_seconds", "versions"},
    "meta": {"type", "config", "started", "versions"},
}


def test_rows_speak_the_vocabulary_and_validate_against_the_schema(tmp_path):
    path = tmp_path / "r.jsonl"
    run_sweep(toy(seeds=2, controllers=["virtual", "leader"]), path, workers=1,
              progress=False, allow_code=True)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert {r["type"] for r in lines} == {"episode", "plan", "meta"}
    for row in lines:
        assert ROW_FIELDS[row["type"]] <= set(row), row["type"]
        assert not {"k", "object", "robots", "tolerance", "seconds"} & set(row)
        assert set(row["versions"]) == {"package", "planner", "scenario", "mujoco"}
        import importlib.metadata as md
        assert row["versions"]["mujoco"] == md.version("mujoco")
    schema_file = ROOT / "docs" / "schema" / "sweep-row.schema.json"
    if schema_file.exists():  # published by the command-line outputs
        jsonschema = pytest.importorskip("jsonschema")
        schema = json.loads(schema_file.read_text())
        for row in lines:
            jsonschema.validate(row, schema)


def test_trust_travels_with_a_loaded_configuration(tmp_path):
    cfg_file = tmp_path / "own.toml"
    cfg_file.write_text('episode = "toy_episodes:toy_episode"\nplanner = "toy_episodes:toy_plan"\n'
                        'objects = ["paper:b"]\nrobots = [3]\nperiods = [0.064]\n'
                        'noises = [0.01]\nseeds = 2\n')
    with pytest.raises(ConfigError, match="allow_code"):
        run_sweep(load_config(cfg_file), tmp_path / "a.jsonl", progress=False)
    trusted = load_config(cfg_file, allow_code=True)
    assert "allow_code" not in trusted.to_json()  # trust is never written to a results file
    s = run_sweep(trusted.with_controllers(["virtual", "leader"]), tmp_path / "b.jsonl",
                  workers=1, progress=False)
    assert s.complete and s.ran == 4
    assert {r["controller"] for r in episodes(tmp_path / "b.jsonl")} == {"virtual", "leader"}
    assert not SweepConfig.from_json(trusted.to_json()).allow_code


def test_result_set_follows_the_result_protocol(tmp_path):
    pytest.importorskip("matplotlib")
    path = tmp_path / "r.jsonl"
    s = run_sweep(toy(seeds=2, objects=["paper:a", "paper:b"]), path, workers=1,
                  progress=False, allow_code=True)
    rs = load_results(path)
    data = rs.to_json()
    assert data["schema_version"] and data["counts"]["episodes"] == 8
    assert "dropped" not in data["counts"]
    out = rs.save(tmp_path / "rs.json")
    assert json.loads(out.read_text())["counts"] == data["counts"]
    png = rs.save(tmp_path / "rs.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
    import matplotlib.axes

    assert isinstance(rs.plot(), matplotlib.axes.Axes)
    assert isinstance(s.plot(), matplotlib.axes.Axes)
    assert json.loads(json.dumps(s.to_json()))["complete"] is True
    from robocage.errors import OutputError

    with pytest.raises(OutputError, match="unsupported extension"):
        rs.save(tmp_path / "rs.xyz")
    with pytest.warns(DeprecationWarning, match="skipped_lines"):
        assert rs.dropped == 0


# --------------------------------------------------------------------------- fuzz

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from robocage.errors import RobocageError  # noqa: E402

_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
_VALUES = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)
_FIELDS = st.sampled_from(["name", "objects", "robots", "periods", "noises", "seeds",
                           "series_seeds", "controllers", "defaults", "episode", "planner",
                           "results", "grid", "bogus"])


@settings(max_examples=120, deadline=None)
@given(st.dictionaries(_FIELDS, _VALUES, max_size=8))
def test_garbage_configurations_only_give_typed_errors(data):
    base = {"objects": ["paper:b"], "periods": [0.064], "noises": [0.0], "seeds": 1}
    for candidate in (data, {**base, **data}):
        try:
            cfg = SweepConfig.from_dict(candidate)
        except RobocageError:
            continue
        assert cfg.size <= MAX_EPISODES
        assert SweepConfig.from_json(cfg.to_json()).grids == cfg.grids


_LINES = st.one_of(st.binary(max_size=40), _VALUES.map(lambda v: json.dumps(v).encode()),
                   st.fixed_dictionaries({"type": st.sampled_from(["episode", "plan", "meta"]),
                                          "key": _VALUES, "status": _VALUES, "spec": _VALUES,
                                          "versions": _VALUES, "k": _VALUES})
                   .map(lambda d: json.dumps(d).encode()))


@settings(max_examples=80, deadline=None)
@given(st.lists(_LINES, max_size=8))
def test_garbage_results_files_are_counted_not_fatal(lines):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.jsonl"
        data = b"\n".join(lines)
        path.write_bytes(data)
        rows, skipped = read_results(path)
        assert len(rows) + skipped <= len(data.split(b"\n"))
        try:
            rs = load_results(path)
        except ConfigError as exc:
            assert "holds no episode or plan row" in str(exc)
        else:
            json.dumps(rs.to_json())
            rs.counts()


# --------------------------------------------------------------------------- nothing stored is trusted


def test_a_complete_last_row_without_its_newline_is_kept(tmp_path):
    cfg = toy(seeds=1)
    path = tmp_path / "r.jsonl"
    run_sweep(cfg, path, workers=1, progress=False, allow_code=True)
    data = path.read_bytes()
    path.write_bytes(data.rstrip(b"\n"))  # the last row lacks only its newline
    s = run_sweep(cfg, path, workers=1, progress=False, allow_code=True)
    assert s.ran == 0 and s.skipped == 2  # nothing simulated again
    assert path.read_bytes().startswith(data) and not (tmp_path / "r.jsonl.corrupt").exists()
    assert read_results(path)[1] == 0


def test_only_an_unparsable_last_line_is_cut_and_its_bytes_are_moved_aside(tmp_path):
    cfg = toy(seeds=1)
    path = tmp_path / "r.jsonl"
    run_sweep(cfg, path, workers=1, progress=False, allow_code=True)
    lines = path.read_bytes().splitlines(keepends=True)
    half = lines[-1][: len(lines[-1]) // 2]
    path.write_bytes(b"".join(lines[:-1]) + half)
    s = run_sweep(cfg, path, workers=1, progress=False, allow_code=True)
    assert s.ran == 1
    corrupt = tmp_path / "r.jsonl.corrupt"
    assert corrupt.read_bytes() == half + b"\n"  # never deleted
    assert path.read_bytes().startswith(b"".join(lines[:-1]))  # every whole row kept


def test_size_and_format_are_checked_before_any_repair(tmp_path):
    path = tmp_path / "big.jsonl"
    first = json.dumps({"type": "meta", "config": {}}).encode() + b"\n"
    with open(path, "wb") as fh:
        fh.write(first)
        fh.truncate(300 * 2**20)  # 300 MiB (sparse), no newline after the first row
    with pytest.raises(ResultsFileError, match=r"300 MiB, larger than the limit of 256 MiB"):
        run_sweep(toy(seeds=1), path, workers=1, progress=False, allow_code=True)
    assert path.stat().st_size == 300 * 2**20 and not (tmp_path / "big.jsonl.corrupt").exists()
    other = tmp_path / "notes.jsonl"
    other.write_bytes(b"my notes\n{\"type\": \"plan\", \"key\": \"x\"}\nhalf")
    from robocage.experiments.results import repair_results
    with pytest.raises(ResultsFileError, match="not a robocage results file"):
        repair_results(other)
    assert other.read_bytes().endswith(b"half")


def _paper_b_plan_row(tmp_path):
    cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
                                 "noises": [0.0], "seeds": 1, "defaults": {"max_time": 0.2}})
    rows: list[dict] = []
    expand_tasks(cfg, {}, rows.append)
    return cfg, rows[0]


def test_stored_plan_rows_are_recertified_on_resume(tmp_path):
    from robocage.errors import StoredPlanError
    from robocage.experiments.results import final_rows

    cfg, row = _paper_b_plan_row(tmp_path)
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(row) + "\n")
    known, _ = final_rows(read_results(path)[0], "plan")
    computed: list[dict] = []
    assert len(expand_tasks(cfg, known, computed.append)) == 1 and computed == []  # reused
    # the robots all moved to (0, 0): an error naming the file and row, never an episode
    bad = json.loads(json.dumps(row))
    bad["plan"]["robot_positions"] = [[0.0, 0.0]] * 3
    path.write_text(json.dumps(row | {"key": "other"}) + "\n" + json.dumps(bad) + "\n")
    with pytest.raises(StoredPlanError, match=rf"results file {path} line 2 \(plan row "
                                              r"'plan\|paper:b\|3\|.*robots 0 and 1 are 0 m apart"):
        run_sweep(cfg, path, progress=False)
    assert episodes(path) == []
    # robots spread out (the cage is open): the verdict is certified again, and differs
    bad["plan"]["robot_positions"] = [[1.6 * x, 1.6 * y] for x, y in
                                      row["plan"]["robot_positions"]]
    path.write_text(json.dumps(bad) + "\n")
    with pytest.raises(StoredPlanError, match="stored verdict is caged, the certified test "
                                              "now gives escapes"):
        run_sweep(cfg, path, progress=False)
    # a plan row of another shape under this key
    _, other = _paper_b_plan_row(tmp_path)
    other = json.loads(json.dumps(other))
    other["plan"]["shape"]["vertices"] = [[x * 1.01, y] for x, y in
                                          other["plan"]["shape"]["vertices"]]
    path.write_text(json.dumps(other) + "\n")
    with pytest.raises(StoredPlanError, match=r"it is for shape .*sha256"):
        run_sweep(cfg, path, progress=False)
    assert episodes(path) == []


@settings(max_examples=80, deadline=None)
@given(st.lists(_LINES, max_size=6), st.booleans(), st.binary(max_size=30))
def test_repair_never_loses_or_changes_a_row(lines, meta_first, tail):
    from robocage.errors import ResultsFileError
    from robocage.experiments.results import repair_results

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.jsonl"
        head = [json.dumps({"type": "meta", "config": {}}).encode()] if meta_first else []
        data = b"\n".join(head + lines) + (b"\n" if head or lines else b"") + tail
        path.write_bytes(data)
        before = read_results(path)[0]
        try:
            rep = repair_results(path)
        except ResultsFileError:
            assert path.read_bytes() == data  # refused: nothing changed
            return
        after = path.read_bytes()
        corrupt = Path(d) / "r.jsonl.corrupt"
        moved = corrupt.read_bytes() if corrupt.exists() else b""
        if rep.moved_bytes:  # only the unparsable last line went, and it is kept aside
            assert after + moved == data + b"\n" and moved.rstrip(b"\n") == data[len(after):]
        else:
            assert after == data + (b"\n" if rep.newline_added else b"")
        rows = read_results(path)[0]
        assert [dict(r) for r in before] == [dict(r) for r in rows]  # no row lost or changed
