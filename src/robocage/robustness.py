"""Translational breaking robustness e_t and the scatter of a formation.

Definitions (see docs/design.md):

* Difference body ``D = O+ (+) (-O+) = K (+) disk(2 r)`` with ``K = O (+) (-O)``. Two
  C-obstacles at the same orientation intersect iff ``c_i - c_j`` is in ``D``.
* ``depth(v)`` = distance from ``v`` to the boundary of ``D``, positive inside and
  negative (minus the distance to ``D``) outside.
* ``e_t(R)`` = min over cyclically adjacent contacts (boundary order) of
  ``depth(c_{i+1} - c_i)`` (the paper's purple segment, Fig. 5).
* Scatter of ``R`` = ``mean(d) * var(d)`` over the k adjacent distances
  ``d_i = |c_{i+1} - c_i|``, with the **population** variance (divide by k). This is the
  paper's ``E() S()`` of formula (5).

How depth is computed, and what is exact:

* Disk of radius R: ``depth(v) = 2 (R + r) - |v|`` (exact).
* Convex polygon: ``K`` is the convex hull of the vertex differences (exact) and
  ``depth(v) = 2 r - sd(v, K)`` with the exact signed distance to ``K`` (exact, because
  for a convex ``K`` the distance to the complement of ``K (+) disk(2r)`` is ``2r`` plus
  the distance to the complement of ``K``).
* Non-convex polygon: ``K`` is the union of ``C_a (+) (-C_b)`` over all pairs of convex
  pieces of O (`convex_pieces`: a constrained Delaunay triangulation merged by
  Hertel-Mehlhorn; exact polygon up to floating point). The
  depth is a **sound lower bound**: the larger of ``2 r - sd(v, K)`` (a lower bound for any
  K) and the depth in an inscribed polygonal buffer of K by 2r (a subset of D). The true
  depth exceeds the value by at most `DifferenceBody.error`.

Examples
--------
>>> import numpy as np
>>> from robocage.shapes import Disk
>>> body = difference_body(Disk(1.0), 0.15)
>>> float(body.depth(np.array([[0.3, 0.4]]))[0])
1.8
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPoint

from ._kernels.distance import boundary_distance
from .config import GEOMETRY_TOL, PLANNER_TOL
from .errors import InvalidInputError, InvalidShapeError
from .minkowski import quad_segs_for
from .shapes import Disk, MultiPiece, Polygon, Shape, check_nonnegative

__all__ = [
    "DifferenceBody",
    "difference_body",
    "convex_signed_distance",
    "convex_pieces",
    "pair_tables",
    "translational_robustness",
    "adjacent_distances",
    "scatter",
]


def convex_signed_distance(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Exact signed distance (m) from points ``(M, 2)`` to a convex CCW polygon ``(V, 2)``.

    Negative inside (minus the distance to the boundary: the largest edge-line offset),
    positive outside (the distance to the nearest edge segment).
    """
    v = np.asarray(vertices, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    e = np.roll(v, -1, axis=0) - v
    elen = np.hypot(e[:, 0], e[:, 1])
    nrm = np.column_stack([e[:, 1], -e[:, 0]]) / elen[:, None]
    off = np.einsum("ij,ij->i", nrm, v)
    line = p @ nrm.T - off[None, :]  # (M, V): signed distance to each edge line
    inside_val = line.max(axis=1)
    out = inside_val.copy()
    outside = inside_val > 0.0
    if np.any(outside):
        q = p[outside]
        rel = q[:, None, :] - v[None, :, :]
        t = np.clip(np.einsum("mvk,vk->mv", rel, e) / (elen**2)[None, :], 0.0, 1.0)
        dvec = rel - t[..., None] * e[None, :, :]
        out[outside] = np.hypot(dvec[..., 0], dvec[..., 1]).min(axis=1)
    return out


@dataclass(frozen=True, eq=False)
class DifferenceBody:
    """The difference body ``D = K (+) disk(2 r)`` and its depth function.

    Attributes
    ----------
    robot_radius : float
        r (m).
    kernel : shapely.Polygon or None
        ``K = O (+) (-O)`` (None for a disk, where K is the disk of radius 2R).
    kernel_radius : float
        2R for a disk, else 0.
    convex : bool
        True when K is convex (the depth is then exact).
    error : float
        Bound (m) on ``true depth - computed depth`` (0 when exact; computed <= true).
    approximation : str
        How the depth is computed (one line, for output).
    """

    robot_radius: float
    kernel: Any
    kernel_radius: float
    convex: bool
    error: float
    approximation: str
    _kernel_vertices: Any = None
    _buffer_in: Any = None

    @property
    def exact(self) -> bool:
        """True when `depth` is exact (up to floating point)."""
        return self.error == 0.0

    def depth(self, vectors: Any) -> np.ndarray:
        """Depth (m) of difference vectors ``(M, 2)`` in D; shape ``(M,)``.

        Positive inside D (distance to its boundary), negative outside. For a non-convex
        shape this is a lower bound within `error` of the true depth.
        """
        v = np.asarray(vectors, dtype=float).reshape(-1, 2)
        two_r = 2.0 * self.robot_radius
        if self.kernel is None:
            return (self.kernel_radius + two_r) - np.hypot(v[:, 0], v[:, 1])
        if self.convex:
            return two_r - convex_signed_distance(self._kernel_vertices, v)
        v = np.ascontiguousarray(v)
        inside = shapely.contains_xy(self.kernel, v[:, 0], v[:, 1])
        dist = boundary_distance(v, *_segments(self.kernel))
        lb1 = two_r - np.where(inside, -dist, dist)
        if self._buffer_in is None:
            return lb1
        b = self._buffer_in
        ins = shapely.contains_xy(b, v[:, 0], v[:, 1])
        db = boundary_distance(v, *_segments(b))
        lb2 = np.where(ins, db, -db)
        return np.maximum(lb1, lb2)

    def to_shapely(self, quad_segs: int = 32):
        """Return a polygon of D (inscribed arcs) for plotting, object frame."""
        two_r = 2.0 * self.robot_radius
        if self.kernel is None:
            return shapely.Point(0.0, 0.0).buffer(self.kernel_radius + two_r, quad_segs=quad_segs)
        if two_r == 0.0:
            return self.kernel
        return self.kernel.buffer(two_r, quad_segs=quad_segs)

    def to_json(self) -> dict:
        """Plain-JSON form (kernel vertices in m)."""
        return {"robot_radius": self.robot_radius, "convex": self.convex,
                "error": self.error, "approximation": self.approximation,
                "kernel": None if self.kernel is None else
                np.asarray(self.kernel.exterior.coords).tolist()
                if self.kernel.geom_type == "Polygon" else None,
                "kernel_radius": self.kernel_radius}


def _segments(poly: Any) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points ``(S, 2)`` of every boundary segment of a shapely polygon."""
    starts, ends = [], []
    for part in shapely.get_parts(poly):  # a MultiPolygon (several pieces) part by part
        for ring in (part.exterior, *part.interiors):
            c = np.asarray(ring.coords, dtype=float)
            starts.append(c[:-1])
            ends.append(c[1:])
    return (np.ascontiguousarray(np.concatenate(starts)),
            np.ascontiguousarray(np.concatenate(ends)))


def _triangles(shape: Polygon) -> list[np.ndarray]:
    """Constrained Delaunay triangles ``(3, 2)`` of the polygon (its own vertices only)."""
    tris = shapely.constrained_delaunay_triangles(shape.to_shapely())
    tri = [np.asarray(t.exterior.coords)[:3] for t in shapely.get_parts(tris)]
    if not tri:
        raise InvalidShapeError("cannot triangulate the polygon for its difference body")
    return tri


def _cross(o, a, b) -> float:
    """Turn o -> a -> b (z of the cross product; > 0 counter-clockwise); points (2,)."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def convex_pieces(shape: Polygon) -> list[np.ndarray]:
    """Split a polygon into convex pieces (Hertel-Mehlhorn on its constrained triangulation).

    Triangles are merged across a shared diagonal while the merged piece stays convex
    at both ends of the diagonal (turns ``>= 0`` in floating point, so every piece is
    convex as computed: its convex hull is the piece itself). At most four times the
    fewest convex pieces; the pieces tile the polygon. Returns CCW vertex arrays (m, 2).
    """
    pieces: list[list[tuple[float, float]] | None] = []
    for t in _triangles(shape):
        pts = [tuple(map(float, q)) for q in t]
        if _cross(pts[0], pts[1], pts[2]) < 0:
            pts.reverse()
        pieces.append(pts)  # type: ignore[arg-type]
    owner: dict = {}
    for i, pc in enumerate(pieces):
        assert pc is not None
        for a, b in zip(pc, pc[1:] + pc[:1], strict=True):
            owner[(a, b)] = i
    changed = True
    while changed:
        changed = False
        for (a, b), i in list(owner.items()):
            j = owner.get((b, a))
            if j is None or j == i or pieces[i] is None or pieces[j] is None:
                continue
            p, q = pieces[i], pieces[j]
            assert p is not None and q is not None
            ia, iq = p.index(a), q.index(b)
            # merged cycle: p from b round to a, then q from a round to b (exclusive ends)
            pp = p[ia + 1:] + p[:ia + 1]  # starts after a ... ends at a; b first
            qq = q[iq + 1:] + q[:iq + 1]  # starts after b ... ends at b; a first
            merged = pp + qq[1:-1]
            m = len(merged)
            ok = True
            for v in (a, b):
                k = merged.index(v)
                if _cross(merged[k - 1], merged[k], merged[(k + 1) % m]) < 0.0:
                    ok = False
                    break
            if not ok:
                continue
            pieces[i], pieces[j] = merged, None
            for key in [key for key, o in owner.items() if o == j]:
                owner[key] = i
            del owner[(a, b)], owner[(b, a)]
            changed = True
    return [np.array(pc) for pc in pieces if pc is not None]


def _nonconvex_kernel(shape: Polygon | MultiPiece):
    if isinstance(shape, MultiPiece):
        pcs = [q for p in shape.pieces for q in convex_pieces(p)]
    else:
        pcs = convex_pieces(shape)
    hulls = []
    for ta in pcs:
        for tb in pcs:
            d = (ta[:, None, :] - tb[None, :, :]).reshape(-1, 2)
            hulls.append(MultiPoint(d).convex_hull)
    k = shapely.union_all(hulls)
    if isinstance(shape, MultiPiece):
        # K u ... of several pieces may fall apart (far pieces): keep every part
        k = shapely.make_valid(k) if not k.is_valid else k
        parts = [shapely.Polygon(g.exterior.coords, [h.coords for h in g.interiors
                                                    if shapely.Polygon(h).area > PLANNER_TOL.sliver_area])
                 for g in shapely.get_parts(k) if g.geom_type == "Polygon"]
        return parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)
    if k.geom_type != "Polygon":
        k = shapely.make_valid(k)
        parts = [g for g in shapely.get_parts(k) if g.geom_type == "Polygon"]
        k = max(parts, key=lambda g: g.area)
    # K is connected and contains the origin; drop sliver holes from rounding
    k = shapely.Polygon(k.exterior.coords, [h.coords for h in k.interiors
                                            if shapely.Polygon(h).area > PLANNER_TOL.sliver_area])
    return k


def difference_body(shape: Shape, robot_radius: float, *,
                    max_error: float = GEOMETRY_TOL.arc_error) -> DifferenceBody:
    """Build the difference body of ``O+ = shape (+) disk(robot_radius)``.

    Parameters
    ----------
    shape : Polygon or Disk
    robot_radius : float
        r >= 0 (m).
    max_error : float
        Non-convex shapes only: arc error (m) of the inscribed buffer used in the depth.
    """
    r = check_nonnegative("robot radius", robot_radius)
    if isinstance(shape, Disk):
        return DifferenceBody(r, None, 2.0 * shape.radius, True, 0.0,
                              "exact: disk, depth = 2(R + r) - |v|")
    if not isinstance(shape, (Polygon, MultiPiece)):
        raise InvalidShapeError(f"unsupported shape type {type(shape).__name__}")
    if isinstance(shape, Polygon) and shape.is_convex:
        v = shape.vertices
        d = (v[:, None, :] - v[None, :, :]).reshape(-1, 2)
        hull = MultiPoint(d).convex_hull
        hull = shapely.orient_polygons(hull) if hasattr(shapely, "orient_polygons") else hull
        hv = np.asarray(hull.exterior.coords)[:-1]
        if not shapely.Polygon(hv).exterior.is_ccw:
            hv = hv[::-1]
        return DifferenceBody(r, hull, 0.0, True, 0.0,
                              "exact: convex K = hull of vertex differences, "
                              "depth = 2r - signed distance to K",
                              _kernel_vertices=np.ascontiguousarray(hv))
    k = _nonconvex_kernel(shape)
    buf = None
    err = 2.0 * r
    if r > 0.0:
        # GEOS rounds the segment count of each buffer arc, so one chord can span up to 1.5
        # angle quanta pi/(2q): its sagitta is at most 2r (1 - cos(3 pi / (8 q))), about
        # 2.25x arc_error(2r, q); choose q for that bound and report it.
        q = quad_segs_for(2.0 * r, max_error / 2.25)
        buf = k.buffer(2.0 * r, quad_segs=q)
        err = 2.0 * r * (1.0 - math.cos(3.0 * math.pi / (8.0 * q)))
        shapely.prepare(buf)
    shapely.prepare(k)
    return DifferenceBody(r, k, 0.0, False, float(err) if r > 0 else 0.0,
                          "lower bound: non-convex K = union of sums of convex-piece pairs, depth = "
                          "max(2r - sd(v, K), depth in inscribed buffer of K by 2r)",
                          _buffer_in=buf)


def _points(name: str, points: Any) -> np.ndarray:
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be an (k, 2) array of numbers") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInputError(f"{name} must have shape (k, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInputError(f"{name} contain NaN or infinite values")
    return p


def pair_tables(points: Any, body: DifferenceBody) -> tuple[np.ndarray, np.ndarray]:
    """Depth and distance tables over all pairs of boundary samples.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Contact candidates (object frame).
    body : DifferenceBody

    Returns
    -------
    depth : ndarray, shape (N, N)
        ``depth[a, b] = body.depth(c_b - c_a)`` for ``a < b``, mirrored (D is symmetric, so
        the table is exactly symmetric); the diagonal is the depth of the zero vector.
    dist : ndarray, shape (N, N)
        Euclidean distances ``|c_b - c_a|`` (m), exactly symmetric.
    """
    p = _points("points", points)
    n = len(p)
    ia, ib = np.triu_indices(n, 1)
    diff = p[ib] - p[ia]
    dep = np.empty((n, n))
    vals = body.depth(diff)
    dep[ia, ib] = vals
    dep[ib, ia] = vals
    dep[np.arange(n), np.arange(n)] = body.depth(np.zeros((1, 2)))[0]
    dist = np.zeros((n, n))
    dd = np.hypot(diff[:, 0], diff[:, 1])
    dist[ia, ib] = dd
    dist[ib, ia] = dd
    return dep, dist


def translational_robustness(shape: Shape, robot_radius: float, contacts: Any,
                             body: DifferenceBody | None = None) -> float:
    """``e_t`` (m) of contacts ``(k, 2)`` on the boundary of ``O+``, in boundary order.

    ``min_i depth(c_{i+1} - c_i)`` over cyclically adjacent contacts; negative when two
    adjacent C-obstacles do not meet.
    """
    c = _points("contacts", contacts)
    if len(c) < 2:
        raise InvalidInputError(f"need at least 2 contacts, got {len(c)}")
    b = body if body is not None else difference_body(shape, robot_radius)
    return float(b.depth(np.roll(c, -1, axis=0) - c).min())


def adjacent_distances(points: Any) -> np.ndarray:
    """Distances (m) ``|c_{i+1} - c_i|`` between cyclically adjacent points ``(k, 2)``."""
    c = _points("points", points)
    d = np.roll(c, -1, axis=0) - c
    return np.hypot(d[:, 0], d[:, 1])


def scatter(points: Any) -> float:
    """Scatter (m^2) = mean(d) * population variance(d) of the adjacent distances d."""
    d = adjacent_distances(points)
    k = len(d)
    tot = 0.0
    for x in d:
        tot += float(x)
    mean = tot / k
    v = 0.0
    for x in d:
        y = float(x) - mean
        v += y * y
    return mean * (v / k)
