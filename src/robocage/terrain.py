"""The planar caging shape of an object standing on a slope of the ridge.

On flat ground a robot of height ``h`` touches the object's section inside the band
``0 <= z <= h``. On a slope of inclination ``alpha`` the object rests tilted (its base on
the slope plane) while the robots stay upright: a robot's wheel rides the slope under its
centre, so its body spans ``z_g(c) <= z <= z_g(c) + h`` over the disk of radius ``r``
around its centre ``c``, where ``z_g`` is the terrain height. This module computes, in the
horizontal plane, the part of the tilted object that every robot touching it is sure to
block, and certifies a formation on the flat and on both slopes.

With ``zeta = z - z_g(x)`` the height of a point above the slope surface (measured
vertically), a robot centred at ``c`` covers, at a point ``p`` of its disk, heights
``zeta`` in ``[(c_x - p_x) tan alpha, (c_x - p_x) tan alpha + h]`` (up-slope along +x).
Over the disk ``|c_x - p_x| <= r``, so the band every robot is sure to cover is

    ``r tan|alpha| <= zeta <= h - r tan|alpha|``.

The *slope section* is the horizontal projection of the tilted solid between those two
slanted planes. It lies inside every robot's real obstruction, so a cage certified for
it holds for the real robots (a smaller object can only escape more easily). The
derivation for a box, with its closed form, is in ``docs/slope-section.md``.

Frames: the object frame is the user's (see `robocage.shapes`); the solid is tilted
about the horizontal axis through the frame origin at ground level, so the section is
given in the object frame's horizontal projection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ._optional import require
from .config import PAPER, SIM_TOL
from .errors import CollisionError, InvalidParameterError, InvalidShapeError
from .shapes import Disk, Polygon, Shape, check_positive

__all__ = ["ball_radius", "solid_mesh", "ground_projection", "slab_projection", "slope_band",
           "slope_section", "SlopeTolerance", "RidgeTolerance", "ridge_tolerance", "clearances", "best_pose",
           "is_convex_mesh"]

#: Icosphere subdivisions of a ball (vertices on the sphere: the mesh is inscribed).
_BALL_SUBDIVISIONS = 4
#: Sides of an upright cylinder's inscribed polygon.
_CYLINDER_SECTIONS = 128


def ball_radius(shape: Shape, robot_height: float = PAPER.robot_height) -> float:
    """Return the 3-D radius (m) of the ball whose planar caging shape is ``shape`` (a `Disk`).

    The paper's ball ``paper:c`` is known by name: radius 0.5 m. For any other ball the
    planar radius ``rho`` is inverted: in ``projection`` mode the ball radius is ``rho``;
    in ``band`` mode ``rho`` is the section at ``z = h`` of a ball of radius ``R`` resting on
    the ground, ``rho^2 = R^2 - (R - h)^2`` so ``R = (rho^2 + h^2) / (2 h)`` when
    ``rho >= h``, and ``R = rho`` (the ball lies entirely inside the band) otherwise.
    """
    if not isinstance(shape, Disk):
        raise InvalidParameterError("ball_radius needs a circular planar shape")
    if shape.name == "paper:c":
        return 0.5
    rho = shape.radius
    h = check_positive("robot height", robot_height)
    if shape.planar_mode == "band" and rho >= h:
        return (rho * rho + h * h) / (2 * h)
    return rho


def solid_mesh(shape: Shape, robot_height: float = PAPER.robot_height, *,
               cylinder_sections: int = _CYLINDER_SECTIONS) -> tuple[np.ndarray, np.ndarray]:
    """Return the object's solid as the simulation models it, resting on ``z = 0``.

    Parameters
    ----------
    shape : Shape
        A planar shape with its 3-D metadata: a mesh source (``shape.source``), a ball
        (``solid == "ball"``), an upright cylinder (a `Disk`) or a prism (a
        `Polygon` extruded by ``shape.height``, 0.4 m when unset).
    robot_height : float
        Robot height (m), used to recover a ball's radius from its band section.
    cylinder_sections : int
        Sides of an upright cylinder's inscribed prism.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        Metres, object frame (x, y as given), z up.
    faces : ndarray, shape (F, 3)
        Triangles (vertex indices). Curved solids are inscribed polyhedra.
    """
    trimesh = require("trimesh", "the section on a slope")

    src = getattr(shape, "source", None)
    if src is not None and hasattr(src, "mesh"):
        v, f = src.mesh()
        return np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)
    if isinstance(shape, Disk):
        cx, cy = (float(c) for c in np.asarray(shape.center, dtype=float))
        if getattr(shape, "solid", None) == "ball":
            R = ball_radius(shape, robot_height)
            m = trimesh.creation.icosphere(subdivisions=_BALL_SUBDIVISIONS, radius=R)
            m.apply_translation([cx, cy, R])
        else:
            H = float(shape.height) if shape.height else 0.4
            m = trimesh.creation.cylinder(radius=shape.radius, height=H,
                                          sections=cylinder_sections)
            m.apply_translation([cx, cy, H / 2])
    elif isinstance(shape, Polygon):
        H = float(shape.height) if shape.height else 0.4
        m = trimesh.creation.extrude_polygon(shape.to_shapely(), H)
    else:
        raise InvalidShapeError(f"no solid model for shape type {type(shape).__name__}")
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def slope_band(slope: float, robot_radius: float = PAPER.robot_radius,
               robot_height: float = PAPER.robot_height) -> tuple[float, float]:
    """Return the heights ``(lo, hi)`` (m) above the slope that every robot covers.

    ``lo = r tan|slope|`` and ``hi = h - r tan|slope|`` (module docstring).

    Examples
    --------
    >>> lo, hi = slope_band(0.2, 0.15, 0.28)
    >>> round(lo, 4), round(hi, 4)
    (0.0304, 0.2496)
    """
    r = check_positive("robot radius", robot_radius)
    h = check_positive("robot height", robot_height)
    a = abs(float(slope))
    if not a < math.pi / 2:
        raise InvalidParameterError(f"slope must be below pi/2 rad in magnitude, got {slope!r}")
    lo = r * math.tan(a)
    hi = h - lo
    if hi <= lo:
        raise InvalidParameterError(f"robots of height {h:g} m and radius {r:g} m cover no band "
                                    f"on a {a:g} rad slope")
    return lo, hi


def ground_projection(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """Return the horizontal projection of a closed triangle mesh as a shapely geometry.

    ``vertices`` (V, 3) in m, ``faces`` (F, 3) vertex indices; the union of the projected
    triangles (vertical ones, of zero area, are dropped).
    """
    import shapely

    tri = np.asarray(vertices, dtype=float)[np.asarray(faces)][:, :, :2]
    area2 = ((tri[:, 1, 0] - tri[:, 0, 0]) * (tri[:, 2, 1] - tri[:, 0, 1])
             - (tri[:, 2, 0] - tri[:, 0, 0]) * (tri[:, 1, 1] - tri[:, 0, 1]))
    tri = tri[np.abs(area2) > SIM_TOL.length ** 2]
    if len(tri) == 0:
        return shapely.Polygon()
    return shapely.union_all(shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1)))


def is_convex_mesh(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the closed triangle mesh is convex (cached on its bytes: a ball costs 60 ms)."""
    return _is_convex_cached(np.ascontiguousarray(vertices, dtype=float).tobytes(),
                             np.ascontiguousarray(faces, dtype=np.int64).tobytes())


@lru_cache(maxsize=64)
def _is_convex_cached(vb: bytes, fb: bytes) -> bool:
    trimesh = require("trimesh", "the section on a slope")
    v = np.frombuffer(vb, dtype=float).reshape(-1, 3)
    f = np.frombuffer(fb, dtype=np.int64).reshape(-1, 3)
    return bool(trimesh.Trimesh(vertices=v, faces=f, process=False).is_convex)


def slab_projection(vertices: np.ndarray, faces: np.ndarray, normal: np.ndarray, lo: float, hi: float,
                    *, convex: bool | None = None) -> Any:
    """Horizontal projection of the part of a closed mesh with ``lo <= normal . p <= hi``.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Metres.
    faces : ndarray, shape (F, 3)
        Triangles.
    normal : ndarray, shape (3,)
        The slab's normal (not necessarily unit; ``(0, 0, 1)``: a horizontal slab).
    lo, hi : float
        The slab's bounds along ``normal`` (m for a unit normal).
    convex : bool, optional
        Whether the mesh is convex (checked when not given). A convex solid's slab is the hull
        of its vertices inside the slab and its edges' crossings of the two planes, and its
        projection the hull of theirs, exactly; otherwise the mesh is cut (trimesh, capped)
        and its triangles' projections united.

    Returns
    -------
    shapely geometry or None
        None when nothing of the mesh lies in the slab.
    """
    import shapely

    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    n = np.asarray(normal, dtype=float)
    if convex is None:
        convex = is_convex_mesh(v, f)
    if convex:
        lev = v @ n
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])  # each edge twice: harmless
        a, b = lev[e[:, 0]], lev[e[:, 1]]
        pts = [v[(lev >= lo) & (lev <= hi)]]
        for level in (lo, hi):
            cross = (np.minimum(a, b) < level) & (np.maximum(a, b) > level)
            t = (level - a[cross]) / (b[cross] - a[cross])
            pa, pb = v[e[cross, 0]], v[e[cross, 1]]
            pts.append(pa + t[:, None] * (pb - pa))
        xy = np.concatenate(pts)[:, :2]
        if len(xy) < 3:
            return None
        return shapely.MultiPoint(xy).convex_hull
    trimesh = require("trimesh", "the section on a slope")
    m = trimesh.Trimesh(vertices=v, faces=f, process=False)
    m = m.slice_plane(n * lo / float(n @ n), n, cap=True)
    if m is None or len(m.faces) == 0:
        return None
    m = m.slice_plane(n * hi / float(n @ n), -n, cap=True)
    if m is None or len(m.faces) == 0:
        return None
    return ground_projection(np.asarray(m.vertices), np.asarray(m.faces))


def _tilt(v: np.ndarray, slope: float, heading: float) -> np.ndarray:
    """Turn the solid by ``heading`` about z, tilt it onto the slope, drop it onto it."""
    c, s = math.cos(heading), math.sin(heading)
    x = c * v[:, 0] - s * v[:, 1]
    y = s * v[:, 0] + c * v[:, 1]
    ca, sa = math.cos(slope), math.sin(slope)
    # rotation about y that turns +x into (cos a, 0, sin a): the base plane z = 0 becomes
    # the slope plane z = x tan a through the origin
    xt = ca * x - sa * v[:, 2]
    zt = sa * x + ca * v[:, 2]
    out = np.column_stack([xt, y, zt])
    zeta = zt - xt * math.tan(slope)
    out[:, 2] -= float(zeta.min())  # resting on the slope (lowest point touches it)
    return out


def slope_section(shape: Shape, slope: float, *, robot_radius: float = PAPER.robot_radius,
                  robot_height: float = PAPER.robot_height, heading: float = 0.0) -> Polygon:
    """Return the planar caging shape of ``shape`` resting on a slope (module docstring).

    Parameters
    ----------
    shape : Shape
        The object (see `solid_mesh`).
    slope : float
        Inclination (rad): positive rises along +x (the ridge's up slope), negative falls
        (the down slope); 0 gives the flat band section of the solid.
    robot_radius, robot_height : float
        Robot size (m).
    heading : float
        The object's heading (rad) on the slope (its x axis against the slope's +x).

    Returns
    -------
    Polygon
        The section (m) in the object frame's horizontal projection, shrunk by
        ``SimTolerances.section_simplify`` after vertex removal so it stays inside the
        exact section.

    Raises
    ------
    InvalidShapeError
        The section is empty, in several pieces, or has a hole a robot fits into.
    """
    import shapely

    lo, hi = slope_band(slope, robot_radius, robot_height)
    v, f = solid_mesh(shape, robot_height)
    vt = _tilt(v, float(slope), float(heading))
    geom = slab_projection(vt, f, np.array([-math.tan(slope), 0.0, 1.0]), lo, hi,
                           convex=is_convex_mesh(v, f))
    if geom is None:
        raise InvalidShapeError(f"{shape.name}: nothing of the object lies in the robots' band "
                                f"on a {slope:g} rad slope")
    if geom.is_empty:
        raise InvalidShapeError(f"{shape.name}: empty section on a {slope:g} rad slope")
    tol = SIM_TOL.section_simplify
    geom = geom.buffer(0)
    parts = [g for g in shapely.get_parts(geom) if g.area > tol * tol]
    if len(parts) != 1:
        raise InvalidShapeError(f"{shape.name}: the section on a {slope:g} rad slope has "
                                f"{len(parts)} separate pieces")
    poly = parts[0]
    for ring in poly.interiors:
        hole = shapely.Polygon(ring)
        if not hole.buffer(-robot_radius).is_empty:
            raise InvalidShapeError(f"{shape.name}: the section on a {slope:g} rad slope has a "
                                    f"hole a robot fits into")
    poly = shapely.Polygon(poly.exterior)  # holes no robot fits into are filled
    poly = poly.simplify(tol).buffer(-tol, join_style="mitre")
    if poly.is_empty or poly.geom_type != "Polygon":
        raise InvalidShapeError(f"{shape.name}: degenerate section on a {slope:g} rad slope")
    c, s = math.cos(heading), math.sin(heading)
    xy = np.asarray(poly.exterior.coords)[:-1]
    back = np.column_stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]])
    return Polygon(back, name=f"{shape.name} on a {slope:+g} rad slope", height=None)


@dataclass(frozen=True)
class SlopeTolerance:
    """eps* of a formation around the object on one terrain patch.

    Attributes
    ----------
    slope : float
        Inclination (rad); 0 = flat.
    eps_star : float
        Proven tolerance (m); 0 when the formation does not cage the section there.
    eps_star_capped : bool
        ``eps_star`` reached the robot radius (the cap of the sufficient test).
    pose : tuple of float
        The object pose ``(x, y, theta)`` the section was certified at.
    clearance : float
        Smallest robot-section gap (m) at that pose; negative when the section does not
        fit inside the formation (then ``eps_star`` is 0).
    section_area : float
        Area (m^2) of the section.
    """

    slope: float
    eps_star: float
    eps_star_capped: bool
    pose: tuple[float, float, float]
    clearance: float
    section_area: float

    def to_json(self) -> dict:
        """Return the record as plain JSON."""
        return {"slope": self.slope, "eps_star": self.eps_star,
                "eps_star_capped": self.eps_star_capped, "pose": list(self.pose),
                "clearance": self.clearance, "section_area": self.section_area}


@dataclass(frozen=True)
class RidgeTolerance:
    """eps* of a formation on the flat and on both slopes of the ridge.

    Attributes
    ----------
    flat, up, down : SlopeTolerance
        On flat ground, on the up slope (+slope) and the down slope (-slope).
    eps_star : float
        The plan's tolerance on the ridge: the minimum of the three (m).
    """

    flat: SlopeTolerance
    up: SlopeTolerance
    down: SlopeTolerance

    @property
    def eps_star(self) -> float:
        """The minimum eps* (m) over the flat and both slopes."""
        return min(self.flat.eps_star, self.up.eps_star, self.down.eps_star)

    def to_json(self) -> dict:
        """Return the record as plain JSON (with ``schema_version``)."""
        from ._json import SCHEMA_VERSION

        return {"schema_version": SCHEMA_VERSION, "eps_star": self.eps_star,
                "eps_star_capped": self.flat.eps_star_capped and self.up.eps_star_capped
                and self.down.eps_star_capped,
                "flat": self.flat.to_json(), "up": self.up.to_json(),
                "down": self.down.to_json()}


def clearances(section: Shape, robots: np.ndarray, r: float, poses: np.ndarray) -> np.ndarray:
    """Least robot-section gap (m) at each object pose.

    Parameters
    ----------
    section : Shape
        The planar shape (object frame).
    robots : ndarray, shape (k, 2)
        Robot centres (m, world).
    r : float
        Robot radius (m).
    poses : ndarray, shape (M, 3)
        Object poses (m, m, rad).

    Returns
    -------
    ndarray, shape (M,)
        Signed gap (m), negative where a robot overlaps the section.
    """
    import shapely

    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    th = poses[:, 2][:, None]
    c, s = np.cos(th), np.sin(th)
    rel0 = robots[None, :, 0] - poses[:, 0][:, None]
    rel1 = robots[None, :, 1] - poses[:, 1][:, None]
    local = np.stack([c * rel0 + s * rel1, -s * rel0 + c * rel1], axis=-1).reshape(-1, 2)  # (M k, 2)
    if isinstance(section, Polygon):
        # GEOS point-to-ring distances: the same numbers as Polygon.signed_distance, 7x faster
        poly = section.to_shapely()
        ring = poly.exterior
        shapely.prepare(poly)
        d = np.asarray(shapely.distance(shapely.points(local), ring))
        d = np.where(shapely.contains_xy(poly, local[:, 0], local[:, 1]), -d, d)
    else:
        d = np.asarray(section.signed_distance(local))
    return d.reshape(len(poses), -1).min(axis=1) - r


def _clearance(section: Shape, robots: np.ndarray, r: float, pose: tuple) -> float:
    return float(clearances(section, robots, r, np.asarray(pose, dtype=float))[0])


def best_pose(section: Shape, robots: np.ndarray, r: float, start: Any) -> tuple[tuple, float]:
    """Find the translation of ``start`` with the largest robot clearance (where robots hold it).

    A grid of 5 mm over +-6 cm around ``start``, then of 1 mm over +-5 mm around the best;
    the first largest in row order (x outer, y inner), and only a strictly larger clearance
    moves the pose. ``robots`` (k, 2) in m; returns ``((x, y, theta), clearance)``.
    """
    best = np.array([float(v) for v in start])
    best_c = _clearance(section, robots, r, tuple(best))
    for half, step in ((0.06, 0.005), (0.005, 0.001)):
        grid = np.arange(-half, half + step / 2, step)
        dx, dy = np.meshgrid(grid, grid, indexing="ij")
        cand = np.column_stack([best[0] + dx.ravel(), best[1] + dy.ravel(), np.full(dx.size, best[2])])
        cl = clearances(section, robots, r, cand)
        q = int(np.argmax(cl))
        if cl[q] > best_c:
            best, best_c = cand[q], float(cl[q])
    return (float(best[0]), float(best[1]), float(best[2])), best_c


def _certify(section: Shape, robots: np.ndarray, r: float, slope: float,
             start: tuple[float, float, float], resolution: float) -> SlopeTolerance:
    from .cspace import cage_tolerance

    if slope == 0.0:
        pose, clear = start, _clearance(section, robots, r, start)
    else:
        pose, clear = best_pose(section, robots, r, start)
    pose = (float(pose[0]), float(pose[1]), float(pose[2]))
    area = float(section.area)
    if clear <= 0:
        return SlopeTolerance(slope, 0.0, False, pose, clear, area)
    try:
        tol = cage_tolerance(section, robots, r, pose=pose, resolution=resolution)
    except CollisionError:
        return SlopeTolerance(slope, 0.0, False, pose, clear, area)
    eps = float(tol.eps_star if hasattr(tol, "eps_star") else tol.eps)
    capped = bool(tol.eps_star_capped if hasattr(tol, "eps_star_capped") else tol.capped)
    return SlopeTolerance(slope, eps, capped, pose, clear, area)


def ridge_tolerance(shape: Shape, positions: Any, robot_radius: float, *,
                    robot_height: float = PAPER.robot_height, slope: float = PAPER.slope,
                    pose: Any = (0.0, 0.0, 0.0), resolution: float = 1e-3) -> RidgeTolerance:
    """Certify a formation on the flat and on both slopes of the ridge.

    Parameters
    ----------
    shape : Shape
        The object's planar caging shape (used as is on the flat) with its 3-D metadata.
    positions : array_like, shape (k, 2)
        Robot centres (m, object frame at ``pose``).
    robot_radius : float
        Robot radius (m).
    robot_height : float
        Robot height (m).
    slope : float
        Inclination (rad) of the ridge's slopes.
    pose : (x, y, theta)
        Object pose on the flat; the heading also sets the object's heading on the slopes.
        On a slope the section is placed at the translation of ``pose`` (within 6 cm) with
        the largest robot clearance, where the formation holds the tilted object.
    resolution : float
        Bisection resolution (m) of each `robocage.cspace.cage_tolerance`.

    Returns
    -------
    RidgeTolerance
    """
    robots = np.asarray(positions, dtype=float)
    if robots.ndim != 2 or robots.shape[1] != 2 or len(robots) < 2:
        raise InvalidParameterError(f"positions must have shape (k, 2), got {robots.shape}")
    r = check_positive("robot radius", robot_radius)
    p0 = tuple(float(v) for v in pose)
    if len(p0) != 3:
        raise InvalidParameterError("pose must be (x, y, theta)")
    a = abs(check_positive("slope", slope))
    flat = _certify(shape, robots, r, 0.0, p0, resolution)
    out = [flat]
    for sl in (a, -a):
        sec = slope_section(shape, sl, robot_radius=r, robot_height=robot_height, heading=p0[2])
        out.append(_certify(sec, robots, r, sl, p0, resolution))
    return RidgeTolerance(flat=out[0], up=out[1], down=out[2])
