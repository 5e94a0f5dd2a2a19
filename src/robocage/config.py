"""Defaults and tolerances in one place (DESIGN.md: the paper's parameters).

Lengths are metres, angles radians, times seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Tolerances", "TOL", "PaperParameters", "PAPER"]


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances used across the geometry core.

    Attributes
    ----------
    length : float
        Coordinates closer than this (m) are the same point.
    area : float
        Polygons with area below this (m^2) are degenerate.
    arc_error : float
        Default largest allowed distance (m) between a true circular arc and its polygonal
        approximation (chord sagitta) when arcs have to be polygonised.
    numeric_margin : float
        Extra margin (m) added on the conservative side of every certified predicate, to
        absorb floating-point rounding in GEOS.
    """

    length: float = 1e-9
    area: float = 1e-12
    arc_error: float = 1e-4
    numeric_margin: float = 1e-9


TOL = Tolerances()


@dataclass(frozen=True)
class PaperParameters:
    """The parameters of the paper's Section VI, as fixed in DESIGN.md."""

    robot_radius: float = 0.15
    robot_height: float = 0.28
    alpha: float = 0.7
    beta: float = 0.1
    beta_ball: float = 0.01
    slope: float = 0.2
    periods: tuple[float, ...] = (0.064, 0.128, 0.256)
    control_noise: float = 0.01
    require: float = 0.01
    max_robots: int = 8


PAPER = PaperParameters()
