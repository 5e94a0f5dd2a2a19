"""The experiment report: success-rate table, claim verdicts, eps* analysis, figures.

:func:`analyze` turns a results file (:class:`~robocage.experiments.sweep.ResultSet`) into an
:class:`Analysis` (plain numbers, no figures); :func:`build_report` writes

* ``report.html``: one self-contained page (figures embedded as base64 PNG),
* ``report.md``: a Markdown summary (figures linked from ``figures/``),
* ``results.jsonl`` (the raw rows, copied if they live elsewhere) and ``results.csv``
  (one flat line per episode, without time series),
* ``analysis.json``: the :class:`Analysis` as JSON.

Grids: a grid named ``heatmap`` (in the results' ``meta`` row) is drawn as the success
heatmap over control period x noise of its first object, one panel per robot count; every
other grid feeds the success table. Objects planned with a planar mode other than ``band``
are labelled ``"paper:c [projection]"`` and get their own rows and claim variants.

What the numbers are: a success rate is delivered / finished episodes of a cell (error rows
are listed apart, not counted as failures); ``eps*`` is the plan's certified tolerance (the
planner's sound sufficient test: the cage holds with every robot radius shrunk by eps);
the measured error is the episode's ``max_formation_error`` as the simulation reports it
(largest rigid-fit residual of a robot against the planned formation over the episode).
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import html
import json
import math
import os
import shutil
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .claims import (FAILURE_RATE, PAPER_LEAST_ROBOTS, PAPER_OBJECT_NAMES, SUCCESS_RATE, Cell,
                     ClaimVerdict, evaluate_claims)
from .sweep import ResultSet, load_results

__all__ = [
    "EpsRow",
    "Analysis",
    "Report",
    "success_cells",
    "eps_analysis",
    "analyze",
    "build_report",
    "episode_fields",
]

FAILED = ("escaped", "jammed", "timeout", "unstable")


def _r6(x: float) -> float:
    return round(float(x), 6)


def object_label(obj: str, planar_mode: str | None = None) -> str:
    """``obj``, or ``"obj [projection]"`` when the planar mode is not the default band."""
    return obj if planar_mode in (None, "", "band") else f"{obj} [{planar_mode}]"


def _base(label: str) -> str:
    return label.split(" [", 1)[0]


def _name(label: str) -> str:
    """Readable object name: ``"ball (c) [projection]"``."""
    base = _base(label)
    return PAPER_OBJECT_NAMES.get(base, base) + label[len(base):]


def episode_fields(row: Mapping[str, Any]) -> dict[str, Any]:
    """One flat dict per episode row: spec fields, outcome, errors (no time series).

    ``object`` is the object label (:func:`object_label`: the planar mode is part of it).
    """
    spec = row.get("spec") or {}
    res = row.get("result") or {}
    mode = spec.get("planar_mode", "band")
    out = {"key": row.get("key"), "status": row.get("status"), "label": row.get("label"),
           "object": object_label(spec.get("object"), mode), "shape": spec.get("object"),
           "planar_mode": mode, "robots": spec.get("robots"),
           "period": spec.get("period"), "noise": spec.get("noise"), "seed": spec.get("seed")}
    for name in ("outcome", "success", "max_formation_error", "tolerance", "sim_seconds",
                 "wall_seconds", "realtime_factor"):
        out[name] = res.get(name)
    if row.get("status") != "ok":
        out["outcome"] = "error"
        out["success"] = None
    out["error"] = row.get("error")
    return out


def success_cells(episodes: Iterable[Mapping[str, Any]]) -> dict[tuple, Cell]:
    """Group episode rows into cells keyed ``(object, robots, period, noise)``.

    Periods and noises in the key are rounded to 6 decimals. Error rows count in
    :attr:`Cell.errors`, not in ``n``.
    """
    acc: dict[tuple, dict] = defaultdict(lambda: {"n": 0, "s": 0, "e": 0, "o": Counter()})
    for row in episodes:
        f = episode_fields(row)
        if not isinstance(f["robots"], int) or f["period"] is None or f["noise"] is None:
            continue
        key = (f["object"], f["robots"], _r6(f["period"]), _r6(f["noise"]))
        a = acc[key]
        if f["status"] != "ok":
            a["e"] += 1
            continue
        a["n"] += 1
        a["s"] += bool(f["success"])
        a["o"][f["outcome"] or "unknown"] += 1
    return {k: Cell(k[0], k[1], k[2], k[3], n=a["n"], successes=a["s"], errors=a["e"],
                    outcomes=tuple(sorted(a["o"].items())))
            for k, a in sorted(acc.items())}


@dataclass(frozen=True)
class EpsRow:
    """Certified eps* against the measured max formation error, for one (object, robots).

    Attributes
    ----------
    object : str
    robots : int
    tolerance : float or None
        eps* of the plan (m).
    delivered, failed : int
        Finished episodes by outcome (failed = escaped, jammed, timeout or unstable).
    escaped : int
        Failed episodes whose outcome is ``escaped`` (the cage broke).
    delivered_max_error : float or None
        Largest max formation error (m) among delivered episodes.
    failed_min_error : float or None
        Smallest max formation error (m) among failed episodes.
    failed_within_eps : int
        Failures whose error stayed within eps* (eps* did not protect them).
    delivered_beyond_eps : int
        Deliveries whose error exceeded eps* (eps* is conservative for them).
    eps_accuracy : float or None
        Fraction of episodes for which "error <= eps*" equals "delivered".
    best_threshold : float or None
        The error threshold that best separates delivered from failed episodes (midpoint of
        the best split; the measured breaking point), ``None`` without both outcomes.
    best_accuracy : float or None
        Accuracy of that threshold.
    """

    object: str
    robots: int
    tolerance: float | None
    delivered: int
    failed: int
    escaped: int
    delivered_max_error: float | None
    failed_min_error: float | None
    failed_within_eps: int
    delivered_beyond_eps: int
    eps_accuracy: float | None
    best_threshold: float | None
    best_accuracy: float | None
    failed_within_eps_keys: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["failed_within_eps_keys"] = list(self.failed_within_eps_keys)
        return d


def _best_split(errors: Sequence[float], success: Sequence[bool]) -> tuple[float | None, float | None]:
    """Threshold t maximizing accuracy of (error <= t) == success (ties: the smallest t)."""
    if not errors or all(success) or not any(success):
        return None, None
    order = np.argsort(errors, kind="stable")
    e = np.asarray(errors, dtype=float)[order]
    s = np.asarray(success, dtype=bool)[order]
    n = len(e)
    # candidate splits between consecutive distinct errors, plus below all / above all
    best_acc, best_t = -1.0, None
    cum_s = np.concatenate([[0], np.cumsum(s)])  # successes among the first i
    total_f = int((~s).sum())
    cum_f = np.concatenate([[0], np.cumsum(~s)])
    for i in range(n + 1):
        if 0 < i < n and e[i] == e[i - 1]:
            continue
        acc = (cum_s[i] + (total_f - cum_f[i])) / n
        if acc > best_acc + 1e-12:
            best_acc = acc
            if i == 0:
                best_t = float(e[0]) / 2
            elif i == n:
                best_t = float(e[-1])
            else:
                best_t = float(e[i - 1] + e[i]) / 2
    return best_t, float(best_acc)


def eps_analysis(episodes: Iterable[Mapping[str, Any]],
                 tolerances: Mapping[tuple[str, int], float | None] | None = None) -> tuple[EpsRow, ...]:
    """Compare each plan's eps* with the measured max formation error of its episodes.

    Parameters
    ----------
    episodes : iterable of dict
        Episode rows (error rows are ignored).
    tolerances : dict, optional
        ``(object, robots) -> eps*``; default: the ``tolerance`` the episodes report.
    """
    groups: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for row in episodes:
        f = episode_fields(row)
        if f["status"] == "ok" and isinstance(f["robots"], int):
            groups[(f["object"], f["robots"])].append(f)
    out = []
    for key in sorted(groups):
        fs = groups[key]
        tol = (tolerances or {}).get(key)
        if tol is None:
            tols = [f["tolerance"] for f in fs if f["tolerance"] is not None]
            tol = tols[0] if tols else None
        errs = [(f["max_formation_error"], bool(f["success"]), f["outcome"]) for f in fs
                if f["max_formation_error"] is not None]
        d_err = [e for e, s, _ in errs if s]
        f_err = [e for e, s, _ in errs if not s]
        within_keys = tuple(f["key"] for f in fs if not f["success"] and tol is not None
                            and f["max_formation_error"] is not None
                            and f["max_formation_error"] <= tol)
        within = len(within_keys)
        beyond = sum(1 for e in d_err if tol is not None and e > tol)
        acc = (None if tol is None or not errs else
               sum(1 for e, s, _ in errs if (e <= tol) == s) / len(errs))
        bt, ba = _best_split([e for e, _, _ in errs], [s for _, s, _ in errs])
        out.append(EpsRow(object=key[0], robots=key[1], tolerance=tol,
                          delivered=sum(1 for f in fs if f["success"]),
                          failed=sum(1 for f in fs if not f["success"]),
                          escaped=sum(1 for f in fs if f["outcome"] == "escaped"),
                          delivered_max_error=max(d_err) if d_err else None,
                          failed_min_error=min(f_err) if f_err else None,
                          failed_within_eps=within, delivered_beyond_eps=beyond,
                          eps_accuracy=acc, best_threshold=bt, best_accuracy=ba,
                          failed_within_eps_keys=within_keys))
    return tuple(out)


@dataclass(frozen=True)
class Analysis:
    """Everything the report states, as numbers.

    Attributes
    ----------
    title : str
    counts : dict
        Episodes, ok, errors, plans, unreadable lines.
    table : tuple of Cell
        Cells (object x robots x period x noise) of every grid but the heatmap.
    verdicts : tuple of ClaimVerdict
    eps : tuple of EpsRow
    least_k : dict
        Object -> the planner's least certified k (None if planning failed / not run).
    plans : tuple of dict
        Summary per plan row (object, request, k, tolerance, tau_max, verdict, error).
    heatmap : dict or None
        ``object``, ``periods``, ``noises`` and per robot count a ``rates`` matrix
        (noises x periods) and ``counts``; ``None`` without a heatmap grid.
    errors : tuple of dict
        Error rows (key, message).
    thresholds : tuple of float
        (success rate, failure rate) used for the verdicts.
    robot_radius : float
        Robot radius (m) of the sweep (eps* cannot exceed it).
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
    thresholds: tuple[float, float] = (SUCCESS_RATE, FAILURE_RATE)
    robot_radius: float = 0.15

    def verdict(self, claim_id: str) -> str:
        for v in self.verdicts:
            if v.claim.id == claim_id:
                return v.verdict
        raise KeyError(claim_id)

    def to_json(self) -> dict[str, Any]:
        return {"title": self.title, "counts": self.counts,
                "table": [c.to_json() for c in self.table],
                "verdicts": [v.to_json() for v in self.verdicts],
                "eps": [e.to_json() for e in self.eps], "least_k": self.least_k,
                "plans": list(self.plans), "heatmap": self.heatmap,
                "errors": list(self.errors), "thresholds": list(self.thresholds),
                "robot_radius": self.robot_radius}

    def plot(self, ax=None):
        """The success-rate table as a figure (:func:`robocage.viz.report.plot_success`)."""
        from ..viz.report import plot_success

        return plot_success(list(self.table), ax=ax)


def _plan_label(row: Mapping[str, Any], mode: str = "band") -> str:
    """Object label of a plan row (its planar mode, else the sweep's)."""
    return object_label(row.get("object"), row.get("planar_mode", mode))


def _plan_summary(row: Mapping[str, Any], mode: str = "band") -> dict[str, Any]:
    plan = row.get("plan") or {}
    return {"key": row.get("key"), "object": _plan_label(row, mode),
            "request": row.get("request"),
            "k": row.get("k"), "status": row.get("status"), "error": row.get("error"),
            "tolerance": plan.get("tolerance"), "tau_max": plan.get("tau_max"),
            "e_t": plan.get("e_t"), "verdict": plan.get("verdict"),
            "plan_seconds": row.get("plan_seconds")}


def _in_grid(f: Mapping[str, Any], grid: Mapping[str, Any],
             least_k: Mapping[str, int | None] | None = None, mode: str = "band") -> bool:
    mode = (grid.get("defaults") or {}).get("planar_mode", mode)
    if f["object"] not in {object_label(o, mode) for o in grid["objects"]}:
        return False
    if least_k is not None and "robots" in grid:
        ks = {_resolve_label(lab, f["object"], least_k) for lab in grid["robots"]}
        if f["robots"] not in ks:
            return False
    return (True
            and _r6(f["period"]) in {_r6(p) for p in grid["periods"]}
            and _r6(f["noise"]) in {_r6(p) for p in grid["noises"]}
            and f["seed"] in set(grid["seeds"]))


def _resolve_label(label: Any, obj: str, least_k: Mapping[str, int | None]) -> int | None:
    """Robot count of a grid label (``"least+1"``, ``"paper"``, ``4``) for ``obj``."""
    if isinstance(label, int):
        return label
    base, _, plus = str(label).partition("+")
    extra = int(plus) if plus.isdigit() else 0
    k = least_k.get(obj) if base == "least" else PAPER_LEAST_ROBOTS.get(_base(obj))
    return None if k is None else k + extra


def _heatmap(episodes: Sequence[Mapping[str, Any]], grid: Mapping[str, Any],
             least_k: Mapping[str, int | None], mode: str = "band") -> dict | None:
    obj = object_label(grid["objects"][0], (grid.get("defaults") or {}).get("planar_mode", mode))
    rows = [r for r in episodes
            if _in_grid(episode_fields(r), {**grid, "objects": [grid["objects"][0]]}, least_k,
                        mode)]
    cells = success_cells(rows)
    if not cells:
        return None
    periods = sorted({_r6(p) for p in grid["periods"]})
    noises = sorted({_r6(p) for p in grid["noises"]})
    wanted = {_resolve_label(lab, obj, least_k) for lab in grid.get("robots", [])}
    ks = sorted({c.robots for c in cells.values()} & wanted) or sorted(
        {c.robots for c in cells.values()})
    panels = []
    for k in ks:
        rates = [[None] * len(periods) for _ in noises]
        counts = [[""] * len(periods) for _ in noises]
        for i, nz in enumerate(noises):
            for j, p in enumerate(periods):
                c = cells.get((obj, k, p, nz))
                if c is not None and c.n:
                    rates[i][j] = c.rate
                    counts[i][j] = f"{c.successes}/{c.n}"
        panels.append({"robots": k, "rates": rates, "counts": counts})
    return {"object": obj, "periods": periods, "noises": noises, "panels": panels}


def analyze(results: ResultSet | str | os.PathLike, success_rate: float = SUCCESS_RATE,
            failure_rate: float = FAILURE_RATE) -> Analysis:
    """Compute the report's numbers from a results file or :class:`ResultSet`."""
    rs = results if isinstance(results, ResultSet) else load_results(results)
    cfg = rs.config or {}
    mode = (cfg.get("defaults") or {}).get("planar_mode", "band")
    grids = {g["name"]: g for g in cfg.get("grids", [])}
    table_grids = [g for name, g in grids.items() if name != "heatmap"]
    episodes = list(rs.episodes)
    # least k and least plans, per object
    least_k: dict[str, int | None] = {}
    least_plans: dict[str, dict | None] = {}
    for p in rs.plans:
        if p.get("request") == "least":
            lab = _plan_label(p, mode)
            least_k[lab] = p.get("k") if p.get("status") == "ok" else None
            least_plans[lab] = p.get("plan") if p.get("status") == "ok" else None
    main_rows = ([r for r in episodes
                  if any(_in_grid(episode_fields(r), g, least_k, mode) for g in table_grids)]
                 if table_grids else episodes)
    table = tuple(success_cells(main_rows).values())
    all_cells = success_cells(episodes)
    paper_least = {o: k for o, k in least_k.items() if _base(o) in PAPER_LEAST_ROBOTS}
    paper_plans = {o: p for o, p in least_plans.items() if _base(o) in PAPER_LEAST_ROBOTS}
    verdicts = evaluate_claims(all_cells, paper_least if paper_least else None,
                               paper_plans if paper_plans else None,
                               success_rate=success_rate, failure_rate=failure_rate,
                               variants=sorted({c.object for c in all_cells.values()
                                                if c.object != _base(c.object)}))
    tolerances = {}
    for p in rs.plans:
        if p.get("status") == "ok" and p.get("plan"):
            tolerances[(_plan_label(p, mode), p["k"])] = p["plan"].get("tolerance")
    eps = eps_analysis(episodes, tolerances)  # every grid: failures come from the heatmap
    heat = _heatmap(episodes, grids["heatmap"], least_k, mode) if "heatmap" in grids else None
    errors = tuple({"key": r["key"], "error": r.get("error")} for r in episodes
                   if r.get("status") != "ok")
    return Analysis(title=f"robocage report: {cfg.get('name', Path(rs.path).stem)}",
                    counts=rs.counts(), table=table, verdicts=verdicts, eps=eps,
                    least_k=least_k, plans=tuple(_plan_summary(p, mode) for p in rs.plans),
                    heatmap=heat, errors=errors, thresholds=(success_rate, failure_rate),
                    robot_radius=float(cfg.get("defaults", {}).get("robot_radius", 0.15)))


# --------------------------------------------------------------------------- figures


def _series_panels(rs: ResultSet, obj: str, k: int, periods: Sequence[float],
                   noise: float | None) -> list[dict]:
    """One panel per period: the time series of the lowest-seed episode that has one."""
    plans = rs.plan_by_key
    panels = []
    for period in periods:
        cands = []
        for r in rs.episodes:
            f = episode_fields(r)
            res = r.get("result") or {}
            if (f["object"] == obj and f["robots"] == k and _r6(f["period"]) == _r6(period)
                    and (noise is None or _r6(f["noise"]) == _r6(noise))
                    and isinstance(res.get("series"), Mapping)):
                cands.append((f["seed"], r))
        if not cands:
            continue
        _, r = min(cands, key=lambda c: c[0])
        s = _normalise_series(r["result"]["series"])
        if s is None:
            continue
        plan = (plans.get(r.get("plan_key")) or {}).get("plan") or {}
        planned = s.get("planned")
        pos = r["result"].get("plan_positions") or plan.get("positions")
        npair = s["distances"].shape[1] if s["distances"].ndim == 2 else 1
        pairs = s.get("pairs")
        if pairs is None and pos is not None and npair == len(pos):  # adjacent pairs
            pairs = [(i, (i + 1) % len(pos)) for i in range(len(pos))]
        if planned is None and pos is not None and pairs is not None:
            p = np.asarray(pos, dtype=float)
            planned = [float(np.linalg.norm(p[i] - p[j])) for i, j in pairs]
        panels.append({"label": f"{period * 1000:.0f} ms, seed {r['spec']['seed']}",
                       "t": s["t"], "distances": s["distances"], "planned":
                       [] if planned is None else list(np.ravel(planned)),
                       "pairs": None if pairs is None else [list(q) for q in pairs],
                       "deviation": s.get("deviation"), "outcome": r["result"].get("outcome")})
    return panels


def _normalise_series(series: Mapping[str, Any]) -> dict | None:
    """Accept the simulation's series with a few spellings; distances become (T, k)."""
    t = series.get("t") or series.get("time")
    d = None
    for name in ("distances", "inter_robot_distances", "inter_robot", "pair_distances"):
        if series.get(name) is not None:
            d = series[name]
            break
    if t is None or d is None:
        return None
    t = np.asarray(t, dtype=float)
    d = np.asarray([[np.nan if v is None else v for v in row] if isinstance(row, list)
                    else (np.nan if row is None else row) for row in d], dtype=float)
    if d.ndim == 2 and d.shape[0] != len(t) and d.shape[1] == len(t):
        d = d.T
    dev = None
    for name in ("deviation", "formation_deviation", "formation_error"):
        if series.get(name) is not None:
            dev = np.asarray([[np.nan if v is None else v for v in row] if isinstance(row, list)
                              else (np.nan if row is None else row) for row in series[name]],
                             dtype=float)
            if dev.ndim > 1:
                with np.errstate(all="ignore"):
                    dev = (np.nanmax(dev, axis=1) if dev.shape[0] == len(t)
                           else np.nanmax(dev, axis=0))
            break
    planned = None
    for name in ("planned_distances", "planned", "initial_distances"):
        if series.get(name) is not None:
            planned = np.asarray(series[name], dtype=float)
            break
    pairs = series.get("pairs")
    if pairs is not None and (d.ndim != 2 or len(pairs) != d.shape[1]):
        pairs = None
    return {"t": t, "distances": d, "deviation": dev, "planned": planned, "pairs": pairs}


def _plan_figure(row: Mapping[str, Any], robot_radius: float, planar_mode: str,
                 robot_height: float):
    plan = row.get("plan") or {}
    planar_mode = row.get("planar_mode", planar_mode)
    title = (f"{_plan_label(row, planar_mode)}  k={row['k']}  eps*={_fmt(plan.get('tolerance'))} m  "
             f"{plan.get('verdict', '')}")
    try:
        from ..planner import Plan

        fig = Plan.from_json(plan).plot(profile=False)  # profile: |T_tau| enumeration, slow
        fig = getattr(fig, "figure", fig)
        if fig is not None and hasattr(fig, "savefig"):
            fig.suptitle(title, fontsize=10)
            return fig, "Plan.plot"
    except Exception:  # noqa: BLE001 - fall back to drawing the plan's JSON
        pass
    from ..shapes import parse_shape
    from ..viz.report import plot_plan

    shape = parse_shape(row["object"], mode=planar_mode, robot_height=robot_height)
    return plot_plan(shape, plan.get("positions", []), robot_radius, title=title,
                     tolerance=plan.get("tolerance")), "fallback drawing of the plan JSON"


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.{digits}g}"
    return str(v)


# --------------------------------------------------------------------------- writing


@dataclass(frozen=True)
class Report:
    """Files written by :func:`build_report` and the analysis behind them."""

    html_path: str
    markdown_path: str
    results_path: str
    csv_path: str
    figures: tuple[str, ...]
    analysis: Analysis

    def to_json(self) -> dict[str, Any]:
        return {"html": self.html_path, "markdown": self.markdown_path,
                "results": self.results_path, "csv": self.csv_path,
                "figures": list(self.figures), "analysis": self.analysis.to_json()}

    def plot(self, ax=None):
        return self.analysis.plot(ax=ax)


_VERDICT_COLOR = {"confirmed": "#2a9d4b", "refuted": "#d62728", "partly": "#e9a23b",
                  "uncertain": "#5b7fa6", "untested": "#7f7f7f"}


def _label_for(obj: str, k: int, least_k: Mapping[str, Any]) -> str:
    marks = []
    lk = least_k.get(obj)
    if lk is not None:
        if k == lk:
            marks.append("least")
        elif k > lk:
            marks.append(f"least+{k - lk}")
    if PAPER_LEAST_ROBOTS.get(_base(obj)) == k:
        marks.append("paper")
    return ", ".join(marks)


def _table_rows(a: Analysis) -> tuple[list[float], list[tuple], dict]:
    periods = sorted({c.period for c in a.table})
    noises = sorted({c.noise for c in a.table})
    keys = sorted({(c.object, c.robots, c.noise) for c in a.table})
    by = {(c.object, c.robots, c.noise, c.period): c for c in a.table}
    return periods, keys, {"by": by, "noises": noises}


def build_report(results: ResultSet | str | os.PathLike, out_dir: str | os.PathLike | None = None,
                 *, figures: bool = True, success_rate: float = SUCCESS_RATE,
                 failure_rate: float = FAILURE_RATE) -> Report:
    """Write the HTML page, the Markdown summary and the raw results to ``out_dir``.

    Parameters
    ----------
    results : ResultSet or path
    out_dir : path, optional
        Default: the folder of the results file.
    figures : bool
        Draw the figures (off: tables and verdicts only, much faster).

    Returns
    -------
    Report
    """
    rs = results if isinstance(results, ResultSet) else load_results(results)
    out = Path(out_dir) if out_dir is not None else Path(rs.path).parent
    out.mkdir(parents=True, exist_ok=True)
    a = analyze(rs, success_rate, failure_rate)
    cfg = rs.config or {}
    defaults = cfg.get("defaults", {})
    radius = float(defaults.get("robot_radius", 0.15))
    mode = defaults.get("planar_mode", "band")
    height = float(defaults.get("robot_height", 0.28))

    # raw results next to the report
    res_copy = out / "results.jsonl"
    if Path(rs.path).resolve() != res_copy.resolve():
        shutil.copyfile(rs.path, res_copy)
    csv_path = out / "results.csv"
    flat = [episode_fields(r) for r in rs.episodes]
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        cols = list(flat[0]) if flat else ["key"]
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(flat)
    (out / "analysis.json").write_text(json.dumps(a.to_json(), indent=1, allow_nan=False,
                                                  default=_json_default))

    figs: list[tuple[str, str, bytes, str]] = []  # (section, caption, png, file name)
    if figures:
        figs = _draw_figures(rs, a, radius, mode, height)
    fig_dir = out / "figures"
    fig_paths = []
    if figs:
        fig_dir.mkdir(exist_ok=True)
        for _, _, png, name in figs:
            (fig_dir / name).write_bytes(png)
            fig_paths.append(os.fspath(fig_dir / name))
    html_path = out / "report.html"
    html_path.write_text(_html(a, rs, figs, defaults), encoding="utf-8")
    md_path = out / "report.md"
    md_path.write_text(_markdown(a, rs, figs, defaults), encoding="utf-8")
    return Report(html_path=os.fspath(html_path), markdown_path=os.fspath(md_path),
                  results_path=os.fspath(res_copy), csv_path=os.fspath(csv_path),
                  figures=tuple(fig_paths), analysis=a)


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "to_json"):
        return obj.to_json()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(type(obj).__name__)


def _draw_figures(rs: ResultSet, a: Analysis, radius: float, mode: str,
                  height: float) -> list[tuple[str, str, bytes, str]]:
    from ..viz.report import figure_png, plot_distances, plot_eps, plot_heatmap, plot_success

    figs = []
    if a.table:
        figs.append(("table", "Success rate per object, robot count and control period.",
                     figure_png(plot_success(list(a.table))), "success.png"))
    # inter-robot distances (like Figs. 10-14): one figure per (object, k) of the main grid
    periods = sorted({c.period for c in a.table})
    noises = sorted({c.noise for c in a.table})
    noise = noises[0] if len(noises) == 1 else None
    tol = {(e.object, e.robots): e.tolerance for e in a.eps}
    for obj, k in sorted({(c.object, c.robots) for c in a.table}):
        panels = _series_panels(rs, obj, k, periods, noise)
        if not panels:
            continue
        name = f"distances_{_slug(obj)}_k{k}.png"
        title = f"{_name(obj)}, {k} robots"
        figs.append(("distances", f"Inter-robot distances (top; dashed: planned) and "
                     f"formation deviation (bottom; red: eps*) of {title}.",
                     figure_png(plot_distances(panels, title=title, tolerance=tol.get((obj, k)))),
                     name))
    # each plan
    for p in rs.plans:
        if p.get("status") != "ok" or not p.get("plan"):
            continue
        lab = _plan_label(p, mode)
        if any(q is not p and q.get("status") == "ok" and _plan_label(q, mode) == lab
               and q["k"] == p["k"] and q.get("request") == "least" for q in rs.plans):
            continue  # same formation as the least plan
        fig, how = _plan_figure(p, radius, mode, height)
        figs.append(("plans", f"Plan for {lab} with {p['k']} robots "
                     f"(request {p['request']}; drawn by {how}).", figure_png(fig),
                     f"plan_{_slug(lab)}_k{p['k']}.png"))
    # eps* against the measured error
    groups = []
    for e in a.eps:
        pts = []
        for r in rs.episodes:
            f = episode_fields(r)
            if (f["object"], f["robots"]) == (e.object, e.robots) and f["status"] == "ok":
                pts.append((f["max_formation_error"], f["outcome"]))
        groups.append({"label": f"{e.object} k={e.robots}", "tolerance": e.tolerance,
                       "points": pts})
    if groups:
        figs.append(("eps", "Measured max formation error per episode of every grid "
                     "(colour: outcome) against the plan's certified eps* (black bar).",
                     figure_png(plot_eps(groups)), "eps.png"))
    if a.heatmap:
        h = a.heatmap
        panels = [{"label": f"{h['object']}  k={p['robots']}" +
                   (f" ({_label_for(h['object'], p['robots'], a.least_k)})"
                    if _label_for(h['object'], p['robots'], a.least_k) else ""),
                   "periods": h["periods"], "noises": h["noises"],
                   "rates": [[np.nan if v is None else v for v in row] for row in p["rates"]],
                   "counts": p["counts"]} for p in h["panels"]]
        figs.append(("heatmap", f"Success rate of {h['object']} over control period and "
                     "noise.", figure_png(plot_heatmap(panels)), "heatmap.png"))
    return figs


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text)


# --------------------------------------------------------------------------- HTML / Markdown


def _esc(v: Any) -> str:
    return html.escape(_fmt(v) if not isinstance(v, str) else v)


def _success_text(c: Cell | None) -> str:
    if c is None:
        return "-"
    if c.n == 0:
        return f"errors {c.errors}" if c.errors else "-"
    lo, hi = c.interval
    extra = f", {c.errors} err" if c.errors else ""
    return f"{c.successes}/{c.n} ({c.rate:.0%}; 95% CI {lo:.0%}-{hi:.0%}{extra})"


def _html(a: Analysis, rs: ResultSet, figs, defaults: Mapping[str, Any]) -> str:
    mode = defaults.get("planar_mode", "band")

    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_esc(a.title)}</title>",
             "<style>body{font-family:sans-serif;max-width:1150px;margin:auto;padding:1em;}"
             "table{border-collapse:collapse;margin:0.6em 0;}td,th{border:1px solid #bbb;"
             "padding:3px 7px;font-size:13px;vertical-align:top;}th{background:#eee;}"
             ".v{font-weight:bold;color:white;padding:2px 6px;border-radius:3px;}"
             "img{max-width:100%;}figure{margin:1em 0;}figcaption{font-size:13px;color:#444;}"
             "code{background:#f3f3f3;}</style></head><body>",
             f"<h1>{_esc(a.title)}</h1>",
             f"<p>Generated {_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')} "
             f"from <code>{_esc(os.path.basename(rs.path))}</code>: {a.counts['episodes']} "
             f"episodes ({a.counts['ok']} finished, {a.counts['errors']} error rows), "
             f"{a.counts['plans']} plans"
             + (f", {a.counts['dropped']} unreadable line(s) ignored" if a.counts['dropped']
                else "") + ".</p>",
             "<p>Robots: radius " + _esc(defaults.get("robot_radius", 0.15)) + " m, height "
             + _esc(defaults.get("robot_height", 0.28)) + " m; planar shape of the ball: <b>"
             + _esc(defaults.get("planar_mode", "band")) + "</b> (band: widest section "
             "the robots touch; projection: the paper's ground projection). A cell "
             f"<i>succeeds</i> at success rate &ge; {a.thresholds[0]:g} and <i>fails</i> at "
             f"&le; {a.thresholds[1]:g}; in between it is <i>mixed</i>. eps* is the plan's "
             "certified tolerance (sound sufficient test: the cage holds with every robot "
             "radius shrunk by eps); the measured formation error is the simulation's "
             "max_formation_error (largest rigid-fit residual of a robot against the planned "
             "formation).</p>"]
    # claims
    parts.append("<h2>The paper's claims</h2><table><tr><th>claim</th><th>source</th>"
                 "<th>verdict</th><th>evidence</th></tr>")
    for v in a.verdicts:
        parts.append(f"<tr><td>{_esc(v.claim.text)}</td><td>{_esc(v.claim.source)}</td>"
                     f"<td><span class='v' style='background:{_VERDICT_COLOR[v.verdict]}'>"
                     f"{v.verdict}</span></td><td>{_evidence_html(v)}<br><small>"
                     f"{_esc(v.note)}</small></td></tr>")
    parts.append("</table>")
    # success table
    periods, keys, extra = _table_rows(a)
    parts.append("<h2>Success rate (object x robots x control period)</h2>")
    if keys:
        parts.append("<table><tr><th>object</th><th>robots</th><th>noise (m)</th><th>eps* (m)"
                     "</th>" + "".join(f"<th>{p * 1000:.0f} ms</th>" for p in periods)
                     + "</tr>")
        tol = {(e.object, e.robots): e.tolerance for e in a.eps}
        for obj, k, nz in keys:
            lab = _label_for(obj, k, a.least_k)
            parts.append(f"<tr><td>{_esc(_name(obj))}</td>"
                         f"<td>{k}{' (' + _esc(lab) + ')' if lab else ''}</td><td>{nz:g}</td>"
                         f"<td>{_esc(tol.get((obj, k)))}</td>"
                         + "".join(f"<td>{_esc(_success_text(extra['by'].get((obj, k, nz, p))))}"
                                   "</td>" for p in periods) + "</tr>")
        parts.append("</table>")
    else:
        parts.append("<p>No finished episodes.</p>")
    parts += _fig_html(figs, "table")
    # plans
    parts.append("<h2>Plans</h2><table><tr><th>object</th><th>request</th><th>k</th>"
                 "<th>verdict</th><th>tau_max (m)</th><th>e_t (m)</th><th>eps* (m)</th>"
                 "<th>planning (s)</th><th>error</th></tr>")
    for p in a.plans:
        parts.append("<tr>" + "".join(f"<td>{_esc(p[c])}</td>" for c in (
            "object", "request", "k", "verdict", "tau_max", "e_t", "tolerance",
            "plan_seconds", "error")) + "</tr>")
    parts.append("</table>")
    for p in rs.plans:
        if p.get("request") != "least" or not p.get("plan"):
            continue
        tried = p["plan"].get("tried") or []
        if not tried:
            continue
        parts.append(f"<p>Robot count of {_esc(_plan_label(p, mode))}, per k (the paper's tau_max-only "
                     "rule next to the certified rule):</p><table><tr><th>k</th><th>tau_max "
                     "(m)</th><th>paper rule</th><th>certified</th><th>reason</th></tr>")
        for t in tried:
            parts.append(f"<tr><td>{_esc(t.get('k'))}</td><td>{_esc(t.get('tau_max'))}</td>"
                         f"<td>{_esc(t.get('paper_rule'))}</td><td>{_esc(t.get('accepted'))}"
                         f"</td><td>{_esc(t.get('reason', ''))}</td></tr>")
        parts.append("</table>")
    parts += _fig_html(figs, "plans")
    # eps
    parts.append("<h2>Does eps* predict the breaking point?</h2>")
    parts.append(_eps_html(a))
    parts += _fig_html(figs, "eps")
    parts.append("<h2>Inter-robot distances (like the paper's Figs. 10-14)</h2>")
    parts += _fig_html(figs, "distances") or ["<p>No time series in the results.</p>"]
    if a.heatmap:
        parts.append(f"<h2>Beyond the paper: success over period x noise for "
                     f"{_esc(a.heatmap['object'])}</h2>")
        parts += _fig_html(figs, "heatmap")
    if a.errors:
        parts.append(f"<h2>Error rows ({len(a.errors)})</h2><table><tr><th>episode</th>"
                     "<th>message</th></tr>")
        for e in a.errors[:200]:
            parts.append(f"<tr><td><code>{_esc(e['key'])}</code></td><td>{_esc(e['error'] or '')}"
                         "</td></tr>")
        parts.append("</table>")
    parts.append("<h2>Raw results</h2><p><code>results.jsonl</code> (all rows), "
                 "<code>results.csv</code> (one line per episode), <code>analysis.json</code>"
                 " (every number of this page).</p></body></html>")
    return "\n".join(parts)


def _fig_html(figs, section: str) -> list[str]:
    from ..viz.report import png_base64

    return [f"<figure><img alt='{_esc(name)}' src='data:image/png;base64,{png_base64(png)}'>"
            f"<figcaption>{_esc(cap)}</figcaption></figure>"
            for sec, cap, png, name in figs if sec == section]


def _evidence_html(v: ClaimVerdict) -> str:
    items = []
    for e in v.evidence:
        if "expectation" in e:
            items.append(_esc(_expectation_text(e)).replace("-&gt;", "&rarr;"))
        elif "paper" in e:
            items.append(f"{_esc(e['object'])}: paper {e['paper']}, certified "
                         f"{_esc(e['certified'])} <b>{e['status']}</b>")
        else:
            items.append(f"{_esc(e['object'])}: tau_max-only rule k={_esc(e['paper_rule_k'])},"
                         f" certified k={_esc(e['certified_k'])} <b>{e['status']}</b>")
    return "<br>".join(items)


def _expectation_text(e: Mapping[str, Any]) -> str:
    """``"ball (c), 3 robots, 128 ms: paper fails; here k=3 2/2 succeeds -> contradicted"``."""
    paper = "succeeds" if e["expect"] == "success" else "fails"
    here = ", ".join(f"k={c['robots']} {c['successes']}/{c['n']} {c['observed']}"
                     for c in e["cells"]) or "no data"
    return f"{e['expectation']}: paper {paper}; here {here} -> {e['status']}"


def _eps_conclusion(a: Analysis) -> str:
    rows = [e for e in a.eps if e.tolerance is not None]
    if not rows:
        return "No plan tolerance in the results."
    within = sum(e.failed_within_eps for e in rows)
    failed = sum(e.failed for e in rows)
    beyond = sum(e.delivered_beyond_eps for e in rows)
    delivered = sum(e.delivered for e in rows)
    keys = [k for e in rows for k in e.failed_within_eps_keys]
    text = (f"Over every episode in the results: {within} of {failed} failed episode(s) "
            f"stayed within eps* (failures eps* did not prevent{': ' + ', '.join(keys[:10]) if keys else ''}); "
            f"{beyond} of {delivered} delivered episode(s) exceeded eps* (eps* is a sufficient "
            "bound, so exceeding it need not break the cage). Where both outcomes occur, the "
            "measured breaking point is the error threshold that best separates them; above "
            "eps* with few failures within eps* means eps* is a safe but conservative predictor.")
    capped = [f"{e.object} k={e.robots}" for e in rows
              if e.tolerance is not None and e.tolerance >= a.robot_radius - 1e-9]
    if capped:
        text += (f" eps* equals the robot radius {a.robot_radius:g} m for {', '.join(capped)}: "
                 "that is the cap of the shrunk-radius test, not a measured limit.")
    return text


def _eps_html(a: Analysis) -> str:
    cols = ("object", "robots", "tolerance", "delivered", "failed", "escaped",
            "delivered_max_error", "failed_min_error", "failed_within_eps",
            "delivered_beyond_eps", "eps_accuracy", "best_threshold", "best_accuracy")
    head = ["object", "k", "eps* (m)", "delivered", "failed", "escaped",
            "max err delivered (m)", "min err failed (m)", "failed within eps*",
            "delivered beyond eps*", "accuracy of err<=eps*", "measured breaking point (m)",
            "its accuracy"]
    out = ["<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for e in a.eps:
        d = e.to_json()
        out.append("<tr>" + "".join(f"<td>{_esc(d[c])}</td>" for c in cols) + "</tr>")
    out.append("</table>")
    out.append(f"<p>{_esc(_eps_conclusion(a))}</p>")
    return "\n".join(out)


def _markdown(a: Analysis, rs: ResultSet, figs, defaults: Mapping[str, Any]) -> str:
    lines = [f"# {a.title}", "",
             f"{a.counts['episodes']} episodes ({a.counts['ok']} finished, {a.counts['errors']} "
             f"error rows), {a.counts['plans']} plans, from `{os.path.basename(rs.path)}`. "
             f"Planar shape of the ball: {defaults.get('planar_mode', 'band')}. A cell succeeds "
             f"at success rate >= {a.thresholds[0]:g}, fails at <= {a.thresholds[1]:g}.", "",
             "## Claims", "", "| claim | verdict | evidence |", "| --- | --- | --- |"]
    for v in a.verdicts:
        ev = "; ".join(_md_evidence(e) for e in v.evidence)
        lines.append(f"| {v.claim.text} ({v.claim.source}) | **{v.verdict}** | {ev} |")
    periods, keys, extra = _table_rows(a)
    lines += ["", "## Success rate", ""]
    if keys:
        lines.append("| object | robots | noise (m) | " + " | ".join(f"{p * 1000:.0f} ms"
                                                                  for p in periods) + " |")
        lines.append("| --- | --- | --- | " + " | ".join("---" for _ in periods) + " |")
        for obj, k, nz in keys:
            lab = _label_for(obj, k, a.least_k)
            lines.append(f"| {_name(obj)} | {k}"
                         f"{' (' + lab + ')' if lab else ''} | {nz:g} | "
                         + " | ".join(_success_text(extra["by"].get((obj, k, nz, p)))
                                      for p in periods) + " |")
    lines += ["", "## eps* against the measured max formation error", "",
              "| object | k | eps* (m) | delivered | failed | max err delivered | "
              "min err failed | failed within eps* | measured breaking point |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for e in a.eps:
        lines.append(f"| {e.object} | {e.robots} | {_fmt(e.tolerance)} | {e.delivered} | "
                     f"{e.failed} | {_fmt(e.delivered_max_error)} | {_fmt(e.failed_min_error)} |"
                     f" {e.failed_within_eps} | {_fmt(e.best_threshold)} |")
    lines += ["", _eps_conclusion(a), ""]
    if a.errors:
        lines += [f"## Error rows ({len(a.errors)})", ""]
        lines += [f"- `{e['key']}`: {e['error']}" for e in a.errors[:50]]
        lines.append("")
    if figs:
        lines += ["## Figures", ""]
        lines += [f"- [{cap}](figures/{name})" for _, cap, _, name in figs]
    lines += ["", "Raw results: `results.jsonl`, `results.csv`, `analysis.json`.", ""]
    return "\n".join(lines)


def _md_evidence(e: Mapping[str, Any]) -> str:
    if "expectation" in e:
        return _expectation_text(e)
    if "paper" in e:
        return f"{e['object']}: paper {e['paper']}, certified {e['certified']} ({e['status']})"
    return (f"{e['object']}: tau_max rule {e['paper_rule_k']}, certified {e['certified_k']} "
            f"({e['status']})")
