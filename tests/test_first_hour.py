"""A newcomer's first hour: the sample mesh, the Gymnasium registration, every claim tested.

The documented snippets themselves run in ``tests/test_docs.py``.
"""

from __future__ import annotations

import gzip
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def _fresh(code: str, tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY",
                                                             "WAYLAND_DISPLAY")}
    base["PYTHONPATH"] = str(ROOT / "src")
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, env={**base, **env})


# --------------------------------------------------------------------------- sample mesh


def test_the_sample_bracket_is_the_generated_mesh():
    trimesh = pytest.importorskip("trimesh")
    from robocage.data import SAMPLES, sample_mesh
    from robocage.data._make_samples import bracket

    path = sample_mesh("bracket")
    assert path.is_file() and path.parent.name == "data"
    shipped = trimesh.load(path, force="mesh")
    fresh = bracket()
    assert 200 <= len(shipped.faces) <= 1000
    assert len(shipped.faces) == len(fresh.faces)
    assert shipped.is_watertight
    # an L of 800 x 600 mm with arms 250 mm wide, 300 mm tall, minus two 40 mm bolt holes
    # (48-gons inscribed in the circle): the volume in closed form
    import math

    hole = 0.5 * 48 * 40**2 * math.sin(2 * math.pi / 48)
    l_area = 800 * 600 - 550 * 350
    assert shipped.volume == pytest.approx((l_area - 2 * hole) * 300, rel=1e-6)
    assert fresh.volume == pytest.approx(shipped.volume, rel=1e-6)
    assert SAMPLES["bracket"][1] == "mm"


def test_sample_shape_name_reads_the_bracket_in_millimetres():
    pytest.importorskip("trimesh")
    from robocage.errors import InvalidShapeError
    from robocage.shapes import parse_shape

    s = parse_shape("sample:bracket")
    # the band section is the L (0.2875 m^2); the bolt holes are filled (no robot fits)
    assert s.area == pytest.approx(0.8 * 0.6 - 0.55 * 0.35, rel=1e-6)
    assert s.source.units == "mm" and len(s.source.holes_filled) == 2
    assert not any(h["robot_fits"] for h in s.source.holes_filled)
    with pytest.raises(InvalidShapeError, match="unknown sample mesh"):
        parse_shape("sample:nope")


# --------------------------------------------------------------------------- gymnasium


@pytest.mark.parametrize("order", ["import robocage, gymnasium", "import gymnasium, robocage"])
def test_gymnasium_knows_the_env_after_import_robocage(order, tmp_path):
    pytest.importorskip("gymnasium")
    res = _fresh(f"{order}, sys\n"
                 "print('robocage/RidgeTransport-v0' in gymnasium.registry, "
                 "'mujoco' in sys.modules)", tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split() == ["True", "False"]


def test_import_robocage_imports_neither_gymnasium_nor_mujoco(tmp_path):
    res = _fresh("import robocage, sys; print(sorted(m for m in ('gymnasium', 'mujoco', "
                 "'numba', 'matplotlib') if m in sys.modules))", tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "[]"


@pytest.mark.sim
@pytest.mark.slow
def test_check_env_passes_headless_with_rendering(tmp_path):
    """gymnasium's own checker, render modes included, without MUJOCO_GL or a display."""
    pytest.importorskip("gymnasium")
    pytest.importorskip("mujoco")
    res = _fresh(
        "import gymnasium, robocage, os\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "env = gymnasium.make('robocage/RidgeTransport-v0', object='paper:b', robot_count=3,"
        " max_time=1.0, render_mode='rgb_array')\n"
        "check_env(env.unwrapped)\n"
        "env.reset(seed=0)\n"
        "f = env.render()\n"
        "print(f.shape, f.dtype, int(f.std() > 5), os.environ['MUJOCO_GL'],"
        " env.unwrapped.metadata['render_modes'])\n"
        "env.close()\n", tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.split() == ["(540,", "960,", "3)", "uint8", "1", "egl", "['rgb_array']"]


# --------------------------------------------------------------------------- claims


@pytest.fixture(scope="module")
def demo_results(tmp_path_factory) -> Path:
    """The results of a real ``robocage demo`` (2 seeds), time series stripped."""
    out = tmp_path_factory.mktemp("demo") / "results.jsonl"
    with gzip.open(FIXTURES / "demo-results.jsonl.gz", "rb") as src, open(out, "wb") as dst:
        shutil.copyfileobj(src, dst)
    return out


def test_no_claim_stays_untested_on_the_demo_output(demo_results):
    from robocage.experiments.analysis import analyze

    a = analyze(demo_results)
    ids = {v.claim.id for v in a.verdicts}
    assert {"least-robots", "tau-max-rule", "error-grows-with-period"} <= ids
    untested = [f"{v.claim.id} [{v.controller}]" for v in a.verdicts if v.verdict == "untested"]
    assert untested == []
    tau = next(v for v in a.verdicts if v.claim.id == "tau-max-rule")
    # paper:a: the tau_max rule accepts 3 robots, the certified rule needs 4 (the README's
    # main disagreement with the paper)
    by = {e["shape_spec"]: (e["paper_rule_k"], e["certified_k"]) for e in tau.evidence}
    assert by["paper:a"] == (3, 4) and by["paper:b"] == (3, 3)


def test_the_reduced_experiment_covers_every_episode_claim():
    """Every expectation of every paper claim has a cell in the demo's grid, per controller."""
    from robocage.experiments.claims import PAPER_CLAIMS, PAPER_LEAST_ROBOTS
    from robocage.experiments.paper import paper_config

    cfg = paper_config(seeds=2, reduced=True, controllers=["virtual", "leader"])
    grids = [g for g in cfg.grids if g.name != "heatmap"]
    assert grids
    for claim in PAPER_CLAIMS:
        for e in claim.expectations:
            ok = False
            for g in grids:
                robots = [r if isinstance(r, int) else PAPER_LEAST_ROBOTS[e.shape_spec]
                          + (r.count("+1") if isinstance(r, str) else 0) for r in g.robots]
                if (e.shape_spec in g.objects and any(k in robots for k in e.robots)
                        and any(abs(p - e.period) < 1e-9 for p in g.periods)
                        and any(abs(n - e.noise) < 1e-9 for n in g.noises)):
                    ok = True
            assert ok, f"{claim.id}: {e.describe()} is not in the reduced experiment"


def test_tried_log_reads_robot_count_and_the_old_k():
    from robocage.experiments.claims import tau_rule_verdict

    new = {"tried": [{"robot_count": 3, "paper_rule": True, "accepted": False},
                     {"robot_count": 4, "paper_rule": True, "accepted": True}]}
    old = {"tried": [{"k": 3, "paper_ok": True, "certified_ok": True}]}
    v = tau_rule_verdict({"paper:a": new, "paper:b": old})
    st = {e["shape_spec"]: (e["paper_rule_k"], e["certified_k"], e["status"]) for e in v.evidence}
    assert st == {"paper:a": (3, 4, "contradicted"), "paper:b": (3, 3, "matched")}


# --------------------------------------------------------------------------- wording


def test_text_output_speaks_metres_and_no_doubled_words(capsys):
    from robocage.cli import main
    from robocage.experiments.breaking import _object_verdict

    assert main(["check", "--shape", "paper:a", "--robots",
                 "[[0.68, 0], [-0.68, 0], [0, 0.48], [0, -0.48]]", "--tolerance",
                 "--resolution", "0.004"]) == 0
    assert main(["plan", "--shape", "paper:a", "--samples", "200"]) == 0
    out = capsys.readouterr().out
    assert " cm" not in out and "band:          " in out and " m (requested 0.01 m)" in out
    assert "reject: rejected" not in out and "ACCEPT: accepted" not in out
    assert "rejected: " in out and "ACCEPTED: " in out

    class Row:
        planar_below_eps = False
        verdict = "eps* held"
        ratio = 1.6

    assert "(broke at 1.6 x eps*)" in _object_verdict([Row(), Row()])


# --------------------------------------------------------------------------- result values


def test_short_reprs_plot_returns_the_axes_and_png_for_jupyter():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import robocage

    box = robocage.paper_object("a")
    p = robocage.plan(box, robot_radius=0.15)
    res = robocage.check_cage(box, p.world_positions(), 0.15)
    tol = robocage.cage_tolerance(box, p.world_positions(), 0.15, resolution=0.004)
    for value in (box, robocage.circle(0.5), p, res, tol, p.tried[0]):
        text = repr(value)
        assert len(text) < 200 and "array(" not in text and "\n" not in text, text
    assert repr(p).startswith("Plan('paper:a', robot_count=4, verdict='caged'")
    assert "4 robots" in repr(res)
    fig, axes = plt.subplots(1, 3)
    for value, ax in zip((p, res, tol), axes):
        assert value.plot(ax=ax) is ax
    assert all(hasattr(v.plot(), "get_xlim") for v in (box, p, res, tol))
    for value in (box, p, res):
        png = value._repr_png_()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    plt.close("all")
    assert np.asarray(p.robot_positions).shape == (4, 2)


@pytest.mark.slow
def test_every_demo_json_carries_a_schema_version(tmp_path):
    """``plans/summary.json`` and ``cage/paper-X.json`` of ``robocage demo`` (step 1)."""
    import json

    from robocage.cli.demo import plan_paper_objects

    rows = plan_paper_objects(str(tmp_path), verbose=False)
    assert [r["robot_count"] for r in rows] == [4, 3, 3, 3]
    files = sorted(tmp_path.rglob("*.json"))
    assert len(files) == 9
    for f in files:
        data = json.loads(f.read_text())
        assert isinstance(data, dict) and data.get("schema_version"), f
    summary = json.loads((tmp_path / "plans" / "summary.json").read_text())
    assert [r["shape_spec"] for r in summary["rows"]] == [f"paper:{c}" for c in "abcd"]


# --------------------------------------------------------------------------- extras


@pytest.mark.parametrize("module, argv, extra", [
    ("trimesh", ["plan", "--shape", "sample:bracket"], "mesh"),
    ("mujoco", ["simulate", "--shape", "paper:b", "--max-time", "1"], "sim"),
])
def test_a_missing_extra_is_one_line_naming_it(capsys, monkeypatch, module, argv, extra):
    from robocage.cli import main

    for name in list(sys.modules):
        if name == module or name.startswith(module + ".") or name.startswith("robocage.sim"):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)  # import fails: ModuleNotFoundError
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"pip install 'robocage[{extra}]'" in err, err


def test_the_core_requirements_are_the_core():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {r.split(">")[0].split("[")[0] for r in meta["dependencies"]}
    assert core == {"numpy", "scipy", "shapely", "numba", "matplotlib", "rich", "jsonschema"}
    extras = meta["optional-dependencies"]
    assert {"sim", "mesh", "dask", "rl", "video", "all"} <= set(extras)
    for extra in ("sim", "mesh", "dask", "rl", "video"):
        assert extra in extras["all"][0]
    make = (ROOT / "Makefile").read_text()
    assert '".[all,test,dev,docs]"' in make
    # every optional module robocage imports has an extra that installs it
    from robocage._optional import EXTRAS, package_of

    for module, extra in EXTRAS.items():
        names = " ".join(extras[extra])
        assert package_of(module).split("[")[0] in names, (module, extra)


# --------------------------------------------------------------------------- the report


def test_demo_report_banner_projection_note_and_files(demo_results, tmp_path):
    from robocage.experiments.report import build_report, reduced_text, seeds_needed

    rep = build_report(demo_results, tmp_path / "r", figures=False)
    a = rep.analysis
    assert seeds_needed(0.6) == 6  # wilson(6, 6) lower bound 0.61; (5, 5) 0.57
    banner = reduced_text(a)
    assert banner.startswith("Reduced run: at most 2 episode(s) per cell")
    page = Path(rep.html_path).read_text()
    assert "class='banner'" in page and "Reduced run" in Path(rep.markdown_path).read_text()
    # the ball planned in projection mode: its failures within eps* are explained, not flagged
    assert "plans made in projection mode (paper:c [projection])" in page
    assert "0.449 m" in page
    assert "a finding to investigate" not in page
    assert (tmp_path / "r" / "report.css").exists()


def test_a_custom_sweep_lists_only_the_claims_it_tests(demo_results, tmp_path):
    import json

    from robocage.experiments.report import build_report, untested_text

    rows = [json.loads(line) for line in demo_results.read_text().splitlines()]
    keep = [r for r in rows if r.get("type") == "meta"
            or str(r.get("shape_spec", "")).startswith("paper:b")]
    sub = tmp_path / "results.jsonl"
    sub.write_text("".join(json.dumps(r) + "\n" for r in keep))
    rep = build_report(sub, tmp_path, figures=False)
    text = untested_text(rep.analysis)
    assert "box-all-periods" in text and "cylinder-3-64-128" in text
    assert "prism-all-periods" not in text
    page = Path(rep.html_path).read_text()
    assert "<td id='prism-all-periods'>" in page and "<td id='box-all-periods'>" not in page
    assert ">untested</span>" not in page.split("<h2>Success rate")[0].split(
        "<td id='prism-all-periods'>")[1].split("</tr>")[0]
