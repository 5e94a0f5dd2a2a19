"""Report: analysis of a hand-designed results fixture, both controllers, HTML / Markdown / CSV."""

from __future__ import annotations

import csv
import html
import json
import math
import re
import sys
import warnings
from pathlib import Path

import pytest

from robocage.errors import ConfigError
from robocage.experiments.analysis import (
    analyze,
    best_split,
    eps_analysis,
    fit_slope,
    formation_error_stats,
    success_cells,
)
from robocage.experiments.report import CSV_COLUMNS, build_report
from robocage.experiments.sweep import load_results

FIXTURE = Path(__file__).parent / "fixtures" / "results_small.jsonl"
sys.path.insert(0, str(FIXTURE.parent))
import make_results_fixture as mk  # noqa: E402

# Verdicts designed into the fixture, (claim, controller) -> verdict (see CELLS there)
EXPECTED = {
    ("box-all-periods", "virtual"): "confirmed",
    ("box-all-periods", "leader"): "consistent",          # 6/10 at 256 ms
    ("prism-all-periods", "virtual"): "refuted",          # 0/10 at 256 ms
    ("prism-all-periods", "leader"): "confirmed",
    ("ball-3-only-64", "virtual"): "refuted",             # 10/10 at 128 ms
    ("ball-3-only-64", "leader"): "confirmed",
    ("ball-4-256", "virtual"): "consistent",              # 9/10: lower bound 60% - a hair
    ("ball-4-256", "leader"): "confirmed",
    ("cylinder-3-64-128", "virtual"): "confirmed",
    ("cylinder-3-64-128", "leader"): "confirmed",
    ("cylinder-3-not-256", "virtual"): "confirmed",
    ("cylinder-3-not-256", "leader"): "not enough data",  # 5/10
    ("cylinder-4-256", "virtual"): "consistent",          # 7/10
    ("cylinder-4-256", "leader"): "confirmed",
    ("tolerates-256ms-1cm", "virtual"): "consistent",
    ("tolerates-256ms-1cm", "leader"): "confirmed",
    ("ball-3-only-64@projection", "virtual"): "consistent",  # 5/10 at 64 ms
    ("ball-3-only-64@projection", "leader"): "untested",
    ("ball-4-256@projection", "virtual"): "confirmed",
    ("ball-4-256@projection", "leader"): "untested",
    ("error-grows-with-period", "virtual"): "refuted",    # flat error
    ("error-grows-with-period", "leader"): "confirmed",   # followers lag: error grows
    ("least-robots", None): "refuted",                    # ball: certified 4, paper 3
    ("tau-max-rule", None): "refuted",                    # ball: tau_max rule 3, certified 4
}


@pytest.fixture(scope="module")
def analysis():
    return analyze(FIXTURE)


def test_fixture_file_is_up_to_date():
    assert FIXTURE.read_text() == mk.text()


def test_claim_verdicts_per_controller(analysis):
    got = {(v.claim.id, v.controller): str(v.verdict) for v in analysis.verdicts}
    assert got == EXPECTED
    assert analysis.controllers == ("virtual", "leader")
    assert analysis.verdict("ball-3-only-64", "leader") == "confirmed"


def test_two_seed_fixture_never_confirms(tmp_path):
    path = tmp_path / "two.jsonl"
    path.write_text(mk.text(seeds=2))
    a = analyze(path)
    episode_claims = [v for v in a.verdicts if v.controller is not None]
    assert episode_claims
    assert not [v for v in episode_claims if v.verdict in ("confirmed", "refuted")]
    assert "consistent" in {str(v.verdict) for v in episode_claims}


def test_skipped_lines_and_malformed_rows_are_counted(analysis):
    c = analysis.counts
    assert (c["skipped_lines"], c["skipped_rows"], c["errors"]) == (2, 2, 1)
    reasons = {s["key"].rsplit("|", 1)[1] for s in analysis.skipped}
    assert reasons == {"bad-outcome", "bad-spec"}
    assert analysis.versions == {"package=0.2.0, planner=fixture-1, scenario=ridge-v1": 573,
                                 "unrecorded": 1}


def _set(path, value):
    def apply(row):
        target = row
        for name in path[:-1]:
            target = target[name]
        target[path[-1]] = value
    return apply


@pytest.mark.parametrize("mutate", [
    _set(("result", "outcome"), 5), _set(("spec",), "paper:a"), _set(("spec", "object"), 3),
    _set(("result",), "delivered"), _set(("status",), None), _set(("spec", "robots"), True),
    _set(("result", "max_formation_error"), "big"), _set(("spec", "period"), [1]),
])
def test_bad_rows_are_skipped_not_fatal(tmp_path, mutate):
    good = mk.episode_row("paper:b", 3, "least", 0.064, 0.01, 0, True, False)
    row = mk.episode_row("paper:b", 3, "least", 0.064, 0.01, 1, True, False)
    row["key"] += "|bad"
    mutate(row)
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in (good, row)) + "\n")
    rep = build_report(path, tmp_path / "out", figures=False)
    assert rep.analysis.counts["skipped_rows"] == 1
    assert sum(c.n for c in rep.analysis.table) == 1
    assert "1 malformed row(s)" in Path(rep.markdown_path).read_text()


def test_success_table_counts_and_escape_kinds(analysis):
    by = {(c.shape_spec, c.controller, c.robot_count, c.period): c for c in analysis.table}
    c = by[("paper:b", "virtual", 3, 0.256)]
    assert (c.successes, c.n) == (0, 10)
    assert dict(c.outcomes) == {"escaped": 5, "jammed": 5}
    assert dict(c.escape_kinds) == {"planar": 3, "vertical": 2}  # seeds 1, 5, 9 / 3, 7
    assert by[("paper:d", "virtual", 4, 0.256)].rate == 0.7
    assert by[("paper:d", "leader", 4, 0.256)].rate == 1.0
    assert all(c.errors == 0 for c in analysis.table)
    assert len(analysis.errors) == 1 and "simulated failure" in analysis.errors[0]["error"]
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert c.robots == 3
    assert w and issubclass(w[0].category, DeprecationWarning)


def test_eps_analysis_and_capped_eps(analysis):
    rows = {(e.shape_spec, e.controller, e.robot_count): e for e in analysis.eps}
    for e in analysis.eps:
        assert e.failed_within_eps == e.planar_within_eps == e.delivered_beyond_eps == 0
        if e.delivered and e.failed:
            assert e.delivered_max_error < e.best_threshold < e.failed_min_error
    b3 = rows[("paper:b", "virtual", 3)]
    assert (b3.delivered, b3.failed, b3.eps_star, b3.escaped, b3.escaped_planar) == (
        20, 10, 0.02, 5, 3)
    # eps* at the robot radius: flagged by the plan, or by the fallback
    assert rows[("paper:b", "virtual", 4)].eps_star_capped
    assert rows[("paper:a", "virtual", 5)].eps_star_capped
    assert not rows[("paper:a", "virtual", 4)].eps_star_capped
    plans = {(p["shape_spec"], p["robot_count"]): p for p in analysis.plans}
    assert plans[("paper:b", 4)]["eps_star_capped"] and plans[("paper:a", 5)]["eps_star_capped"]


def test_fig12_stats_and_slope_against_scipy(analysis):
    from scipy import stats

    rows = {(r["shape_spec"], r["controller"], r["robot_count"]): r for r in analysis.fig12}
    lead = rows[("paper:b", "leader", 3)]
    assert [p["period"] for p in lead["periods"]] == [0.064, 0.128, 0.256]
    assert lead["slope"] == pytest.approx(0.04)
    assert lead["periods"][0]["mean_error_mean"] == pytest.approx(
        lead["periods"][0]["max_error_mean"] / 2, abs=1e-6)
    x = [0.064, 0.064, 0.128, 0.256, 0.256, 0.3]
    y = [0.01, 0.013, 0.02, 0.035, 0.04, 0.041]
    b, (lo, hi) = fit_slope(x, y)
    ref = stats.linregress(x, y)
    t = stats.t.ppf(0.975, len(x) - 2)
    assert b == pytest.approx(ref.slope) and hi - b == pytest.approx(t * ref.stderr)
    assert fit_slope([0.1, 0.1, 0.1], [1, 2, 3]) is None
    # rigid-transform check: shifting every error by a constant keeps the slope
    rows2 = [{"type": "episode", "key": str(i), "status": "ok",
              "spec": {"object": "o", "robots": 3, "period": p, "noise": 0.01, "seed": i},
              "result": {"outcome": "delivered", "success": True,
                         "max_formation_error": e + 0.5}} for i, (p, e) in enumerate(zip(x, y, strict=True))]
    (r,) = formation_error_stats(rows2)
    assert r["slope"] == pytest.approx(b) and r["controller"] == "virtual"


def test_best_split_brute_force():
    errs = [0.1, 0.2, 0.3, 0.4, 0.5]
    succ = [True, True, False, True, False]
    t, acc = best_split(errs, succ)
    cands = [0.0, 0.15, 0.25, 0.35, 0.45, 0.6]
    best = max(sum((e <= c) == s for e, s in zip(errs, succ, strict=True)) / 5 for c in cands)
    assert acc == pytest.approx(best) == 0.8
    assert sum((e <= t) == s for e, s in zip(errs, succ, strict=True)) / 5 == pytest.approx(acc)
    assert best_split([0.1, 0.2], [True, True]) == (None, None)


def test_success_cells_group_by_rounded_period_and_default_controller():
    rows = [{"type": "episode", "key": str(i), "status": "ok",
             "spec": {"object": "o", "robots": 3, "period": 0.064 + 1e-12 * i, "noise": 0.01,
                      "seed": i}, "result": {"success": i % 2 == 0, "outcome": "delivered"
                                             if i % 2 == 0 else "escaped"}}
            for i in range(4)]
    cells = success_cells(rows)
    assert list(cells) == [("o", "virtual", 3, 0.064, 0.01)]
    c = cells[("o", "virtual", 3, 0.064, 0.01)]
    assert c.successes == 2 and dict(c.escape_kinds) == {"unclassified": 2}


def test_build_report_shows_both_modes_for_every_claim(tmp_path):
    rep = build_report(FIXTURE, tmp_path)
    page = Path(rep.html_path).read_text()
    # figures are files next to the page, styled by one stylesheet; nothing is inlined
    imgs = re.findall(r"src='figures/([A-Za-z0-9_.]+)'", page)
    assert len(imgs) == len(rep.figures) >= 10
    assert (tmp_path / "figures" / imgs[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "base64" not in page and "style=" not in page and "<style" not in page
    assert "<link rel='stylesheet' href='report.css'>" in page
    assert ".v-refuted" in (tmp_path / "report.css").read_text()
    assert len(page) < 200_000
    assert "http://" not in page and "https://" not in page
    assert "<th>virtual</th><th>leader</th>" in page
    for (claim_id, ctl), verdict in EXPECTED.items():
        row = page.split(f"<td id='{html.escape(claim_id)}'>", 1)[1].split("</tr>", 1)[0]
        cells = row.split("<td>")[2:] if ctl else row.split("colspan")[1:]
        idx = 0 if ctl in (None, "virtual") else 1
        assert f">{verdict}</span>" in cells[idx], (claim_id, ctl)
    assert "2 unreadable line(s)" in page and "2 malformed row(s)" in page
    assert "&gt;= 0.15 (cap of the test)" in page
    assert "Fig. 12" in page and (tmp_path / "figures" / "fig12.png").exists()
    md = Path(rep.markdown_path).read_text()
    assert "| claim | virtual | leader | evidence |" in md
    assert ">= 0.15 (cap of the test)" in md and "Versions in the file" in md
    assert "escapes 3 planar, 2 vertical" in md
    assert Path(rep.results_path).read_bytes() == FIXTURE.read_bytes()
    with open(rep.csv_path, newline="") as fh:
        lines = list(csv.DictReader(fh))
    assert list(lines[0]) == list(CSV_COLUMNS)
    assert len(lines) == load_results(FIXTURE).counts()["episodes"] - 2  # malformed rows out
    assert {r["controller"] for r in lines} == {"virtual", "leader"}
    data = json.loads((tmp_path / "analysis.json").read_text())
    assert data["schema_version"]
    assert {(v["claim"]["id"], v["controller"]): v["verdict"] for v in data["verdicts"]} \
        == EXPECTED
    assert data["heatmap"]["shape_spec"] == "paper:c"
    assert [p["robot_count"] for p in data["heatmap"]["panels"]] == [4, 5]
    assert {"robot_count", "shape_spec", "controller"} <= set(data["table"][0])
    assert "robots" not in data["table"][0] and "k" not in data["plans"][0]
    # no output name of another vocabulary anywhere in the analysis (docs/vocabulary.md)
    banned = {"k", "robots", "positions", "plan_positions", "contacts", "tolerance", "seconds",
              "object"}

    def keys(x):
        if isinstance(x, dict):
            yield from x
            for v in x.values():
                yield from keys(v)
        elif isinstance(x, list):
            for v in x:
                yield from keys(v)

    assert not banned & set(keys(data))


def test_verdict_lines_put_both_modes_on_one_line(analysis):
    from robocage.experiments.report import verdict_lines

    lines = verdict_lines(analysis)
    assert len(lines) == len({v.claim.id for v in analysis.verdicts})
    box = next(line for line in lines if line.startswith("box-all-periods:"))
    assert "virtual confirmed | leader consistent" in box
    assert any(line.startswith("least-robots: plans refuted") for line in lines)


def test_report_result_protocol(tmp_path, analysis):
    rep = build_report(FIXTURE, tmp_path / "r", figures=False)
    assert rep.to_json()["schema_version"]
    ax = rep.plot()
    assert hasattr(ax.figure, "savefig")
    out = analysis.save(tmp_path / "analysis.json")
    assert json.loads(out.read_text())["counts"]["skipped_rows"] == 2
    from robocage.errors import OutputError

    with pytest.raises(OutputError):
        analysis.save(tmp_path / "x.xyz")


def test_viz_report_never_imports_experiments():
    import ast

    import robocage.viz.report as vr

    tree = ast.parse(Path(vr.__file__).read_text())
    mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in mods if "experiments" in m]
    with pytest.raises(TypeError, match="precomputed"):
        vr.plot_success(load_results(FIXTURE))


def test_report_cli_rebuilds_from_results(tmp_path, capsys):
    from robocage.cli import main

    assert main(["report", str(FIXTURE), "--out", str(tmp_path), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "report.html" in out and "refuted" in out
    assert (tmp_path / "report.md").exists()
    assert main(["report", str(tmp_path / "missing.jsonl")]) == 2
    assert "results file not found" in capsys.readouterr().err


def test_missing_results_is_config_error(tmp_path):
    with pytest.raises(ConfigError):
        analyze(tmp_path / "nothing.jsonl")
    (tmp_path / "empty.jsonl").write_text("")
    with pytest.raises(ConfigError, match="no episode"):
        analyze(tmp_path / "empty.jsonl")


def test_eps_analysis_prefers_plan_eps_star():
    rows = [{"type": "episode", "key": "a", "status": "ok",
             "spec": {"object": "o", "robots": 3, "period": 0.1, "noise": 0.0, "seed": 0},
             "result": {"success": False, "outcome": "escaped", "max_formation_error": 0.01,
                        "tolerance": 0.5}}]
    (e,) = eps_analysis(rows, {("o", 3): 0.02})
    assert e.eps_star == 0.02 and e.failed_within_eps == 1 and not e.eps_star_capped
    assert e.planar_within_eps == 0  # an unclassified escape is not counted as planar
    rows[0]["result"]["escape_kind"] = "planar"
    (e,) = eps_analysis(rows, {("o", 3): 0.02})
    assert e.planar_within_eps == 1 and e.escaped_planar == 1


def test_rows_of_the_split_sweep_engine(tmp_path):
    """Rows that carry top-level vocabulary fields and their grid name are read the same."""
    cfg = {"name": "s", "grids": [{"name": "main", "objects": ["paper:b"], "robots": [3],
                                   "controllers": ["virtual", "leader"], "periods": [0.064],
                                   "noises": [0.01], "seeds": [0, 1]}]}
    rows = [{"type": "meta", "config": cfg}]
    for ctl in ("virtual", "leader"):
        for seed in (0, 1):
            r = mk.episode_row("paper:b", 3, "3", 0.064, 0.01, seed, seed == 0, False,
                               controller=ctl)
            r.update(shape_spec="paper:b", robot_count=3, controller=ctl, grid="main")
            rows.append(r)
    path = tmp_path / "split.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    a = analyze(path)
    assert {(c.controller, c.successes, c.n) for c in a.table} == {("virtual", 1, 2),
                                                                   ("leader", 1, 2)}
    assert a.controllers == ("virtual", "leader")


def test_tipping_prediction_is_reported_next_to_the_tipped_outcomes(tmp_path):
    """A small generated report: per object the plan's quasi-static prediction (computed by
    robocage.tipping) against its simulated episodes, and a finding for each disagreement."""
    from robocage.experiments.analysis import tipping_check
    from robocage.shapes import parse_shape, rectangle
    from robocage.tipping import predict_tipping

    shapes = {"paper:a": parse_shape("paper:a"),                      # stable
              "paper:c": parse_shape("paper:c"),                      # a ball rolls
              "paper:b": rectangle(0.2, 0.2).with_height(2.0),        # tips (0.12 rad)
              "paper:d": rectangle(0.4, 0.4).with_height(2.0)}        # may tip (0.23 rad)
    tipped = {"paper:a": 1, "paper:c": 0, "paper:b": 0, "paper:d": 2}  # of 3 episodes each
    rows = []
    for obj, shape in shapes.items():
        k = mk.LEAST[obj]
        plan = mk.plan_row(obj, k, "least")
        plan["plan"]["tipping"] = predict_tipping(shape).to_json()
        rows.append(plan)
        for seed in range(3):
            row = mk.episode_row(obj, k, "least", 0.064, 0.01, seed, True, False)
            if seed < tipped[obj]:
                row["result"].update(outcome="escaped", success=False, escape_kind="vertical",
                                     reason=f"object tipped over (tilt 0.8 rad) at t = {seed + 3}.0 s")
            rows.append(row)
    path = tmp_path / "tip.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    rep = build_report(path, tmp_path / "out", figures=True)
    got = {t["shape_spec"]: (t["prediction"], t["tipped"], t["episodes"], t["agreement"])
           for t in rep.analysis.tipping}
    assert got == {"paper:a": ("stable", 1, 3, "disagrees"), "paper:c": ("rolls", 0, 3, "agrees"),
                   "paper:b": ("tips", 0, 3, "disagrees"), "paper:d": ("may tip", 2, 3, "consistent")}
    crit = {t["shape_spec"]: t["critical_slope"] for t in rep.analysis.tipping}
    assert crit["paper:b"] == pytest.approx(math.atan2(0.1, 1.0 - 0.14))  # d / (z_c - mid push)
    md = Path(rep.markdown_path).read_text()
    assert "## Tipping: prediction against the simulation" in md
    assert md.count("Finding: ") == 2 and "1/3 episodes tipped over" in md
    page = Path(rep.html_path).read_text()
    assert "Tipping: prediction against the simulation" in page and "figures/tipping.png" in page
    assert (tmp_path / "out" / "figures" / "tipping.png").stat().st_size > 1000
    assert json.loads((tmp_path / "out" / "analysis.json").read_text())["tipping"][0]["episodes"] == 3
    assert tipping_check(None, 1, 3) == ("no prediction", None)
