"""Certified approximations of the object: inner ones prove ``caged``, outer ones ``escapes``.

If ``I`` is a subset of the object ``O``, every free pose of ``O`` is a free pose of ``I``,
so an escape path of ``O`` is one of ``I``: a cage of ``I`` is a cage of ``O``. If ``U``
contains ``O``, a collision-free path of ``U`` is one of ``O``: an escape of ``U`` is an
escape of ``O``, and the exact clearance of ``U`` is a lower bound of that of ``O``, so the
re-check of the path on ``U`` is sound for ``O``.

Containment is never assumed from the construction: every approximation is accepted only
after the robust GEOS predicate ``covers`` confirmed it (``O covers I``, ``U covers O``).
Approximations are built in the user's object frame. Lengths are metres.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon as _SPolygon

from ..errors import InvalidShapeError
from ..shapes import Disk, MultiPiece, Polygon, Shape
from ._cycle import ConvexPiece

__all__: list[str] = []


@dataclass(frozen=True)
class Approximation:
    """A shape used in place of the object, with its reference point and error.

    ``shape`` is in the user's object frame; ``error`` (m) bounds the directed Hausdorff
    distance from the object to the approximation (how far the object sticks out of an
    inner one, or the approximation out of the object for an outer one).
    """

    shape: Shape
    kind: str  # "exact", "inner", "outer" or "envelope" (of several pieces)
    error: float

    def describe(self) -> str:
        """Short text for the result's ``approximation`` field."""
        if self.kind == "exact":
            return "the object itself"
        if self.kind == "envelope":
            n = len(self.shape.vertices) if isinstance(self.shape, Polygon) else 0
            how = ("their convex hull" if not math.isfinite(self.error) else
                   f"closing radius {self.error:.3g} m")
            return (f"an envelope of the pieces ({n} vertices; {how}: the gaps between them "
                    "bridged)")
        n = len(self.shape.vertices) if isinstance(self.shape, Polygon) else 0
        return (f"{self.kind} approximation ({n} vertices, Hausdorff error <= "
                f"{self.error:.2g} m, containment checked by GEOS covers)")


def _strictly_convex_ccw(v: np.ndarray) -> bool:
    a = np.roll(v, -1, axis=0) - v
    b = np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0)
    return bool(np.all(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] >= 0.0))


def _subsample(v: np.ndarray, max_vertices: int) -> np.ndarray:
    """Every m-th vertex of a convex CCW polygon: its hull lies inside the polygon."""
    if len(v) <= max_vertices:
        return v
    step = int(math.ceil(len(v) / max_vertices))
    return v[::step]


def _polygon_of(geom: object) -> _SPolygon | None:
    parts = [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and g.area > 0]
    return max(parts, key=lambda g: g.area) if parts else None


def _edge_offsets(points: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, float]:
    """Largest signed distance (N,) of each point to the edge lines of a convex CCW ring
    (m, 2) (positive outside; minus the depth inside), and the ring's largest exterior
    angle (rad). Chunked so that the temporaries stay small."""
    e = np.roll(ring, -1, axis=0) - ring
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
    c = np.einsum("ij,ij->i", ring, n)
    out = np.empty(len(points))
    for s0 in range(0, len(points), 2048):
        p = points[s0:s0 + 2048]
        # elementwise (no BLAS call: threaded BLAS is slow on a loaded machine for this)
        off = p[:, 0:1] * n[None, :, 0] + p[:, 1:2] * n[None, :, 1] - c[None, :]
        out[s0:s0 + 2048] = off.max(axis=1)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", n, np.roll(n, -1, axis=0)), -1.0, 1.0))
    return out, float(turn.max())


def _depth_inside(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Distance (N,) from points to the boundary of a convex CCW ring; <= 0 outside."""
    off, _ = _edge_offsets(points, ring)
    return -off


def _directed_hausdorff(points: np.ndarray, target: _SPolygon) -> float:
    """Upper bound (m) of ``max_p dist(p, target)`` for a convex ``target``.

    Outside a convex polygon the distance is at most ``s / cos(phi / 2)`` with ``s`` the
    largest signed distance to an edge line and ``phi`` the largest exterior angle: in the
    normal cone of a vertex, ``s >= |p - v| cos(phi / 2)``; in an edge's slab it is exact.
    """
    ring = np.asarray(target.exterior.coords)[:-1]
    if not target.exterior.is_ccw:
        ring = ring[::-1]
    off, phi = _edge_offsets(np.asarray(points, dtype=float), ring)
    s = float(np.maximum(off, 0.0).max()) if len(off) else 0.0
    return s / math.cos(0.5 * phi) if phi < math.pi - 1e-6 else math.inf


def _hausdorff(a: _SPolygon, b: _SPolygon) -> float:
    """Hausdorff distance (m) of the two boundaries, on boundaries densified to quarters of
    their segments (GEOS discrete Hausdorff; informative, soundness rests on ``covers``)."""
    return float(shapely.hausdorff_distance(a.exterior, b.exterior, densify=0.25))


_PIECES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def convex_inner(shape: Shape, max_vertices: int) -> tuple[ConvexPiece, np.ndarray, float] | None:
    """`convex_piece`, cached per (immutable) shape object."""
    per = _PIECES.setdefault(shape, {})
    if max_vertices not in per:
        per[max_vertices] = convex_piece(shape, max_vertices)
    return per[max_vertices]


def convex_piece(shape: Shape, max_vertices: int) -> tuple[ConvexPiece, np.ndarray, float] | None:
    """A convex piece ``K`` inside ``shape``: ``(piece around its centroid, centroid, error)``.

    ``piece`` is centred at ``K``'s centroid (an interior point of ``K``); ``centroid`` is
    in the user's object frame; ``error`` is the directed Hausdorff distance (m) from the
    shape to ``K`` (0 when ``K`` is the shape). None if no usable piece was found.
    """
    if isinstance(shape, Disk):
        return ConvexPiece(None, float(shape.radius)), np.array(shape.centroid, float), 0.0
    if isinstance(shape, MultiPiece):
        # a convex piece inside the largest piece lies inside the object: caging it cages
        # the object (a larger object has fewer free placements)
        big = max(shape.pieces, key=lambda p: p.area)
        got = convex_piece(big, max_vertices)
        if got is None:
            return None
        piece, c, _ = got
        kp = _SPolygon(piece.vertices + c)
        err = max(_directed_hausdorff(p.vertices, kp) for p in shape.pieces)
        return piece, c, err
    if not isinstance(shape, Polygon):  # pragma: no cover - only these shape types
        return None
    v = np.asarray(shape.vertices, dtype=float)
    if _strictly_convex_ccw(v) and len(v) <= max_vertices:
        kv, err = v, 0.0
    else:
        poly = shape.to_shapely()
        if _strictly_convex_ccw(v):
            cand: _SPolygon | None = _SPolygon(_subsample(v, max_vertices))
        else:
            # a convex polygon inside the hull (a subset of its vertices), and the depth of
            # the object's deepest vertex inside it: the erosion by that depth should lie in
            # the object (GEOS ``covers`` decides; the depth grows until it does)
            hv = np.asarray(poly.convex_hull.exterior.coords)[:-1]
            hull = _SPolygon(_subsample(hv, max_vertices))
            ring = np.asarray(hull.exterior.coords)[:-1]
            if not hull.exterior.is_ccw:
                ring = ring[::-1]
            e = max(0.0, float(_depth_inside(v, ring).max()))
            e = max(e, 1e-9 * float(shape.rho))
            cand = None
            for _ in range(4):
                eroded = _polygon_of(hull.buffer(-e, join_style="mitre"))
                if eroded is None:
                    return None
                ev = np.asarray(eroded.convex_hull.exterior.coords)[:-1]
                trial = _SPolygon(_subsample(ev, max_vertices))
                if trial.is_valid and poly.covers(trial):
                    cand = trial
                    break
                e *= 1.5
        if cand is None or not cand.is_valid or cand.area <= 0 or not poly.covers(cand):
            return None
        ring = cand.exterior
        kv = np.asarray(ring.coords)[:-1]
        if not ring.is_ccw:
            kv = kv[::-1].copy()
        err = _directed_hausdorff(v, cand)
    try:
        kp = Polygon(kv)
    except InvalidShapeError:  # pragma: no cover - a GEOS-valid polygon of positive area
        return None
    c = np.array(kp.centroid, dtype=float)
    piece = ConvexPiece(np.asarray(kp.vertices, dtype=float) - c)
    return piece, c, err


def inner_polygon(shape: Polygon, error: float, max_vertices: int) -> Approximation | None:
    """A simplified polygon inside ``shape`` within about ``error`` (m), or None."""
    poly = shape.to_shapely()
    e = float(error)
    for _ in range(4):
        raw = poly.buffer(-e, join_style="mitre")
        core = _polygon_of(raw)
        if core is None:
            return None
        single = len(shapely.get_parts(raw)) == 1 and not list(core.interiors)
        simp = _polygon_of(shapely.simplify(_SPolygon(core.exterior), 0.5 * e,
                                            preserve_topology=True))
        if (simp is not None and simp.is_valid and poly.covers(simp)
                and len(simp.exterior.coords) - 1 <= 4 * max_vertices):
            try:
                out = Polygon(np.asarray(simp.exterior.coords)[:-1], name=shape.name)
            except InvalidShapeError:  # pragma: no cover - valid polygon of positive area
                return None
            # every object point is within e of the erosion, whose boundary moved <= e / 2
            err = 1.5 * e if single else _hausdorff(poly, simp)
            return Approximation(out, "inner", err)
        e *= 2.0
    return None


def outer_polygon(shape: Polygon, error: float, max_vertices: int) -> Approximation | None:
    """A simplified polygon containing ``shape`` within about ``error`` (m), or None."""
    poly = shape.to_shapely()
    e = float(error)
    for _ in range(4):
        raw = poly.buffer(e, join_style="mitre", mitre_limit=2.0)
        grown = _polygon_of(raw)
        if grown is None:  # pragma: no cover - a dilation is never empty
            return None
        single = not list(grown.interiors)
        simp = _polygon_of(shapely.simplify(_SPolygon(grown.exterior), 0.5 * e,
                                            preserve_topology=True))
        if (simp is not None and simp.is_valid and simp.covers(poly)
                and len(simp.exterior.coords) - 1 <= 4 * max_vertices):
            try:
                out = Polygon(np.asarray(simp.exterior.coords)[:-1], name=shape.name)
            except InvalidShapeError:  # pragma: no cover
                return None
            # a mitred dilation reaches at most 2e out (mitre limit 2), simplification e / 2
            err = 2.5 * e if single else _hausdorff(simp, poly)
            return Approximation(out, "outer", err)
        e *= 2.0
    return None
