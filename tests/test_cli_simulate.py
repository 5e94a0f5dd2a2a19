"""``robocage simulate``: JSON fields, output files, typed errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

from robocage.cli import main  # noqa: E402

pytestmark = pytest.mark.sim


def _json(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)


def test_simulate_json_fields(capsys):
    data = _json(capsys, ["simulate", "--shape", "paper:b", "--robots", "3", "--period", "0.128",
                          "--noise", "0.005", "--seed", "2", "--max-time", "2", "--json"])
    for key in ("outcome", "success", "robot_count", "period", "noise", "seed",
                "max_formation_error", "eps_star", "sim_seconds", "wall_seconds",
                "realtime_factor", "controller", "planar_mode", "schema_version", "shape_spec"):
        assert key in data, key
    assert data["outcome"] == "timeout" and data["success"] is False
    assert (data["robot_count"], data["period"], data["noise"], data["seed"]) == (3, 0.128,
                                                                                 0.005, 2)
    assert data["eps_star"] > 0 and data["controller"] == "virtual"
    assert data["sim_seconds"] == pytest.approx(2.0, abs=0.02)


def test_simulate_writes_outputs_and_animation(capsys, tmp_path):
    out = tmp_path / "sim"
    data = _json(capsys, ["simulate", "--shape", "paper:b", "--robots", "3", "--max-time", "1.5",
                          "--out", str(out), "--animate", "--frames", "8", "--json"])
    files = data["files"]
    for key in ("trajectory", "metrics", "scene", "distances_figure", "paths_figure", "topview"):
        assert (out / files[key].rsplit("/", 1)[1]).stat().st_size > 0, key
    assert files["topview"].endswith(".gif")
    # the MuJoCo render is written where offscreen GL works, else a note says why
    assert "render" in files or any("render" in n for n in data["notes"])
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["outcome"] == data["outcome"]
    assert metrics["schema_version"] == data["schema_version"]


def test_simulate_human_output(capsys):
    rc = main(["simulate", "--shape", "paper:b", "--robots", "3", "--max-time", "1"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "outcome:" in text and "timeout" in text and "real-time factor" in text
    assert "planar mode band" in text and "controller virtual" in text


@pytest.mark.parametrize("argv,needle", [
    (["--period", "-0.1"], "period"),
    (["--noise", "-1"], "noise"),
    (["--animate"], "--out"),
    (["--plan", "/nonexistent/plan.json"], "plan file"),
])
def test_simulate_bad_input_is_one_line_exit_2(capsys, argv, needle):
    rc = main(["simulate", "--shape", "paper:b", "--robots", "3", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and err.count("\n") == 1


def test_simulate_unknown_shape(capsys):
    rc = main(["simulate", "--shape", "blob:3"])
    assert rc == 2
    assert "unknown shape" in capsys.readouterr().err


def test_simulate_reuses_a_plan_file(capsys, tmp_path):
    from robocage.planner import plan

    pl = plan("paper:b", robot_radius=0.15)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(pl.to_json()))
    data = _json(capsys, ["simulate", "--shape", "paper:b", "--plan", str(path), "--max-time", "1",
                          "--json"])
    assert data["robot_count"] == len(pl.to_json()["normals"])
    assert np.allclose(data["robot_positions"], pl.world_positions())
    assert data["plan_seconds"] == 0.0
    rc = main(["simulate", "--shape", "paper:a", "--plan", str(path), "--max-time", "1"])
    assert rc == 2 and "stored plan does not re-certify: it is for shape" in capsys.readouterr().err


def test_simulate_with_obstacle(capsys, tmp_path):
    data = _json(capsys, ["simulate", "--shape", "paper:b", "--robots", "3", "--obstacle",
                          "3,0.3,0.3", "--max-time", "1", "--out", str(tmp_path), "--json"])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["config"]["scene"]["obstacles"] == [[3.0, 0.3, 0.3]]
    assert data["outcome"] == "timeout"
    rc = main(["simulate", "--shape", "paper:b", "--obstacle", "0.2,0,0.3"])
    assert rc == 2 and "obstacle" in capsys.readouterr().err


def test_object_is_a_deprecated_alias(capsys):
    rc = main(["simulate", "--object", "paper:b", "--robots", "3", "--max-time", "0.3", "--json"])
    cap = capsys.readouterr()
    assert rc == 0 and "--object is deprecated" in cap.err
    assert json.loads(cap.out)["shape_spec"] == "paper:b"


def test_simulate_out_checked_before_the_episode(capsys, tmp_path, monkeypatch):
    import robocage.sim as sim

    def never(*args, **kwargs):
        raise AssertionError("simulated before validating --out")

    monkeypatch.setattr(sim, "run_episode", never)
    existing = tmp_path / "file"
    existing.write_text("x")
    for out, needle in ((existing, "not a directory"), (existing / "b", "is not a directory"),
                        ("/proc/run", "special file system")):
        rc = main(["simulate", "--shape", "paper:b", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and needle in err and err.count("\n") == 1


def test_simulate_plan_file_written_by_plan_command(capsys, tmp_path):
    path = tmp_path / "plan.json"
    assert main(["plan", "--shape", "paper:b", "--out", str(path)]) == 0
    capsys.readouterr()
    data = _json(capsys, ["simulate", "--shape", "paper:b", "--plan", str(path), "--max-time",
                          "0.3", "--json"])
    assert data["robot_count"] == json.loads(path.read_text())["robot_count"]
