"""A planar object of several pieces that move as one rigid body: `MultiPiece`.

The band section of a table is its legs; of a chair, its legs; of a block with feet, the
feet. Above the band the pieces are joined (the table top), so they move rigidly together,
and a robot, shorter than the join, may stand between them. Each robot's C-obstacle is the
union over the pieces.

The pieces are disjoint simple polygons (no piece inside another: holes are filled, and a
piece in a hole goes with it). The object frame is the frame the pieces were given in.

Examples
--------
>>> from robocage.shapes import MultiPiece
>>> legs = MultiPiece([[[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]],
...                    [[1, 0], [1.1, 0], [1.1, 0.1], [1, 0.1]]], name="two legs")
>>> len(legs.pieces), round(legs.area, 9), legs.centroid.round(6).tolist()
(2, 0.02, [0.55, 0.05])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from .._json import SCHEMA_VERSION
from ..config import GEOMETRY_TOL
from ..errors import InvalidShapeError, LimitExceededError
from ._common import check_positive, transform_points
from .core import Polygon, Shape

__all__ = ["MultiPiece", "MAX_PIECES"]

#: Most pieces a multi-piece shape may have.
MAX_PIECES = 64


@dataclass(frozen=True, eq=False)
class MultiPiece(Shape):
    """Several disjoint polygons moving as one rigid object.

    Parameters
    ----------
    pieces : sequence of (array_like (N, 2) or Polygon or shapely.Polygon)
        At least two pieces, pairwise disjoint (touching or overlapping pieces are one
        piece: unite them first), none inside another.

    Raises
    ------
    InvalidShapeError
        Fewer than two pieces, an invalid piece, pieces that touch, overlap or nest.
    LimitExceededError
        More than `MAX_PIECES` pieces.
    """

    pieces: Any = field(default_factory=tuple)

    kind: str = field(default="pieces", init=False, repr=False)

    def __post_init__(self) -> None:
        self._check_meta()
        raw = list(self.pieces)
        if len(raw) > MAX_PIECES:
            raise LimitExceededError(f"{len(raw)} pieces, more than the limit of {MAX_PIECES}")
        if len(raw) < 2:
            raise InvalidShapeError(f"a multi-piece shape needs at least 2 pieces, got {len(raw)} "
                                    "(use a Polygon)")
        polys = tuple(p if isinstance(p, Polygon) else Polygon(p) for p in raw)
        geoms = [p.to_shapely() for p in polys]
        tree = shapely.STRtree(geoms)
        a, b = tree.query(geoms, predicate="intersects")
        bad = [(int(i), int(j)) for i, j in zip(a, b) if i < j]
        if bad:
            i, j = bad[0]
            raise InvalidShapeError(f"pieces {i} and {j} touch or overlap: unite them into one "
                                    "piece")
        object.__setattr__(self, "pieces", polys)

    # geometry -------------------------------------------------------------------
    @property
    def vertex_count(self) -> int:
        """Number of vertices over all pieces."""
        return sum(len(p.vertices) for p in self.pieces)

    @property
    def area(self) -> float:
        """Area (m^2) of all pieces."""
        return float(sum(p.area for p in self.pieces))

    @property
    def perimeter(self) -> float:
        """Perimeter (m) of all pieces."""
        return float(sum(p.perimeter for p in self.pieces))

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` (m) of all pieces, object frame."""
        a = np.array([p.area for p in self.pieces])
        c = (np.array([p.centroid for p in self.pieces]) * a[:, None]).sum(axis=0) / a.sum()
        c.setflags(write=False)
        return c

    @property
    def rho(self) -> float:
        """Largest distance (m) from the object-frame origin to a point of a piece."""
        return float(max(p.rho for p in self.pieces))

    @property
    def is_convex(self) -> bool:
        """Always False (several pieces)."""
        return False

    def centred(self) -> MultiPiece:
        """Return the same object translated so that its centroid is the origin."""
        c = self.centroid
        if float(np.hypot(c[0], c[1])) <= GEOMETRY_TOL.centre_snap * max(1.0, self.rho):
            return self
        return MultiPiece([p.vertices - c for p in self.pieces], **self._meta(source=None))

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> Any:  # noqa: ARG002
        """Return the pieces at ``pose`` as a shapely MultiPolygon (exact)."""
        return shapely.MultiPolygon([shapely.Polygon(transform_points(p.vertices, pose))
                                     for p in self.pieces])

    def contains(self, points: Any) -> np.ndarray:
        """Whether each point ``(N, 2)`` (object frame) is in a closed piece."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.asarray(shapely.intersects_xy(self.to_shapely(), p[:, 0], p[:, 1]))

    def signed_distance(self, points: Any) -> np.ndarray:
        """Signed distance (m) of object-frame points ``(N, 2)`` to the pieces; < 0 inside one.

        The pieces are disjoint, so the least signed distance over the pieces is the signed
        distance to their union.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.min(np.stack([q.signed_distance(p) for q in self.pieces]), axis=0)

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        """Return the nearest boundary point ``(N, 2)`` over all pieces of each point ``(N, 2)``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        near = np.stack([q.nearest_boundary_point(p) for q in self.pieces])  # (m, N, 2)
        d = np.hypot(*(near - p[None]).transpose(2, 0, 1))
        return near[np.argmin(d, axis=0), np.arange(len(p))]

    def gaps(self) -> np.ndarray:
        """Distances (m) between the pieces, shape ``(m, m)`` (0 on the diagonal)."""
        g = [p.to_shapely() for p in self.pieces]
        n = len(g)
        out = np.zeros((n, n))
        for i in range(n):
            for j in range(i + 1, n):
                out[i, j] = out[j, i] = float(g[i].distance(g[j]))
        return out

    def envelope(self) -> tuple[Polygon, float]:
        """One polygon containing every piece, and the closing radius (m) that made it.

        The pieces closed by the least radius ``rho`` (within 5 %) that joins them into one
        (grow by ``rho``, shrink by ``rho``, united with the pieces, holes filled): it bridges
        the gaps between the pieces and keeps their outline elsewhere. Slender pieces may
        not join under any closing (two thin legs: the shrink separates them again); then,
        or past four times the largest gap, the envelope is their convex hull (``rho`` is
        then ``inf``). The planner searches formations around it and certifies them on the
        pieces themselves (a robot on a bridge stands in a gap, touching nothing).
        """
        u = self.to_shapely()

        def closed(rad: float) -> Any:
            grown = u.buffer(rad, quad_segs=4, join_style="round")
            c = shapely.union(u, grown.buffer(-rad, quad_segs=4, join_style="round"))
            return [g for g in shapely.get_parts(c) if g.geom_type == "Polygon" and g.area > 0]

        gap = max(float(self.gaps().max()), 1e-9)
        lo, hi = 0.0, gap
        while len(closed(hi)) != 1 and hi <= 4.0 * gap:
            lo, hi = hi, 2.0 * hi
        parts: list = []
        rad = math.inf
        if hi <= 4.0 * gap:
            for _ in range(30):
                if hi - lo <= 0.05 * hi:
                    break
                mid = 0.5 * (lo + hi)
                if len(closed(mid)) == 1:
                    hi = mid
                else:
                    lo = mid
            for rad in (hi * 1.05, hi):
                parts = closed(rad)
                if len(parts) == 1:
                    break
        if len(parts) == 1:
            outline = shapely.Polygon(parts[0].exterior)
        else:
            outline, rad = u.convex_hull, math.inf
        simple = shapely.simplify(outline, 1e-4 * max(1.0, self.rho), preserve_topology=True)
        if simple.is_valid and simple.covers(u):
            outline = shapely.Polygon(simple.exterior)
        ring = np.asarray(shapely.orient_polygons(outline).exterior.coords)[:-1]
        return Polygon(ring, name=self.name, height=self.height, solid=self.solid,
                       planar_mode=self.planar_mode), float(rad)

    def scaled(self, factor: float) -> MultiPiece:
        """Return the object scaled by ``factor`` about the object-frame origin (height too)."""
        f = check_positive("scale factor", factor)
        h = None if self.height is None else self.height * f
        return MultiPiece([p.vertices * f for p in self.pieces], **self._meta(height=h, source=None))

    def to_json(self) -> dict:
        """Return the JSON form: ``type`` ``"pieces"``, ``pieces`` (list of (N, 2)) and the solid's keys."""
        return {"schema_version": SCHEMA_VERSION, "type": "pieces",
                "pieces": [p.vertices.tolist() for p in self.pieces], **self._meta_json()}
