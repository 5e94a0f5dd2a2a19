"""Figure of a robust caging plan (paper Figs. 5 and 6).

Panels: (1) the object, ``O+``, the contacts and the fine-tuned robots, object frame (m);
(2) the C-obstacles ``CO_i = c_i - O+`` of the robots at the start orientation and the
intersections of adjacent ones (Fig. 5), with the object's reference point; (3) the size of
``T_tau`` and the smallest scatter in ``T_tau`` as functions of tau (Fig. 6), on the plan's own
boundary samples when the enumeration fits the work bound (otherwise the figure says which
sampling it used), with the plan's tau marked.

Legends sit below their axes, outside the data; robot numbers carry a white halo and sit
beside the robot's normal arrow. The title is short (`shape_label`), and the planar
mode and units are written on every figure.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import fill_geometry, pyplot

__all__ = ["plot_plan", "shape_label", "mode_note"]


def field_of(obj: Any, new: str, old: str, default: Any = None) -> Any:
    """``obj.new``, else the 0.1 name ``obj.old`` (deprecation warnings silenced)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        if hasattr(obj, new):
            return getattr(obj, new)
        return getattr(obj, old, default)


def shape_label(shape: Any, limit: int = 28) -> str:
    """Return a short name for titles: the shape's name, or ``"polygon, 6 vertices"``.

    A raw polygon spec or a long name is never used as a title.

    Examples
    --------
    >>> from robocage.shapes import parse_shape
    >>> shape_label(parse_shape("paper:a"))
    'paper:a'
    >>> shape_label(parse_shape("polygon:0,0;1,0;1,1;0.5,1.5;0,1"))
    'polygon, 5 vertices'
    """
    name = str(getattr(shape, "name", "") or "")
    raw = name.lower().startswith("polygon:") or os.sep in name
    if name and len(name) <= limit and not raw:
        return name
    src = getattr(shape, "source", None)
    if src is not None and getattr(src, "file", None):
        base = os.path.basename(str(src.file))
        return base if len(base) <= limit else base[: limit - 3] + "..."
    verts = getattr(shape, "vertices", None)
    if verts is not None:
        return f"polygon, {len(verts)} vertices"
    r = getattr(shape, "radius", None)
    return f"circle, r = {r:g} m" if r is not None else type(shape).__name__.lower()


def mode_note(shape: Any, robot_height: float | None = None) -> str:
    """Return one line naming the planar mode and the units, e.g. for a figure's foot.

    Examples
    --------
    >>> from robocage.shapes import parse_shape
    >>> print(mode_note(parse_shape("paper:c"), 0.28))
    planar mode: band (section of the solid for z = 0..0.28 m); lengths in m
    """
    mode = str(getattr(shape, "planar_mode", "footprint"))
    src = getattr(shape, "source", None)
    h = robot_height if robot_height is not None else getattr(src, "robot_height", None)
    what = {"footprint": "footprint of the prism",
            "band": ("section of the solid in the robots' height band" if h is None else
                     f"section of the solid for z = 0..{h:g} m"),
            "projection": "whole ground projection of the solid"}.get(mode, mode)
    units = "lengths in m"
    if src is not None and getattr(src, "units", "m") != "m":
        units += f" (mesh file read in {src.units})"
    holes = len(getattr(src, "holes_filled", ()) or ()) if src is not None else 0
    filled = f"; {holes} hole(s) of the section filled" if holes else ""
    return f"planar mode: {mode} ({what}){filled}; {units}"


def draw_line(ax: Any, geom: Any, **kw: Any) -> None:
    import shapely

    first = True
    for part in shapely.get_parts(geom):
        if part.is_empty or part.geom_type != "Polygon":
            continue
        xy = np.asarray(part.exterior.coords)
        ax.plot(xy[:, 0], xy[:, 1], **(kw if first else {k: v for k, v in kw.items()
                                                        if k != "label"}))
        first = False


def legend_below(ax: Any, handles: Any = None, labels: Any = None) -> Any:
    """Put the legend under the axes, below the tick labels and the x label: never on data."""
    from matplotlib.transforms import offset_copy

    below = offset_copy(ax.transAxes, fig=ax.figure, y=-36, units="points")
    kw = dict(loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below, ncol=2,
              fontsize=7, frameon=False)
    if handles is None:
        return ax.legend(**kw)
    return ax.legend(handles, labels, **kw)


def text_halo() -> list:
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=2.5, foreground="white")]


def _draw_robots(ax: Any, plan: Any, quad_segs: int) -> None:
    plt = pyplot()
    shape, r = plan.shape, float(plan.robot_radius)
    obj = shape.to_shapely(quad_segs=quad_segs)
    oplus = obj.buffer(r, quad_segs=quad_segs) if r > 0 else obj
    fill_geometry(ax, obj, color="#c9c9c9", lw=0, label="object O")
    draw_line(ax, oplus, color="#555555", ls="--", lw=1, label="O+ = O (+) robot disk")
    pos = np.asarray(field_of(plan, "robot_positions", "positions"), float).reshape(-1, 2)
    con = np.asarray(field_of(plan, "contact_points", "contacts"), float).reshape(-1, 2)
    nrm = np.asarray(plan.normals, float).reshape(-1, 2)
    for i, (x, y) in enumerate(pos):
        ax.add_patch(plt.Circle((x, y), r, fill=False, color="#1f77b4", lw=1.5,
                                label="robots (fine-tuned)" if i == 0 else None, gid=f"robot{i}"))
    ax.plot(con[:, 0], con[:, 1], "k.", ms=5, label="contacts on O+")
    scale = 0.25 * max(float(shape.rho), r, 1e-6)
    ax.quiver(con[:, 0], con[:, 1], nrm[:, 0], nrm[:, 1], angles="xy", scale_units="xy",
              scale=1.0 / scale, width=0.004, color="#444444", label="outward normals")
    cyc = np.vstack([con, con[:1]])
    ax.plot(cyc[:, 0], cyc[:, 1], color="#9467bd", lw=0.8, alpha=0.7, label="formation order")
    # numbers beside the normal arrow (which runs through the robot centre), with a halo
    tang = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    for i, (p, t) in enumerate(zip(pos, tang, strict=True)):
        q = p + 0.6 * r * t
        ax.text(q[0], q[1], str(i), ha="center", va="center", fontsize=9, fontweight="bold",
                color="#1f4e8c", path_effects=text_halo(), zorder=5)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _draw_obstacles(ax: Any, plan: Any, quad_segs: int) -> None:
    from shapely import affinity

    shape, r = plan.shape, float(plan.robot_radius)
    obj = shape.to_shapely(quad_segs=quad_segs)
    oplus = obj.buffer(r, quad_segs=quad_segs) if r > 0 else obj
    neg = affinity.scale(oplus, -1.0, -1.0, origin=(0.0, 0.0))
    pos = np.asarray(field_of(plan, "robot_positions", "positions"), float).reshape(-1, 2)
    cos = [affinity.translate(neg, float(x), float(y)) for x, y in pos]
    for i, g in enumerate(cos):
        fill_geometry(ax, g, color="#9bb7d4", alpha=0.35, lw=0,
                      label="C-obstacles c_i - O+ (theta = 0)" if i == 0 else None)
        draw_line(ax, g, color="#4a78a8", lw=0.8)
    k = len(cos)
    first = True
    for i in range(k):
        inter = cos[i].intersection(cos[(i + 1) % k])
        if not inter.is_empty and inter.area > 0:
            fill_geometry(ax, inter, color="#e377c2", alpha=0.8, lw=0,
                          label="adjacent intersections" if first else None)
            first = False
    ax.plot([0.0], [0.0], "k+", ms=10, mew=2, label="object-frame origin (start)")
    ax.set_title(f"C-obstacles at theta = 0: e_t {plan.e_t:.3f} m, tau_max {plan.tau_max:.3f} m",
                 fontsize=9)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("reference point x (m)")
    ax.set_ylabel("reference point y (m)")


def _draw_profile(ax: Any, plan: Any, max_formations: int) -> None:
    params = getattr(plan, "params", {}) or {}
    n_plan = params.get("samples")
    kwargs: dict[str, Any] = {"max_formations": max_formations}
    if n_plan:
        kwargs["samples"] = int(n_plan)
    prof = plan.tau_profile(**kwargs)
    taus = np.asarray(prof["tau"], dtype=float)
    size = np.asarray(prof["size"], dtype=float)
    best = np.array([np.nan if v is None else v for v in prof["best_scatter"]], float)
    k = field_of(plan, "robot_count", "k")
    if len(taus):
        ax.semilogy(taus, np.maximum(size, 0.5), color="k", label="|T_tau|")
    ax.set_xlabel("tau (m)")
    ax.set_ylabel("|T_tau| (formations)")
    ax2 = ax.twinx()
    if len(taus):
        ax2.plot(taus, best, color="#2ca02c", label="smallest scatter in T_tau")
    ax2.set_ylabel("smallest scatter (m^3)", color="#2ca02c")
    a = float(params.get("alpha", 0.7))
    ax.axvline(float(plan.tau), color="#1f77b4", ls="-", lw=1.5,
               label=f"plan's tau = {a:g} tau_max = {plan.tau:.3f} m")
    same = n_plan is not None and int(prof["samples"]) == int(n_plan)
    if prof["tau_max"] and not same:
        ax.axvline(a * prof["tau_max"], color="#1f77b4", ls="--", lw=1,
                   label=f"{a:g} tau_max on these samples = {a * prof['tau_max']:.3f} m")
    if same:
        where = f"on the plan's {prof['samples']} samples"
    else:
        plan_n = f"plan: {n_plan}" if n_plan else "plan: finer"
        where = f"on {prof['samples']} samples ({plan_n}; coarser to bound the enumeration)"
    ax.set_title(f"k = {k}: T_tau and scatter\n{where}", fontsize=9)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    legend_below(ax, h1 + h2, l1 + l2)


def plot_plan(plan: Any, path: Any = None, *, ax: Any = None, profile: bool = True,
              profile_max_formations: int = 3_000_000, quad_segs: int = 32) -> Any:
    """Draw a `Plan`.

    Parameters
    ----------
    plan : Plan
        The plan (lengths in m, object frame).
    path : str or PathLike, optional
        Also save the figure there (``.png``, ``.pdf``, ``.svg``; the directory must exist).
    ax : matplotlib Axes or sequence of Axes, optional
        One Axes: only the robots panel is drawn into it. A sequence: the panels in order
        (robots, C-obstacles, T_tau). Default: a new figure with all panels.
    profile : bool
        Add the Fig. 6 panel (|T_tau| and best scatter versus tau), computed by
        ``plan.tau_profile`` on the plan's own samples when the enumeration fits
        ``profile_max_formations``.
    profile_max_formations : int
        Work bound of the profile (number of immobilizing formations enumerated).
    quad_segs : int
        Segments per quarter circle when disks and ``O+`` are drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if isinstance(ax, (str, os.PathLike)) and path is None:  # plan.plot("out.png")
        path, ax = ax, None
    target = None
    if path is not None:
        from .._result import FIGURE_SUFFIXES, check_output_path

        target = check_output_path(path, FIGURE_SUFFIXES, what="plan figure")
    plt = pyplot()
    if ax is None:
        ncols = 3 if profile else 2
        fig, axes = plt.subplots(1, ncols, figsize=(5.4 * ncols, 5.6))
        axes = list(np.atleast_1d(axes))
    elif isinstance(ax, (list, tuple, np.ndarray)):
        axes = list(np.ravel(ax))
        fig = axes[0].figure
    else:
        axes = [ax]
        fig = ax.figure
    _draw_robots(axes[0], plan, quad_segs)
    legend_below(axes[0])
    if len(axes) > 1:
        _draw_obstacles(axes[1], plan, quad_segs)
        legend_below(axes[1])
    if len(axes) > 2 and profile:
        _draw_profile(axes[2], plan, profile_max_formations)
    k = field_of(plan, "robot_count", "k")
    eps = field_of(plan, "eps_star", "tolerance")
    capped = bool(getattr(plan, "eps_star_capped", False))
    tol = "-" if eps is None else (f">= {eps:.3f} m (cap)" if capped else f"{eps:.3f} m")
    title = f"{shape_label(plan.shape)}: {k} robots, {plan.verdict}, eps* {tol}"
    note = mode_note(plan.shape, (getattr(plan, "params", {}) or {}).get("robot_height"))
    if len(axes) == 1:
        axes[0].set_title(f"{title}\n{note}", fontsize=8)
    else:
        axes[0].set_title("object, O+ and robots (object frame)", fontsize=9)
        fig.suptitle(title, fontsize=11)
        fig.tight_layout(rect=(0, 0.03, 1, 0.97))
        # the note goes under the lowest legend (a saved figure grows to show it)
        fig.canvas.draw()
        rend = fig.canvas.get_renderer()
        low = [leg.get_window_extent(rend).y0 / fig.bbox.height
               for a in axes if (leg := a.get_legend()) is not None]
        y = min([0.005, *[v - 0.01 for v in low]])
        fig.text(0.5, y, note, ha="center", va="top", fontsize=8, color="#444444")
    if target is not None:
        from .._result import make_parents

        make_parents(target)  # the one output policy: missing folders are created
        fig.savefig(target, dpi=130, bbox_inches="tight")
    return fig
