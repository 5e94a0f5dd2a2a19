"""Angle classes and span tests of the non-convex search (see `.span`)."""

from __future__ import annotations

import math

import numpy as np

from ..config import PLANNER_TOL
from .edge_runs import allowed_runs, block_ors, or_run
from .jit import kernel
from .params import AngleClasses

__all__ = ["PAIR_BLOCK", "angle_classes", "span_masks", "span_pairs"]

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
#   close back to the first sample (path masks, `span_masks`).
#
# Angles are handled as *classes* of equal value (a polygon edge is one class), so the
# strict "between a and b" tests are exact class-index ranges; only the "within L" bounds
# carry a margin of ``_SPAN_DELTA`` rad against rounding. The gaps of the prefix are
# computed with the same floating-point operations as the exact leaf test
# (`max_gap`), so a cut never removes a formation that the leaf test accepts.

_SPAN_DELTA = PLANNER_TOL.angle
_CLASS_TOL = PLANNER_TOL.angle_class


@kernel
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
    tol = _CLASS_TOL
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


@kernel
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
    AngleClasses
        These fields:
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
        Mask bit (0..62) of each class, see `_group_classes`.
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
    return AngleClasses(val, cls, ptr, items, sparse, lg, up, dn, group, bits)


@kernel
def span_masks(W1, reach, k, tau, bits, M, work):
    """Angle groups (bits, `angle_classes`) of the samples that can complete a
    partial formation.

    ``M[h, s, nx]`` (nx > s) = union, over every way to add h more samples after nx (forward
    edges >= tau, closing back to s as in ``reach``), of the groups of those h samples;
    ``M[0] = 0``. O(k N^2) by the runs of allowed edges (`.edge_runs`). (Layout
    ``[h, s, nx]``: the search scans nx.) ``M`` is the output buffer ``(k-1, N, N)``
    uint64, overwritten (a fresh array or an earlier output); it is returned. ``work`` is
    a ``(5, N, N)`` uint64 work array, zero at first and then left to later calls (each
    search reuses one: fresh pages cost about 6 us each on a small virtual machine).
    """
    n = W1.shape[0]
    # Mt[h % 2, nx, s]: the level being built and the one before, by rows nx (entries
    # s >= nx are never written: 0)
    Mt = work[:2]
    lo, hi, ptr = allowed_runs(W1, tau)
    # V[q, s]: what q brings to the prefixes that step to it (s < q); each row nx is the
    # OR of V over the runs of its allowed edges (`or_run`)
    V, suf, pre = work[2], work[3], work[4]
    zero = np.uint64(0)
    M[0] = zero
    Mt[0] = zero
    for h in range(1, k - 1):
        rch = reach[h - 1]
        last = Mt[(h - 1) % 2]
        for q in range(n):
            bq = bits[q]
            v = V[q]
            r = rch[q]
            m = last[q]
            for s in range(q):
                v[s] = (bq | m[s]) if r[s] else zero
        block_ors(V, suf, pre)
        out = Mt[h % 2]
        for nx in range(n):
            row = out[nx]
            for s in range(nx):
                row[s] = zero
            for p in range(ptr[nx], ptr[nx + 1]):
                or_run(row, V, suf, pre, lo[p], hi[p], nx)
        dst = M[h]
        for nx in range(n):
            for s in range(n):
                dst[s, nx] = out[nx, s]
    return M


@kernel
def first_above(v, x):
    """Smallest i with v[i] > x (len(v) if none); v increasing."""
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@kernel
def first_at_least(v, x):
    """Smallest i with v[i] >= x (len(v) if none); v increasing."""
    lo, hi = 0, v.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


_PAIR_GROUPS = 16
#: Rows of the pair table built at a time by `span_pairs` before their transposition.
PAIR_BLOCK = 64


@kernel
def span_pairs(W1, reach, tau, group, cls, J, work, Jt):
    """Joint groups of the last two samples of the completions (for r = 2 remaining).

    Coarse groups ``g16 = group * 16 // G`` (G = number of groups, consecutive classes).
    ``J[s, nx, a]`` (nx > s) has bit b iff some completion ``nx -> q1 -> q2 -> s`` (forward
    edges >= tau, closing edge >= tau) has q1 in coarse group a and q2 in coarse group b.
    Returns ``(J (N, N, 16) uint16, g16 of each class (C,), ext (16, 2))`` with ``ext``
    the first / last class of each coarse group (-1 if empty). O(N^2) by the runs of
    allowed edges. ``J`` is the output
    buffer (N, N, 16) uint16, zero wherever nx <= s (a fresh zero array or an earlier
    output: the entries nx > s are all overwritten); it is returned. ``work`` (4, N, N)
    uint16 and ``Jt`` (``PAIR_BLOCK``, 16, N) uint16 are work arrays (any contents).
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
    # every inner loop below runs over s along a contiguous row (vectorised); R holds
    # the row of q's groups masked by q's reachability to s, and the rows of the allowed
    # edges are OR-ed by runs (`.edge_runs`)
    lo, hi, ptr = allowed_runs(W1, tau)
    R, M1t, suf, pre = work[0], work[1], work[2], work[3]
    for q2 in range(n):
        bb = b16[q2]
        for s in range(q2):
            R[q2, s] = bb if reach[0, q2, s] else np.uint16(0)
    # last-sample groups: M1t[q1, s] = groups of q2 > q1 with W1[q1, q2], Wc[q2, s] >= tau
    block_ors(R, suf, pre)
    for q1 in range(n):
        row = M1t[q1]
        for s in range(q1):
            row[s] = 0
        for p in range(ptr[q1], ptr[q1 + 1]):
            or_run(row, R, suf, pre, lo[p], hi[p], q1)
    for q1 in range(n):
        for s in range(q1):
            R[q1, s] = M1t[q1, s] if reach[1, q1, s] else np.uint16(0)
    block_ors(R, suf, pre)
    # the last sample of the stretch of equal coarse groups from each sample on
    gend = np.empty(n, np.int64)
    for q in range(n - 1, -1, -1):
        gend[q] = gend[q + 1] if q + 1 < n and g16[q + 1] == g16[q] else q
    # Jt[nx - b0, a, s] = J[s, nx, a] for a block of rows nx in [b0, b1), then transposed
    # into the layout the search reads (the block stays in cache; memory O(block N))
    for b0 in range(0, n, PAIR_BLOCK):
        b1 = min(n, b0 + PAIR_BLOCK)
        Jt[:] = 0
        for nx in range(b0, b1):
            for p in range(ptr[nx], ptr[nx + 1]):
                a = lo[p]
                while a <= hi[p]:  # the run's stretches of one coarse group each
                    b = min(hi[p], gend[a])
                    or_run(Jt[nx - b0, g16[a]], R, suf, pre, a, b, nx)
                    a = b + 1
        for s in range(b1 - 1):
            for nx in range(max(b0, s + 1), b1):
                for a in range(_PAIR_GROUPS):
                    J[s, nx, a] = Jt[nx - b0, a, s]
    return J, g16c, ext


@kernel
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


@kernel
def _pair_hit(J, X, Y):
    """Some (a in X, b in Y) with bit b of J[a] (16-bit group masks)."""
    for a in range(_PAIR_GROUPS):
        if (X >> a) & 1:
            if (np.int64(J[a]) & Y) != 0:
                return True
    return False


@kernel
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


@kernel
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


@kernel
def _pair_ok(J, gw, gc, gn, ng, ext, up, C):
    """Joint test of the last two samples: ``ng`` large gaps with needs ``gn``, 16-bit
    window masks ``gw[t] = (A, B, I)`` and class ranges ``gc[t]`` (`_windows`)."""
    if ng == 1 and gn[0] == 1:
        Iw = gw[0, 2]
        if _pair_hit(J, Iw, 0xFFFF) or _pair_hit(J, 0xFFFF, Iw):
            return True
        return _pair_split_hit(J, gw[0, 0], gw[0, 1], gc[0, 0, 0], gc[0, 0, 1], gc[0, 1, 0],
                               gc[0, 1, 1], ext, up, C)
    if ng == 1:  # one gap needing both samples
        return _pair_split_hit(J, gw[0, 0], gw[0, 1], gc[0, 0, 0], gc[0, 0, 1], gc[0, 1, 0],
                               gc[0, 1, 1], ext, up, C)
    X, Y = gw[0, 2], gw[1, 2]  # two gaps, one sample each
    return _pair_hit(J, X, Y) or _pair_hit(J, Y, X)


@kernel(inline="always")
def _gap_need(g, L):
    if g < L:
        return 0
    if g < 2.0 * L + _SPAN_DELTA:
        return 1
    return 2


@kernel(inline="always")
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


@kernel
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


@kernel
def prefix_gaps(sv, sc, m, L, C, up, dn, gaps, needs, wins):
    """Gaps of the sorted prefix angles ``sv[:m]`` (classes ``sc[:m]``), their needs and
    window ranges (``wins[t]``, see `_windows`). Returns the total need."""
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


@kernel(inline="always")
def split_ok(x, cx, m, need0, r, q0, pm, Jrow, tt, wk):
    """Span test of the prefix (m samples, total need need0) plus one sample (angle x,
    class cx) with r more samples of index >= q0 from the path mask pm (``Jrow``: row of
    the pair table ``J``). ``tt`` are the span-test tables (`SpanTest`),
    ``wk`` the prefix's gaps / windows and work buffers (`SplitWork`).
    Equivalent to the prefix test on the merged sorted angles."""
    L, C, up, dn, sparse, lg, group, use_pairs, g16c, ext = tt
    sv, sc, needs, wins, tmp, gw, gc, gn = wk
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
            ng = _record_gap(wins[u], needs[u], ng, C, g16c, gw, gc, gn)
    if n1 > 0:
        _windows(ca, cx, C, up, dn, tmp)
        if not _gap_ok(tmp, n1, forced, q0, C, sparse, lg, group, pm):
            return False
        if pairs:
            ng = _record_gap(tmp, n1, ng, C, g16c, gw, gc, gn)
    if n2 > 0:
        _windows(cx, cb, C, up, dn, tmp)
        if not _gap_ok(tmp, n2, forced, q0, C, sparse, lg, group, pm):
            return False
        if pairs:
            ng = _record_gap(tmp, n2, ng, C, g16c, gw, gc, gn)
    if pairs and not _pair_ok(Jrow, gw, gc, gn, ng, ext, up, C):
        return False
    return True


@kernel
def _record_gap(w, nd, ng, C, g16c, gw, gc, gn):
    """Store gap ``ng`` (windows ``w`` (3, 2), need ``nd``) for the joint pair test: its
    16-bit class masks in ``gw``, windows in ``gc``, need in ``gn``; return ``ng + 1``."""
    for v in range(3):
        gw[ng, v] = _mask16(w[v, 0], w[v, 1], C, g16c)
        gc[ng, v, 0] = w[v, 0]
        gc[ng, v, 1] = w[v, 1]
    gn[ng] = nd
    return ng + 1


@kernel
def _gap_ok(w, nd, forced, q0, C, sparse, lg, group, pm):
    """A large gap with windows w (`_windows`) and need nd can be closed: one
    sample in both windows when it gets exactly one (forced, nd 1), else samples in each."""
    if forced and nd == 1:
        return _range_ok(w[2, 0], w[2, 1], q0, C, sparse, lg, group, pm)
    if not _range_ok(w[0, 0], w[0, 1], q0, C, sparse, lg, group, pm):
        return False
    return _range_ok(w[1, 0], w[1, 1], q0, C, sparse, lg, group, pm)


@kernel
def insert_sorted(sv, sc, m, x, cx, dv, dc):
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


