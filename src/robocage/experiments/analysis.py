"""The experiment's statistics: success cells, claim verdicts, eps*, Fig. 12, escape kinds.

`analyze` turns a results file (`ResultSet`) into an
`Analysis`: plain numbers, no figures and no files (see
`robocage.experiments.report` for those, and `robocage.viz.report` for the
drawings, which receive these numbers).

What the numbers are:

* a success rate is delivered / finished episodes of a cell (object x controller x robot
  count x period x noise); error rows are counted apart, never as failures, and every rate
  carries its 95 % Wilson interval;
* ``eps_star`` is the plan's certified tolerance (m): the cage provably holds with every
  robot radius shrunk by eps. When it reached the robot radius it is the cap of that test,
  not a measured limit (``eps_star_capped``), and is printed ``>= r (cap of the test)``;
* the formation error is the episode's ``max_formation_error`` (m; and
  ``mean_formation_error`` when the rows carry it): the residual of each robot against the
  best rigid placement of the planned formation;
* rows that cannot be read (a truncated or garbage line) and rows whose fields have the wrong
  types (an ``outcome`` that is not a string, a ``spec`` that is not an object, ...) are
  skipped and counted; they never stop the report.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._json import SCHEMA_VERSION, plain
from .._result import ResultMixin, as_axes
from ..config import EPISODE_DEFAULTS
from .claims import (
    CONTROLLERS,
    FAILURE_RATE,
    PAPER_LEAST_ROBOTS,
    SUCCESS_RATE,
    Cell,
    ClaimVerdict,
    evaluate_claims,
)
from .rows import (
    as_mapping,
    base_label,
    display_name,
    episode_fields,
    eps_text,
    first_of,
    fmt,
    is_capped,
    object_label,
    plan_label,
    plan_ok,
    plan_summary,
    round6,
    success_cells,
    valid_episodes,
)
from .sweep import ResultSet, load_results

__all__ = [
    "display_name",
    "eps_text",
    "fmt",
    "plan_summary",
    "valid_episodes",
    "EpsRow",
    "Analysis",
    "success_cells",
    "eps_analysis",
    "formation_error_stats",
    "fit_slope",
    "episode_fields",
    "object_label",
    "is_capped",
    "analyze",
    "tipping_check",
    "tipping_analysis",
]

#: growth of the formation error (m) over the periods tested below which "error grows with
#: the time step" is refuted
FIG12_MIN_GROWTH = 0.001

@dataclass(frozen=True)
class EpsRow:
    """Certified eps* against the measured max formation error, per (object, controller, k).

    Attributes
    ----------
    shape_spec, controller : str
    robot_count : int
    eps_star : float or None
        eps* of the plan (m).
    eps_star_capped : bool
        eps* reached the robot radius: the cap of the test (printed ``>= r``).
    delivered, failed : int
        Finished episodes by outcome (failed = escaped, jammed, timeout or unstable).
    escaped, escaped_planar : int
        Escapes, and those through a gap between robots (the kind eps* is about).
    delivered_max_error, failed_min_error : float or None
        Largest error (m) among deliveries, smallest among failures.
    failed_within_eps : int
        Failures whose error stayed within eps*.
    planar_within_eps : int
        Planar escapes (through a gap between robots) whose error stayed within eps*: the
        failures eps* is about (a finding to investigate).
    delivered_beyond_eps : int
        Deliveries whose error exceeded eps* (eps* is sufficient, not necessary).
    eps_accuracy : float or None
        Fraction of episodes for which "error <= eps*" equals "delivered".
    best_threshold, best_accuracy : float or None
        The error threshold (m) that best separates deliveries from failures, and its
        accuracy (``None`` without both outcomes).
    failed_within_eps_keys : tuple of str
    """

    shape_spec: str
    controller: str
    robot_count: int
    eps_star: float | None
    eps_star_capped: bool
    delivered: int
    failed: int
    escaped: int
    escaped_planar: int
    delivered_max_error: float | None
    failed_min_error: float | None
    failed_within_eps: int
    planar_within_eps: int
    delivered_beyond_eps: int
    eps_accuracy: float | None
    best_threshold: float | None
    best_accuracy: float | None
    failed_within_eps_keys: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (vocabulary names)."""
        d = dataclasses.asdict(self)
        d["failed_within_eps_keys"] = list(self.failed_within_eps_keys)
        return d


def best_split(errors: Sequence[float], success: Sequence[bool]) -> tuple[float | None, float | None]:
    """Threshold t maximizing the accuracy of (error <= t) == success (ties: smallest t)."""
    if not errors or all(success) or not any(success):
        return None, None
    order = np.argsort(errors, kind="stable")
    e = np.asarray(errors, dtype=float)[order]
    s = np.asarray(success, dtype=bool)[order]
    n = len(e)
    cum_s = np.concatenate([[0], np.cumsum(s)])
    cum_f = np.concatenate([[0], np.cumsum(~s)])
    total_f = int((~s).sum())
    best_acc, best_t = -1, 0.0
    for i in range(n + 1):
        if 0 < i < n and e[i] == e[i - 1]:
            continue
        hits = int(cum_s[i] + (total_f - cum_f[i]))
        if hits > best_acc:
            best_acc = hits
            best_t = (float(e[0]) / 2 if i == 0 else float(e[-1]) if i == n
                      else float(e[i - 1] + e[i]) / 2)
    return best_t, best_acc / n


def eps_analysis(episodes: Iterable[Mapping[str, Any]],
                 eps_stars: Mapping[tuple[str, int], float | None] | None = None,
                 robot_radius: float = 0.15,
                 capped: Mapping[tuple[str, int], bool] | None = None) -> tuple[EpsRow, ...]:
    """Compare each plan's eps* with the measured max formation error of its episodes.

    Parameters
    ----------
    episodes : iterable of dict
        Episode rows or their `episode_fields` (error and malformed rows are ignored).
    eps_stars : dict, optional
        ``(shape_spec, robot_count) -> eps*`` (m); default: the eps* the episodes report.
    robot_radius : float
        Robot radius (m): eps* at the radius is the cap of the test.
    capped : dict, optional
        ``(shape_spec, robot_count) -> eps_star_capped`` from the plans.
    """
    groups: dict[tuple[str, str, int], list[dict]] = defaultdict(list)
    for row in episodes:
        f = dict(row) if "spec" not in row and "outcome" in row else episode_fields(row)
        if f is not None and f["status"] == "ok":
            groups[(f["shape_spec"], f["controller"], f["robot_count"])].append(f)
    out = []
    for key in sorted(groups):
        fs = groups[key]
        tol = (eps_stars or {}).get((key[0], key[2]))
        if tol is None:
            tols = [f["eps_star"] for f in fs if f["eps_star"] is not None]
            tol = tols[0] if tols else None
        errs = [(f["max_formation_error"], bool(f["success"])) for f in fs
                if f["max_formation_error"] is not None]
        d_err = [e for e, s in errs if s]
        f_err = [e for e, s in errs if not s]
        within = tuple(f["key"] for f in fs if not f["success"] and tol is not None
                       and f["max_formation_error"] is not None
                       and f["max_formation_error"] <= tol)
        acc = (None if tol is None or not errs else
               sum(1 for e, s in errs if (e <= tol) == s) / len(errs))
        bt, ba = best_split([e for e, _ in errs], [s for _, s in errs])
        out.append(EpsRow(
            shape_spec=key[0], controller=key[1], robot_count=key[2], eps_star=tol,
            eps_star_capped=is_capped(tol, robot_radius, (capped or {}).get((key[0], key[2]))),
            delivered=sum(1 for f in fs if f["success"]),
            failed=sum(1 for f in fs if not f["success"]),
            escaped=sum(1 for f in fs if f["outcome"] == "escaped"),
            escaped_planar=sum(1 for f in fs if f["escape_kind"] == "planar"),
            delivered_max_error=max(d_err) if d_err else None,
            failed_min_error=min(f_err) if f_err else None,
            failed_within_eps=len(within),
            planar_within_eps=sum(1 for f in fs if f["escape_kind"] == "planar"
                                  and tol is not None and f["max_formation_error"] is not None
                                  and f["max_formation_error"] <= tol),
            delivered_beyond_eps=sum(1 for e in d_err if tol is not None and e > tol),
            eps_accuracy=acc, best_threshold=bt, best_accuracy=ba,
            failed_within_eps_keys=within))
    return tuple(out)


def fit_slope(x: Sequence[float], y: Sequence[float]) -> tuple[float, tuple[float, float]] | None:
    """Least-squares slope of ``y`` on ``x`` and its 95 % interval (Student t, n - 2 dof).

    ``None`` with fewer than 3 points or fewer than 2 distinct ``x``.

    Examples
    --------
    >>> b, (lo, hi) = fit_slope([0.064, 0.128, 0.256], [0.01, 0.02, 0.04])
    >>> round(b, 6), round(lo, 6), round(hi, 6)
    (0.15625, 0.15625, 0.15625)
    """
    from scipy import stats

    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = len(xa)
    if n < 3 or len(set(xa.tolist())) < 2:
        return None
    xm = xa.mean()
    sxx = float(((xa - xm) ** 2).sum())
    b = float(((xa - xm) * (ya - ya.mean())).sum() / sxx)
    resid = ya - (ya.mean() + b * (xa - xm))
    se = math.sqrt(float((resid ** 2).sum()) / (n - 2) / sxx)
    t = float(stats.t.ppf(0.975, n - 2))
    return b, (b - t * se, b + t * se)


def formation_error_stats(episodes: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Tabulate the Fig. 12 analogue: formation error against the control period.

    One row per (object, controller, robot count, noise) over its delivered episodes: per
    period the episode count and the mean of ``max_formation_error`` and of
    ``mean_formation_error`` (m), plus the fitted slope (m/s) of the max error against the
    period with its 95 % interval. Escaped episodes are left out (their error is the
    escape, not the control).
    """
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in episodes:
        f = dict(row) if "spec" not in row and "outcome" in row else episode_fields(row)
        if f is not None and f["success"] and f["max_formation_error"] is not None:
            groups[(f["shape_spec"], f["controller"], f["robot_count"], round6(f["noise"]))
                   ].append(f)
    out = []
    for key in sorted(groups):
        fs = groups[key]
        periods = sorted({round6(f["period"]) for f in fs})
        per = []
        for p in periods:
            at = [f for f in fs if round6(f["period"]) == p]
            means = [f["mean_formation_error"] for f in at if f["mean_formation_error"] is not None]
            per.append({"period": p, "n": len(at),
                        "max_error_mean": float(np.mean([f["max_formation_error"] for f in at])),
                        "max_error_max": float(max(f["max_formation_error"] for f in at)),
                        "mean_error_mean": float(np.mean(means)) if means else None})
        fit = fit_slope([f["period"] for f in fs], [f["max_formation_error"] for f in fs])
        out.append({"shape_spec": key[0], "controller": key[1], "robot_count": key[2],
                    "noise": key[3], "n": len(fs), "periods": per,
                    "slope": None if fit is None else fit[0],
                    "slope_ci95": None if fit is None else list(fit[1]),
                    "period_range": (periods[-1] - periods[0]) if periods else 0.0,
                    "min_growth": FIG12_MIN_GROWTH})
    return out


def tipping_check(prediction: Mapping[str, Any] | None, tipped: int, episodes: int) -> tuple[str, str | None]:
    """Compare a quasi-static tipping prediction with the simulation's ``tipped`` outcomes.

    Parameters
    ----------
    prediction : mapping or None
        `robocage.tipping.TippingPrediction.to_json` (``verdict``, ``critical_slope`` ...).
    tipped, episodes : int
        Finished episodes of the object, and how many of them tipped over.

    Returns
    -------
    agreement : str
        ``agrees`` (predicted stable or rolls, none tipped; predicted tips, some tipped),
        ``consistent`` (``may tip``: either outcome), ``disagrees``, or ``no prediction`` /
        ``no episodes``.
    finding : str or None
        One line when they disagree.

    Examples
    --------
    >>> tipping_check({"verdict": "stable", "critical_slope": 0.9}, 2, 10)[0]
    'disagrees'
    """
    if not prediction or not isinstance(prediction.get("verdict"), str):
        return "no prediction", None
    if episodes <= 0:
        return "no episodes", None
    v = prediction["verdict"]
    crit = prediction.get("critical_slope")
    crit_t = f"{crit:.3f} rad" if isinstance(crit, (int, float)) and crit < 0.5 * math.pi - 1e-12 else "never"
    if v == "may tip":
        return "consistent", None
    if v in ("stable", "rolls"):
        if tipped == 0:
            return "agrees", None
        return "disagrees", (f"predicted {v} (critical slope {crit_t}) but {tipped}/{episodes} "
                             "episodes tipped over: the quasi-static check missed a dynamic push")
    if tipped > 0:
        return "agrees", None
    return "disagrees", (f"predicted to tip (critical slope {crit_t}) but none of {episodes} "
                         "episodes tipped over: the check is conservative here")


def tipping_analysis(fields: Iterable[Mapping[str, Any]], predictions: Mapping[str, Any]) -> tuple[dict, ...]:
    """Per object: the tipping prediction next to the simulation's ``tipped`` outcomes.

    ``fields``: `valid_episodes` rows; ``predictions``: object label -> the plan's
    ``tipping`` JSON (None when it does not apply). Rows: ``shape_spec``, ``prediction``
    (verdict), ``critical_slope`` and ``critical_slope_worst`` (rad), ``slope`` (rad),
    ``episodes``, ``tipped``, ``agreement`` and ``finding`` (`tipping_check`).
    """
    n: Counter = Counter()
    tipped: Counter = Counter()
    for f in fields:
        if f.get("status") == "ok":
            n[f["shape_spec"]] += 1
            tipped[f["shape_spec"]] += bool(f.get("tipped"))
    out = []
    for obj in sorted(set(n) | set(predictions)):
        pred = as_mapping(predictions.get(obj))
        agreement, finding = tipping_check(pred or None, tipped[obj], n[obj])
        out.append({"shape_spec": obj, "prediction": pred.get("verdict"),
                    "critical_slope": pred.get("critical_slope"),
                    "critical_slope_worst": pred.get("critical_slope_worst"),
                    "slope": pred.get("slope"), "episodes": n[obj], "tipped": tipped[obj],
                    "agreement": agreement, "finding": finding})
    return tuple(out)


def _skipped_lines(rs: ResultSet) -> int:
    """Unreadable lines of the file (``skipped_lines``; ``dropped`` in older result sets)."""
    n = getattr(rs, "skipped_lines", None)
    return int(n if n is not None else getattr(rs, "dropped", 0))


def _versions(rs: ResultSet) -> dict[str, int]:
    """How many rows carry each version record (``"unrecorded"``: rows without one)."""
    c: Counter = Counter()
    for row in (*rs.episodes, *rs.plans):
        v = row.get("versions") if isinstance(row, Mapping) else None
        if isinstance(v, Mapping) and v:
            c[", ".join(f"{k}={v[k]}" for k in sorted(v))] += 1
        else:
            c["unrecorded"] += 1
    return dict(sorted(c.items()))


@dataclass(frozen=True)
class Analysis(ResultMixin):
    """Everything the report states, as numbers (no figures, no files).

    Attributes
    ----------
    title : str
    counts : dict
        episodes, ok, errors, plans, ``skipped_lines`` (unreadable: truncated or not JSON),
        ``skipped_rows`` (well-formed JSON with wrong field types) and ``duplicate_rows``
        (rows repeating the key of an earlier final row, ignored by the results reader).
    table : tuple of Cell
        Cells of every grid but the heatmap.
    verdicts : tuple of ClaimVerdict
        Claim by claim, one verdict per controller mode.
    eps : tuple of EpsRow
    least_k : dict
        Object label -> the planner's least certified k (None if planning failed).
    plans : tuple of dict
        Summary per plan row (vocabulary names).
    heatmap : dict or None
        ``shape_spec``, ``periods``, ``noises`` and panels of success rates.
    errors : tuple of dict
        Error rows (key, message).
    fig12 : tuple of dict
        `formation_error_stats` rows.
    controllers : tuple of str
        Controller modes present in the results (at least ``virtual``).
    skipped : tuple of dict
        Skipped malformed rows (key, reason), the first 50.
    versions : dict
        Version record -> number of rows carrying it.
    thresholds : tuple of float
        (success rate, failure rate) the Wilson bounds must clear.
    robot_radius : float
        Robot radius (m) of the sweep (eps* cannot exceed it).
    tipping : tuple of dict
        Per object, the plans' tipping prediction against the ``tipped`` episodes
        (`tipping_analysis`).
    """

    title: str
    counts: dict
    table: tuple[Cell, ...]
    verdicts: tuple[ClaimVerdict, ...]
    eps: tuple[EpsRow, ...]
    least_k: dict
    plans: tuple[dict, ...]
    heatmap: dict | None
    errors: tuple[dict, ...]
    fig12: tuple[dict, ...] = ()
    controllers: tuple[str, ...] = ("virtual",)
    skipped: tuple[dict, ...] = ()
    versions: dict = dataclasses.field(default_factory=dict)
    thresholds: tuple[float, float] = (SUCCESS_RATE, FAILURE_RATE)
    robot_radius: float = 0.15
    tipping: tuple[dict, ...] = ()

    def __repr__(self) -> str:
        c = self.counts
        return (f"Analysis({self.title!r}, {c.get('episodes')} episodes, {len(self.table)} "
                f"cells, {len(self.verdicts)} verdicts)")

    def verdict(self, claim_id: str, controller: str | None = "virtual") -> str:
        """Return the verdict string of a claim under a controller (``None``: plan claims)."""
        for v in self.verdicts:
            if v.claim.id == claim_id and (v.controller is None or v.controller == controller):
                return str(v.verdict)
        raise KeyError(claim_id)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (vocabulary names) with ``schema_version``."""
        return plain({"schema_version": SCHEMA_VERSION, "title": self.title,
                      "counts": self.counts, "controllers": list(self.controllers),
                      "table": [c.to_json() for c in self.table],
                      "verdicts": [v.to_json() for v in self.verdicts],
                      "eps": [e.to_json() for e in self.eps], "least_k": self.least_k,
                      "plans": list(self.plans), "heatmap": self.heatmap,
                      "fig12": list(self.fig12), "errors": list(self.errors),
                      "skipped": list(self.skipped), "versions": self.versions,
                      "thresholds": list(self.thresholds), "robot_radius": self.robot_radius,
                      "tipping": list(self.tipping)})

    def plot(self, ax: Any = None, **kw: Any) -> Any:
        """Draw the success-rate table (`robocage.viz.report.plot_success`)."""
        from ..viz.report import plot_success

        out = plot_success(list(self.table), ax=ax, **kw)
        return ax if ax is not None else as_axes(out)


def _grid_controllers(grid: Mapping[str, Any]) -> set[str]:
    """Return the controller modes a grid ran.

    Its ``controllers`` axis, its defaults' ``controller``, else the configuration's
    (``_controllers`` / ``_controller``, set by `analyze`), else ``virtual`` (what
    every file before the leader mode ran).
    """
    ctl = (grid.get("controllers") or (grid.get("defaults") or {}).get("controller")
           or grid.get("_controllers") or grid.get("_controller") or "virtual")
    return {ctl} if isinstance(ctl, str) else {str(c) for c in ctl}


def _in_grid(f: Mapping[str, Any], grid: Mapping[str, Any],
             least_k: Mapping[str, int | None], mode: str = "band") -> bool:
    mode = (grid.get("defaults") or {}).get("planar_mode", mode)
    try:
        if f["shape_spec"] not in {object_label(o, mode) for o in grid["objects"]}:
            return False
        if f["controller"] not in _grid_controllers(grid):
            return False
        if "robots" in grid:
            ks = {resolve_label(lab, f["shape_spec"], least_k) for lab in grid["robots"]}
            if f["robot_count"] not in ks:
                return False
        return (round6(f["period"]) in {round6(p) for p in grid["periods"]}
                and round6(f["noise"]) in {round6(p) for p in grid["noises"]}
                and f["seed"] in set(grid["seeds"]))
    except (KeyError, TypeError, ValueError):
        return False


def resolve_label(label: Any, obj: str, least_k: Mapping[str, int | None]) -> int | None:
    """Robot count of a grid label (``"least+1"``, ``"paper"``, ``4``) for ``obj``."""
    if isinstance(label, int):
        return label
    base, _, plus = str(label).partition("+")
    extra = int(plus) if plus.isdigit() else 0
    k = least_k.get(obj) if base == "least" else PAPER_LEAST_ROBOTS.get(base_label(obj))
    return None if k is None else k + extra


def _heatmap(fields: Sequence[Mapping[str, Any]], grid: Mapping[str, Any],
             least_k: Mapping[str, int | None], mode: str = "band") -> dict | None:
    try:
        obj = object_label(grid["objects"][0], (grid.get("defaults") or {}).get("planar_mode",
                                                                                  mode))
        sub = {**grid, "objects": [grid["objects"][0]]}
        periods = sorted({round6(p) for p in grid["periods"]})
        noises = sorted({round6(p) for p in grid["noises"]})
    except (KeyError, TypeError, IndexError, ValueError):
        return None
    cells = success_cells([f for f in fields if _in_grid(f, sub, least_k, mode)])
    if not cells:
        return None
    wanted = {resolve_label(lab, obj, least_k) for lab in grid.get("robots", [])}
    ks = sorted({c.robot_count for c in cells.values()} & wanted) or sorted(
        {c.robot_count for c in cells.values()})
    panels = []
    for ctl in sorted({c.controller for c in cells.values()}, key=_ctl_order):
        for k in ks:
            rates: list[list[float | None]] = [[None] * len(periods) for _ in noises]
            counts = [[""] * len(periods) for _ in noises]
            for i, nz in enumerate(noises):
                for j, p in enumerate(periods):
                    c = cells.get((obj, ctl, k, p, nz))
                    if c is not None and c.n:
                        rates[i][j] = c.rate
                        counts[i][j] = f"{c.successes}/{c.n}"
            panels.append({"robot_count": k, "controller": ctl, "rates": rates,
                           "counts": counts})
    return {"shape_spec": obj, "periods": periods, "noises": noises, "panels": panels}


def _fig12_claim_rows(fig12: Sequence[dict], least_k: Mapping[str, int | None]) -> list[dict]:
    """Select the rows the Fig. 12 claim is judged on.

    Each object's least k, band-mode labels only (a planar-mode variant such as
    ``paper:c [projection]`` is another experiment).
    """
    rows = [r for r in fig12 if r["shape_spec"] == base_label(r["shape_spec"])]
    least = [r for r in rows if least_k.get(r["shape_spec"]) == r["robot_count"]]
    return least or rows


def _ctl_order(c: str) -> tuple[int, str]:
    return (CONTROLLERS.index(c) if c in CONTROLLERS else len(CONTROLLERS), c)


def analyze(results: ResultSet | str | os.PathLike, success_rate: float = SUCCESS_RATE,
            failure_rate: float = FAILURE_RATE) -> Analysis:
    """Compute the report's numbers from a results file or `ResultSet`."""
    rs = results if isinstance(results, ResultSet) else load_results(results)
    cfg = as_mapping(rs.config)
    defaults = as_mapping(cfg.get("defaults"))
    mode = EPISODE_DEFAULTS.get(defaults, "planar_mode")
    radius = float(EPISODE_DEFAULTS.get(defaults, "robot_radius"))
    top = {"_controllers": cfg.get("controllers"), "_controller": defaults.get("controller")}
    grids = {g["name"]: {**top, **g} for g in cfg.get("grids", [])
             if isinstance(g, Mapping) and "name" in g}
    table_grids = [g for name, g in grids.items() if name != "heatmap"]
    fields, skipped = valid_episodes(rs.episodes)
    good_plans = [p for p in rs.plans if plan_ok(p)]
    skipped += [{"key": p.get("key") if isinstance(p, Mapping) else None,
                 "reason": "malformed plan row"} for p in rs.plans
                if isinstance(p, Mapping) and p.get("status") == "ok" and not plan_ok(p)]
    least_k: dict[str, int | None] = {}
    least_plans: dict[str, dict | None] = {}
    predictions: dict[str, Any] = {}
    for p in good_plans:  # the prediction depends on the object only (any of its plans)
        tip = as_mapping(p.get("plan")).get("tipping")
        if isinstance(tip, Mapping):
            predictions.setdefault(plan_label(p, mode), dict(tip))
    for p in rs.plans:
        if isinstance(p, Mapping) and p.get("request") == "least" and isinstance(
                first_of(p, "shape_spec", "object"), str):
            lab = plan_label(p, mode)
            least_k[lab] = first_of(p, "robot_count", "k") if plan_ok(p) else None
            least_plans[lab] = p["plan"] if plan_ok(p) else None
    table_names = {g["name"] for g in table_grids}
    main = ([f for f in fields if f["grid"] in table_names
             or any(_in_grid(f, g, least_k, mode) for g in table_grids)]
            if table_grids else fields)
    table = tuple(success_cells(main).values())
    all_cells = success_cells(fields)
    controllers = tuple(sorted({"virtual", *(f["controller"] for f in fields)}, key=_ctl_order))
    fig12 = formation_error_stats(main)
    paper_least = {o: k for o, k in least_k.items() if base_label(o) in PAPER_LEAST_ROBOTS}
    paper_plans = {o: p for o, p in least_plans.items() if base_label(o) in PAPER_LEAST_ROBOTS}
    verdicts = evaluate_claims(
        all_cells, paper_least or None, paper_plans or None, success_rate=success_rate,
        failure_rate=failure_rate, controllers=controllers,
        variants=sorted({c.shape_spec for c in all_cells.values()
                         if c.shape_spec != base_label(c.shape_spec)}),
        fig12=_fig12_claim_rows(fig12, least_k))
    eps_stars, capped = {}, {}
    for p in good_plans:
        s = plan_summary(p, mode, radius)
        eps_stars[(s["shape_spec"], s["robot_count"])] = s["eps_star"]
        capped[(s["shape_spec"], s["robot_count"])] = s["eps_star_capped"]
    eps = eps_analysis(fields, eps_stars, radius, capped)
    heat = _heatmap(fields, grids["heatmap"], least_k, mode) if "heatmap" in grids else None
    errors = tuple({"key": f["key"], "error": f["error"]} for f in fields if f["status"] != "ok")
    counts = {"episodes": len(rs.episodes), "ok": sum(f["status"] == "ok" for f in fields),
              "errors": len(errors), "plans": len(rs.plans),
              "skipped_lines": _skipped_lines(rs),
              "duplicate_rows": int(getattr(rs, "duplicate_rows", 0)),
              "skipped_rows": len(skipped)}
    name = cfg.get("name") if isinstance(cfg.get("name"), str) else Path(rs.path).stem
    return Analysis(title=f"robocage report: {name}", counts=counts, table=table,
                    verdicts=verdicts, eps=eps, least_k=least_k,
                    plans=tuple(plan_summary(p, mode, radius) for p in rs.plans
                                if isinstance(p, Mapping)),
                    heatmap=heat, errors=errors, fig12=tuple(fig12), controllers=controllers,
                    skipped=tuple(skipped[:50]), versions=_versions(rs),
                    thresholds=(success_rate, failure_rate), robot_radius=radius,
                    tipping=tipping_analysis(fields, predictions))
