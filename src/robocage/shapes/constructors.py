"""Shape constructors and the paper's four objects (lengths in metres, masses in kg).

The built-in constructors define their shapes with the centroid at the origin. Every
constructor takes the solid's ``height`` (m) and ``mass`` (kg, ``None`` = the simulation's
default of 5 kg).

Examples
--------
>>> from robocage.shapes import rectangle, paper_object
>>> rectangle(1.0, 0.6).vertices.tolist()
[[-0.5, -0.3], [0.5, -0.3], [0.5, 0.3], [-0.5, 0.3]]
>>> round(paper_object("c").radius, 3)
0.449
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import PAPER
from ..errors import InvalidShapeError
from ._common import check_positive, shape_size
from .core import AnyShape, Disk, Polygon

__all__ = ["polygon", "rectangle", "equilateral_triangle", "regular_polygon", "circle",
           "paper_object", "PAPER_OBJECTS"]


def polygon(vertices: Any, name: str = "polygon", height: float | None = 0.4,
            mass: float | None = None) -> Polygon:
    """Make a simple polygon from a vertex list ``(N, 2)`` or a shapely ``Polygon``.

    See `Polygon`; ``height`` (m) and ``mass`` (kg) describe the prism.
    """
    return Polygon(vertices, name=name, height=height, mass=mass)


def rectangle(width: float, height_y: float, name: str | None = None,
              height: float | None = 0.4, mass: float | None = None) -> Polygon:
    """Make an axis-aligned rectangle of ``width`` (x) by ``height_y`` (y) metres."""
    w = shape_size("rectangle width", width)
    h = shape_size("rectangle height", height_y)
    v = [[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]]
    return Polygon(v, name=name or f"rect:{w:g},{h:g}", height=height, mass=mass)


def equilateral_triangle(side: float, name: str | None = None,
                         height: float | None = 0.4, mass: float | None = None) -> Polygon:
    """Make an equilateral triangle of side ``side`` (m), one edge parallel to the x axis."""
    s = shape_size("triangle side", side)
    h = s * math.sqrt(3) / 2
    v = np.array([[0.0, 0.0], [s, 0.0], [s / 2, h]]) - np.array([s / 2, h / 3])
    return Polygon(v, name=name or f"triangle:{s:g}", height=height, mass=mass)


def regular_polygon(n: Any, circumradius: float, name: str | None = None,
                    height: float | None = 0.4, mass: float | None = None) -> Polygon:
    """Make a regular ``n``-gon with vertices on a circle of radius ``circumradius`` (m)."""
    try:
        n_int = int(n)
    except (TypeError, ValueError, OverflowError):
        raise InvalidShapeError(f"regular polygon needs an integer vertex count, got {n!r}") from None
    if n_int != n or n_int < 3:
        raise InvalidShapeError(f"regular polygon needs an integer n >= 3, got {n!r}")
    if n_int > 100_000:
        from ..errors import LimitExceededError

        raise LimitExceededError(f"regular polygon with {n_int} vertices exceeds the limit of "
                                 "100000")
    r = shape_size("regular polygon radius", circumradius)
    a = 2 * math.pi * np.arange(n_int) / n_int
    v = np.column_stack([r * np.cos(a), r * np.sin(a)])
    return Polygon(v, name=name or f"regular:{n_int},{r:g}", height=height, mass=mass)


def circle(radius: float, name: str | None = None, height: float | None = 0.4,
           mass: float | None = None) -> Disk:
    """Make a disk of ``radius`` (m) (an upright cylinder when simulated)."""
    r = shape_size("circle radius", radius)
    return Disk(r, name=name or f"circle:{r:g}", height=height, mass=mass, solid="cylinder")


#: The paper's objects (Section VI) with the project's fixed sizes.
PAPER_OBJECTS = {
    "a": "box, rectangle 1.0 x 0.6 m, height 0.4 m",
    "b": "triangular prism, equilateral side 1.0 m, height 0.4 m",
    "c": "ball, radius 0.5 m",
    "d": "upright cylinder, radius 1.0 m, height 0.4 m",
}


def paper_object(letter: str, mode: str = "band",
                 robot_height: float = PAPER.robot_height) -> AnyShape:
    """Return one of the paper's four objects as a planar caging shape.

    Parameters
    ----------
    letter : {"a", "b", "c", "d"}
        Which object.
    mode : {"band", "projection"}
        Only matters for the ball: ``"band"`` (default) uses the widest cross-section inside
        the robots' height band ``0 <= z <= robot_height`` (radius
        ``sqrt(0.5^2 - (0.5 - h)^2)`` = 0.449 m for h = 0.28), ``"projection"`` the ground
        projection (radius 0.5 m, what the paper used).
    robot_height : float
        Robot cylinder height (m).

    Returns
    -------
    Polygon or Disk
    """
    key = str(letter).strip().lower()
    if key not in PAPER_OBJECTS:
        raise InvalidShapeError(f"unknown paper object {letter!r} (use a, b, c or d)"[:200])
    if mode not in ("band", "projection"):
        raise InvalidShapeError(f"unknown planar mode {mode!r} (use band or projection)"[:200])
    name = f"paper:{key}"
    if key == "a":
        return rectangle(1.0, 0.6, name=name, height=0.4)
    if key == "b":
        return equilateral_triangle(1.0, name=name, height=0.4)
    if key == "d":
        return Disk(1.0, name=name, height=0.4, solid="cylinder")
    big_r = 0.5
    h = check_positive("robot height", robot_height)
    r = math.sqrt(big_r**2 - (big_r - h) ** 2) if mode == "band" and h < big_r else big_r
    return Disk(r, name=name, height=None, solid="ball", planar_mode=mode)
