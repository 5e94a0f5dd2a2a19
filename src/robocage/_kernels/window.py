"""Sparse reachability and completion tables of one edge window (the mu-cells).

The mu-cells of the convex top-list search (`robocage.planner.search._cells`) only
allow the edges whose length lies in a narrow window ``[lo, hi]`` (m). Their tables
(`.tables.reach_tables`, `.tables.completion_ranges`) are then nearly empty,
so they are built here from the entries that are reached, in time proportional to those
entries times the in-degree of the window: the values go to a table with one row per entry,
and dense maps (allocated once per search, cleared entry by entry by `clear_window`)
say where each entry's row is.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .params import EdgeLists
from .toplist import NEG

__all__ = ["clear_window", "edge_lists", "window_closes", "window_tables"]


@kernel
def _grow(ent, need):
    if need <= ent.shape[0]:
        return ent
    size = ent.shape[0] * 2
    while size < need:
        size *= 2
    out = np.empty(size, np.int64)
    for i in range(ent.shape[0]):  # a loop: an array assigned to a slice compiles for 3 s
        out[i] = ent[i]
    return out


@kernel
def _new_slot(vals, cnt, G):
    """Room for entry ``cnt`` in the value table (grown by doubling)."""
    if cnt < vals.shape[0]:
        return vals
    out = np.empty((max(2 * vals.shape[0], cnt + 1), 3 + G))
    for i in range(vals.shape[0]):  # a loop: an array assigned to a slice compiles for 2 s
        for j in range(vals.shape[1]):
            out[i, j] = vals[i, j]
    return out


@kernel
def window_tables(W1, el, k, lo, hi, cgrid, reach, by_start, slot, vals, ent,  # noqa: PLR0913
                  starts, fwd, heads):
    """Fill ``reach`` and the entry values for the edges of weight >= tau and length in [lo, hi].

    Parameters
    ----------
    W1 : (N, N) forward edge weights (its shape only).
    el : `EdgeLists` of `edge_lists` at tau.
    cgrid : float (G,) lengths c (m) of the centred values.
    reach : bool (k-1, N, N), all False on entry (a fresh or cleared buffer). The last
        level ``h = k - 2`` only holds the entries ``(j, s)`` whose first edge ``s -> j``
        is allowed (weight >= tau, length in the window): the search reads that level only
        for such a second sample, and most entries of the level fail it.
    by_start : bool
        Lay ``reach`` out as ``[h, s, nx]`` (the span-aware search's ``reach_t``) instead
        of ``[h, nx, s]``.
    slot : int32 (k-1, N, N), all 0 on entry: ``slot[h, nx, s] - 1`` is the row of the
        entry's values in ``vals``.
    vals : float (E, 3 + G) value table (grown when needed): per entry the least and
        largest sum of the h + 1 distances still to come, the least sum of their squares
        (what `.tables.completion_ranges` holds), and for each ``cgrid[g]`` the least
        sum of ``(d - cgrid[g])**2`` over them (min-plus).
    ent : int64 (E,) work buffer for the entry list (grown when needed).
    starts : bool (N,) output: ``starts[s]`` True when some k-cycle of the window has s as
        its first index.
    fwd : uint64 (k-1, N, ceil(N / 64)), the starts' bit rows that `window_closes`
        filled for the same window. Only the entries ``(h, nx, s)`` that k - 1 - h forward
        edges of the window reach from s are built: the search only reads those (its
        prefixes are such paths), and their completions are all such entries, so their
        values are those of the full programme. ``heads`` (2, N): each head's forward
        edges in the window, from the same call.

    Returns
    -------
    closes : bool
        True if some k-cycle has all its edges in the window.
    ent : int64 array
        Flat indices ``(h * N + j) * N + s`` of the entries set in ``reach`` (first
        ``count``, in the order of their rows in ``vals``); pass them to
        `clear_window` before the buffers are reused.
    vals : float array
        The value table (a new one if it grew).
    count : int

    Memory and time grow with the entries reached, not with (k-1) N^2: the dense maps
    ``reach`` and ``slot`` are only read and written at those entries.
    """
    n = W1.shape[0]
    nn = n * n
    G = cgrid.shape[0]
    cnt = 0
    # level 0: closing edges nx -> s (s < nx)
    for s in range(n):
        starts[s] = False
        a = el.cptr[s] + np.searchsorted(el.cd[el.cptr[s]:el.cptr[s + 1]], lo, "left")
        b = el.cptr[s] + np.searchsorted(el.cd[el.cptr[s]:el.cptr[s + 1]], hi, "right")
        for q in range(a, b):
            nx = el.cj[q]
            if not _from_start(fwd, k - 1, nx, s):
                continue
            ent = _grow(ent, cnt + 1)
            vals = _new_slot(vals, cnt, G)
            ent[cnt] = nx * n + s
            slot[0, nx, s] = cnt + 1
            if by_start:
                reach[0, s, nx] = True
            else:
                reach[0, nx, s] = True
            d = el.cd[q]
            vals[cnt, 0] = d
            vals[cnt, 1] = d
            vals[cnt, 2] = d * d
            for g in range(G):
                y = d - cgrid[g]
                vals[cnt, 3 + g] = y * y
            cnt += 1
    pj, pd = el.pj, el.pd
    start = 0
    stop = cnt
    for h in range(1, k - 1):
        for e in range(start, stop):
            rest = ent[e] - (h - 1) * nn
            nx = rest // n
            s = rest - nx * n
            for q in range(heads[0, nx], heads[1, nx]):
                j = pj[q]
                if j <= s:
                    continue
                # reached from s by k - 1 - h forward edges (at the last level: j is
                # the second sample, its first edge s -> j in the window)
                if not _from_start(fwd, k - 1 - h, j, s):
                    continue
                d = pd[q]
                x0 = d + vals[e, 0]
                x1 = d + vals[e, 1]
                x2 = d * d + vals[e, 2]
                row = slot[h, j, s] - 1
                if row < 0:
                    if by_start:
                        reach[h, s, j] = True
                    else:
                        reach[h, j, s] = True
                    ent = _grow(ent, cnt + 1)
                    vals = _new_slot(vals, cnt, G)
                    ent[cnt] = (h * n + j) * n + s
                    slot[h, j, s] = cnt + 1
                    vals[cnt, 0] = x0
                    vals[cnt, 1] = x1
                    vals[cnt, 2] = x2
                    for g in range(G):
                        y = d - cgrid[g]
                        vals[cnt, 3 + g] = y * y + vals[e, 3 + g]
                    cnt += 1
                else:
                    if x0 < vals[row, 0]:
                        vals[row, 0] = x0
                    if x1 > vals[row, 1]:
                        vals[row, 1] = x1
                    if x2 < vals[row, 2]:
                        vals[row, 2] = x2
                    for g in range(G):
                        y = d - cgrid[g]
                        v = y * y + vals[e, 3 + g]
                        if v < vals[row, 3 + g]:
                            vals[row, 3 + g] = v
        start = stop
        stop = cnt
    # every entry of the last level has its first edge allowed: each is a cycle's start
    for e in range(start, stop):
        starts[(ent[e] - (k - 2) * nn) % n] = True
    return stop > start, ent, vals, cnt


@kernel
def window_closes(W1, el, k, lo, hi, bits, heads):
    """Does some k-cycle have all its edges in the window (the ``closes`` of
    `window_tables`), without its value tables?

    ``W1``: the forward weights (their shape only); ``el``: `edge_lists` at tau. A
    forward programme over the same edge lists whose entry sets are bit rows over the
    starts s (64 per word): ``bits[m - 1, j]`` holds the starts s from which m forward
    edges of the window reach j. A window costs its edges times N / 64 words instead of
    its entries times the in-degree: most windows of a search hold partial paths and no
    cycle, and skip the tables. The window closes when a closing edge ``nx -> s`` of the
    window has s in ``bits[k - 2, nx]``. ``bits`` is a buffer uint64 ``(k - 1, N,
    (N + 63) // 64)`` and ``heads`` int64 ``(2, N)`` (each head's forward edges in the
    window: ``pj[heads[0, x]:heads[1, x]]``), both overwritten; `window_tables` of
    the same window reads them.
    """
    n = W1.shape[0]
    one = np.uint64(1)
    ptr, pj, pd = el.pptr, el.pj, el.pd
    bits[:, :, :] = 0
    first = bits[0]
    for j in range(n):
        p0 = ptr[j] + np.searchsorted(pd[ptr[j]:ptr[j + 1]], lo, "left")
        p1 = ptr[j] + np.searchsorted(pd[ptr[j]:ptr[j + 1]], hi, "right")
        heads[0, j] = p0
        heads[1, j] = p1
        row = first[j]
        for q in range(p0, p1):
            s = pj[q]
            row[s >> 6] |= one << np.uint64(s & 63)
    for m in range(1, k - 1):
        prev = bits[m - 1]
        cur = bits[m]
        for x in range(n):
            row = cur[x]
            for q in range(heads[0, x], heads[1, x]):
                src = prev[pj[q]]
                for w in range((pj[q] + 63) >> 6):  # the starts s < j
                    row[w] |= src[w]
    # a closing edge nx -> s of the window with s a start of nx's paths
    last = bits[k - 2]
    for s in range(n):
        a = el.cptr[s] + np.searchsorted(el.cd[el.cptr[s]:el.cptr[s + 1]], lo, "left")
        b = el.cptr[s] + np.searchsorted(el.cd[el.cptr[s]:el.cptr[s + 1]], hi, "right")
        w = s >> 6
        bit = one << np.uint64(s & 63)
        for q in range(a, b):
            if last[el.cj[q], w] & bit:
                return True
    return False


@kernel(inline="always")
def _from_start(fwd, m, j, s):
    """True when m forward edges of the window reach j from s (``fwd`` of
    `window_closes`)."""
    return (fwd[m - 1, j, s >> 6] >> np.uint64(s & 63)) & np.uint64(1) != np.uint64(0)


@kernel
def edge_lists(W1, Wc, dord, dsort, tau):
    """The edges of weight >= tau listed for `window_tables`, by distance.

    Returns `EdgeLists`: for each head nx, the tails j < nx of its
    forward edges (``pj[pptr[nx]:pptr[nx+1]]``, lengths ``pd`` increasing), and for each
    start s, the samples nx > s of its closing edges nx -> s (``cj`` / ``cd`` from
    ``cptr``). ``dord``, ``dsort``: each row's samples sorted by distance, and those
    distances.
    """
    n = W1.shape[0]
    pptr = np.zeros(n + 1, np.int64)
    cptr = np.zeros(n + 1, np.int64)
    for x in range(n):
        cp = 0
        cc = 0
        for q in range(n):
            y = dord[x, q]
            if y < x:
                w = W1[y, x]
                if w >= tau and w > NEG:
                    cp += 1
            elif y > x:
                w = Wc[y, x]
                if w >= tau and w > NEG:
                    cc += 1
        pptr[x + 1] = pptr[x] + cp
        cptr[x + 1] = cptr[x] + cc
    pj = np.empty(pptr[n], np.int64)
    pd = np.empty(pptr[n])
    cj = np.empty(cptr[n], np.int64)
    cd = np.empty(cptr[n])
    for x in range(n):
        p = pptr[x]
        c = cptr[x]
        for q in range(n):
            y = dord[x, q]
            if y < x:
                w = W1[y, x]
                if w >= tau and w > NEG:
                    pj[p] = y
                    pd[p] = dsort[x, q]
                    p += 1
            elif y > x:
                w = Wc[y, x]
                if w >= tau and w > NEG:
                    cj[c] = y
                    cd[c] = dsort[x, q]
                    c += 1
    return EdgeLists(pptr, pj, pd, cptr, cj, cd)


@kernel
def clear_window(reach, by_start, slot, ent, count):
    """Reset the ``count`` entries ``ent`` of ``reach`` and ``slot`` (k-1, N, N) set by
    `window_tables` (with the same ``by_start``)."""
    n = reach.shape[1]
    nn = n * n
    for e in range(count):
        f = ent[e]
        h = f // nn
        rest = f - h * nn
        j = rest // n
        s = rest - j * n
        slot[h, j, s] = 0
        if by_start:
            reach[h, s, j] = False
        else:
            reach[h, j, s] = False
