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
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon as _SPolygon

from ..errors import InvalidShapeError
from ..shapes import Disk, Polygon, Shape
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
    kind: str  # "exact", "inner" or "outer"
    error: float

    def describe(self) -> str:
        """Short text for the result's ``approximation`` field."""
        if self.kind == "exact":
            return "the object itself"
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


def _directed_hausdorff(points: np.ndarray, target: _SPolygon) -> float:
    """``max_p dist(p, target)`` over polygon vertices ``points`` (exact for polygons)."""
    d = shapely.distance(shapely.points(points), target)
    return float(np.max(d)) if len(d) else 0.0


def convex_inner(shape: Shape, max_vertices: int) -> tuple[ConvexPiece, np.ndarray, float] | None:
    """A convex piece ``K`` inside ``shape``: ``(piece around its centroid, centroid, error)``.

    ``piece`` is centred at ``K``'s centroid (an interior point of ``K``); ``centroid`` is
    in the user's object frame; ``error`` is the directed Hausdorff distance (m) from the
    shape to ``K`` (0 when ``K`` is the shape). None if no usable piece was found.
    """
    if isinstance(shape, Disk):
        return ConvexPiece(None, float(shape.radius)), np.array(shape.centroid, float), 0.0
    if not isinstance(shape, Polygon):  # pragma: no cover - only two shape types
        return None
    v = np.asarray(shape.vertices, dtype=float)
    if _strictly_convex_ccw(v) and len(v) <= max_vertices:
        kv, err = v, 0.0
    else:
        poly = shape.to_shapely()
        if _strictly_convex_ccw(v):
            cand: _SPolygon | None = _SPolygon(_subsample(v, max_vertices))
        else:
            hull = poly.convex_hull
            e = float(np.max(shapely.distance(shapely.points(v), hull.exterior)))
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
        core = _polygon_of(poly.buffer(-e, join_style="mitre"))
        if core is None:
            return None
        simp = _polygon_of(shapely.simplify(_SPolygon(core.exterior), 0.5 * e,
                                            preserve_topology=True))
        if (simp is not None and simp.is_valid and poly.covers(simp)
                and len(simp.exterior.coords) - 1 <= 4 * max_vertices):
            try:
                out = Polygon(np.asarray(simp.exterior.coords)[:-1], name=shape.name)
            except InvalidShapeError:  # pragma: no cover - valid polygon of positive area
                return None
            return Approximation(out, "inner", _directed_hausdorff(shape.vertices, simp))
        e *= 2.0
    return None


def outer_polygon(shape: Polygon, error: float, max_vertices: int) -> Approximation | None:
    """A simplified polygon containing ``shape`` within about ``error`` (m), or None."""
    poly = shape.to_shapely()
    e = float(error)
    for _ in range(4):
        grown = _polygon_of(poly.buffer(e, join_style="mitre", mitre_limit=2.0))
        if grown is None:  # pragma: no cover - a dilation is never empty
            return None
        simp = _polygon_of(shapely.simplify(_SPolygon(grown.exterior), 0.5 * e,
                                            preserve_topology=True))
        if (simp is not None and simp.is_valid and simp.covers(poly)
                and len(simp.exterior.coords) - 1 <= 4 * max_vertices):
            try:
                out = Polygon(np.asarray(simp.exterior.coords)[:-1], name=shape.name)
            except InvalidShapeError:  # pragma: no cover
                return None
            err = _directed_hausdorff(np.asarray(simp.exterior.coords)[:-1], poly)
            return Approximation(out, "outer", err)
        e *= 2.0
    return None
