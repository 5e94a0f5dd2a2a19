"""Span-aware depth-first search for non-convex O+ (non-monotone normals)."""

from __future__ import annotations

import math

import numpy as np

from ..config import PLANNER_TOL
from .jit import kernel
from .params import Scratch, SpanCycles, SpanTest, SplitWork
from .span_tables import first_above, first_at_least, insert_sorted, prefix_gaps, split_ok
from .toplist import (
    NEG,
    lex_less,
    max_gap,
    new_state,
    polish_seeds,
    record_leaf,
    scatter_cut,
    scatter_of,
    separated,
)

__all__ = ["span_cycles"]

#: The path mask that allows every group (searches without the tables of the masks).
_ALL_GROUPS = np.uint64(0xFFFFFFFFFFFFFFFF)
_REL = PLANNER_TOL.scatter_bound  # relative margin of the distance window
_PAD = PLANNER_TOL.scatter_abs  # absolute pad (per metre) of the distance window


@kernel
def _dist_window(k, ssum, dmn, dmx, lmin, sigma, abs_margin):
    """Range [dlo, dhi] of the next adjacent distance of a formation with scatter <= sigma
    whose first m - 1 distances (sum ssum, min dmn, max dmx) are known (m >= 2).

    scatter = mu * sum (d_i - mu)^2 / k <= sigma gives |d_i - mu| <= delta(mu) =
    sqrt(k sigma / mu) for every distance, and delta decreases with mu, so with a lower
    bound mu_lo of mu (mean >= ssum / k, >= lmin, >= dmx - delta) all distances lie in
    [dmx - 2 delta, dmn + 2 delta]. Margins cover rounding. Returns (ok, dlo, dhi); ok is
    False when no lower bound of mu is available.
    """
    sig = sigma * (1.0 + _REL) + abs_margin
    mu = ssum / k
    if lmin > mu:
        mu = lmin
    if not (mu > 0.0) or not (sig < np.inf):
        return False, 0.0, 0.0
    delta = math.sqrt(k * sig / mu)
    if dmx - delta > mu:
        mu = dmx - delta
        delta = math.sqrt(k * sig / mu)
    delta = delta * (1.0 + _REL)
    pad = _PAD * (dmx + 1.0)
    return True, dmx - 2.0 * delta - pad, dmn + 2.0 * delta + pad


@kernel
def _build_level(m, idx, s, pr, reach_t, tb, sp, best_et, scratch, win):
    """Candidates (increasing indices) for position m of the formation; returns
    (count, scans). ``tb`` are the span tables (`SpanTabs`), ``scratch`` the
    scratch buffers (`Scratch`). With ``win = (use_d, dlo, dhi)`` and
    ``use_d``, only samples at a distance in ``[dlo, dhi]`` from the last one are
    candidates (gathered from ``dord`` / ``dsort``: each row's samples sorted by
    distance)."""
    W1 = pr.W1
    dist = pr.dist
    angles = pr.angles
    k = sp.k
    tau = sp.tau
    L = sp.span_limit
    maximize = sp.maximize
    cls, C, ptr, items, sparse = tb.cls, tb.C, tb.ptr, tb.items, tb.sparse
    lg, up, dn, group, M = tb.lg, tb.up, tb.dn, tb.group, tb.M
    dord, dsort, use_pairs, J, g16c, ext = tb.dord, tb.dsort, tb.use_pairs, tb.J, tb.g16c, tb.ext
    masks = tb.masks
    sv, sc, cand, mark, stamp = (scratch.sv, scratch.sc, scratch.cand, scratch.mark,
                                 scratch.stamp)
    gaps, needs, wins, tmp = scratch.gaps, scratch.needs, scratch.wins, scratch.tmp
    gw, gc, gn = scratch.gw, scratch.gc, scratch.gn
    use_d, dlo, dhi = win
    n = W1.shape[0]
    j = idx[m - 1]
    h = k - 1 - m
    r = k - m
    scans = 0
    svr = sv[m - 1]
    scr = sc[m - 1]
    need = prefix_gaps(svr, scr, m, L, C, up, dn, gaps, needs, wins)
    # small per-level bundles of what the per-candidate span test reads (the full
    # SpanTabs / Scratch would be flattened into every call)
    tt = SpanTest(L, C, up, dn, sparse, lg, group, use_pairs, g16c, ext)
    wk = SplitWork(svr, scr, needs, wins, tmp, gw, gc, gn)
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
        if c > 1 and not (m == k - 1 and sp.stop_after == 0 and sp.cap == 0):
            cand[m, :c].sort()  # in place (an array assigned to a slice compiles slowly)
        ncheck = c
        listed = True
    elif use_d:
        p0 = first_at_least(dsort[j], dlo)
        p1 = first_above(dsort[j], dhi)
        for q in range(p0, p1):
            it = dord[j, q]
            if it > j:
                cand[m, c] = it
                c += 1
        if c > 1 and not (m == k - 1 and sp.stop_after == 0 and sp.cap == 0):
            cand[m, :c].sort()  # in place (an array assigned to a slice compiles slowly)
        ncheck = c
        listed = True
    else:
        ncheck = n - j - 1
        listed = False
    u = 0
    for q in range(ncheck):
        nx = cand[m, q] if listed else j + 1 + q
        scans += 1
        if use_d:
            dj = dist[j, nx]
            if not (dj >= dlo and dj <= dhi):
                continue
        w = W1[j, nx]
        if not (w >= tau and w > NEG and reach_t[h, s, nx]):
            continue
        if maximize and not (w > best_et or (m == k - 1 and w == best_et)):
            continue  # a leaf may tie the best (lists of leaves are not sorted)
        if m < k - 1:
            if masks:
                pm, jrow = M[r - 1, s, nx], J[s, nx]
            else:  # no tables: every group may complete the prefix
                pm, jrow = _ALL_GROUPS, J[0, 0]
            if not split_ok(angles[nx], cls[nx], m, need, r - 1, nx + 1, pm, jrow, tt, wk):
                continue
        cand[m, u] = nx
        u += 1
    return u, scans


@kernel
def span_cycles(pr, reach_t, sp, bd, tb, seeds, init, cell):
    """Enumerate the immobilizing k-cycles with every edge weight >= tau (non-convex O+).

    Same contract as `enumerate_cycles` with ``check_span`` (the leaf test is the
    exact `max_gap` test, so the result equals exhaustive enumeration), plus span
    pruning of prefixes (see the section comment).

    Parameters
    ----------
    pr, sp, bd, seeds, init, cell
        As in `enumerate_cycles`; with a finite ``cell`` window, every edge
        (the first one too) is gathered from that distance window.
    reach_t : bool array (k-1, N, N)
        ``reach_t[h, s, nx] = reach[h, nx, s]`` of `reach_tables` (scan-friendly).
    tb : SpanTabs
        Angle classes of `angle_classes` (``cls, C, ptr, items, sparse, lg, up, dn,
        group``); path masks ``M`` (uint64 ``(k-1, N, N)``) of `span_masks` at the
        same tau; ``dord``, ``dsort`` ``(N, N)``: each row's sample indices sorted by
        distance and the sorted distances (with ``prune``, candidates are gathered from
        the distance window of `_dist_window`); ``use_pairs, J, g16c, ext``: joint
        table of the last two samples (`span_pairs`). With ``masks`` False, ``M``
        and ``J`` are placeholders and not read (no mask or pair pruning).

    Candidates of a level are visited in increasing index order, so the depth-first order
    is lexicographic: with ``stop_after`` 1 the result is the lexicographically first
    member, and in ``maximize`` mode ``best_et_idx`` is the lexicographically first
    formation attaining the maximum. The leaves of a prefix are not sorted when that order
    cannot matter (no ``stop_after``, no profile ``cap``: the top list orders by the full
    tie rule, and a tie of the best e_t is settled by comparing the index tuples); sorting
    them cost the 1.5 m U at k = 4 about half of its tau_max search.

    Returns
    -------
    count, top_sc, top_et, top_idx, nfill, best_et, best_et_idx, out_et, out_sc,
    complete, scans (int), level_nodes (k,), level_scans (k,), stop (int)
        ``level_nodes`` and ``level_scans`` are diagnostics: nodes entered and candidates
        checked per level. ``stop``: the start being searched when the run ran out of
        ``max_scans`` (starts before it are done), else the end of the starts.
    """
    W1 = pr.W1
    Wc = pr.Wc
    dist = pr.dist
    angles = pr.angles
    k = sp.k
    L = sp.span_limit
    maximize = sp.maximize
    top_m = sp.top_m
    cls = tb.cls
    n = W1.shape[0]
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
    scratch = Scratch(sv, scl, np.empty((k, n), np.int64), np.full(n, -1, np.int64),
                      np.zeros(1, np.int64), np.empty(k), np.zeros(k, np.int64),
                      np.zeros((k, 3, 2), np.int64), np.zeros((3, 2), np.int64),
                      np.zeros((k + 1, 3), np.int64), np.zeros((k + 1, 3, 2), np.int64),
                      np.zeros(k + 1, np.int64))
    cand = scratch.cand
    ncand = np.zeros(k, np.int64)
    ptrs = np.zeros(k, np.int64)
    st = new_state(sp, init)
    polish_seeds(seeds, pr, sp, st)  # sp.check_span is True here
    scans = 0
    level_scans = np.zeros(k, np.int64)
    level_nodes = np.zeros(k, np.int64)
    complete = True
    s0 = 0
    s1 = n
    if cell.only_start >= 0:
        s0 = cell.only_start
        s1 = min(cell.only_start + 1, n)
    use_w = cell.win_lo > -np.inf or cell.win_hi < np.inf
    any_start = cell.starts.shape[0] == 0
    stop = s1
    for s in range(s0, s1):
        if not complete:
            break
        if not any_start and not cell.starts[s]:
            continue
        idx[0] = s
        emin[0] = np.inf
        sv[0, 0] = angles[s]
        scl[0, 0] = cls[s]
        m = 1
        c, sc_ = _build_level(1, idx, s, pr, reach_t, tb, sp, st.best[0], scratch,
                              (use_w, cell.win_lo, cell.win_hi))
        scans += sc_
        level_scans[1] += sc_
        level_nodes[1] += 1
        ncand[1] = c
        ptrs[1] = 0
        while m >= 1:
            if ptrs[m] >= ncand[m]:
                m -= 1
                continue
            if ptrs[m] == 0 and scans > sp.max_scans:
                # only before a list's first candidate: a list of leaves is always checked
                # in full, so a stopped run has visited every formation before its stop
                complete = False
                stop = s
                break
            nx = cand[m, ptrs[m]]
            ptrs[m] += 1
            j = idx[m - 1]
            w = W1[j, nx]
            if maximize and not (w > st.best[0] or (m == k - 1 and w == st.best[0])):
                continue
            if not separated(idx, m, nx, dist, sp.min_sep):
                continue
            dl = dist[j, nx]
            if sp.prune and st.ints[1] == top_m and scatter_cut(
                    m, nx, s, dl, ssum[m - 1], qsum[m - 1], pr, bd, sp, st.top_sc[top_m - 1]):
                continue
            if m == k - 1:
                # leaf
                et = emin[m - 1]
                if w < et:
                    et = w
                wc = Wc[nx, s]
                if wc < et:
                    et = wc
                idx[k - 1] = nx
                if maximize and not (et > st.best[0] or (
                        et == st.best[0] and lex_less(idx, st.best_idx, k))):
                    continue
                for t in range(k):
                    ang[t] = angles[idx[t]]
                if max_gap(ang, k, buf) >= L:
                    continue
                for t in range(k - 1):
                    d[t] = dist[idx[t], idx[t + 1]]
                d[k - 1] = dist[nx, s]
                tot = 0.0
                for t in range(k):
                    tot += d[t]
                mu = tot / k
                if not (mu >= cell.mu_lo and mu < cell.mu_hi):
                    continue
                if record_leaf(st, sp, idx, et, scatter_of(d)):
                    complete = False
                    break
                continue
            idx[m] = nx
            e0 = emin[m - 1]
            emin[m] = w if w < e0 else e0
            ssum[m] = ssum[m - 1] + dl
            qsum[m] = qsum[m - 1] + dl * dl
            dmn[m] = dl if dl < dmn[m - 1] else dmn[m - 1]
            dmx[m] = dl if dl > dmx[m - 1] else dmx[m - 1]
            insert_sorted(sv[m - 1], scl[m - 1], m, angles[nx], cls[nx], sv[m], scl[m])
            m += 1
            use_d = False
            dlo = 0.0
            dhi = 0.0
            if sp.prune and st.ints[1] == top_m:
                use_d, dlo, dhi = _dist_window(k, ssum[m - 1], dmn[m - 1], dmx[m - 1],
                                               bd.lmin, st.top_sc[top_m - 1],
                                               bd.abs_margin)
            if use_w:  # the cell's window
                if not use_d:
                    use_d, dlo, dhi = True, cell.win_lo, cell.win_hi
                else:
                    dlo = max(dlo, cell.win_lo)
                    dhi = min(dhi, cell.win_hi)
            c, sc_ = _build_level(m, idx, s, pr, reach_t, tb, sp, st.best[0], scratch,
                                  (use_d, dlo, dhi))
            scans += sc_
            level_scans[m] += sc_
            level_nodes[m] += 1
            ncand[m] = c
            ptrs[m] = 0
    return SpanCycles(st.ints[0], st.top_sc, st.top_et, st.top_idx, st.ints[1], st.best[0],
                      st.best_idx, st.out_et, st.out_sc, complete, scans, level_nodes,
                      level_scans, stop)


