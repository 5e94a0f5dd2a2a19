"""Which figures the report draws, from which numbers (drawing itself: `robocage.viz.report`).

Each figure is a ``(section, caption, png bytes, file name)`` tuple. The statistics come
from an `Analysis`; only the time series and plan
geometry are read from the results here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .analysis import Analysis
from .claims import PAPER_LEAST_ROBOTS
from .rows import (
    as_mapping,
    display_name,
    episode_fields,
    eps_text,
    first_of,
    plan_label,
    plan_ok,
    round6,
)
from .sweep import ResultSet

__all__ = ["draw_figures", "label_for", "slug", "normalise_series"]

Figure = tuple[str, str, bytes, str]


def slug(text: str) -> str:
    """File-name-safe version of ``text``."""
    return "".join(ch if ch.isalnum() else "_" for ch in text)


def label_for(obj: str, k: int, least_k: Mapping[str, Any]) -> str:
    """``"least"``, ``"least+1"``, ``"paper"`` marks of robot count ``k`` for ``obj``."""
    marks = []
    lk = least_k.get(obj)
    if lk is not None:
        if k == lk:
            marks.append("least")
        elif k > lk:
            marks.append(f"least+{k - lk}")
    if PAPER_LEAST_ROBOTS.get(obj.split(" [", 1)[0]) == k:
        marks.append("paper")
    return ", ".join(marks)


def _as_array(values: Any) -> np.ndarray:
    rows = [[np.nan if v is None else v for v in row] if isinstance(row, list)
            else (np.nan if row is None else row) for row in values]
    return np.asarray(rows, dtype=float)


def normalise_series(series: Mapping[str, Any]) -> dict | None:
    """Normalise the simulation's series: distances (T, k), deviation (T,)."""
    try:
        t = series.get("t") or series.get("time")
        d = next((series[n] for n in ("distances", "inter_robot_distances", "pair_distances")
                  if series.get(n) is not None), None)
        if t is None or d is None:
            return None
        ta, da = np.asarray(t, dtype=float), _as_array(d)
        if da.ndim == 2 and da.shape[0] != len(ta) and da.shape[1] == len(ta):
            da = da.T
        dev = next((_as_array(series[n]) for n in ("deviation", "formation_error")
                    if series.get(n) is not None), None)
        if dev is not None and dev.ndim > 1:
            with np.errstate(all="ignore"):
                dev = np.nanmax(dev, axis=1 if dev.shape[0] == len(ta) else 0)
        planned = next((np.asarray(series[n], dtype=float) for n in ("planned_distances",
                                                                     "planned")
                        if series.get(n) is not None), None)
    except (TypeError, ValueError):
        return None
    pairs = series.get("pairs")
    if pairs is not None and (da.ndim != 2 or len(pairs) != da.shape[1]):
        pairs = None
    return {"t": ta, "distances": da, "deviation": dev, "planned": planned, "pairs": pairs}


def _series_panels(rs: ResultSet, obj: str, controller: str, k: int,
                   periods: Sequence[float], noise: float | None) -> list[dict]:
    """One panel per period: the time series of the lowest-seed episode that has one."""
    plans = rs.plan_by_key
    panels = []
    for period in periods:
        cands = []
        for r in rs.episodes:
            f = episode_fields(r)
            if f is None or f["status"] != "ok":
                continue
            if ((f["shape_spec"], f["controller"], f["robot_count"]) == (obj, controller, k)
                    and round6(f["period"]) == round6(period)
                    and (noise is None or round6(f["noise"]) == round6(noise))
                    and isinstance(r["result"].get("series"), Mapping)):
                cands.append((f["seed"], r))
        if not cands:
            continue
        seed, r = min(cands, key=lambda c: c[0])
        s = normalise_series(r["result"]["series"])
        if s is None:
            continue
        plan = as_mapping(as_mapping(plans.get(str(r.get("plan_key")))).get("plan"))
        planned, pairs = s.get("planned"), s.get("pairs")
        pos = (r["result"].get("robot_positions") or r["result"].get("plan_positions")
               or plan.get("robot_positions") or plan.get("positions"))
        npair = s["distances"].shape[1] if s["distances"].ndim == 2 else 1
        if pairs is None and pos is not None and npair == len(pos):  # adjacent pairs
            pairs = [(i, (i + 1) % len(pos)) for i in range(len(pos))]
        if planned is None and pos is not None and pairs is not None:
            p = np.asarray(pos, dtype=float)
            planned = [float(np.linalg.norm(p[i] - p[j])) for i, j in pairs]
        panels.append({"label": f"{period * 1000:.0f} ms, seed {seed}", "t": s["t"],
                       "distances": s["distances"],
                       "planned": [] if planned is None else list(np.ravel(planned)),
                       "pairs": None if pairs is None else [list(q) for q in pairs],
                       "deviation": s.get("deviation"), "outcome": r["result"].get("outcome")})
    return panels


def _plan_figure(row: Mapping[str, Any], robot_radius: float, planar_mode: str,
                 robot_height: float, eps_label: str) -> tuple[Any, str]:
    plan = row["plan"]
    planar_mode = row.get("planar_mode", planar_mode)
    k = first_of(row, "robot_count", "k")
    eps = (f"eps* {eps_label.replace(' (cap', ' m (cap')}" if eps_label.startswith(">=")
           else f"eps* = {eps_label} m")
    title = f"{plan_label(row, planar_mode)}  k={k}  {eps}  {plan.get('verdict', '')}"
    try:
        from ..planner import Plan

        fig = Plan.from_json(dict(plan)).plot(profile=False)
        fig = getattr(fig, "figure", fig)
        if fig is not None and hasattr(fig, "savefig"):
            fig.suptitle(title, fontsize=10)
            return fig, "Plan.plot"
    except Exception:  # noqa: BLE001 - an old or foreign plan JSON: draw it from its fields
        pass
    from ..shapes import parse_shape
    from ..viz.report import plot_plan

    shape = parse_shape(str(first_of(row, "shape_spec", "object")), mode=planar_mode,
                        robot_height=robot_height)
    pos = plan.get("robot_positions", plan.get("positions", []))
    return plot_plan(shape, pos, robot_radius, title=title,
                     tolerance=plan.get("eps_star", plan.get("tolerance"))), "the plan's JSON"


def draw_figures(rs: ResultSet, a: Analysis, radius: float, mode: str,
                 height: float) -> list[Figure]:
    """Every figure of the report, as PNG bytes (see the module docstring)."""
    from ..viz.report import (
        figure_png,
        plot_distances,
        plot_eps,
        plot_formation_error,
        plot_heatmap,
        plot_success,
        plot_tipping,
    )

    figs: list[Figure] = []
    if a.table:
        figs.append(("table", "Success rate per object, robot count, controller and control "
                     "period (95% Wilson intervals in the table).",
                     figure_png(plot_success(list(a.table))), "success.png"))
    if a.fig12:
        figs.append(("fig12", "Formation error against the control period (like the paper's "
                     "Fig. 12): mean over delivered episodes of the max (solid) and mean "
                     "(dashed) formation error, per object and controller.",
                     figure_png(plot_formation_error(list(a.fig12))), "fig12.png"))
    periods = sorted({c.period for c in a.table})
    noises = sorted({c.noise for c in a.table})
    noise = noises[0] if len(noises) == 1 else None
    tol = {(e.shape_spec, e.robot_count): e.eps_star for e in a.eps}
    for obj, ctl, k in sorted({(c.shape_spec, c.controller, c.robot_count) for c in a.table}):
        panels = _series_panels(rs, obj, ctl, k, periods, noise)
        if not panels:
            continue
        title = f"{display_name(obj)}, {k} robots, {ctl} controller"
        figs.append(("distances", f"Inter-robot distances (top; dashed: planned) and "
                     f"formation deviation (bottom; dashed: eps*) of {title}.",
                     figure_png(plot_distances(panels, title=title, tolerance=tol.get((obj, k)))),
                     f"distances_{slug(obj)}_{ctl}_k{k}.png"))
    summaries = {p["key"]: p for p in a.plans}
    seen = set()
    for p in sorted((p for p in rs.plans if plan_ok(p)), key=lambda p: p.get("request") != "least"):
        s = summaries.get(p.get("key")) or {}
        ident = (s.get("shape_spec"), s.get("robot_count"))
        if ident in seen:
            continue  # the same formation as the least plan
        seen.add(ident)
        fig, how = _plan_figure(p, radius, mode, height,
                                eps_text(s.get("eps_star"), bool(s.get("eps_star_capped")), radius))
        figs.append(("plans", f"Plan for {ident[0]} with {ident[1]} robots (request "
                     f"{p.get('request')}; drawn from {how}).", figure_png(fig),
                     f"plan_{slug(str(ident[0]))}_k{ident[1]}.png"))
    groups = []
    for e in a.eps:
        pts = [(f["max_formation_error"], f["outcome"]) for f in map(episode_fields, rs.episodes)
               if f is not None and f["status"] == "ok"
               and (f["shape_spec"], f["controller"], f["robot_count"])
               == (e.shape_spec, e.controller, e.robot_count)]
        groups.append({"label": f"{e.shape_spec} k={e.robot_count}", "controller": e.controller,
                       "tolerance": e.eps_star, "capped": bool(e.eps_star_capped),
                       "points": pts})
    if groups:
        figs.append(("eps", "Measured max formation error per episode of every grid "
                     "(colour and marker: outcome) against the plan's certified eps* (black "
                     "bar; dashed with an arrow where eps* reached the robot radius, the cap of "
                     "the test: a lower bound, not a measured limit), one panel per controller.",
                     figure_png(plot_eps(groups)), "eps.png"))
    if a.tipping:
        figs.append(("tipping", "Tipping: each object's quasi-static critical slope (push at the "
                     "band's middle and at its worst end; pi/2 = never) against the slope, with "
                     "the episodes that tipped over.", figure_png(plot_tipping(list(a.tipping))),
                     "tipping.png"))
    if a.heatmap:
        h = a.heatmap
        panels = []
        for p in h["panels"]:
            mark = label_for(h["shape_spec"], p["robot_count"], a.least_k)
            panels.append({"label": f"{h['shape_spec']} k={p['robot_count']}"
                           + (f" ({mark})" if mark else "") + f", {p['controller']}",
                           "periods": h["periods"], "noises": h["noises"],
                           "rates": [[np.nan if v is None else v for v in row]
                                     for row in p["rates"]], "counts": p["counts"]})
        figs.append(("heatmap", f"Success rate of {h['shape_spec']} over control period and "
                     "noise.", figure_png(plot_heatmap(panels)), "heatmap.png"))
    return figs

