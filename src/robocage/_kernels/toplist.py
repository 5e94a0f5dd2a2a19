"""The one top list of the formation searches: evaluation, ordering, seeds, leaves.

Shared by the convex (`.convex`) and non-convex (`.span`) searches.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import PLANNER_TOL
from .jit import kernel

__all__ = ["State", "new_state", "polish_seeds", "record_leaf", "scatter_cut", "scatter_of"]

NEG = -np.inf
_CUT_REL = PLANNER_TOL.scatter_bound  # relative margin of the scatter cut
_ARC_REL = PLANNER_TOL.scatter_abs  # relative margin of the arc-length bound
#: A seed whose scatter is above this multiple of a full top list's worst is not polished.
_POLISH_SKIP = 4.0


@kernel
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


@kernel
def max_gap(ang, k, buf):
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


@kernel
def _cubic(mu, a1, a2, a3):
    return mu * (a1 + mu * (a2 + mu * a3))


@kernel
def _cubic_min(a1, a2, a3, lo, hi):
    """Least value of ``mu (a1 + a2 mu + a3 mu^2)`` over ``mu`` in [lo, hi]."""
    best = _cubic(lo, a1, a2, a3)
    g = _cubic(hi, a1, a2, a3)
    if g < best:
        best = g
    disc = 4.0 * a2 * a2 - 12.0 * a3 * a1  # stationary points: a1 + 2 a2 mu + 3 a3 mu^2 = 0
    if disc >= 0.0 and a3 > 0.0:
        sq = math.sqrt(disc)
        for mu in ((-2.0 * a2 - sq) / (6.0 * a3), (-2.0 * a2 + sq) / (6.0 * a3)):
            if lo <= mu <= hi:
                g = _cubic(mu, a1, a2, a3)
                if g < best:
                    best = g
    return best


@kernel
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
    best = _cubic_min(a1, a2, a3, lo, hi) / k
    if best < 0.0:
        best = 0.0
    return best


@kernel
def _scatter_bound_sq(S, Q, k, rlo, rhi, qmin):
    """Lower bound on mean * population variance when the unknown distances' sum of
    squares is at least ``qmin`` (m^2) and their sum R lies in [rlo, rhi].

    With mu = (S + R) / k: k * scatter = mu (Q + Qr - k mu^2) >= mu (Q + qmin - k mu^2),
    a concave function of mu > 0, so its least value on the interval is at an end.
    """
    lo = (S + rlo) / k
    hi = (S + rhi) / k
    if hi < lo:
        hi = lo
    a = lo * (Q + qmin - k * lo * lo)
    b = hi * (Q + qmin - k * hi * hi)
    best = (a if a < b else b) / k
    if best < 0.0:
        best = 0.0
    return best


@kernel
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


@kernel
def insert_top(top_sc, top_et, top_idx, nfill, sc, et, idx, k, top_m):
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


@kernel
def separated(idx, m, nx, dist, min_sep):
    """True if sample nx is at least ``min_sep`` (m) from each of ``idx[0..m-1]``."""
    for t in range(m):
        if dist[idx[t], nx] < min_sep:
            return False
    return True


@kernel
def evaluate(idx, pr, tau, k, check_span, span_limit, min_sep, d, ang, buf):
    """(ok, e_t, scatter) of formation idx (increasing) as a member of T_tau; members have
    every pair of samples at least ``min_sep`` (m) apart (feasible formations). ``pr`` are
    the pair tables (`Pairs`); ``d``, ``ang``, ``buf`` ``(k,)`` are scratch."""
    W1, Wc, dist, angles = pr.W1, pr.Wc, pr.dist, pr.angles
    et = np.inf
    for t in range(1, k):
        if not separated(idx, t, idx[t], dist, min_sep):
            return False, 0.0, 0.0
    for t in range(k - 1):
        if idx[t + 1] <= idx[t]:
            return False, 0.0, 0.0
        w = W1[idx[t], idx[t + 1]]
        if not (w >= tau and w > NEG):
            return False, 0.0, 0.0
        if w < et:
            et = w
    w = Wc[idx[k - 1], idx[0]]
    if not (w >= tau and w > NEG):
        return False, 0.0, 0.0
    if w < et:
        et = w
    if check_span:
        for t in range(k):
            ang[t] = angles[idx[t]]
        if max_gap(ang, k, buf) >= span_limit:
            return False, 0.0, 0.0
    for t in range(k - 1):
        d[t] = dist[idx[t], idx[t + 1]]
    d[k - 1] = dist[idx[k - 1], idx[0]]
    return True, et, scatter_of(d)




# --------------------------------------------------------------------------- search state
#
# The mutable state of one depth-first search, in arrays so that the shared helpers below
# can update it: the top list, the profile arrays (``out_*``, first ``cap`` leaves), the
# best e_t and its formation, and the counters ``ints = [count, nfill]``.


class State(NamedTuple):
    """Top list ``top_sc``/``top_et`` ``(top_m,)``, ``top_idx`` ``(top_m, k)``; profile
    ``out_et``/``out_sc`` ``(cap,)``; ``best`` ``[best e_t]``, ``best_idx`` ``(k,)``;
    ``ints`` ``[leaf count, top-list fill]``."""

    top_sc: np.ndarray
    top_et: np.ndarray
    top_idx: np.ndarray
    out_et: np.ndarray
    out_sc: np.ndarray
    best: np.ndarray
    best_idx: np.ndarray
    ints: np.ndarray


@kernel
def new_state(sp, init):
    """A fresh `State` for search ``sp`` (`Search`), starting from
    the top list ``init`` (`TopInit`)."""
    k = sp.k
    top_m = sp.top_m
    top_sc = np.full(top_m, np.inf)
    top_et = np.full(top_m, NEG)
    top_idx = np.full((top_m, k), -1, np.int64)
    for q in range(init.fill):
        top_sc[q] = init.sc[q]
        top_et[q] = init.et[q]
        for t in range(k):
            top_idx[q, t] = init.idx[q, t]
    best = np.full(1, NEG)
    if sp.maximize:
        best[0] = sp.et_floor
    ints = np.zeros(2, np.int64)
    ints[1] = init.fill
    return State(top_sc, top_et, top_idx, np.empty(sp.cap), np.empty(sp.cap), best,
                 np.full(k, -1, np.int64), ints)


@kernel
def moved_edges(cur, t, x, pr, tau, k):
    """The two edges of formation ``cur`` (k,) touching position t when its sample moves
    to x: ``(ok, d_in, d_out, w_in, w_out)``; ok False when the order i_1 < ... < i_k
    breaks or an edge is below tau."""
    n = pr.W1.shape[0]
    a = cur[t - 1] if t > 0 else cur[k - 1]
    b = cur[t + 1] if t < k - 1 else cur[0]
    if x < 0 or x >= n or (t > 0 and x <= a) or (t < k - 1 and x >= b):
        return False, 0.0, 0.0, 0.0, 0.0
    w_in = pr.W1[a, x] if t > 0 else pr.Wc[a, x]
    w_out = pr.W1[x, b] if t < k - 1 else pr.Wc[x, b]
    if not (w_in >= tau and w_in > NEG and w_out >= tau and w_out > NEG):
        return False, 0.0, 0.0, 0.0, 0.0
    return True, pr.dist[a, x], pr.dist[x, b], w_in, w_out


@kernel
def polish_seeds(seeds, pr, sp, st):
    """Evaluate the seed formations ``(S, k)`` (rows starting with -1 are skipped), each
    polished by a local search (move one index by up to 3 while the scatter drops), and
    insert them into the top list; every formation inserted is a real member of T_tau,
    evaluated in full (`evaluate`). Seeds only speed up the pruning: they are not
    counted. In a pruned search, a seed more than ``_POLISH_SKIP`` times the worst scatter
    of a full top list is not polished (3,900 seeds at k = 8 took 10 ms).

    A move changes two distances, so the local search updates the distance sums (O(1)
    per move, O(k) for the separation of the moved sample and the span test).
    """
    k = sp.k
    cur = np.empty(k, np.int64)
    dd = np.empty(k)  # dd[t]: distance from sample t to sample t + 1 (cyclically)
    d = np.empty(k)
    ang = np.empty(k)
    buf = np.empty(k)
    for q in range(seeds.shape[0]):
        if seeds[q, 0] < 0:
            continue
        for t in range(k):
            cur[t] = seeds[q, t]
        ok, et, sc = evaluate(cur, pr, sp.tau, k, sp.check_span, sp.span_limit, sp.min_sep,
                               d, ang, buf)
        if not ok:
            continue
        if (sp.prune and st.ints[1] == sp.top_m
                and sc > _POLISH_SKIP * st.top_sc[sp.top_m - 1]):
            continue  # far above a full top list: its local search would not reach it
        ssum = 0.0
        qsum = 0.0
        for t in range(k):
            dd[t] = d[t]
            ssum += d[t]
            qsum += d[t] * d[t]
        mu = ssum / k
        cur_sc = mu * (qsum / k - mu * mu)
        improved = True
        rounds = 0
        while improved and rounds < 50:
            improved = False
            rounds += 1
            for t in range(k):
                tp = t - 1 if t > 0 else k - 1
                for step in (-3, -2, -1, 1, 2, 3):
                    x = cur[t] + step
                    ok2, din, dout, _, _ = moved_edges(cur, t, x, pr, sp.tau, k)
                    if not ok2:
                        continue
                    s2 = ssum - dd[tp] - dd[t] + din + dout
                    q2 = qsum - dd[tp] * dd[tp] - dd[t] * dd[t] + din * din + dout * dout
                    mu2 = s2 / k
                    sc2 = mu2 * (q2 / k - mu2 * mu2)
                    if not (sc2 < cur_sc):
                        continue
                    if not try_move(cur, t, x, pr, k, sp.min_sep, sp.check_span,
                                     sp.span_limit, ang, buf):
                        continue
                    dd[tp] = din
                    dd[t] = dout
                    ssum = s2
                    qsum = q2
                    cur_sc = sc2
                    improved = True
        ok, et, sc = evaluate(cur, pr, sp.tau, k, sp.check_span, sp.span_limit, sp.min_sep,
                               d, ang, buf)
        if ok:  # always true: every accepted move keeps a member of T_tau
            st.ints[1] = insert_top(st.top_sc, st.top_et, st.top_idx, st.ints[1], sc, et,
                                 cur, k, sp.top_m)


@kernel
def try_move(cur, t, x, pr, k, min_sep, check_span, span_limit, ang, buf):
    """Move sample t of formation ``cur`` (k,) to x if it stays feasible (x at least
    ``min_sep`` from the others) and, with ``check_span``, immobilizing; True if moved
    (``cur`` is left as it was otherwise). The order and the two new edges are the
    caller's (`moved_edges`)."""
    old = cur[t]
    cur[t] = x
    good = _separated_all(cur, t, k, pr.dist, min_sep)
    if good and check_span:
        for u in range(k):
            ang[u] = pr.angles[cur[u]]
        good = max_gap(ang, k, buf) < span_limit
    if not good:
        cur[t] = old
    return good


@kernel
def _separated_all(idx, t, k, dist, min_sep):
    """True if sample ``idx[t]`` is at least ``min_sep`` (m) from every other of ``idx``."""
    x = idx[t]
    for u in range(k):
        if u != t and dist[idx[u], x] < min_sep:
            return False
    return True


@kernel
def scatter_cut(m, nx, s, dl, ssum, qsum, pr, bd, sp, worst):
    """True if every completion of the prefix ``idx[:m]`` + sample nx (edge length dl; the
    prefix's distance sums ``ssum``/``qsum``) back to start s has a scatter above ``worst``
    by more than the margins (`_scatter_bound`; ``bd`` is a
    `Bound`): the branch can be cut without changing the top list.

    The distances still to come sum to at least ``max(|c_s - c_l|, h lmin)`` and at most
    ``min(h lmax, boundary arc from nx to s)`` (chords are shorter than the arcs they cut
    off), or to the exact completion range when ``bd.use_ranges``.
    """
    k = sp.k
    hh = k - m
    rlo = pr.dist[nx, s]
    if hh * bd.lmin > rlo:
        rlo = hh * bd.lmin
    rhi = (bd.length - (bd.arc[nx] - bd.arc[s])) * (1.0 + _ARC_REL)
    if hh * bd.lmax < rhi:
        rhi = hh * bd.lmax
    sq = 0.0
    row = -1
    if bd.use_slot:  # a window's tables
        row = bd.slot[k - 1 - m, nx, s] - 1
        if bd.vals[row, 0] > rlo:
            rlo = bd.vals[row, 0]
        if bd.vals[row, 1] < rhi:
            rhi = bd.vals[row, 1]
        if hh >= 2:
            sq = bd.vals[row, 2]
    elif bd.use_ranges:
        h = k - 1 - m
        if bd.ranges[0, h, nx, s] > rlo:
            rlo = bd.ranges[0, h, nx, s]
        if bd.ranges[1, h, nx, s] < rhi:
            rhi = bd.ranges[1, h, nx, s]
        if hh >= 2:  # one distance to come: its square is fixed by the sum already
            sq = bd.ranges[2, h, nx, s]
    sb = _scatter_bound(ssum + dl, qsum + dl * dl, m, k, rlo, rhi)
    if sb * (1.0 - _CUT_REL) - bd.abs_margin > worst:
        return True
    if sq > 0.0:  # the completions' least sum of squares (uneven completions)
        sb = _scatter_bound_sq(ssum + dl, qsum + dl * dl, k, rlo, rhi, sq)
        if sb * (1.0 - _CUT_REL) - bd.abs_margin > worst:
            return True
    if row >= 0 and hh >= 2:  # how evenly the completions can be spread
        sb = _centred_bound(ssum + dl, qsum + dl * dl, m, k, rlo, rhi, bd.cgrid,
                            bd.vals[row, 3:], bd.mu_lo, bd.mu_hi)
        return sb * (1.0 - _CUT_REL) - bd.abs_margin > worst
    return False


@kernel
def _centred_bound(S, Q, m, k, rlo, rhi, cgrid, cent, mu_lo, mu_hi):  # noqa: PLR0913
    """Lower bound on mean * population variance of k distances, m of them known (sum S,
    sum of squares Q), from the centred completion values ``cent`` (G,) of one entry of
    `.window.window_tables`.

    The h + 1 = k - m distances to come, from sample nx back to s, sum to R in [rlo, rhi],
    and for every length c their sum of squared deviations from c is at least
    ``C(c)``, tabulated at ``cgrid``. ``C(c) - (k - m) c^2`` is a minimum of functions
    linear in c, so concave: between two grid lengths it is at least the chord. With the
    mean mu = (S + R) / k in [mu_lo, mu_hi] (the cell), the k deviations from mu sum to at
    least ``Q - 2 mu S + m mu^2 + C(mu)``, so k * scatter is at least mu times that: a cubic
    in mu on each grid interval, minimised exactly. Returns +inf when no mean in the cell
    is possible.
    """
    hh = k - m
    lo = (S + rlo) / k
    hi = (S + rhi) / k
    lo = lo * (1.0 - 1e-12)  # the leaves' own sums round differently
    hi = hi * (1.0 + 1e-12)
    if mu_lo > lo:
        lo = mu_lo
    if mu_hi < hi:
        hi = mu_hi
    if hi < lo:
        return np.inf
    G = cgrid.shape[0]
    best = np.inf
    for g in range(G - 1):
        c0 = cgrid[g]
        c1 = cgrid[g + 1]
        a = lo if lo > c0 else c0
        b = hi if hi < c1 else c1
        if b < a:
            continue
        g0 = cent[g] - hh * c0 * c0
        g1 = cent[g + 1] - hh * c1 * c1
        if c1 > c0:
            slope = (g1 - g0) / (c1 - c0)
            v = _cubic_min(Q + g0 - slope * c0, slope - 2.0 * S, float(k), a, b)
        else:  # a zero-width interval: both values belong to the one length c0
            v = _cubic(c0, Q + max(g0, g1), -2.0 * S, float(k))
        if v < best:
            best = v
    best = best / k
    if best < 0.0:
        best = 0.0
    return best


@kernel
def lex_less(a, b, k):
    """True if the index tuple ``a`` (k,) is lexicographically before ``b`` (k,); False
    when ``b`` is unset (-1s: no formation yet)."""
    if b[0] < 0:
        return False
    for t in range(k):
        if a[t] != b[t]:
            return a[t] < b[t]
    return False


@kernel
def record_leaf(st, sp, idx, et, sc):
    """Count a member ``idx`` (k,) of T_tau with its e_t and scatter: profile arrays, best
    e_t (lexicographically first maximiser, whatever the order the leaves come in) and the
    top list. True when ``stop_after`` leaves have been found."""
    count = st.ints[0]
    if count < sp.cap:
        st.out_et[count] = et
        st.out_sc[count] = sc
    st.ints[0] = count + 1
    if et > st.best[0] or (et == st.best[0] and lex_less(idx, st.best_idx, sp.k)):
        st.best[0] = et
        for t in range(sp.k):
            st.best_idx[t] = idx[t]
    st.ints[1] = insert_top(st.top_sc, st.top_et, st.top_idx, st.ints[1], sc, et, idx, sp.k,
                         sp.top_m)
    return sp.stop_after > 0 and st.ints[0] >= sp.stop_after
