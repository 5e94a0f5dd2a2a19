"""``robocage replay`` and :mod:`robocage.sim.replay`: loading, checks, playback, video."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")

from robocage.cli import main  # noqa: E402
from robocage.cli.replay import run_from_results  # noqa: E402
from robocage.envs._episode import make_spec, plan_attr  # noqa: E402
from robocage.errors import InvalidParameterError, ResultsFileError  # noqa: E402
from robocage.sim import run_episode  # noqa: E402
from robocage.sim.replay import Run, load_run, playback_times  # noqa: E402

pytestmark = pytest.mark.sim

SPEC_B = dict(shape_spec="paper:b", robot_count=3, max_time=1.5, seed=4)


def _spec(shape_spec, robot_count, **kw):
    return make_spec(shape_spec, robot_count, **kw)


def _save_run(result, directory):
    """Write a run directory as ``simulate --out`` does (save_run where it exists)."""
    save = getattr(result, "save_run", None) or result.save
    return save(directory, figures=False)


@pytest.fixture(scope="module")
def result_b():
    return run_episode(_spec(**SPEC_B))


@pytest.fixture()
def run_dir(result_b, tmp_path):
    d = tmp_path / "run"
    _save_run(result_b, d)
    return d


def _err(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("robocage: error: "), err
    return lines[0]


def test_load_run_matches_the_result(run_dir, result_b):
    run = load_run(run_dir)
    np.testing.assert_array_equal(run.qpos, result_b.qpos)
    np.testing.assert_array_equal(run.t, result_b.t)
    assert len(run.robot_positions) == 3
    assert run.eps_star == pytest.approx(plan_attr(result_b, "eps_star", "tolerance"))
    # the slots at tick 0 are the planned positions around the formation centre
    np.testing.assert_allclose(run.slots(0), result_b.leader_xy[0] + run.robot_positions)


def test_playback_times_are_real_time():
    t = np.arange(0, 10.0001, 0.016)
    times, idx, fps = playback_times(t, fps=20, speed=1.0, t_from=2.0, t_to=4.0)
    assert len(times) == 41 and fps == 20
    np.testing.assert_allclose(np.diff(times), 0.05)
    assert np.all(t[idx] <= times + 1e-9) and np.all(times - t[idx] < 0.016 + 1e-9)
    times2, _, _ = playback_times(t, fps=20, speed=2.0, t_from=2.0, t_to=4.0)
    assert len(times2) == 21  # twice the speed, half the frames
    # a frame cap keeps the playback speed: duration / fps stays (to - from) / speed
    capped, _, fps3 = playback_times(t, fps=20, speed=1.0, max_frames=11)
    assert len(capped) == 11
    assert (len(capped) - 1) / fps3 == pytest.approx(10.0, rel=1e-3)
    with pytest.raises(InvalidParameterError):
        playback_times(t, fps=20, t_from=5.0, t_to=4.0)
    with pytest.raises(InvalidParameterError):
        playback_times(t, fps=0)
    from robocage.errors import LimitExceededError

    with pytest.raises(LimitExceededError):  # a garbage speed must not allocate 1e300 frames
        playback_times(t, fps=20, speed=1e-300)


def test_missing_run_dir(capsys, tmp_path):
    line = _err(capsys, ["replay", str(tmp_path / "nope")])
    assert "does not exist" in line


def test_corrupted_trajectory(capsys, run_dir):
    p = run_dir / "trajectory.npz"
    p.write_bytes(p.read_bytes()[: 200])
    line = _err(capsys, ["replay", str(run_dir)])
    assert "corrupted" in line and "trajectory.npz" in line
    p.write_bytes(b"not a zip file at all")
    assert "corrupted" in _err(capsys, ["replay", str(run_dir)])


def test_trajectory_not_matching_the_scene(capsys, run_dir, tmp_path):
    other = run_episode(_spec("paper:a", 4, max_time=0.1))
    od = tmp_path / "other"
    _save_run(other, od)
    shutil.copy(od / "trajectory.npz", run_dir / "trajectory.npz")
    line = _err(capsys, ["replay", str(run_dir)])
    assert "scene" in line
    with pytest.raises(ResultsFileError):
        load_run(run_dir)


def test_missing_file_and_bad_options(capsys, run_dir, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform in ("darwin", "win32"):
        pytest.skip("a display is always assumed here")
    assert "--video" in _err(capsys, ["replay", str(run_dir), "--viewer"])
    assert "WxH" in _err(capsys, ["replay", str(run_dir), "--video", "x.mp4", "--size", "big"])
    assert ".gif or .mp4" in _err(capsys, ["replay", str(run_dir), "--video", "x.avi"])
    assert "finite" in _err(capsys, ["replay", str(run_dir), "--video", "x.gif", "--fps", "inf"])
    (run_dir / "taken.gif").mkdir()  # an output path that is a directory
    assert "is a directory" in _err(capsys, ["replay", str(run_dir), "--video",
                                             str(run_dir / "taken.gif")])
    os.remove(run_dir / "scene.xml")
    assert "scene.xml" in _err(capsys, ["replay", str(run_dir)])


def test_summary_without_output(capsys, run_dir):
    assert main(["replay", str(run_dir), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robot_count"] == 3 and data["samples"] > 10


def test_sweep_row_is_rerun_deterministically(tmp_path, result_b):
    spec = _spec(**SPEC_B)
    row = {"type": "episode", "key": spec.key(), "status": "ok", "spec": spec.to_json(),
           "label": "3", "plan_key": None, "result": {"outcome": result_b.outcome}}
    p = tmp_path / "results.jsonl"
    p.write_text(json.dumps(row) + "\n")
    run = run_from_results(p, key=spec.key())
    np.testing.assert_array_equal(run.qpos, result_b.qpos)
    run0 = run_from_results(p, index=0)
    np.testing.assert_array_equal(run0.qpos, result_b.qpos)
    with pytest.raises(InvalidParameterError):
        run_from_results(p, key="nope")
    with pytest.raises(InvalidParameterError):
        run_from_results(p, index=3)


_VIDEO = r"""
import json, sys
from robocage.cli import main
sys.exit(main(["replay", sys.argv[1], "--video", sys.argv[2], "--size", "320x176",
               "--fps", "10", "--from", "0.2", "--to", "1.0", "--camera", sys.argv[3], "--json"]))
"""


@pytest.mark.parametrize("ext,camera", [("mp4", "follow"), ("gif", "top")])
def test_replay_writes_video_with_requested_frames_and_size(run_dir, tmp_path, ext, camera):
    if ext == "mp4":
        imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / f"clip.{ext}"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", _VIDEO, str(run_dir), str(out), camera],
                          capture_output=True, text=True, env=env, timeout=300)
    if proc.returncode == 2 and "no offscreen OpenGL" in proc.stderr:
        pytest.skip(f"no offscreen OpenGL (neither EGL nor OSMesa): {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads(proc.stdout)
    n = 9  # (1.0 - 0.2) s * 10 frames/s + 1, real time
    assert (data["frames"], data["width"], data["height"]) == (n, 320, 176)
    if ext == "gif":
        from PIL import Image

        with Image.open(out) as im:
            assert im.n_frames == n and im.size == (320, 176)
            assert im.info["duration"] == 100  # 10 frames/s
            frames = []
            for i in range(n):
                im.seek(i)
                frames.append(np.asarray(im.convert("RGB"), dtype=float))
        assert frames[0].std() > 5  # not blank
    else:
        reader = imageio_ffmpeg.read_frames(str(out))
        meta = next(reader)
        assert tuple(meta["size"]) == (320, 176) and meta["fps"] == pytest.approx(10)
        assert sum(1 for _ in reader) == n


def test_run_from_result_roundtrip(result_b):
    run = Run.from_result(result_b)
    assert run.model().nq == run.qpos.shape[1]


def test_cli_replays_a_sweep_row(capsys, tmp_path, result_b):
    spec = _spec(**SPEC_B)
    row = {"type": "episode", "key": spec.key(), "status": "ok", "spec": spec.to_json(),
           "label": "3", "plan_key": None, "result": {"outcome": result_b.outcome}}
    p = tmp_path / "results.jsonl"
    p.write_text(json.dumps(row) + "\n")
    assert main(["replay", str(p), "--row", "0", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["samples"] == len(result_b.t) and data["robot_count"] == 3
    assert "simulated again" in data["notes"][0] and "says" not in data["notes"][0]
    row["result"]["outcome"] = "escaped"  # a row the re-run disagrees with is reported
    p.write_text(json.dumps(row) + "\n")
    assert "results file says escaped" in run_from_results(p, index=0).notes[0]
    assert "--key/--row" in _err(capsys, ["replay", str(tmp_path), "--row", "0"])
    assert "out of range" in _err(capsys, ["replay", str(p), "--row", "5"])


def test_viewer_playback_loop_in_real_time(run_dir, monkeypatch):
    """The passive-viewer loop with a stand-in viewer: real time x speed, states in order."""
    import contextlib
    import time

    from robocage.sim import replay

    shown = []

    class FakeViewer:
        def __init__(self, model, data):
            self.data = data

        def is_running(self):
            return True

        def lock(self):
            return contextlib.nullcontext()

        def sync(self):
            shown.append(self.data.qpos.copy())

        def close(self):
            pass

    monkeypatch.setattr(replay, "open_viewer", lambda m, d, key_callback=None: FakeViewer(m, d))
    run = load_run(run_dir)
    t0 = time.perf_counter()
    replay.view_run(run, speed=10.0)
    wall = time.perf_counter() - t0
    assert run.t[-1] / 10.0 * 0.9 <= wall < 5.0  # 1.5 s at 10x: about 0.15 s
    assert len(shown) >= 3
    np.testing.assert_array_equal(shown[-1], run.qpos[-1])  # played to the end


_NO_GL = r"""
import sys
import robocage.cli.replay as rp
rp._probe = lambda backend: False  # neither EGL nor OSMesa works
from robocage.cli import main
assert "mujoco" not in sys.modules
sys.exit(main(["replay", sys.argv[1], "--video", sys.argv[2]]))
"""


def test_no_offscreen_gl_is_a_one_line_error(run_dir, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", _NO_GL, str(run_dir), str(tmp_path / "a.mp4")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "neither EGL nor OSMesa" in lines[0]
