"""Pair-table programmes of the formation search: bounds, reachability, ranges, seeds."""

from __future__ import annotations

import numpy as np

from .edge_runs import add_runs, allowed_runs, suffix_sums
from .jit import kernel
from .toplist import NEG, evaluate, moved_edges, try_move

__all__ = ["bottleneck_cycle", "completion_ranges", "edge_range", "equal_spacing_bound",
           "guided_seeds", "perimeter_bounds", "perimeter_range", "polish_et", "reachability",
           "reach_tables", "separation_conflict"]


@kernel
def equal_spacing_bound(W1, Wc, k):
    """Best e_t among the N formations of k samples spaced N/k apart (a lower bound)."""
    n = W1.shape[0]
    best = NEG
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


@kernel(readonly=True)
def bottleneck_cycle(W1, Wc, k, lower, reach_t):
    """Largest bottleneck (min edge weight) over all k-cycles ``i_1 < ... < i_k``.

    Dynamic programme over the first index s: ``P_m[j]`` = best bottleneck of a path
    ``s -> ... -> j`` with m forward hops; the cycle closes with ``Wc[j, s]``. Rows whose
    value cannot beat the incumbent are skipped (sound: the bottleneck only decreases along
    a path). Returns ``max(lower, best)``; ``lower`` must be the value of a real formation
    (or -inf). A hop i -> j only follows the runs of edges ``W1[i, j] >= lower``
    (`allowed_runs`; any other cannot beat the incumbent): O(N^2 k) times
    the allowed edges per row in the worst case. With ``reach_t`` (bool ``(k-1, N, N)``,
    ``reach[h, s, j]`` of `reachability` at ``lower``, laid out by start) a path only
    reaches the samples from which its cycle can still close with every edge >= lower (the
    others cannot beat the incumbent either); an array of another shape is not read.
    """
    n = W1.shape[0]
    best = lower
    P = np.empty(n)
    Q = np.empty(n)
    lo, hi, ptr = allowed_runs(W1, lower)
    use_r = reach_t.shape[0] == k - 1 and reach_t.shape[1] == n and reach_t.shape[2] == n
    for s in range(n - k + 1):
        for i in range(n):
            P[i] = NEG
        anyv = False
        for i in range(s + 1, n):
            if use_r and not reach_t[k - 2, s, i]:
                continue
            P[i] = W1[s, i]
            if P[i] > best:
                anyv = True
        if not anyv:
            continue
        for m in range(2, k):
            for j in range(n):
                Q[j] = NEG
            for i in range(s + m - 1, n):
                v = P[i]
                if v <= best:
                    continue
                for p in range(ptr[i], ptr[i + 1]):
                    for j in range(lo[p], hi[p] + 1):
                        c = W1[i, j]
                        if v < c:
                            c = v
                        if c > Q[j]:
                            Q[j] = c
            if use_r:
                r = reach_t[k - 1 - m, s]
                for j in range(n):
                    P[j] = Q[j] if r[j] else NEG
            else:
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


@kernel
def edge_range(W1, Wc, dist, tau):
    """Shortest and longest ``dist`` over the edges of finite weight >= tau, forward
    (``W1`` above the diagonal) and closing (``Wc`` below it); ``(inf, -inf)`` when there
    is none."""
    n = W1.shape[0]
    lo = np.inf
    hi = -np.inf
    for a in range(n):
        for b in range(a + 1, n):
            w = W1[a, b]
            if w >= tau and np.isfinite(w):
                d = dist[a, b]
                lo = min(lo, d)
                hi = max(hi, d)
        for b in range(a):
            w = Wc[a, b]
            if w >= tau and np.isfinite(w):
                d = dist[a, b]
                lo = min(lo, d)
                hi = max(hi, d)
    return lo, hi


#: Suffix sums of path counts below this are exact integers in float64 (2^52, a margin
#: under 2^53): then `reach_tables` adds a row's runs of edges by differences.
_EXACT_SUMS = 2.0 ** 52


@kernel
def reach_tables(W1, Wc, k, tau):
    """Reachability tables and the number of k-cycles with every edge weight >= tau.

    ``cnt[h, nx, s]`` (for nx > s) = number of ways to add h more samples after nx (forward
    edges >= tau) and close back to s (``Wc >= tau``); ``reach = cnt > 0``. The number of
    k-cycles is ``sum_s sum_l [W1[s, nx] >= tau] cnt[k-2, nx, s]`` (float64: exact below
    2^53). See `_reach_counts`.
    """
    return _reach_counts(W1, Wc, k, tau, _EXACT_SUMS)


@kernel
def _closing_level(Wc, tau, reach, prev):
    """Level 0: ``prev[nx, s] = 1`` and ``reach[0, nx, s]`` where the closing edge nx -> s
    is allowed."""
    n = Wc.shape[0]
    for nx in range(n):
        for s in range(nx):
            w = Wc[nx, s]
            if w >= tau and w > NEG:
                prev[nx, s] = 1
                reach[0, nx, s] = True


@kernel
def _reach_counts(W1, Wc, k, tau, exact_below):
    """`reach_tables`, adding each row's runs of allowed edges by suffix sums.

    A level's counts ``cur[j, s] = sum over allowed nx > j of prev[nx, s]``; the allowed
    nx of a row form about one run (1.2 per row for the 1 m L, 488 samples), so with the
    suffix sums ``suf[a, s] = sum_{nx >= a} prev[nx, s]`` a run a .. b adds
    ``suf[a, s] - suf[b + 1, s]``: O(N^2) per level instead of O(edges x N), 5-14x faster
    at 415-888 samples. When a level's suffix sums reach ``exact_below`` (float64 would
    round them) that level adds the edges one by one instead, in the order the counts
    were always computed in, so the tables and the count are the same either way, bit
    for bit.
    """
    n = W1.shape[0]
    reach = np.zeros((k - 1, n, n), dtype=np.bool_)
    prev = np.zeros((n, n))
    cur = np.zeros((n, n))
    col = np.empty(n)
    _closing_level(Wc, tau, reach, prev)
    lo, hi, ptr = allowed_runs(W1, tau)
    for h in range(1, k - 1):
        # the largest suffix sum, sum_{nx > s} prev[nx, s] (computed below 2^52: then
        # every partial sum is an exact integer)
        col[:] = 0.0
        for nx in range(n):
            pn = prev[nx]
            for s in range(nx):
                col[s] += pn[s]
        by_runs = col.max() < exact_below
        if by_runs:
            suffix_sums(prev)
        for j in range(n):
            row = cur[j]
            if by_runs:
                add_runs(row, j, prev, lo, hi, ptr)
            else:
                for s in range(j):
                    row[s] = 0.0
                for nx in range(j + 1, n):
                    w = W1[j, nx]
                    if w >= tau and w > NEG:
                        src = prev[nx]
                        for s in range(j):
                            row[s] += src[s]
            for s in range(j):
                reach[h, j, s] = row[s] > 0.0
        prev, cur = cur, prev
    count = 0.0
    for s in range(n):
        for nx in range(s + 1, n):
            w = W1[s, nx]
            if w >= tau and w > NEG:
                count += prev[nx, s]
    return reach, count


@kernel
def reachability(W1, Wc, k, tau):
    """The ``reach`` table of `reach_tables` alone, without the count of k-cycles.

    ``reach[h, nx, s]`` (nx > s): some h more samples after nx (forward edges >= tau)
    close back to s (``Wc >= tau``). By the runs of `_reach_counts`, each level
    counting only the reachable samples (0 or 1 each, so every sum is below N and exact
    in int32): 2-4.4x faster than OR-ing bit rows over the edges at 415-888 samples.
    """
    n = W1.shape[0]
    reach = np.zeros((k - 1, n, n), dtype=np.bool_)
    prev = np.zeros((n, n), np.int32)
    cur = np.zeros((n, n), np.int32)
    _closing_level(Wc, tau, reach, prev)
    lo, hi, ptr = allowed_runs(W1, tau)
    for h in range(1, k - 1):
        suffix_sums(prev)
        for j in range(n):
            row = cur[j]
            add_runs(row, j, prev, lo, hi, ptr)
            for s in range(j):
                r = row[s] > 0
                reach[h, j, s] = r
                row[s] = 1 if r else 0
        prev, cur = cur, prev
    return reach


@kernel
def completion_ranges(W1, dist, reach, k, tau):
    """Smallest / largest total length of the completions of a partial formation.

    ``rmin[h, nx, s]`` / ``rmax[h, nx, s]`` (nx > s, ``reach[h, nx, s]``): over all ways to
    add h more samples after nx (forward edges >= tau) and close back to s, the smallest /
    largest sum of the h + 1 distances still to come; ``rsq[h, nx, s]`` the smallest sum
    of their squares. Min-plus / max-plus programme. Returns one array ``(3, k-1, N, N)``:
    ``rmin``, ``rmax``, ``rsq``.
    """
    n = W1.shape[0]
    out = np.empty((3, k - 1, n, n))
    rmin = out[0]
    rmax = out[1]
    rsq = out[2]
    rmin[:] = np.inf
    rmax[:] = -np.inf
    rsq[:] = np.inf
    for nx in range(n):
        for s in range(nx):
            if reach[0, nx, s]:
                rmin[0, nx, s] = dist[nx, s]
                rmax[0, nx, s] = dist[nx, s]
                rsq[0, nx, s] = dist[nx, s] * dist[nx, s]
    for h in range(1, k - 1):
        for j in range(n):
            for nx in range(j + 1, n):
                w = W1[j, nx]
                if w >= tau and w > NEG:
                    djl = dist[j, nx]
                    d2 = djl * djl
                    for s in range(j):
                        if reach[h - 1, nx, s]:
                            a = djl + rmin[h - 1, nx, s]
                            b = djl + rmax[h - 1, nx, s]
                            q = d2 + rsq[h - 1, nx, s]
                            if a < rmin[h, j, s]:
                                rmin[h, j, s] = a
                            if b > rmax[h, j, s]:
                                rmax[h, j, s] = b
                            if q < rsq[h, j, s]:
                                rsq[h, j, s] = q
    return out



@kernel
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


@kernel(readonly=True)
def perimeter_range(W1, Wc, dist, k, tau):
    """Smallest and largest sum of adjacent distances (m) over k-cycles with edges >= tau.

    Min-plus / max-plus programme backwards from the closing edge, like
    `reach_tables`: ``lo[j, s]`` / ``hi[j, s]`` (s < j) are the least / largest
    total length of the ways to add h more samples after j and close back to s (inf /
    -inf when there is none); the cycle then starts with the edge ``s -> i``. The inner
    loops run over s along contiguous rows (vectorised); O(N^3 k / 6), two (N, N) planes
    per bound. ``(inf, -inf)`` when no cycle exists.
    """
    n = W1.shape[0]
    lo = np.full((n, n), np.inf)
    hi = np.full((n, n), -np.inf)
    lo2 = np.empty((n, n))
    hi2 = np.empty((n, n))
    for nx in range(n):
        for s in range(nx):
            w = Wc[nx, s]
            if w >= tau and w > NEG:
                lo[nx, s] = dist[nx, s]
                hi[nx, s] = dist[nx, s]
    for _h in range(1, k - 1):
        for j in range(n):
            a = lo2[j]
            b = hi2[j]
            for s in range(j):
                a[s] = np.inf
                b[s] = -np.inf
            for nx in range(j + 1, n):
                w = W1[j, nx]
                if w >= tau and w > NEG:
                    d = dist[j, nx]
                    pa = lo[nx]
                    pb = hi[nx]
                    for s in range(j):
                        a[s] = min(a[s], d + pa[s])
                        b[s] = max(b[s], d + pb[s])
        lo, lo2 = lo2, lo
        hi, hi2 = hi2, hi
    pmin = np.inf
    pmax = -np.inf
    for s in range(n):
        for i in range(s + 1, n):
            w = W1[s, i]
            if w >= tau and w > NEG:
                d = dist[s, i]
                if d + lo[i, s] < pmin:
                    pmin = d + lo[i, s]
                if d + hi[i, s] > pmax:
                    pmax = d + hi[i, s]
    return pmin, pmax


@kernel
def _block_tables(W1, Wc, dist, tau, B):
    """Edge tables of blocks of B consecutive samples (see `perimeter_bounds`).

    Returns ``(ok, W1b, Wcb, dlo, dhi)``: block a -> b has an edge when one of its pairs
    has weight >= tau, ``dlo`` / ``dhi`` the least / largest distance of those pairs
    (forward edges above the diagonal, closing edges below). ``ok`` False when a pair
    inside one block has such an edge (two robots of a formation in one block).
    """
    n = W1.shape[0]
    nb = (n + B - 1) // B
    W1b = np.full((nb, nb), NEG)
    Wcb = np.full((nb, nb), NEG)
    dlo = np.full((nb, nb), np.inf)
    dhi = np.full((nb, nb), -np.inf)
    for i in range(n):
        a = i // B
        for j in range(i + 1, n):
            b = j // B
            d = dist[i, j]
            w = W1[i, j]
            if w >= tau and w > NEG:
                if a == b:
                    return False, W1b, Wcb, dlo, dhi
                W1b[a, b] = max(W1b[a, b], w)
                dlo[a, b] = min(dlo[a, b], d)
                dhi[a, b] = max(dhi[a, b], d)
            w = Wc[j, i]
            if w >= tau and w > NEG:
                if a == b:
                    return False, W1b, Wcb, dlo, dhi
                Wcb[b, a] = max(Wcb[b, a], w)
                dlo[b, a] = min(dlo[b, a], dist[j, i])
                dhi[b, a] = max(dhi[b, a], dist[j, i])
    return True, W1b, Wcb, dlo, dhi


@kernel
def perimeter_bounds(W1, Wc, dist, k, tau, B):
    """Bounds of the k-cycles with edges >= tau from blocks of B consecutive samples.

    Every k-cycle of the samples maps to a k-cycle of blocks (strictly increasing: two of
    its robots in one block would need an edge inside it, and then the samples' own
    programme runs), each edge between the least and the largest distance (m) of the
    block pair's edges >= tau. So the blocks' programmes, at about 2 / B^3 of the
    samples' cost, bound:

    * ``pmin`` / ``pmax``: the least / largest perimeter (below / above
      `perimeter_range`);
    * ``xmax``: the largest shortest edge over the cycles (above it, no cycle has every
      edge that long; ``inf`` when the samples' programme ran);
    * ``ymin``: the least longest edge (below it, no cycle has every edge that short;
      ``-inf`` when the samples' programme ran).

    Returns ``(pmin, pmax, xmax, ymin)``.
    """
    ok, W1b, Wcb, dlo, dhi = _block_tables(W1, Wc, dist, tau, B)
    if not ok or B <= 1:
        pmin, pmax = perimeter_range(W1, Wc, dist, k, tau)
        return pmin, pmax, np.inf, -np.inf
    pmin = perimeter_range(W1b, Wcb, dlo, k, tau)[0]
    pmax = perimeter_range(W1b, Wcb, dhi, k, tau)[1]
    # bottleneck programmes over the block edges' lengths (missing edges -inf)
    none = np.zeros((0, 0, 0), np.bool_)
    xmax = bottleneck_cycle(dhi, dhi, k, NEG, none)
    ymin = -bottleneck_cycle(-dlo, -dlo, k, NEG, none)
    return pmin, pmax, xmax, ymin


@kernel
def guided_seeds(W1, dist, reach, k, tau, targets):
    """Members of T_tau built greedily: from every start s, repeatedly step to the allowed
    sample (forward edge >= tau, cycle still closable by ``reach``) whose distance is
    closest to a target length. One formation per (start, target); rows of -1 where the
    start has no member. Never backtracks: ``reach`` guarantees a completion exists.
    """
    n = W1.shape[0]
    nt = targets.shape[0]
    out = np.full((n * nt, k), -1, np.int64)
    lo, hi, ptr = allowed_runs(W1, tau)  # the allowed steps, in increasing order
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
                for p in range(ptr[j], ptr[j + 1]):
                    for nx in range(lo[p], hi[p] + 1):
                        if reach[h, nx, s]:
                            e = abs(dist[j, nx] - L)
                            if e < bd:
                                bd = e
                                best = nx
                if best < 0:
                    ok = False
                    break
                out[row, m] = best
                j = best
            if not ok:
                for m in range(k):
                    out[row, m] = -1
    return out



@kernel
def polish_et(seeds, pr, span_limit, k, min_sep):
    """Best e_t over immobilizing seed formations after a local search on e_t.

    Each seed (increasing indices) that is immobilizing is improved by moving one index by
    up to 16 samples while e_t grows (strictly) and the formation stays immobilizing; only
    real formations are ever evaluated, so the result is a lower bound of tau_max. ``pr``
    are the pair tables (`Pairs`). Returns (best e_t, indices (k,)); (-inf, -1s) if
    no seed is immobilizing. A move is rejected in O(1) unless both its new edges beat
    the current e_t.
    """
    best = NEG
    best_idx = np.full(k, -1, np.int64)
    cur = np.empty(k, np.int64)
    ew = np.empty(k)  # ew[t]: weight of the edge from sample t to the next (cyclic)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    for q in range(seeds.shape[0]):
        if seeds[q, 0] < 0:
            continue
        for t in range(k):
            cur[t] = seeds[q, t]
        ok, et, _ = evaluate(cur, pr, NEG, k, True, span_limit, min_sep, d, ang, buf)
        if not ok:
            continue
        for t in range(k - 1):
            ew[t] = pr.W1[cur[t], cur[t + 1]]
        ew[k - 1] = pr.Wc[cur[k - 1], cur[0]]
        improved = True
        rounds = 0
        while improved and rounds < 200:
            improved = False
            rounds += 1
            for t in range(k):
                tp = t - 1 if t > 0 else k - 1
                for step in (-16, -8, -4, -2, -1, 1, 2, 4, 8, 16):
                    # a move changes the two edges at t: e_t can only grow if both do
                    # (O(1) reject); the rest of the test is that of evaluate
                    x = cur[t] + step
                    ok2, _, _, w_in, w_out = moved_edges(cur, t, x, pr, NEG, k)
                    if not ok2 or not (w_in > et and w_out > et):
                        continue
                    et2 = min(w_in, w_out)
                    for u in range(k):
                        if u != t and u != tp and ew[u] < et2:
                            et2 = ew[u]
                    if not (et2 > et):
                        continue
                    if not try_move(cur, t, x, pr, k, min_sep, True, span_limit, ang, buf):
                        continue
                    ew[tp] = w_in
                    ew[t] = w_out
                    et = et2
                    improved = True
        if et > best:
            best = et
            for t in range(k):
                best_idx[t] = cur[t]
    return best, best_idx
