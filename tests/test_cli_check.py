"""``robocage check``: JSON and text output, figure, and one-line errors with exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robocage import reference
from robocage.cli import main
from robocage.shapes import parse_shape

CAGED = "[[0.68, 0], [-0.68, 0], [0, 0.48], [0, -0.48]]"
OPEN = "[[1.0, 0], [-1.0, 0], [0, 0.8], [0, -0.8]]"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_caged_with_tolerance(capsys):
    code, out, err = run_cli(capsys, "check", "--shape", "paper:a", "--robots", CAGED,
                             "--robot-radius", "0.15", "--tolerance", "--resolution", "0.004",
                             "--json")
    assert code == 0, err
    data = json.loads(out)
    for key in ("verdict", "band", "eps_star", "eps_star_capped", "escape_path",
                "certify_seconds", "robot_positions", "planar_mode", "schema_version"):
        assert key in data
    assert data["verdict"] == "caged"
    assert data["escape_path"] is None
    assert 0 < data["eps_star"] < 0.15 and data["eps_star_capped"] is False
    assert data["eps_star_resolution"] <= 0.004


def test_json_escape_path_is_collision_free(capsys):
    code, out, _ = run_cli(capsys, "check", "--shape", "paper:a", "--robots", OPEN,
                           "--pose", "0,0,0", "--json")
    assert code == 3  # escapes
    data = json.loads(out)
    assert data["verdict"] == "escapes" and data["eps_star"] is None
    path = np.array(data["escape_path"])
    assert path.shape[1] == 3 and np.allclose(path[0], 0.0)
    robots = np.array(json.loads(OPEN))
    shape = parse_shape("paper:a")
    # independent re-check: dense samples (<= 1 mm of motion) with the numpy-only clearance
    pts = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        mot = np.hypot(*(b[:2] - a[:2])) + shape.rho * abs(b[2] - a[2])
        t = np.linspace(0, 1, int(np.ceil(mot / 1e-3)) + 1)[1:, None]
        pts.append(a + t * (b - a))
    q = np.vstack(pts)
    g = reference.clearance(shape, robots, 0.15, q)
    mot = np.hypot(*np.diff(q[:, :2], axis=0).T) + shape.rho * np.abs(np.diff(q[:, 2]))
    assert np.all(g > 0) and np.all(g[:-1] + g[1:] > mot)


def test_text_summary_and_plot(capsys, tmp_path):
    fig = tmp_path / "cage.png"
    code, out, _ = run_cli(capsys, "check", "--shape", "circle:0.3", "--robots",
                           "[[0.8, 0], [-0.4, 0.69], [-0.4, -0.69]]", "--robot-radius", "0.1",
                           "--tolerance", "--plot", str(fig))
    assert code == 3
    assert "verdict:" in out and "escapes" in out
    assert "eps*:" in out and "approximation:" in out and "time:" in out
    assert "planar mode" in out
    assert fig.exists() and fig.stat().st_size > 1000


@pytest.mark.parametrize("robots, extra, verdict, code", [
    (CAGED, [], "caged", 0),
    (OPEN, [], "escapes", 3),
    ("[[0.8, 0], [-0.8, 0], [0, 0.6], [0, -0.6]]", ["--max-slabs", "32"], "uncertain", 4),
])
def test_exit_status_follows_the_verdict(capsys, robots, extra, verdict, code):
    got, out, _ = run_cli(capsys, "check", "--shape", "paper:a", "--robots", robots, *extra,
                          "--json")
    assert json.loads(out)["verdict"] == verdict and got == code
    got, out, _ = run_cli(capsys, "check", "--shape", "paper:a", "--robots", robots, *extra,
                          "--exit-zero")
    assert f"verdict:       {verdict}" in out and got == 0


def test_exit_codes_are_in_the_help(capsys):
    from robocage.cli.check import EXIT_CODES

    assert main(["check", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for verdict, code in EXIT_CODES.items():
        assert f"{code} {verdict}" in out
    assert "--exit-zero" in out


@pytest.mark.parametrize("argv, needle", [
    (["--shape", "polygon:0,0;1,1;1,0;0,1", "--robots", CAGED], "not simple"),
    (["--shape", "rect:nan,1", "--robots", CAGED], "NaN"),
    (["--shape", "blob:2", "--robots", CAGED], "unknown shape"),
    (["--shape", "/no/such/shape.json", "--robots", CAGED], "not found"),
    (["--shape", "paper:a", "--robots", CAGED, "--robot-radius", "-0.1"], ">= 0"),
    (["--shape", "paper:a", "--robots", "[1, 2, 3]"], "--robots"),
    (["--shape", "paper:a", "--robots", "[[NaN, 1]]"], "--robots"),
    (["--shape", "paper:a", "--robots", CAGED, "--pose", "1,2"], "--pose"),
    (["--shape", "paper:a", "--robots", "[[0.2, 0.0]]"], "overlaps"),
    (["--shape", "paper:a", "--robots", CAGED, "--band", "0"], "band"),
])
def test_bad_input_one_line_exit_2(capsys, argv, needle):
    code, out, err = run_cli(capsys, "check", *argv)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("robocage: error:")
    assert needle in lines[0]
    assert "Traceback" not in err


def test_unreadable_shape_file(capsys, tmp_path):
    bad = tmp_path / "shape.json"
    bad.write_text('{"type": "polygon", "vertices": [[0, 0], [1')
    code, _, err = run_cli(capsys, "check", "--shape", str(bad), "--robots", CAGED)
    assert code == 2 and "not valid JSON" in err and len(err.strip().splitlines()) == 1


def test_bad_plot_path_is_an_error_before_work(capsys, tmp_path):
    code, out, err = run_cli(capsys, "check", "--shape", "paper:a", "--robots", CAGED,
                             "--plot", str(tmp_path / "x.txt"))
    assert code == 2 and out == "" and "unsupported extension" in err
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        code, out, err = run_cli(capsys, "check", "--shape", "paper:a", "--robots", CAGED,
                                 "--plot", str(ro / "x.png"))
        import os
        if os.access(ro, os.W_OK):  # running as root: permissions do not apply
            pytest.skip("directory permissions do not apply to this user")
        assert code == 2 and "not writable" in err and err.count("\n") == 1
    finally:
        ro.chmod(0o700)
