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

__all__ = ["bottleneck_cycle", "equal_spacing_bound", "enumerate_cycles", "guided_seeds",
           "perimeter_range", "reach_tables", "completion_ranges",
           "scatter_of"]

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
def reach_tables(W1, Wc, k, tau):
    """Reachability tables and the number of k-cycles with every edge weight >= tau.

    ``cnt[h, l, s]`` (for l > s) = number of ways to add h more samples after l (forward
    edges >= tau) and close back to s (``Wc >= tau``); ``reach = cnt > 0``. The number of
    k-cycles is ``sum_s sum_l [W1[s, l] >= tau] cnt[k-2, l, s]`` (float64: exact below
    2^53).
    """
    n = W1.shape[0]
    reach = np.zeros((k - 1, n, n), dtype=np.bool_)
    prev = np.zeros((n, n))
    cur = np.zeros((n, n))
    for l in range(n):
        for s in range(l):
            w = Wc[l, s]
            if w >= tau and w > _NEG:
                prev[l, s] = 1.0
                reach[0, l, s] = True
    for h in range(1, k - 1):
        for j in range(n):
            for s in range(j):
                cur[j, s] = 0.0
            for l in range(j + 1, n):
                w = W1[j, l]
                if w >= tau and w > _NEG:
                    for s in range(j):
                        cur[j, s] += prev[l, s]
            for s in range(j):
                reach[h, j, s] = cur[j, s] > 0.0
        for j in range(n):
            for s in range(j):
                prev[j, s] = cur[j, s]
    count = 0.0
    for s in range(n):
        for l in range(s + 1, n):
            w = W1[s, l]
            if w >= tau and w > _NEG:
                count += prev[l, s]
    return reach, count


@njit(cache=True)
def completion_ranges(W1, Wc, dist, reach, k, tau):
    """Smallest / largest total length of the completions of a partial formation.

    ``rmin[h, l, s]`` / ``rmax[h, l, s]`` (l > s, ``reach[h, l, s]``): over all ways to
    add h more samples after l (forward edges >= tau) and close back to s, the smallest /
    largest sum of the h + 1 distances still to come. Min-plus / max-plus programme.
    """
    n = W1.shape[0]
    rmin = np.full((k - 1, n, n), np.inf)
    rmax = np.full((k - 1, n, n), -np.inf)
    for l in range(n):
        for s in range(l):
            if reach[0, l, s]:
                rmin[0, l, s] = dist[l, s]
                rmax[0, l, s] = dist[l, s]
    for h in range(1, k - 1):
        for j in range(n):
            for l in range(j + 1, n):
                w = W1[j, l]
                if w >= tau and w > _NEG:
                    djl = dist[j, l]
                    for s in range(j):
                        if reach[h - 1, l, s]:
                            a = djl + rmin[h - 1, l, s]
                            b = djl + rmax[h - 1, l, s]
                            if a < rmin[h, j, s]:
                                rmin[h, j, s] = a
                            if b > rmax[h, j, s]:
                                rmax[h, j, s] = b
    return rmin, rmax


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
def _cubic(mu, a1, a2, a3):
    return mu * (a1 + mu * (a2 + mu * a3))


@njit(cache=True)
def _scatter_bound(S, Q, m, k, rlo, rhi):
    """Lower bound on mean * population variance of k distances, m of them known.

    Known: sum S, sum of squares Q of m distances. The k - m unknown ones sum to R in
    [rlo, rhi]. With mu = (S + R) / k, the unknown ones contribute at least
    (R - (k - m) mu)^2 / (k - m) = (m mu - S)^2 / (k - m) to the sum of squared deviations,
    so k * scatter >= mu (Q - 2 mu S + m mu^2 + (m mu - S)^2 / (k - m)), a cubic in mu that
    is minimised exactly over mu in [(S + rlo) / k, (S + rhi) / k].
    """
    c = 1.0 / (k - m)
    a1 = Q + c * S * S
    a2 = -2.0 * S * (1.0 + m * c)
    a3 = m * (1.0 + m * c)
    lo = (S + rlo) / k
    hi = (S + rhi) / k
    if hi < lo:
        hi = lo
    best = _cubic(lo, a1, a2, a3)
    g = _cubic(hi, a1, a2, a3)
    if g < best:
        best = g
    # stationary points: a1 + 2 a2 mu + 3 a3 mu^2 = 0
    disc = 4.0 * a2 * a2 - 12.0 * a3 * a1
    if disc >= 0.0 and a3 > 0.0:
        sq = math.sqrt(disc)
        for mu in ((-2.0 * a2 - sq) / (6.0 * a3), (-2.0 * a2 + sq) / (6.0 * a3)):
            if lo <= mu <= hi:
                g = _cubic(mu, a1, a2, a3)
                if g < best:
                    best = g
    best = best / k
    if best < 0.0:
        best = 0.0
    return best


@njit(cache=True)
def _better(sc, et, idx, q, top_sc, top_et, top_idx, k):
    """-1 if (sc, et, idx) ranks before entry q of the top list, 0 if equal, 1 if after."""
    if sc < top_sc[q]:
        return -1
    if sc > top_sc[q]:
        return 1
    if et > top_et[q]:
        return -1
    if et < top_et[q]:
        return 1
    for t in range(k):
        if idx[t] < top_idx[q, t]:
            return -1
        if idx[t] > top_idx[q, t]:
            return 1
    return 0


@njit(cache=True)
def _insert(top_sc, top_et, top_idx, nfill, sc, et, idx, k, top_m):
    """Insert a formation into the sorted top list (no duplicates); returns the new fill."""
    pos = nfill
    while pos > 0:
        c = _better(sc, et, idx, pos - 1, top_sc, top_et, top_idx, k)
        if c == 0:
            return nfill  # already held
        if c < 0:
            pos -= 1
        else:
            break
    if pos >= top_m:
        return nfill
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
    return nfill + 1 if nfill < top_m else nfill


@njit(cache=True)
def _evaluate(idx, W1, Wc, dist, tau, k, check_span, angles, span_limit, d, ang, buf):
    """(ok, e_t, scatter) of formation idx (increasing) as a member of T_tau."""
    et = np.inf
    for t in range(k - 1):
        if idx[t + 1] <= idx[t]:
            return False, 0.0, 0.0
        w = W1[idx[t], idx[t + 1]]
        if not (w >= tau and w > _NEG):
            return False, 0.0, 0.0
        if w < et:
            et = w
    w = Wc[idx[k - 1], idx[0]]
    if not (w >= tau and w > _NEG):
        return False, 0.0, 0.0
    if w < et:
        et = w
    if check_span:
        for t in range(k):
            ang[t] = angles[idx[t]]
        if _max_gap(ang, k, buf) >= span_limit:
            return False, 0.0, 0.0
    for t in range(k - 1):
        d[t] = dist[idx[t], idx[t + 1]]
    d[k - 1] = dist[idx[k - 1], idx[0]]
    return True, et, scatter_of(d)


@njit(cache=True)
def perimeter_range(W1, Wc, dist, reach, k, tau):
    """Smallest and largest sum of adjacent distances over k-cycles with edges >= tau.

    Min-plus / max-plus dynamic programme over the first index (O(N^3 k / 6)); entries
    from which the cycle cannot be closed (``reach``) are skipped.
    """
    n = W1.shape[0]
    pmin = np.inf
    pmax = -np.inf
    A = np.empty(n)
    B = np.empty(n)
    A2 = np.empty(n)
    B2 = np.empty(n)
    for s in range(n):
        for i in range(n):
            A[i] = np.inf
            B[i] = -np.inf
        for i in range(s + 1, n):
            w = W1[s, i]
            if w >= tau and w > _NEG and reach[k - 2, i, s]:
                A[i] = dist[s, i]
                B[i] = dist[s, i]
        for m in range(2, k):
            h = k - 1 - m
            for j in range(n):
                A2[j] = np.inf
                B2[j] = -np.inf
            for i in range(s + 1, n):
                if A[i] == np.inf:
                    continue
                a = A[i]
                b = B[i]
                for j in range(i + 1, n):
                    w = W1[i, j]
                    if w >= tau and w > _NEG and reach[h, j, s]:
                        dj = dist[i, j]
                        if a + dj < A2[j]:
                            A2[j] = a + dj
                        if b + dj > B2[j]:
                            B2[j] = b + dj
            for j in range(n):
                A[j] = A2[j]
                B[j] = B2[j]
        for j in range(s + 1, n):
            if A[j] == np.inf:
                continue
            w = Wc[j, s]
            if w >= tau and w > _NEG:
                if A[j] + dist[j, s] < pmin:
                    pmin = A[j] + dist[j, s]
                if B[j] + dist[j, s] > pmax:
                    pmax = B[j] + dist[j, s]
    return pmin, pmax


@njit(cache=True)
def guided_seeds(W1, Wc, dist, reach, k, tau, targets):
    """Members of T_tau built greedily: from every start s, repeatedly step to the allowed
    sample (forward edge >= tau, cycle still closable by ``reach``) whose distance is
    closest to a target length. One formation per (start, target); rows of -1 where the
    start has no member. Never backtracks: ``reach`` guarantees a completion exists.
    """
    n = W1.shape[0]
    nt = targets.shape[0]
    out = np.full((n * nt, k), -1, np.int64)
    for s in range(n):
        for q in range(nt):
            L = targets[q]
            row = s * nt + q
            j = s
            ok = True
            out[row, 0] = s
            for m in range(1, k):
                h = k - 1 - m
                best = -1
                bd = np.inf
                for l in range(j + 1, n):
                    w = W1[j, l]
                    if w >= tau and w > _NEG and reach[h, l, s]:
                        e = abs(dist[j, l] - L)
                        if e < bd:
                            bd = e
                            best = l
                if best < 0:
                    ok = False
                    break
                out[row, m] = best
                j = best
            if not ok:
                for m in range(k):
                    out[row, m] = -1
    return out


@njit(cache=True)
def enumerate_cycles(W1, Wc, dist, reach, k, tau, top_m, angles, check_span, span_limit,
                     cap, only_start, prune, lmin, lmax, abs_margin, arc, length, seeds, stop_after,
                     max_scans, init_sc, init_et, init_idx, init_fill, mu_lo, mu_hi,
                     maximize, et_floor, use_ranges, rmin, rmax):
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
        index tuple lexicographically ascending); the order of discovery does not matter.
    cap : int
        Store (e_t, scatter) of the first ``cap`` formations (for profiles).
    only_start : int
        If >= 0, only formations whose smallest index is ``only_start``.
    prune : bool
        Branch and bound on the scatter (:func:`_scatter_bound`): the distances still to
        come, from the current sample l back to s, sum to at least ``max(|c_s - c_l|,
        h lmin)`` and at most ``min(h lmax, boundary arc from l to s)`` (chords are shorter
        than the arcs they cut off; ``arc`` is the arc-length parameter, ``length`` the
        perimeter; valid for convex O+). Once ``top_m`` formations are held, a branch is cut when its bound
        exceeds the worst held scatter by more than ``abs_margin`` plus a relative 1e-9
        (covering floating-point rounding), so the top list is unchanged. ``count``,
        ``best_et`` and the profile arrays then cover only the visited formations.

    seeds : int array (S, k)
        Formations (increasing indices) evaluated first to start the top list (members of
        T_tau only; not counted). They only speed up the pruning.

    stop_after : int
        Stop after this many leaves (0: no limit); with 1 the result is the
        lexicographically first member of T_tau.
    max_scans : int
        Budget of candidate checks; when exceeded the search stops and ``complete`` is
        False.
    init_sc, init_et, init_idx, init_fill
        A top list to start from (``init_fill`` entries; arrays of length ``top_m``).
    mu_lo, mu_hi : float
        Leaves count only when their mean adjacent distance is in ``[mu_lo, mu_hi)``
        (used by the windowed search; pass -inf, inf otherwise).
    use_ranges : bool
        Use ``rmin``, ``rmax`` (:func:`completion_ranges`) as the exact range of the sum
        of the distances still to come in the scatter bound.
    maximize : bool
        Branch and bound for the largest e_t: only edges (and leaves) strictly above the
        best e_t found so far (initially ``et_floor``) are followed; ``best_et`` /
        ``best_et_idx`` are then the maximum (lexicographically first) above ``et_floor``.

    Returns
    -------
    count, top_sc (top_m,), top_et (top_m,), top_idx (top_m, k), nfill,
    best_et, best_et_idx (k,), out_et (cap,), out_sc (cap,), complete
    """
    n = W1.shape[0]
    idx = np.empty(k, np.int64)
    nxt = np.empty(k + 1, np.int64)
    emin = np.empty(k + 1)
    ssum = np.zeros(k + 1)
    qsum = np.zeros(k + 1)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    top_sc = np.full(top_m, np.inf)
    top_et = np.full(top_m, _NEG)
    top_idx = np.full((top_m, k), -1, np.int64)
    nfill = init_fill
    for q in range(init_fill):
        top_sc[q] = init_sc[q]
        top_et[q] = init_et[q]
        for t in range(k):
            top_idx[q, t] = init_idx[q, t]
    count = 0
    best_et = _NEG
    if maximize:
        best_et = et_floor
    best_et_idx = np.full(k, -1, np.int64)
    out_et = np.empty(cap)
    out_sc = np.empty(cap)
    s0 = 0
    s1 = n
    if only_start >= 0:
        s0 = only_start
        s1 = only_start + 1
    # seeds, polished by a local search (move one index by up to 3 while the scatter
    # drops); every formation inserted is a real member of T_tau
    cur = np.empty(k, np.int64)
    for q in range(seeds.shape[0]):
        if seeds[q, 0] < 0:
            continue
        for t in range(k):
            cur[t] = seeds[q, t]
        ok, et, sc = _evaluate(cur, W1, Wc, dist, tau, k, check_span, angles, span_limit,
                               d, ang, buf)
        if not ok:
            continue
        improved = True
        rounds = 0
        while improved and rounds < 50:
            improved = False
            rounds += 1
            for t in range(k):
                for step in (-3, -2, -1, 1, 2, 3):
                    for u in range(k):
                        idx[u] = cur[u]
                    idx[t] = cur[t] + step
                    if idx[t] < 0 or idx[t] >= n:
                        continue
                    ok2, et2, sc2 = _evaluate(idx, W1, Wc, dist, tau, k, check_span, angles,
                                              span_limit, d, ang, buf)
                    if ok2 and sc2 < sc:
                        for u in range(k):
                            cur[u] = idx[u]
                        sc = sc2
                        et = et2
                        improved = True
        nfill = _insert(top_sc, top_et, top_idx, nfill, sc, et, cur, k, top_m)
    nbins = 256
    occ = np.zeros(nbins, np.bool_)
    bin_width = 2.0 * math.pi / nbins
    bin_scale = nbins / (2.0 * math.pi)
    scans = 0
    complete = True
    for s in range(s0, s1):
        if not complete:
            break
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
                if maximize and not (et > best_et):
                    ok = False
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
                    tot = 0.0
                    for t in range(k):
                        tot += d[t]
                    mu = tot / k
                    if not (mu >= mu_lo and mu < mu_hi):
                        m -= 1
                        continue
                    if count < cap:
                        out_et[count] = et
                        out_sc[count] = sc
                    count += 1
                    if et > best_et:
                        best_et = et
                        for t in range(k):
                            best_et_idx[t] = idx[t]
                    nfill = _insert(top_sc, top_et, top_idx, nfill, sc, et, idx, k, top_m)
                    if stop_after > 0 and count >= stop_after:
                        complete = False
                        break
                m -= 1
                continue
            j = idx[m - 1]
            h = k - 1 - m
            found = -1
            l = nxt[m]
            if check_span and m <= 3 and l == j + 1:
                # entering this level: can the normals of the chosen samples together with
                # every sample that can still follow positively span? (lower bound of the
                # largest gap on 256 angle bins; a subset only has larger gaps)
                for b in range(nbins):
                    occ[b] = False
                for t in range(m):
                    occ[int(angles[idx[t]] * bin_scale) % nbins] = True
                for q in range(j + 1, n):
                    for hh in range(h + 1):
                        if reach[hh, q, s]:
                            occ[int(angles[q] * bin_scale) % nbins] = True
                            break
                first = -1
                prev = -1
                gmax = 0
                for b in range(nbins):
                    if occ[b]:
                        if first < 0:
                            first = b
                        else:
                            g = b - prev - 1
                            if g > gmax:
                                gmax = g
                        prev = b
                if first >= 0:
                    g = first + nbins - prev - 1
                    if g > gmax:
                        gmax = g
                if gmax * bin_width >= span_limit:
                    m -= 1
                    continue
            if scans > max_scans:
                complete = False
                break
            while l < n:
                scans += 1
                w = W1[j, l]
                if w >= tau and w > _NEG and reach[h, l, s]:
                    if maximize and not (w > best_et):
                        l += 1
                        continue
                    if prune and nfill == top_m:
                        dl = dist[j, l]
                        hh = k - m
                        rlo = dist[l, s]
                        if hh * lmin > rlo:
                            rlo = hh * lmin
                        rhi = (length - (arc[l] - arc[s])) * (1.0 + 1e-12)
                        if hh * lmax < rhi:
                            rhi = hh * lmax
                        if use_ranges:
                            # the remaining distances after this edge: from l back to s
                            if rmin[k - 1 - m, l, s] > rlo:
                                rlo = rmin[k - 1 - m, l, s]
                            if rmax[k - 1 - m, l, s] < rhi:
                                rhi = rmax[k - 1 - m, l, s]
                        sb = _scatter_bound(ssum[m - 1] + dl, qsum[m - 1] + dl * dl, m, k,
                                            rlo, rhi)
                        if sb * (1.0 - 1e-9) - abs_margin > top_sc[top_m - 1]:
                            l += 1
                            continue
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
                dl = dist[j, found]
                ssum[m] = ssum[m - 1] + dl
                qsum[m] = qsum[m - 1] + dl * dl
                m += 1
                if m < k:
                    nxt[m] = found + 1
    return (count, top_sc, top_et, top_idx, nfill, best_et, best_et_idx, out_et, out_sc,
            complete)
