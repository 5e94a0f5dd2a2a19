"""The members of T_tau for three robots, by bit rows (non-convex O+).

With k = 3 every pair of robots is adjacent, so a member ``i < j < l`` needs three
edges >= tau and normals whose three angular gaps are all below the span limit L. For a fixed
pair (i, j) the third normals that pass are up to three runs of the samples sorted by
angle (below both angles, between them, above both), and the bounds of each run follow
from one of the two angles alone. With the edge rows laid out in that angle order, the
members of a pair are then an AND of a few words: the count needs no leaf-by-leaf search,
and only the leaves that may enter the top list are evaluated.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .jit import kernel
from .params import Triangles
from .span_tables import first_above, first_at_least
from .toplist import NEG, insert_top, lex_less, scatter_of

__all__ = ["BEST", "COUNT", "RANK", "triangles"]


@intrinsic
def _popcount(_typingctx, _x):
    """Number of set bits of a uint64 (LLVM ``ctpop``)."""
    sig = types.uint64(types.uint64)

    def codegen(_context, builder, _signature, args):
        return builder.ctpop(args[0])

    return sig, codegen


@intrinsic
def _lowest_bit(_typingctx, _x):
    """Index of the lowest set bit of a non-zero uint64 (LLVM ``cttz``)."""
    sig = types.uint64(types.uint64)

    def codegen(_context, builder, _signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 0))

    return sig, codegen


@kernel
def _suffix_start(v, x, wrap, lim):
    """First rank r with ``x - v[r] < lim`` (``wrap``: ``(x + 2 pi) - v[r] < lim``).

    Both sides fall as r grows (v increasing, rounding monotone): the ranks that pass
    are a suffix, found by bisection on the same expression as the leaf test.
    """
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        g = (x + 2.0 * math.pi) - v[mid] if wrap else x - v[mid]
        if g < lim:
            hi = mid
        else:
            lo = mid + 1
    return lo


@kernel
def _prefix_end(v, x, wrap, lim):
    """Number of ranks r with ``v[r] - x < lim`` (``wrap``: ``(v[r] + 2 pi) - x < lim``).

    Both sides grow with r: the ranks that pass are a prefix.
    """
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        g = (v[mid] + 2.0 * math.pi) - x if wrap else v[mid] - x
        if g < lim:
            lo = mid + 1
        else:
            hi = mid
    return lo


@kernel
def _rank_rows(W1, Wc, order, tau):
    """Edge rows in angle order: bit r of ``fwd[j]`` is set when ``c = order[r] > j`` and
    ``W1[j, c] >= tau``; of ``clo[i]`` when ``c > i`` and ``Wc[c, i] >= tau``.
    Shapes ``(N, ceil(N / 64))`` uint64."""
    n = W1.shape[0]
    nw = (n + 63) >> 6
    one = np.uint64(1)
    fwd = np.zeros((n, nw), np.uint64)
    clo = np.zeros((n, nw), np.uint64)
    for r in range(n):
        c = order[r]
        bit = one << np.uint64(r & 63)
        q = r >> 6
        for j in range(c):
            w = W1[j, c]
            if w >= tau and w > NEG:
                fwd[j, q] |= bit
            w = Wc[c, j]
            if w >= tau and w > NEG:
                clo[j, q] |= bit
    return fwd, clo


#: What `triangles` does with the members: count them, rank them (top list), or
#: find the largest e_t.
COUNT, RANK, BEST = 0, 1, 2


@kernel
def triangles(W1, Wc, dist, angles, tau, span_limit, top_m, mode,  # noqa: PLR0912, PLR0915
              rank_limit=1 << 62):
    """Count, rank or maximize the three-robot members of T_tau.

    A member is ``i < j < l`` with ``W1[i, j]``, ``W1[j, l]``, ``Wc[l, i]`` >= tau and
    every angular gap of the three normals below ``span_limit`` (rad), the gaps computed
    as the leaf test does (sorted angles, wrap gap ``(a_0 + 2 pi) - a_2``). Robots closer
    than 2 r are forbidden edges of the tables, and with k = 3 every pair is an edge.

    Parameters
    ----------
    W1, Wc, dist : float arrays (N, N)
        Pair tables (see the module conventions).
    angles : float array (N,)
        Normal angles in ``[0, 2 pi)``.
    tau, span_limit : float
        Edge threshold (m), span limit (rad).
    top_m : int
        Length of the top list.
    mode : int
        `COUNT` (count only), `RANK` (also the top list: scatter, then e_t
        larger first, then indices) or `BEST` (also the largest e_t and its
        lexicographically first member).
    rank_limit : int
        RANK: once more than this many members are counted, the rest are only counted
        (the top list is then incomplete: the caller ranks them otherwise).

    Returns
    -------
    Triangles
        ``members`` (int): number of members (BEST: of the pairs that could still beat the
        best e_t); ``top_sc``, ``top_et`` (top_m,), ``top_idx`` (top_m, 3) and ``fill``:
        the top list (RANK); ``best_et``: largest e_t of a member (BEST; -inf otherwise
        or without members); ``best_idx`` (3,): its lexicographically first member (-1s
        when none).
    """
    n = W1.shape[0]
    order = np.argsort(angles, kind="mergesort")
    v = np.empty(n)
    for r in range(n):
        v[r] = angles[order[r]]
    lim = span_limit
    # per sample x (angle a_x): the runs' bounds that depend on a_x alone
    suf = np.empty(n, np.int64)    # first rank with a_x - v < lim
    pre = np.empty(n, np.int64)    # ranks with v - a_x < lim
    pre_w = np.empty(n, np.int64)  # ranks with (v + 2 pi) - a_x < lim
    suf_w = np.empty(n, np.int64)  # first rank with (a_x + 2 pi) - v < lim
    first = np.empty(n, np.int64)  # first rank of a_x's angle
    past = np.empty(n, np.int64)   # one past its last rank
    for x in range(n):
        a = angles[x]
        suf[x] = _suffix_start(v, a, False, lim)
        pre[x] = _prefix_end(v, a, False, lim)
        pre_w[x] = _prefix_end(v, a, True, lim)
        suf_w[x] = _suffix_start(v, a, True, lim)
        first[x] = first_at_least(v, a)
        past[x] = first_above(v, a)
    fwd, clo = _rank_rows(W1, Wc, order, tau)
    top_sc = np.full(top_m, np.inf)
    top_et = np.full(top_m, NEG)
    top_idx = np.full((top_m, 3), -1, np.int64)
    nfill = 0
    count = 0
    best_et = NEG
    best_idx = np.full(3, -1, np.int64)
    idx = np.empty(3, np.int64)
    d = np.empty(3)
    runs = np.empty((3, 2), np.int64)
    full = np.uint64(0xFFFFFFFFFFFFFFFF)
    one = np.uint64(1)
    for i in range(n):
        ci = clo[i]
        for j in range(i + 1, n):
            wij = W1[i, j]
            if not (wij >= tau and wij > NEG) or (mode == BEST and wij < best_et):
                continue
            if angles[i] <= angles[j]:
                xa, xb = i, j
            else:
                xa, xb = j, i
            a, b = angles[xa], angles[xb]
            nr = 0
            if b - a < lim:
                # below both (sorted l, a, b): a - a_l, b - a, (a_l + 2 pi) - b
                runs[nr, 0], runs[nr, 1] = suf[xa], min(pre_w[xb], first[xa])
                nr += 1
                # above both (sorted a, b, l): b - a, a_l - b, (a + 2 pi) - a_l
                runs[nr, 0], runs[nr, 1] = max(past[xb], suf_w[xa]), pre[xb]
                nr += 1
            if (a + 2.0 * math.pi) - b < lim:
                # between (sorted a, l, b): a_l - a, b - a_l, (a + 2 pi) - b
                runs[nr, 0], runs[nr, 1] = max(first[xa], suf[xb]), min(past[xb], pre[xa])
                nr += 1
            fj = fwd[j]
            for u in range(nr):
                r0, r1 = runs[u, 0], runs[u, 1]
                if r0 >= r1:
                    continue
                for q in range(r0 >> 6, ((r1 - 1) >> 6) + 1):
                    m = fj[q] & ci[q]
                    if q == r0 >> 6:
                        m &= full << np.uint64(r0 & 63)
                    if q == (r1 - 1) >> 6 and (r1 & 63):
                        m &= (one << np.uint64(r1 & 63)) - one
                    if m == 0:
                        continue
                    count += int(_popcount(m))
                    if mode == COUNT or (mode == RANK and count > rank_limit):
                        continue
                    dij = dist[i, j]
                    while m:
                        c = order[(q << 6) + int(_lowest_bit(m))]
                        m &= m - one
                        idx[0], idx[1], idx[2] = i, j, c
                        if mode == BEST:
                            et = min(wij, W1[j, c], Wc[c, i])
                            if et > best_et or (et == best_et
                                                and lex_less(idx, best_idx, 3)):
                                best_et = et
                                for t in range(3):  # (a loop compiles faster)
                                    best_idx[t] = idx[t]
                            continue
                        d[0] = dij
                        d[1] = dist[j, c]
                        d[2] = dist[c, i]
                        sc = scatter_of(d)
                        if nfill == top_m and sc > top_sc[top_m - 1]:
                            continue
                        et = min(wij, W1[j, c], Wc[c, i])
                        nfill = insert_top(top_sc, top_et, top_idx, nfill, sc, et, idx, 3, top_m)
    return Triangles(count, top_sc, top_et, top_idx, nfill, best_et, best_idx)
