"""Shared CLI behaviour: shape options, output checks before work, fallbacks, exit codes."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from robocage.cli import main
from robocage.cli.common import check_output_dir, write_or_fallback
from robocage.errors import OutputError


def _err(capsys, argv):
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _one_line_error(rc, err, needle):
    assert rc == 2, err
    assert err.startswith("robocage: error:") and err.count("\n") == 1, err
    assert needle in err, err
    assert "Traceback" not in err


def test_version_and_help_exit_0(capsys):
    rc, out, _ = _err(capsys, ["--version"])
    assert rc == 0 and out.startswith("robocage 1.0")
    rc, out, _ = _err(capsys, ["plan", "--help"])
    assert rc == 0 and "--shape" in out and "--units" in out


def test_no_command_prints_help_exit_2(capsys):
    rc, out, _ = _err(capsys, [])
    assert rc == 2 and "COMMAND" in out


def test_units_apply_to_meshes_only(capsys):
    rc, _, err = _err(capsys, ["plan", "--shape", "paper:b", "--units", "mm"])
    _one_line_error(rc, err, "mesh files only")


def test_height_sets_the_object_height(capsys):
    rc, out, err = _err(capsys, ["plan", "--shape", "rect:1,0.6", "--samples", "200",
                                 "--height", "0.7", "--json"])
    assert rc == 0, err
    assert json.loads(out)["shape"]["height"] == pytest.approx(0.7)
    rc, _, err = _err(capsys, ["plan", "--shape", "rect:1,0.6", "--height", "-1"])
    _one_line_error(rc, err, "--height")


def test_box_mesh_in_millimetres_plans_like_the_rectangle(capsys, tmp_path):
    trimesh = pytest.importorskip("trimesh")
    from robocage import shapes

    if not hasattr(shapes, "from_mesh"):
        pytest.skip("mesh support is not in this build")
    box = trimesh.creation.box(extents=(1000.0, 600.0, 400.0))
    path = tmp_path / "box.stl"
    box.export(path)
    rc, out, err = _err(capsys, ["plan", "--shape", str(path), "--units", "mm", "--json"])
    assert rc == 0, err
    mesh_plan = json.loads(out)
    rc, out, _ = _err(capsys, ["plan", "--shape", "rect:1.0,0.6", "--json"])
    rect_plan = json.loads(out)
    assert mesh_plan["robot_count"] == rect_plan["robot_count"]
    a = np.array(mesh_plan["robot_positions"])
    b = np.array(rect_plan["robot_positions"])
    assert np.abs(a - b).max() < 1e-3


@pytest.mark.parametrize("periods, needle", [("", "--periods"), ("nan", "--periods"),
                                             ("0.064,abc", "--periods"), ("-1", "--periods")])
def test_experiment_periods_are_checked(capsys, periods, needle):
    rc, _, err = _err(capsys, ["experiment", "paper", "--periods", periods])
    _one_line_error(rc, err, needle)


def test_experiment_and_report_out_checked_before_work(capsys, tmp_path, monkeypatch):
    import robocage.experiments.paper as paper
    import robocage.experiments.report as report

    def never(*args, **kwargs):
        raise AssertionError("work started before the output was checked")

    monkeypatch.setattr(paper, "run_paper_experiment", never)
    monkeypatch.setattr(report, "build_report", never)
    afile = tmp_path / "file"
    afile.write_text("x")
    rc, _, err = _err(capsys, ["experiment", "paper", "--out", str(afile)])
    _one_line_error(rc, err, "not a directory")
    rc, _, err = _err(capsys, ["report", str(afile), "--out", str(afile / "dir")])
    _one_line_error(rc, err, "is not a directory")


def test_sweep_results_checked_before_work(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('objects = ["paper:b"]\nrobots = [3]\nperiods = [0.064]\nnoises = [0.0]\n'
                   'seeds = 1\n')
    rc, _, err = _err(capsys, ["sweep", str(cfg), "--results", str(tmp_path)])
    _one_line_error(rc, err, "is a directory")
    rc, _, err = _err(capsys, ["sweep", str(cfg), "--results", "/sys/r.jsonl"])
    _one_line_error(rc, err, "special file system")


def test_internal_errors_are_one_line_exit_1(capsys, monkeypatch):
    import robocage.cli.plan as plan_cmd

    def boom(args):
        raise RuntimeError("simulated bug")

    monkeypatch.setattr(plan_cmd, "run", boom)
    rc, _, err = _err(capsys, ["plan", "--shape", "paper:b"])
    assert rc == 1 and err.count("\n") == 1
    assert "internal error" in err and "ROBOCAGE_DEBUG" in err and "simulated bug" in err


def test_write_or_fallback_keeps_the_result(tmp_path, capsys):
    target = tmp_path / "a.json"
    calls = []

    def write(path: Path):
        calls.append(path)
        if path == target:
            raise PermissionError(13, "Permission denied")
        path.write_text("{}")

    got = write_or_fallback(write, target, "the thing")
    assert got != target and got.read_text() == "{}"
    assert "Permission denied" in capsys.readouterr().err
    got.unlink()
    ok = tmp_path / "b.json"
    assert write_or_fallback(lambda p: p.write_text("1"), ok, "x") == ok


def test_check_output_dir(tmp_path):
    assert check_output_dir(str(tmp_path / "new")) == tmp_path / "new"
    assert not (tmp_path / "new").exists()  # created only when writing
    assert check_output_dir(str(tmp_path / "a" / "b")) == tmp_path / "a" / "b"  # parents too
    assert not (tmp_path / "a").exists()
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="not a directory"):
        check_output_dir(str(tmp_path / "f"))
    with pytest.raises(OutputError, match=r"f is not a directory"):
        check_output_dir(str(tmp_path / "f" / "sub"))


@pytest.mark.parametrize("path, needle", [
    ("/proc/x.png", "/proc is a special file system"),
    ("/sys/x.png", "/sys is a special file system"),
    ("link.png", "it leads to /dev/full: /dev is a special file system"),
    ("fifo.png", "is not a regular file"),
    ("ro/x.png", "not writable"),
])
def test_one_output_policy_refuses_special_and_read_only_places(tmp_path, monkeypatch, path,
                                                                needle):
    from robocage._result import check_output_path

    monkeypatch.chdir(tmp_path)
    os.symlink("/dev/full", "link.png")
    os.mkfifo("fifo.png")
    os.mkdir("ro")
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p).name == "ro"
                        else real_access(p, mode, **kw))  # a read-only folder, even for root
    with pytest.raises(OutputError, match=needle):
        check_output_path(path)
    assert sorted(os.listdir(".")) == ["fifo.png", "link.png", "ro"]  # no probe file left


@pytest.mark.parametrize("argv, needle", [
    (["--periods", "0.1"], "--periods is not an option"),
    (["--planar-mode", "band"], "--planar-mode is not an option"),
    (["--controller", "leader", "--controller", "virtual"], "one --controller"),
])
def test_breaking_experiment_options(capsys, tmp_path, argv, needle):
    rc, _, err = _err(capsys, ["experiment", "breaking", "--out", str(tmp_path / "b"), *argv])
    _one_line_error(rc, err, needle)


def test_report_says_what_it_skipped(capsys, tmp_path):
    fixture = Path(__file__).parent / "fixtures" / "results_small.jsonl"
    rc, out, err = _err(capsys, ["report", str(fixture), "--out", str(tmp_path), "--no-figures"])
    assert rc == 0, err
    head = out.splitlines()[0]
    assert "unreadable line(s)" in head and "skipped" in head
    assert (tmp_path / "report.html").exists()


def test_sweep_passes_its_options_to_the_library(capsys, monkeypatch, tmp_path):
    # the command calls load_config / run_sweep with exact keywords (no version probing)
    from types import SimpleNamespace

    import robocage.experiments.sweep as sweep_mod

    calls: dict = {}

    class Cfg:
        def with_controllers(self, modes):
            calls["controllers"] = modes
            return self

    def load_config(path, *, allow_code=False):
        calls["load"] = (path, allow_code)
        return Cfg()

    def run_sweep(cfg, results, **kw):
        calls["run"] = kw
        return SimpleNamespace(interrupted=False, complete=True, ran=0, ok=0, errors=0,
                               skipped=0, total=0, plans_computed=0, wall_seconds=0.0,
                               episodes_per_second=0.0, results_path=results,
                               to_json=lambda: {"schema_version": "x"})

    monkeypatch.setattr(sweep_mod, "load_config", load_config)
    monkeypatch.setattr(sweep_mod, "run_sweep", run_sweep)
    cfg = tmp_path / "s.toml"
    rc, out, _ = _err(capsys, ["sweep", str(cfg), "--timeout", "2.5", "--allow-mixed",
                               "--controller", "leader", "--no-progress"])
    assert rc == 0 and "sweep complete" in out
    assert calls["load"] == (str(cfg), False) and calls["controllers"] == ("leader",)
    assert calls["run"]["timeout"] == 2.5 and calls["run"]["allow_mixed"] is True
    assert calls["run"]["allow_code"] is False
    rc, _, err = _err(capsys, ["sweep", str(cfg), "--timeout", "0"])
    _one_line_error(rc, err, "--timeout")
