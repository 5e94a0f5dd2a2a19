"""The three-robot member kernel against enumeration of every triple."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from robocage import _kernels as K
from robocage.immobilization import ANGLE_TOL
from robocage.planner import brute_force_search, build_tables, fast_search
from robocage.shapes import parse_shape


def _reference(W1, Wc, dist, angles, tau, lim, top_m):
    """Every triple, with the brute-force search's gap test; (count, ranked members)."""
    rows = []
    for i, j, c in itertools.combinations(range(len(angles)), 3):
        w = (W1[i, j], W1[j, c], Wc[c, i])
        if min(w) < tau or min(w) == -np.inf:
            continue
        aa = np.sort(angles[[i, j, c]])
        gaps = np.concatenate([np.diff(aa), [aa[0] + 2.0 * math.pi - aa[-1]]])
        if not gaps.max() < lim:
            continue
        d = np.array([dist[i, j], dist[j, c], dist[c, i]])
        rows.append((float(K.scatter_of(d)), -min(w), (i, j, c)))
    rows.sort()
    return len(rows), rows[:top_m]


@pytest.mark.parametrize("seed", range(6))
def test_triangles_count_and_rank_every_triple(seed):
    """Random tables with many equal angles and gaps exactly at the limit (ties on both
    sides of each run's bound), forbidden edges, and 70 samples (two words per row)."""
    rng = np.random.default_rng(seed)
    n = 70
    steps = 16 if seed % 2 else 7
    angles = rng.integers(0, steps, n) * (2.0 * math.pi / steps)
    if seed >= 4:
        angles = rng.uniform(0.0, 2.0 * math.pi, n)
    W = rng.uniform(0.0, 1.0, (n, n))
    W[rng.uniform(size=(n, n)) < 0.2] = -np.inf
    W1, Wc = np.triu(W, 1), np.tril(W, -1)
    W1[np.tril_indices(n)] = -np.inf
    Wc[np.triu_indices(n)] = -np.inf
    pts = rng.uniform(0.0, 1.0, (n, 2))
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    # the limit exactly at a gap of the quantized angles for some seeds
    lim = (math.pi - ANGLE_TOL) if seed < 2 else (2.0 * math.pi / steps) * ((steps + 1) // 2)
    tau = 0.35
    count, top_sc, top_et, top_idx, nfill, _, _ = K.triangles(W1, Wc, dist, angles, tau,
                                                              lim, 20, K.RANK)
    ref_count, ref_all = _reference(W1, Wc, dist, angles, tau, lim, None)
    ref = ref_all[:20]
    assert ref_count > 20
    assert count == ref_count
    assert nfill == len(ref)
    got = [(float(top_sc[q]), -float(top_et[q]), tuple(int(x) for x in top_idx[q]))
           for q in range(nfill)]
    assert got == ref
    assert K.triangles(W1, Wc, dist, angles, tau, lim, 20, K.COUNT)[0] == ref_count
    # the largest e_t, and of its members the lexicographically first
    best = max(ref_all, key=lambda row: (-row[1], [-x for x in row[2]]))
    _, _, _, _, _, best_et, best_idx = K.triangles(W1, Wc, dist, angles, tau, lim, 20,
                                                   K.BEST)
    assert (best_et, tuple(best_idx)) == (-best[1], best[2])

@pytest.mark.parametrize("spec", ["polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1",
                                  "polygon:1,0;0.3,0.3;0,1;-0.3,0.3;-1,0;-0.3,-0.3;0,-1;0.3,-0.3"])
def test_three_robot_search_equals_brute_force(spec):
    """The search's count, top list and tau_max at k = 3 are the brute force's."""
    t = build_tables(parse_shape(spec), 0.12, samples=72)
    assert not t.monotone
    f = fast_search(t, 3, top_m=32)
    b = brute_force_search(t, 3, top_m=32)
    assert f.count_exact and f.count == b.count
    assert f.candidates == b.candidates[:len(f.candidates)]
    assert (f.tau_max, f.tau_max_indices) == (b.tau_max, b.tau_max_indices)


@pytest.mark.parametrize("k", [5, 6])
@pytest.mark.parametrize("schedule", ["tables-after-one-check", "never-tables"])
def test_span_tables_schedule_never_changes_the_search(monkeypatch, k, schedule):
    """The tau_max search without span tables gives up at once (and then builds them), or
    never needs them: the answers are the brute force's either way."""
    from robocage.planner import span_search

    if schedule == "tables-after-one-check":
        monkeypatch.setattr(span_search, "_TABLE_NS", 1e-9)
    else:
        monkeypatch.setattr(span_search, "_TABLE_NS", 1e9)
    t = build_tables(parse_shape("polygon:1,0;0.3,0.3;0,1;-0.3,0.3;-1,0;-0.3,-0.3;0,-1;"
                                 "0.3,-0.3"), 0.1, samples=26)
    b = brute_force_search(t, k, top_m=8)
    for limit in (20_000_000, 0):  # exact count, then the cells / scatter branch and bound
        f = fast_search(t, k, top_m=8, exact_count_limit=limit)
        assert (f.tau_max, f.tau_max_indices) == (b.tau_max, b.tau_max_indices)
        assert f.candidates == b.candidates


def test_triangles_rank_limit_keeps_the_count():
    """Past ``rank_limit`` members the kernel only counts: the count is the same."""
    t = build_tables(parse_shape("polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"), 0.12, samples=72)
    tau = float(fast_search(t, 3).tau)
    lim = math.pi - ANGLE_TOL
    full = K.triangles(t.W1, t.Wc, t.dist, t.angles, tau, lim, 8, K.RANK)
    cut = K.triangles(t.W1, t.Wc, t.dist, t.angles, tau, lim, 8, K.RANK, 3)
    assert full[0] == cut[0] > 3 and full[4] == 8 and cut[4] <= 8
