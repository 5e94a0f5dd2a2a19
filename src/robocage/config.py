"""Defaults and tolerances in one place (DESIGN.md: the paper's parameters).

Lengths are metres, angles radians, times seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Tolerances", "TOL", "PaperParameters", "PAPER", "GeometryTolerances",
           "CertifierTolerances", "PlannerTolerances", "SimTolerances", "GEOMETRY_TOL",
           "CERTIFIER_TOL", "PLANNER_TOL", "SIM_TOL"]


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


# Purpose-named tolerances, one dataclass per layer (trimesh's ``tol`` is the model).
# Each layer owns its block; literal 1e-9 / 1e-12 / 1e-14 values belong here, not in code.


@dataclass(frozen=True)
class GeometryTolerances:
    """Tolerances of shapes, Minkowski sums and boundary samples (m, m^2, rad)."""

    length: float = 1e-9


@dataclass(frozen=True)
class CertifierTolerances:
    """Tolerances of the certified caging test and the tolerance bisection."""

    numeric_margin: float = 1e-9


@dataclass(frozen=True)
class PlannerTolerances:
    """Tolerances of the formation search (angles in rad, lengths in m).

    Attributes
    ----------
    angle : float
        Margin (rad) of the angle-class tests of the non-convex search.
    scatter_bound : float
        Relative margin of the branch-and-bound cut on the scatter (covers rounding of the
        bound); the absolute margin is ``scatter_abs * lmax**3`` (m^3).
    scatter_abs : float
        See ``scatter_bound``; also the relative widening of the mean-distance range.
    edge_tie : float
        Relative tolerance under which two edge lengths tie when choosing the canonical
        frame's reference edge.
    symmetry : float
        Relative tolerance (of the shape's size) of the symmetry tests that skip congruent
        candidates.
    immobilization_angle : float
        Margin (rad) below pi that every angular gap of an immobilizing formation respects.
    unwrap_angle : float
        Largest backward step (rad) of the normal angle along the boundary still taken as
        monotone (convex O+).
    angle_class : float
        Angles (rad) closer than this fall into one heavy bucket of the non-convex search.
    sliver_area : float
        Holes of the difference body's kernel smaller than this (m^2) are rounding slivers.
    canonical_grid : float
        Grid (m) the canonical-frame vertices are rounded to, so that one polygon given in
        two frames yields bit-identical canonical coordinates.
    """

    angle: float = 1e-10
    scatter_bound: float = 1e-9
    scatter_abs: float = 1e-12
    edge_tie: float = 1e-9
    canonical_grid: float = 1e-12
    symmetry: float = 1e-9
    immobilization_angle: float = 1e-9
    unwrap_angle: float = 1e-12
    angle_class: float = 1e-9
    sliver_area: float = 1e-12


@dataclass(frozen=True)
class SimTolerances:
    """Tolerances of the simulation monitor and metrics."""

    length: float = 1e-9


TOL = Tolerances()
GEOMETRY_TOL = GeometryTolerances()
CERTIFIER_TOL = CertifierTolerances()
PLANNER_TOL = PlannerTolerances()
SIM_TOL = SimTolerances()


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
