"""The exact formation search over boundary samples (fast) and its brute-force reference.

See `robocage.planner` for the method. Lengths are metres, angles radians; index
tuples are increasing sample indices (boundary order).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .. import _kernels as K
from ..config import PAPER
from ..errors import InvalidParameterError
from ..immobilization import ANGLE_TOL
from .cells import top_by_cells
from .runs import (
    MAX_SCANS,
    TIE_RULE,
    Candidate,
    FormationSearch,
    SearchRun,
    by_start,
    check_alpha,
    edge_length_range,
    kernel_call,
    no_formation,
    reach_tables,
    reachable,
    spaced_seeds,
    start_seeds,
)
from .span_search import SPAN_MAX_SCANS, nonconvex_search
from .tables import SearchTables, int_param

__all__ = ["TIE_RULE", "Candidate", "FormationSearch", "fast_search"]

_MAX_FORMATIONS = 200_000_000
_EXACT_COUNT_LIMIT = 20_000_000


def enumerate_formations(t: SearchTables, k: int, tau: float, top_m: int, cap: int = 0,  # noqa: PLR0913
               max_formations: int = _MAX_FORMATIONS, only_start: int = -1,
               prune: bool = False, stop_after: int = 0, max_scans: int = MAX_SCANS):
    """Run the T_tau enumeration; returns what it found and the matrix cycle count.

    With ``prune`` (convex O+ only), the top list is first seeded with polished equally
    spaced formations; then, if it is full with worst scatter sigma, the search is split
    by the mean adjacent distance mu of the formations: every formation with scatter <=
    sigma has all its distances within ``sqrt(k sigma / mu)`` of mu, so each mu-cell only
    needs the edges in a narrow length window, with its own reachability tables (strong
    pruning of paths that cannot close). Each formation belongs to exactly one cell, so
    the top list is the same as without the split.

    Returns ``(found, cycles)``: the search result (`robocage._kernels.Cycles`;
    from the cells, without profile) and the number of k-cycles of the pair tables at tau
    (an upper bound of ``|T_tau|``).

    Before that, when T_tau is large, the cells are searched under an *aspiration cut*
    just above the best seed's scatter: the top list is padded with sentinels of scatter
    ``cut`` (`_with_sentinels`), so the windows are as narrow as that cut allows.
    A round that ends with no sentinel held has found top_m members below the cut and
    is the exact answer; otherwise the cut grows (`_aspiration_growth`) until it
    reaches the seeds' own worst scatter.
    """
    reach, count = reach_tables(t, k, tau)
    if count > max_formations and not prune and stop_after == 0:
        raise InvalidParameterError(
            f"T_tau would hold {count:.3g} formations (> {max_formations:.3g}) for k={k}: "
            "use fewer --samples or a larger --alpha")
    lmin, lmax = edge_length_range(t, tau)
    base = SearchRun(k=k, tau=tau, top_m=top_m, lmin=lmin, lmax=lmax, max_scans=max_scans)
    if not prune:
        res = kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
            base, cap=cap, only_start=only_start, stop_after=stop_after))
        return res, count
    # 1. seeds only (a start s beyond the last sample: no DFS)
    seeds = start_seeds(t, k, tau, reach)
    res = kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
        base, only_start=t.n, prune=True, seeds=seeds))
    got = top_by_cells(t, k, tau, base, count, res, only_start)
    if got is None:
        ranges = K.completion_ranges(t.W1, t.dist, reach, k, float(tau))
        res = kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
            base, cap=cap, only_start=only_start, prune=True, stop_after=stop_after,
            init=res.top(), ranges=ranges))
        return res, count
    return got, count


def fast_search(tables: SearchTables, k: int, alpha: float = PAPER.alpha, *,
                top_m: int = 64, max_formations: int = _MAX_FORMATIONS,
                max_scans: int | None = None,
                exact_count_limit: int = _EXACT_COUNT_LIMIT) -> FormationSearch:
    """Run the exact formation search over the samples (fast).

    Parameters
    ----------
    tables : SearchTables
    k : int
        Number of robots (>= 3).
    alpha : float
        ``tau = alpha * tau_max``, 0 <= alpha <= 1.
    top_m : int
        How many best formations of T_tau to return.
    max_formations : int
        Refuse (InvalidParameterError) when T_tau would be larger than this.
    max_scans : int, optional
        Budget of candidate checks of the depth-first searches (default
        ``MAX_SCANS`` for convex O+, ``SPAN_MAX_SCANS`` shared by the non-convex
        searches); SearchBudgetError when exceeded.
    exact_count_limit : int
        ``|T_tau|`` is counted exactly (leaf by leaf) when its superset (cycles of the
        pair tables) holds at most this many formations; otherwise it is reported as that
        upper bound (``count_exact`` False) and only the top list is searched exactly.
        Non-convex O+ at k = 3: always counted exactly (by bit rows); the limit then
        bounds the members ranked one by one for the top list.

    Returns
    -------
    FormationSearch

    Raises
    ------
    SearchBudgetError
        The search did not finish within its budget (use fewer samples).
    """
    k = int_param("k", k, 3)
    a = check_alpha(alpha)
    t0 = time.perf_counter()
    n = tables.n
    if k > n:
        return no_formation(k, a, t0, "fast")
    if not tables.monotone:
        return nonconvex_search(tables, k, a, top_m,
                            SPAN_MAX_SCANS if max_scans is None else int(max_scans), t0,
                            int(exact_count_limit))
    scans = MAX_SCANS if max_scans is None else int(max_scans)
    lb = K.equal_spacing_bound(tables.W1, tables.Wc, k)
    # upper bound: the bottleneck k-cycle over feasible adjacent pairs (non-adjacent pairs
    # may still be closer than 2r for k >= 4)
    # (hops only to samples whose cycle can still close above lb: the reachability there)
    reach_t = by_start(reachable(tables, k, float(lb)))
    reach_t.setflags(write=False)  # read-only like the kernels' own calls: one compile
    ub = K.bottleneck_cycle(tables.W1, tables.Wc, k, lb, reach_t)
    if not np.isfinite(ub):
        return no_formation(k, a, t0, "fast")
    # the lexicographically first feasible formation attaining the bound, if any
    first, _ = enumerate_formations(tables, k, float(ub), 1, max_formations=max_formations,
                          stop_after=1, max_scans=scans)
    if int(first.fill) > 0 and first.best_et == ub:
        tmax, best_idx = float(ub), first.best_idx
    else:  # non-adjacent pairs too close at the bound: branch and bound on e_t
        found = _max_feasible_et(tables, k, scans)
        if found is None:
            return no_formation(k, a, t0, "fast")
        tmax, best_idx = found
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    # convex: every cycle of the threshold graph is immobilizing; the DFS prunes on the
    # scatter and checks every pair's separation
    top, mcount = enumerate_formations(tables, k, tau, top_m, max_formations=max_formations, prune=True,
                             max_scans=scans)
    nfill = int(top.fill)
    count = int(round(mcount))
    count_exact = True
    if k >= 4 and K.separation_conflict(tables.dist, float(tables.min_sep)):
        # the matrix count may hold formations whose non-adjacent robots overlap: count
        # the feasible ones exactly when that is affordable, else report the upper bound
        if mcount <= exact_count_limit:
            every, _ = enumerate_formations(tables, k, tau, 1, max_formations=max_formations,
                                  max_scans=scans)
            count = int(every.members)
        else:
            count_exact = False
    if count == 0 or nfill == 0:  # pragma: no cover - consistency
        raise RuntimeError(f"formation search inconsistent: T_tau empty at tau_max {tmax}")
    cands = tuple(Candidate(tuple(int(i) for i in top.top_idx[q]), float(top.top_et[q]),
                            float(top.top_sc[q])) for q in range(nfill))
    return FormationSearch(k=k, tau_max=tmax, tau=tau, alpha=a, count=int(count),
                           candidates=cands, tau_max_indices=tuple(int(i) for i in best_idx),
                           seconds=time.perf_counter() - t0, method="fast",
                           count_exact=count_exact and count < 2**53)


def _max_feasible_et(t: SearchTables, k: int, scans: int):
    """Find (tau_max, indices) by branch and bound on e_t from a polished lower bound.

    None when no feasible immobilizing formation exists; the maximiser is the
    lexicographically first.
    """
    lb, _ = K.polish_et(spaced_seeds(t.n, k), K.Pairs(t.W1, t.Wc, t.dist, t.angles),
                        math.pi - ANGLE_TOL, k, float(t.min_sep))
    floor = float(np.nextafter(lb, -np.inf)) if np.isfinite(lb) else -np.inf
    reach = reachable(t, k, floor)
    lmin, lmax = edge_length_range(t, floor)
    res = kernel_call(t, t.W1, t.Wc, reach, SearchRun(k=k, tau=floor, top_m=1, lmin=lmin,
                                                   lmax=lmax, max_scans=scans, maximize=True,
                                                   et_floor=floor))
    if res.best_idx[0] < 0:
        return None
    return float(res.best_et), res.best_idx


