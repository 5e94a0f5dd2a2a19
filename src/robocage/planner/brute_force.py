"""Exhaustive enumeration of formations: the reference of `fast_search` in the tests.

Lengths are metres, angles radians; index tuples are increasing sample indices (boundary
order).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..config import PAPER
from ..immobilization import ANGLE_TOL
from .runs import Candidate, FormationSearch, check_alpha, no_formation
from .tables import SearchTables, int_param

__all__ = ["brute_force_search"]


def _combinations(n: int, r: int) -> np.ndarray:
    """All r-subsets of range(n) in lexicographic order, shape (C(n, r), r), int64."""
    if r == 0:
        return np.zeros((1, 0), dtype=np.int64)
    if n < r:
        return np.zeros((0, r), dtype=np.int64)
    prev = np.arange(n, dtype=np.int64)[:, None]
    for size in range(2, r + 1):
        parts = [np.column_stack([np.full(int((prev[:, 0] > f).sum()), f, dtype=np.int64),
                                  prev[prev[:, 0] > f]])
                 for f in range(n - size + 1)]
        prev = np.concatenate(parts)
    return prev


def brute_force_search(tables: SearchTables, k: int, alpha: float = PAPER.alpha, *,
                       top_m: int = 64) -> FormationSearch:
    """Exhaustive enumeration of every k-subset of the samples (reference for the tests).

    The immobilization test sorts the k normal angles of every subset
    (`robocage.immobilization.angular_gaps`), e_t is the min depth over the cyclic
    boundary-order pairs and the scatter uses the same formula; it shares only the depth
    and distance tables with `fast_search`.
    """
    k = int_param("k", k, 3)
    a = check_alpha(alpha)
    t0 = time.perf_counter()
    n = tables.n
    ang = tables.angles
    dep = tables.depth
    dist = tables.dist
    lim = math.pi - ANGLE_TOL
    min_sep = float(tables.min_sep)
    rest = _combinations(n, k - 1)  # lexicographic: rows with first element > s are a suffix
    firsts = rest[:, 0]

    def chunk(s):
        tail = rest[np.searchsorted(firsts, s, side="right"):]
        if len(tail) == 0:
            return None
        c = np.column_stack([np.full(len(tail), s, dtype=np.int64), tail])
        aa = np.sort(ang[c], axis=1)
        gaps = np.concatenate([np.diff(aa, axis=1),
                               (aa[:, 0] + 2.0 * math.pi - aa[:, -1])[:, None]], axis=1)
        keep = gaps.max(axis=1) < lim
        for p in range(k):  # feasible: every pair of robots at least 2r apart
            for q in range(p + 1, k):
                keep &= dist[c[:, p], c[:, q]] >= min_sep
        c = c[keep]
        nxt = np.roll(c, -1, axis=1)
        et = dep[c, nxt].min(axis=1)
        d = dist[c, nxt]
        tot = np.zeros(len(c))
        for q in range(k):
            tot = tot + d[:, q]
        mean = tot / k
        v = np.zeros(len(c))
        for q in range(k):
            y = d[:, q] - mean
            v = v + y * y
        sc = mean * (v / k)
        return c, et, sc

    tmax = -np.inf
    tmax_idx = None
    for s in range(n):
        res = chunk(s)
        if res is None or len(res[0]) == 0:
            continue
        c, et, _ = res
        j = int(np.argmax(et))
        if et[j] > tmax:
            tmax = float(et[j])
            tmax_idx = tuple(int(i) for i in c[j])
    if not np.isfinite(tmax):
        return no_formation(k, a, t0, "brute-force")
    tau = a * tmax
    if tau > tmax:
        tau = tmax
    keep_c, keep_e, keep_s = [], [], []
    count = 0
    for s in range(n):
        res = chunk(s)
        if res is None:
            continue
        c, et, sc = res
        sel = et >= tau
        count += int(sel.sum())
        c, et, sc = c[sel], et[sel], sc[sel]
        if len(c) == 0:
            continue
        order = np.lexsort(tuple(c[:, q] for q in range(k - 1, -1, -1)) + (-et, sc))[:top_m]
        keep_c.append(c[order])
        keep_e.append(et[order])
        keep_s.append(sc[order])
    c = np.concatenate(keep_c)
    et = np.concatenate(keep_e)
    sc = np.concatenate(keep_s)
    order = np.lexsort(tuple(c[:, q] for q in range(k - 1, -1, -1)) + (-et, sc))[:top_m]
    cands = tuple(Candidate(tuple(int(i) for i in c[q]), float(et[q]), float(sc[q]))
                  for q in order)
    return FormationSearch(k=k, tau_max=tmax, tau=tau, alpha=a, count=count,
                           candidates=cands, tau_max_indices=tmax_idx,
                           seconds=time.perf_counter() - t0, method="brute-force")

