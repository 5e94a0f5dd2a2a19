"""Planner: exactness against brute force, analytic cases, certification, invariances."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robocage import cspace
from robocage.errors import InvalidParameterError, InvalidShapeError, NotCageableError
from robocage.immobilization import positively_spans
from robocage.planner import (
    Plan,
    brute_force_search,
    build_tables,
    canonical_frame,
    fast_search,
    plan,
    tau_profile,
)
from robocage.shapes import (
    Disk,
    Polygon,
    paper_object,
    parse_shape,
    polygon,
    rectangle,
    regular_polygon,
    rotation,
)

L_SHAPE = polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], name="L")


def _same(fast, brute, n_cands=5):
    assert fast.tau_max == brute.tau_max
    assert fast.count == brute.count
    assert fast.tau_max_indices == brute.tau_max_indices
    assert fast.candidates[:n_cands] == brute.candidates[:n_cands]


@st.composite
def convex_polygons(draw):
    n = draw(st.integers(3, 7))
    pts = np.array(draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
                                 min_size=n, max_size=n)))
    hull = shapely.MultiPoint(pts).convex_hull
    if hull.geom_type != "Polygon" or hull.area < 0.05:
        return None
    try:
        return Polygon(np.asarray(hull.exterior.coords)[:-1])
    except InvalidShapeError:
        return None


@pytest.mark.parametrize("k", [3, 4, 5])
@settings(max_examples=8, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=convex_polygons(), n=st.integers(12, 22), r=st.sampled_from([0.0, 0.1]),
       alpha=st.sampled_from([0.0, 0.5, 0.7, 1.0]))
def test_fast_equals_brute_force_convex_polygons(k, shape, n, r, alpha):
    assume(shape is not None)
    t = build_tables(shape, r, samples=n)
    assert t.monotone
    _same(fast_search(t, k, alpha), brute_force_search(t, k, alpha))
    # a short top list fills from the seeds, which switches on the windowed search
    _same(fast_search(t, k, alpha, top_m=3), brute_force_search(t, k, alpha, top_m=3), 3)


@pytest.mark.parametrize("k", [3, 4, 5])
@settings(max_examples=6, derandomize=True, deadline=None)
@given(R=st.floats(0.2, 1.5), r=st.floats(0.0, 0.3), n=st.integers(12, 24))
def test_fast_equals_brute_force_disks(k, R, r, n):
    t = build_tables(Disk(R), r, samples=n)
    _same(fast_search(t, k), brute_force_search(t, k))
    _same(fast_search(t, k, top_m=2), brute_force_search(t, k, top_m=2), 2)


@pytest.mark.parametrize("letter,k,top_m", [("a", 5, 8), ("b", 4, 64), ("c", 5, 4)])
def test_fast_equals_brute_force_paper_objects(letter, k, top_m):
    t = build_tables(paper_object(letter), 0.15, samples=34)
    _same(fast_search(t, k, top_m=top_m), brute_force_search(t, k, top_m=top_m), top_m)


@pytest.mark.parametrize("spec,k,n,top_m", [("rect:0.8,0.3", 4, 60, 8),
                                             ("rect:0.8,0.3", 5, 40, 6),
                                             ("paper:a", 5, 44, 16), ("paper:b", 4, 48, 12),
                                             ("regular:6,0.5", 4, 48, 6)])
def test_aspiration_rounds_keep_the_top_list(monkeypatch, spec, k, n, top_m):
    """The aspiration cut (sentinel-padded top list, widened round by round) gives the
    brute-force top list exactly, and the sentinel rounds really run."""
    from robocage.planner import cells as S
    from robocage.shapes import parse_shape

    rounds = []
    real = S._with_sentinels

    def spy(init, cut, n_, *a):
        rounds.append(cut)
        return real(init, cut, n_, *a)

    monkeypatch.setattr(S, "_with_sentinels", spy)
    monkeypatch.setattr(S, "_ASPIRATION_MIN_GAIN", 0.0)
    monkeypatch.setattr(S, "_ASPIRATION_MIN_COUNT", 1)
    t = build_tables(parse_shape(spec), 0.15, samples=n)
    _same(fast_search(t, k, top_m=top_m), brute_force_search(t, k, top_m=top_m), top_m)
    assert rounds and all(b > a for a, b in zip(rounds, rounds[1:]))


@pytest.mark.parametrize("n", [40, 60])
def test_aspiration_past_members_far_below_the_cut(monkeypatch, n):
    """The 5-point star at k = 5: the first round's members are its symmetric formations
    (zero scatter up to rounding), far below the cut, so the next cut grows by the
    largest factor at once; the top list is still the brute force's."""
    from robocage.planner import cells as S

    stalls = []
    real = S._aspiration_growth

    def spy(found, top_m, k, stalled=False):
        stalls.append(stalled)
        return real(found, top_m, k, stalled)

    monkeypatch.setattr(S, "_aspiration_growth", spy)
    monkeypatch.setattr(S, "_ASPIRATION_MIN_GAIN", 0.0)
    monkeypatch.setattr(S, "_ASPIRATION_MIN_COUNT", 1)
    star = ("polygon:0,0.5;-0.117557,0.161803;-0.475528,0.154508;-0.190211,-0.061803;"
            "-0.293893,-0.404508;0,-0.2;0.293893,-0.404508;0.190211,-0.061803;"
            "0.475528,0.154508;0.117557,0.161803")
    t = build_tables(parse_shape(star), 0.15, samples=n)
    _same(fast_search(t, 5, top_m=16, exact_count_limit=0), brute_force_search(t, 5, top_m=16),
          16)
    assert stalls and stalls[0]  # the first round's members lay far below its cut


@settings(max_examples=200, derandomize=True, deadline=None)
@given(known=st.lists(st.floats(0.05, 2.0), min_size=1, max_size=6),
       rest=st.lists(st.floats(0.05, 2.0), min_size=1, max_size=6),
       slack=st.floats(0.0, 0.5), qslack=st.floats(0.0, 1.0))
def test_scatter_bounds_never_exceed_the_scatter(known, rest, slack, qslack):
    """Both lower bounds of the pruned search (equal split of the remaining sum, and the
    least sum of squares of the completions) stay below the true scatter of a formation
    whose remaining distances have that sum and at least that sum of squares."""
    from robocage._kernels.toplist import _scatter_bound, _scatter_bound_sq

    d = np.array(known + rest)
    k, m = len(d), len(known)
    true = float(d.mean() * d.var())
    S, Q = float(np.sum(known)), float(np.sum(np.square(known)))
    R, Qr = float(np.sum(rest)), float(np.sum(np.square(rest)))
    lo, hi = R - slack, R + slack
    eps = 1e-9 * max(1.0, true)
    assert _scatter_bound(S, Q, m, k, lo, hi) <= true + eps
    assert _scatter_bound_sq(S, Q, k, lo, hi, Qr * (1.0 - qslack)) <= true + eps
    # exact when everything is known: the squares bound is the scatter itself
    assert _scatter_bound_sq(S, Q, k, R, R, Qr) == pytest.approx(true, rel=1e-9, abs=1e-12)


@settings(max_examples=300, derandomize=True, deadline=None)
@given(known=st.lists(st.floats(0.05, 2.0), min_size=1, max_size=6),
       rest=st.lists(st.floats(0.05, 2.0), min_size=2, max_size=6),
       below=st.floats(0.0, 0.3), above=st.floats(0.0, 0.3),
       inner=st.floats(0.0, 1.0), qslack=st.floats(0.0, 1.0))
def test_centred_bound_never_exceeds_the_scatter(known, rest, below, above, inner, qslack):
    """The centred bound of the mu-cells stays below the true scatter of a formation
    whose mean lies in the cell and whose completion has, at each grid length c, a sum of
    squared deviations from c at least the tabulated one."""
    from robocage._kernels.toplist import _centred_bound

    d = np.array(known + rest)
    k, m = len(d), len(known)
    true = float(d.mean() * d.var())
    mu = float(d.mean())
    lo, hi = mu - below, mu + above
    grid = np.array([lo, lo + inner * (hi - lo), hi])
    r = np.array(rest)
    cent = np.array([np.sum((r - c) ** 2) for c in grid]) * (1.0 - qslack)
    S, Q = float(np.sum(known)), float(np.sum(np.square(known)))
    R = float(np.sum(rest))
    got = _centred_bound(S, Q, m, k, R, R, grid, cent, lo, hi)
    assert got <= true + 1e-9 * max(1.0, true)
    if qslack == 0.0 and below == above == 0.0:  # everything known: exact
        assert got == pytest.approx(true, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("k", [3, 4, 5])
def test_completion_tables_match_enumeration(k):
    """completion_ranges against brute force: for every (h, nx, s), the least and largest
    sum of the remaining distances and their least sum of squares over all completions
    nx < i_1 < ... < i_h with forward edges >= tau that close back to s."""
    from itertools import combinations

    from robocage import _kernels as K
    from robocage.planner.runs import reach_tables

    t = build_tables(rectangle(0.8, 0.3), 0.15, samples=14)
    w = t.W1[np.isfinite(t.W1)]
    tau = float(np.quantile(w, 0.3))  # some pairs allowed, some not
    reach, _ = reach_tables(t, k, tau)
    rng = K.completion_ranges(t.W1, t.dist, reach, k, tau)
    assert reach.any() and not reach.all()
    n = t.n
    for h in range(k - 1):
        for s in range(n):
            for nx in range(s + 1, n):
                sums, squares = [], []
                for mid in combinations(range(nx + 1, n), h):
                    path = (nx, *mid)
                    if any(t.W1[a, b] < tau for a, b in zip(path, path[1:])):
                        continue
                    if t.Wc[path[-1], s] < tau:
                        continue
                    d = [t.dist[a, b] for a, b in zip(path, path[1:])] + [t.dist[path[-1], s]]
                    sums.append(sum(d))
                    squares.append(sum(x * x for x in d))
                assert bool(reach[h, nx, s]) == bool(sums)
                if sums:
                    assert rng[0, h, nx, s] == pytest.approx(min(sums), rel=1e-12)
                    assert rng[1, h, nx, s] == pytest.approx(max(sums), rel=1e-12)
                    assert rng[2, h, nx, s] == pytest.approx(min(squares), rel=1e-12)


@pytest.mark.parametrize("r", [0.0, 0.15])
def test_perimeter_bounds_of_blocks_hold_every_cycle(r):
    """The block bounds against every 4-cycle at 48 samples: below / above its least /
    largest perimeter; the samples' own programme when an edge lies inside a block (robots
    of no size, or blocks wider than 2 r)."""
    from itertools import combinations

    from robocage import _kernels as K
    from robocage._kernels.tables import _block_tables

    t = build_tables(parse_shape("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"), r, samples=48)
    tau = float(np.quantile(t.W1[np.isfinite(t.W1)], 0.3))
    edges = [[t.dist[a, b] for a, b in zip(c, c[1:])] + [t.dist[c[-1], c[0]]]
             for c in combinations(range(t.n), 4)
             if all(t.W1[a, b] >= tau for a, b in zip(c, c[1:])) and t.Wc[c[-1], c[0]] >= tau]
    assert edges
    per = [sum(e) for e in edges]
    exact = K.perimeter_range(t.W1, t.Wc, t.dist, 4, tau)
    used = set()
    for B in (2, 3, 4, 8):
        lo, hi, xmax, ymin = K.perimeter_bounds(t.W1, t.Wc, t.dist, 4, tau, B)
        assert lo <= min(per) * (1 + 1e-12) and hi >= max(per) * (1 - 1e-12)
        # no cycle's shortest edge above xmax, no cycle's longest edge below ymin
        assert xmax >= max(min(e) for e in edges) and ymin <= min(max(e) for e in edges)
        blocks = bool(_block_tables(t.W1, t.Wc, t.dist, tau, B)[0])
        used.add(blocks)
        if not blocks:
            assert (lo, hi, xmax, ymin) == (*exact, np.inf, -np.inf)
        else:
            assert lo < exact[0] or hi > exact[1]
            assert np.isfinite(xmax) and np.isfinite(ymin)
    assert used == ({False} if r == 0.0 else {True, False})


@pytest.mark.parametrize(("spec", "k", "q"), [
    ("rect:0.8,0.3", 3, 0.0), ("rect:0.8,0.3", 5, 0.3),
    ("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1", 4, 0.3)])
def test_perimeter_range_matches_enumeration(spec, k, q):
    """perimeter_range and the block bounds against every k-cycle i_1 < ... < i_k with
    forward edges and the closing edge >= tau: the least and the largest sum of adjacent
    distances."""
    from itertools import combinations

    from robocage import _kernels as K

    t = build_tables(parse_shape(spec), 0.15, samples=16)
    w = t.W1[np.isfinite(t.W1)]
    tau = float(np.quantile(w, q))
    per = []
    for c in combinations(range(t.n), k):
        if all(t.W1[a, b] >= tau for a, b in zip(c, c[1:])) and t.Wc[c[-1], c[0]] >= tau:
            per.append(sum(t.dist[a, b] for a, b in zip(c, c[1:])) + t.dist[c[-1], c[0]])
    assert per
    for lo, hi in (K.perimeter_range(t.W1, t.Wc, t.dist, k, tau),
                   K.perimeter_bounds(t.W1, t.Wc, t.dist, k, tau, 1)[:2]):
        assert lo == pytest.approx(min(per), rel=1e-12)
        assert hi == pytest.approx(max(per), rel=1e-12)
    # the blocks' bounds hold every cycle (they may be wider)
    lo, hi = K.perimeter_bounds(t.W1, t.Wc, t.dist, k, tau, 2)[:2]
    assert lo <= min(per) and hi >= max(per)
    # no cycle at all above the largest weight
    top = float(w.max()) + 1.0
    assert K.perimeter_range(t.W1, t.Wc, t.dist, k, top) == (np.inf, -np.inf)


@pytest.mark.parametrize("k", [3, 4, 5])
def test_polish_et_is_a_local_optimum_below_tau_max(k):
    """polish_et returns a real immobilizing feasible formation whose e_t it reports, no
    single move of one sample by 1-16 samples raises that e_t (checked by full
    evaluation), and it is at most tau_max of the brute-force search."""
    from robocage import _kernels as K
    from robocage.immobilization import ANGLE_TOL
    from robocage.planner.runs import spaced_seeds

    t = build_tables(parse_shape("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"), 0.15, samples=40)
    pr = K.Pairs(t.W1, t.Wc, t.dist, t.angles)
    lim = math.pi - ANGLE_TOL
    et, idx = K.polish_et(spaced_seeds(t.n, k), pr, lim, k, float(t.min_sep))
    scratch = (np.empty(k), np.empty(k), np.empty(k))
    ok, et0, _ = K.toplist.evaluate(idx, pr, -np.inf, k, True, lim, float(t.min_sep), *scratch)
    assert ok and et0 == et
    for u in range(k):
        for step in (-16, -8, -4, -2, -1, 1, 2, 4, 8, 16):
            tr = idx.copy()
            tr[u] += step
            if not 0 <= tr[u] < t.n:
                continue
            ok2, et2, _ = K.toplist.evaluate(tr, pr, -np.inf, k, True, lim, float(t.min_sep),
                                             *scratch)
            assert not (ok2 and et2 > et), (u, step)
    assert et <= brute_force_search(t, k).tau_max


@pytest.mark.parametrize("k", [3, 4])
def test_coarse_lower_bound_is_the_coarse_tau_max(k):
    """The coarse bound of tau_max (non-convex) is the brute-force tau_max on every 4th
    sample, which is at most the brute-force tau_max on all of them; a known lower bound
    above it is kept."""
    from robocage.planner.span_search import _coarse_lower_bound, _coarse_tables

    t = build_tables(parse_shape("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"), 0.15, samples=72)
    coarse = brute_force_search(_coarse_tables(t), k).tau_max
    full = brute_force_search(t, k).tau_max
    got = _coarse_lower_bound(t, k, -np.inf)
    assert coarse is not None and got == coarse <= full
    assert _coarse_lower_bound(t, k, full) == full


def test_span_tables_match_enumeration():
    """span_masks and span_pairs (k = 4) against brute force over every completion
    nx -> q1 -> q2 -> s (forward edges and the closing edge >= tau) of a non-convex shape:
    M[h, s, nx] holds the groups of the h samples added, J[s, nx, a] bit b the coarse
    groups (a, b) of (q1, q2)."""
    from robocage import _kernels as K
    from robocage.planner.runs import reach_tables
    from robocage.planner.span_search import _SpanTables

    t = build_tables(parse_shape("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"), 0.15, samples=24)
    assert not t.monotone
    w = t.W1[np.isfinite(t.W1)]
    tau = float(np.quantile(w, 0.3))
    k = 4
    sp = _SpanTables(t)
    reach, _ = reach_tables(t, k, tau)
    n = t.n
    mwork = np.zeros((5, n, n), np.uint64)  # zero at first, then left to later calls
    pwork = np.full((4, n, n), 0xFFFF, np.uint16)  # any contents
    prow = np.full((K.PAIR_BLOCK, 16, n), 0xFFFF, np.uint16)
    M = K.span_masks(t.W1, reach, k, tau, sp.bits, np.empty((k - 1, n, n), np.uint64), mwork)
    J, g16c, _ = K.span_pairs(t.W1, reach, tau, sp.group, sp.cls,
                              np.zeros((n, n, 16), np.uint16), pwork, prow)
    g16 = g16c[sp.cls]
    refM = np.zeros_like(M)
    refJ = np.zeros_like(J)
    ok = (t.W1 >= tau) & np.isfinite(t.W1)
    close = (t.Wc >= tau) & np.isfinite(t.Wc)
    for s in range(n):
        for nx in range(s + 1, n):
            for q1 in range(nx + 1, n):
                if not ok[nx, q1]:
                    continue
                if close[q1, s]:
                    refM[1, s, nx] |= sp.bits[q1]
                for q2 in range(q1 + 1, n):
                    if ok[q1, q2] and close[q2, s]:
                        refM[2, s, nx] |= sp.bits[q1] | sp.bits[q2]
                        refJ[s, nx, g16[q1]] |= np.uint16(1 << g16[q2])
    assert refJ.any() and np.array_equal(J, refJ)
    assert np.array_equal(M[1:], refM[1:]) and not M[0].any()
    # an earlier output as the buffer, and the work arrays of an earlier call (the search
    # reuses both), give the tables of fresh arrays at another threshold
    tau2 = float(np.quantile(w, 0.6))
    reach2, _ = reach_tables(t, k, tau2)
    fresh = (K.span_masks(t.W1, reach2, k, tau2, sp.bits, np.empty_like(M),
                          np.zeros_like(mwork)),
             K.span_pairs(t.W1, reach2, tau2, sp.group, sp.cls, np.zeros_like(J),
                          np.zeros_like(pwork), np.zeros_like(prow))[0])
    reused = (K.span_masks(t.W1, reach2, k, tau2, sp.bits, M, mwork),
              K.span_pairs(t.W1, reach2, tau2, sp.group, sp.cls, J, pwork, prow)[0])
    assert not np.array_equal(fresh[1], refJ)  # the threshold changed the table
    assert all(np.array_equal(a, b) for a, b in zip(fresh, reused, strict=True))


@pytest.mark.parametrize(("n", "k"), [(40, 4), (130, 4), (130, 6), (171, 5)])
def test_span_tables_by_runs_match_the_edge_loops(n, k):
    """span_masks and span_pairs OR whole runs of allowed edges by blocks of rows: on random
    tables (weights smooth in the index gap plus noise: runs of every length, across
    blocks; random reachability; groups in stretches along the samples) they equal the
    unions over the allowed edges one by one."""
    from robocage import _kernels as K

    rng = np.random.default_rng(n + k)
    gap = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) / n
    W1 = np.sin(np.pi * gap) + rng.uniform(-0.3, 0.3, (n, n))
    W1[rng.uniform(size=(n, n)) < 0.03] = -np.inf
    tau = 0.5
    reach = rng.uniform(size=(k - 1, n, n)) < 0.6
    C = 37
    cls = np.minimum((np.arange(n) * C) // n + rng.integers(0, 2, n), C - 1)
    group = (np.arange(C) * 23) // C
    bits = (np.uint64(1) << group[cls].astype(np.uint64)).astype(np.uint64)
    ok = (W1 >= tau) & np.isfinite(W1)
    # the masks, edge by edge
    Mt = np.zeros((k - 1, n, n), np.uint64)
    for h in range(1, k - 1):
        for nx in range(n):
            for q in np.flatnonzero(ok[nx, nx + 1:]) + nx + 1:
                add = np.where(reach[h - 1, q, :nx], bits[q] | Mt[h - 1, q, :nx], 0)
                Mt[h, nx, :nx] |= add.astype(np.uint64)
    M = K.span_masks(W1, reach, k, tau, bits, np.full((k - 1, n, n), 7, np.uint64),
                     np.zeros((5, n, n), np.uint64))
    assert Mt[k - 2].any() and np.array_equal(M, Mt.transpose(0, 2, 1))
    # the pair table, edge by edge
    J, g16c, _ = K.span_pairs(W1, reach, tau, group, cls, np.zeros((n, n, 16), np.uint16),
                              np.full((4, n, n), 9, np.uint16),
                              np.full((K.PAIR_BLOCK, 16, n), 9, np.uint16))
    g16 = g16c[cls]
    R = np.where(reach[0], (1 << g16)[:, None], 0).astype(np.uint16)
    M1 = np.zeros((n, n), np.uint16)
    for q1 in range(n):
        for q2 in np.flatnonzero(ok[q1, q1 + 1:]) + q1 + 1:
            M1[q1, :q1] |= R[q2, :q1]
    R2 = np.where(reach[1], M1, 0).astype(np.uint16)
    ref = np.zeros((n, n, 16), np.uint16)
    for nx in range(n):
        for q1 in np.flatnonzero(ok[nx, nx + 1:]) + nx + 1:
            ref[:nx, nx, g16[q1]] |= R2[q1, :nx]
    assert len(set(g16)) > 8 and ref.any() and np.array_equal(J, ref)


@pytest.mark.parametrize("k", [3, 4, 6])
def test_window_tables_match_the_dense_tables(k):
    """The sparse tables of an edge window equal the dense programmes on the windowed
    weights, entry for entry (the centred values too: the least-squares programme on the
    distances' deviations from each grid length; the last level only where the first
    edge is allowed), and the shared maps are clean again after each window (reused
    across three windows, as the mu-cells do)."""
    from robocage import _kernels as K
    from robocage.planner.runs import sorted_rows

    t = build_tables(rectangle(0.8, 0.3), 0.15, samples=60)
    tau = float(fast_search(t, k, alpha=0.8).tau)  # T_tau is not empty
    dord, dsort = sorted_rows(t)
    reach = np.zeros((k - 1, t.n, t.n), dtype=bool)
    slot = np.zeros((k - 1, t.n, t.n), dtype=np.int32)
    cgrid = np.array([0.5, 0.7, 0.9]) * t.samples.length / k
    vals = np.empty((2, 6))  # small: the value table and the entry list must grow
    ent = np.empty(4, dtype=np.int64)
    starts = np.empty(t.n, dtype=bool)
    bits = np.empty((k - 1, t.n, (t.n + 63) // 64), dtype=np.uint64)
    heads = np.empty((2, t.n), dtype=np.int64)
    el = K.edge_lists(t.W1, t.Wc, dord, dsort, tau)
    per = t.samples.length / k
    seen = []
    for lo, hi in [(0.6 * per, 1.1 * per), (0.2, 0.35), (0.0, 10.0)]:
        inwin = (t.dist >= lo) & (t.dist <= hi)
        W1w = np.where(inwin, t.W1, -np.inf)
        Wcw = np.where(inwin, t.Wc, -np.inf)
        ref, count = K.reach_tables(W1w, Wcw, k, tau)
        # only the entries (h, nx, s) that k - 1 - h forward edges reach from s (at the
        # last level: the first edge s -> nx is allowed)
        step = (W1w >= tau).astype(np.int64)
        fwd = step.copy()
        for h in range(k - 2, -1, -1):
            ref[h] &= fwd.T > 0
            fwd = np.minimum(fwd @ step, 1)
        ref_rng = K.completion_ranges(W1w, t.dist, ref, k, tau)
        ref_cent = [K.completion_ranges(W1w, np.abs(t.dist - c), ref, k, tau)[2] for c in cgrid]
        assert K.window_closes(t.W1, el, k, lo, hi, bits, heads) == (count > 0)
        closes, ent, vals, used = K.window_tables(t.W1, el, k, lo, hi, cgrid, reach, False,
                                                  slot, vals, ent, starts, bits, heads)
        assert closes == (count > 0)
        # the first indices of the window's cycles: some forward edge s -> nx in the
        # window closes through nx
        first = [any(W1w[s_, nx] >= tau and ref[k - 2, nx, s_] for nx in range(s_ + 1, t.n))
                 for s_ in range(t.n)]
        assert list(starts) == first
        seen.append((closes, used))
        assert (reach == ref).all() and used == int(ref.sum())
        assert ((slot > 0) == ref).all()
        rows = slot[ref] - 1
        assert sorted(rows) == list(range(used))
        assert np.array_equal(vals[rows, :3].T, ref_rng[:, ref])
        for g in range(3):
            assert np.allclose(vals[rows, 3 + g], ref_cent[g][ref], rtol=1e-12, atol=1e-15)
        K.clear_window(reach, False, slot, ent, used)
        assert not reach.any() and not slot.any()
        # the span-aware search's layout, reach[h, s, nx]
        _, ent, vals, used_t = K.window_tables(t.W1, el, k, lo, hi, cgrid, reach, True,
                                               slot, vals, ent, starts, bits, heads)
        assert used_t == used and (reach == ref.transpose(0, 2, 1)).all()
        K.clear_window(reach, True, slot, ent, used_t)
        assert not reach.any() and not slot.any()
    assert seen[0][0] and seen[2][0] and seen[1][1] < seen[0][1] < seen[2][1], seen


def test_aspiration_sentinels_and_growth():
    from robocage._kernels import TopInit
    from robocage.planner.cells import _aspiration_growth, _with_sentinels

    sc = np.array([1.0, 2.0, 5.0, np.inf])
    et = np.array([0.3, 0.2, 0.1, -np.inf])
    idx = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 4], [-1, -1, -1]])
    s2, e2, i2, fill = _with_sentinels(TopInit(sc, et, idx, 3), 2.5, 9)
    assert fill == 4 and list(s2) == [1.0, 2.0, 2.5, 2.5]
    assert list(e2[2:]) == [-np.inf, -np.inf] and (i2[2:] == 9).all()
    assert (i2[:2] == idx[:2]).all() and (idx[2] == [0, 2, 4]).all()  # input untouched
    # a sentinel of an earlier round is replaced even below the new cut
    s3, _, i3, _ = _with_sentinels(TopInit(s2, e2, i2, 4), 3.0, 9)
    assert list(s3) == [1.0, 2.0, 3.0, 3.0] and (i3[2:] == 9).all()
    # members grow like cut^((k-1)/2): 8 of 64 found at k = 3 asks for 8x more cut (x1.5)
    assert _aspiration_growth(8, 64, 3) == pytest.approx(12.0)
    assert _aspiration_growth(0, 64, 3) == 64.0 and _aspiration_growth(60, 64, 7) == 4.0
    # a round that found nothing new: the largest step
    assert _aspiration_growth(39, 64, 5, stalled=True) == 64.0


U_SHAPE = polygon([[0, 0], [1.2, 0], [1.2, 1.0], [0.8, 1.0], [0.8, 0.4], [0.4, 0.4],
                   [0.4, 1.0], [0, 1.0]], name="U")


@pytest.mark.parametrize("shape,r", [(L_SHAPE, 0.1), (U_SHAPE, 0.05), (U_SHAPE, 0.0)],
                         ids=["L", "U", "U-points"])
@pytest.mark.parametrize("k", [3, 4, 5])
def test_fast_equals_brute_force_nonconvex(shape, r, k):
    t = build_tables(shape, r, samples=26)
    assert not t.monotone
    _same(fast_search(t, k), brute_force_search(t, k))


@pytest.mark.parametrize("k", [3, 4])
def test_nonconvex_pruned_search_keeps_the_top_list(k):
    t = build_tables(L_SHAPE, 0.1, samples=26)
    f = fast_search(t, k, top_m=4, exact_count_limit=0)
    b = brute_force_search(t, k, top_m=4)
    if k == 3:  # counted by bit rows whatever the limit; only the top list is pruned
        assert f.count_exact and f.count == b.count
    else:
        assert not f.count_exact and f.count >= b.count
    assert f.tau_max == b.tau_max and f.candidates == b.candidates


@pytest.mark.parametrize("k", [3, 4, 5, 6])
def test_disk_tau_max_is_analytic(k):
    R, r = 0.5, 0.15
    t = build_tables(Disk(R), r, samples=60 * k)
    exact = 2 * (R + r) * (1 - math.sin(math.pi / k))
    assert fast_search(t, k).tau_max == pytest.approx(exact, abs=1e-12)
    # off-lattice sampling: within the chord error of one sample spacing
    t2 = build_tables(Disk(R), r, samples=60 * k + 1)
    got = fast_search(t2, k).tau_max
    assert exact - (R + r) * 2 * math.pi / (60 * k + 1) <= got <= exact + 1e-12


def _least_k(shape, r, n=60):
    t = build_tables(shape, r, samples=n)
    for k in range(3, 9):
        if fast_search(t, k).tau_max is not None:
            return k
    return None


@pytest.mark.parametrize("shape,expected", [
    (rectangle(1.0, 0.6), 4),
    (polygon([[0, 0], [1, 0], [1.4, 0.6], [0.4, 0.6]]), 4),  # parallelogram
    (regular_polygon(4, 0.5), 4),
    (polygon([[0, 0], [1, 0], [0.3, 0.8]]), 3),
    (regular_polygon(5, 0.5), 3),
    (regular_polygon(6, 0.5), 3),
    (polygon([[0, 0], [1, 0], [1.2, 0.5], [0.1, 0.7]]), 3),  # trapezoid-ish quadrilateral
    (polygon([[0, 0], [1, 0], [1.4, 0.6], [0.45, 0.6]]), 3),  # almost a parallelogram
])
def test_point_robots_need_four_only_for_parallelograms(shape, expected):
    assert _least_k(shape, 0.0) == expected


def _check_plan(p, require=0.01):
    assert p.accepted and p.verdict == "caged" and p.eps_star >= require
    r = p.robot_radius
    assert np.allclose(p.shape.signed_distance(p.contact_points), r, atol=1e-9)
    assert positively_spans(p.normals)
    assert np.allclose(p.robot_positions, p.contact_points + p.params["beta"] * p.tau_max * p.normals)
    # independent re-check of the certificate
    assert cspace.check_cage(p.shape, p.robot_positions, r).verdict == "caged"
    assert p.e_t >= p.tau - 1e-15 and p.tau == pytest.approx(p.params["alpha"] * p.tau_max)
    json.dumps(p.to_json(), allow_nan=False)


@pytest.mark.slow
def test_paper_objects_least_robots_and_both_rules():
    got = {}
    for letter in "abcd":
        p = plan(paper_object(letter))
        _check_plan(p)
        got[letter] = p.robot_count
        first = p.tried[0]
        assert first.robot_count == 3 and first.immobilizing
        if letter == "a":
            # the paper's tau_max switch alone accepts 3 robots at the rounded corners;
            # certification rejects them
            assert first.paper_rule and not first.accepted and first.tau_max > 0.03
    assert got == {"a": 4, "b": 3, "c": 3, "d": 3}


def test_plan_triangle_certified_and_round_trip():
    p = plan(paper_object("b"), samples=150)
    _check_plan(p)
    assert p.robot_count == 3 and p.params["beta"] == 0.1
    q = Plan.from_json(json.loads(json.dumps(p.to_json())))
    assert q.robot_count == p.robot_count and np.array_equal(q.robot_positions, p.robot_positions)
    assert q.tried == p.tried and q.eps_star == p.eps_star
    a, b = q.to_json(), p.to_json()
    # shapes re-centre vertices on construction (1e-16 changes); everything else is exact
    assert np.allclose(a.pop("shape")["vertices"], b.pop("shape")["vertices"], atol=1e-12)
    assert a == b
    w = p.world_positions((1.0, 2.0, math.pi / 2))
    assert np.allclose(w, p.robot_positions @ rotation(math.pi / 2).T + [1.0, 2.0])


def test_ball_uses_small_fine_tuning():
    p = plan(paper_object("c"), samples=120)
    assert p.params["beta"] == 0.01 and p.robot_count == 3
    _check_plan(p)


def test_rigid_motion_and_scale_invariance():
    base = polygon([[0, 0], [1.0, 0.05], [0.85, 0.6], [0.2, 0.75]])
    n = 120
    p0 = plan(base, 0.15, samples=n)
    rot = Polygon(base.vertices @ rotation(1.1).T + [3.0, -2.0])
    p1 = plan(rot, 0.15, samples=n)
    f = 2.0
    p2 = plan(base.scaled(f), 0.15 * f, samples=n, require=0.01 * f, band=0.01 * f,
              resolution=1e-3 * f)
    assert p0.robot_count == p1.robot_count == p2.robot_count
    assert p1.indices == p0.indices
    for a, b in ((p0.e_t, p1.e_t), (p0.tau_max, p1.tau_max)):
        assert b == pytest.approx(a, abs=1e-9)
    assert p2.e_t == pytest.approx(f * p0.e_t, rel=1e-9)
    assert p2.tau_max == pytest.approx(f * p0.tau_max, rel=1e-9)
    res = 1e-3 + 0.011  # bisection resolution plus the slab band of the certificate
    assert p1.eps_star == pytest.approx(p0.eps_star, abs=res)
    assert p2.eps_star == pytest.approx(f * p0.eps_star, abs=f * res)


def test_nonconvex_plan_works():
    p = plan(L_SHAPE, 0.15, samples=90)
    assert not p.params["monotone_normals"]
    _check_plan(p)


def test_fixed_robot_count_and_not_cageable():
    p = plan(paper_object("a"), robot_count=3, samples=150, candidates=1)
    assert p.robot_count == 3 and len(p.tried) == 1
    assert p.accepted == (p.verdict == "caged" and p.eps_star >= 0.01)
    with pytest.raises(NotCageableError, match="best found"):
        plan(paper_object("b"), samples=90, require=0.5, max_robots=3)


def test_uncertified_mode_uses_paper_rule():
    p = plan(paper_object("a"), samples=150, certify=False)
    assert p.robot_count == 3 and p.verdict == "uncertain" and p.eps_star is None
    assert p.tried[0].paper_rule and p.tried[0].accepted


def test_bad_parameters():
    with pytest.raises(InvalidParameterError):
        plan(paper_object("b"), alpha=1.5)
    with pytest.raises(InvalidParameterError):
        plan(paper_object("b"), robot_count=2)
    with pytest.raises(InvalidParameterError):
        plan(paper_object("b"), robot_radius=-0.1)
    with pytest.raises(InvalidParameterError):
        plan(paper_object("b"), samples=2)


def test_tau_profile_matches_counts():
    t = build_tables(paper_object("b"), 0.15, samples=40)
    prof = tau_profile(paper_object("b"), 0.15, 3, samples=40)
    assert prof["samples"] == 40
    fs = fast_search(t, 3, 0.5)
    # |T_tau| at tau = 0.5 tau_max from the profile equals the search count
    taus = np.array(prof["tau"])
    assert prof["tau_max"] == fs.tau_max
    i = int(np.argmin(np.abs(taus - fs.tau)))
    if taus[i] == fs.tau:
        assert prof["size"][i] == fs.count
    assert prof["size"][0] == fast_search(t, 3, 0.0).count
    assert prof["size"] == sorted(prof["size"], reverse=True)
    assert prof["best_scatter"][0] == fast_search(t, 3, 0.0).candidates[0][2]


def test_symmetry_groups_and_candidate_dedupe():
    from robocage.planner.symmetry import congruent, symmetries

    assert len(symmetries(rectangle(1.0, 0.6))) == 4
    assert len(symmetries(paper_object("b"))) == 6
    assert len(symmetries(regular_polygon(5, 0.5))) == 10
    assert len(symmetries(polygon([[0, 0], [1.0, 0.05], [0.85, 0.6], [0.2, 0.75]]))) == 1
    box = rectangle(1.0, 0.6)
    c = np.array([[0.3, -0.45], [0.65, 0.1], [-0.2, 0.45]])
    mirrored = c * np.array([-1.0, 1.0])
    assert congruent(box, symmetries(box), c, mirrored, 1e-9)
    assert not congruent(box, symmetries(box), c, c + [0.05, 0.0], 1e-3)
    disk = Disk(0.5)
    a = 0.65 * np.column_stack([np.cos([0.0, 2.0, 4.0]), np.sin([0.0, 2.0, 4.0])])
    b = a @ rotation(0.7).T
    assert congruent(disk, [], a, b, 1e-9)


# --------------------------------------------------------------------------- issue 3 follow-up

L2_SPEC = "polygon:0,0;2,0;2,1;1,1;1,2;0,2"  # a 2 m L: failed after ~22 s before the fix
T_SHAPE = polygon([[0, 0], [0.4, 0], [0.4, 0.8], [0.9, 0.8], [0.9, 1.1], [-0.5, 1.1],
                   [-0.5, 0.8], [0, 0.8]], name="T")
STAR = polygon([[1, 0], [0.3, 0.3], [0, 1], [-0.3, 0.3], [-1, 0], [-0.3, -0.3], [0, -1],
                [0.3, -0.3]], name="star")


@pytest.mark.parametrize("shape,r", [(T_SHAPE, 0.07), (STAR, 0.0), (STAR, 0.1)],
                         ids=["T", "star-points", "star"])
@pytest.mark.parametrize("k", [3, 4, 5])
def test_span_search_equals_brute_force_more_shapes(shape, r, k):
    t = build_tables(shape, r, samples=24)
    assert not t.monotone
    b = brute_force_search(t, k)
    _same(fast_search(t, k), b)
    f = fast_search(t, k, top_m=4, exact_count_limit=0)  # scatter branch and bound
    assert f.tau_max == b.tau_max and f.tau_max_indices == b.tau_max_indices
    assert f.candidates == b.candidates[:4]


@pytest.mark.slow
def test_two_metre_L_plans_at_default_sampling():
    p = plan(L2_SPEC)
    _check_plan(p)
    assert p.robot_count == 4 and not p.params["monotone_normals"]
    assert p.params["samples"] == p.params["samples_default"] > 800
    for t in p.tried:  # every k reported was searched on the default sampling and decided
        assert t.samples == p.params["samples"] and t.sampling == "default"
        assert t.immobilizing and t.candidates and t.tau_max is not None
    assert [t.accepted for t in p.tried] == [False, True]
    q = Plan.from_json(json.loads(json.dumps(p.to_json())))
    assert q.robot_count == p.robot_count and q.tried == p.tried and q.params == p.params
    assert np.array_equal(q.robot_positions, p.robot_positions) and q.eps_star == p.eps_star


def _budget_below(monkeypatch, n_max):
    """fast_search raises SearchBudgetError on more than n_max samples."""
    import robocage.planner.planning as planning_mod
    from robocage.errors import SearchBudgetError

    real = planning_mod.fast_search

    def limited(tables, k, *args, **kwargs):
        if tables.n > n_max:
            raise SearchBudgetError(f"test budget: {tables.n} samples")
        return real(tables, k, *args, **kwargs)

    monkeypatch.setattr(planning_mod, "fast_search", limited)


def test_budget_falls_back_to_coarser_sampling_and_continues(monkeypatch):
    _budget_below(monkeypatch, 100)
    p = plan(L_SHAPE, 0.15, samples=200)
    assert p.accepted and p.params["samples"] == 100 and p.params["samples_default"] == 200
    first = p.tried[0]
    assert first.samples == 100 and "budget exceeded on 200 samples" in first.sampling
    assert "on 100 samples" in first.reason
    assert p.params["sampling"][0] == ("k=3: searched on 100 samples (budget exceeded on 200 "
                                       "samples)")
    # the plan lives on the coarser samples: contacts on O+, exact over those samples
    fr = canonical_frame(L_SHAPE)
    t = build_tables(fr.shape, 0.15, samples=100)
    assert np.allclose(p.contact_points, fr.points(t.samples.points[list(p.indices)]))
    fs = fast_search(t, p.robot_count)
    assert p.tau_max == fs.tau_max and tuple(p.indices) in [c[0] for c in fs.candidates]
    for later in p.tried[1:]:  # larger k start at the sampling that worked
        assert later.samples == 100


def test_budget_exhausted_names_each_k(monkeypatch):
    _budget_below(monkeypatch, 10)
    with pytest.raises(NotCageableError) as info:
        plan(L_SHAPE, 0.15, samples=200, max_robots=4)
    msg = str(info.value)
    assert "3..4 robots" in msg and "\n" not in msg
    assert "k=3 not searched (budget exceeded on 200, 100 samples)" in msg
    assert "k=4 not searched" in msg and "best found: none" in msg


def test_not_cageable_message_names_k_tried_and_why():
    with pytest.raises(NotCageableError) as info:
        plan(paper_object("b"), samples=90, require=0.5, max_robots=4)
    msg = str(info.value)
    assert "3..4 robots" in msg and "k=3 tau_max" in msg and "k=4 tau_max" in msg
    assert "caged x" in msg and "best found: k=" in msg and "\n" not in msg


def test_kernel_caches_are_dropped_when_any_kernel_source_changes(tmp_path):
    """numba only watches a cached kernel's own file; the package drops every cached
    kernel when any kernel source changes, and keeps them otherwise."""
    from robocage._kernels.cache import drop_stale_caches

    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "a.f-1.py311.nbi").write_text("old")
    (cache / "a.cpython-311.pyc").write_text("bytecode")
    drop_stale_caches(tmp_path)  # no stamp yet: unknown caches go
    assert not (cache / "a.f-1.py311.nbi").exists() and (cache / "a.cpython-311.pyc").exists()
    (cache / "a.f-1.py311.nbc").write_text("new")
    drop_stale_caches(tmp_path)  # same sources: kept
    assert (cache / "a.f-1.py311.nbc").exists()
    (tmp_path / "b.py").write_text("y = 3\n")  # another module changed
    drop_stale_caches(tmp_path)
    assert not (cache / "a.f-1.py311.nbc").exists()


@pytest.mark.parametrize("n", [9, 64, 65, 130])
def test_reachability_is_the_reach_of_the_counted_tables(n):
    """The reachability by 0/1 counts equals the reach table of the counting programme,
    by runs and edge by edge (random weights with forbidden -inf edges: many short runs
    per row), and for a small table the definition by enumerating the chains of
    samples."""
    import itertools

    from robocage import _kernels as K
    from robocage._kernels.tables import _reach_counts

    rng = np.random.default_rng(n)
    for k in (3, 4, 5):
        W1 = rng.uniform(0.0, 1.0, (n, n))
        Wc = rng.uniform(0.0, 1.0, (n, n))
        W1[rng.uniform(size=(n, n)) < 0.2] = -np.inf
        Wc[rng.uniform(size=(n, n)) < 0.2] = -np.inf
        for tau in (0.3, 0.7, 0.95, -np.inf):
            bits = K.reachability(W1, Wc, k, tau)
            ref, _ = K.reach_tables(W1, Wc, k, tau)
            assert bits.dtype == np.bool_ and np.array_equal(bits, ref)
            assert np.array_equal(bits, _reach_counts(W1, Wc, k, tau, 0.0)[0])
            if n == 9:
                for h, j, s in itertools.product(range(k - 1), range(n), range(n)):
                    # some chain j = a_0 < ... < a_h over allowed forward edges (>= tau,
                    # never -inf) closes to s
                    want = s < j and any(
                        all(W1[a, b] >= tau and W1[a, b] > -np.inf
                            for a, b in itertools.pairwise((j, *mid)))
                        and Wc[(j, *mid)[-1], s] >= tau and Wc[(j, *mid)[-1], s] > -np.inf
                        for mid in itertools.combinations(range(j + 1, n), h))
                    assert bits[h, j, s] == want


@pytest.mark.parametrize("seed", range(3))
def test_guided_seeds_are_the_greedy_members(seed):
    """The greedy seeds (steps along the runs of allowed edges) are those of the
    definition: from each start, the allowed next sample (edge >= tau, the cycle still
    closable) nearest the target length, the smallest index on a tie (distances on a
    grid), -1 rows where a step has no choice."""
    from robocage import _kernels as K

    rng = np.random.default_rng(seed)
    n = 45
    gap = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) / n
    W1 = np.sin(np.pi * gap) + rng.uniform(-0.4, 0.4, (n, n))
    Wc = np.sin(np.pi * gap) + rng.uniform(-0.4, 0.4, (n, n))
    W1[rng.uniform(size=(n, n)) < 0.1] = -np.inf
    dist = np.round(rng.uniform(0.0, 2.0, (n, n)) * 4.0) / 4.0
    targets = np.array([0.3, 0.75, 1.2])
    for k, tau in ((3, 0.5), (4, 0.6), (5, 0.4)):
        reach = K.reachability(W1, Wc, k, tau)
        got = K.guided_seeds(W1, dist, reach, k, tau, targets)
        want = np.full_like(got, -1)
        for s in range(n):
            for q, L in enumerate(targets):
                row, j = [s], s
                for m in range(1, k):
                    ok = [x for x in range(j + 1, n)
                          if W1[j, x] >= tau and np.isfinite(W1[j, x]) and reach[k - 1 - m, x, s]]
                    if not ok:
                        break
                    j = min(ok, key=lambda x: (abs(dist[j, x] - L), x))
                    row.append(j)
                if len(row) == k:
                    want[s * len(targets) + q] = row
        assert (want[:, 0] >= 0).sum() > 20 and np.array_equal(got, want)


@pytest.mark.parametrize("seed", range(4))
def test_bottleneck_cycle_is_the_best_cycle_by_enumeration(seed):
    """The bottleneck programme (hops along the runs of edges above its lower bound, with or
    without the reachability there) is the largest min edge weight over every k-cycle
    i_1 < ... < i_k, from no bound and from the value of a real cycle; weights on a grid
    (ties) with forbidden edges."""
    import itertools

    from robocage import _kernels as K

    rng = np.random.default_rng(seed)
    n = 13
    W1 = np.round(rng.uniform(0.0, 1.0, (n, n)) * 8.0) / 8.0
    Wc = np.round(rng.uniform(0.0, 1.0, (n, n)) * 8.0) / 8.0
    W1[rng.uniform(size=(n, n)) < 0.25] = -np.inf
    Wc[rng.uniform(size=(n, n)) < 0.25] = -np.inf
    for k in (3, 4, 5):
        vals = [min([W1[a, b] for a, b in itertools.pairwise(c)] + [Wc[c[-1], c[0]]])
                for c in itertools.combinations(range(n), k)]
        best = max(vals)
        none = np.zeros((0, 0, 0), np.bool_)
        assert K.bottleneck_cycle(W1, Wc, k, -np.inf, none) == best
        for lower in sorted(set(vals))[-4:]:  # values of real cycles, up to the best
            reach_t = np.ascontiguousarray(K.reachability(W1, Wc, k, lower).transpose(0, 2, 1))
            assert K.bottleneck_cycle(W1, Wc, k, lower, none) == best
            assert K.bottleneck_cycle(W1, Wc, k, lower, reach_t) == best


@pytest.mark.parametrize("seed", range(4))
def test_reach_counts_by_runs_are_the_edge_by_edge_counts(seed):
    """The counting programme adding runs of allowed edges by suffix sums gives the tables
    and the count of adding them one by one (forced by ``exact_below`` 0), bit for bit,
    and for a small table the number of k-cycles by enumeration. Weights on a coarse grid
    make runs of every length; one size leaves a single allowed edge in some rows."""
    import itertools

    from robocage._kernels.tables import _EXACT_SUMS, _reach_counts

    rng = np.random.default_rng(seed)
    n = (11, 64, 97, 140)[seed]
    # smooth weights in |a - b| (runs, like the real tables) plus noise and forbidden edges
    gap = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) / n
    W1 = np.round(4.0 * np.sin(np.pi * gap) + rng.uniform(-0.6, 0.6, (n, n))) / 4.0
    Wc = np.round(4.0 * np.sin(np.pi * gap) + rng.uniform(-0.6, 0.6, (n, n))) / 4.0
    W1[rng.uniform(size=(n, n)) < 0.05] = -np.inf
    for k in (3, 4, 6):
        for tau in (0.25, 0.5, 0.75, -np.inf):
            fast, cf = _reach_counts(W1, Wc, k, tau, _EXACT_SUMS)
            slow, cs = _reach_counts(W1, Wc, k, tau, 0.0)
            assert np.array_equal(fast, slow) and cf == cs
            if n == 11:
                ok = [[W1[a, b] >= tau and W1[a, b] > -np.inf for b in range(n)]
                      for a in range(n)]
                want = sum(
                    all(ok[a][b] for a, b in itertools.pairwise(c))
                    and Wc[c[-1], c[0]] >= tau and Wc[c[-1], c[0]] > -np.inf
                    for c in itertools.combinations(range(n), k))
                assert cf == want
    assert n < 97 or cf > 1e8  # counts large enough that the differences must be exact


@pytest.mark.parametrize("seed", range(3))
def test_edge_range_is_the_masked_extremes(seed):
    """The kernel's shortest and longest edge of weight >= tau (forward above the
    diagonal, closing below it, finite weights only) are numpy's masked min and max; none
    allowed gives ``(0, 0)``."""
    from robocage import _kernels as K
    from robocage.planner.runs import edge_length_range

    rng = np.random.default_rng(seed)
    n = 37
    W1, Wc = rng.uniform(0.0, 1.0, (2, n, n))
    dist = rng.uniform(0.1, 2.0, (n, n))
    for W, bad in ((W1, -np.inf), (W1, np.inf), (Wc, np.nan), (Wc, -np.inf)):
        W[rng.uniform(size=(n, n)) < 0.1] = bad
    for tau in (-np.inf, 0.2, 0.9, 0.999, 2.0):
        ok = (np.triu((W1 >= tau) & np.isfinite(W1), 1)
              | np.tril((Wc >= tau) & np.isfinite(Wc), -1))
        want = (dist[ok].min(), dist[ok].max()) if ok.any() else (np.inf, -np.inf)
        assert K.edge_range(W1, Wc, dist, tau) == want
    t = build_tables(parse_shape("rect:0.8,0.3"), 0.15, samples=40)
    assert edge_length_range(t, np.inf) == (0.0, 0.0)


def test_escape_path_of_an_earlier_candidate_is_reused_only_where_it_rechecks():
    """A candidate near an earlier one that escapes is proven to escape by re-checking
    that certified path (the engine agrees, independently); a formation that cages the
    object rejects the path and gets its own certification; only engine paths are kept."""
    from robocage.planner.certify import certify_positions

    box = rectangle(0.8, 0.3)
    a = np.array([[0.0, 0.45], [-0.55, -0.3], [0.55, -0.3]])  # three robots: escapes
    b = a + np.array([0.004, -0.003])
    caged = np.array([[0.0, 0.33], [0.0, -0.33], [0.57, 0.0], [-0.57, 0.0]])
    assert cspace.check_cage(box, a, 0.15).verdict == "escapes"
    assert cspace.check_cage(box, b, 0.15).verdict == "escapes"  # the engine's own verdict
    escapes: list = []
    first = certify_positions(box, a, 0.15, 0.01, 1e-3, 0.01, escapes)
    assert first.verdict == "escapes" and "check_cage" in first.note and len(escapes) == 1
    path = escapes[0]
    assert path.shape[1] == 3 and np.allclose(path[0], 0.0)
    assert cspace.verify_path(box, b, 0.15, path).ok
    again = certify_positions(box, b, 0.15, 0.01, 1e-3, 0.01, escapes)
    assert again.verdict == "escapes" and "verify_path" in again.note and len(escapes) == 1
    own = certify_positions(box, caged, 0.15, 0.01, 1e-3, 0.01, escapes)
    assert not cspace.verify_path(box, caged, 0.15, path).ok
    assert own.verdict == "caged" and own.eps_star is not None and len(escapes) == 1


@pytest.mark.parametrize("spec,k", [("rect:0.8,0.3", 3), ("rect:0.8,0.3", 5),
                                    ("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1", 4),
                                    ("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1", 6)])
def test_window_closes_is_the_closes_of_the_window_tables(spec, k):
    """The bit-row test of whether a window holds a k-cycle answers as the dense programme
    on the windowed weights does, and as the window tables built from its rows, on random
    windows of convex and non-convex tables (both outcomes occur)."""
    from robocage import _kernels as K
    from robocage.planner.runs import sorted_rows
    from robocage.shapes import parse_shape

    t = build_tables(parse_shape(spec), 0.15, samples=90)
    tau = float(fast_search(t, k, alpha=0.8).tau)
    dord, dsort = sorted_rows(t)
    el = K.edge_lists(t.W1, t.Wc, dord, dsort, tau)
    reach = np.zeros((k - 1, t.n, t.n), dtype=bool)
    slot = np.zeros((k - 1, t.n, t.n), dtype=np.int32)
    vals, ent = np.empty((16, 6)), np.empty(16, dtype=np.int64)
    starts = np.empty(t.n, dtype=bool)
    bits = np.empty((k - 1, t.n, (t.n + 63) // 64), dtype=np.uint64)
    heads = np.empty((2, t.n), dtype=np.int64)
    rng = np.random.default_rng(k)
    seen = set()
    for _ in range(80):
        c, w = rng.uniform(0.05, 1.0), rng.uniform(0.005, 0.3)
        inwin = (t.dist >= c - w) & (t.dist <= c + w)
        count = K.reach_tables(np.where(inwin, t.W1, -np.inf), np.where(inwin, t.Wc, -np.inf),
                               k, tau)[1]
        got = K.window_closes(t.W1, el, k, c - w, c + w, bits, heads)
        closes, ent, vals, used = K.window_tables(t.W1, el, k, c - w, c + w, np.full(3, c),
                                                  reach, False, slot, vals, ent, starts, bits,
                                                  heads)
        K.clear_window(reach, False, slot, ent, used)
        assert got == closes == (count > 0)
        seen.add(bool(closes))
    assert seen == {True, False}


def test_kernel_results_are_named_and_match_brute_force():
    """The searches' results come back from numba as NamedTuples read by field name: the
    convex enumeration's count and top list, the span-aware search's (non-convex) and the
    three-robot one's, each against the brute-force enumeration of the same samples."""
    from robocage import _kernels as K
    from robocage.immobilization import ANGLE_TOL
    from robocage.planner.search import enumerate_formations
    from robocage.planner.span_search import _span_call, _span_run, _SpanTables

    t = build_tables(paper_object("a"), 0.15, samples=40)
    brute = brute_force_search(t, 4, top_m=5)
    found, cycles = enumerate_formations(t, 4, brute.tau, 5)
    assert isinstance(found, K.Cycles) and found.complete and cycles >= found.members
    assert found.members == brute.count and found.fill == 5
    assert [tuple(int(i) for i in r) for r in found.top_idx] == [c.indices for c in brute.candidates]
    init = found.top()
    assert isinstance(init, K.TopInit) and init.fill == 5 and init.idx is found.top_idx

    t = build_tables(L_SHAPE, 0.15, samples=48)
    brute = brute_force_search(t, 4, top_m=3)
    res = _span_call(t, _SpanTables.of(t), _span_run(4, brute.tau, 3), budget=[10**9])
    assert isinstance(res, K.SpanCycles) and res.complete and res.scans > 0
    assert res.members == brute.count and res.stop == t.n
    assert [tuple(int(i) for i in r) for r in res.top_idx] == [c.indices for c in brute.candidates]
    brute = brute_force_search(t, 3, top_m=3)
    tri = K.triangles(t.W1, t.Wc, t.dist, t.angles, float(brute.tau), math.pi - ANGLE_TOL, 3,
                      K.RANK, 1 << 62)
    assert isinstance(tri, K.Triangles) and tri.members == brute.count
    assert [tuple(int(i) for i in r) for r in tri.top_idx] == [c.indices for c in brute.candidates]
