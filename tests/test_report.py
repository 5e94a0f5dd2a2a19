"""Report: analysis of a hand-designed results fixture, claims' verdicts, HTML / Markdown."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import pytest

from robocage.errors import ConfigError
from robocage.experiments.claims import (PAPER_CLAIMS, Cell, Claim, Expectation,
                                         evaluate_claim, least_robots_verdict,
                                         tau_rule_verdict, wilson_interval)
from robocage.experiments.report import (_best_split, analyze, build_report, eps_analysis,
                                         success_cells)
from robocage.experiments.sweep import load_results

FIXTURE = Path(__file__).parent / "fixtures" / "results_small.jsonl"

# Verdicts designed into the fixture (see tests/fixtures/make_results_fixture.py, DESIGN)
EXPECTED = {
    "box-all-periods": "confirmed",       # 4/4 at every period
    "prism-all-periods": "partly",        # 0/4 at 256 ms
    "ball-3-only-64": "partly",           # succeeds at 128 ms too
    "ball-4-256": "refuted",              # 0/4 at 256 ms
    "cylinder-3-64-128": "confirmed",     # 4/4, 4/4
    "cylinder-3-not-256": "confirmed",    # 0/4
    "cylinder-4-256": "uncertain",        # 3/4: mixed
    "tolerates-256ms-1cm": "partly",      # the ball fails with 3 and 4
    "least-robots": "partly",             # ball: certified 4, paper 3
    "tau-max-rule": "partly",             # ball: tau_max rule 3, certified 4
    # the ball planned on its ground projection (grid "ball-projection")
    "ball-3-only-64@projection": "partly",  # 2/4 (mixed) at 64 ms, 0/4 at 128 and 256 ms
    "ball-4-256@projection": "confirmed",   # 4/4
}


@pytest.fixture(scope="module")
def analysis():
    return analyze(FIXTURE)


def test_fixture_loads_and_skips_the_truncated_line():
    rs = load_results(FIXTURE)
    assert rs.dropped == 1
    assert rs.counts()["errors"] == 1
    assert rs.config["name"] == "fixture"


def test_claim_verdicts_from_the_fixture(analysis):
    got = {v.claim.id: v.verdict for v in analysis.verdicts}
    assert got == EXPECTED


def test_success_table_counts(analysis):
    by = {(c.object, c.robots, c.period): c for c in analysis.table}
    assert (by[("paper:b", 3, 0.256)].successes, by[("paper:b", 3, 0.256)].n) == (0, 4)
    assert by[("paper:d", 4, 0.256)].rate == 0.75
    assert by[("paper:d", 4, 0.256)].observed() == "mixed"
    # 8 designed (object, k) x 3 periods, plus the ball with least+1 = 5 robots at 64 and
    # 256 ms (heatmap episodes that are also main-grid points); the 2 cm error row is outside
    # + the ball [projection] grid: 2 robot counts x 3 periods
    assert len(analysis.table) == 32
    assert sum("projection" in c.object for c in analysis.table) == 6
    assert {c.period for c in analysis.table if (c.object, c.robots) == ("paper:c", 5)} == {
        0.064, 0.256}
    assert all(c.errors == 0 for c in analysis.table)
    assert len(analysis.errors) == 1 and "simulated failure" in analysis.errors[0]["error"]


def test_eps_analysis_against_designed_errors(analysis):
    rows = {(e.object, e.robots): e for e in analysis.eps}
    # the fixture puts delivered errors at 0.6 eps* (x 1..1.15) and failures at 1.6 eps*
    for e in analysis.eps:
        assert e.failed_within_eps == 0 and e.delivered_beyond_eps == 0
        if e.delivered and e.failed:
            assert e.eps_accuracy == 1.0 and e.best_accuracy == 1.0
            assert e.delivered_max_error < e.best_threshold < e.failed_min_error
    b3 = rows[("paper:b", 3)]
    assert (b3.delivered, b3.failed, b3.tolerance) == (8, 4, 0.02)
    assert b3.escaped == 2  # odd seeds escape, even seeds jam


def test_best_split_brute_force():
    errs = [0.1, 0.2, 0.3, 0.4, 0.5]
    succ = [True, True, False, True, False]
    t, acc = _best_split(errs, succ)
    # brute force over thresholds
    cands = [0.0, 0.15, 0.25, 0.35, 0.45, 0.6]
    best = max(sum((e <= c) == s for e, s in zip(errs, succ)) / 5 for c in cands)
    assert acc == pytest.approx(best) == 0.8
    assert sum((e <= t) == s for e, s in zip(errs, succ)) / 5 == pytest.approx(acc)
    assert _best_split([0.1, 0.2], [True, True]) == (None, None)


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.7225, abs=1e-4)


def test_claim_logic_on_synthetic_cells():
    claim = Claim("x", "t", "s", (Expectation("paper:c", (3,), 0.064, "success"),
                                  Expectation("paper:c", (3,), 0.256, "failure")))
    cells = {("paper:c", 3, 0.064, 0.01): Cell("paper:c", 3, 0.064, 0.01, 10, 10),
             ("paper:c", 3, 0.256, 0.01): Cell("paper:c", 3, 0.256, 0.01, 10, 0)}
    assert evaluate_claim(claim, cells).verdict == "confirmed"
    flipped = {k: Cell(*k, 10, 10 - c.successes) for k, c in cells.items()}
    assert evaluate_claim(claim, flipped).verdict == "refuted"
    assert evaluate_claim(claim, {}).verdict == "untested"
    one = {k: v for k, v in cells.items() if k[2] == 0.064}
    assert evaluate_claim(claim, one).verdict == "partly"  # half untested: not confirmed
    # thresholds are parameters
    mid = {k: Cell(*k, 10, 5) for k in cells}
    assert evaluate_claim(claim, mid).verdict == "uncertain"  # only mixed cells
    mid = {k: Cell(*k, 10, 7) for k in cells}
    assert evaluate_claim(claim, mid, success_rate=0.7, failure_rate=0.0).verdict == "partly"
    assert len(PAPER_CLAIMS) == 8
    from robocage.experiments.claims import claim_variant

    v = claim_variant(PAPER_CLAIMS[2], "paper:c [projection]")
    assert v.id == "ball-3-only-64@projection"
    assert {e.object for e in v.expectations} == {"paper:c [projection]"}
    assert claim_variant(PAPER_CLAIMS[0], "paper:c [projection]") is None


def test_plan_claims():
    v = least_robots_verdict({"paper:a": 4, "paper:b": 3, "paper:c": 3, "paper:d": 3})
    assert v.verdict == "confirmed"
    assert least_robots_verdict({"paper:a": 5, "paper:b": 4, "paper:c": 4,
                                 "paper:d": 4}).verdict == "refuted"
    v = least_robots_verdict({"paper:a": 4, "paper:b": 3, "paper:c": 4, "paper:d": 3,
                              "paper:c [projection]": 3})
    assert [e["status"] for e in v.evidence] == ["matched", "matched", "contradicted",
                                                 "matched", "matched"]
    plan = {"robots": 3, "tried": [{"k": 3, "paper_rule": False, "accepted": True}]}
    v = tau_rule_verdict({"paper:b": plan})
    assert v.evidence[0]["status"] == "contradicted"  # paper rule would need more robots
    plan = {"robots": 4, "tried": [{"k": 3, "paper_rule": True, "accepted": False},
                                   {"k": 4, "paper_rule": True, "accepted": True}]}
    ev = tau_rule_verdict({"paper:a": plan}).evidence[0]
    assert (ev["paper_rule_k"], ev["certified_k"], ev["status"]) == (3, 4, "contradicted")


def test_success_cells_group_by_rounded_period():
    rows = [{"type": "episode", "key": str(i), "status": "ok",
             "spec": {"object": "o", "robots": 3, "period": 0.064 + 1e-12 * i, "noise": 0.01,
                      "seed": i}, "result": {"success": i % 2 == 0, "outcome": "delivered"}}
            for i in range(4)]
    cells = success_cells(rows)
    assert list(cells) == [("o", 3, 0.064, 0.01)]
    assert cells[("o", 3, 0.064, 0.01)].successes == 2


def test_build_report_writes_html_markdown_and_raw(tmp_path):
    rep = build_report(FIXTURE, tmp_path)
    page = Path(rep.html_path).read_text()
    # self-contained: every image is embedded, no external resource
    imgs = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    assert len(imgs) == len(rep.figures) >= 10
    assert base64.b64decode(imgs[0])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "http://" not in page and "https://" not in page
    for claim_id, verdict in EXPECTED.items():
        claim = next(v.claim for v in rep.analysis.verdicts if v.claim.id == claim_id)
        row = page.split(html_escape(claim.text), 1)[1].split("</tr>", 1)[0]
        assert f">{verdict}</span>" in row, claim_id
    md = Path(rep.markdown_path).read_text()
    assert "| **refuted** |" in md and "## Success rate" in md
    assert "figures/heatmap.png" in md and (tmp_path / "figures" / "heatmap.png").exists()
    # raw results: the JSONL copy and a CSV with one line per episode
    assert Path(rep.results_path).read_bytes() == FIXTURE.read_bytes()
    assert len(Path(rep.csv_path).read_text().strip().splitlines()) == 1 + len(
        load_results(FIXTURE).episodes)
    data = json.loads((tmp_path / "analysis.json").read_text())
    assert {v["claim"]["id"]: v["verdict"] for v in data["verdicts"]} == EXPECTED
    assert data["heatmap"]["object"] == "paper:c"
    assert [p["robots"] for p in data["heatmap"]["panels"]] == [4, 5]


def html_escape(text: str) -> str:
    import html

    return html.escape(text)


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


def test_eps_analysis_prefers_plan_tolerance():
    rows = [{"type": "episode", "key": "a", "status": "ok",
             "spec": {"object": "o", "robots": 3, "period": 0.1, "noise": 0.0, "seed": 0},
             "result": {"success": False, "outcome": "escaped", "max_formation_error": 0.01,
                        "tolerance": 0.5}}]
    (e,) = eps_analysis(rows, {("o", 3): 0.02})
    assert e.tolerance == 0.02 and e.failed_within_eps == 1
