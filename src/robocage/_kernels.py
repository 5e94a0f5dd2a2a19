"""Numba kernels of the formation search (private; see :mod:`robocage.planner`).

Conventions shared by every kernel. Samples are indexed ``0 .. N-1`` in boundary order; a
formation is ``i_1 < i_2 < ... < i_k``. Edge tables:

* ``W1[a, b]`` (a < b): weight of the forward edge a -> b (depth of ``c_b - c_a``), or
  ``-inf`` if the edge is forbidden (immobilization gap >= pi for convex shapes).
* ``Wc[j, s]`` (j > s): weight of the closing edge j -> s, or ``-inf``.
* ``dist[a, b]``: Euclidean distance between samples (symmetric).

``e_t`` of a formation is the minimum weight over its k edges. Only entries above (W1) or
below (Wc) the diagonal are read.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["bottleneck_cycle", "equal_spacing_bound", "enumerate_cycles", "scatter_of"]

_NEG = -np.inf


@njit(cache=True)
def equal_spacing_bound(W1, Wc, k):
    """Best e_t among the N formations of k samples spaced N/k apart (a lower bound)."""
    n = W1.shape[0]
    best = _NEG
    idx = np.empty(k, np.int64)
    for s in range(n):
        # indices s + floor(t n / k) mod n, rotated so that they increase
        for t in range(k):
            idx[t] = (s + (t * n) // k) % n
        # rotate to start at the smallest
        start = 0
        for t in range(1, k):
            if idx[t] < idx[start]:
                start = t
        val = np.inf
        ok = True
        for t in range(k):
            a = idx[(start + t) % k]
            b = idx[(start + t + 1) % k]
            if t < k - 1:
                if b <= a:
                    ok = False
                    break
                w = W1[a, b]
            else:
                w = Wc[a, b]
            if w < val:
                val = w
        if ok and val > best:
            best = val
    return best


@njit(cache=True)
def bottleneck_cycle(W1, Wc, k, lower):
    """Largest bottleneck (min edge weight) over all k-cycles ``i_1 < ... < i_k``.

    Dynamic programme over the first index s: ``P_m[j]`` = best bottleneck of a path
    ``s -> ... -> j`` with m forward hops; the cycle closes with ``Wc[j, s]``. Rows whose
    value cannot beat the incumbent are skipped (sound: the bottleneck only decreases along
    a path). Returns ``max(lower, best)``; ``lower`` must be the value of a real formation
    (or -inf). O(N^3 k / 6) in the worst case.
    """
    n = W1.shape[0]
    best = lower
    P = np.empty(n)
    Q = np.empty(n)
    for s in range(n - k + 1):
        for i in range(n):
            P[i] = _NEG
        anyv = False
        for i in range(s + 1, n):
            P[i] = W1[s, i]
            if P[i] > best:
                anyv = True
        if not anyv:
            continue
        for m in range(2, k):
            for j in range(n):
                Q[j] = _NEG
            for i in range(s + m - 1, n):
                v = P[i]
                if v <= best:
                    continue
                for j in range(i + 1, n):
                    c = W1[i, j]
                    if v < c:
                        c = v
                    if c > Q[j]:
                        Q[j] = c
            for j in range(n):
                P[j] = Q[j]
        for j in range(s + k - 1, n):
            c = Wc[j, s]
            v = P[j]
            if v < c:
                c = v
            if c > best:
                best = c
    return best


@njit(cache=True)
def scatter_of(d):
    """mean(d) * population variance(d), summed left to right (the reference formula)."""
    k = d.shape[0]
    tot = 0.0
    for t in range(k):
        tot += d[t]
    mean = tot / k
    v = 0.0
    for t in range(k):
        y = d[t] - mean
        v += y * y
    return mean * (v / k)


@njit(cache=True)
def _max_gap(ang, k, buf):
    for t in range(k):
        buf[t] = ang[t]
    # insertion sort (k <= ~16)
    for t in range(1, k):
        x = buf[t]
        u = t - 1
        while u >= 0 and buf[u] > x:
            buf[u + 1] = buf[u]
            u -= 1
        buf[u + 1] = x
    g = buf[0] + 2.0 * math.pi - buf[k - 1]
    for t in range(k - 1):
        d = buf[t + 1] - buf[t]
        if d > g:
            g = d
    return g


@njit(cache=True)
def enumerate_cycles(W1, Wc, dist, reach, k, tau, top_m, angles, check_span, span_limit,
                     cap, only_start):
    """Enumerate every k-cycle with all edge weights >= tau (the set T_tau).

    Parameters
    ----------
    reach : bool array (k-1, N, N)
        ``reach[h, l, s]``: from sample l, h more samples can be added (forward edges >= tau)
        and the cycle closed back to s with ``Wc >= tau``. Makes the search output-sensitive.
    check_span : bool
        If True (non-convex shapes), a leaf counts only if its normals' largest angular gap
        (``angles`` in [0, 2 pi)) is < ``span_limit``.
    top_m : int
        How many best formations to keep, ordered by (scatter ascending, e_t descending,
        index tuple lexicographically ascending).
    cap : int
        Store (e_t, scatter) of the first ``cap`` formations (for profiles).
    only_start : int
        If >= 0, only formations whose smallest index is ``only_start``.

    Returns
    -------
    count, top_sc (top_m,), top_et (top_m,), top_idx (top_m, k), nfill,
    best_et, best_et_idx (k,), out_et (cap,), out_sc (cap,)
    """
    n = W1.shape[0]
    idx = np.empty(k, np.int64)
    nxt = np.empty(k + 1, np.int64)
    emin = np.empty(k + 1)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    top_sc = np.full(top_m, np.inf)
    top_et = np.full(top_m, _NEG)
    top_idx = np.full((top_m, k), -1, np.int64)
    nfill = 0
    count = 0
    best_et = _NEG
    best_et_idx = np.full(k, -1, np.int64)
    out_et = np.empty(cap)
    out_sc = np.empty(cap)
    s0 = 0
    s1 = n
    if only_start >= 0:
        s0 = only_start
        s1 = only_start + 1
    for s in range(s0, s1):
        idx[0] = s
        emin[0] = np.inf
        m = 1
        nxt[1] = s + 1
        while m >= 1:
            if m == k:
                last = idx[k - 1]
                w = Wc[last, s]
                et = emin[k - 1]
                if w < et:
                    et = w
                ok = True
                if check_span:
                    for t in range(k):
                        ang[t] = angles[idx[t]]
                    if _max_gap(ang, k, buf) >= span_limit:
                        ok = False
                if ok:
                    for t in range(k - 1):
                        d[t] = dist[idx[t], idx[t + 1]]
                    d[k - 1] = dist[last, s]
                    sc = scatter_of(d)
                    if count < cap:
                        out_et[count] = et
                        out_sc[count] = sc
                    count += 1
                    if et > best_et:
                        best_et = et
                        for t in range(k):
                            best_et_idx[t] = idx[t]
                    # insertion into the top list (stable: equal keys go after)
                    pos = nfill
                    while pos > 0:
                        p = pos - 1
                        if sc < top_sc[p] or (sc == top_sc[p] and et > top_et[p]):
                            pos = p
                        else:
                            break
                    if pos < top_m:
                        last_slot = nfill if nfill < top_m else top_m - 1
                        for q in range(last_slot, pos, -1):
                            top_sc[q] = top_sc[q - 1]
                            top_et[q] = top_et[q - 1]
                            for t in range(k):
                                top_idx[q, t] = top_idx[q - 1, t]
                        top_sc[pos] = sc
                        top_et[pos] = et
                        for t in range(k):
                            top_idx[pos, t] = idx[t]
                        if nfill < top_m:
                            nfill += 1
                m -= 1
                continue
            j = idx[m - 1]
            h = k - 1 - m
            found = -1
            l = nxt[m]
            while l < n:
                w = W1[j, l]
                if w >= tau and w > _NEG and reach[h, l, s]:
                    found = l
                    break
                l += 1
            if found < 0:
                m -= 1
            else:
                idx[m] = found
                nxt[m] = found + 1
                w = W1[j, found]
                e0 = emin[m - 1]
                emin[m] = w if w < e0 else e0
                m += 1
                if m < k:
                    nxt[m] = found + 1
    return (count, top_sc, top_et, top_idx, nfill, best_et, best_et_idx, out_et, out_sc)
