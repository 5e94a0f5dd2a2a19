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
from ..minkowski import Dilation, dilate
from ..shapes import Disk, Shape, check_nonnegative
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


def _thin_ring(xy: np.ndarray, budget: float, shrink: bool) -> np.ndarray:
    """Drop vertices of one ring (interior on its left, not closed) on one side only.

    A run of vertices between two kept ones is replaced by their chord when every vertex
    of the run lies within ``budget`` (m) of the chord, over it (projecting into it), on
    the outer side (``shrink``: the
    chord cuts the region, which only shrinks) or on the inner side (the region only
    grows). Returns the kept vertices (at least 3, or ``xy`` itself).
    """
    n = len(xy)
    if n <= 4:
        return xy
    sgn = 1.0 if shrink else -1.0
    keep = [0]
    a = 0
    j = 1
    while j < n:
        # extend the chord from the anchor a as far as the run stays one-sided and close
        b = j + 1
        ok_to = j
        while b <= n:
            p, q = xy[a], xy[b % n]
            d = q - p
            ln = math.hypot(d[0], d[1])
            if ln == 0.0:
                break
            mid = xy[a + 1:b]
            # signed distance of the run's vertices, > 0 on the chord's right (outer side)
            side = sgn * ((mid[:, 0] - p[0]) * d[1] - (mid[:, 1] - p[1]) * d[0]) / ln
            along = ((mid[:, 0] - p[0]) * d[0] + (mid[:, 1] - p[1]) * d[1]) / (ln * ln)
            if side.min() < 0.0 or side.max() > budget or along.min() < 0.0 \
                    or along.max() > 1.0:
                break
            ok_to = b
            b += 1
        if ok_to >= n:
            break
        keep.append(ok_to)
        a = ok_to
        j = ok_to + 1
    if len(keep) < 3:
        return xy
    return xy[keep]


def thinned(geom: Any, budget: float, shrink: bool) -> Any:
    """``geom`` (a polygonal set) with fewer vertices, moved by at most ``budget`` (m).

    ``shrink``: the result is a subset of ``geom`` (for an inscribed obstacle); otherwise a
    superset (circumscribed). Only vertices whose removal moves the boundary to that side
    are dropped (see `_thin_ring`); a result that GEOS does not find valid is discarded
    for ``geom`` itself, so the containment holds whatever the input.
    """
    if budget <= 0.0 or geom.is_empty:
        return geom
    out = []
    for poly in shapely.get_parts(shapely.orient_polygons(geom)):
        rings = [np.asarray(poly.exterior.coords)[:-1]]
        rings += [np.asarray(h.coords)[:-1] for h in poly.interiors]
        new = [_thin_ring(xy, budget, shrink) for xy in rings]
        cand = shapely.Polygon(new[0], new[1:])
        if not cand.is_valid:
            return geom
        out.append(cand)
    res = out[0] if len(out) == 1 else shapely.MultiPolygon(out)
    if not res.is_valid:
        return geom
    return res


def lean_dilation(shape: Shape, radius: float, inscribed: bool, max_error: float) -> Any:
    """``shape (+) disk(radius)`` with few vertices, within ``max_error`` (m) of the true set.

    The exact construction (`robocage.minkowski.dilate`) leaves several near-collinear
    vertices at every vertex of a tessellated outline, and GEOS overlays of such polygons
    cost several times those of a buffer-like outline. So:

    * ``inscribed``: the exact inscribed dilation ``D`` with an eighth of the error, then a GEOS
      buffer by ``radius - err(D)`` (its arc vertices lie on that circle, its fillets span
      at most 1.5 angle quanta), clipped to ``D`` where ``D`` does not cover it (GEOS
      simplifies a buffer's input, which can fill shallow concavities): inside the true
      set whatever the buffer did, and within ``err(D) +`` its own arc error
      ``<= max_error`` of it.
    * circumscribed: the exact circumscribed dilation with half the error, thinned on the
      outer side only by the other half (`thinned`).

    Falls back to the exact dilation with ``max_error``.
    """
    if radius <= 0.0 or isinstance(shape, Disk):
        return dilate(shape, radius, inscribed=inscribed, max_error=max_error).polygon
    # inscribed: D's error moves the buffer's straight edges in as well, so D gets only
    # an eighth of the error (the proofs keep nearly the exact construction's strength)
    exact: Dilation = dilate(shape, radius, inscribed=inscribed,
                             max_error=(0.125 if inscribed else 0.5) * max_error)
    if not inscribed:
        return thinned(exact.polygon, max_error - exact.error, shrink=False)
    s = radius - exact.error * (1.0 + 1e-6) - 1e-12 * (radius + float(shape.rho))
    if s <= 0.0:
        return exact.polygon
    x = 1.0 - (max_error - exact.error) / s
    if not 0.0 < x < 1.0:
        return exact.polygon
    # the fillets span up to 1.5 quanta: s (1 - cos(0.75 pi / (2 q))) <= the error left
    q = max(1, int(math.ceil(0.75 * math.pi / (2.0 * math.acos(x)) - 1e-12)))
    base = shape.to_shapely() if not hasattr(shape, "pieces") else shapely.union_all(
        [p.to_shapely() for p in shape.pieces])
    lean = base.buffer(s, quad_segs=q)
    if lean.geom_type not in ("Polygon", "MultiPolygon") or not lean.is_valid:
        return exact.polygon
    full = _filled_specks(exact.polygon, base, radius)
    if full.covers(lean):
        return lean
    # GEOS simplifies the buffer's input by 1% of the distance (shallow concavities
    # vanish), so a buffer may stick out of the true set: clip it to the exact one
    lean = shapely.intersection(lean, full)
    if lean.geom_type not in ("Polygon", "MultiPolygon") or not lean.is_valid:
        return exact.polygon
    return lean


def _filled_specks(geom: Any, base: Any, radius: float) -> Any:
    """``geom`` with its speck holes filled where they lie inside ``base (+) disk(radius)``.

    The overlay of the exact construction leaves holes of area ~1e-33 m^2 (rounding) where
    pieces meet. A hole is filled only if its vertices are within ``radius`` of ``base``
    by more than its diameter (exact distances), so the filled set stays in the true one.
    """
    tiny = 1e-9 * radius * radius
    out = []
    changed = False
    for poly in shapely.get_parts(geom):
        keep = []
        for h in poly.interiors:
            hp = shapely.Polygon(h)
            if hp.area <= tiny:
                xy = np.asarray(h.coords)
                diam = float(np.ptp(xy, axis=0).max()) * math.sqrt(2.0)
                far = float(shapely.distance(shapely.points(xy), base).max())
                if far + diam <= radius:
                    changed = True
                    continue
            keep.append(h)
        out.append(shapely.Polygon(poly.exterior, keep))
    if not changed:
        return geom
    return out[0] if len(out) == 1 else shapely.MultiPolygon(out)
