"""The paper's claims (Section VI) as data, and their verdicts from sweep results.

A claim is a list of :class:`Expectation` (object, robot counts, control period, noise,
expected outcome). Each expectation is checked against the success rate of the matching
cell of episodes (:class:`Cell`):

* a cell **succeeds** if its success rate is at least ``success_rate`` (default 0.8),
  **fails** if it is at most ``failure_rate`` (default 0.2), and is **mixed** otherwise;
* an expectation is *matched* when the cell does what the paper says, *contradicted* when it
  does the opposite, and neither when the cell is mixed or missing;
* a claim is ``confirmed`` when every expectation is matched, ``refuted`` when none is
  matched and at least one is contradicted, ``partly`` when some but not all are matched,
  ``uncertain`` when the cells with data are all mixed, and ``untested`` when no
  expectation has data.

Two further claims compare plans, not episodes: the paper's least robot counts
(4, 3, 3, 3) against the planner's certified least ``k``, and the paper's tau_max-only
decision against the certified decision (from each plan's ``tried`` log).

Examples
--------
>>> c = Cell("paper:b", 3, 0.064, 0.01, n=10, successes=9)
>>> c.rate, c.observed()
(0.9, 'succeeds')
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from ..config import PAPER

__all__ = [
    "PAPER_LEAST_ROBOTS",
    "PAPER_OBJECT_NAMES",
    "Cell",
    "Expectation",
    "Claim",
    "ClaimVerdict",
    "PAPER_CLAIMS",
    "evaluate_claim",
    "evaluate_claims",
    "claim_variant",
    "least_robots_verdict",
    "tau_rule_verdict",
    "wilson_interval",
    "SUCCESS_RATE",
    "FAILURE_RATE",
]

#: least robot counts the paper reports for its objects (Section VI, DESIGN.md)
PAPER_LEAST_ROBOTS = {"paper:a": 4, "paper:b": 3, "paper:c": 3, "paper:d": 3}

PAPER_OBJECT_NAMES = {"paper:a": "box (a)", "paper:b": "triangular prism (b)",
                      "paper:c": "ball (c)", "paper:d": "cylinder (d)"}

#: a cell "succeeds" at or above this success rate
SUCCESS_RATE = 0.8
#: a cell "fails" at or below this success rate
FAILURE_RATE = 0.2

_P = PAPER.periods  # (0.064, 0.128, 0.256) s
_NOISE = PAPER.control_noise  # 0.01 m


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for ``z = 1.96``).

    Returns ``(0, 1)`` for ``n = 0``.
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
    """Episodes sharing (object, robots, period, noise).

    Attributes
    ----------
    object : str
    robots : int
    period : float
        Control period (s).
    noise : float
        Control noise (m).
    n : int
        Finished episodes (error rows excluded).
    successes : int
        Delivered episodes.
    errors : int
        Error rows (the episode raised or its worker died): not counted in ``n``.
    outcomes : tuple of (str, int)
        Outcome counts (delivered, escaped, jammed, timeout, unstable).
    """

    object: str
    robots: int
    period: float
    noise: float
    n: int = 0
    successes: int = 0
    errors: int = 0
    outcomes: tuple[tuple[str, int], ...] = ()

    @property
    def rate(self) -> float | None:
        return self.successes / self.n if self.n else None

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.n)

    def observed(self, success_rate: float = SUCCESS_RATE,
                 failure_rate: float = FAILURE_RATE) -> str:
        """``"succeeds"``, ``"fails"``, ``"mixed"`` or ``"no data"``."""
        r = self.rate
        if r is None:
            return "no data"
        if r >= success_rate:
            return "succeeds"
        if r <= failure_rate:
            return "fails"
        return "mixed"

    def to_json(self) -> dict[str, Any]:
        lo, hi = self.interval
        return {"object": self.object, "robots": self.robots, "period": self.period,
                "noise": self.noise, "n": self.n, "successes": self.successes,
                "errors": self.errors, "rate": self.rate, "interval95": [lo, hi],
                "outcomes": dict(self.outcomes), "observed": self.observed()}


@dataclass(frozen=True)
class Expectation:
    """What the paper says one cell does.

    Attributes
    ----------
    object : str
    robots : tuple of int
        Alternatives: the expectation of success holds if any of them succeeds (failure:
        if all of them fail).
    period : float
        Control period (s).
    expect : {"success", "failure"}
    noise : float
        Control noise (m).
    """

    object: str
    robots: tuple[int, ...]
    period: float
    expect: str
    noise: float = _NOISE

    def describe(self) -> str:
        """E.g. ``"ball (c), 3 robots, 128 ms, 1 cm noise"``."""
        k = " or ".join(str(r) for r in self.robots)
        base = _base(self.object)
        name = PAPER_OBJECT_NAMES.get(base, base) + self.object[len(base):]
        return (f"{name}, {k} robots, "
                f"{self.period * 1000:.0f} ms, {self.noise * 100:g} cm noise")

    def to_json(self) -> dict[str, Any]:
        return {"object": self.object, "robots": list(self.robots), "period": self.period,
                "noise": self.noise, "expect": self.expect}


@dataclass(frozen=True)
class Claim:
    """One statement of the paper, checkable against episode cells."""

    id: str
    text: str
    source: str
    expectations: tuple[Expectation, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "text": self.text, "source": self.source,
                "expectations": [e.to_json() for e in self.expectations]}


@dataclass(frozen=True)
class ClaimVerdict:
    """The verdict of one claim, with the evidence per expectation.

    Attributes
    ----------
    claim : Claim
    verdict : {"confirmed", "refuted", "partly", "uncertain", "untested"}
    evidence : tuple of dict
        One per expectation (or per object for the plan claims): what was expected, what
        was observed, with counts.
    note : str
        How the verdict was reached (thresholds, missing cells).
    """

    claim: Claim
    verdict: str
    evidence: tuple[dict, ...] = ()
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"claim": self.claim.to_json(), "verdict": self.verdict,
                "evidence": list(self.evidence), "note": self.note}


def _exp(obj: str, robots, periods, expect: str) -> tuple[Expectation, ...]:
    robots = (robots,) if isinstance(robots, int) else tuple(robots)
    return tuple(Expectation(obj, robots, p, expect) for p in periods)


#: The claims of Section VI that episodes can check (DESIGN.md list).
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


def _lookup(cells: Mapping[tuple, Cell], obj: str, robots: int, period: float,
            noise: float) -> Cell | None:
    return cells.get((obj, robots, round(period, 6), round(noise, 6)))


def evaluate_claim(claim: Claim, cells: Mapping[tuple, Cell],
                   success_rate: float = SUCCESS_RATE,
                   failure_rate: float = FAILURE_RATE) -> ClaimVerdict:
    """Verdict of an episode claim from cells keyed ``(object, robots, period, noise)``.

    Keys use periods and noises rounded to 6 decimals (see
    :func:`robocage.experiments.report.success_cells`).
    """
    evidence = []
    matched = contradicted = tested = 0
    for e in claim.expectations:
        found = [c for c in (_lookup(cells, e.object, k, e.period, e.noise) for k in e.robots)
                 if c is not None and c.n > 0]
        obs = [c.observed(success_rate, failure_rate) for c in found]
        if not found:
            status = "untested"
        elif e.expect == "success":
            status = ("matched" if "succeeds" in obs else
                      "contradicted" if all(o == "fails" for o in obs) else "unclear")
        else:
            status = ("matched" if all(o == "fails" for o in obs) else
                      "contradicted" if "succeeds" in obs else "unclear")
        tested += bool(found)
        matched += status == "matched"
        contradicted += status == "contradicted"
        evidence.append({"expectation": e.describe(), "expect": e.expect,
                         "cells": [{"robots": c.robots, "successes": c.successes, "n": c.n,
                                    "rate": c.rate, "observed": c.observed(success_rate,
                                                                           failure_rate)}
                                   for c in found],
                         "status": status})
    total = len(claim.expectations)
    if tested == 0:
        verdict = "untested"
    elif matched == total:
        verdict = "confirmed"
    elif matched == 0 and contradicted > 0:
        verdict = "refuted"
    elif matched == 0:
        verdict = "uncertain"  # only mixed cells: neither success nor failure shown
    else:
        verdict = "partly"
    note = (f"{matched} of {total} expectation(s) matched, {contradicted} contradicted, "
            f"{total - tested} without data; a cell succeeds at success rate >= "
            f"{success_rate:g} and fails at <= {failure_rate:g}")
    return ClaimVerdict(claim, verdict, tuple(evidence), note)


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


def _verdict_from(statuses: Sequence[str]) -> str:
    tested = [s for s in statuses if s != "untested"]
    if not tested:
        return "untested"
    if len(tested) == len(statuses) and all(s == "matched" for s in tested):
        return "confirmed"
    if all(s == "contradicted" for s in tested):
        return "refuted"
    return "partly"


def _base(label: str) -> str:
    return label.split(" [", 1)[0]


def least_robots_verdict(least_k: Mapping[str, int | None]) -> ClaimVerdict:
    """Compare the paper's least counts with the planner's certified least ``k`` per object.

    Parameters
    ----------
    least_k : dict
        Object label (``"paper:c"`` or ``"paper:c [projection]"``) -> the planner's least
        certified ``k`` (``None`` if planning failed).
    """
    evidence = []
    labels = [o for o in PAPER_LEAST_ROBOTS] + sorted(
        o for o in least_k if o not in PAPER_LEAST_ROBOTS and _base(o) in PAPER_LEAST_ROBOTS)
    for obj in labels:
        paper_k = PAPER_LEAST_ROBOTS[_base(obj)]
        k = least_k.get(obj)
        status = "untested" if k is None else ("matched" if k == paper_k else "contradicted")
        evidence.append({"object": obj, "paper": paper_k, "certified": k, "status": status})
    return ClaimVerdict(LEAST_ROBOTS_CLAIM, _verdict_from([e["status"] for e in evidence]),
                        tuple(evidence), "certified k: least k the planner certifies caged "
                        "with tolerance >= the requirement")


def _tried_decisions(plan: Mapping[str, Any]) -> tuple[int | None, int | None, list[dict]]:
    """(k by the tau_max-only rule, k by the certified rule, per-k log) from ``plan['tried']``."""
    tried = plan.get("tried") or []
    log = []
    paper_k = cert_k = None
    for entry in tried:
        if not isinstance(entry, Mapping) or "k" not in entry:
            continue
        k = entry["k"]
        paper_ok = _first_bool(entry, ("paper_rule", "paper_ok"))
        cert_ok = _first_bool(entry, ("accepted", "certified_ok"))
        log.append({"k": k, "tau_max": entry.get("tau_max"), "tolerance": entry.get("tolerance"),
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
        Object spec -> plan JSON of the least-robot plan (with its ``tried`` log).
    """
    evidence = []
    for obj, plan in least_plans.items():
        if not plan:
            evidence.append({"object": obj, "paper_rule_k": None, "certified_k": None,
                             "status": "untested", "tried": []})
            continue
        paper_k, cert_k, log = _tried_decisions(plan)
        note = ""
        if cert_k is None or paper_k is None:
            status = "untested"
            if cert_k is not None and log and all(e["paper_ok"] is False for e in log):
                # the search stopped at the certified k while the paper's rule still said
                # no: the paper's rule needs more robots than the certified one
                status = "contradicted"
                note = f"the paper's rule rejects every k up to {log[-1]['k']}"
        else:
            status = "matched" if paper_k == cert_k else "contradicted"
        evidence.append({"object": obj, "paper_rule_k": paper_k, "certified_k": cert_k,
                         "status": status, "note": note, "tried": log})
    return ClaimVerdict(TAU_RULE_CLAIM, _verdict_from([e["status"] for e in evidence]),
                        tuple(evidence), "from the least plan's per-k log ('tried')")


def claim_variant(claim: Claim, label: str) -> Claim | None:
    """The claim for another label of its object (e.g. ``"paper:c [projection]"``).

    ``None`` unless every expectation of ``claim`` is about the base object of ``label``.
    """
    base = _base(label)
    if not claim.expectations or any(e.object != base for e in claim.expectations):
        return None
    suffix = label[len(base):].strip()
    return Claim(f"{claim.id}@{suffix.strip('[]')}", f"{suffix} {claim.text}", claim.source,
                 tuple(dataclasses.replace(e, object=label) for e in claim.expectations))


def evaluate_claims(cells: Mapping[tuple, Cell], least_k: Mapping[str, int | None] | None = None,
                    least_plans: Mapping[str, Mapping[str, Any] | None] | None = None,
                    success_rate: float = SUCCESS_RATE,
                    failure_rate: float = FAILURE_RATE,
                    variants: Sequence[str] = ()) -> tuple[ClaimVerdict, ...]:
    """Verdicts of :data:`PAPER_CLAIMS` plus the two plan claims (when plans are given).

    ``variants`` are object labels such as ``"paper:c [projection]"``: each single-object
    claim about their base object is also evaluated on them (id ``"<id>@projection"``).
    """
    claims = list(PAPER_CLAIMS)
    for label in variants:
        claims += [v for v in (claim_variant(c, label) for c in PAPER_CLAIMS) if v is not None]
    out = [evaluate_claim(c, cells, success_rate, failure_rate) for c in claims]
    if least_k is not None:
        out.append(least_robots_verdict(least_k))
    if least_plans is not None:
        out.append(tau_rule_verdict(least_plans))
    return tuple(out)
