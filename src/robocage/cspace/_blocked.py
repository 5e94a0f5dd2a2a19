"""Rotation-limited combinatorial proof: the ring walk holds until rotation is blocked.

Extends the theorem of `robocage.cspace._cycle` (same notation: convex piece ``K``
around the origin, anchors ``c_i`` in every ``CO_i(theta)``) to cages that rely on the
object not being able to rotate far.

**Theorem.** Let the walk be the robots in angular order around the start position ``p0``
and let ``[alpha, beta]`` (unwrapped, ``alpha < theta0 < beta``, ``beta - alpha < 2 pi``) be
an arc of orientations on which every consecutive pair of C-obstacles overlaps (certified on
closed grid cells: ``dist(Rot(-theta) d, DB)`` is ``|d|``-Lipschitz in ``theta``). Suppose
``W = wind(Gamma(theta0), p0) != 0`` and that at ``theta = alpha`` and at ``theta = beta``
the region enclosed by ``Gamma(theta)`` is covered by inscribed polygons of the
C-obstacles (so it holds no free position). Then the object is caged.

*Proof.* Let ``(p(t), theta(t))`` be a free path from the start and suppose ``theta(t)``
leaves ``(alpha, beta)``; let ``T`` be the first time it reaches ``alpha`` or ``beta``. On
``[0, T]`` the orientation stays in ``[alpha, beta]``, where the pair condition holds, so the
winding number of ``Gamma(theta(t))`` around ``p(t)`` is constant (the local-constancy
argument of `robocage.cspace._cycle`, which only needs the pair condition at the
orientations the path visits), hence ``W != 0`` at ``T``: ``p(T)`` is a free position inside
``Gamma(theta(T))``, which contradicts the covering. So the orientation stays in
``(alpha, beta)``, the winding number stays ``W``, and positions stay inside curves in the
bounded reach of the robots: the free component of the start is bounded. []

The covering test is the only GEOS step (one union of ``k`` inscribed polygons and one
``covers`` predicate per tested angle); the inscribed polygons lie inside the open
C-obstacles with the numeric margin to spare.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon as _SPolygon

from ..minkowski import dilate
from ..shapes import Disk, Polygon, Shape
from ._cycle import ConvexPiece, dist_to_polygon, ring_curve, ring_walk, winding_number
from ._geom import mirror_place

__all__: list[str] = []

ARC_ERROR = 2e-4  # polygonisation error (m) of the inscribed obstacles of the covering test


@dataclass(frozen=True)
class BlockedProof:
    """A rotation-limited proof: orientations stay within ``(alpha, beta)`` (rad)."""

    alpha: float
    beta: float
    tests: int


def _piece_shape(piece: ConvexPiece) -> Shape:
    if piece.vertices is None:
        return Disk(piece.disk_radius)
    return Polygon(piece.vertices)


def _inscribed_dilation(piece: ConvexPiece, kshape: Shape, s: float) -> _SPolygon:
    """A polygon inside ``K (+) B_s`` (convex ``K``): points on its true boundary, in order.

    At each vertex the arc between the two edge normals is sampled with steps of at most
    ``2 acos(1 - ARC_ERROR / s)``; every sample lies on the boundary of the convex set, so
    their convex polygon lies inside it (chord error <= ARC_ERROR).
    """
    if piece.vertices is None or s <= 0:
        return dilate(kshape, s, inscribed=True, max_error=ARC_ERROR).polygon
    v = piece.vertices
    e = np.roll(v, -1, axis=0) - v
    nrm = np.arctan2(-e[:, 0], e[:, 1])  # outward normal angle of edge i (CCW polygon)
    prev = np.roll(nrm, 1)
    step = 2.0 * np.arccos(max(-1.0, 1.0 - ARC_ERROR / s))
    pts = []
    for i in range(len(v)):
        sweep = (nrm[i] - prev[i]) % (2.0 * np.pi)
        m = max(1, int(np.ceil(sweep / step)))
        a = prev[i] + np.linspace(0.0, sweep, m + 1)
        pts.append(v[i] + s * np.column_stack([np.cos(a), np.sin(a)]))
    return _SPolygon(np.vstack(pts)).convex_hull


def _covered(piece: ConvexPiece, kshape: Shape, robots: np.ndarray, order: np.ndarray,
             r: float, theta: float, margin: float, cache: dict) -> bool:
    curve = ring_curve(piece, robots, order, r, theta, margin)
    if curve is None:
        return False
    region = _SPolygon(curve)
    if not region.is_valid or region.area <= 0:
        return False
    if _free_inside(piece, robots, r, theta, region):
        return False
    key = round(r, 15)
    if key not in cache:
        cache[key] = _inscribed_dilation(piece, kshape, r - margin)
    geom = cache[key]
    if geom.is_empty:
        return False
    union = shapely.union_all(mirror_place(geom, robots, np.array([theta]))[0])
    return bool(union.covers(region))


def _free_inside(piece: ConvexPiece, robots: np.ndarray, r: float, theta: float,
                 region: _SPolygon) -> bool:
    """Is a point of ``region`` certainly outside every C-obstacle at ``theta``?

    The region's representative point and centroid (when inside): ``x`` lies in
    ``CO_i(theta)`` iff ``dist(Rot(-theta) (c_i - x), K) < r``, so a point farther than
    ``r`` from ``K`` in every robot's frame is in none of the inscribed obstacles, and the
    covering test fails there without a union (a check on an escaping formation tries up
    to 16 angles per side).
    """
    if piece.vertices is None:  # pragma: no cover - a disk piece is never blocked
        return False
    pts = [np.array(region.representative_point().coords[0])]
    cen = region.centroid
    if region.contains(cen):
        pts.append(np.array(cen.coords[0]))
    x = np.array(pts)
    cs, sn = np.cos(theta), np.sin(theta)
    rel = robots[None, :, :] - x[:, None, :]  # (P, k, 2): c_i - x
    loc = np.stack([cs * rel[..., 0] + sn * rel[..., 1], -sn * rel[..., 0] + cs * rel[..., 1]],
                   axis=-1)  # Rot(-theta) (c_i - x)
    d = dist_to_polygon(piece.vertices, loc.reshape(-1, 2)).reshape(len(x), len(robots))
    return bool(np.any(d.min(axis=1) > r))


def blocked_proof(piece: ConvexPiece, robots: np.ndarray, r: float, p0: np.ndarray,  # noqa: PLR0913
                  theta0: float, margin: float, *, n: int = 720, stride: int = 4,
                  cache: dict | None = None,
                  hint: BlockedProof | None = None,
                  max_tests: int = 16) -> BlockedProof | None:
    """Search blocking orientations on both sides of ``theta0`` (module docstring).

    ``robots`` (k, 2) and ``p0`` are in the piece's frame; grid of ``n`` angles, covering
    tested every ``stride`` cells (after the angles of ``hint``, a proof found for another
    radius, and from coarse to fine), at most ``max_tests`` per side. Returns None if no
    proof was found.
    """
    if r <= margin or piece.vertices is None:
        return None  # a disk cannot be blocked by rotation
    cache = {} if cache is None else cache
    walk = ring_walk(piece, robots, r, p0, theta0, margin, n, cache)
    if walk is None or not walk.ok[0]:
        return None
    curve0 = ring_curve(piece, robots, walk.order, r, theta0, margin)
    if curve0 is None:
        return None
    w = winding_number(curve0, p0, margin)
    if not w:
        return None
    kshape = _piece_shape(piece)
    tests = 0
    ends = []
    for sign in (1, -1):
        # the arc on this side on which every pair overlaps
        jmax = 0
        while jmax + 1 < n // 2 and walk.ok[(sign * (jmax + 1)) % n]:
            jmax += 1
        cand: list[int] = []
        if hint is not None:
            hj = int(round(abs((hint.beta if sign > 0 else hint.alpha) - theta0) * n
                           / (2.0 * np.pi)))
            # a smaller radius blocks farther out: walk outward from the hint first
            cand.extend(hj + m * stride for m in (0, 1, 2, -1, 3, 4, -2, 6))
        step = stride * 8
        while step >= stride:
            # rotation is blocked, if at all, nearer the end of the overlap arc
            cand.extend(range(jmax - jmax % step, 0, -step))
            step //= 2
        found = None
        seen: set[int] = set()
        for j in cand:
            if j in seen or not 1 <= j <= jmax:
                continue
            if len(seen) >= max_tests:
                break
            seen.add(j)
            tests += 1
            th = theta0 + sign * 2.0 * np.pi * j / n
            if _covered(piece, kshape, robots, walk.order, r, th, margin, cache):
                found = th
                break
        if found is None:
            return None
        ends.append(found)
    return BlockedProof(alpha=float(ends[1]), beta=float(ends[0]), tests=tests)
