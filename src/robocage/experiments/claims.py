"""The paper's claims (Section VI) as data, and verdicts the evidence supports.

A claim is a list of `Expectation` (object, robot counts, control period, noise,
expected outcome). Each expectation is checked against the matching `Cell` of
episodes, separately for every controller mode (``virtual``, ``leader``).

A verdict rests on the 95 % Wilson interval of each cell's success rate, never on the point
estimate alone:

* a cell **succeeds** when the interval's lower bound is at least ``success_rate``
  (default 0.6) and **fails** when its upper bound is at most ``failure_rate`` (default 0.4);
  otherwise it is **inconclusive**, leaning one way by its point estimate;
* an expectation is ``matched`` (shown as the paper says), ``contradicted`` (shown the
  opposite way), ``consistent`` (leans the paper's way, not shown), ``leans against`` or
  ``untested``;
* a claim is ``confirmed`` when every expectation is matched, ``refuted`` when at least one
  is contradicted, ``consistent`` when every expectation has data and leans or is shown the
  paper's way, ``not enough data`` otherwise, and ``untested`` without any data.

With 2 seeds a cell never clears the bounds (2/2 has the interval 34 %-100 %), so a 2-seed
run never confirms or refutes an episode claim. Ten seeds shown 10/10 give 72 %-100 %.

Two claims compare plans, not episodes (deterministic, no interval): the paper's least robot
counts (4, 3, 3, 3) against the planner's certified least ``k``, and the paper's
tau_max-only decision against the certified decision.

Examples
--------
>>> c = Cell("paper:b", "virtual", 3, 0.064, 0.01, n=10, successes=10)
>>> c.rate, c.observed()
(1.0, 'succeeds')
>>> Cell("paper:b", "virtual", 3, 0.064, 0.01, n=2, successes=2).observed()
'inconclusive'
"""

from __future__ import annotations

import dataclasses
import enum
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..config import PAPER

__all__ = [
    "PAPER_LEAST_ROBOTS",
    "PAPER_OBJECT_NAMES",
    "CONTROLLERS",
    "Verdict",
    "Cell",
    "Expectation",
    "Claim",
    "ClaimVerdict",
    "PAPER_CLAIMS",
    "FIG12_CLAIM",
    "evaluate_claim",
    "evaluate_claims",
    "claim_variant",
    "least_robots_verdict",
    "tau_rule_verdict",
    "wilson_interval",
    "SUCCESS_RATE",
    "FAILURE_RATE",
]

#: least robot counts the paper reports for its objects (Section VI)
PAPER_LEAST_ROBOTS = {"paper:a": 4, "paper:b": 3, "paper:c": 3, "paper:d": 3}

PAPER_OBJECT_NAMES = {"paper:a": "box (a)", "paper:b": "triangular prism (b)",
                      "paper:c": "ball (c)", "paper:d": "cylinder (d)"}

#: controller modes, in report order (``virtual`` is what rows without the field ran)
CONTROLLERS = ("virtual", "leader")

#: a cell "succeeds" when the lower Wilson bound of its success rate reaches this
SUCCESS_RATE = 0.6
#: a cell "fails" when the upper Wilson bound of its success rate is at most this
FAILURE_RATE = 0.4

#: delivered episodes needed at every period before a slope may decide the Fig. 12 claim
FIG12_MIN_N = 5

_P = PAPER.periods  # (0.064, 0.128, 0.256) s
_NOISE = PAPER.control_noise  # 0.01 m


class Verdict(enum.StrEnum):
    """Verdict of a claim (JSON: the string value)."""

    CONFIRMED = "confirmed"
    REFUTED = "refuted"
    CONSISTENT = "consistent"
    NOT_ENOUGH_DATA = "not enough data"
    UNTESTED = "untested"


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for ``z = 1.96``).

    Returns ``(0, 1)`` for ``n = 0``.

    Examples
    --------
    >>> [round(b, 4) for b in wilson_interval(2, 2)]
    [0.3424, 1.0]
    """
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class Cell:
    """Episodes sharing (object, controller, robot count, period, noise).

    Attributes
    ----------
    shape_spec : str
        Object label (``"paper:c"``, or ``"paper:c [projection]"`` for another planar mode).
    controller : str
        ``"virtual"`` or ``"leader"``.
    robot_count : int
    period : float
        Control period (s).
    noise : float
        Control noise (m, 1 sigma).
    n : int
        Finished episodes (error rows excluded).
    successes : int
        Delivered episodes.
    errors : int
        Error rows (the episode raised or its worker died): not counted in ``n``.
    outcomes : tuple of (str, int)
        Outcome counts (delivered, escaped, jammed, timeout, unstable).
    escape_kinds : tuple of (str, int)
        Escaped episodes by kind (``planar``, ``vertical``, ``tunnelling``; ``unclassified``
        for rows that do not say).
    """

    shape_spec: str
    controller: str
    robot_count: int
    period: float
    noise: float
    n: int = 0
    successes: int = 0
    errors: int = 0
    outcomes: tuple[tuple[str, int], ...] = ()
    escape_kinds: tuple[tuple[str, int], ...] = ()

    @property
    def robots(self) -> int:
        """Deprecated name of `robot_count`."""
        warnings.warn("Cell.robots is deprecated; use Cell.robot_count", DeprecationWarning,
                      stacklevel=2)
        return self.robot_count

    @property
    def object(self) -> str:
        """Deprecated name of `shape_spec`."""
        warnings.warn("Cell.object is deprecated; use Cell.shape_spec", DeprecationWarning,
                      stacklevel=2)
        return self.shape_spec

    @property
    def rate(self) -> float | None:
        """Success rate (delivered / finished), ``None`` without finished episodes."""
        return self.successes / self.n if self.n else None

    @property
    def interval(self) -> tuple[float, float]:
        """95 % Wilson interval of the success rate."""
        return wilson_interval(self.successes, self.n)

    def observed(self, success_rate: float = SUCCESS_RATE,
                 failure_rate: float = FAILURE_RATE) -> str:
        """``"succeeds"``, ``"fails"``, ``"inconclusive"`` or ``"no data"`` (by the interval)."""
        if not self.n:
            return "no data"
        lo, hi = self.interval
        if lo >= success_rate:
            return "succeeds"
        if hi <= failure_rate:
            return "fails"
        return "inconclusive"

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (vocabulary names)."""
        lo, hi = self.interval
        return {"shape_spec": self.shape_spec, "controller": self.controller,
                "robot_count": self.robot_count, "period": self.period, "noise": self.noise,
                "n": self.n, "successes": self.successes, "errors": self.errors,
                "rate": self.rate, "interval95": [lo, hi], "outcomes": dict(self.outcomes),
                "escape_kinds": dict(self.escape_kinds), "observed": self.observed()}


@dataclass(frozen=True)
class Expectation:
    """What the paper says one cell does.

    Attributes
    ----------
    shape_spec : str
    robots : tuple of int
        Alternatives: an expected success holds if any of them succeeds (a failure: if all
        of them fail).
    period : float
        Control period (s).
    expect : {"success", "failure"}
    noise : float
        Control noise (m).
    """

    shape_spec: str
    robots: tuple[int, ...]
    period: float
    expect: str
    noise: float = _NOISE

    def describe(self) -> str:
        """E.g. ``"ball (c), 3 robots, 128 ms, 1 cm noise"``."""
        k = " or ".join(str(r) for r in self.robots)
        base = _base(self.shape_spec)
        name = PAPER_OBJECT_NAMES.get(base, base) + self.shape_spec[len(base):]
        return f"{name}, {k} robots, {self.period * 1000:.0f} ms, {self.noise * 100:g} cm noise"

    def to_json(self) -> dict[str, Any]:
        """Plain JSON."""
        return {"shape_spec": self.shape_spec, "robot_counts": list(self.robots),
                "period": self.period, "noise": self.noise, "expect": self.expect}


@dataclass(frozen=True)
class Claim:
    """One statement of the paper, checkable against episode cells."""

    id: str
    text: str
    source: str
    expectations: tuple[Expectation, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """Plain JSON."""
        return {"id": self.id, "text": self.text, "source": self.source,
                "expectations": [e.to_json() for e in self.expectations]}


@dataclass(frozen=True)
class ClaimVerdict:
    """The verdict of one claim under one controller mode, with its evidence.

    Attributes
    ----------
    claim : Claim
    verdict : Verdict
    evidence : tuple of dict
        One per expectation (or per object for the plan and Fig. 12 claims).
    note : str
        How the verdict was reached (thresholds, missing cells).
    controller : str or None
        The controller mode the episodes ran under (``None`` for the plan claims).
    """

    claim: Claim
    verdict: Verdict
    evidence: tuple[dict, ...] = ()
    note: str = ""
    controller: str | None = None

    def to_json(self) -> dict[str, Any]:
        """Plain JSON."""
        return {"claim": self.claim.to_json(), "verdict": str(self.verdict),
                "controller": self.controller, "evidence": list(self.evidence),
                "note": self.note}


def _exp(obj: str, robots: int | Sequence[int], periods: Sequence[float],
         expect: str) -> tuple[Expectation, ...]:
    rob = (robots,) if isinstance(robots, int) else tuple(robots)
    return tuple(Expectation(obj, rob, p, expect) for p in periods)


#: The claims of Section VI that episodes can check.
PAPER_CLAIMS: tuple[Claim, ...] = (
    Claim("box-all-periods",
          "The box (a) with its least 4 robots is transported at 64, 128 and 256 ms.",
          "Sec. VI, Figs. 10 and 12", _exp("paper:a", 4, _P, "success")),
    Claim("prism-all-periods",
          "The triangular prism (b) with its least 3 robots is transported at 64, 128 and "
          "256 ms.", "Sec. VI, Figs. 11 and 12", _exp("paper:b", 3, _P, "success")),
    Claim("ball-3-only-64",
          "The ball (c) with 3 robots is transported only at 64 ms (not at 128 or 256 ms).",
          "Sec. VI", _exp("paper:c", 3, _P[:1], "success") + _exp("paper:c", 3, _P[1:],
                                                                   "failure")),
    Claim("ball-4-256",
          "The ball (c) with 4 robots (one redundant) is transported at 256 ms.",
          "Sec. VI, Fig. 14", _exp("paper:c", 4, _P[2:], "success")),
    Claim("cylinder-3-64-128",
          "The cylinder (d) with 3 robots is transported at 64 and 128 ms.", "Sec. VI, Fig. 13",
          _exp("paper:d", 3, _P[:2], "success")),
    Claim("cylinder-3-not-256",
          "(Implied) The cylinder (d) with 3 robots is not transported reliably at 256 ms: "
          "the paper adds a redundant robot for 256 ms.", "Sec. VI",
          _exp("paper:d", 3, _P[2:], "failure")),
    Claim("cylinder-4-256",
          "The cylinder (d) with 4 robots is transported at 256 ms.", "Sec. VI",
          _exp("paper:d", 4, _P[2:], "success")),
    Claim("tolerates-256ms-1cm",
          "Each robot tolerates 256 ms control steps with 1 cm control error: every object is "
          "transported at 256 ms with the paper's robot count or one more.",
          "Sec. VI, Fig. 12",
          tuple(Expectation(o, (k, k + 1), _P[2], "success")
                for o, k in PAPER_LEAST_ROBOTS.items())),
)

#: Judged from the fitted slope of the formation error against the period (see
#: `robocage.experiments.analysis.formation_error_stats`).
FIG12_CLAIM = Claim(
    "error-grows-with-period",
    "The formation error grows with the length of the control time step (Fig. 12).",
    "Sec. VI, Fig. 12")


def _base(label: str) -> str:
    return label.split(" [", 1)[0]


def _lookup(cells: Mapping[tuple, Cell], obj: str, controller: str, robots: int,
            period: float, noise: float) -> Cell | None:
    return cells.get((obj, controller, robots, round(period, 6), round(noise, 6)))


def _leans(c: Cell) -> str:
    return "success" if (c.rate or 0.0) >= 0.5 else "failure"


def _status(expect: str, found: Sequence[Cell], success_rate: float,
            failure_rate: float) -> str:
    if not found:
        return "untested"
    obs = [c.observed(success_rate, failure_rate) for c in found]
    if expect == "success":
        if "succeeds" in obs:
            return "matched"
        if all(o == "fails" for o in obs):
            return "contradicted"
        return "consistent" if any(_leans(c) == "success" for c in found) else "leans against"
    if all(o == "fails" for o in obs):
        return "matched"
    if "succeeds" in obs:
        return "contradicted"
    return "consistent" if all(_leans(c) == "failure" for c in found) else "leans against"


def combine(statuses: Sequence[str]) -> Verdict:
    """Combine a claim's expectation statuses into its verdict' statuses (see the module docstring).

    Examples
    --------
    >>> str(combine(["matched", "consistent"])), str(combine(["matched", "contradicted"]))
    ('consistent', 'refuted')
    """
    if not statuses or all(s == "untested" for s in statuses):
        return Verdict.UNTESTED
    if "contradicted" in statuses:
        return Verdict.REFUTED
    if all(s == "matched" for s in statuses):
        return Verdict.CONFIRMED
    if all(s in ("matched", "consistent") for s in statuses):
        return Verdict.CONSISTENT
    return Verdict.NOT_ENOUGH_DATA


def evaluate_claim(claim: Claim, cells: Mapping[tuple, Cell], controller: str = "virtual",
                   success_rate: float = SUCCESS_RATE,
                   failure_rate: float = FAILURE_RATE) -> ClaimVerdict:
    """Judge an episode claim under one controller mode.

    ``cells`` are keyed ``(shape_spec, controller, robot_count, period, noise)`` with periods
    and noises rounded to 6 decimals (see
    `robocage.experiments.analysis.success_cells`).
    """
    evidence, statuses = [], []
    for e in claim.expectations:
        found = [c for c in (_lookup(cells, e.shape_spec, controller, k, e.period, e.noise)
                             for k in e.robots) if c is not None and c.n > 0]
        status = _status(e.expect, found, success_rate, failure_rate)
        statuses.append(status)
        evidence.append({"expectation": e.describe(), "expect": e.expect,
                         "cells": [{"robot_count": c.robot_count, "successes": c.successes,
                                    "n": c.n, "rate": c.rate, "interval95": list(c.interval),
                                    "observed": c.observed(success_rate, failure_rate)}
                                   for c in found],
                         "status": status})
    counts = {s: statuses.count(s) for s in dict.fromkeys(statuses)}
    note = (", ".join(f"{n} {s}" for s, n in counts.items()) + f"; a cell succeeds when its "
            f"95% Wilson lower bound is >= {success_rate:g} and fails when the upper bound "
            f"is <= {failure_rate:g}")
    return ClaimVerdict(claim, combine(statuses), tuple(evidence), note, controller)


LEAST_ROBOTS_CLAIM = Claim(
    "least-robots",
    "The least robot counts are 4 (box), 3 (prism), 3 (ball) and 3 (cylinder).",
    "Sec. IV and VI")

TAU_RULE_CLAIM = Claim(
    "tau-max-rule",
    "The paper's rule (least k with an immobilizing formation whose tau_max meets the "
    "requirement) gives the same robot count as the certified rule (least k whose fine-tuned "
    "formation is certified caged with tolerance >= the requirement).",
    "Sec. V-A, Fig. 7 external (a)")


def least_robots_verdict(least_k: Mapping[str, int | None]) -> ClaimVerdict:
    """Compare the paper's least counts with the planner's certified least ``k`` per object.

    Parameters
    ----------
    least_k : dict
        Object label (``"paper:c"`` or ``"paper:c [projection]"``) -> the planner's least
        certified ``k`` (``None`` if planning failed).
    """
    evidence: list[dict[str, Any]] = []
    labels = list(PAPER_LEAST_ROBOTS) + sorted(
        o for o in least_k if o not in PAPER_LEAST_ROBOTS and _base(o) in PAPER_LEAST_ROBOTS)
    for obj in labels:
        paper_k = PAPER_LEAST_ROBOTS[_base(obj)]
        k = least_k.get(obj)
        status = "untested" if k is None else ("matched" if k == paper_k else "contradicted")
        evidence.append({"shape_spec": obj, "paper": paper_k, "certified": k,
                         "status": status})
    return ClaimVerdict(LEAST_ROBOTS_CLAIM, _plan_verdict([e["status"] for e in evidence]),
                        tuple(evidence), "certified k: least k the planner certifies caged "
                        "with tolerance >= the requirement (deterministic, no interval)")


def _plan_verdict(statuses: Sequence[str]) -> Verdict:
    tested = [s for s in statuses if s != "untested"]
    if not tested:
        return Verdict.UNTESTED
    if "contradicted" in tested:
        return Verdict.REFUTED
    return Verdict.CONFIRMED if len(tested) == len(statuses) else Verdict.NOT_ENOUGH_DATA


def _tried_decisions(plan: Mapping[str, Any]) -> tuple[int | None, int | None, list[dict]]:
    """(k by the tau_max-only rule, k by the certified rule, per-k log) from ``plan['tried']``."""
    tried = plan.get("tried") or []
    log = []
    paper_k = cert_k = None
    for entry in tried if isinstance(tried, list) else []:
        if not isinstance(entry, Mapping):
            continue
        # ``robot_count`` since 0.2; ``k`` in plans written by 0.1
        k = entry.get("robot_count", entry.get("k"))
        if not isinstance(k, int) or isinstance(k, bool):
            continue
        paper_ok = _first_bool(entry, ("paper_rule", "paper_ok"))
        cert_ok = _first_bool(entry, ("accepted", "certified_ok"))
        log.append({"robot_count": k, "tau_max": entry.get("tau_max"),
                    "eps_star": entry.get("eps_star", entry.get("tolerance")),
                    "verdict": entry.get("verdict"), "paper_ok": paper_ok,
                    "certified_ok": cert_ok})
        if paper_ok and paper_k is None:
            paper_k = k
        if cert_ok and cert_k is None:
            cert_k = k
    return paper_k, cert_k, log


def _first_bool(entry: Mapping[str, Any], names: Iterable[str]) -> bool | None:
    for n in names:
        if n in entry and isinstance(entry[n], bool):
            return entry[n]
    return None


def tau_rule_verdict(least_plans: Mapping[str, Mapping[str, Any] | None]) -> ClaimVerdict:
    """Compare the tau_max-only decision with the certified one, per object.

    Parameters
    ----------
    least_plans : dict
        Object label -> plan JSON of the least-robot plan (with its ``tried`` log).
    """
    evidence: list[dict[str, Any]] = []
    for obj, plan in least_plans.items():
        if not plan:
            evidence.append({"shape_spec": obj, "paper_rule_k": None, "certified_k": None,
                             "status": "untested", "tried": []})
            continue
        paper_k, cert_k, log = _tried_decisions(plan)
        note = ""
        if cert_k is None or paper_k is None:
            status = "untested"
            if cert_k is not None and log and all(e["paper_ok"] is False for e in log):
                # the search stopped at the certified k while the paper's rule still said no
                status = "contradicted"
                note = f"the paper's rule rejects every k up to {log[-1]['robot_count']}"
        else:
            status = "matched" if paper_k == cert_k else "contradicted"
        evidence.append({"shape_spec": obj, "paper_rule_k": paper_k, "certified_k": cert_k,
                         "status": status, "note": note, "tried": log})
    return ClaimVerdict(TAU_RULE_CLAIM, _plan_verdict([e["status"] for e in evidence]),
                        tuple(evidence), "from the least plan's per-k log ('tried')")


def claim_variant(claim: Claim, label: str) -> Claim | None:
    """Derive the claim for another label of its object (e.g. ``"paper:c [projection]"``).

    ``None`` unless every expectation of ``claim`` is about the base object of ``label``.
    """
    base = _base(label)
    if not claim.expectations or any(e.shape_spec != base for e in claim.expectations):
        return None
    suffix = label[len(base):].strip()
    return Claim(f"{claim.id}@{suffix.strip('[]')}", f"{suffix} {claim.text}", claim.source,
                 tuple(dataclasses.replace(e, shape_spec=label) for e in claim.expectations))


def fig12_verdict(rows: Sequence[Mapping[str, Any]], controller: str) -> ClaimVerdict:
    """Judge `FIG12_CLAIM` from per-object slope fits under one controller.

    Each row (from `robocage.experiments.analysis.formation_error_stats`) gives the
    slope of the max formation error against the period and its 95 % interval. An object
    *matches* when the interval's lower bound is above 0, *contradicts* when the growth
    over the periods tested is shown below ``min_growth`` (interval upper bound times the
    period range), and is ``consistent`` / ``leans against`` otherwise by its estimate.
    A fit with fewer than `FIG12_MIN_N` episodes at some period never matches or
    contradicts (the same evidence standard as a cell).
    """
    evidence, statuses = [], []
    for r in rows:
        if r.get("controller") != controller:
            continue
        slope, ci = r.get("slope"), r.get("slope_ci95")
        few = min((p.get("n", 0) for p in r.get("periods", [])), default=0) < FIG12_MIN_N
        if slope is None or ci is None:
            status = "untested"
        elif few:
            status = "consistent" if slope > 0 else "leans against"
        elif ci[0] > 0:
            status = "matched"
        elif ci[1] * r["period_range"] < r["min_growth"]:
            status = "contradicted"
        else:
            status = "consistent" if slope > 0 else "leans against"
        statuses.append(status)
        evidence.append({"shape_spec": r["shape_spec"], "robot_count": r["robot_count"],
                         "slope": slope, "slope_ci95": ci, "n": r.get("n"),
                         "status": status})
    note = ("slope of the max formation error (m) per second of control period, fitted over "
            f"delivered episodes (>= {FIG12_MIN_N} per period to decide); shown to grow when "
            "its 95% interval is above 0, shown not "
            "to grow when its upper bound gives less than "
            f"{rows[0]['min_growth'] * 1000 if rows else 1:g} mm over the periods tested")
    return ClaimVerdict(FIG12_CLAIM, combine(statuses), tuple(evidence), note, controller)


def evaluate_claims(cells: Mapping[tuple, Cell], least_k: Mapping[str, int | None] | None = None,
                    least_plans: Mapping[str, Mapping[str, Any] | None] | None = None,
                    success_rate: float = SUCCESS_RATE,
                    failure_rate: float = FAILURE_RATE,
                    variants: Sequence[str] = (),
                    controllers: Sequence[str] = CONTROLLERS,
                    fig12: Sequence[Mapping[str, Any]] | None = None,
                    ) -> tuple[ClaimVerdict, ...]:
    """Evaluate every claim: the paper's under each controller, Fig. 12, the plan claims.

    The plan claims are evaluated when plans are given.

    ``variants`` are object labels such as ``"paper:c [projection]"``: each single-object
    claim about their base object is also evaluated on them (id ``"<id>@projection"``).
    Verdicts come claim by claim, one per controller in ``controllers`` order.
    """
    claims = list(PAPER_CLAIMS)
    for label in variants:
        claims += [v for v in (claim_variant(c, label) for c in PAPER_CLAIMS) if v is not None]
    out = [evaluate_claim(c, cells, mode, success_rate, failure_rate)
           for c in claims for mode in controllers]
    if fig12 is not None:
        out += [fig12_verdict(fig12, mode) for mode in controllers]
    if least_k is not None:
        out.append(least_robots_verdict(least_k))
    if least_plans is not None:
        out.append(tau_rule_verdict(least_plans))
    return tuple(out)
