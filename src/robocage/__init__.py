"""robocage: least-robot cooperative manipulation by certified robust caging.

The geometry core (:mod:`robocage.shapes`, :mod:`robocage.minkowski`, :mod:`robocage.cspace`,
:mod:`robocage.immobilization`, :mod:`robocage.robustness`, :mod:`robocage.planner`) never
imports the simulation (:mod:`robocage.sim`) or plotting (:mod:`robocage.viz`).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all
from .shapes import (Disk, Polygon, Shape, circle, equilateral_triangle, paper_object,
                     parse_shape, polygon, rectangle, regular_polygon)

__all__ = [
    "__version__",
    "Shape", "Polygon", "Disk", "polygon", "rectangle", "equilateral_triangle",
    "regular_polygon", "circle", "paper_object", "parse_shape",
    *_errors_all,
]
