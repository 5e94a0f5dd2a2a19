"""Grid configuration spaces and their search (private to robocage.world).

Conservative rasterisation of ``O (+) (-P) (+) B_delta`` for convex obstacle pieces ``O`` and a
convex footprint ``P``, and an A* over ``(x, y, heading)`` grids (numba, cached).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..config import GEOMETRY_TOL


def convex_hull_points(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (M, 2) of points (N, 2) (qhull; a segment or a point
    for degenerate input)."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.unique(np.round(np.asarray(pts, dtype=float), 12), axis=0)
    if len(p) <= 2:
        return p
    try:
        return p[ConvexHull(p).vertices]  # counter-clockwise in 2-D
    except QhullError:  # collinear
        d = p - p[0]
        t = d @ (p[-1] - p[0])
        return p[[int(np.argmin(t)), int(np.argmax(t))]]


def minkowski_diff(obstacle: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Hull of ``obstacle (+) (-footprint)`` for convex vertex sets (N, 2), (M, 2)."""
    s = (obstacle[:, None, :] - footprint[None, :, :]).reshape(-1, 2)
    return convex_hull_points(s)


def halfplanes(hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (E, 2) and offsets (E,) of a ccw convex polygon: n.p <= c inside."""
    a = hull
    b = np.roll(hull, -1, axis=0)
    e = b - a
    n = np.column_stack([e[:, 1], -e[:, 0]])
    ln = np.hypot(n[:, 0], n[:, 1])
    keep = ln > GEOMETRY_TOL.length
    n = n[keep] / ln[keep, None]
    c = np.einsum("ij,ij->i", n, a[keep])
    return n, c


def raster_blocked(mask: np.ndarray, x0: float, y0: float, h: float, hull: np.ndarray,
                   delta: float) -> None:
    """Mark in ``mask`` (nx, ny) the nodes ``(x0 + i h, y0 + j h)`` within the mitred offset by
    ``delta`` of the convex polygon ``hull`` (a superset of its ``delta`` neighbourhood)."""
    nx, ny = mask.shape
    lo = hull.min(axis=0) - delta
    hi = hull.max(axis=0) + delta
    i0 = max(0, int(math.floor((lo[0] - x0) / h)))
    i1 = min(nx - 1, int(math.ceil((hi[0] - x0) / h)))
    j0 = max(0, int(math.floor((lo[1] - y0) / h)))
    j1 = min(ny - 1, int(math.ceil((hi[1] - y0) / h)))
    if i0 > i1 or j0 > j1:
        return
    if len(hull) < 3:  # a segment or a point: use the distance to the segment
        xs = x0 + h * np.arange(i0, i1 + 1)
        ys = y0 + h * np.arange(j0, j1 + 1)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        a = hull[0]
        b = hull[-1]
        d = b - a
        L2 = float(d @ d)
        t = np.zeros_like(X) if L2 == 0 else np.clip(((X - a[0]) * d[0] + (Y - a[1]) * d[1]) / L2, 0, 1)
        dist = np.hypot(X - a[0] - t * d[0], Y - a[1] - t * d[1])
        mask[i0:i1 + 1, j0:j1 + 1] |= dist <= delta
        return
    n, c = halfplanes(hull)
    xs = x0 + h * np.arange(i0, i1 + 1)
    ys = y0 + h * np.arange(j0, j1 + 1)
    # inside iff n_e . (x, y) <= c_e + delta for every edge e: per column x an interval of y
    rhs = (c + delta)[:, None] - np.outer(n[:, 0], xs)  # (E, nx'): n_y y <= rhs
    tiny = 1e-15
    up = n[:, 1] > tiny
    dn = n[:, 1] < -tiny
    flat = ~(up | dn)
    yhi = np.min(rhs[up] / n[up, 1][:, None], axis=0) if up.any() else np.full(len(xs), np.inf)
    ylo = np.max(rhs[dn] / n[dn, 1][:, None], axis=0) if dn.any() else np.full(len(xs), -np.inf)
    ok = np.all(rhs[flat] >= 0, axis=0) if flat.any() else np.ones(len(xs), dtype=bool)
    inside = (ys[None, :] >= ylo[:, None]) & (ys[None, :] <= yhi[:, None]) & ok[:, None]
    mask[i0:i1 + 1, j0:j1 + 1] |= inside


@njit(cache=True)
def astar(free, goal, heur, start, h, rot_cost, allow_rot):  # pragma: no cover - numba
    """A* over free[nx, ny, nt] (heading wraps). Returns the path as flat indices (start first).

    Moves: the 8 grid neighbours at the same heading (cost h or h sqrt 2), and when
    ``allow_rot`` the two neighbouring headings at the same node (cost ``rot_cost``).
    ``goal[nx, ny]`` marks goal nodes, ``heur[nx, ny]`` an admissible cost-to-go.
    Returns an empty array when no goal node is reachable.
    """
    nx, ny, nt = free.shape
    n = nx * ny * nt
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    si, sj, st = start
    s = (si * ny + sj) * nt + st
    g[s] = 0.0
    heap = [(heur[si, sj], s)]
    di = np.array([1, -1, 0, 0, 1, 1, -1, -1])
    dj = np.array([0, 0, 1, -1, 1, -1, 1, -1])
    dc = np.array([1.0, 1.0, 1.0, 1.0, math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0)]) * h
    found = -1
    while len(heap) > 0:
        f, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        t = u % nt
        ij = u // nt
        j = ij % ny
        i = ij // ny
        if goal[i, j]:
            found = u
            break
        gu = g[u]
        for m in range(8):
            a = i + di[m]
            b = j + dj[m]
            if a < 0 or a >= nx or b < 0 or b >= ny:
                continue
            if not free[a, b, t]:
                continue
            v = (a * ny + b) * nt + t
            nv = gu + dc[m]
            if nv < g[v]:
                g[v] = nv
                parent[v] = u
                heapq.heappush(heap, (nv + heur[a, b], v))
        if allow_rot and nt > 1:
            for dt in (1, -1):
                tt = (t + dt) % nt
                if not free[i, j, tt]:
                    continue
                v = (i * ny + j) * nt + tt
                nv = gu + rot_cost
                if nv < g[v]:
                    g[v] = nv
                    parent[v] = u
                    heapq.heappush(heap, (nv + heur[i, j], v))
    if found < 0:
        return np.zeros(0, dtype=np.int64)
    count = 0
    v = found
    while v >= 0:
        count += 1
        v = parent[v]
    out = np.zeros(count, dtype=np.int64)
    v = found
    for q in range(count - 1, -1, -1):
        out[q] = v
        v = parent[v]
    return out


@dataclass(frozen=True, eq=False)
class Grid:
    """A square grid of positions: ``x0 + h i``, ``y0 + h j`` (m) for ``i < nx``, ``j < ny``."""

    x0: float
    y0: float
    h: float
    nx: int
    ny: int

    def xy(self) -> tuple[np.ndarray, np.ndarray]:
        xs = self.x0 + self.h * np.arange(self.nx)
        ys = self.y0 + self.h * np.arange(self.ny)
        return np.meshgrid(xs, ys, indexing="ij")

    def node(self, x: float, y: float) -> tuple[int, int]:
        return int(round((x - self.x0) / self.h)), int(round((y - self.y0) / self.h))


def grid_for(bounds: tuple, origin: tuple[float, float], h: float) -> Grid:
    """The grid of step ``h`` (m) through ``origin`` that covers ``bounds`` (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = bounds
    sx, sy = origin
    x0 = sx - h * math.floor((sx - xmin) / h + 1e-9)
    y0 = sy - h * math.floor((sy - ymin) / h + 1e-9)
    nx = int(math.floor((xmax - x0) / h + 1e-9)) + 1
    ny = int(math.floor((ymax - y0) / h + 1e-9)) + 1
    return Grid(x0, y0, h, nx, ny)
