"""Figures of the experiment report (success rates, inter-robot distances, eps*, heatmaps).

Every function returns a matplotlib ``Figure`` (or draws on ``ax`` when given) and takes
precomputed statistics (lists, dicts, cells), so the experiments package decides what to
plot and this module only how; it never imports `robocage.experiments`. Lengths in metres,
times in seconds (periods are labelled in ms).

Colours are colour-blind safe: rates use the ``cividis`` map (dark blue to yellow, no
red-green), outcomes the Okabe-Ito palette with one marker shape each. Figures are at most
11 inches (1100 px at the report's 100 dpi) wide, with text of at least 9 points.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely

from . import OUTCOME_COLORS, OUTCOME_MARKERS, SEQUENTIAL_CMAP, pyplot
from . import figure_png as _figure_png

__all__ = [
    "figure_png",
    "png_base64",
    "plot_success",
    "plot_formation_error",
    "plot_breaking",
    "plot_distances",
    "plot_plan",
    "plot_eps",
    "plot_heatmap",
    "plot_summary",
    "plot_tipping",
    "OUTCOME_COLORS",
]

#: widest report figure (inches; 1100 px at 100 dpi)
MAX_WIDTH = 11.0


def figure_png(fig, dpi: int = 100) -> bytes:
    """Render ``fig`` to PNG bytes and close it."""
    return _figure_png(fig, dpi=dpi)


#: line colours (Okabe-Ito order)
LINE_COLORS = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#56B4E9", "#CC79A7", "#000000",
               "#F0E442"]


def _text_colour(rate: float) -> str:
    """Black on the light (high) end of cividis, white on the dark end."""
    return "black" if rate >= 0.45 else "white"


def png_base64(png: bytes) -> str:
    """Encode PNG bytes as base64 text (for HTML ``data:`` URLs)."""
    return base64.b64encode(png).decode("ascii")


def _ms(period: float) -> str:
    return f"{period * 1000:.0f} ms"


def plot_success(cells: Sequence[Any], ax: Any = None, noise: float | None = None) -> Any:
    """Success rate per (object, robot count, controller) row and control period column.

    Parameters
    ----------
    cells : sequence of Cell
        Precomputed cells (`robocage.experiments.analysis.success_cells`): objects with
        ``shape_spec``, ``controller``, ``robot_count``, ``period`` (s), ``noise`` (m),
        ``n``, ``successes`` and ``rate``.
    noise : float, optional
        Only cells with this control noise (m); default: the most common noise.
    """
    if hasattr(cells, "episodes"):
        raise TypeError("plot_success takes precomputed cells, not a results set: "
                        "use robocage.experiments.analysis.success_cells first")
    cells = [c for c in cells if c.n > 0]
    if noise is None and cells:
        noises = [c.noise for c in cells]
        noise = max(set(noises), key=noises.count)
    cells = [c for c in cells if noise is None or abs(c.noise - noise) <= 0.5e-6]
    rows = sorted({(c.shape_spec, c.robot_count, c.controller) for c in cells})
    cols = sorted({c.period for c in cells})
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(min(MAX_WIDTH, 1.3 * max(len(cols), 1) + 4.2),
                                        0.36 * max(len(rows), 1) + 1.3), layout="constrained")
    else:
        fig = ax.figure
    grid = np.full((len(rows), len(cols)), np.nan)
    for c in cells:
        grid[rows.index((c.shape_spec, c.robot_count, c.controller)), cols.index(c.period)] = c.rate
    im = ax.imshow(grid, vmin=0, vmax=1, cmap=SEQUENTIAL_CMAP, aspect="auto")
    for c in cells:
        i, j = rows.index((c.shape_spec, c.robot_count, c.controller)), cols.index(c.period)
        ax.text(j, i, f"{c.successes}/{c.n}", ha="center", va="center", fontsize=9,
                color=_text_colour(c.rate or 0.0))
    ax.set_xticks(range(len(cols)), [_ms(p) for p in cols])
    ax.set_yticks(range(len(rows)), [f"{o}  k={k}  {m}" for o, k, m in rows])
    ax.set_xlabel("control period")
    ax.set_title(f"success rate (noise {noise if noise is not None else '-'} m)")
    fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02, label="delivered / finished")
    return fig


def plot_formation_error(rows: Sequence[Mapping[str, Any]], ax: Any = None) -> Any:
    """Plot the formation error against the control period (Fig. 12), one panel per mode.

    Parameters
    ----------
    rows : sequence of dict
        `robocage.experiments.analysis.formation_error_stats` rows: ``shape_spec``,
        ``controller``, ``robot_count`` and ``periods``, a list of dicts with ``period`` (s),
        ``max_error_mean`` and ``mean_error_mean`` (m, or None).
    ax : matplotlib Axes, optional
        Draw every mode into this one axes instead of one panel per mode.
    """
    plt = pyplot()
    modes = sorted({r["controller"] for r in rows}, key=lambda m: (m != "virtual", m)) or [""]
    if ax is None:
        fig, axes = plt.subplots(1, len(modes), figsize=(4.4 * len(modes) + 2.2, 4.0),
                                 squeeze=False, sharey=True, layout="constrained")
        panel = {m: axes[0, i] for i, m in enumerate(modes)}
    else:
        fig = ax.figure
        panel = {m: ax for m in modes}
    colors = LINE_COLORS
    objs = sorted({(r["shape_spec"], r["robot_count"]) for r in rows})
    for r in rows:
        a = panel[r["controller"]]
        col = colors[objs.index((r["shape_spec"], r["robot_count"])) % len(colors)]
        ps = [p["period"] * 1000 for p in r["periods"]]
        idx = objs.index((r["shape_spec"], r["robot_count"]))
        a.plot(ps, [p["max_error_mean"] * 100 for p in r["periods"]], "-",
               marker="osD^vPX*"[(idx // len(colors)) % 8], color=col,
               label=f"{r['shape_spec']} k={r['robot_count']}")
        mean = [(q, p["mean_error_mean"] * 100)
                for q, p in zip(ps, r["periods"], strict=True) if p["mean_error_mean"] is not None]
        if mean:
            a.plot(*zip(*mean, strict=True), "--", color=col, alpha=0.6)
    for m, a in panel.items():
        a.set_xlabel("control period (ms)")
        a.set_title(f"{m} controller: max (solid), mean (dashed)", fontsize=10)
    first = panel[modes[0]]
    first.set_ylabel("formation error (cm)")
    if rows:
        panel[modes[-1]].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot_breaking(rows: Sequence[Mapping[str, Any]], ax: Any = None) -> Any:
    """Plot what breaks a cage: certified eps* next to the breaking point, per search.

    Parameters
    ----------
    rows : sequence of dict
        `robocage.experiments.breaking.BreakingRow` JSON: ``label`` (str),
        ``eps_star`` (m or None), ``axis`` (``"noise"`` or ``"leader_speed"``),
        ``breaking_value`` (m or m/s, None when it never broke) and
        ``error_at_breaking`` (m or None).
    """
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(rows) + 2.0), 4.0),
                               layout="constrained")
    else:
        fig = ax.figure
    x = np.arange(len(rows))
    w = 0.27

    def vals(name: str) -> list[float]:
        return [np.nan if r.get(name) is None else float(r[name]) * 100 for r in rows]

    ax.bar(x - w, vals("eps_star"), w, color="#0072B2", label="certified eps*")
    sig = [np.nan if r.get("axis") != "noise" or r.get("breaking_value") is None
           else float(r["breaking_value"]) * 100 for r in rows]
    ax.bar(x, sig, w, color="#E69F00", hatch="//", label="breaking sigma")
    ax.bar(x + w, vals("error_at_breaking"), w, color="#D55E00",
           label="max formation error at breaking")
    for i, r in enumerate(rows):
        if r.get("breaking_value") is None:
            ax.text(i, 0.0, "not broken\nin range", ha="center", va="bottom", fontsize=7,
                    rotation=90)
    ax.set_xticks(x, [r["label"] for r in rows], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("cm")
    ax.set_title("what breaks a cage (success < 50%)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot_distances(panels: Sequence[Mapping[str, Any]], title: str = "",
                   tolerance: float | None = None):
    """Inter-robot distances and formation deviation over time (like the paper's Figs. 10-14).

    Parameters
    ----------
    panels : sequence of dict
        One per column (control period), with keys ``label`` (str), ``t`` (T,) in s,
        ``distances`` (T, P) inter-robot distances in m, ``planned`` (P,) planned
        distances in m, optional ``pairs`` (P, 2) robot indices of the columns (default:
        adjacent pairs), ``deviation`` (T,) formation deviation in m and ``outcome`` (str).
    title : str
    tolerance : float, optional
        Certified tolerance eps* (m), drawn on the deviation plots.
    """
    plt = pyplot()
    n = max(len(panels), 1)
    has_dev = any(p.get("deviation") is not None for p in panels)
    nrows = 2 if has_dev else 1
    fig, axes = plt.subplots(nrows, n, figsize=(min(MAX_WIDTH, 3.6 * n + 0.4), 2.8 * nrows),
                             squeeze=False, layout="constrained")
    for j, p in enumerate(panels):
        ax = axes[0, j]
        t = np.asarray(p["t"], dtype=float)
        d = np.asarray(p["distances"], dtype=float)
        if d.ndim == 1:
            d = d[:, None]
        colors = LINE_COLORS
        pairs = p.get("pairs") or [(i, (i + 1) % d.shape[1]) for i in range(d.shape[1])]
        for i in range(d.shape[1]):
            a, b = pairs[i]
            ax.plot(t, d[:, i], lw=1.0, color=colors[i % len(colors)], label=f"d{a}{b}")
        for i, v in enumerate(np.asarray(p.get("planned", []), dtype=float).ravel()):
            ax.axhline(v, ls="--", lw=0.8, color=colors[i % len(colors)])
        outcome = p.get("outcome")
        ax.set_title(f"{p.get('label', '')}" + (f" ({outcome})" if outcome else ""),
                     color=OUTCOME_COLORS.get(outcome or "", "black"), fontsize=10)
        ax.set_xlabel("t (s)")
        if j == 0:
            ax.set_ylabel("inter-robot distance (m)")
        if has_dev:
            ax2 = axes[1, j]
            dev = p.get("deviation")
            if dev is not None:
                ax2.plot(t[: len(dev)], np.asarray(dev, dtype=float), lw=1.0, color="#444")
            if tolerance is not None:
                ax2.axhline(tolerance, color="#D55E00", ls="--", lw=1.0, label="eps*")
                ax2.legend(loc="upper right", fontsize=8)
            ax2.set_xlabel("t (s)")
            if j == 0:
                ax2.set_ylabel("formation deviation (m)")
    if panels:
        axes[0, 0].legend(loc="best", fontsize=7, ncol=2)
    if title:
        fig.suptitle(title)
    return fig


def plot_plan(shape, positions: Any, robot_radius: float, title: str = "",
              tolerance: float | None = None, ax=None):
    """Draw the object (object frame) and the planned robot discs, in boundary order.

    Parameters
    ----------
    shape : Shape
        Planar caging shape.
    positions : array_like, shape (k, 2)
        Planned robot centres (m), object frame.
    robot_radius : float
        Robot radius (m).
    tolerance : float, optional
        Certified tolerance eps* (m): drawn as a dashed circle of radius ``eps*`` around
        each centre.
    """
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(4, 4), layout="constrained")
    else:
        fig = ax.figure
    geom = shape.to_shapely((0.0, 0.0, 0.0))
    for part in shapely.get_parts(geom):  # every piece of a multi-piece object
        xs, ys = part.exterior.xy
        ax.fill(xs, ys, color="#c9d6ea", ec="#1f4e79", lw=1.2)
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    for i, (x, y) in enumerate(pos):
        ax.add_patch(plt.Circle((x, y), robot_radius, color="#f4a261", ec="#9c4a00", lw=1.0,
                                alpha=0.85))
        if tolerance:
            ax.add_patch(plt.Circle((x, y), tolerance, fill=False, ls="--", ec="#D55E00", lw=0.8))
        ax.text(x, y, str(i), ha="center", va="center", fontsize=8)
    if len(pos) > 1:
        loop = np.vstack([pos, pos[:1]])
        ax.plot(loop[:, 0], loop[:, 1], ":", color="#555", lw=0.8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return fig


def plot_eps(groups: Sequence[Mapping[str, Any]], ax=None):
    """Measured max formation error of each episode against the certified eps* of its plan.

    One panel per controller (rows), the (object, robots) groups along x.

    Parameters
    ----------
    groups : sequence of dict
        One per (object, robots, controller): ``label`` (str, the x tick), ``tolerance``
        (eps*, m, or None), optional ``capped`` (bool: eps* reached the robot radius, the cap
        of the test, so it is a lower bound, drawn dashed with an arrow), optional
        ``controller`` (str, the panel) and ``points``, a list of
        ``(max_formation_error (m), outcome)`` pairs.
    ax : matplotlib Axes, optional
        Draw every group into this one axes.
    """
    plt = pyplot()
    modes = list(dict.fromkeys(g.get("controller", "") for g in groups)) or [""]
    labels = list(dict.fromkeys(g["label"] for g in groups))
    if ax is None:
        fig, axes = plt.subplots(len(modes), 1, figsize=(MAX_WIDTH, 2.9 * len(modes) + 1.2),
                                 squeeze=False, sharex=True, sharey=True, layout="constrained")
        panel = {m: axes[i, 0] for i, m in enumerate(modes)}
    else:
        fig = ax.figure
        panel = {m: ax for m in modes}
    rng = np.random.default_rng(0)  # jitter only, fixed seed
    seen: set = set()
    capped_seen = False
    for g in groups:
        a = panel[g.get("controller", "")]
        i = labels.index(g["label"])
        for err, outcome in g["points"]:
            if err is None:
                continue
            lab = outcome if outcome not in seen else None
            seen.add(outcome)
            a.scatter(i + rng.uniform(-0.2, 0.2), err, s=22, marker=OUTCOME_MARKERS.get(outcome, "o"),
                      color=OUTCOME_COLORS.get(outcome, "#333"), label=lab, zorder=3,
                      edgecolors="white", linewidths=0.4)
        tol = g.get("tolerance")
        if tol is None:
            continue
        if g.get("capped"):
            a.hlines(tol, i - 0.38, i + 0.38, color="black", lw=1.6, ls=(0, (3, 2)), zorder=4,
                     label=None if capped_seen else "eps* >= this (cap of the test)")
            a.annotate("", (i, tol * 1.6), (i, tol), zorder=4,
                       arrowprops={"arrowstyle": "->", "lw": 1.2, "color": "black"})
            capped_seen = True
        else:
            a.hlines(tol, i - 0.38, i + 0.38, color="black", lw=2.2, zorder=4,
                     label="eps* (certified)" if "eps" not in seen else None)
            seen.add("eps")
    errs = [e for g in groups for e, _ in g["points"] if e is not None and e > 0]
    log = bool(errs) and max(errs) / min(errs) > 30
    for m, a in panel.items():
        if log:
            a.set_yscale("log")
        a.set_ylabel("max formation error (m)", fontsize=9)
        a.set_title(f"{m} controller" if m else "", fontsize=10, loc="left")
        a.grid(axis="y", alpha=0.3)
        a.tick_params(labelsize=9)
    bottom = panel[modes[-1]]
    bottom.set_xticks(range(len(labels)), labels, rotation=35, ha="right", fontsize=9)
    handles, names = [], []
    for a in panel.values():
        for h, n in zip(*a.get_legend_handles_labels(), strict=True):
            if n not in names:
                handles.append(h)
                names.append(n)
    if handles:
        fig.legend(handles, names, fontsize=9, loc="outside upper center", ncols=min(len(names), 5))
    return fig


def plot_heatmap(panels: Sequence[Mapping[str, Any]], title: str = ""):
    """Success rate over control period (x) and noise (y), one panel per robot count.

    Parameters
    ----------
    panels : sequence of dict
        ``label`` (str), ``periods`` (P,) in s, ``noises`` (M,) in m, ``rates`` (M, P) in
        [0, 1] or NaN for missing cells, ``counts`` (M, P) as ``"s/n"`` strings.
    """
    plt = pyplot()
    n = max(len(panels), 1)
    fig, axes = plt.subplots(1, n, figsize=(min(MAX_WIDTH, 4.3 * n + 1.0), 3.8), squeeze=False,
                             layout="constrained")
    im = None
    for ax, p in zip(axes[0], panels, strict=False):
        rates = np.asarray(p["rates"], dtype=float)
        im = ax.imshow(rates, origin="lower", vmin=0, vmax=1, cmap=SEQUENTIAL_CMAP, aspect="auto")
        for i in range(rates.shape[0]):
            for j in range(rates.shape[1]):
                r = rates[i, j]
                ax.text(j, i, p["counts"][i][j], ha="center", va="center", fontsize=9,
                        color=_text_colour(0.0 if not np.isfinite(r) else float(r)))
        ax.set_xticks(range(len(p["periods"])), [_ms(v) for v in p["periods"]], rotation=30)
        ax.set_yticks(range(len(p["noises"])), [f"{v:g} m" for v in p["noises"]])
        ax.set_xlabel("control period")
        ax.set_ylabel("control noise")
        ax.set_title(p["label"], fontsize=10)
    if im is not None:
        fig.colorbar(im, ax=list(axes[0]), fraction=0.04, pad=0.02, label="success rate")
    if title:
        fig.suptitle(title)
    return fig


def plot_summary(summary, ax=None):
    """Bar chart of a `SweepSummary`."""
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(4, 2.5), layout="constrained")
    else:
        fig = ax.figure
    names = ["ok", "errors", "skipped"]
    vals = [summary.ok, summary.errors, summary.skipped]
    ax.bar(names, vals, color=["#0072B2", "#D55E00", "#7F7F7F"])
    ax.set_ylabel("episodes")
    ax.set_title(f"sweep: {summary.episodes_per_second:.2f} episodes/s")
    return fig


def plot_tipping(rows: Sequence[Mapping[str, Any]], ax: Any = None) -> Any:
    """Tipping prediction against the simulation, one bar group per object.

    ``rows``: ``shape_spec``, ``critical_slope`` and ``critical_slope_worst`` (rad; None for a
    ball), ``slope`` (rad), ``episodes``, ``tipped``, ``prediction``, ``agreement``. Bars: the
    critical slope with the push at the band's middle and at its worst end (capped at
    pi/2: never), the dashed line the slope; above each group the verdict and the tipped
    episodes (``n/N``).
    """
    fig = None
    if ax is None:
        fig, ax = pyplot().subplots(figsize=(min(MAX_WIDTH, 2.0 + 1.6 * max(1, len(rows))), 3.8))
    cap = 0.5 * np.pi
    x = np.arange(len(rows))
    mid = [min(cap, r["critical_slope"]) if r.get("critical_slope") is not None else np.nan for r in rows]
    worst = [min(cap, r["critical_slope_worst"]) if r.get("critical_slope_worst") is not None
             else np.nan for r in rows]
    ax.bar(x - 0.2, mid, 0.4, color=LINE_COLORS[0], label="critical slope (push at the band's middle)")
    ax.bar(x + 0.2, worst, 0.4, color=LINE_COLORS[1], label="critical slope (worst push height)")
    slopes = {r["slope"] for r in rows if r.get("slope") is not None}
    for sl in slopes:
        ax.axhline(sl, color="black", ls="--", lw=1)
    for i, r in enumerate(rows):
        ax.text(i, cap * 1.02, f"{r.get('prediction') or '-'}\ntipped {r['tipped']}/{r['episodes']}"
                f"\n{r.get('agreement')}", ha="center", va="bottom", fontsize=9)
    ax.set_xticks(x, [str(r["shape_spec"]) for r in rows], fontsize=9)
    ax.set_ylim(0, cap * 1.35)
    ax.set_ylabel("slope angle (rad)")
    ax.set_title("Tipping: quasi-static prediction against the simulation (dashed: the slope)",
                 fontsize=10)
    ax.legend(fontsize=9, loc="lower right")
    return fig if fig is not None else ax
