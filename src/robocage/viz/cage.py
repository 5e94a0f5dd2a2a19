"""Figure of a caging check: object at its pose, robots, C-obstacle slice, escape path.

Lengths in metres. The C-obstacle slice is the set of object positions at which the object,
at the start orientation, overlaps a robot (``robocage.cspace.c_obstacle``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import fill_geometry, pyplot

__all__ = ["plot_cage", "VERDICT_COLORS"]

VERDICT_COLORS = {"caged": "#2a9d4b", "escapes": "#d62728", "uncertain": "#ff7f0e"}


def _outline(shape, pose) -> np.ndarray:
    from ..shapes import Disk, transform_points

    if isinstance(shape, Disk):
        a = np.linspace(0.0, 2 * np.pi, 97)
        pts = np.column_stack([np.cos(a), np.sin(a)]) * shape.radius
    else:
        pts = np.vstack([shape.vertices, shape.vertices[:1]])
    return transform_points(pts, pose)


def plot_cage(result: Any, ax: Any = None, *, show_obstacle: bool = True,
              outlines: int = 6, title: bool = True) -> Any:
    """Draw a :class:`~robocage.cspace.CageResult`.

    Parameters
    ----------
    result : CageResult
    ax : matplotlib Axes, optional
        Drawn on a new figure if omitted.
    show_obstacle : bool
        Fill the C-obstacle slice at the start orientation (where the object's reference
        point cannot be at that orientation).
    outlines : int
        Number of object outlines drawn along the escape path (besides start and end).
    title : bool
        Put verdict, band and time in the title.

    Returns
    -------
    matplotlib Axes
    """
    from ..cspace import c_obstacle

    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    robots = np.asarray(result.robots)
    r = float(result.robot_radius)
    if show_obstacle:
        co = c_obstacle(result.shape, robots, r, result.pose[2], inscribed=True)
        fill_geometry(ax, co, color="#9bb7d4", alpha=0.5, lw=0,
                       label="C-obstacle at start angle")
    for i, (x, y) in enumerate(robots):
        ax.add_patch(plt.Circle((x, y), r if r > 0 else 0.01, color="#444444", alpha=0.8,
                                label="robots" if i == 0 else None))
    start = _outline(result.shape, result.pose)
    ax.plot(start[:, 0], start[:, 1], color="black", lw=1.5, label="object at start")
    ax.plot([result.pose[0]], [result.pose[1]], "k+", ms=8)
    path = result.escape_path
    if path is not None and len(path) > 1:
        ax.plot(path[:, 0], path[:, 1], color=VERDICT_COLORS["escapes"], lw=1.5,
                label="escape path (reference point)")
        idx = np.unique(np.linspace(0, len(path) - 1, outlines + 2).round().astype(int))[1:]
        for j in idx:
            o = _outline(result.shape, path[j])
            ax.plot(o[:, 0], o[:, 1], color=VERDICT_COLORS["escapes"], lw=0.8, alpha=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(f"{result.verdict} (band {result.band * 100:.2g} cm, "
                     f"{result.seconds * 1000:.0f} ms)",
                     color=VERDICT_COLORS.get(result.verdict, "black"))
    ax.legend(loc="upper right", fontsize=7)
    return ax
