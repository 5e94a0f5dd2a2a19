"""Distance from many points to a polygon's boundary (numba; the depth tables' hot loop)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["boundary_distance"]


@njit(cache=True)
def boundary_distance(points, seg_a, seg_b):
    """Euclidean distance (m) from each point ``(M, 2)`` to the nearest of the segments
    ``seg_a[i] -> seg_b[i]`` ``(S, 2)``; shape ``(M,)``. Exact point-segment distances
    (projection clamped to the segment), the same formula GEOS uses."""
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
    for q in range(m):
        px = points[q, 0]
        py = points[q, 1]
        best = np.inf
        for i in range(ns):
            dx = px - seg_a[i, 0]
            dy = py - seg_a[i, 1]
            if ll[i] > 0.0:
                t = (dx * ex[i] + dy * ey[i]) / ll[i]
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
                dx = dx - t * ex[i]
                dy = dy - t * ey[i]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
        out[q] = math.sqrt(best)
    return out
