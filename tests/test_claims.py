"""Claims: verdicts rest on Wilson intervals, per controller; plan claims; Fig. 12 claim."""

from __future__ import annotations

import math

import pytest

from robocage.experiments.claims import (
    FAILURE_RATE,
    PAPER_CLAIMS,
    SUCCESS_RATE,
    Cell,
    Claim,
    Expectation,
    Verdict,
    claim_variant,
    combine,
    evaluate_claim,
    evaluate_claims,
    fig12_verdict,
    least_robots_verdict,
    tau_rule_verdict,
    wilson_interval,
)


def _cells(spec, controller="virtual"):
    """``{(obj, k, period): (successes, n)}`` -> cells keyed as the analysis keys them."""
    return {(o, controller, k, round(p, 6), 0.01): Cell(o, controller, k, p, 0.01, n=n,
                                                        successes=s)
            for (o, k, p), (s, n) in spec.items()}


def test_wilson_interval_against_the_closed_form_and_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.7225, abs=1e-4)
    # 2/2: the interval of the reduced demo, 34%-100%
    lo, hi = wilson_interval(2, 2)
    assert lo == pytest.approx(0.3424, abs=1e-4) and hi == 1.0
    # independent check: the Wilson bounds solve |p - phat| = z sqrt(p (1 - p) / n)
    for s, n in ((3, 7), (9, 10), (1, 20)):
        phat = s / n
        for b in wilson_interval(s, n):
            if 0 < b < 1:
                assert abs(phat - b) == pytest.approx(1.96 * math.sqrt(b * (1 - b) / n),
                                                      rel=1e-9)


@pytest.mark.parametrize("successes", [0, 1, 2])
def test_two_seeds_never_confirm_or_refute(successes):
    c = Cell("paper:b", "virtual", 3, 0.064, 0.01, n=2, successes=successes)
    assert c.observed() == "inconclusive"
    for claim in PAPER_CLAIMS:
        cells = {}
        for e in claim.expectations:
            for k in e.robots:
                cells[(e.shape_spec, "virtual", k, round(e.period, 6), 0.01)] = Cell(
                    e.shape_spec, "virtual", k, e.period, 0.01, n=2, successes=successes)
        v = evaluate_claim(claim, cells)
        assert v.verdict not in (Verdict.CONFIRMED, Verdict.REFUTED), claim.id


def test_ten_seeds_clear_the_bounds_and_the_verdict_logic():
    claim = Claim("x", "t", "s", (Expectation("paper:c", (3,), 0.064, "success"),
                                  Expectation("paper:c", (3,), 0.256, "failure")))
    cells = _cells({("paper:c", 3, 0.064): (10, 10), ("paper:c", 3, 0.256): (0, 10)})
    assert evaluate_claim(claim, cells).verdict == "confirmed"
    flipped = _cells({("paper:c", 3, 0.064): (0, 10), ("paper:c", 3, 0.256): (10, 10)})
    assert evaluate_claim(claim, flipped).verdict == "refuted"
    assert evaluate_claim(claim, {}).verdict == "untested"
    one = {k: v for k, v in cells.items() if k[3] == 0.064}
    assert evaluate_claim(claim, one).verdict == "not enough data"  # half untested
    lean = _cells({("paper:c", 3, 0.064): (8, 10), ("paper:c", 3, 0.256): (3, 10)})
    v = evaluate_claim(claim, lean)
    assert v.verdict == "consistent"  # 8/10: CI 49%-94%, 3/10: CI 11%-60%
    assert [e["status"] for e in v.evidence] == ["consistent", "consistent"]
    against = _cells({("paper:c", 3, 0.064): (4, 10), ("paper:c", 3, 0.256): (0, 10)})
    assert evaluate_claim(claim, against).verdict == "not enough data"
    # thresholds are parameters: 8/10 succeeds at a 0.45 bound
    assert evaluate_claim(claim, lean, success_rate=0.45, failure_rate=0.61).verdict == \
        "confirmed"
    # one proven contradiction refutes the conjunction
    mixed = _cells({("paper:c", 3, 0.064): (10, 10), ("paper:c", 3, 0.256): (10, 10)})
    assert evaluate_claim(claim, mixed).verdict == "refuted"
    assert SUCCESS_RATE > 0.5 > FAILURE_RATE


def test_claims_are_scored_per_controller():
    spec = {("paper:b", 3, p): (10, 10) for p in (0.064, 0.128, 0.256)}
    cells = {**_cells(spec, "virtual"),
             **_cells({**spec, ("paper:b", 3, 0.256): (0, 10)}, "leader")}
    out = [v for v in evaluate_claims(cells) if v.claim.id == "prism-all-periods"]
    assert [(v.controller, v.verdict) for v in out] == [("virtual", "confirmed"),
                                                        ("leader", "refuted")]
    assert all(isinstance(v.verdict, Verdict) for v in out)
    assert out[0].to_json()["verdict"] == "confirmed" and out[1].to_json()["controller"] == \
        "leader"


def test_combine_and_variants():
    assert combine([]) == "untested"
    assert combine(["matched", "consistent"]) == "consistent"
    assert combine(["matched", "untested"]) == "not enough data"
    assert combine(["leans against", "contradicted"]) == "refuted"
    assert len(PAPER_CLAIMS) == 8
    v = claim_variant(PAPER_CLAIMS[2], "paper:c [projection]")
    assert v.id == "ball-3-only-64@projection"
    assert {e.shape_spec for e in v.expectations} == {"paper:c [projection]"}
    assert claim_variant(PAPER_CLAIMS[0], "paper:c [projection]") is None


def test_plan_claims():
    v = least_robots_verdict({"paper:a": 4, "paper:b": 3, "paper:c": 3, "paper:d": 3})
    assert v.verdict == "confirmed" and v.controller is None
    assert least_robots_verdict({"paper:a": 5, "paper:b": 4, "paper:c": 4,
                                 "paper:d": 4}).verdict == "refuted"
    v = least_robots_verdict({"paper:a": 4, "paper:b": 3, "paper:c": 4, "paper:d": 3,
                              "paper:c [projection]": 3})
    assert [e["status"] for e in v.evidence] == ["matched", "matched", "contradicted",
                                                 "matched", "matched"]
    plan = {"robot_count": 3, "tried": [{"k": 3, "paper_rule": False, "accepted": True}]}
    assert tau_rule_verdict({"paper:b": plan}).evidence[0]["status"] == "contradicted"
    plan = {"tried": [{"k": 3, "paper_rule": True, "accepted": False},
                      {"k": 4, "paper_rule": True, "accepted": True}]}
    ev = tau_rule_verdict({"paper:a": plan}).evidence[0]
    assert (ev["paper_rule_k"], ev["certified_k"], ev["status"]) == (3, 4, "contradicted")
    # a garbage log is ignored, not an exception
    assert tau_rule_verdict({"paper:a": {"tried": "nonsense"}}).verdict == "untested"


def test_fig12_verdict_from_slope_intervals():
    def row(ctl, slope, ci):
        return {"shape_spec": "paper:b", "controller": ctl, "robot_count": 3, "n": 30,
                "periods": [{"period": p, "n": 10} for p in (0.064, 0.128, 0.256)],
                "slope": slope, "slope_ci95": ci, "period_range": 0.192, "min_growth": 0.001}

    rows = [row("leader", 0.04, [0.03, 0.05]), row("virtual", -0.002, [-0.004, 0.001])]
    assert fig12_verdict(rows, "leader").verdict == "confirmed"
    # upper bound 0.001 m/s x 0.192 s = 0.19 mm < 1 mm: shown not to grow
    assert fig12_verdict(rows, "virtual").verdict == "refuted"
    wide = [row("virtual", 0.01, [-0.01, 0.03])]
    assert fig12_verdict(wide, "virtual").verdict == "consistent"
    assert fig12_verdict([row("virtual", None, None)], "virtual").verdict == "untested"
    few = dict(rows[0], periods=[{"period": 0.064, "n": 2}, {"period": 0.256, "n": 2}])
    assert fig12_verdict([few], "leader").verdict == "consistent"  # 2 seeds never decide
