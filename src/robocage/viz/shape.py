"""Figure of a shape: the planar caging shape in its object frame (lengths in metres).

Drawn: the shape, its centroid and the object-frame origin, optionally ``O+`` for a robot
radius; for a mesh in ``band`` mode also the whole ground projection (dotted), and the face
count and filled holes in the title.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import fill_geometry, pyplot
from .plan import draw_line, legend_below, mode_note, shape_label

__all__ = ["plot_shape"]


def plot_shape(shape: Any, ax: Any = None, *, robot_radius: float | None = None,
               quad_segs: int = 32) -> Any:
    """Draw a `Shape` in its object frame.

    Parameters
    ----------
    shape : Shape
        The planar shape (m).
    ax : matplotlib Axes, optional
        Drawn on a new figure if omitted.
    robot_radius : float, optional
        Also draw ``O+`` = the shape grown by this robot radius (m).
    quad_segs : int
        Segments per quarter circle for disks and ``O+``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5.6, 5.6))
    geom = shape.to_shapely(quad_segs=quad_segs)
    fill_geometry(ax, geom, color="#c9c9c9", lw=0, label="planar caging shape")
    draw_line(ax, geom, color="#333333", lw=1.0)
    src = getattr(shape, "source", None)
    if src is not None and getattr(shape, "planar_mode", "") == "band":
        from ..shapes._section import down_pieces, project_union

        v, f = src.mesh()
        whole, _ = project_union(down_pieces(v, f, None))
        draw_line(ax, whole, color="#8c564b", ls=":", lw=1.2,
              label="whole ground projection (above the robots)")
    if robot_radius:
        draw_line(ax, geom.buffer(float(robot_radius), quad_segs=quad_segs), color="#555555",
              ls="--", lw=1, label=f"O+ (robot radius {robot_radius:g} m)")
    c = np.asarray(shape.centroid)
    ax.plot([c[0]], [c[1]], "x", color="#d62728", ms=8, mew=2, label="centroid")
    ax.plot([0.0], [0.0], "k+", ms=10, mew=2, label="object-frame origin")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    extra = ""
    if src is not None:
        holes = len(getattr(src, "holes_filled", ()) or ())
        extra = f"\n{src.faces:,} faces" + (f", {holes} hole(s) filled" if holes else "")
    ax.set_title(f"{shape_label(shape)}: area {shape.area:.4g} m^2{extra}\n{mode_note(shape)}",
                 fontsize=9)
    legend_below(ax)
    return ax.figure
