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

from .toplist import _NEG

__all__ = ["clear_window", "window_tables"]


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
def window_tables(W1, Wc, dist, dord, dsort, k, tau, lo, hi, cgrid, reach, ranges,  # noqa: PLR0913
                  cent, ent):
    """Fill ``reach`` / ``ranges`` for the edges of weight >= tau and length in [lo, hi].

    Parameters
    ----------
    W1, Wc, dist : (N, N) edge weights and distances (see :mod:`robocage._kernels`).
    dord, dsort : (N, N) each row's sample indices sorted by distance, and those distances.
    cgrid : float (G,) lengths c (m) of the centred tables.
    reach : bool (k-1, N, N), all False on entry (a fresh or cleared buffer).
    ranges : float (3, k-1, N, N) buffer; only the entries set in ``reach`` are written.
    cent : float (k-1, N, N, G) buffer: ``cent[h, nx, s, g]`` = least sum of
        ``(d - cgrid[g])**2`` over the h + 1 distances d still to come (min-plus, like
        ``ranges``); only the entries set in ``reach`` are written.
    ent : int64 (E,) work buffer for the entry list (grown when needed).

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
        a = np.searchsorted(dsort[s], lo, "left")
        b = np.searchsorted(dsort[s], hi, "right")
        for q in range(a, b):
            nx = dord[s, q]
            if nx <= s:
                continue
            w = Wc[nx, s]
            if w >= tau and w > _NEG:
                ent = _grow(ent, cnt + 1)
                ent[cnt] = nx * n + s
                cnt += 1
                reach[0, nx, s] = True
                d = dsort[s, q]
                ranges[0, 0, nx, s] = d
                ranges[1, 0, nx, s] = d
                ranges[2, 0, nx, s] = d * d
                for g in range(G):
                    y = d - cgrid[g]
                    cent[0, nx, s, g] = y * y
    ptr, pj, pd = _predecessors(W1, dord, dsort, tau, lo, hi)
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
            p0 = ptr[nx]
            p1 = ptr[nx + 1]
            for q in range(p0 + np.searchsorted(pj[p0:p1], s, "right"), p1):
                j = pj[q]
                d = pd[q]
                x0 = d + r0
                x1 = d + r1
                x2 = d * d + r2
                if not reach[h, j, s]:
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
        if closes:
            break
    return closes, ent, cnt


@njit(cache=True)
def _predecessors(W1, dord, dsort, tau, lo, hi):
    """The window's forward edges j -> nx (j < nx, weight >= tau, length in [lo, hi]) by
    head: ``pj[ptr[nx]:ptr[nx+1]]`` (increasing j) and their lengths ``pd``."""
    n = W1.shape[0]
    ptr = np.zeros(n + 1, np.int64)
    for nx in range(n):
        a = np.searchsorted(dsort[nx], lo, "left")
        b = np.searchsorted(dsort[nx], hi, "right")
        c = 0
        for q in range(a, b):
            j = dord[nx, q]
            if j < nx:
                w = W1[j, nx]
                if w >= tau and w > _NEG:
                    c += 1
        ptr[nx + 1] = ptr[nx] + c
    pj = np.empty(ptr[n], np.int64)
    pd = np.empty(ptr[n])
    for nx in range(n):
        a = np.searchsorted(dsort[nx], lo, "left")
        b = np.searchsorted(dsort[nx], hi, "right")
        p = ptr[nx]
        for q in range(a, b):
            j = dord[nx, q]
            if j < nx:
                w = W1[j, nx]
                if w >= tau and w > _NEG:
                    pj[p] = j
                    pd[p] = dsort[nx, q]
                    p += 1
        order = np.argsort(pj[ptr[nx]:p], kind="mergesort")
        pj[ptr[nx]:p] = pj[ptr[nx]:p][order]
        pd[ptr[nx]:p] = pd[ptr[nx]:p][order]
    return ptr, pj, pd


@njit(cache=True)
def clear_window(reach, ent, count):
    """Reset the ``count`` entries ``ent`` of ``reach`` (k-1, N, N) set by
    :func:`window_tables`."""
    n = reach.shape[1]
    nn = n * n
    for e in range(count):
        f = ent[e]
        h = f // nn
        rest = f - h * nn
        j = rest // n
        reach[h, j, rest - j * n] = False
