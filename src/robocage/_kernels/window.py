"""Sparse reachability and completion tables of one edge window (the mu-cells).

The mu-cells of the convex top-list search (:func:`robocage.planner.search._cells`) only
allow the edges whose length lies in a narrow window ``[lo, hi]`` (m). Their tables
(:func:`.tables.reach_tables`, :func:`.tables.completion_ranges`) are then nearly empty,
so they are built here from the entries that are reached, in time proportional to those
entries times the in-degree of the window, into dense buffers that are allocated once per
search and cleared entry by entry (:func:`clear_window`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .params import EdgeLists
from .toplist import _NEG

__all__ = ["clear_window", "edge_lists", "window_tables"]


@njit(cache=True)
def _grow(ent, need):
    if need <= ent.shape[0]:
        return ent
    size = ent.shape[0] * 2
    while size < need:
        size *= 2
    out = np.empty(size, np.int64)
    out[:ent.shape[0]] = ent
    return out


@njit(cache=True)
def window_tables(W1, dist, el, k, tau, lo, hi, cgrid, reach, by_start, ranges,  # noqa: PLR0913
                  cent, ent, starts):
    """Fill ``reach`` / ``ranges`` for the edges of weight >= tau and length in [lo, hi].

    Parameters
    ----------
    W1, dist : (N, N) forward edge weights and distances (see :mod:`robocage._kernels`).
    el : :class:`~.params.EdgeLists` of :func:`edge_lists` at the same tau.
    cgrid : float (G,) lengths c (m) of the centred tables.
    reach : bool (k-1, N, N), all False on entry (a fresh or cleared buffer).
    by_start : bool
        Lay ``reach`` out as ``[h, s, nx]`` (the span-aware search's ``reach_t``) instead
        of ``[h, nx, s]``.
    ranges : float (3, k-1, N, N) buffer; only the entries set in ``reach`` are written.
    cent : float (k-1, N, N, G) buffer: ``cent[h, nx, s, g]`` = least sum of
        ``(d - cgrid[g])**2`` over the h + 1 distances d still to come (min-plus, like
        ``ranges``); only the entries set in ``reach`` are written.
    ent : int64 (E,) work buffer for the entry list (grown when needed).
    starts : bool (N,) output: ``starts[s]`` True when some k-cycle of the window has s as
        its first index.

    Returns
    -------
    closes : bool
        True if some k-cycle has all its edges in the window.
    ent : int64 array
        Flat indices ``(h * N + j) * N + s`` of the entries set in ``reach`` (first
        ``count``); pass them to :func:`clear_window` before the buffers are reused.
    count : int

    The tables mean what :func:`.tables.reach_tables` and :func:`.tables.completion_ranges`
    mean on the windowed weights; entries whose ``reach`` is False are not defined.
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
            ent = _grow(ent, cnt + 1)
            ent[cnt] = nx * n + s
            cnt += 1
            if by_start:
                reach[0, s, nx] = True
            else:
                reach[0, nx, s] = True
            d = el.cd[q]
            ranges[0, 0, nx, s] = d
            ranges[1, 0, nx, s] = d
            ranges[2, 0, nx, s] = d * d
            for g in range(G):
                y = d - cgrid[g]
                cent[0, nx, s, g] = y * y
    ptr, pj, pd = el.pptr, el.pj, el.pd
    start = 0
    stop = cnt
    for h in range(1, k - 1):
        for e in range(start, stop):
            rest = ent[e] - (h - 1) * nn
            nx = rest // n
            s = rest - nx * n
            r0 = ranges[0, h - 1, nx, s]
            r1 = ranges[1, h - 1, nx, s]
            r2 = ranges[2, h - 1, nx, s]
            p0 = ptr[nx] + np.searchsorted(pd[ptr[nx]:ptr[nx + 1]], lo, "left")
            p1 = ptr[nx] + np.searchsorted(pd[ptr[nx]:ptr[nx + 1]], hi, "right")
            for q in range(p0, p1):
                j = pj[q]
                if j <= s:
                    continue
                d = pd[q]
                x0 = d + r0
                x1 = d + r1
                x2 = d * d + r2
                seen = reach[h, s, j] if by_start else reach[h, j, s]
                if not seen:
                    if by_start:
                        reach[h, s, j] = True
                    else:
                        reach[h, j, s] = True
                    ent = _grow(ent, cnt + 1)
                    ent[cnt] = (h * n + j) * n + s
                    cnt += 1
                    ranges[0, h, j, s] = x0
                    ranges[1, h, j, s] = x1
                    ranges[2, h, j, s] = x2
                    for g in range(G):
                        y = d - cgrid[g]
                        cent[h, j, s, g] = y * y + cent[h - 1, nx, s, g]
                else:
                    if x0 < ranges[0, h, j, s]:
                        ranges[0, h, j, s] = x0
                    if x1 > ranges[1, h, j, s]:
                        ranges[1, h, j, s] = x1
                    if x2 < ranges[2, h, j, s]:
                        ranges[2, h, j, s] = x2
                    for g in range(G):
                        y = d - cgrid[g]
                        v = y * y + cent[h - 1, nx, s, g]
                        if v < cent[h, j, s, g]:
                            cent[h, j, s, g] = v
        start = stop
        stop = cnt
    closes = False
    for e in range(start, stop):
        rest = ent[e] - (k - 2) * nn
        nx = rest // n
        s = rest - nx * n
        w = W1[s, nx]
        d = dist[s, nx]
        if w >= tau and w > _NEG and lo <= d <= hi:
            closes = True
            starts[s] = True
    return closes, ent, cnt


@njit(cache=True)
def edge_lists(W1, Wc, dord, dsort, tau):
    """The edges of weight >= tau listed for :func:`window_tables`, by distance.

    Returns :class:`~.params.EdgeLists`: for each head nx, the tails j < nx of its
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
                if w >= tau and w > _NEG:
                    cp += 1
            elif y > x:
                w = Wc[y, x]
                if w >= tau and w > _NEG:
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
                if w >= tau and w > _NEG:
                    pj[p] = y
                    pd[p] = dsort[x, q]
                    p += 1
            elif y > x:
                w = Wc[y, x]
                if w >= tau and w > _NEG:
                    cj[c] = y
                    cd[c] = dsort[x, q]
                    c += 1
    return EdgeLists(pptr, pj, pd, cptr, cj, cd)


@njit(cache=True)
def clear_window(reach, by_start, ent, count):
    """Reset the ``count`` entries ``ent`` of ``reach`` (k-1, N, N) set by
    :func:`window_tables` (with the same ``by_start``)."""
    n = reach.shape[1]
    nn = n * n
    for e in range(count):
        f = ent[e]
        h = f // nn
        rest = f - h * nn
        j = rest // n
        if by_start:
            reach[h, rest - j * n, j] = False
        else:
            reach[h, j, rest - j * n] = False
