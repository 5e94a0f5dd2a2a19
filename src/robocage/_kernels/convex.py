"""Depth-first search over the k-cycles of the pair tables (convex O+ and profiles)."""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .params import Cycles
from .toplist import NEG, max_gap, new_state, polish_seeds, record_leaf, scatter_cut, scatter_of, separated

__all__ = ["enumerate_cycles"]


@kernel
def enumerate_cycles(pr, reach, sp, bd, seeds, init, cell):
    """Enumerate every k-cycle with all edge weights >= tau (the set T_tau).

    ``pr`` holds the pair tables (`Pairs`), ``sp`` what to search
    (`Search`: k, tau, top_m, cap, prune, stop_after, max_scans,
    maximize, et_floor, min_sep, span_limit, check_span), ``bd`` the scatter bound's
    inputs (`Bound`: lmin, lmax, abs_margin, arc, length, the dense
    completion tables or a window's tables), ``init`` the top list to start from
    (`TopInit`) and
    ``cell`` the restriction (`Cell`: only_start, mu_lo, mu_hi, win_lo,
    win_hi, starts).

    Parameters
    ----------
    reach : bool array (k-1, N, N)
        ``reach[h, nx, s]``: from sample nx, h more samples can be added (forward edges >= tau)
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
        Branch and bound on the scatter (`_scatter_bound`): the distances still to
        come, from the current sample nx back to s, sum to at least ``max(|c_s - c_l|,
        h lmin)`` and at most ``min(h lmax, boundary arc from nx to s)`` (chords are shorter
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
    win_lo, win_hi : float
        Only edges whose length is in ``[win_lo, win_hi]`` are followed (the windowed
        search; ``reach`` must then be the window's own tables).
    use_ranges : bool
        Use ``ranges`` (`completion_ranges`) as the exact range of the sum
        of the distances still to come in the scatter bound; with ``use_slot``, a
        window's tables (`window_tables`) give it, and the centred bound.
    starts : bool array (N,)
        If not empty, only formations whose first index s has ``starts[s]``.
    maximize : bool
        Branch and bound for the largest e_t: only edges (and leaves) strictly above the
        best e_t found so far (initially ``et_floor``) are followed; ``best_et`` /
        ``best_et_idx`` are then the maximum (lexicographically first) above ``et_floor``.

    Returns
    -------
    count, top_sc (top_m,), top_et (top_m,), top_idx (top_m, k), nfill,
    best_et, best_et_idx (k,), out_et (cap,), out_sc (cap,), complete
    """
    W1 = pr.W1
    Wc = pr.Wc
    dist = pr.dist
    angles = pr.angles
    k = sp.k
    tau = sp.tau
    check_span = sp.check_span
    span_limit = sp.span_limit
    maximize = sp.maximize
    n = W1.shape[0]
    idx = np.empty(k, np.int64)
    nxt = np.empty(k + 1, np.int64)
    emin = np.empty(k + 1)
    ssum = np.zeros(k + 1)
    qsum = np.zeros(k + 1)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    st = new_state(sp, init)
    s0 = 0
    s1 = n
    if cell.only_start >= 0:
        s0 = cell.only_start
        s1 = cell.only_start + 1
    polish_seeds(seeds, pr, sp, st)
    nbins = 256
    occ = np.zeros(nbins, np.bool_)
    bin_width = 2.0 * math.pi / nbins
    bin_scale = nbins / (2.0 * math.pi)
    scans = 0
    complete = True
    any_start = cell.starts.shape[0] == 0
    for s in range(s0, s1):
        if not complete:
            break
        if not any_start and not cell.starts[s]:
            continue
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
                if maximize and not (et > st.best[0]):
                    ok = False
                if check_span:
                    for t in range(k):
                        ang[t] = angles[idx[t]]
                    if max_gap(ang, k, buf) >= span_limit:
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
                    if not (mu >= cell.mu_lo and mu < cell.mu_hi):
                        m -= 1
                        continue
                    if record_leaf(st, sp, idx, et, sc):
                        complete = False
                        break
                m -= 1
                continue
            j = idx[m - 1]
            h = k - 1 - m
            found = -1
            nx = nxt[m]
            if check_span and m <= 3 and nx == j + 1:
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
            if scans > sp.max_scans:
                complete = False
                break
            while nx < n:
                scans += 1
                w = W1[j, nx]
                if w >= tau and w > NEG and reach[h, nx, s]:
                    if not (cell.win_lo <= dist[j, nx] <= cell.win_hi):
                        nx += 1
                        continue
                    if maximize and not (w > st.best[0]):
                        nx += 1
                        continue
                    if not separated(idx, m, nx, dist, sp.min_sep):
                        nx += 1
                        continue
                    if sp.prune and st.ints[1] == sp.top_m and scatter_cut(
                            m, nx, s, dist[j, nx], ssum[m - 1], qsum[m - 1], pr, bd, sp,
                            st.top_sc[sp.top_m - 1]):
                        nx += 1
                        continue
                    found = nx
                    break
                nx += 1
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
    return Cycles(st.ints[0], st.top_sc, st.top_et, st.top_idx, st.ints[1], st.best[0],
                  st.best_idx, st.out_et, st.out_sc, complete)


