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

__all__ = ["angle_classes", "bottleneck_cycle", "completion_ranges", "enumerate_cycles",
           "equal_spacing_bound", "guided_seeds", "perimeter_range", "polish_et",
           "reach_tables", "scatter_of", "span_cycles", "span_masks", "span_pairs"]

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
def _separated(idx, m, l, dist, min_sep):
    """True if sample l is at least ``min_sep`` (m) from each of ``idx[0..m-1]``."""
    for t in range(m):
        if dist[idx[t], l] < min_sep:
            return False
    return True


@njit(cache=True)
def _evaluate(idx, W1, Wc, dist, tau, k, check_span, angles, span_limit, d, ang, buf,
              min_sep):
    """(ok, e_t, scatter) of formation idx (increasing) as a member of T_tau; members have
    every pair of samples at least ``min_sep`` (m) apart (feasible formations)."""
    et = np.inf
    for t in range(1, k):
        if not _separated(idx, t, idx[t], dist, min_sep):
            return False, 0.0, 0.0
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
def separation_conflict(dist, min_sep):
    """Can two non-adjacent robots of a formation be closer than ``min_sep``?

    True if some pair a < b closer than ``min_sep`` (m) has a sample strictly between
    them and a sample outside ``[a, b]`` each at least ``min_sep`` from both a and b: a
    necessary condition for a and b to be non-adjacent members of one formation whose
    adjacent pairs are all separated. False proves the adjacent-pair tables suffice.
    """
    n = dist.shape[0]
    for a in range(n):
        for b in range(a + 2, n):
            if dist[a, b] >= min_sep:
                continue
            inner = False
            for c in range(a + 1, b):
                if dist[a, c] >= min_sep and dist[c, b] >= min_sep:
                    inner = True
                    break
            if not inner:
                continue
            for d in range(n - (b - a + 1)):
                e = (b + 1 + d) % n
                if dist[a, e] >= min_sep and dist[e, b] >= min_sep:
                    return True
    return False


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
                     maximize, et_floor, use_ranges, rmin, rmax, min_sep):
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
                               d, ang, buf, min_sep)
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
                                              span_limit, d, ang, buf, min_sep)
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
                    if not _separated(idx, m, l, dist, min_sep):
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


# --------------------------------------------------------------------------- non-convex
#
# Span-aware search for non-monotone normals (non-convex O+). The positive-spanning test
# depends only on the set of normal angles, so a partial formation (the chosen prefix, r
# samples still to come, all with larger indices) is cut as soon as its angular gaps
# cannot be closed by r more samples:
#
# * a gap >= L (L = pi - ANGLE_TOL) of the prefix needs one more sample strictly inside
#   (two if the gap is >= 2 L, i.e. a single distinct angle); if exactly r are needed,
#   the one sample of each gap must lie within L of both ends;
# * a sample can only come from the boundary suffix (index after the last chosen one) and
#   from the samples that can still appear in a completion through edges >= tau that
#   close back to the first sample (path masks, :func:`span_masks`).
#
# Angles are handled as *classes* of equal value (a polygon edge is one class), so the
# strict "between a and b" tests are exact class-index ranges; only the "within L" bounds
# carry a margin of ``_SPAN_DELTA`` rad against rounding. The gaps of the prefix are
# computed with the same floating-point operations as the exact leaf test
# (:func:`_max_gap`), so a cut never removes a formation that the leaf test accepts.

_SPAN_DELTA = 1e-10


@njit(cache=True)
def _group_classes(val, ptr, n):
    """Mask groups (at most 63) of the angle classes: consecutive classes.

    The masks are only as sharp as the groups. Window ends fall on the angles of chosen
    samples, mostly polygon edges, whose normal can come in several float variants (an
    edge and the ends of the adjacent arcs differ by ~1e-16). So every class of a
    *heavy bucket* (classes within 1e-9 rad holding >= N / 31 samples together) is a group
    of its own, and runs of the other classes are merged up to about N / 31 samples
    (larger runs if the groups would exceed 63).
    """
    C = val.shape[0]
    tol = 1e-9
    bucket = np.zeros(C, np.int64)
    bcount = np.zeros(C, np.int64)
    nb = 0
    for c in range(C):
        if c > 0 and val[c] - val[c - 1] < tol:
            bucket[c] = bucket[c - 1]
        else:
            bucket[c] = nb
            nb += 1
        bcount[bucket[c]] += ptr[c + 1] - ptr[c]
    group = np.zeros(C, np.int64)
    target = (n + 30) // 31
    for attempt in range(40):
        solo_target = target if attempt < 20 else n + 1  # give up solo classes late
        g = 0
        cnt = 0
        open_run = False
        for c in range(C):
            sz = ptr[c + 1] - ptr[c]
            solo = bcount[bucket[c]] >= solo_target
            if solo:
                if open_run:
                    g += 1
                group[c] = g
                g += 1
                open_run = False
                cnt = 0
            else:
                if open_run and cnt >= target:
                    g += 1
                    cnt = 0
                group[c] = g
                cnt += sz
                open_run = True
        total = g + 1 if open_run else g
        if total <= 63:
            break
        target *= 2
    return group


@njit(cache=True)
def angle_classes(angles, span_limit):
    """Classes of equal normal angle and the tables of the span pruning.

    Parameters
    ----------
    angles : float array (N,)
        Normal angles in ``[0, 2 pi)``.
    span_limit : float
        L (rad): a formation is immobilizing iff every gap is < L.

    Returns
    -------
    val : float array (C,)
        Distinct angles, increasing.
    cls : int array (N,)
        Class of each sample.
    ptr, items : int arrays (C + 1,), (N,)
        Samples of class c are ``items[ptr[c]:ptr[c + 1]]`` (increasing indices).
    sparse : int array (Lv, 2 C)
        ``sparse[q, c]`` = largest sample index in classes ``c .. c + 2^q - 1`` of the
        doubled (cyclic) class sequence.
    lg : int array (2 C + 1,)
        ``floor(log2(x))``.
    up, dn : int arrays (C,)
        Number of classes counter-clockwise after (clockwise before) class c whose angular
        offset from c is < ``L + _SPAN_DELTA``.
    group : int array (C,)
        Mask bit (0..62) of each class, see :func:`_group_classes`.
    bits : uint64 array (N,)
        ``1 << group[cls]`` of each sample.
    """
    n = angles.shape[0]
    two_pi = 2.0 * math.pi
    order = np.argsort(angles, kind="mergesort")
    cls = np.empty(n, np.int64)
    C = 0
    for u in range(n):
        i = order[u]
        if u == 0 or angles[i] != angles[order[u - 1]]:
            C += 1
        cls[i] = C - 1
    val = np.empty(C)
    ptr = np.zeros(C + 1, np.int64)
    for i in range(n):
        val[cls[i]] = angles[i]
        ptr[cls[i] + 1] += 1
    for c in range(C):
        ptr[c + 1] += ptr[c]
    fill = ptr[:C].copy()
    items = np.empty(n, np.int64)
    for i in range(n):
        c = cls[i]
        items[fill[c]] = i
        fill[c] += 1
    m2 = 2 * C
    lg = np.zeros(m2 + 1, np.int64)
    for x in range(2, m2 + 1):
        lg[x] = lg[x // 2] + 1
    levels = lg[m2] + 1
    sparse = np.full((levels, m2), -1, np.int64)
    for c in range(C):
        sparse[0, c] = items[ptr[c + 1] - 1]
        sparse[0, c + C] = items[ptr[c + 1] - 1]
    for q in range(1, levels):
        half = 1 << (q - 1)
        for c in range(m2 - (1 << q) + 1):
            x = sparse[q - 1, c]
            y = sparse[q - 1, c + half]
            sparse[q, c] = x if x > y else y
    lim = span_limit + _SPAN_DELTA
    up = np.zeros(C, np.int64)
    dn = np.zeros(C, np.int64)
    for c in range(C):
        u = 0
        while u < C - 1:
            c2 = c + u + 1
            off = val[c2 - C] + two_pi - val[c] if c2 >= C else val[c2] - val[c]
            if off < lim:
                u += 1
            else:
                break
        up[c] = u
        u = 0
        while u < C - 1:
            c2 = c - u - 1
            off = val[c] - (val[c2 + C] - two_pi) if c2 < 0 else val[c] - val[c2]
            if off < lim:
                u += 1
            else:
                break
        dn[c] = u
    group = _group_classes(val, ptr, n)
    bits = np.empty(n, np.uint64)
    for i in range(n):
        bits[i] = np.uint64(1) << np.uint64(group[cls[i]])
    return val, cls, ptr, items, sparse, lg, up, dn, group, bits


@njit(cache=True)
def span_masks(W1, reach, k, tau, bits):
    """Angle groups (bits, :func:`angle_classes`) of the samples that can complete a
    partial formation.

    ``M[h, s, l]`` (l > s) = union, over every way to add h more samples after l (forward
    edges >= tau, closing back to s as in ``reach``), of the groups of those h samples;
    ``M[0] = 0``. O(k N^3 / 6). (Layout ``[h, s, l]``: the search scans l.)
    """
    n = W1.shape[0]
    Mt = np.zeros((k - 1, n, n), np.uint64)
    for h in range(1, k - 1):
        for l in range(n):
            for q in range(l + 1, n):
                w = W1[l, q]
                if not (w >= tau and w > _NEG):
                    continue
                bq = bits[q]
                for s in range(l):
                    if reach[h - 1, q, s]:
                        Mt[h, l, s] |= bq | Mt[h - 1, q, s]
    M = np.empty((k - 1, n, n), np.uint64)
    for h in range(k - 1):
        for l in range(n):
            for s in range(n):
                M[h, s, l] = Mt[h, l, s]
    return M


@njit(cache=True)
def _first_above(v, x):
    """Smallest i with v[i] > x (len(v) if none); v increasing."""
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _first_at_least(v, x):
    """Smallest i with v[i] >= x (len(v) if none); v increasing."""
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _dist_window(k, m, ssum, dmn, dmx, lmin, sigma, abs_margin):
    """Range [dlo, dhi] of the next adjacent distance of a formation with scatter <= sigma
    whose first m - 1 distances (sum ssum, min dmn, max dmx) are known (m >= 2).

    scatter = mu * sum (d_i - mu)^2 / k <= sigma gives |d_i - mu| <= delta(mu) =
    sqrt(k sigma / mu) for every distance, and delta decreases with mu, so with a lower
    bound mu_lo of mu (mean >= ssum / k, >= lmin, >= dmx - delta) all distances lie in
    [dmx - 2 delta, dmn + 2 delta]. Margins cover rounding. Returns (ok, dlo, dhi); ok is
    False when no lower bound of mu is available.
    """
    sig = sigma * (1.0 + 1e-9) + abs_margin
    mu = ssum / k
    if lmin > mu:
        mu = lmin
    if not (mu > 0.0) or not (sig < np.inf):
        return False, 0.0, 0.0
    delta = math.sqrt(k * sig / mu)
    if dmx - delta > mu:
        mu = dmx - delta
        delta = math.sqrt(k * sig / mu)
    delta = delta * (1.0 + 1e-9)
    pad = 1e-12 * (dmx + 1.0)
    return True, dmx - 2.0 * delta - pad, dmn + 2.0 * delta + pad


_PAIR_GROUPS = 16


@njit(cache=True)
def span_pairs(W1, reach, tau, group, cls):
    """Joint groups of the last two samples of the completions (for r = 2 remaining).

    Coarse groups ``g16 = group * 16 // G`` (G = number of groups, consecutive classes).
    ``J[s, l, a]`` (l > s) has bit b iff some completion ``l -> q1 -> q2 -> s`` (forward
    edges >= tau, closing edge >= tau) has q1 in coarse group a and q2 in coarse group b.
    Returns ``(J (N, N, 16) uint16, g16 of each class (C,), ext (16, 2))`` with ``ext``
    the first / last class of each coarse group (-1 if empty). O(N^3 / 3).
    """
    n = W1.shape[0]
    G = 0
    for c in range(group.shape[0]):
        if group[c] + 1 > G:
            G = group[c] + 1
    g16c = np.empty(group.shape[0], np.int64)
    ext = np.full((_PAIR_GROUPS, 2), -1, np.int64)
    for c in range(group.shape[0]):
        g16c[c] = (group[c] * _PAIR_GROUPS) // G
        if ext[g16c[c], 0] < 0:
            ext[g16c[c], 0] = c
        ext[g16c[c], 1] = c
    b16 = np.empty(n, np.uint16)
    g16 = np.empty(n, np.int64)
    for i in range(n):
        g16[i] = g16c[cls[i]]
        b16[i] = np.uint16(1 << g16[i])
    # last-sample groups: M1[s, q1] = groups of q2 > q1 with W1[q1, q2], Wc[q2, s] >= tau
    M1 = np.zeros((n, n), np.uint16)
    for q1 in range(n):
        for q2 in range(q1 + 1, n):
            w = W1[q1, q2]
            if not (w >= tau and w > _NEG):
                continue
            bb = b16[q2]
            for s_ in range(q1):
                if reach[0, q2, s_]:
                    M1[s_, q1] |= bb
    J = np.zeros((n, n, _PAIR_GROUPS), np.uint16)
    for l in range(n):
        for q1 in range(l + 1, n):
            w = W1[l, q1]
            if not (w >= tau and w > _NEG):
                continue
            a = g16[q1]
            for s_ in range(l):
                if reach[1, q1, s_]:
                    J[s_, l, a] |= M1[s_, q1]
    return J, g16c, ext


@njit(cache=True)
def _mask16(c0, c1, C, g16c):
    """16-bit mask of the coarse groups of classes c0..c1 (doubled indices)."""
    if c1 < c0:
        return 0
    if c0 >= C:
        c0 -= C
        c1 -= C
    if c1 - c0 + 1 >= C:
        return 0xFFFF
    a = g16c[c0]
    if c1 < C:
        b = g16c[c1]
        return ((1 << (b - a + 1)) - 1) << a
    b = g16c[c1 - C]
    last = g16c[C - 1]
    return ((((1 << (last - a + 1)) - 1) << a) | ((1 << (b + 1)) - 1)) & 0xFFFF


@njit(cache=True)
def _pair_hit(J, X, Y):
    """Some (a in X, b in Y) with bit b of J[a] (16-bit group masks)."""
    for a in range(_PAIR_GROUPS):
        if (X >> a) & 1:
            if (np.int64(J[a]) & Y) != 0:
                return True
    return False


@njit(cache=True)
def _ext_in(ext, g, w0, w1, C, want_max):
    """Largest (want_max) or smallest class of coarse group g inside the doubled class
    range [w0, w1]; -1 if none."""
    best = -1
    for sh in range(2):
        lo = ext[g, 0] + sh * C
        hi = ext[g, 1] + sh * C
        if lo < w0:
            lo = w0
        if hi > w1:
            hi = w1
        if lo <= hi:
            if want_max:
                if hi > best:
                    best = hi
            elif best < 0 or lo < best:
                best = lo
    return best


@njit(cache=True)
def _pair_split_hit(J, mA, mB, A0, A1, B0, B1, ext, up, C):
    """Two completion samples closing one gap between them: the first (in angle) within L
    after its start (window A), the last within L before its end (window B), and the two
    within L of each other; either may come first in boundary order."""
    for order in range(2):
        X = mA if order == 0 else mB
        Y = mB if order == 0 else mA
        for a in range(_PAIR_GROUPS):
            if not ((X >> a) & 1):
                continue
            row = np.int64(J[a]) & Y
            if row == 0:
                continue
            for b in range(_PAIR_GROUPS):
                if not ((row >> b) & 1):
                    continue
                ga = a if order == 0 else b  # group of the sample in A
                gb = b if order == 0 else a  # group of the sample in B
                x1 = _ext_in(ext, ga, A0, A1, C, True)
                y0 = _ext_in(ext, gb, B0, B1, C, False)
                if x1 < 0 or y0 < 0:
                    continue
                if y0 <= x1 or y0 <= x1 + up[x1 % C]:
                    return True
    return False


@njit(cache=True)
def _pair_ok(J, gw, gc, gn, ng, ext, up, C):
    """Joint test of the last two samples: ``ng`` large gaps with needs ``gn``, 16-bit
    window masks ``gw[t] = (A, B, I)`` and class ranges ``gc[t]`` (:func:`_windows`)."""
    if ng == 1 and gn[0] == 1:
        I = gw[0, 2]
        if _pair_hit(J, I, 0xFFFF) or _pair_hit(J, 0xFFFF, I):
            return True
        return _pair_split_hit(J, gw[0, 0], gw[0, 1], gc[0, 0, 0], gc[0, 0, 1], gc[0, 1, 0],
                               gc[0, 1, 1], ext, up, C)
    if ng == 1:  # one gap needing both samples
        return _pair_split_hit(J, gw[0, 0], gw[0, 1], gc[0, 0, 0], gc[0, 0, 1], gc[0, 1, 0],
                               gc[0, 1, 1], ext, up, C)
    X, Y = gw[0, 2], gw[1, 2]  # two gaps, one sample each
    return _pair_hit(J, X, Y) or _pair_hit(J, Y, X)


@njit(cache=True, inline="always")
def _gap_need(g, L):
    if g < L:
        return 0
    if g < 2.0 * L + _SPAN_DELTA:
        return 1
    return 2


@njit(cache=True, inline="always")
def _windows(ca, cb, C, up, dn, out):
    """Class ranges (doubled indices) for closing the gap from class ca to class cb
    (counter-clockwise): ``out[0]`` within L after ca, ``out[1]`` within L before cb (any
    filling of the gap has its first sample in the one and its last in the other),
    ``out[2]`` both (where a single sample must lie when it alone closes the gap)."""
    cbd = cb if cb > ca else cb + C
    c0 = ca + 1
    c1 = cbd - 1
    hi = ca + up[ca]
    lo = cbd - dn[cb]
    out[0, 0] = c0
    out[0, 1] = c1 if c1 < hi else hi
    out[1, 0] = c0 if c0 > lo else lo
    out[1, 1] = c1
    out[2, 0] = out[1, 0]
    out[2, 1] = out[0, 1]


@njit(cache=True)
def _range_ok(c0, c1, q0, C, sparse, lg, group, pm):
    """Some sample of classes c0..c1 (doubled indices) has index >= q0 and its group is
    in the path mask pm."""
    if c1 < c0:
        return False
    if c0 >= C:
        c0 -= C
        c1 -= C
    if c1 - c0 + 1 >= C:
        c0 = 0
        c1 = C - 1
    # groups of the range (consecutive, cyclic)
    g0 = group[c0]
    if c1 < C:
        g1 = group[c1]
        ln = g1 - g0 + 1
        gm = ((np.uint64(1) << np.uint64(ln)) - np.uint64(1)) << np.uint64(g0)
    else:
        g1 = group[c1 - C]
        ln = group[C - 1] - g0 + 1
        gm = ((np.uint64(1) << np.uint64(ln)) - np.uint64(1)) << np.uint64(g0)
        gm |= (np.uint64(1) << np.uint64(g1 + 1)) - np.uint64(1)
    if (gm & pm) == np.uint64(0):
        return False
    q = lg[c1 - c0 + 1]
    x = sparse[q, c0]
    y = sparse[q, c1 - (1 << q) + 1]
    if y > x:
        x = y
    return x >= q0


@njit(cache=True)
def _prefix_gaps(sv, sc, m, L, C, up, dn, gaps, needs, wins):
    """Gaps of the sorted prefix angles ``sv[:m]`` (classes ``sc[:m]``), their needs and
    window ranges (``wins[t]``, see :func:`_windows`). Returns the total need."""
    need = 0
    for t in range(m):
        if t < m - 1:
            g = sv[t + 1] - sv[t]
            cb = sc[t + 1]
        else:
            g = sv[0] + 2.0 * math.pi - sv[m - 1]
            cb = sc[0]
        gaps[t] = g
        nd = _gap_need(g, L)
        needs[t] = nd
        need += nd
        if nd > 0:
            _windows(sc[t], cb, C, up, dn, wins[t])
    return need


@njit(cache=True)
def _split_ok(x, cx, m, sv, sc, gaps, needs, need0, wins, r, q0, L, C, up, dn, sparse,
              lg, group, pm, tmp, use_pairs, Jrow, g16c, ext, gw, gc, gn):
    """Span test of the prefix plus one sample (angle x, class cx) with r more samples
    of index >= q0 from the path mask pm. Equivalent to the prefix test on the merged
    sorted angles; uses the prefix's gaps / windows."""
    two_pi = 2.0 * math.pi
    t = m - 1
    for u in range(m):
        if x < sv[u]:
            t = u - 1
            break
    # the prefix gap tg that x splits into (a1 -> x) and (x -> b2), same operations as
    # the sort-based leaf test
    if t == -1:
        tg = m - 1
        g1 = x + two_pi - sv[m - 1]
        g2 = sv[0] - x
        ca, cb = sc[m - 1], sc[0]
    elif t == m - 1:
        tg = m - 1
        g1 = x - sv[m - 1]
        g2 = sv[0] + two_pi - x
        ca, cb = sc[m - 1], sc[0]
    else:
        tg = t
        g1 = x - sv[t]
        g2 = sv[t + 1] - x
        ca, cb = sc[t], sc[t + 1]
    n1 = _gap_need(g1, L)
    n2 = _gap_need(g2, L)
    need = need0 - needs[tg] + n1 + n2
    if need > r:
        return False
    if need == 0:
        return True
    forced = need == r
    pairs = use_pairs and r == 2
    ng = 0
    for u in range(m):
        if u == tg or needs[u] == 0:
            continue
        if not _gap_ok(wins[u], needs[u], forced, q0, C, sparse, lg, group, pm):
            return False
        if pairs:
            for v in range(3):
                gw[ng, v] = _mask16(wins[u, v, 0], wins[u, v, 1], C, g16c)
                gc[ng, v, 0] = wins[u, v, 0]
                gc[ng, v, 1] = wins[u, v, 1]
            gn[ng] = needs[u]
            ng += 1
    if n1 > 0:
        _windows(ca, cx, C, up, dn, tmp)
        if not _gap_ok(tmp, n1, forced, q0, C, sparse, lg, group, pm):
            return False
        if pairs:
            for v in range(3):
                gw[ng, v] = _mask16(tmp[v, 0], tmp[v, 1], C, g16c)
                gc[ng, v, 0] = tmp[v, 0]
                gc[ng, v, 1] = tmp[v, 1]
            gn[ng] = n1
            ng += 1
    if n2 > 0:
        _windows(cx, cb, C, up, dn, tmp)
        if not _gap_ok(tmp, n2, forced, q0, C, sparse, lg, group, pm):
            return False
        if pairs:
            for v in range(3):
                gw[ng, v] = _mask16(tmp[v, 0], tmp[v, 1], C, g16c)
                gc[ng, v, 0] = tmp[v, 0]
                gc[ng, v, 1] = tmp[v, 1]
            gn[ng] = n2
            ng += 1
    if pairs and not _pair_ok(Jrow, gw, gc, gn, ng, ext, up, C):
        return False
    return True


@njit(cache=True)
def _gap_ok(w, nd, forced, q0, C, sparse, lg, group, pm):
    """A large gap with windows w (:func:`_windows`) and need nd can be closed: one
    sample in both windows when it gets exactly one (forced, nd 1), else samples in each."""
    if forced and nd == 1:
        return _range_ok(w[2, 0], w[2, 1], q0, C, sparse, lg, group, pm)
    if not _range_ok(w[0, 0], w[0, 1], q0, C, sparse, lg, group, pm):
        return False
    return _range_ok(w[1, 0], w[1, 1], q0, C, sparse, lg, group, pm)


@njit(cache=True)
def _insert_sorted(sv, sc, m, x, cx, dv, dc):
    """dv/dc[:m + 1] = sv/sc[:m] with (x, cx) inserted in angle order."""
    u = 0
    placed = False
    for t in range(m):
        if not placed and x < sv[t]:
            dv[u] = x
            dc[u] = cx
            u += 1
            placed = True
        dv[u] = sv[t]
        dc[u] = sc[t]
        u += 1
    if not placed:
        dv[u] = x
        dc[u] = cx


@njit(cache=True)
def _build_level(m, idx, k, s, W1, reach_t, tau, angles, cls, L, sv, sc, C, ptr, items,
                 sparse, lg, up, dn, group, M, maximize, best_et, cand, mark, stamp, gaps,
                 needs, wins, tmp, use_d, dlo, dhi, dist, dord, dsort, use_pairs, J, g16c,
                 ext, gw, gc, gn):
    """Candidates (increasing indices) for position m of the formation; returns
    (count, scans). Scratch: ``mark`` (N,), ``stamp`` (1,) to drop duplicates; ``gaps``,
    ``needs`` (k,), ``wins`` (k, 3, 2), ``tmp`` (3, 2). With ``use_d`` only samples at a
    distance in ``[dlo, dhi]`` from the last one are candidates (gathered from ``dord`` /
    ``dsort``: each row's samples sorted by distance)."""
    n = W1.shape[0]
    j = idx[m - 1]
    h = k - 1 - m
    r = k - m
    scans = 0
    svr = sv[m - 1]
    scr = sc[m - 1]
    need = _prefix_gaps(svr, scr, m, L, C, up, dn, gaps, needs, wins)
    if need > r:
        return 0, 0
    c = 0
    forced = need == r
    if forced:
        # every remaining sample must close a gap: gather the window classes only
        stamp[0] += 1
        st = stamp[0]
        for t in range(m):
            for part in range(needs[t]):
                # one sample: the intersection window; two: one in each window
                w_ = 2 if needs[t] == 1 else part
                c0 = wins[t, w_, 0]
                c1 = wins[t, w_, 1]
                for cc in range(c0, c1 + 1):
                    cl = cc % C
                    p0 = ptr[cl]
                    p1 = ptr[cl + 1]
                    if items[p1 - 1] <= j:
                        continue
                    lo_i, hi_i = p0, p1
                    while lo_i < hi_i:
                        mid = (lo_i + hi_i) // 2
                        if items[mid] <= j:
                            lo_i = mid + 1
                        else:
                            hi_i = mid
                    for q in range(lo_i, p1):
                        it = items[q]
                        if mark[it] != st:
                            mark[it] = st
                            cand[m, c] = it
                            c += 1
        if c > 1:
            cand[m, :c] = np.sort(cand[m, :c])
        ncheck = c
        listed = True
    elif use_d:
        p0 = _first_at_least(dsort[j], dlo)
        p1 = _first_above(dsort[j], dhi)
        for q in range(p0, p1):
            it = dord[j, q]
            if it > j:
                cand[m, c] = it
                c += 1
        if c > 1:
            cand[m, :c] = np.sort(cand[m, :c])
        ncheck = c
        listed = True
    else:
        ncheck = n - j - 1
        listed = False
    u = 0
    for q in range(ncheck):
        l = cand[m, q] if listed else j + 1 + q
        scans += 1
        if use_d:
            dj = dist[j, l]
            if not (dj >= dlo and dj <= dhi):
                continue
        w = W1[j, l]
        if not (w >= tau and w > _NEG and reach_t[h, s, l]):
            continue
        if maximize and not (w > best_et):
            continue
        if m < k - 1:
            if not _split_ok(angles[l], cls[l], m, svr, scr, gaps, needs, need, wins,
                             r - 1, l + 1, L, C, up, dn, sparse, lg, group, M[r - 1, s, l],
                             tmp, use_pairs, J[s, l], g16c, ext, gw, gc, gn):
                continue
        cand[m, u] = l
        u += 1
    return u, scans


@njit(cache=True)
def span_cycles(W1, Wc, dist, reach_t, M, k, tau, top_m, angles, span_limit, cls, C, ptr,
                items, sparse, lg, up, dn, group, dord, dsort, use_pairs, J, g16c, ext,
                cap, prune, lmin, lmax, abs_margin, arc, length, seeds, stop_after,
                max_scans, init_sc, init_et, init_idx, init_fill, maximize, et_floor,
                use_ranges, rmin, rmax, min_sep):
    """Enumerate the immobilizing k-cycles with every edge weight >= tau (non-convex O+).

    Same contract as :func:`enumerate_cycles` with ``check_span`` (the leaf test is the
    exact :func:`_max_gap` test, so the result equals exhaustive enumeration), plus span
    pruning of prefixes (see the section comment).

    Parameters
    ----------
    reach_t : bool array (k-1, N, N)
        ``reach_t[h, s, l] = reach[h, l, s]`` of :func:`reach_tables` (scan-friendly).
    M : uint64 array (k-1, N, N)
        Path masks of :func:`span_masks` at the same tau.
    cls, C, ptr, items, sparse, lg, up, dn, group
        Angle classes of :func:`angle_classes`.
    dord, dsort : (N, N)
        Each row's sample indices sorted by distance, and the sorted distances: with
        ``prune``, candidates are gathered from the distance window of
        :func:`_dist_window`.
    use_pairs, J, g16c, ext
        Joint table of the last two samples (:func:`span_pairs`).

    Other parameters as in :func:`enumerate_cycles` (no ``only_start`` / ``mu`` cells).
    Candidates of a level are visited in increasing index order, so the depth-first order
    is lexicographic: with ``stop_after`` 1 the result is the lexicographically first
    member, and in ``maximize`` mode ``best_et_idx`` is the lexicographically first
    formation attaining the maximum.

    Returns
    -------
    count, top_sc, top_et, top_idx, nfill, best_et, best_et_idx, out_et, out_sc,
    complete, scans (int), level_nodes (k,), level_scans (k,)
        The last two are diagnostics: nodes entered and candidates checked per level.
    """
    n = W1.shape[0]
    L = span_limit
    idx = np.empty(k, np.int64)
    emin = np.empty(k + 1)
    ssum = np.zeros(k + 1)
    qsum = np.zeros(k + 1)
    dmn = np.full(k + 1, np.inf)
    dmx = np.full(k + 1, -np.inf)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    sv = np.empty((k, k + 1))
    scl = np.empty((k, k + 1), np.int64)
    wins = np.zeros((k, 3, 2), np.int64)
    tmp = np.zeros((3, 2), np.int64)
    gw = np.zeros((k + 1, 3), np.int64)
    gc = np.zeros((k + 1, 3, 2), np.int64)
    gn = np.zeros(k + 1, np.int64)
    cand = np.empty((k, n), np.int64)
    gaps = np.empty(k)
    needs = np.zeros(k, np.int64)
    mark = np.full(n, -1, np.int64)
    stamp = np.zeros(1, np.int64)
    ncand = np.zeros(k, np.int64)
    ptrs = np.zeros(k, np.int64)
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
    # seeds, polished by a local search on the scatter (as in enumerate_cycles)
    cur = np.empty(k, np.int64)
    for q in range(seeds.shape[0]):
        if seeds[q, 0] < 0:
            continue
        for t in range(k):
            cur[t] = seeds[q, t]
        ok, et, sc = _evaluate(cur, W1, Wc, dist, tau, k, True, angles, L, d, ang, buf, min_sep)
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
                    ok2, et2, sc2 = _evaluate(idx, W1, Wc, dist, tau, k, True, angles, L,
                                              d, ang, buf, min_sep)
                    if ok2 and sc2 < sc:
                        for u in range(k):
                            cur[u] = idx[u]
                        sc = sc2
                        et = et2
                        improved = True
        nfill = _insert(top_sc, top_et, top_idx, nfill, sc, et, cur, k, top_m)
    scans = 0
    level_scans = np.zeros(k, np.int64)
    level_nodes = np.zeros(k, np.int64)
    complete = True
    for s in range(n):
        if not complete:
            break
        idx[0] = s
        emin[0] = np.inf
        sv[0, 0] = angles[s]
        scl[0, 0] = cls[s]
        m = 1
        c, sc_ = _build_level(1, idx, k, s, W1, reach_t, tau, angles, cls, L, sv, scl, C,
                              ptr, items, sparse, lg, up, dn, group, M, maximize,
                              best_et, cand, mark, stamp, gaps, needs, wins, tmp, False,
                              0.0, 0.0, dist, dord, dsort, use_pairs, J, g16c, ext, gw, gc,
                              gn)
        scans += sc_
        level_scans[1] += sc_
        level_nodes[1] += 1
        ncand[1] = c
        ptrs[1] = 0
        while m >= 1:
            if ptrs[m] >= ncand[m]:
                m -= 1
                continue
            if scans > max_scans:
                complete = False
                break
            l = cand[m, ptrs[m]]
            ptrs[m] += 1
            j = idx[m - 1]
            w = W1[j, l]
            if maximize and not (w > best_et):
                continue
            if not _separated(idx, m, l, dist, min_sep):
                continue
            dl = dist[j, l]
            if prune and nfill == top_m:
                hh = k - m
                rlo = dist[l, s]
                if hh * lmin > rlo:
                    rlo = hh * lmin
                rhi = (length - (arc[l] - arc[s])) * (1.0 + 1e-12)
                if hh * lmax < rhi:
                    rhi = hh * lmax
                if use_ranges:
                    if rmin[k - 1 - m, l, s] > rlo:
                        rlo = rmin[k - 1 - m, l, s]
                    if rmax[k - 1 - m, l, s] < rhi:
                        rhi = rmax[k - 1 - m, l, s]
                sb = _scatter_bound(ssum[m - 1] + dl, qsum[m - 1] + dl * dl, m, k, rlo,
                                    rhi)
                if sb * (1.0 - 1e-9) - abs_margin > top_sc[top_m - 1]:
                    continue
            if m == k - 1:
                # leaf
                et = emin[m - 1]
                if w < et:
                    et = w
                wc = Wc[l, s]
                if wc < et:
                    et = wc
                if maximize and not (et > best_et):
                    continue
                idx[k - 1] = l
                for t in range(k):
                    ang[t] = angles[idx[t]]
                if _max_gap(ang, k, buf) >= L:
                    continue
                for t in range(k - 1):
                    d[t] = dist[idx[t], idx[t + 1]]
                d[k - 1] = dist[l, s]
                sc = scatter_of(d)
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
                continue
            idx[m] = l
            e0 = emin[m - 1]
            emin[m] = w if w < e0 else e0
            ssum[m] = ssum[m - 1] + dl
            qsum[m] = qsum[m - 1] + dl * dl
            dmn[m] = dl if dl < dmn[m - 1] else dmn[m - 1]
            dmx[m] = dl if dl > dmx[m - 1] else dmx[m - 1]
            _insert_sorted(sv[m - 1], scl[m - 1], m, angles[l], cls[l], sv[m], scl[m])
            m += 1
            use_d = False
            dlo = 0.0
            dhi = 0.0
            if prune and nfill == top_m:
                use_d, dlo, dhi = _dist_window(k, m, ssum[m - 1], dmn[m - 1], dmx[m - 1],
                                               lmin, top_sc[top_m - 1], abs_margin)
            c, sc_ = _build_level(m, idx, k, s, W1, reach_t, tau, angles, cls, L, sv, scl, C,
                                  ptr, items, sparse, lg, up, dn, group, M, maximize,
                                  best_et, cand, mark, stamp, gaps, needs, wins, tmp, use_d, dlo,
                                  dhi, dist, dord, dsort, use_pairs, J, g16c, ext,
                                  gw, gc, gn)
            scans += sc_
            level_scans[m] += sc_
            level_nodes[m] += 1
            ncand[m] = c
            ptrs[m] = 0
    return (count, top_sc, top_et, top_idx, nfill, best_et, best_et_idx, out_et, out_sc,
            complete, scans, level_nodes, level_scans)


@njit(cache=True)
def polish_et(seeds, W1, Wc, dist, angles, span_limit, k, min_sep):
    """Best e_t over immobilizing seed formations after a local search on e_t.

    Each seed (increasing indices) that is immobilizing is improved by moving one index by
    up to 16 samples while e_t grows (strictly) and the formation stays immobilizing; only
    real formations are ever evaluated, so the result is a lower bound of tau_max.
    Returns (best e_t, indices (k,)); (-inf, -1s) if no seed is immobilizing.
    """
    n = W1.shape[0]
    best = _NEG
    best_idx = np.full(k, -1, np.int64)
    cur = np.empty(k, np.int64)
    tr = np.empty(k, np.int64)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    for q in range(seeds.shape[0]):
        if seeds[q, 0] < 0:
            continue
        for t in range(k):
            cur[t] = seeds[q, t]
        ok, et, _ = _evaluate(cur, W1, Wc, dist, _NEG, k, True, angles, span_limit, d, ang,
                              buf, min_sep)
        if not ok:
            continue
        improved = True
        rounds = 0
        while improved and rounds < 200:
            improved = False
            rounds += 1
            for t in range(k):
                for step in (-16, -8, -4, -2, -1, 1, 2, 4, 8, 16):
                    for u in range(k):
                        tr[u] = cur[u]
                    tr[t] = cur[t] + step
                    if tr[t] < 0 or tr[t] >= n:
                        continue
                    ok2, et2, _ = _evaluate(tr, W1, Wc, dist, _NEG, k, True, angles,
                                            span_limit, d, ang, buf, min_sep)
                    if ok2 and et2 > et:
                        for u in range(k):
                            cur[u] = tr[u]
                        et = et2
                        improved = True
        if et > best:
            best = et
            for t in range(k):
                best_idx[t] = cur[t]
    return best, best_idx
