"""Minkowski sums with the robot disk, and boundary sampling of ``O+ = O (+) disk(r)``.

Polygonal approximations of circular arcs come in two flavours, and every function says
which one it returns, because soundness depends on it:

* **inscribed** (vertices on the true arc): the polygon is *inside* the true set. Its error
  (largest gap, the chord sagitta) is ``r * (1 - cos(pi / (4 * quad_segs)))``.
* **circumscribed** (edges tangent to, or outside, the true arc): the polygon *contains* the
  true set, with the same error bound after scaling the radius by ``1 / cos(pi / (4 q))``.

A set used as an obstacle in a proof of caging must be inscribed (the true obstacle is
larger, so proved-free space is really free... of that obstacle, i.e. the free space is
over-approximated); a set used to certify free space must be circumscribed.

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

from .config import TOL
from .errors import InvalidParameterError
from .shapes import Disk, Polygon, Shape, check_nonnegative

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


def quad_segs_for(radius: float, max_error: float = TOL.arc_error) -> int:
    """Smallest segments-per-quarter-circle such that :func:`arc_error` <= ``max_error``."""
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


def dilate(shape: Shape, radius: float, *, inscribed: bool = True,
           max_error: float = TOL.arc_error, quad_segs: int | None = None) -> Dilation:
    """Polygonal ``shape (+) disk(radius)`` (``radius`` may be negative: erosion).

    Parameters
    ----------
    shape : Polygon or Disk
    radius : float
        Dilation radius (m); negative erodes by ``-radius``.
    inscribed : bool
        True: the result lies inside the true set; False: it contains it.
    max_error : float
        Largest allowed arc error (m); ignored if ``quad_segs`` is given.

    Notes
    -----
    GEOS places buffer-arc vertices on the true circle, so with a round join the polygon is
    inscribed in every arc it approximates. For dilation, the true set is the union of the
    disks around the shape, so inscribed arcs give a subset; scaling the radius by
    ``1 / cos(pi / (4 q))`` moves every chord outside its circle and gives a superset. For
    erosion the arcs appear around reflex vertices as *excluded* disks, so the roles swap.
    The returned ``error`` bounds the Hausdorff distance to the true set.
    """
    r = float(radius)
    if not math.isfinite(r):
        raise InvalidParameterError(f"dilation radius must be finite, got {radius!r}")
    base_r = shape.radius if isinstance(shape, Disk) else 0.0
    total = base_r + r
    if isinstance(shape, Disk) and total <= 0.0:
        return Dilation(_ShapelyPolygon(), r, 0.0, inscribed)
    mag = abs(total) if isinstance(shape, Disk) else abs(r)
    q = quad_segs if quad_segs is not None else quad_segs_for(mag, max_error / 2.0)
    grow = 1.0 / math.cos(math.pi / (4.0 * q))
    if isinstance(shape, Disk):
        rr = total if inscribed else total * grow
        poly = shapely.Point(0.0, 0.0).buffer(rr, quad_segs=q)
        err = abs(rr - total) + arc_error(rr, q)
        return Dilation(poly, r, err, inscribed)
    assert isinstance(shape, Polygon)
    base = shape.to_shapely()
    if r == 0.0:
        return Dilation(base, 0.0, 0.0, inscribed)
    if r > 0.0:
        rr = r if inscribed else r * grow
    else:
        # erosion: excluded disks around reflex vertices are polygonised by chords inside
        # the disk; enlarging the erosion radius pushes the chords outside (subset).
        rr = r * grow if inscribed else r
    poly = base.buffer(rr, quad_segs=q, join_style="round")
    if poly.geom_type != "Polygon":
        # an erosion may split the shape; keep the union as a MultiPolygon is not a Polygon
        poly = shapely.make_valid(poly)
    err = abs(rr - r) + arc_error(abs(rr), q)
    return Dilation(poly, r, err, inscribed)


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
    turn = np.mod(ang - prev, 2 * np.pi)  # exterior angle at vertex i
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
    elif isinstance(shape, Polygon):
        if shape.is_convex:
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
    assert isinstance(shape, Polygon)
    if shape.is_convex:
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
