"""Minkowski sums with the robot disk, and boundary sampling of ``O+ = O (+) disk(r)``.

Polygonal approximations of circular arcs come in two flavours, and every function says
which one it returns, because soundness depends on it:

* **inscribed** (chords of the true arcs): the polygon is *inside* the true set. Its error
  (largest gap, the chord sagitta) is at most ``r * (1 - cos(pi / (4 * quad_segs)))``.
* **circumscribed** (tangent segments of the true arcs): the polygon *contains* the true
  set; its overshoot is at most ``r * (1 / cos(pi / (4 * quad_segs)) - 1)``.

A set used as an obstacle in a proof of caging must be inscribed (the true obstacle is
larger, so the free space is over-approximated); a set used to certify free space must be
circumscribed. `dilate` builds both flavours itself from exact edge rectangles and
polygonised vertex sectors (GEOS buffers are not used: their arc pieces may span 1.5 angle
quanta, which breaks the usual radius-scaling argument for circumscribed polygons).

Examples
--------
>>> from robocage.shapes import rectangle
>>> s = boundary_samples(rectangle(1.0, 0.6), 0.15, count=400)
>>> s.points.shape, s.normals.shape
((400, 2), (400, 2))
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon as _ShapelyPolygon

from .config import GEOMETRY_TOL
from .errors import InvalidParameterError, InvalidShapeError
from .shapes import Disk, MultiPiece, Polygon, Shape, check_nonnegative

__all__ = [
    "arc_error",
    "quad_segs_for",
    "dilate",
    "Dilation",
    "BoundarySamples",
    "boundary_samples",
]


def arc_error(radius: float, quad_segs: int) -> float:
    """Chord sagitta (m) of a radius-``radius`` arc polygonised with ``quad_segs`` per quarter."""
    return float(radius) * (1.0 - math.cos(math.pi / (4.0 * quad_segs)))


def quad_segs_for(radius: float, max_error: float = GEOMETRY_TOL.arc_error) -> int:
    """Smallest segments-per-quarter-circle such that `arc_error` <= ``max_error``."""
    if radius <= 0.0:
        return 1
    if max_error <= 0.0:
        raise InvalidParameterError("max_error must be > 0")
    x = 1.0 - max_error / radius
    if x <= 0.0:
        return 1
    q = math.pi / (4.0 * math.acos(x))
    return max(1, int(math.ceil(q - 1e-12)))


@dataclass(frozen=True)
class Dilation:
    """A polygonal approximation of ``O (+) disk(radius)`` with its error bound.

    Attributes
    ----------
    polygon : shapely.Polygon or shapely.MultiPolygon
        The approximation, in the object frame (an erosion may split into several parts).
    radius : float
        The dilation radius (m) it approximates (negative: erosion).
    error : float
        Hausdorff distance bound (m) between ``polygon`` and the true set.
    inscribed : bool
        True if ``polygon`` is a subset of the true set, False if it contains it.
    """

    polygon: _ShapelyPolygon
    radius: float
    error: float
    inscribed: bool


def _quad_segs_both(radius: float, max_error: float) -> int:
    """Segments per quarter circle keeping both arc errors of a ``radius`` arc small.

    Both the chord sagitta and the tangent-polygon overshoot are <= ``max_error`` (m).
    """
    if radius <= 0.0:
        return 1
    if not (math.isfinite(max_error) and max_error > 0.0):
        raise InvalidParameterError(f"max_error must be > 0, got {max_error!r}")
    half = math.acos(radius / (radius + max_error))  # radius (1 / cos(half) - 1) = max_error
    if half <= 0.0:  # max_error below the floating-point resolution of radius
        raise InvalidParameterError(f"max_error {max_error!r} too small for radius {radius!r}")
    return max(1, int(math.ceil(math.pi / (4.0 * half) - 1e-12)))


def _fan(centre: np.ndarray, radius: float, a0: float, sweep: float, quantum: float,
         outside: bool) -> np.ndarray:
    """Vertices (m, 2) of the polygon ``centre, arc`` approximating a circular sector.

    The sector starts at angle ``a0`` (rad) and sweeps ``sweep`` rad (signed,
    ``|sweep| < 2 pi``), radius ``radius`` around ``centre``.

    The arc is cut into ``m = ceil(|sweep| / quantum)`` equal pieces of angle ``phi``.
    ``outside=False``: its points lie on the circle, so the arc is a chain of chords and the
    fan lies inside the sector. ``outside=True``: the end points lie on the circle and the
    interior points are the intersections of consecutive tangent lines (radius
    ``radius / cos(phi / 2)`` at the half-angles), so the fan contains the sector.
    """
    m = max(1, int(math.ceil(abs(sweep) / quantum - 1e-12)))
    phi = sweep / m
    if outside:
        ang = np.concatenate([[a0], a0 + (np.arange(m) + 0.5) * phi, [a0 + sweep]])
        rad = np.full(m + 2, radius / math.cos(0.5 * abs(phi)))
        rad[0] = rad[-1] = radius
    else:
        ang = a0 + np.arange(m + 1) * phi
        rad = np.full(m + 1, radius)
    arc = centre + rad[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.vstack([centre[None, :], arc])


def _polygons(rings: list[np.ndarray]) -> np.ndarray:
    """Polygons of the given vertex arrays (each (m, 2), not closed), built at once."""
    if not rings:
        return np.empty(0, dtype=object)
    idx = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    return shapely.polygons(shapely.linearrings(np.vstack(rings), indices=idx))


def _drop_slivers(geom: Any, tiny: float, inscribed: bool) -> Any:
    """Remove rounding leftovers of the overlay (areas in m^2).

    A subset (``inscribed``) may lose parts of area <= ``tiny``; a superset loses only
    degenerate parts (area <= ``1e-9 tiny``: a rounding leftover at a vertex), and its holes
    of area <= ``tiny`` are filled (which only enlarges).
    """
    parts = []
    for g in shapely.get_parts(geom):
        if g.geom_type != "Polygon" or g.area <= (tiny if inscribed else 1e-9 * tiny):
            continue
        if not inscribed and len(g.interiors):
            holes = [h for h in g.interiors if _ShapelyPolygon(h).area > tiny]
            g = _ShapelyPolygon(g.exterior, holes)
        parts.append(g)
    if not parts:
        return _ShapelyPolygon()
    if len(parts) == 1:
        return parts[0]
    return shapely.MultiPolygon(parts)


def dilate(shape: Shape, radius: float, *, inscribed: bool = True,
           max_error: float = GEOMETRY_TOL.arc_error, quad_segs: int | None = None) -> Dilation:
    """Polygonal ``shape (+) disk(radius)`` (``radius`` may be negative: erosion).

    Parameters
    ----------
    shape : Polygon or Disk
    radius : float
        Dilation radius (m); negative erodes by ``-radius``: the set of points whose closed
        disk of radius ``-radius`` lies in the shape.
    inscribed : bool
        True: the result lies inside the true set; False: it contains it.
    max_error : float
        Largest allowed Hausdorff distance (m) to the true set; ignored if ``quad_segs`` is
        given.
    quad_segs : int, optional
        Arc resolution: no polygon piece of an arc spans more than ``pi / (2 quad_segs)``.

    Returns
    -------
    Dilation
        ``error`` bounds the Hausdorff distance to the true set (up to floating point).

    Notes
    -----
    The construction does not use GEOS buffering (whose fillets may span up to 1.5 angle
    quanta, so radius-scaling tricks are not sound, see the regression tests). For a polygon
    ``O`` with outward edge normals ``n_i``, exactly:

    * ``O (+) B_s = O  u  rect_i(+s)  u  sector at each convex vertex`` between the normals
      of its two edges (a point outside ``O`` has its nearest point on an edge interior or
      at a convex vertex);
    * ``O (-) B_s = O  minus  (rect_i(-s)  u  sector at each reflex vertex)`` between the
      inward normals (an interior point has its nearest boundary point on an edge interior
      or at a reflex vertex);

    with ``rect_i(+-s)`` the rectangle between edge ``i`` and its copy shifted by ``+-s n_i``.
    The rectangles are exact; each sector is replaced by a fan whose arc is a chain of chords
    (inside the sector) or of tangent segments (containing it). A subset of the dilation
    uses chord fans, a superset tangent fans; for the erosion the roles swap because the
    sectors are removed. The union/difference is computed by GEOS overlay (exact up to
    floating-point rounding of the output coordinates).
    """
    r = float(radius)
    if not math.isfinite(r):
        raise InvalidParameterError(f"dilation radius must be finite, got {radius!r}")
    if quad_segs is not None:
        try:
            q_given = int(quad_segs)
        except (TypeError, ValueError):
            raise InvalidParameterError(f"quad_segs must be an integer, got {quad_segs!r}") from None
        if q_given < 1:
            raise InvalidParameterError(f"quad_segs must be >= 1, got {quad_segs!r}")
    if isinstance(shape, Disk):
        total = shape.radius + r
        if total <= 0.0:
            return Dilation(_ShapelyPolygon(), r, 0.0, inscribed)
        q = q_given if quad_segs is not None else _quad_segs_both(total, max_error)
        quantum = math.pi / (2.0 * q)
        rr = total if inscribed else total * (1.0 + 1e-12) / math.cos(0.5 * quantum)
        ang = np.arange(4 * q) * quantum
        poly = _ShapelyPolygon(rr * np.column_stack([np.cos(ang), np.sin(ang)]))
        err = arc_error(total, q) if inscribed else rr - total
        return Dilation(poly, r, err, inscribed)
    if isinstance(shape, MultiPiece):
        return _dilate_pieces(shape, r, inscribed, max_error, quad_segs)
    if not isinstance(shape, Polygon):  # pragma: no cover - defensive
        raise InvalidParameterError(f"unsupported shape type {type(shape).__name__}")
    base = shape.to_shapely()
    if r == 0.0:
        return Dilation(base, 0.0, 0.0, inscribed)
    s = abs(r)
    sign = 1.0 if r > 0.0 else -1.0
    q = q_given if quad_segs is not None else _quad_segs_both(s, max_error)
    quantum = math.pi / (2.0 * q)
    # a superset keeps a relative slack of 1e-12 so that it strictly contains the subset
    # built with the same parameters despite rounding of the overlay output
    slack = 0.0 if inscribed else 1e-12 * (s + float(shape.rho))
    rad = s + slack if r > 0.0 else s - slack
    if rad <= 0.0:  # superset of an erosion by less than the slack: the shape itself
        return Dilation(base, r, s, inscribed)
    v = shape.vertices
    w = np.roll(v, -1, axis=0)
    e = w - v
    nrm = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
    off_a = v + (sign * rad) * nrm  # v_i shifted along n_i
    off_b = w + (sign * rad) * nrm  # v_{i+1} shifted along n_i
    back_a = v - (sign * rad) * nrm
    back_b = w - (sign * rad) * nrm
    # rectangles on both sides of each edge: every point is within s of the edge, and the
    # polygon's boundary lies inside their union (no coincident edges for the overlay)
    rects = shapely.polygons(np.stack([back_a, back_b, off_b, off_a], axis=1))
    fans: list[np.ndarray] = []
    prev = np.roll(nrm, 1, axis=0)  # normal of the edge ending at vertex i
    turn = np.arctan2(prev[:, 0] * nrm[:, 1] - prev[:, 1] * nrm[:, 0],
                      np.einsum("ij,ij->i", prev, nrm))
    # chords inside the sector: subset of a dilation, superset of an erosion
    outside = (not inscribed) if r > 0.0 else inscribed
    # sectors are widened by eps on both sides so that they overlap the rectangles (every
    # point of a widened sector is still within s of the vertex): no coincident edges
    eps = min(0.5 * quantum, 0.1)
    for i in range(len(v)):
        t = float(turn[i])
        a_prev = math.atan2(sign * prev[i, 1], sign * prev[i, 0])
        if sign * t > 0.0:  # convex vertex of a dilation, reflex vertex of an erosion
            fans.append(_fan(v[i], rad, a_prev - sign * eps, t + 2.0 * sign * eps, quantum,
                             outside))
        elif abs(t) < eps:  # (nearly) straight vertex: cover the seam between rectangles
            fans.append(_fan(v[i], rad, a_prev + 0.5 * t - eps, 2.0 * eps, quantum, outside))
    pieces = list(rects) + list(_polygons(fans))
    ring = shapely.union_all(np.array(pieces, dtype=object))
    poly = shapely.union(base, ring) if r > 0.0 else shapely.difference(base, ring)
    if r > 0.0 and poly.geom_type != "Polygon":
        # a dilation of a polygon is connected: GEOS's overlay failed (seen on a ring with
        # a degenerate hole, a rounding leftover: the result was an invalid MultiPolygon of
        # the shape and the ring). One union of the shape with the pieces does not.
        poly = shapely.union_all(np.array([base, *pieces], dtype=object))
        if poly.geom_type != "Polygon":
            return _buffer_dilation(base, s, q, inscribed, shape.rho)
    poly = _drop_slivers(poly, 1e-9 * s * s, inscribed)
    err = arc_error(rad, q) if not outside else rad * (1.0 / math.cos(0.5 * quantum) - 1.0)
    err += slack
    return Dilation(poly, r, err, inscribed)


def _buffer_dilation(base: Any, s: float, q: int, inscribed: bool, rho: float) -> Dilation:
    """GEOS buffer in place of a failed overlay (seen on near-degenerate mesh sections).

    A GEOS buffer's arc vertices lie on the circle and its fillets span at most 1.5 angle
    quanta, so ``buffer(s)`` lies inside the true dilation and contains the dilation by
    ``s cos(0.75 quantum)``: it is an inscribed approximation with that error, and
    ``buffer(s / cos(0.75 quantum))`` (plus a relative slack) a circumscribed one.
    """
    half = 0.75 * math.pi / (2.0 * q)
    if inscribed:
        poly, err = base.buffer(s, quad_segs=q), s * (1.0 - math.cos(half))
    else:
        big = s / math.cos(half) * (1.0 + 1e-12) + 1e-12 * rho
        poly, err = base.buffer(big, quad_segs=q), big - s
    if poly.geom_type != "Polygon":
        raise InvalidShapeError(f"the polygon of this shape grown by {s:g} m is not one "
                                f"polygon ({poly.geom_type}) even by a GEOS buffer")
    return Dilation(poly, s, err, inscribed)


def _dilate_pieces(shape: MultiPiece, r: float, inscribed: bool, max_error: float,
                   quad_segs: int | None) -> Dilation:
    """Dilation (or erosion) of disjoint pieces: the union of the pieces' own.

    A point is within ``r`` of the union iff it is within ``r`` of a piece; a disk lies in
    the union of disjoint closed pieces iff it lies in one of them (it is connected). The
    flavour (inscribed / circumscribed) of each part carries over to the union, and so does
    the largest error bound. Every piece uses the same arc resolution.
    """
    if r == 0.0:
        return Dilation(shape.to_shapely(), 0.0, 0.0, inscribed)
    q = quad_segs if quad_segs is not None else _quad_segs_both(abs(r), max_error)
    parts = [dilate(p, r, inscribed=inscribed, quad_segs=q) for p in shape.pieces]
    geoms = np.array([d.polygon for d in parts if not d.polygon.is_empty], dtype=object)
    union = shapely.union_all(geoms) if len(geoms) else _ShapelyPolygon()
    if r > 0.0 and not union.is_valid:  # pragma: no cover - GEOS overlay failure
        union = shapely.make_valid(union)
    return Dilation(union, r, max(d.error for d in parts), inscribed)


@dataclass(frozen=True)
class BoundarySamples:
    """Points on the boundary of ``O+`` with outward unit normals, in boundary order.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        Points (m, object frame) at distance exactly ``robot_radius`` from the object
        (exactly on the boundary of ``O+`` up to floating point).
    normals : ndarray, shape (N, 2)
        Outward unit normals of ``O+`` at ``points``.
    s : ndarray, shape (N,)
        Arc-length parameter (m) along the boundary of ``O+`` (counter-clockwise).
    length : float
        Perimeter (m) of ``O+`` (of its polygonal approximation for non-convex shapes).
    robot_radius : float
        The dilation radius (m).
    exact : bool
        True if the parametrisation is exact (convex polygons, disks); False if samples
        were spaced along a polygonal approximation and projected onto the true boundary.
    """

    points: np.ndarray
    normals: np.ndarray
    s: np.ndarray
    length: float
    robot_radius: float
    exact: bool

    @property
    def angles(self) -> np.ndarray:
        """Normal angles (rad) in ``[0, 2 pi)``, shape (N,)."""
        return np.mod(np.arctan2(self.normals[:, 1], self.normals[:, 0]), 2 * np.pi)

    def __len__(self) -> int:
        return len(self.points)


def _convex_polygon_boundary(vertices: np.ndarray, r: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact points and normals of ``convex polygon (+) disk(r)`` at arc lengths ``s``.

    The boundary is, for each vertex i, the arc of radius r around v_i from the normal of
    edge i-1 to that of edge i, followed by edge i offset by r along its normal.
    """
    v = vertices
    e = np.roll(v, -1, axis=0) - v
    elen = np.hypot(e[:, 0], e[:, 1])
    en = np.column_stack([e[:, 1], -e[:, 0]]) / elen[:, None]  # outward for CCW
    ang = np.arctan2(en[:, 1], en[:, 0])
    prev = np.roll(ang, 1)
    # exterior angle at vertex i, in [0, pi]: a vertex that turns slightly the wrong way
    # (a near-flat reflex vertex within the convexity tolerance) has no arc. Wrapping
    # its turn into [0, 2 pi) gave it an arc of almost a full circle around the vertex,
    # whose samples lay inside the object.
    turn = np.maximum(np.mod(ang - prev + np.pi, 2 * np.pi) - np.pi, 0.0)
    arc_len = r * turn
    seg = np.empty(2 * len(v))
    seg[0::2] = arc_len
    seg[1::2] = elen
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = np.mod(s, total)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    local = s - cum[idx]
    pts = np.empty((len(s), 2))
    nrm = np.empty((len(s), 2))
    is_arc = idx % 2 == 0
    i = idx // 2
    # arcs
    ai = i[is_arc]
    if r > 0:
        phi = prev[ai] + local[is_arc] / r
    else:
        phi = prev[ai] + np.zeros(ai.shape)
    nrm[is_arc] = np.column_stack([np.cos(phi), np.sin(phi)])
    pts[is_arc] = v[ai] + r * nrm[is_arc]
    # edges
    ei = i[~is_arc]
    t = local[~is_arc] / elen[ei]
    nrm[~is_arc] = en[ei]
    pts[~is_arc] = v[ei] + t[:, None] * e[ei] + r * en[ei]
    return pts, nrm


def _turns_convex(vertices: np.ndarray) -> bool:
    """Tell whether no vertex turns the wrong way by more than 1e-9 rad (exact sampler).

    ``Polygon.is_convex`` tolerates a small cross product, which a reflex turn of 0.3 rad
    at a 5 nm edge of a mesh section passes; the exact formula then put samples 6 cm
    inside the object.
    """
    e = np.roll(vertices, -1, axis=0) - vertices
    a = np.arctan2(e[:, 1], e[:, 0])
    turn = np.mod(a - np.roll(a, 1) + np.pi, 2 * np.pi) - np.pi
    return bool(np.all(turn >= -1e-9))


def boundary_samples(shape: Shape, robot_radius: float, *, spacing: float | None = None,
                     count: int | None = None, min_count: int = 360) -> BoundarySamples:
    """Sample the boundary of ``O+ = shape (+) disk(robot_radius)`` by arc length.

    Parameters
    ----------
    shape : Polygon or Disk
    robot_radius : float
        Robot radius r >= 0 (m). With r = 0 samples lie on the polygon's edges; vertex
        normals are then undefined and vertices are skipped.
    spacing : float, optional
        Largest arc length (m) between samples (default 0.01 m).
    count : int, optional
        Exact number of samples; overrides ``spacing`` and ``min_count``.
    min_count : int
        Lower bound on the number of samples when ``spacing`` decides (default 360).

    Returns
    -------
    BoundarySamples
        ``count`` samples evenly spaced in arc length, starting at arc length 0 (the start of
        the arc at vertex 0, or angle 0 for a disk), in counter-clockwise order.
    """
    r = check_nonnegative("robot radius", robot_radius)
    if isinstance(shape, Disk):
        length = 2 * math.pi * (shape.radius + r)
    elif isinstance(shape, MultiPiece):
        grown = dilate(shape, r).polygon if r > 0 else shape.to_shapely()
        if grown.geom_type != "Polygon":
            raise InvalidShapeError(
                f"the grown pieces O+ fall into {len(shapely.get_parts(grown))} separate parts "
                "(robots fit between them): O+ has no one boundary to sample; sample an "
                "envelope of the pieces instead")
        length = float(grown.exterior.length)
    elif isinstance(shape, Polygon):
        exact = _turns_convex(shape.vertices)
        if exact:
            length = shape.perimeter + 2 * math.pi * r
        else:
            length = float(dilate(shape, r).polygon.exterior.length) if r > 0 else shape.perimeter
    else:  # pragma: no cover - defensive
        raise InvalidParameterError(f"unsupported shape type {type(shape).__name__}")
    if count is None:
        sp = 0.01 if spacing is None else float(spacing)
        if not (math.isfinite(sp) and sp > 0):
            raise InvalidParameterError(f"sample spacing must be > 0, got {spacing!r}")
        count = max(int(min_count), int(math.ceil(length / sp)))
    count = int(count)
    if count < 3:
        raise InvalidParameterError(f"need at least 3 boundary samples, got {count}")
    s = np.arange(count) * (length / count)
    if isinstance(shape, Disk):
        a = s / (shape.radius + r)
        nrm = np.column_stack([np.cos(a), np.sin(a)])
        return BoundarySamples(nrm * (shape.radius + r), nrm, s, length, r, True)
    if isinstance(shape, MultiPiece):
        if r == 0.0:
            raise InvalidParameterError("boundary samples of several pieces need a robot radius > 0")
        approx = shapely.get_coordinates(shapely.line_interpolate_point(grown.exterior, s))
        q = shape.nearest_boundary_point(approx)
        d = approx - q
        nrm = d / np.hypot(d[:, 0], d[:, 1])[:, None]
        return BoundarySamples(q + r * nrm, nrm, s, length, r, False)
    assert isinstance(shape, Polygon)
    if exact:
        if r == 0.0:
            # offset s by half a spacing so that no sample lands exactly on a vertex
            s = s + 0.5 * length / count
        pts, nrm = _convex_polygon_boundary(shape.vertices, r, s)
        return BoundarySamples(pts, nrm, s, length, r, True)
    # non-convex: space along the polygonal approximation, then project onto the true
    # boundary (distance exactly r from the polygon, along the nearest-point direction).
    ring = dilate(shape, r).polygon.exterior if r > 0 else shape.to_shapely().exterior
    if r == 0.0:
        s = s + 0.5 * length / count
    approx = shapely.get_coordinates(shapely.line_interpolate_point(ring, s))
    q = shape.nearest_boundary_point(approx)
    if r > 0:
        d = approx - q
        n = np.hypot(d[:, 0], d[:, 1])
        nrm = d / n[:, None]
        pts = q + r * nrm
    else:
        # outward normal of the edge each point lies on
        _, dist = shape._edge_projection(approx)
        ei = dist.argmin(axis=1)
        e = np.roll(shape.vertices, -1, axis=0) - shape.vertices
        en = np.column_stack([e[:, 1], -e[:, 0]])
        en /= np.hypot(en[:, 0], en[:, 1])[:, None]
        nrm = en[ei]
        pts = q
    return BoundarySamples(pts, nrm, s, length, r, False)
