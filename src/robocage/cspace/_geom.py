"""Polygonal C-obstacles (GEOS) and paths inside polygons, for the slab engine.

``c_obstacle`` draws the C-obstacle slice of a scene; `mirror_place` places copies of
a dilated shape at ``c_i - Rot(theta) O+``; `path_in_polygon` builds a polyline
inside a polygon through a constrained Delaunay triangulation (witness paths).
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString

from ..config import GEOMETRY_TOL
from ..minkowski import dilate
from ..shapes import Shape, check_nonnegative
from ._validate import as_robots, as_shape

__all__ = ["c_obstacle"]


def mirror_place(geom: Any, robots: np.ndarray, angles: np.ndarray) -> np.ndarray:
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
               inscribed: bool = True, max_error: float = GEOMETRY_TOL.arc_error) -> Any:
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
    shape = as_shape(shape)
    c = as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    th = float(theta)
    dil = dilate(shape, r, inscribed=inscribed, max_error=max_error).polygon
    return shapely.union_all(mirror_place(dil, c, np.array([th]))[0])




def largest_polygon(geom: Any) -> Any:
    parts = [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and g.area > 0]
    if not parts:
        return None
    return max(parts, key=lambda g: g.area)


def path_in_polygon(poly: Any, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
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
