"""Configuration space of a planar object among disk robots, and the certified caging test.

The object (a :class:`~robocage.shapes.Polygon`, convex or not, or a
:class:`~robocage.shapes.Disk`) moves in ``R^2 x S^1``; ``k`` disk robots of radius ``r``
sit at fixed world positions ``c_i``. With ``O`` the shape in its object frame, the object
at pose ``(p, theta)`` collides with robot ``i`` iff ``dist(c_i, p + Rot(theta) O) < r``,
i.e. iff ``p`` is in the open C-obstacle ``CO_i(theta) = (c_i - Rot(theta) O) (+) B_r``.
Touching is allowed: the free space is closed.

:func:`check_cage` returns ``caged`` only with a proof, ``escapes`` only with an explicit
escape path that was re-checked collision-free, and ``uncertain`` otherwise, with the width
of the band it could not resolve. :func:`cage_tolerance` bisects the robot radius for the
tolerance ``eps*`` of DESIGN.md.

Examples
--------
>>> import numpy as np
>>> from robocage.shapes import circle
>>> ring = [[0.6 * np.cos(a), 0.6 * np.sin(a)] for a in np.arange(4) * np.pi / 2]
>>> check_cage(circle(0.4), ring, 0.15).verdict
'caged'
>>> check_cage(circle(0.2), ring, 0.15).verdict
'escapes'
"""

from __future__ import annotations

import heapq
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString

from .config import TOL
from .errors import CollisionError, InvalidInputError, InvalidParameterError, InvalidShapeError
from .minkowski import dilate, quad_segs_for
from .shapes import Disk, Polygon, Shape, as_pose, check_nonnegative, check_positive, parse_shape

__all__ = [
    "VERDICTS",
    "CageResult",
    "CageTolerance",
    "PathCheck",
    "check_cage",
    "cage_tolerance",
    "pose_clearance",
    "verify_path",
    "c_obstacle",
]

#: the three verdicts of :func:`check_cage`
VERDICTS = ("caged", "escapes", "uncertain")

_N_SLABS0 = 32  # initial number of theta slabs for polygons
_WITNESS = True


# --------------------------------------------------------------------------- validation


def _as_shape(shape: Any) -> Shape:
    if isinstance(shape, (Polygon, Disk)):
        return shape
    if isinstance(shape, Shape):  # pragma: no cover - only the two concrete shapes exist
        raise InvalidShapeError(f"unsupported shape type {type(shape).__name__}")
    return parse_shape(shape)


def _as_robots(robots: Any) -> np.ndarray:
    try:
        arr = np.array(robots, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError("robots must be a list of [x, y] pairs, shape (N, 2)") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise InvalidInputError(f"robots must have shape (N, 2) with N >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError("robots contain NaN or infinite coordinates")
    arr.setflags(write=False)
    return arr


def _frozen(a: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return None
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------- clearance


def pose_clearance(shape: Shape, robots: Any, robot_radius: float, poses: Any) -> np.ndarray:
    """Exact clearance of the object at each pose: ``min_i dist(c_i, object) - r``.

    Parameters
    ----------
    shape : Polygon or Disk
        The object in its object frame.
    robots : array_like, shape (k, 2)
        Robot centres (m, world frame).
    robot_radius : float
        Robot radius r >= 0 (m).
    poses : array_like, shape (M, 3) or (3,)
        Object poses ``(x, y, theta)`` (m, m, rad).

    Returns
    -------
    ndarray, shape (M,)
        Signed clearance (m): the distance from the nearest robot disk to the object,
        negative when they overlap (minus the penetration of the robot centre into the
        shape when the centre is inside). The pose is free iff the value is >= 0.
    """
    shape = _as_shape(shape)
    c = _as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("poses contain NaN or infinite values")
    return _clearance(shape, c, r, q)


def _clearance(shape: Shape, c: np.ndarray, r: float, q: np.ndarray) -> np.ndarray:
    d = c[None, :, :] - q[:, None, :2]  # (M, k, 2) robot centre relative to object origin
    if isinstance(shape, Disk):
        return np.hypot(d[..., 0], d[..., 1]).min(axis=1) - shape.radius - r
    cs, sn = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
    # object frame: Rot(-theta) d
    loc = np.stack([cs * d[..., 0] + sn * d[..., 1], -sn * d[..., 0] + cs * d[..., 1]], axis=-1)
    sd = shape.signed_distance(loc.reshape(-1, 2)).reshape(len(q), len(c))
    return sd.min(axis=1) - r


def _motion_rho(shape: Shape) -> float:
    """Largest speed of an object point per radian of rotation (0 for a disk)."""
    return 0.0 if isinstance(shape, Disk) else float(shape.rho)


# --------------------------------------------------------------------------- path check


@dataclass(frozen=True)
class PathCheck:
    """Outcome of the dense collision re-check of a piecewise-linear pose path.

    Attributes
    ----------
    ok : bool
        True iff every pose of the path (not only the samples) was proven free and the end
        pose lies outside ``far_radius`` (so the object can translate to infinity).
    min_clearance : float
        Smallest exact clearance (m) over all samples.
    samples : int
        Number of poses at which the exact clearance was evaluated.
    far_radius : float
        ``R_c + rho + r`` (m): beyond this distance from ``far_centre`` every pose is free and
        moving radially outward stays free.
    end_distance : float
        Distance (m) of the last pose's position from ``far_centre``.
    reason : str
        Empty if ``ok``, else why the check failed.
    """

    ok: bool
    min_clearance: float
    samples: int
    far_radius: float
    end_distance: float
    reason: str = ""

    def to_json(self) -> dict:
        return {
            "ok": bool(self.ok),
            "min_clearance": float(self.min_clearance),
            "samples": int(self.samples),
            "far_radius": float(self.far_radius),
            "end_distance": float(self.end_distance),
            "reason": self.reason,
        }


def verify_path(shape: Shape, robots: Any, robot_radius: float, path: Any, *,
                max_samples: int = 200_000) -> PathCheck:
    """Re-check an escape path with the exact clearance on Lipschitz-dense samples.

    The path is the piecewise-linear interpolation (in ``x, y`` and unwrapped ``theta``) of
    the poses ``path``, shape (M, 3). Between two samples ``a`` and ``b`` no point of the
    object moves more than ``M_ab = |p_b - p_a| + rho |theta_b - theta_a|`` (arc-length
    bound), and a pose at fraction ``t`` has moved at most ``t M_ab`` from ``a`` and
    ``(1 - t) M_ab`` from ``b``. The clearance is 1-Lipschitz in that motion, so the whole
    piece is free if ``g(a) + g(b) > M_ab``. Pieces failing that test are bisected (only
    those) until every piece passes, a sample collides, or ``max_samples`` is reached.

    The end pose must satisfy ``|p - c_bar| > R_c + rho + r`` with ``c_bar`` the mean robot
    position and ``R_c`` the largest robot distance from it: then every object point is
    farther than ``r`` from every robot, and translating radially outward only increases
    ``|p - c_bar|``, so the object leaves to infinity.

    Returns
    -------
    PathCheck
    """
    shape = _as_shape(shape)
    c = _as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    q = np.array(path, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3 or len(q) == 0:
        raise InvalidInputError(f"path must have shape (M, 3), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("path contains NaN or infinite values")
    rho = _motion_rho(shape)
    cbar = c.mean(axis=0)
    far = float(np.hypot(*(c - cbar).T).max()) + float(shape.rho) + r
    end = float(np.hypot(*(q[-1, :2] - cbar)))
    scale = max(1.0, far)
    # rounding of the clearance grows with the magnitude of the coordinates
    tiny = 1e-12 * max(scale, float(np.abs(c).max()), float(np.abs(q[:, :2]).max()))
    g = _clearance(shape, c, r, q)
    samples = len(q)
    gmin = float(g.min())
    if gmin <= tiny:
        return PathCheck(False, gmin, samples, far, end, "a path vertex is not strictly free")
    pa, pb = q[:-1].copy(), q[1:].copy()
    ga, gb = g[:-1].copy(), g[1:].copy()
    while len(pa):
        mot = np.hypot(pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1]) + rho * np.abs(pb[:, 2] - pa[:, 2])
        bad = ga + gb <= mot + tiny
        if not bad.any():
            break
        pa, pb, ga, gb = pa[bad], pb[bad], ga[bad], gb[bad]
        if samples + len(pa) > max_samples:
            return PathCheck(False, gmin, samples, far, end,
                             f"not resolved within {max_samples} samples")
        pm = 0.5 * (pa + pb)
        gm = _clearance(shape, c, r, pm)
        samples += len(pm)
        gmin = min(gmin, float(gm.min()))
        if gm.min() <= tiny:
            return PathCheck(False, gmin, samples, far, end, "a sample of the path collides")
        pa, pb = np.concatenate([pa, pm]), np.concatenate([pm, pb])
        ga, gb = np.concatenate([ga, gm]), np.concatenate([gm, gb])
    if not end > far + tiny:
        return PathCheck(False, gmin, samples, far, end,
                         "the path does not end outside the robots' reach")
    return PathCheck(True, gmin, samples, far, end, "")


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class CageResult:
    """Certified caging verdict of :func:`check_cage`.

    Attributes
    ----------
    verdict : {"caged", "escapes", "uncertain"}
    band : float
        Width (m) of what the proof could not resolve: for ``caged`` the largest
        conservative margin (rotation bound ``delta`` plus arc polygonisation error) of any
        theta slab the proof used; for ``escapes`` the margin the certified-free sets were
        shrunk by; for ``uncertain`` the margin of the finest reachable slabs.
    escape_path : ndarray, shape (M, 3), or None
        For ``escapes``: poses ``(x, y, theta)`` (theta unwrapped) from the start pose to a
        pose from which the object translates to infinity, re-checked by
        :func:`verify_path`. The path is the linear interpolation of these poses.
    seconds : float
        Wall time of the check (s).
    slabs : int
        Number of theta slabs of the final partition (1 for a disk).
    approximation : str
        What approximation produced the verdict.
    pose : tuple of float
        Start pose ``(x, y, theta)``.
    robots : ndarray, shape (k, 2)
        Robot centres (m).
    robot_radius : float
        Robot radius (m).
    shape : Polygon or Disk
    requested_band : float
        The ``band`` argument (m).
    start_clearance : float
        Exact clearance (m) of the start pose.
    path_check : PathCheck or None
        The re-check of ``escape_path``.
    """

    verdict: str
    band: float
    escape_path: np.ndarray | None
    seconds: float
    slabs: int
    approximation: str
    pose: tuple
    robots: np.ndarray
    robot_radius: float
    shape: Shape
    requested_band: float = 0.01
    start_clearance: float = float("nan")
    path_check: PathCheck | None = None

    @property
    def caged(self) -> bool:
        """True iff the verdict is a proven ``caged``."""
        return self.verdict == "caged"

    @property
    def certain(self) -> bool:
        """True iff the verdict is ``caged`` or ``escapes``."""
        return self.verdict != "uncertain"

    def to_json(self) -> dict:
        """Plain-JSON form (lists, floats, strings)."""
        return {
            "verdict": self.verdict,
            "band": float(self.band),
            "requested_band": float(self.requested_band),
            "escape_path": None if self.escape_path is None else self.escape_path.tolist(),
            "seconds": float(self.seconds),
            "slabs": int(self.slabs),
            "approximation": self.approximation,
            "pose": [float(v) for v in self.pose],
            "robots": self.robots.tolist(),
            "robot_radius": float(self.robot_radius),
            "shape": self.shape.to_json(),
            "start_clearance": float(self.start_clearance),
            "path_check": None if self.path_check is None else self.path_check.to_json(),
        }

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw the scene, the C-obstacle slice at the start angle and any escape path.

        Delegates to :func:`robocage.viz.cage.plot_cage`; returns the matplotlib axes.
        """
        from .viz.cage import plot_cage

        return plot_cage(self, ax=ax, **kwargs)


@dataclass(frozen=True)
class CageTolerance:
    """Tolerance ``eps*`` of a formation (DESIGN.md), from :func:`cage_tolerance`.

    Attributes
    ----------
    eps : float
        Proven lower bound (m) of ``eps*``: the cage is certified with every robot radius
        reduced by ``eps``, so it holds whenever every robot is within ``eps`` of its planned
        position. Never larger than the truth. 0 if the formation is not proven caged.
    resolution : float
        ``upper - eps`` (m): the bisection left ``eps*`` (of the shrunk-radius test)
        unresolved in ``[eps, upper]``. 0 when ``capped``.
    upper : float
        Smallest tested eps (m) that was not proven caged (``robot_radius`` if capped).
    upper_verdict : str or None
        Verdict at ``upper``: ``"escapes"`` (proven: the shrunk-radius cage fails there) or
        ``"uncertain"``; None when capped.
    verdict_at_zero : str
        Verdict with the full robot radius.
    capped : bool
        True if the cage holds even with point robots (eps = robot radius): eps* is capped
        at the robot radius.
    checks : int
        Number of :func:`check_cage` calls.
    seconds : float
        Wall time (s).
    band : float
        ``band`` passed to each check (m).
    robot_radius : float
        The full robot radius (m).
    """

    eps: float
    resolution: float
    upper: float
    upper_verdict: str | None
    verdict_at_zero: str
    capped: bool
    checks: int
    seconds: float
    band: float
    robot_radius: float

    def to_json(self) -> dict:
        return {
            "eps": float(self.eps),
            "resolution": float(self.resolution),
            "upper": float(self.upper),
            "upper_verdict": self.upper_verdict,
            "verdict_at_zero": self.verdict_at_zero,
            "capped": bool(self.capped),
            "checks": int(self.checks),
            "seconds": float(self.seconds),
            "band": float(self.band),
            "robot_radius": float(self.robot_radius),
        }


# --------------------------------------------------------------------------- C-obstacles


def _mirror_place(geom: Any, robots: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``c_i - Rot(theta_j) geom`` for every angle j and robot i; array (n, k) of geometries."""
    n, k = len(angles), len(robots)
    if geom.is_empty:
        return np.full((n, k), shapely.Polygon(), dtype=object)
    nc = int(shapely.get_num_coordinates(geom))
    cs = np.repeat(np.repeat(np.cos(angles), k), nc)
    sn = np.repeat(np.repeat(np.sin(angles), k), nc)
    cx = np.repeat(np.tile(robots[:, 0], n), nc)
    cy = np.repeat(np.tile(robots[:, 1], n), nc)

    def f(xy: np.ndarray) -> np.ndarray:
        x, y = xy[:, 0], xy[:, 1]
        return np.column_stack([cx - (cs * x - sn * y), cy - (sn * x + cs * y)])

    geoms = np.empty(n * k, dtype=object)
    geoms[:] = [geom] * (n * k)
    return shapely.transform(geoms, f).reshape(n, k)


def c_obstacle(shape: Shape, robots: Any, robot_radius: float, theta: float, *,
               inscribed: bool = True, max_error: float = TOL.arc_error) -> Any:
    """Polygonal union of the C-obstacles ``CO_i(theta)`` (world frame).

    Parameters
    ----------
    shape : Polygon or Disk
    robots : array_like, shape (k, 2)
    robot_radius : float
        r >= 0 (m).
    theta : float
        Object orientation (rad).
    inscribed : bool
        True: inside the true (open) C-obstacle union; False: contains it.
    max_error : float
        Arc polygonisation error (m).

    Returns
    -------
    shapely geometry
        The set of object positions ``p`` at which the object at ``(p, theta)`` overlaps a
        robot (approximately, see ``inscribed``).
    """
    shape = _as_shape(shape)
    c = _as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    th = float(theta)
    dil = dilate(shape, r, inscribed=inscribed, max_error=max_error).polygon
    return shapely.union_all(_mirror_place(dil, c, np.array([th]))[0])


# --------------------------------------------------------------------------- polygon paths


def _largest_polygon(geom: Any) -> Any:
    parts = [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and g.area > 0]
    if not parts:
        return None
    return max(parts, key=lambda g: g.area)


def _path_in_polygon(poly: Any, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """A polyline from ``a`` to ``b`` inside the closed polygon ``poly`` (with holes).

    Uses a constrained Delaunay triangulation: consecutive waypoints are points of a common
    triangle (the end points and midpoints of shared interior edges), so every segment lies
    in a triangle; then shortcuts segments that ``poly`` covers. Returns ``[a, ..., b]``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if poly.covers(LineString([a, b])):
        return [a, b]
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    tris = tris[shapely.area(tris) > 0]
    if len(tris) == 0:
        return [a, b]
    ta = np.flatnonzero(shapely.intersects_xy(tris, a[0], a[1]))
    tb = np.flatnonzero(shapely.intersects_xy(tris, b[0], b[1]))
    if len(ta) == 0 or len(tb) == 0:
        return [a, b]
    coords = shapely.get_coordinates(tris).reshape(len(tris), 4, 2)[:, :3]
    edge_of: dict[tuple, list[int]] = {}
    for t in range(len(tris)):
        for e in range(3):
            p, q = tuple(coords[t, e]), tuple(coords[t, (e + 1) % 3])
            key = (p, q) if p <= q else (q, p)
            edge_of.setdefault(key, []).append(t)
    nbrs: dict[int, list[tuple[int, np.ndarray]]] = {}
    for key, ts in edge_of.items():
        if len(ts) == 2:
            mid = 0.5 * (np.array(key[0]) + np.array(key[1]))
            nbrs.setdefault(ts[0], []).append((ts[1], mid))
            nbrs.setdefault(ts[1], []).append((ts[0], mid))
    targets = set(int(t) for t in tb)
    # Dijkstra over triangles, the cost being the waypoint polyline length
    start_pts = {int(t): a for t in ta}
    dist: dict[int, float] = {t: 0.0 for t in start_pts}
    prev: dict[int, tuple[int, np.ndarray] | None] = {t: None for t in start_pts}
    where: dict[int, np.ndarray] = dict(start_pts)
    heap = [(0.0, t) for t in start_pts]
    heapq.heapify(heap)
    found = None
    while heap:
        d, t = heapq.heappop(heap)
        if d > dist.get(t, math.inf):
            continue
        if t in targets:
            found = t
            break
        for u, mid in nbrs.get(t, []):
            nd = d + float(np.hypot(*(mid - where[t])))
            if nd < dist.get(u, math.inf):
                dist[u] = nd
                prev[u] = (t, mid)
                where[u] = mid
                heapq.heappush(heap, (nd, u))
    if found is None:
        return [a, b]
    mids = []
    t = found
    while prev[t] is not None:
        pt, mid = prev[t]  # type: ignore[misc]
        mids.append(mid)
        t = pt
    way = [a] + mids[::-1] + [b]
    # shortcut: extend each segment as far as the polygon covers it
    out = [way[0]]
    i = 0
    while i < len(way) - 1:
        j = i + 1
        while j + 1 < len(way) and poly.covers(LineString([way[i], way[j + 1]])):
            j += 1
        out.append(way[j])
        i = j
    return out


# --------------------------------------------------------------------------- engine


@dataclass
class _Slabs:
    """Free components of one kind (inner = over-approximated free, outer = certainly free)."""

    parts: dict = field(default_factory=dict)  # slab key -> array of polygons
    outer: dict = field(default_factory=dict)  # slab key -> index of the unbounded part
    edges: dict = field(default_factory=dict)  # (key_a, key_b) -> list of (ia, ib)


class _Engine:
    """State of one :func:`check_cage` run (validated scene, caches)."""

    def __init__(self, shape: Shape, robots: np.ndarray, r: float, pose: tuple,
                 band: float, max_slabs: int) -> None:
        self.shape = shape
        self.robots = robots
        self.r = r
        self.pose = pose
        self.p0 = np.array(pose[:2])
        self.theta0 = pose[2]
        self.band = band
        self.max_slabs = max_slabs
        self.rotation_free = isinstance(shape, Disk)
        self.rho = float(shape.rho)
        self.cbar = robots.mean(axis=0)
        self.rc = float(np.hypot(*(robots - self.cbar).T).max())
        scale = max(1.0, self.rc + self.rho + r)
        self.scale = scale
        # rounding in GEOS grows with the magnitude of the coordinates
        self.margin = TOL.numeric_margin * max(scale, float(np.abs(self.cbar).max())
                                               + scale, float(np.abs(self.p0).max()))
        self.kappa = band / 4.0
        self.far = self.rc + self.rho + r  # beyond: every pose is free
        self.d0 = 2 * math.pi / _N_SLABS0
        # every obstacle set lies within this distance of the mean robot position
        reach = self.far + self.delta(0) + self.kappa + self.band + self.margin
        self.target = reach + 0.1 * scale
        half = 1.25 * max(self.target, float(np.hypot(*(self.p0 - self.cbar))) + 0.1 * scale)
        self.box = shapely.box(self.cbar[0] - half, self.cbar[1] - half,
                               self.cbar[0] + half, self.cbar[1] + half)
        self.corner = (self.cbar[0] - half, self.cbar[1] - half)
        self.base = self.theta0 - self.d0 / 2
        self.u0 = self.d0 / 2
        self.inner = _Slabs()
        self.outer = _Slabs()
        self._dil: dict = {}

    # slabs ------------------------------------------------------------------
    def width(self, level: int) -> float:
        return 2 * math.pi if self.rotation_free else self.d0 / 2**level

    def delta(self, level: int) -> float:
        """Largest displacement (m) of an object point within a slab of this level."""
        if self.rotation_free:
            return 0.0
        return 2.0 * self.rho * math.sin(self.width(level) / 4.0)

    def lohi(self, key: tuple) -> tuple[float, float]:
        lvl, i = key
        w = self.width(lvl)
        return i * w, (i + 1) * w

    def mid_angle(self, key: tuple) -> float:
        lo, hi = self.lohi(key)
        return self.base + 0.5 * (lo + hi)

    def _dilation(self, radius: float, inscribed: bool, max_error: float) -> Any:
        k = (round(radius, 15), inscribed, max_error)
        if k not in self._dil:
            self._dil[k] = dilate(self.shape, radius, inscribed=inscribed,
                                  max_error=max_error).polygon
        return self._dil[k]

    def arc_error(self, level: int) -> float:
        """Arc polygonisation error (m) used at a slab level: a fraction of its delta."""
        return min(max(self.delta(level) / 8.0, TOL.arc_error), self.band / 4.0)

    def margin_of(self, level: int) -> float:
        """Conservative margin (m) of the inner (caging) sets of a level: delta + arc error."""
        return self.delta(level) + self.arc_error(level) + self.margin

    def radius(self, kind: str, level: int) -> float:
        if kind == "inner":
            return self.r - self.delta(level) - self.margin
        return self.r + self.delta(level) + self.kappa + self.margin

    def ensure(self, kind: str, keys: list) -> None:
        """Compute the free components of the given slabs (cached)."""
        store = self.inner if kind == "inner" else self.outer
        todo = [k for k in keys if k not in store.parts]
        by_level: dict[int, list] = {}
        for k in todo:
            by_level.setdefault(k[0], []).append(k)
        for lvl, ks in by_level.items():
            geom = self._dilation(self.radius(kind, lvl), kind == "inner", self.arc_error(lvl))
            mids = np.array([self.mid_angle(k) for k in ks])
            self._store(store, ks, self._free(geom, mids))

    def _free(self, geom: Any, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obst = _mirror_place(geom, self.robots, angles)
        unions = shapely.union_all(obst, axis=1)
        free = shapely.difference(self.box, unions)
        parts, idx = shapely.get_parts(free, return_index=True)
        keep = shapely.area(parts) > 0
        return parts[keep], idx[keep]

    def _store(self, store: _Slabs, keys: list, res: tuple[np.ndarray, np.ndarray]) -> None:
        parts, idx = res
        outer_flag = shapely.intersects_xy(parts, *self.corner)
        for j, key in enumerate(keys):
            sel = np.flatnonzero(idx == j)
            store.parts[key] = parts[sel]
            o = np.flatnonzero(outer_flag[sel])
            store.outer[key] = int(o[0]) if len(o) else -1

    def ensure_edges(self, kind: str, pairs: list) -> None:
        """Adjacency between components of consecutive slabs (cached)."""
        store = self.inner if kind == "inner" else self.outer
        todo = [pr for pr in pairs if pr not in store.edges]
        if not todo:
            return
        ga, gb, owner = [], [], []
        for pr in todo:
            store.edges[pr] = []
        for n, (ka, kb) in enumerate(todo):
            pa, pb = store.parts[ka], store.parts[kb]
            oa, ob = store.outer[ka], store.outer[kb]
            if oa >= 0 and ob >= 0:
                # both unbounded components contain the ring between the obstacles and the
                # box, so they always overlap with positive area
                store.edges[todo[n]].append((oa, ob))
            for ia in range(len(pa)):
                for ib in range(len(pb)):
                    if ia == oa and ib == ob:
                        continue
                    ga.append(pa[ia])
                    gb.append(pb[ib])
                    owner.append((n, ia, ib))
        if not ga:
            return
        A, B = np.array(ga, dtype=object), np.array(gb, dtype=object)
        if kind == "inner":
            # closed sets: touching counts as connected (conservative for the proof)
            hit = shapely.intersects(A, B)
        else:
            hit = shapely.intersects(A, B)
            sel = np.flatnonzero(hit)
            if len(sel):
                area = shapely.area(shapely.intersection(A[sel], B[sel]))
                hit[sel] = area > 1e-14 * self.scale**2
        for (n, ia, ib), h in zip(owner, hit):
            if h:
                store.edges[todo[n]].append((ia, ib))

    # main ---------------------------------------------------------------------
    def start_slabs(self, slabs: list) -> list[int]:
        out = []
        for s, key in enumerate(slabs):
            lo, hi = self.lohi(key)
            if lo <= self.u0 <= hi:
                out.append(s)
        return out

    def bfs(self, kind: str, slabs: list, starts: list[tuple[int, int]]):
        """Breadth-first search over (slab position, component); returns parents and hit."""
        store = self.inner if kind == "inner" else self.outer
        n = len(slabs)
        parent: dict = {s: None for s in starts}
        queue = deque(starts)
        hit = None
        while queue:
            node = queue.popleft()
            s, a = node
            if a == store.outer[slabs[s]] and hit is None:
                hit = node  # keep going: the whole reachable set is needed for refinement
            if n < 2:
                continue
            nxt = (s + 1) % n
            for ia, ib in store.edges[(slabs[s], slabs[nxt])]:
                if ia == a and (nxt, ib) not in parent:
                    parent[(nxt, ib)] = node
                    queue.append((nxt, ib))
            prv = (s - 1) % n
            for ia, ib in store.edges[(slabs[prv], slabs[s])]:
                if ib == a and (prv, ia) not in parent:
                    parent[(prv, ia)] = node
                    queue.append((prv, ia))
        return parent, hit

    def pairs(self, slabs: list, positions: set[int] | None = None) -> list:
        n = len(slabs)
        if n < 2:
            return []
        if positions is None:
            return [(slabs[s], slabs[(s + 1) % n]) for s in range(n)]
        return [(slabs[s], slabs[(s + 1) % n]) for s in sorted(positions)
                if (s + 1) % n in positions]

    def run(self, find_escape: bool, tight: bool = False) -> dict:
        if self.rotation_free:
            slabs = [(0, 0)]
        else:
            slabs = [(0, i) for i in range(_N_SLABS0)]
        iterations = 0
        proven = None
        while True:
            iterations += 1
            self.ensure("inner", slabs)
            self.ensure_edges("inner", self.pairs(slabs))
            starts = []
            for s in self.start_slabs(slabs):
                parts = self.inner.parts[slabs[s]]
                for a in np.flatnonzero(shapely.intersects_xy(parts, *self.p0)):
                    starts.append((s, int(a)))
            if not starts:
                raise CollisionError("the start pose overlaps a robot (start position is inside "
                                     "a certain C-obstacle)")
            parent, hit = self.bfs("inner", slabs, starts)
            reach = {s for s, _ in parent}
            if hit is None:
                used = set(reach)
                if len(slabs) > 1:
                    for s in reach:
                        used.update({(s - 1) % len(slabs), (s + 1) % len(slabs)})
                lv = min(slabs[s][0] for s in used)  # the coarsest slab the proof relies on
                proven = {"verdict": "caged", "slabs": slabs, "band": self.margin_of(lv),
                          "iterations": iterations}
                coarse = [s for s in used if self.margin_of(slabs[s][0]) > self.band]
                if not tight or not coarse or len(slabs) + len(coarse) > self.max_slabs:
                    return proven
                slabs = self.split(slabs, set(coarse))
                continue
            if proven is not None:
                # a finer partition lost the proof (possible in principle, as the polygonal
                # sets are not nested): the coarser proof stands
                return proven
            if find_escape:
                path = self.escape(slabs, reach)
                if path is not None:
                    return path | {"slabs": slabs, "iterations": iterations}
            refine = [s for s in reach if self.margin_of(slabs[s][0]) > self.band]
            if _WITNESS and refine:
                # counterexample-guided: refine the slabs of one path to the unbounded
                # component first (and their neighbours); all reachable ones only when the
                # path is already at the requested band
                wit = set()
                node = hit
                while node is not None:
                    wit.update({(node[0] + o) % len(slabs) for o in (-1, 0, 1)})
                    node = parent[node]
                wref = [s for s in refine if s in wit]
                if wref:
                    refine = wref
            lv = min(slabs[s][0] for s in reach)
            if not refine or len(slabs) + len(refine) > self.max_slabs or self.rotation_free:
                return {"verdict": "uncertain", "slabs": slabs, "band": self.margin_of(lv),
                        "iterations": iterations, "stopped": (
                            "slab budget max_slabs reached" if refine and not self.rotation_free
                            else "requested band reached")}
            slabs = self.split(slabs, set(refine))

    @staticmethod
    def split(slabs: list, positions: set[int]) -> list:
        """Halve the slabs at the given positions (the list stays sorted by angle)."""
        new = []
        for s, (lvl, i) in enumerate(slabs):
            if s in positions:
                new.extend([(lvl + 1, 2 * i), (lvl + 1, 2 * i + 1)])
            else:
                new.append((lvl, i))
        return new

    # escape certificate ---------------------------------------------------------
    def start_component(self, g0: float) -> tuple[Any, float] | None:
        """Certainly-free component of the start slice (theta = theta0 exactly)."""
        ks = min(self.kappa, g0 / 2.0)
        if ks <= 4 * self.margin:
            return None
        arc = self.r + ks + (self.shape.radius if isinstance(self.shape, Disk) else 0.0)
        q = quad_segs_for(arc, ks / 4.0)
        geom = dilate(self.shape, self.r + ks + self.margin, inscribed=False, quad_segs=q).polygon
        parts, _ = self._free(geom, np.array([self.theta0]))
        inside = np.flatnonzero(shapely.contains_xy(parts, *self.p0))
        if len(inside) == 0:
            return None
        return parts[inside[0]], ks

    def escape(self, slabs: list, reach: set[int]) -> dict | None:
        g0 = self.g0
        if not hasattr(self, "_start_comp"):
            self._start_comp = self.start_component(g0)
        if self._start_comp is None:
            return None
        start, ks = self._start_comp
        start_outer = bool(shapely.intersects_xy(start, *self.corner))
        nodes: list = ["start"]
        if not start_outer:
            if self.rotation_free:
                return None
            keys = [slabs[s] for s in sorted(reach)]
            self.ensure("outer", keys)
            self.ensure_edges("outer", self.pairs(slabs, reach))
            starts = []
            for s in self.start_slabs(slabs):
                if s not in reach:
                    continue
                parts = self.outer.parts[slabs[s]]
                area = shapely.area(shapely.intersection(parts, start))
                for a in np.flatnonzero(area > 1e-14 * self.scale**2):
                    starts.append((s, int(a)))
            if not starts:
                return None
            # restrict the search to G-reachable slabs: the outer sets are subsets there
            parent, hit = self._bfs_restricted(slabs, starts, reach)
            if hit is None:
                return None
            chain = []
            node = hit
            while node is not None:
                chain.append(node)
                node = parent[node]
            nodes += chain[::-1]
        path = self.build_path(slabs, nodes, start)
        check = verify_path(self.shape, self.robots, self.r, path)
        if not check.ok:
            self.failed_check = check
            return None
        used = [slabs[s][0] for s, _ in nodes[1:]]
        if used:
            lv = min(used)
            margin = self.delta(lv) + self.kappa + self.arc_error(lv)
        else:
            margin = ks + ks / 4.0
        return {"verdict": "escapes", "path": path, "check": check,
                "band": margin + self.margin, "kappa_start": ks}

    def _bfs_restricted(self, slabs: list, starts: list, reach: set[int]):
        store = self.outer
        n = len(slabs)
        parent: dict = {s: None for s in starts}
        queue = deque(starts)
        while queue:
            node = queue.popleft()
            s, a = node
            if a == store.outer[slabs[s]]:
                return parent, node
            nxt, prv = (s + 1) % n, (s - 1) % n
            if nxt in reach:
                for ia, ib in store.edges[(slabs[s], slabs[nxt])]:
                    if ia == a and (nxt, ib) not in parent:
                        parent[(nxt, ib)] = node
                        queue.append((nxt, ib))
            if prv in reach:
                for ia, ib in store.edges[(slabs[prv], slabs[s])]:
                    if ib == a and (prv, ia) not in parent:
                        parent[(prv, ia)] = node
                        queue.append((prv, ia))
        return parent, None

    def build_path(self, slabs: list, nodes: list, start: Any) -> np.ndarray:
        """Explicit poses along a chain of certainly-free components (see check_cage)."""
        n = len(slabs)
        cur = self.p0.copy()
        th = self.theta0
        u = self.u0
        poses = [np.array([cur[0], cur[1], th])]
        prev_geom, prev_s = start, None

        def translate(geom: Any, to: np.ndarray) -> None:
            nonlocal cur
            for w in _path_in_polygon(geom, cur, to)[1:]:
                poses.append(np.array([w[0], w[1], th]))
            cur = np.asarray(to, dtype=float)

        for s, a in nodes[1:]:
            geom = self.outer.parts[slabs[s]][a]
            inter = _largest_polygon(shapely.intersection(prev_geom, geom))
            x = np.array(shapely.point_on_surface(inter).coords[0])
            translate(prev_geom, x)
            if prev_s is not None:
                lo, hi = self.lohi(slabs[prev_s])
                if s == (prev_s + 1) % n:
                    th += hi - u
                    u = hi if s != 0 else 0.0
                else:
                    th -= u - lo
                    u = lo if prev_s != 0 else 2 * math.pi
                poses.append(np.array([cur[0], cur[1], th]))
            prev_geom, prev_s = geom, s
        # leave through the unbounded component to a pose beyond the robots' reach
        d = cur - self.cbar
        nd = float(np.hypot(*d))
        direction = d / nd if nd > 0 else np.array([1.0, 0.0])
        far_pt = self.cbar + self.target * direction
        translate(prev_geom, far_pt)
        arr = np.array(poses)
        keep = np.ones(len(arr), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(arr, axis=0)) > 1e-12 * self.scale, axis=1)
        return arr[keep]


# --------------------------------------------------------------------------- API


def check_cage(shape: Any, robots: Any, robot_radius: float,
               pose: Any = (0.0, 0.0, 0.0), *, band: float = 0.01,
               max_slabs: int = 2048, find_escape: bool = True,
               tight: bool = False) -> CageResult:
    """Certified caging test of an object among fixed disk robots in ``R^2 x S^1``.

    Parameters
    ----------
    shape : Polygon or Disk or str
        The object (object frame; a string is parsed with
        :func:`~robocage.shapes.parse_shape`). Any simple polygon, convex or not.
    robots : array_like, shape (k, 2)
        Robot centres (m, world frame), k >= 1.
    robot_radius : float
        Robot radius r >= 0 (m); r = 0 means point robots.
    pose : (x, y, theta)
        Start pose of the object (m, m, rad).
    band : float
        Target resolution (m): theta slabs are refined until a verdict is proven or the
        margin ``delta + arc error`` of every reachable slab is <= ``band``. Also sets the
        clearance ``band / 4`` kept by escape paths; arcs are polygonised with error
        ``min(max(delta / 8, 1e-4), band / 4)``.
    max_slabs : int
        Budget of theta slabs; beyond it the verdict stays ``uncertain``.
    find_escape : bool
        Also search for a certified escape path (otherwise the verdict is ``caged`` or
        ``uncertain``).
    tight : bool
        After proving ``caged``, keep refining the slabs the proof uses until its ``band``
        is <= ``band`` (or ``max_slabs``). By default a proof found with coarse slabs is
        returned as is: it holds with the larger margin it reports.

    Returns
    -------
    CageResult

    Raises
    ------
    InvalidShapeError, InvalidInputError, InvalidParameterError
        Bad shape, robots not (N, 2) or non-finite, negative radius, bad band.
    CollisionError
        The start pose overlaps a robot (clearance < -1e-9 m, scaled).

    Notes
    -----
    **C-obstacles.** ``CO_i(theta) = {p : dist(c_i, p + Rot(theta) O) < r}``. Cut ``S^1`` into
    closed slabs ``I_j`` of width ``D_j`` and midpoint ``m_j``. For theta in ``I_j`` every
    object point ``o`` satisfies ``|Rot(theta) o - Rot(m_j) o| <= 2 rho sin(D_j / 4) =
    delta_j`` (chord of an arc of at most ``D_j / 2``; ``rho`` = ``shape.rho``). Hence, with
    ``X (+) B_s`` meaning erosion by ``-s`` when ``s < 0``:

    * ``A_ij = c_i - Rot(m_j) (O (+) B_{r - delta_j - mu})`` lies in ``CO_i(theta)`` for every
      theta in ``I_j`` (if ``s = r - delta - mu >= 0``: a point ``o`` at distance ``<= s`` gives
      ``|p + Rot(theta) o - c_i| <= s + delta < r``; if ``s < 0``: the ball of radius ``-s``
      around the point ``o'`` lies in ``O`` and ``Rot(m_j - theta) o'`` is within ``delta`` of
      ``o'``, so ``O`` has a point within ``r - mu`` of it). Polygons are inscribed
      (:func:`~robocage.minkowski.dilate` with ``inscribed=True``); ``mu`` = numeric margin.
    * ``B_ij = c_i - Rot(m_j) (O (+) B_{r + delta_j + kappa + mu})`` (circumscribed) contains
      every ``CO_i(theta)``, theta in ``I_j``, with room ``kappa``.

    ``G_j = box - union_i A_ij`` contains the free slice at every theta in ``I_j``;
    ``H_j = box - union_i B_ij`` is free, with clearance >= ``kappa``, at every theta in
    ``I_j``. The box contains all obstacles; its component touching the box corner is the
    unbounded one. A disk object needs no slabs (``delta = 0``).

    **Proof of ``caged``.** Nodes are ``(j, component of G_j)``; ``(j, a)`` and ``(j+1, b)``
    (cyclically) are joined when the closed components intersect (touching counts). The
    start nodes are the components containing ``p0`` in every slab containing ``theta0``.
    ``caged`` is returned iff no node reachable from a start node is the unbounded
    component. Let ``W`` be the union of ``a x I_j`` over reachable nodes. For a continuous
    free path ``gamma: [0, 1] -> R^2 x S^1`` from the start pose, the set ``T`` of ``t``
    with ``gamma([0, t])`` in ``W`` is open (components of ``G_j`` are open sets, the slabs
    containing ``theta(t)`` cover a neighbourhood of it, and at a slab boundary the
    position lies in a component of both slabs, which are then joined, hence both
    reachable) and closed (a limit of positions in a reachable component of a slab lies in
    a component of that closed slab's ``G_j`` which, being open, contains the tail of the
    sequence). So ``T = [0, 1]``: the free component of the start is inside ``W``, which is
    bounded. Slabs not reachable need no refinement; the reported ``band`` is the largest
    ``delta + arc error`` of the slabs the proof used (reachable ones and their neighbours).
    The argument holds for any partition of ``S^1`` into closed slabs, so slabs of different
    widths may be mixed (adaptive refinement).

    **Certificate of ``escapes``.** The same graph on the certainly-free ``H_j`` (joined
    when the intersection has positive area), starting from the component of ``p0`` in a
    certainly-free slice at ``theta0`` exactly (clearance ``min(kappa, g0 / 2)``), reaching
    the unbounded component. The path translates inside a component at fixed theta (a
    polyline through a constrained Delaunay triangulation), crosses to the next slab at a
    point of both components by rotating in place to the common slab boundary, and ends at
    a pose beyond ``R_c + rho + r`` from the mean robot position, from which translating
    radially outward is free. The whole path is then re-checked by :func:`verify_path`
    (exact clearance, Lipschitz-dense samples); only if that passes is the verdict
    ``escapes``.

    **Otherwise** slabs reachable in the ``G`` graph are halved (those on one witness path
    to the unbounded component first) until a verdict is proven, their margin is <=
    ``band``, or ``max_slabs`` is hit: ``uncertain``.

    All sets are computed in a frame centred at the mean robot position (caging is
    translation invariant; GEOS rounding then scales with the size of the scene rather than
    its offset), and an escape path is re-checked by :func:`verify_path` again in world
    coordinates before it is returned.

    A start pose that touches a robot (clearance below a few ``1e-9`` m) can be proven
    ``caged`` but not certified to escape (the Lipschitz re-check needs positive clearance),
    so such a scene is at best ``uncertain``; the approximation string says so.
    """
    t_start = time.perf_counter()
    shp = _as_shape(shape)
    c = _as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    p = as_pose(pose)
    b = check_positive("band", band)
    try:
        ms = int(max_slabs)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"max_slabs must be an integer, got {max_slabs!r}") from None
    if ms < _N_SLABS0:
        raise InvalidParameterError(f"max_slabs must be >= {_N_SLABS0}, got {max_slabs!r}")
    # work in a frame centred at the mean robot position: caging is translation invariant,
    # and GEOS rounding then scales with the size of the scene, not with its offset
    origin = c.mean(axis=0)
    c_loc = c - origin
    p_loc = (p[0] - origin[0], p[1] - origin[1], p[2])
    eng = _Engine(shp, c_loc, r, p_loc, b, ms)
    g0 = float(_clearance(shp, c, r, np.array([p]))[0])
    if g0 < -0.5 * eng.margin:
        raise CollisionError(f"the start pose overlaps a robot (clearance {g0:.3g} m)")
    eng.g0 = min(g0, float(_clearance(shp, c_loc, r, np.array([p_loc]))[0]))
    out = eng.run(find_escape, tight=bool(tight))
    verdict = out["verdict"]
    if verdict == "escapes":
        # the path was verified in the local frame; re-check it where it is reported
        world = np.array(out["path"], dtype=float)
        world[:, :2] += origin
        world[0] = p
        check = verify_path(shp, c, r, world)
        if check.ok:
            out = out | {"path": world, "check": check}
        else:  # pragma: no cover - rounding between the frames would have to exceed kappa
            out = {"verdict": "uncertain", "slabs": out["slabs"], "band": out["band"],
                   "stopped": f"the escape path failed the world-frame re-check ({check.reason})"}
            verdict = "uncertain"
    slabs = out["slabs"]
    n = len(slabs)
    if eng.rotation_free:
        approx = (f"disk object: rotation-free, C-obstacles are disks of radius R + r; arcs "
                  f"polygonised with error <= {eng.arc_error(0):.1e} m (inscribed for the caging "
                  f"proof, circumscribed for the escape certificate)")
    else:
        levels = sorted({k[0] for k in slabs})
        deltas = [eng.delta(lv) for lv in levels]
        errs = [eng.arc_error(lv) for lv in levels]
        approx = (f"theta slabs: {n} (delta {min(deltas):.3g}-{max(deltas):.3g} m, widths "
                  f"{eng.width(levels[-1]):.3g}-{eng.width(levels[0]):.3g} rad); obstacle arcs "
                  f"polygonised with error {min(errs):.2g}-{max(errs):.2g} m (inscribed for the "
                  f"caging proof, circumscribed for the escape certificate)")
    path = None
    check = None
    if verdict == "escapes":
        path = out["path"]
        check = out["check"]
        approx += (f"; escape path kept clearance >= {out['kappa_start']:.2g} m at the start and "
                   f"{eng.kappa:.2g} m in the slabs, re-checked on {check.samples} exact "
                   f"samples (min clearance {check.min_clearance:.3g} m)")
    elif verdict == "uncertain":
        approx += f"; stopped: {out['stopped']}"
        if find_escape and eng.g0 <= 8 * eng.margin:
            approx += "; the start pose touches a robot, so no escape path can be certified"
    return CageResult(
        verdict=verdict,
        band=float(out["band"]),
        escape_path=_frozen(path),
        seconds=time.perf_counter() - t_start,
        slabs=n,
        approximation=approx,
        pose=p,
        robots=c,
        robot_radius=r,
        shape=shp,
        requested_band=b,
        start_clearance=g0,
        path_check=check,
    )


def cage_tolerance(shape: Any, robots: Any, robot_radius: float,
                   pose: Any = (0.0, 0.0, 0.0), *, resolution: float = 1e-3,
                   band: float = 0.01, max_slabs: int = 2048) -> CageTolerance:
    """Tolerance ``eps*`` (m): largest robot displacement under which the cage holds.

    Sound test (DESIGN.md): the cage is certified by :func:`check_cage` with every robot
    radius reduced by ``eps`` (a robot displaced by at most ``eps`` covers the shrunk disk
    around its planned position, so it blocks at least as much). Smaller robots only enlarge
    the free space, so the shrunk-radius cage is monotone in ``eps``; the function bisects
    ``eps`` in ``[0, r]`` and returns the largest ``eps`` whose check was *proven* ``caged``.
    The result is therefore never larger than the truth (of the shrunk-radius test).

    Parameters
    ----------
    shape, robots, robot_radius, pose
        As for :func:`check_cage`.
    resolution : float
        Stop bisecting when the unresolved interval ``[eps, upper]`` is narrower (m).
    band : float
        ``band`` of each :func:`check_cage` call (m).
    max_slabs : int
        Slab budget of each call.

    Returns
    -------
    CageTolerance
        ``eps = 0`` (and ``verdict_at_zero`` != ``"caged"``) if the formation itself is not
        proven caged. ``eps`` is capped at ``robot_radius`` (``capped = True``) if even point
        robots cage the object.
    """
    t0 = time.perf_counter()
    shp = _as_shape(shape)
    c = _as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    p = as_pose(pose)
    res = check_positive("resolution", resolution)
    b = check_positive("band", band)
    checks = 0

    def caged(eps: float, escape: bool = False) -> str:
        nonlocal checks
        checks += 1
        return check_cage(shp, c, max(0.0, r - eps), p, band=b, max_slabs=max_slabs,
                          find_escape=escape).verdict

    v0 = caged(0.0, escape=True)
    if v0 != "caged":
        return CageTolerance(0.0, 0.0, 0.0, v0, v0, False, checks, time.perf_counter() - t0, b, r)
    if r == 0.0 or caged(r) == "caged":
        return CageTolerance(r, 0.0, r, None, v0, True, checks, time.perf_counter() - t0, b, r)
    lo, hi = 0.0, r
    while hi - lo > res:
        mid = 0.5 * (lo + hi)
        if caged(mid) == "caged":
            lo = mid
        else:
            hi = mid
    upper_verdict = caged(hi, escape=True)
    if upper_verdict == "caged":  # pragma: no cover - would contradict the bisection
        upper_verdict = "uncertain"
    return CageTolerance(lo, hi - lo, hi, upper_verdict, v0, False, checks,
                         time.perf_counter() - t0, b, r)
