"""Distance from many points to a polygon's boundary (numba; the depth tables' hot loop)."""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

__all__ = ["boundary_distance"]


@kernel
def _seg_d2(px, py, ax, ay, ex, ey, ll):
    """Squared distance from (px, py) to the segment a -> a + e (``ll`` = |e|^2)."""
    dx = px - ax
    dy = py - ay
    if ll > 0.0:
        t = (dx * ex + dy * ey) / ll
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        dx = dx - t * ex
        dy = dy - t * ey
    return dx * dx + dy * dy


@kernel
def boundary_distance(points, seg_a, seg_b):
    """Euclidean distance (m) from each point ``(M, 2)`` to the nearest of the segments
    ``seg_a[i] -> seg_b[i]`` ``(S, 2)``; shape ``(M,)``. Exact point-segment distances
    (projection clamped to the segment), the same formula GEOS uses.

    Many segments are bucketed in a uniform grid (about one segment per cell), and each
    point visits the rings of cells around it until no unvisited cell can hold a nearer
    segment; every distance is the same floating-point value as that of the scan over all
    segments.
    """
    m = points.shape[0]
    ns = seg_a.shape[0]
    out = np.empty(m)
    ex = np.empty(ns)
    ey = np.empty(ns)
    ll = np.empty(ns)
    for i in range(ns):
        ex[i] = seg_b[i, 0] - seg_a[i, 0]
        ey[i] = seg_b[i, 1] - seg_a[i, 1]
        ll[i] = ex[i] * ex[i] + ey[i] * ey[i]
    if ns <= 32:
        for q in range(m):
            best = np.inf
            for i in range(ns):
                d2 = _seg_d2(points[q, 0], points[q, 1], seg_a[i, 0], seg_a[i, 1], ex[i],
                             ey[i], ll[i])
                if d2 < best:
                    best = d2
            out[q] = math.sqrt(best)
        return out
    x0 = min(seg_a[:, 0].min(), seg_b[:, 0].min())
    y0 = min(seg_a[:, 1].min(), seg_b[:, 1].min())
    span = max(max(seg_a[:, 0].max(), seg_b[:, 0].max()) - x0,
               max(seg_a[:, 1].max(), seg_b[:, 1].max()) - y0)
    g = max(1, int(math.sqrt(ns)))
    h = span / g
    if not (h > 0.0):
        h = 1.0
    # cells of each segment's bounding box, as CSR lists
    cnt = np.zeros(g * g + 1, np.int64)
    for pas in range(2):
        if pas == 1:
            for c in range(g * g):
                cnt[c + 1] += cnt[c]
            fill = cnt[:-1].copy()
            lst = np.empty(cnt[g * g], np.int64)
        for i in range(ns):
            i0 = min(g - 1, int((min(seg_a[i, 0], seg_b[i, 0]) - x0) / h))
            i1 = min(g - 1, int((max(seg_a[i, 0], seg_b[i, 0]) - x0) / h))
            j0 = min(g - 1, int((min(seg_a[i, 1], seg_b[i, 1]) - y0) / h))
            j1 = min(g - 1, int((max(seg_a[i, 1], seg_b[i, 1]) - y0) / h))
            for ci in range(i0, i1 + 1):
                for cj in range(j0, j1 + 1):
                    c = ci * g + cj
                    if pas == 0:
                        cnt[c + 1] += 1
                    else:
                        lst[fill[c]] = i
                        fill[c] += 1
    for q in range(m):
        px = points[q, 0]
        py = points[q, 1]
        cx = int(math.floor((px - x0) / h))
        cy = int(math.floor((py - y0) / h))
        # Chebyshev distance from the point's cell to the grid, and to its far corner
        rin = max(0, -cx, cx - (g - 1), -cy, cy - (g - 1))
        rmax = max(abs(cx), abs(cx - (g - 1)), abs(cy), abs(cy - (g - 1)))
        best = np.inf
        r = rin
        while r <= rmax:
            for ci in range(cx - r, cx + r + 1):
                if ci < 0 or ci >= g:
                    continue
                step = 1 if (ci == cx - r or ci == cx + r) else 2 * r
                cj = cy - r
                while cj <= cy + r:
                    if 0 <= cj < g:
                        c = ci * g + cj
                        for t in range(cnt[c], cnt[c + 1]):
                            i = lst[t]
                            d2 = _seg_d2(px, py, seg_a[i, 0], seg_a[i, 1], ex[i], ey[i],
                                         ll[i])
                            if d2 < best:
                                best = d2
                    if step == 0:
                        break
                    cj += step
            # every segment not seen lies only in cells of ring >= r + 1: at least r * h
            if best <= (r * h) * (r * h):
                break
            r += 1
        out[q] = math.sqrt(best)
    return out
