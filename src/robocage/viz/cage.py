"""Figure of a caging check: object at its pose, robots, C-obstacle slice, escape path.

Lengths in metres, object frame. The C-obstacle slice is the set of object positions at which
the object, at the start orientation, overlaps a robot (``robocage.cspace.c_obstacle``). The
legend sits below the axes (never over the data), robot numbers carry a halo, and the title
is short and names the planar mode and the units.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import VERDICT_COLORS, fill_geometry, pyplot
from .plan import field_of, legend_below, mode_note, shape_label, text_halo

__all__ = ["plot_cage", "VERDICT_COLORS"]


def _outline(shape: Any, pose: Any) -> np.ndarray:
    from ..shapes import Disk, transform_points

    if isinstance(shape, Disk):
        a = np.linspace(0.0, 2 * np.pi, 97)
        pts = np.column_stack([np.cos(a), np.sin(a)]) * shape.radius + np.asarray(shape.center)
    elif hasattr(shape, "pieces"):  # several pieces: closed rings separated by NaN rows
        rings = [np.vstack([p.vertices, p.vertices[:1], [[np.nan, np.nan]]]) for p in shape.pieces]
        pts = np.vstack(rings)[:-1]
    else:
        pts = np.vstack([shape.vertices, shape.vertices[:1]])
    return transform_points(pts, pose)


def plot_cage(result: Any, ax: Any = None, *, show_obstacle: bool = True,
              outlines: int = 6, title: bool = True) -> Any:
    """Draw a `CageResult`.

    Parameters
    ----------
    result : CageResult
        The check (lengths in m, object frame).
    ax : matplotlib Axes, optional
        Drawn on a new figure if omitted.
    show_obstacle : bool
        Fill the C-obstacle slice at the start orientation (where the object's reference
        point cannot be at that orientation).
    outlines : int
        Number of object outlines drawn along the escape path (besides start and end).
    title : bool
        Put the shape, verdict, band and time, and the planar mode, in the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..cspace import c_obstacle

    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.4))
    robots = np.asarray(field_of(result, "robot_positions", "robots"), float).reshape(-1, 2)
    r = float(result.robot_radius)
    pose = tuple(result.pose)
    if show_obstacle:
        co = c_obstacle(result.shape, robots, r, pose[2], inscribed=True)
        fill_geometry(ax, co, color="#9bb7d4", alpha=0.5, lw=0,
                      label="C-obstacle at start angle")
    for i, (x, y) in enumerate(robots):
        ax.add_patch(plt.Circle((x, y), r if r > 0 else 0.01, color="#444444", alpha=0.8,
                                label="robots" if i == 0 else None, gid=f"robot{i}"))
        ax.text(x, y, str(i), ha="center", va="center", fontsize=8, fontweight="bold",
                color="black", path_effects=text_halo(), zorder=5)
    start = _outline(result.shape, pose)
    ax.plot(start[:, 0], start[:, 1], color="black", lw=1.5, label="object at start")
    ax.plot([pose[0]], [pose[1]], "k+", ms=8, label="object-frame origin")
    path = result.escape_path
    if path is not None and len(path) > 1:
        path = np.asarray(path, float)
        ax.plot(path[:, 0], path[:, 1], color=VERDICT_COLORS["escapes"], lw=1.5,
                label="escape path (object-frame origin)")
        idx = np.unique(np.linspace(0, len(path) - 1, outlines + 2).round().astype(int))[1:]
        for j in idx:
            o = _outline(result.shape, path[j])
            ax.plot(o[:, 0], o[:, 1], color=VERDICT_COLORS["escapes"], lw=0.8, alpha=0.6)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        verdict = str(getattr(result.verdict, "value", result.verdict))
        secs = float(field_of(result, "certify_seconds", "seconds", 0.0) or 0.0)
        ax.set_title(f"{shape_label(result.shape)}: {verdict} (band {result.band:.2g} m, "
                     f"{secs * 1000:.0f} ms)\n{mode_note(result.shape)}", fontsize=9,
                     color=VERDICT_COLORS.get(verdict, "black"))
    legend_below(ax)
    return ax.figure
