"""Combinatorial proof of caging for a convex piece: a winding cycle of overlapping obstacles.

Setting (internal frame: the object's reference point is the origin, inside ``K``). ``K``
is a convex polygon or disk contained in the object ``O``, with the origin in its interior.
The C-obstacle of robot ``i`` at orientation ``theta`` is the open convex set
``CO_i(theta) = c_i - Rot(theta) K (+) B_r`` (object positions at which ``K`` overlaps robot
``i``). Since the origin is in ``K``, ``c_i`` lies in ``CO_i(theta)`` for every ``theta``.

**Pair overlap at every orientation.** ``CO_i(theta)`` and ``CO_j(theta)`` intersect iff
``Rot(-theta)(c_i - c_j)`` lies in the open set ``DB (+) B_2r`` with ``DB = K (+) (-K)`` the
difference body. ``DB`` is centrally symmetric with support function ``h(u) = width of K in
direction u``, so the disk of radius ``w_min`` (the least width of ``K``) lies in ``DB``.
Hence ``|c_i - c_j| < w_min + 2r`` implies that the two obstacles overlap at *every*
orientation: no orientation lets ``K`` pass between the two robots.

**Theorem.** Let ``i_1, ..., i_m`` be a closed walk of robots whose consecutive pairs satisfy
``|c_a - c_b| < w_min + 2r``. For an orientation ``theta`` pick ``x_ab`` in
``CO_a(theta) n CO_b(theta)`` and let ``Gamma(theta)`` be the closed polyline
``c_{i_1} -> x_{12} -> c_{i_2} -> x_{23} -> ... -> c_{i_1}``; each segment joins two points of
one convex obstacle, so ``Gamma(theta)`` lies in ``CO(theta) = U_i CO_i(theta)``. If the
winding number ``W`` of ``Gamma(theta0)`` around the start position ``p0`` is not zero, the
object is caged.

*Proof.* Two choices of the ``x`` points at one orientation give homotopic curves inside
``CO(theta)``: the loop ``c_a -> x -> c_b -> x' -> c_a`` is the sum of the triangles
``(c_a, x, x')`` in the convex ``CO_a`` and ``(x, c_b, x')`` in the convex ``CO_b``. Along a
free path ``(p(t), theta(t))``, ``p(t)`` is outside ``CO(theta(t))``. Fix ``t``; the ``x``
points chosen at ``theta(t)`` stay inside the (open) pair intersections for ``theta`` near
``theta(t)``, so the same polyline is a valid ``Gamma(theta(t'))`` for ``t'`` near ``t`` and
avoids ``p(t')``: the winding number ``f(t) = wind(Gamma(theta(t)), p(t))`` (well defined by
the homotopy) is locally constant, hence ``f = W`` on the whole path. A point around which
a curve in the bounded set ``{dist(., robots) < rho_K + r}`` winds lies in its convex hull,
so the free component of the start pose is bounded. An escape path of ``O`` is one of
``K`` (``K`` is a subset of ``O``), so ``O`` is caged as well. []

**Choice of ``x`` at ``theta0``.** With ``d' = Rot(-theta0)(c_a - c_b)`` and ``z = o_1 - o_2``
(``o_1, o_2`` in ``K``) the point of ``DB`` nearest to ``d'``, ``u = Rot(theta0)(d' - z)`` has
``|u| = dist(d', DB) <= |d'| - w_min < 2r`` and ``x = c_a - Rot(theta0) o_1 - u / 2`` is at
distance ``|u| / 2 < r`` from ``c_a - Rot(theta0) o_1`` and from ``c_b - Rot(theta0) o_2``
(the two object points near the robots). The same ``x`` serves every smaller radius that
still satisfies the pair condition, so the bottleneck search below is exact.

**Search.** Pairs are added by increasing distance into a union-find that stores, per node,
the signed number of crossings of the ray from ``p0`` towards ``+x`` on the way to its root
(a potential). An edge that closes a loop with a non-zero potential difference is a closed
walk with non-zero winding. The distance of that edge is the bottleneck ``g*``: the walk
exists among pairs at distance ``<= g*``, so the proof holds for every robot radius with
``g* < w_min + 2r``, i.e. for every shrink ``eps < (w_min + 2r - g*) / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__: list[str] = []


@dataclass(frozen=True)
class ConvexPiece:
    """A convex set ``K`` around the origin: polygon vertices (n, 2) CCW, or a disk radius."""

    vertices: np.ndarray | None
    disk_radius: float = 0.0

    @cached_property
    def difference_body(self) -> tuple | None:
        """``(vertices, a, b)`` of ``K (+) (-K)`` (None for a disk), computed once."""
        return None if self.vertices is None else _difference_body(self.vertices)

    @cached_property
    def difference_edges(self) -> tuple | None:
        """`difference_body` with its edges ``e`` (n, 2), their squared lengths and the
        next vertex's indices, computed once (None for a disk)."""
        db = self.difference_body
        if db is None:
            return None
        pts, ja, jb = db
        e = np.roll(pts, -1, axis=0) - pts
        return pts, ja, jb, e, np.einsum("ij,ij->i", e, e), np.roll(ja, -1), np.roll(jb, -1)

    @property
    def min_width(self) -> float:
        """Least width (m) of ``K`` (attained at an edge normal for a polygon)."""
        if self.vertices is None:
            return 2.0 * self.disk_radius
        v = self.vertices
        e = np.roll(v, -1, axis=0) - v
        n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
        proj = v @ n.T  # (n_vertices, n_edges)
        return float((proj.max(axis=0) - proj.min(axis=0)).min())

    @property
    def depth_of_origin(self) -> float:
        """Distance (m) from the origin to the boundary of ``K`` (> 0: origin inside)."""
        if self.vertices is None:
            return self.disk_radius
        v = self.vertices
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * (-v[:, 1]) - e[:, 1] * (-v[:, 0])  # origin left of every edge
        return float((cross / np.hypot(e[:, 0], e[:, 1])).min())


def _difference_body(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices of ``K (+) (-K)`` (CCW) with the indices ``(a, b)``: vertex = v_a - v_b."""
    n = len(v)
    w = -v
    ia = int(np.lexsort((v[:, 0], v[:, 1]))[0])
    ib = int(np.lexsort((w[:, 0], w[:, 1]))[0])
    ea = np.roll(v, -1, axis=0) - v
    eb = np.roll(w, -1, axis=0) - w
    ang_a = np.mod(np.arctan2(ea[:, 1], ea[:, 0]), 2 * math.pi)
    ang_b = np.mod(np.arctan2(eb[:, 1], eb[:, 0]), 2 * math.pi)
    pts, ja, jb = [], [], []
    a, b, sa, sb = ia, ib, 0, 0
    while sa < n or sb < n:
        pts.append(v[a] + w[b])
        ja.append(a)
        jb.append(b)
        ta = ang_a[a] if sa < n else math.inf
        tb = ang_b[b] if sb < n else math.inf
        # angles measured from the start edges stay increasing after the lowest vertex
        if sa < n and (ta <= tb or sb >= n):
            a, sa = (a + 1) % n, sa + 1
        else:
            b, sb = (b + 1) % n, sb + 1
    return np.array(pts), np.array(ja), np.array(jb)


def _nearest_split(piece: ConvexPiece, d: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``(o_1, o_2)`` in ``K`` with ``o_1 - o_2`` the point of ``DB`` nearest to ``d``."""
    if piece.vertices is None:
        rad = 2.0 * piece.disk_radius
        nd = float(np.hypot(*d))
        z = d if nd <= rad else d * (rad / nd)
        return 0.5 * z, -0.5 * z
    v = piece.vertices
    pts, ja, jb, e, ee, a2, b2 = piece.difference_edges  # type: ignore[misc]
    t = np.clip(np.einsum("ij,ij->i", d - pts, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    near = pts + t[:, None] * e
    cross = e[:, 0] * (d[1] - pts[:, 1]) - e[:, 1] * (d[0] - pts[:, 0])
    k = int(np.argmin(np.hypot(*(near - d).T)))
    o1 = (1 - t[k]) * v[ja[k]] + t[k] * v[a2[k]]
    o2 = (1 - t[k]) * v[jb[k]] + t[k] * v[b2[k]]
    if np.all(cross >= 0.0):  # d inside DB: scale the boundary point along the ray to d
        nd = float(np.hypot(*d))
        if nd == 0.0:
            return np.zeros(2), np.zeros(2)
        # boundary point of DB in direction d: largest s with s d in DB
        den = e[:, 0] * d[1] - e[:, 1] * d[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s_all = (e[:, 0] * pts[:, 1] - e[:, 1] * pts[:, 0]) / den
            tt = np.where(np.abs(ee) > 0,
                          np.einsum("ij,ij->i", s_all[:, None] * d - pts, e) / ee, -1.0)
        ok = (s_all > 0) & (tt >= -1e-9) & (tt <= 1 + 1e-9)
        if not ok.any():  # pragma: no cover - a ray from an interior point always exits
            return None
        k = int(np.flatnonzero(ok)[np.argmin(s_all[ok])])
        tk = min(max(tt[k], 0.0), 1.0)
        mu = 1.0 / s_all[k]  # d = mu * boundary point, 0 <= mu <= 1
        o1 = mu * ((1 - tk) * v[ja[k]] + tk * v[a2[k]])
        o2 = mu * ((1 - tk) * v[jb[k]] + tk * v[b2[k]])
    return o1, o2


def _crossings(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> int:
    """Signed crossings of segment a->b with the ray from p towards +x (half-open rule)."""
    if (a[1] <= p[1]) != (b[1] <= p[1]):
        x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        if x > p[0]:
            return 1 if b[1] > a[1] else -1
    return 0


def _seg_dist(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    e = b - a
    ee = float(e @ e)
    t = 0.0 if ee == 0 else min(max(float((p - a) @ e) / ee, 0.0), 1.0)
    return float(np.hypot(*(a + t * e - p)))


@dataclass(frozen=True)
class CycleProof:
    """Bottleneck of the winding cycle search (see the module docstring).

    ``gap`` is ``g*`` (m), or inf if no winding closed walk exists among the pairs;
    ``min_width`` is ``w_min`` of ``K`` (m); ``edge`` the robots of the walk's last edge;
    ``half_u`` the largest ``|u| / 2`` (m) of the edges added up to it: each ``x`` stays in
    both obstacles for every radius above it.
    """

    gap: float
    min_width: float
    edge: tuple[int, int] | None
    half_u: float = 0.0
    depth0: float = 0.0  # depth (m) of the origin inside K

    def proves(self, r: float, margin: float) -> bool:
        """Tell whether the walk certifies caging for robot radius ``r`` (m).

        Point robots (``r <= margin``) need ``g* < w_min``: then every ``d'`` on the walk
        lies in ``DB`` at depth ``>= w_min - |d|`` (``u = 0``), its split ``o = mu q`` has
        ``mu < 1`` and lies in the interior of ``K`` (a strict combination with the interior
        origin), so ``x`` is in both open obstacles ``c - Rot(theta) int K``.
        """
        if self.edge is None:
            return False
        if r <= margin:
            # o is at depth >= (1 - mu) depth0 >= (w_min - g*) / w_min * depth0 in K, which
            # must exceed the rounding offset |u| / 2 of x
            room = (self.min_width - self.gap) / self.min_width * self.depth0
            return self.gap < self.min_width - 2.0 * margin and self.half_u < 0.5 * room
        return (self.gap < self.min_width + 2.0 * r - 2.0 * margin
                and self.half_u <= r - margin)

    def max_shrink(self, r: float, margin: float) -> float:
        """Largest radius reduction (m, <= ``r``) the proof survives, or -1 if none."""
        if not self.proves(r, margin):
            return -1.0
        if self.proves(0.0, margin):
            return r
        eps = min(0.5 * (self.min_width + 2.0 * r - self.gap) - 2.0 * margin,
                  r - margin - self.half_u)
        while eps > 0 and not self.proves(r - eps, margin):  # guard against rounding
            eps = max(0.0, eps - 4.0 * margin)
        return max(0.0, eps)


def winding_cycle(piece: ConvexPiece, robots: np.ndarray, r: float, p0: np.ndarray,
                  theta0: float, margin: float) -> CycleProof:
    """Search the bottleneck winding closed walk (module docstring); robots (k, 2), m."""
    k = len(robots)
    wmin = piece.min_width
    if k < 2 or piece.depth_of_origin <= margin:
        return CycleProof(math.inf, wmin, None)
    diff = robots[:, None, :] - robots[None, :, :]
    dist = np.hypot(diff[..., 0], diff[..., 1])
    iu, ju = np.triu_indices(k, 1)
    cand = dist[iu, ju] < wmin + 2.0 * r - 2.0 * margin
    order = np.argsort(dist[iu, ju][cand], kind="stable")
    iu, ju = iu[cand][order], ju[cand][order]
    cs, sn = math.cos(theta0), math.sin(theta0)
    rot = np.array([[cs, -sn], [sn, cs]])
    half_u = 0.0
    parent = list(range(k))
    pot = [0] * k  # crossings from the node to its parent

    def find(i: int) -> tuple[int, int]:
        acc = 0
        while parent[i] != i:
            acc += pot[i]
            i = parent[i]
        return i, acc

    for i, j in zip(iu.tolist(), ju.tolist(), strict=False):
        ca, cb = robots[i], robots[j]
        dloc = rot.T @ (ca - cb)
        split = _nearest_split(piece, dloc)
        if split is None:
            continue
        o1, o2 = split
        u = rot @ (dloc - (o1 - o2))
        x = ca - rot @ o1 - 0.5 * u
        # x is in both obstacles with room; skip the pair if rounding could break that or
        # the polyline passes (numerically) through the start position
        if 0.5 * float(np.hypot(*u)) > (r - margin if r > margin else margin):
            continue
        if min(_seg_dist(ca, x, p0), _seg_dist(x, cb, p0)) <= margin:
            continue
        half_u = max(half_u, 0.5 * float(np.hypot(*u)))
        w = _crossings(ca, x, p0) + _crossings(x, cb, p0)  # walk i -> j
        ri, pi = find(i)  # pi: crossings from i to its root
        rj, pj = find(j)
        if ri == rj:
            if pi - pj != w:  # closed walk i -> j -> root -> i has winding w - (pi - pj)
                return CycleProof(float(dist[i, j]), wmin, (i, j), half_u,
                                  piece.depth_of_origin)
            continue
        # attach ri below rj: path i -> j (w) then j -> rj (pj), minus i -> ri (pi)
        parent[ri] = rj
        pot[ri] = w + pj - pi
    return CycleProof(math.inf, wmin, None)


# ----------------------------------------------------------------------- rotation-limited walk


def _dist_to_convex(piece: ConvexPiece, db: tuple | None, pts: np.ndarray) -> np.ndarray:
    """Distance (m) of points (N, 2) to ``DB`` (0 inside)."""
    if piece.vertices is None:
        return np.maximum(np.hypot(pts[:, 0], pts[:, 1]) - 2.0 * piece.disk_radius, 0.0)
    return dist_to_polygon(db[0], pts)  # type: ignore[index]


def dist_to_polygon(v: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (m) of points (N, 2) to the convex polygon with CCW vertices ``v`` (0 inside)."""
    w = np.roll(v, -1, axis=0)
    e = w - v
    ee = np.einsum("ij,ij->i", e, e)
    rel = pts[:, None, :] - v[None, :, :]
    t = np.clip(np.einsum("nij,ij->ni", rel, e) / ee, 0.0, 1.0)
    near = rel - t[..., None] * e[None, :, :]
    d = np.hypot(near[..., 0], near[..., 1]).min(axis=1)
    inside = np.all(e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0] >= 0.0, axis=1)
    return np.where(inside, 0.0, d)


@dataclass(frozen=True)
class RingWalk:
    """The robots in angular order around the start, with the orientations at which every
    consecutive pair of their C-obstacles is proven to overlap.

    ``ok`` (N,) is the overlap mask on the grid ``theta0 + 2 pi j / N`` (each grid angle
    stands for the closed cell of half-width ``pi / N`` around it); ``order`` the robots.
    """

    order: np.ndarray
    ok: np.ndarray
    n: int


def ring_walk(piece: ConvexPiece, robots: np.ndarray, r: float, p0: np.ndarray,
              theta0: float, margin: float, n: int = 720,
              cache: dict | None = None) -> RingWalk | None:
    """Pair-overlap mask of the ring walk; None if fewer than 3 robots or a pair of
    C-obstacles is not proven to overlap around ``theta0``.

    The radius-free part (each grid cell's largest ``dist(Rot(-theta) d, DB) + |d| pi / n``
    over the pairs) is kept in ``cache`` so that other radii only compare with ``2 r``.
    """
    k = len(robots)
    if k < 3 or piece.depth_of_origin <= margin:
        return None
    key = ("ring", n)
    if cache is None or key not in cache:
        ang = np.arctan2(robots[:, 1] - p0[1], robots[:, 0] - p0[0])
        order = np.argsort(ang, kind="stable")
        db = piece.difference_body
        half = math.pi / n
        th = theta0 + 2.0 * math.pi * np.arange(n) / n
        cs, sn = np.cos(th), np.sin(th)
        bound = np.zeros(n)
        for a, b in zip(order, np.roll(order, -1), strict=False):
            d = robots[a] - robots[b]
            loc = np.column_stack([cs * d[0] + sn * d[1], -sn * d[0] + cs * d[1]])  # Rot(-th) d
            # the rotated point moves at speed |d|: within a cell g grows by <= |d| pi / n
            bound = np.maximum(bound, _dist_to_convex(piece, db, loc) + float(np.hypot(*d)) * half)
        if cache is None:
            cache = {}
        cache[key] = (order, bound)
    order, bound = cache[key]
    ok = bound < 2.0 * r - 2.0 * margin
    if not ok[0]:
        return None
    return RingWalk(order=order, ok=ok, n=n)


def ring_curve(piece: ConvexPiece, robots: np.ndarray, order: np.ndarray, r: float,
               theta: float, margin: float) -> np.ndarray | None:
    """The closed polyline ``c_a -> x_ab -> c_b -> ...`` at ``theta`` (M, 2), or None if an
    ``x`` could not be placed in both obstacles with room ``margin``."""
    cs, sn = math.cos(theta), math.sin(theta)
    rot = np.array([[cs, -sn], [sn, cs]])
    pts = []
    for a, b in zip(order, np.roll(order, -1), strict=False):
        ca, cb = robots[a], robots[b]
        dloc = rot.T @ (ca - cb)
        split = _nearest_split(piece, dloc)
        if split is None:
            return None
        o1, o2 = split
        u = rot @ (dloc - (o1 - o2))
        if 0.5 * float(np.hypot(*u)) > r - margin:
            return None
        pts.append(ca)
        pts.append(ca - rot @ o1 - 0.5 * u)
    return np.array(pts)


def winding_number(curve: np.ndarray, p: np.ndarray, margin: float) -> int | None:
    """Winding number of the closed polyline around ``p``; None if ``p`` is within margin."""
    total = 0
    for a, b in zip(curve, np.roll(curve, -1, axis=0), strict=False):
        if _seg_dist(a, b, p) <= margin:
            return None
        total += _crossings(a, b, p)
    return total
