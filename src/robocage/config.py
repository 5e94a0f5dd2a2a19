"""Defaults and tolerances in one place (the paper's parameters: see docs/design.md).

Lengths are metres, angles radians, times seconds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["PaperParameters", "PAPER", "EpisodeDefaults", "EPISODE_DEFAULTS", "GeometryTolerances",
           "CertifierTolerances", "PlannerTolerances", "SimTolerances", "GEOMETRY_TOL",
           "CERTIFIER_TOL", "PLANNER_TOL", "SIM_TOL"]


# Purpose-named tolerances, one dataclass per layer (trimesh's ``tol`` is the model).
# Each layer owns its block; literal 1e-9 / 1e-12 / 1e-14 values belong here, not in code.


@dataclass(frozen=True)
class GeometryTolerances:
    """Tolerances and size limits of shapes, mesh sections and boundary samples.

    Attributes
    ----------
    length : float
        Points closer than this (m) are the same vertex.
    area : float
        Polygons with area below ``area * scale**2`` (m^2, ``scale`` = the largest coordinate,
        at least 1 m) are degenerate.
    centre_snap : float
        A centroid closer to the origin than ``centre_snap * max(1, rho)`` (m) counts as the
        origin (the shape is already centred).
    max_coordinate : float
        Largest accepted coordinate or size (m) of a shape: 1000 km. Beyond this the
        geometry overflows or loses all precision, so it is an input error.
    section_area_rel : float
        Relative area mismatch under which a fast coverage union of projected mesh triangles
        is accepted as exact (else the exact overlay union is used).
    degenerate_area_rel : float
        Projected triangles with area below ``degenerate_area_rel * bbox_area`` are dropped
        (vertical faces project to segments).
    zero_volume_rel : float
        A mesh whose volume is below ``zero_volume_rel * extent**3`` is flat (no volume).
    max_mesh_bytes : int
        Largest mesh file read (bytes): 256 MiB (a binary STL of about 5 million faces).
    max_mesh_faces : int
        Largest mesh (triangles) sectioned: 5 million.
    arc_error : float
        Largest allowed distance (m) between a true circular arc and its polygonal
        approximation (chord sagitta) when arcs have to be polygonised.
    max_shape_file_bytes : int
        Largest shape JSON file read (bytes): 64 MiB.
    weld_rel : float
        Largest gap weld of a mesh section, as a fraction of the robot radius (0.005: 0.75 mm
        for the paper's robots). Convex decompositions leave hulls micrometres apart; a
        section whose pieces are closer than twice this is welded into one.
    """

    length: float = 1e-9
    area: float = 1e-12
    arc_error: float = 1e-4
    centre_snap: float = 1e-14
    max_coordinate: float = 1e6
    section_area_rel: float = 1e-9
    degenerate_area_rel: float = 1e-15
    zero_volume_rel: float = 1e-9
    max_mesh_bytes: int = 256 * 1024**2
    max_mesh_faces: int = 5_000_000
    max_shape_file_bytes: int = 64 * 1024**2
    weld_rel: float = 0.005


@dataclass(frozen=True)
class CertifierTolerances:
    """Tolerances and size limits of the certified caging test and the tolerance bisection.

    Attributes
    ----------
    numeric_margin : float
        Margin (relative to the scene size, m/m) added on the conservative side of every
        certified predicate, to absorb floating-point rounding in GEOS.
    path_rounding : float
        Relative rounding (m/m of the coordinates' magnitude) allowed in the exact clearance
        of the escape-path re-check; a clearance below it is not counted as free.
    area_fraction : float
        Relative area (m^2 / scene size^2) below which an overlap of two certainly-free
        components is treated as empty (no escape is built through it).
    max_vertices : int
        Largest polygon (vertices) the caging test accepts.
    max_robots : int
        Largest number of robots the caging test accepts.
    max_scene_size : float
        Largest scene extent (m): robot spread plus object diameter.
    max_coordinate : float
        Largest coordinate magnitude (m) of robots and shape centroid.
    min_band_fraction : float
        Smallest ``band`` relative to the scene size (below it the rounding margin would
        swamp the requested resolution).
    simplify_vertices : int
        Largest vertex count of the convex piece of the combinatorial proof and (times 4)
        of the simplified approximations.
    exact_vertices : int
        Polygons with more vertices are certified by the slab engine on a simplified inner
        approximation (for ``caged``) and outer approximation (for ``escapes``).
    fine_vertices, fine_error : int, float
        Polygons with more than ``fine_vertices`` (and at most ``exact_vertices``) vertices
        are certified on inner and outer approximations within ``fine_error`` times their
        size (m per m) when those have at most half the vertices (a tessellated mesh's
        section: most vertices nearly collinear); the error is added to the band.
    max_slabs : int
        Largest ``max_slabs`` budget a caller may ask for.
    """

    numeric_margin: float = 1e-9
    path_rounding: float = 1e-12
    area_fraction: float = 1e-14
    max_vertices: int = 200_000
    max_robots: int = 256
    max_scene_size: float = 1e4
    max_coordinate: float = 1e8
    min_band_fraction: float = 1e-7
    simplify_vertices: int = 32
    exact_vertices: int = 256
    fine_vertices: int = 64
    fine_error: float = 1e-4
    max_slabs: int = 65536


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
    """Tolerances of the simulation monitor, metrics and slope sections (m).

    Attributes
    ----------
    length : float
        Coordinates closer than this (m) are the same point.
    contact_overlap_margin : float
        Extra radius shrink (m) of the simulation's certified check beyond the measured
        soft-contact overlap of a robot pushing the object.
    plan_radius_match : float
        Largest difference (m) between a given plan's robot radius and the spec's.
    section_simplify : float
        Vertex-removal tolerance (m) of slope sections (the section is then shrunk by
        this much so that it stays inside the exact one).
    """

    length: float = 1e-9
    contact_overlap_margin: float = 1e-4
    plan_radius_match: float = 1e-9
    section_simplify: float = 1e-4


GEOMETRY_TOL = GeometryTolerances()
CERTIFIER_TOL = CertifierTolerances()
PLANNER_TOL = PlannerTolerances()
SIM_TOL = SimTolerances()


@dataclass(frozen=True)
class PaperParameters:
    """The parameters of the paper's Section VI, with the sizes of docs/design.md."""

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


@dataclass(frozen=True)
class EpisodeDefaults:
    """The defaults of an episode: the fields of `robocage.sim.EpisodeSpec` that have one.

    The one table of them: the spec's fields, the ``simulate`` command's flags and the sweep
    and report code (which must not import the simulation, and MuJoCo, to know them) all
    read it. Units: m, s, m/s.
    """

    period: float = 0.064
    noise: float = PAPER.control_noise
    seed: int = 0
    robot_radius: float = PAPER.robot_radius
    robot_height: float = PAPER.robot_height
    planar_mode: str = "band"
    speed_noise: float = 0.0
    max_time: float = 120.0
    controller: str = "virtual"

    def get(self, values: Mapping[str, Any], name: str) -> Any:
        """Return ``values[name]`` if given, else the default of ``name``.

        ``values`` is a spec's JSON or a sweep's ``[defaults]`` table.

        Examples
        --------
        >>> EPISODE_DEFAULTS.get({"period": 0.128}, "period"), EPISODE_DEFAULTS.get({}, "period")
        (0.128, 0.064)
        """
        return values.get(name, getattr(self, name))


EPISODE_DEFAULTS = EpisodeDefaults()
