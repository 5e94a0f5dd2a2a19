"""The exact formation search for non-monotone normals (non-convex O+).

See `nonconvex_search` and `robocage.planner`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from .. import _kernels as K
from ..errors import SearchBudgetError
from ..immobilization import ANGLE_TOL
from ..minkowski import BoundarySamples
from .cells import top_by_cells
from .runs import (
    Candidate,
    FormationSearch,
    SearchRun,
    by_start,
    edge_length_range,
    guided,
    no_formation,
    reach_tables,
    reachable,
    sorted_rows,
    spaced_seeds,
    start_seeds,
)
from .tables import SearchTables

__all__: list[str] = []

#: Candidate checks allowed to the non-convex searches of one k (about 3-5 s).
SPAN_MAX_SCANS = 120_000_000
#: Smallest k whose non-convex top-list search uses the completion tables.
_SPAN_RANGES_FROM = 5


class _SpanTables:
    """Angle classes of the samples and the distance-sorted rows.

    For the span-aware search (non-convex O+); built once per `SearchTables` (see
    `of`).
    """

    def __init__(self, t: SearchTables):
        ac = K.angle_classes(t.angles, math.pi - ANGLE_TOL)
        self.val, self.cls, self.ptr, self.items = ac.val, ac.cls, ac.ptr, ac.items
        self.sparse, self.lg, self.up, self.dn = ac.sparse, ac.lg, ac.up, ac.dn
        self.group, self.bits = ac.group, ac.bits
        self.dord, self.dsort = sorted_rows(t)

    @classmethod
    def of(cls, t: SearchTables) -> _SpanTables:
        sp = t._cache.get("span")
        if sp is None:
            sp = t._cache["span"] = cls(t)
        return sp

    @property
    def classes(self) -> int:
        return len(self.val)


def _span_tabs(t: SearchTables, sp: _SpanTables, k: int, tau: float,
               reach: np.ndarray) -> K.SpanTabs:
    """Build the span tables of `robocage._kernels.span_cycles` at threshold tau.

    Path masks and the joint table of the last two samples, from ``reach``, in the work
    arrays of ``t`` (`SearchTables.work`): tables at one threshold overwrite those
    at another, so tables are used only until the next ones are built.
    """
    n = t.n
    use_pairs = k >= 4
    M = K.span_masks(t.W1, reach, k, tau, sp.bits, t.work("M", (k - 1, n, n), np.uint64),
                     t.work("masks", (5, n, n), np.uint64))
    if use_pairs:
        J, g16c, ext = K.span_pairs(t.W1, reach, tau, sp.group, sp.cls,
                                    t.work("J", (n, n, 16), np.uint16),
                                    t.work("pairs", (4, n, n), np.uint16),
                                    t.work("pair rows", (K.PAIR_BLOCK, 16, n), np.uint16))
    else:
        J, g16c, ext = _no_pairs()
    return K.SpanTabs(sp.cls, int(sp.classes), sp.ptr, sp.items, sp.sparse, sp.lg, sp.up,
                      sp.dn, sp.group, M, sp.dord, sp.dsort, bool(use_pairs), J, g16c, ext,
                      True)


def _no_pairs() -> tuple:
    """Placeholders of the pair table ``(J, g16c, ext)`` (not read)."""
    return (np.zeros((1, 1, 16), dtype=np.uint16), np.zeros(1, dtype=np.int64),
            np.full((16, 2), -1, dtype=np.int64))


def _bare_tabs(sp: _SpanTables, k: int) -> K.SpanTabs:
    """Span tables without the path masks and the pair table (``masks`` False).

    The search then prunes a prefix by its own angular gaps only. Where the masks prune
    little (5-point star and 1 m L from k = 5: the same candidate checks with and
    without them) this saves building them, 5-11 ms per threshold at ~450 samples.
    """
    J, g16c, ext = _no_pairs()
    return K.SpanTabs(sp.cls, int(sp.classes), sp.ptr, sp.items, sp.sparse, sp.lg, sp.up,
                      sp.dn, sp.group, np.zeros((k - 1, 1, 1), dtype=np.uint64), sp.dord,
                      sp.dsort, False, J, g16c, ext, False)


def _span_call(t: SearchTables, sp: _SpanTables, run: SearchRun, *, budget: list,  # noqa: PLR0913
               reach: np.ndarray | None = None, tabs: K.SpanTabs | None = None,
               reach_t: np.ndarray | None = None,
               lengths: tuple | None = None) -> K.SpanCycles:
    """One run of `robocage._kernels.span_cycles` at threshold ``run.tau``.

    ``budget`` is a one-element list of the candidate checks still allowed; it is
    decreased, and SearchBudgetError raised when a search does not finish within it.
    ``tabs`` (`_span_tabs`), ``reach_t`` (``reach[h, s, nx]``) and the edge
    ``lengths`` ``(lmin, lmax)`` may be given (the mu-cells: the span tables of all the
    edges at tau are a sound relaxation of a window's); else they are built from
    ``reach``.
    """
    k, tau = run.k, float(run.tau)
    if tabs is None or reach_t is None:
        if reach is None:
            reach = reachable(t, k, tau)
        tabs = _span_tabs(t, sp, k, tau, reach)
        reach_t = by_start(reach)
    lmin, lmax = edge_length_range(t, tau) if lengths is None else lengths
    run = dataclasses.replace(run, lmin=lmin, lmax=lmax, max_scans=int(max(budget[0], 0)))
    res = K.span_cycles(K.Pairs(t.W1, t.Wc, t.dist, t.angles), reach_t,
                        run.search(t, True), run.bound(t), tabs, run.seed_rows(), run.top(),
                        run.cell())
    budget[0] -= int(res.scans)
    if not res.complete and run.stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={k} exceeded its budget of candidate checks on "
            f"{t.n} samples")
    return res


#: Thresholds of the guided lower bound of tau_max: ``lb + f (ub - lb)`` for each f (ub
#: the pair tables' bottleneck bound; ``f ub`` without a finite lb).
_GUIDED_LEVELS = (0.5,)


#: `robocage._kernels.triangles` in mode BEST: no rank limit (passed, so that the
#: kernel compiles once for both modes).
_NO_RANK_LIMIT = 1 << 62
#: No reachability tables (`robocage._kernels.bottleneck_cycle` then reads none).
_NO_REACH = np.zeros((0, 0, 0), dtype=np.bool_)
_NO_REACH.setflags(write=False)  # read-only like the kernels' own calls: one compile


def _guided_lower_bound(t: SearchTables, k: int, lb: float) -> float:
    """Raise the lower bound lb of tau_max with greedy formations above thresholds.

    At each threshold between lb and the bottleneck estimate, the greedy formations
    of `robocage._kernels.guided_seeds` (edges >= the threshold) are polished on
    e_t; the best immobilizing one is a real formation, so its e_t is a lower bound of
    tau_max. The branch and bound then only follows edges above it (for the 5-point
    star at k = 4 the bound rises from 0.353 to tau_max = 0.435 m).
    """
    # the threshold only steers the greedy formations (any value keeps the bound sound):
    # the bottleneck of the coarse samples' cycles (ignoring the span) estimates the full
    # one at about 1/64 of its cost
    sub = _coarse_tables(t) if t.n >= _COARSE_MIN_SAMPLES else t
    ub = float(K.bottleneck_cycle(sub.W1, sub.Wc, k, lb if np.isfinite(lb) else -np.inf,
                                  _NO_REACH))
    if not np.isfinite(ub):
        return lb
    pr = K.Pairs(t.W1, t.Wc, t.dist, t.angles)
    for f in _GUIDED_LEVELS:
        level = lb + f * (ub - lb) if np.isfinite(lb) else f * ub
        if not level > lb:
            break
        reach = reachable(t, k, level)
        seeds = guided(t, k, level, reach, (0.7, 0.8, 0.9, 1.0))
        got, _ = K.polish_et(seeds, pr, math.pi - ANGLE_TOL, k, float(t.min_sep))
        if got > lb:
            return float(got)
    return lb


#: Every this many samples form the coarse tables of `_coarse_lower_bound`, used
#: from this many samples on (below, the full tables are cheap enough).
_COARSE_STEP = 4
_COARSE_MIN_SAMPLES = 16 * _COARSE_STEP
#: Candidate checks allowed to the coarse search (it only improves a bound: on running out
#: the bound stays as it was).
_COARSE_SCANS = 2_000_000


def _coarse_tables(t: SearchTables) -> SearchTables:
    """Build (once, cached) the pair tables of every ``_COARSE_STEP``-th sample."""
    sub = t._cache.get("coarse")
    if sub is None:
        ii = np.arange(0, t.n, _COARSE_STEP)
        ix = np.ix_(ii, ii)
        bs = t.samples
        samples = BoundarySamples(bs.points[ii], bs.normals[ii], np.ascontiguousarray(bs.s[ii]),
                                  bs.length, bs.robot_radius, bs.exact)
        arrays = (t.depth[ix], np.ascontiguousarray(t.dist[ix]),
                  np.ascontiguousarray(t.angles[ii]), np.ascontiguousarray(t.W1[ix]),
                  np.ascontiguousarray(t.Wc[ix]))
        for a in arrays:  # read-only like the full tables: the kernels compile once
            a.setflags(write=False)
        depth, dist, angles, W1, Wc = arrays
        sub = SearchTables(samples, t.body, depth, dist, angles, t.monotone, W1, Wc,
                           t.min_sep)
        t._cache["coarse"] = sub
    return sub


def _coarse_lower_bound(t: SearchTables, k: int, lb: float) -> float:
    """Raise the lower bound lb of tau_max by the exact search on every 4th sample.

    A formation of the coarse samples is one of all the samples with the same edge
    weights, so the coarse tau_max (above lb) is a lower bound; the coarse search costs
    about 1/64 of the full one at k = 3 (1.5 m U: no bound -> 0.458 m, tau_max 0.510 m;
    2 m L: 0.057 -> 0.149 m, tau_max 0.150 m). Returns lb when the coarse search finds
    nothing above it or runs out of its budget.
    """
    if t.n < _COARSE_MIN_SAMPLES:
        return lb
    sub = _coarse_tables(t)
    floor = float(np.nextafter(lb, -np.inf)) if np.isfinite(lb) else -np.inf
    try:
        res = _span_call(sub, _SpanTables.of(sub),
                         _span_run(k, lb if np.isfinite(lb) else -np.inf, 1, maximize=True,
                                   et_floor=floor), budget=[_COARSE_SCANS])
    except SearchBudgetError:
        return lb
    return max(lb, float(res.best_et)) if res.best_idx[0] >= 0 else lb


def _span_run(k: int, tau: float, top_m: int, **kw: Any) -> SearchRun:
    """Build a `SearchRun` for `_span_call` (lengths and budget filled in there)."""
    return SearchRun(k=k, tau=tau, top_m=top_m, lmin=0.0, lmax=0.0, max_scans=0, **kw)


def nonconvex_search(t: SearchTables, k: int, a: float, top_m: int, max_scans: int,
                 t0: float, exact_limit: int) -> FormationSearch:
    """Run the exact search for non-monotone normals (non-convex O+), see `fast_search`.

    1. Lower bound of tau_max: equally spaced formations polished by a local search on
       e_t (immobilizing ones only), raised at k = 3 by the exact search on the coarse
       samples (`_coarse_lower_bound`), from k = 4 by greedy formations
       (`_guided_lower_bound`; the coarse search when both find nothing).
    2. tau_max: branch and bound on e_t (edges strictly above the incumbent, starting
       just below the lower bound), with span pruning; exact, and its formation is the
       lexicographically first attaining tau_max (lexicographic depth-first order; ties
       among the leaves of one prefix are settled by the index tuples).
    3. T_tau: exact count and top list by the span-pruned search when the boundary-order
       cycles with e_t >= tau are at most ``exact_limit``; otherwise branch and
       bound on the scatter (top list exact, ``|T_tau|`` reported as that upper bound).

    At k = 3 every pair of robots is adjacent, and steps 2 and 3 run on bit rows instead
    (`robocage._kernels.triangles`): tau_max over the members at the lower bound,
    the exact count of T_tau, and its top list from the members when they are at most
    ``exact_limit`` (else by the branch and bound). The count is then always exact.
    """
    sp = _SpanTables.of(t)
    lim = math.pi - ANGLE_TOL
    budget = [int(max_scans)]
    lb, _ = K.polish_et(spaced_seeds(t.n, k), K.Pairs(t.W1, t.Wc, t.dist, t.angles), lim, k,
                        float(t.min_sep))
    lb = float(lb)
    if k == 3:  # the polished and guided bounds were measured weak here
        lb = _coarse_lower_bound(t, k, lb)
    if k > 3 or not np.isfinite(lb):
        lb = _guided_lower_bound(t, k, lb)
        if not np.isfinite(lb):
            lb = _coarse_lower_bound(t, k, lb)
    if np.isfinite(lb):
        thr, floor = float(lb), float(np.nextafter(lb, -np.inf))
    else:
        thr, floor = -np.inf, -np.inf
    if k == 3:  # every pair is adjacent: the members by bit rows (`K.triangles`)
        tri = K.triangles(t.W1, t.Wc, t.dist, t.angles, thr, lim, 1, K.BEST, _NO_RANK_LIMIT)
        best_et, best_idx = tri.best_et, tri.best_idx
    else:
        best_et, best_idx = _maximize(t, sp, k, thr, floor, budget)
    if best_idx[0] < 0:
        return no_formation(k, a, t0, "fast")
    tmax = float(best_et)
    tidx = tuple(int(i) for i in best_idx)
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    exact = True
    res: K.Triangles | K.SpanCycles | K.Cycles
    if k == 3:
        # the members are counted by bit rows, and ranked one by one when there are few
        # enough (else by the branch and bound on the scatter)
        res = K.triangles(t.W1, t.Wc, t.dist, t.angles, float(tau), lim, top_m, K.RANK,
                          int(exact_limit))
        count = int(res.members)
        if count > exact_limit:
            res, _, _ = _span_pruned(t, sp, k, tau, top_m, tidx, budget)
    else:
        reach, sup = reach_tables(t, k, tau)
        if sup <= exact_limit:
            res = _span_call(t, sp, _span_run(k, tau, top_m), budget=budget, reach=reach)
            count = int(res.members)
        else:
            res, count, exact = _span_pruned(t, sp, k, tau, top_m, tidx, budget, reach,
                                             sup)
    nfill = int(res.fill)
    if nfill == 0:  # pragma: no cover - the tau_max formation is a member
        raise RuntimeError("formation search inconsistent: T_tau is empty")
    cands = tuple(Candidate(tuple(int(i) for i in res.top_idx[q]), float(res.top_et[q]),
                            float(res.top_sc[q])) for q in range(nfill))
    return FormationSearch(k=k, tau_max=tmax, tau=tau, alpha=a, count=count,
                           candidates=cands, tau_max_indices=tidx,
                           seconds=time.perf_counter() - t0, method="fast",
                           count_exact=exact and count < 2**53)


#: From this k on, the tau_max search first runs without the span tables (see
#: `_maximize`).
_BARE_FROM = 5
#: Estimated cost of the span tables at a threshold: this many ns per edge >= it, per
#: sample and per robot plus one (measured 0.07-0.38 at 440-888 samples, k = 4-8).
_TABLE_NS = 0.3
#: Estimated cost of a candidate check: this many ns at ``_SCAN_REF_N`` samples, growing
#: with the square of the samples (the pair tables fall out of cache; measured 3.7-6 ns at
#: 440-488 samples, 24 ns at 888).
_SCAN_NS = 5.0
_SCAN_REF_N = 440


def _maximize(t: SearchTables, sp: _SpanTables, k: int, thr: float, floor: float,  # noqa: PLR0913
              budget: list) -> tuple[float, np.ndarray]:
    """Run the branch and bound on e_t above ``thr``; returns (tau_max, formation).

    The formation is an index array (k,), all -1 when no cycle has e_t > ``floor``.

    From k = ``_BARE_FROM`` it first runs without the span tables (`_bare_tabs`,
    by `_climb`): near tau_max the bound on e_t prunes most branches, and there the
    tables often prune nothing more (5-point star and 1 m L at k = 5-8: the same
    candidate checks). That run is allowed the candidate checks that the tables'
    estimated cost would pay for (``_TABLE_NS``, ``_SCAN_NS``); when it does not finish
    within them, the tables are built and the search runs with them
    (2 m L at k = 5: 54 M checks without them, 3 M with), above the best formation the
    first run found. Either run is the exact search, so the result is the same; the
    choice depends on the tables' sizes only (no clock). The run without tables does not
    count against ``budget`` (its work is capped by that estimate).
    """
    inc_et, inc_idx = -np.inf, np.full(k, -1, dtype=np.int64)
    if k >= _BARE_FROM:
        tables_ns = _TABLE_NS * int(np.count_nonzero(t.W1 >= thr)) * t.n * (k + 1)
        scan_ns = _SCAN_NS * (t.n / _SCAN_REF_N) ** 2
        done, inc_et, inc_idx = _climb(t, sp, k, thr, floor, int(tables_ns / scan_ns),
                                       scan_ns)
        if done:
            return inc_et, inc_idx
        if inc_idx[0] >= 0:  # only a formation above the one found can change the result
            thr, floor = float(np.nextafter(inc_et, np.inf)), inc_et
    reach = reachable(t, k, thr)
    tabs = _span_tabs(t, sp, k, thr, reach)
    res = _span_call(t, sp, _span_run(k, thr, 1, maximize=True, et_floor=floor),
                     budget=budget, tabs=tabs,
                     reach_t=by_start(reach))
    if res.best_idx[0] >= 0:
        return float(res.best_et), res.best_idx
    return inc_et, inc_idx


#: Estimated cost of the reachability tables at a threshold, laid out by start: this many
#: ns per robot minus one and per sample pair (1.5-1.8 measured at 440-488 samples,
#: k = 5-8, with the bit rows the parts were tuned with; 1.0-1.4 by the 0/1 counts since:
#: the parts are now about two thirds of the tables' cost).
_REACH_NS = 1.7
#: `_climb` rebuilds the tables after this fraction of their estimated cost in
#: candidate checks.
_CLIMB_SHARE = 0.5


def _climb(t: SearchTables, sp: _SpanTables, k: int, thr: float, floor: float,  # noqa: PLR0913
           cap: int, scan_ns: float) -> tuple[bool, float, np.ndarray]:
    """Run the branch and bound on e_t without span tables, raising its threshold on the way.

    The reachability tables prune by the threshold they are built at, not by the best e_t
    found so far, which soon rises above it (1 m L at k = 8: 0.716 -> 0.720 m within the
    first 0.23 M candidate checks). So the search runs in parts: after about half the
    tables' estimated cost in candidate checks (``_REACH_NS``, ``_CLIMB_SHARE``) it stops
    at a start; when it has found a formation since the tables were built, they are
    rebuilt just above that formation's e_t and the search goes on from that start (else
    it goes on with a part twice as long). The 1 m L at k = 8 then takes 0.43 M candidate
    checks instead of 2.56 M, the 5-point star 0.31 M instead of 1.20 M.

    A part stops only before a list of candidates (a list of leaves is checked in full),
    so every formation before its stop in the lexicographic order has been seen. The rest
    can change the result only with a larger e_t (a tie comes later in the order), hence
    "just above": the star's tables at its tau_max still admit 0.95 M checks, just above
    it 0.1 M. The result is the exact search's.

    Returns ``(complete, e_t, formation)``: complete False when the ``cap`` candidate
    checks ran out (the best formation found so far, or -1s with -inf).
    """
    pr = K.Pairs(t.W1, t.Wc, t.dist, t.angles)
    tabs = _bare_tabs(sp, k)
    part = int(_CLIMB_SHARE * _REACH_NS * (k - 1) * t.n * t.n / scan_ns)
    inc_et, inc_idx = -np.inf, np.full(k, -1, dtype=np.int64)
    built_at, start, used, reach_t = -np.inf, 0, 0, None
    while True:
        if reach_t is None or inc_et > built_at:
            reach_t = by_start(reachable(t, k, thr))
            lmin, lmax = edge_length_range(t, thr)
            built_at, left = inc_et, part
        else:  # nothing new since the last build: a part twice as long, same tables
            left *= 2
        starts = None
        if start > 0:
            starts = np.zeros(t.n, dtype=np.bool_)
            starts[start:] = True
        run = dataclasses.replace(
            _span_run(k, thr, 1, maximize=True, et_floor=floor, starts=starts), lmin=lmin,
            lmax=lmax, max_scans=int(min(left, cap - used)))
        res = K.span_cycles(pr, reach_t, run.search(t, True), run.bound(t), tabs,
                            run.seed_rows(), run.top(), run.cell())
        used += int(res.scans)
        if res.best_idx[0] >= 0:  # above floor, so above the incumbent
            inc_et, inc_idx = float(res.best_et), res.best_idx.copy()
        if res.complete:
            return True, inc_et, inc_idx
        if used >= cap:
            return False, inc_et, inc_idx
        start = int(res.stop)
        if inc_idx[0] >= 0:
            thr, floor = float(np.nextafter(inc_et, np.inf)), inc_et


def _span_pruned(t: SearchTables, sp: _SpanTables, k: int, tau: float, top_m: int,  # noqa: PLR0913
                 tidx: tuple, budget: list, reach: np.ndarray | None = None,
                 sup: float = 0.0) -> tuple[K.Cycles | K.SpanCycles, int, bool]:
    """Find the top list of T_tau by `_span_top`, seeded with the tau_max formation.

    ``reach`` and ``sup`` (`reach_tables` at tau) are built when not given. Returns
    the search's result, ``|T_tau|`` reported as the tables' cycle count ``sup`` (an
    upper bound) and False (not exact).
    """
    if reach is None:
        reach, sup = reach_tables(t, k, tau)
    seeds = np.concatenate([start_seeds(t, k, tau, reach),
                            np.array([tidx], dtype=np.int64)])
    res = _span_top(t, sp, k, tau, top_m, seeds, reach, sup, budget)
    return res, int(round(sup)), False


def _span_top(t: SearchTables, sp: _SpanTables, k: int, tau: float, top_m: int,  # noqa: PLR0913
              seeds: np.ndarray, reach: np.ndarray, count: float,
              budget: list) -> K.Cycles | K.SpanCycles:
    """Find the exact top list of T_tau by branch and bound on the scatter (non-convex O+).

    The seeds (polished) start the top list; the mu-cells (`top_by_cells`) are
    then searched by the span-aware search, each with its window's reachability and
    completion tables, without span tables (`_bare_tabs`: within the narrow
    windows the masks of all the edges at tau, a sound relaxation, pruned little for
    their cost). When the cells cannot be used, one search with the completion tables
    and the span tables (built then). Returns the search's result (its top list).
    """
    bare = _bare_tabs(sp, k)
    lmin, lmax = edge_length_range(t, tau)
    base = _span_run(k, tau, top_m, prune=True)
    res = _span_call(t, sp, dataclasses.replace(base, seeds=seeds, only_start=t.n),
                     budget=budget, tabs=bare, reach_t=np.zeros((k - 1, 1, 1), dtype=np.bool_),
                     lengths=(lmin, lmax))
    def run_cell(reach_w: np.ndarray, run: SearchRun) -> K.SpanCycles:
        return _span_call(t, sp, run, budget=budget, tabs=bare, reach_t=reach_w,
                          lengths=(run.lmin, run.lmax))

    got = top_by_cells(t, k, tau, dataclasses.replace(base, lmin=lmin, lmax=lmax), count,
                        res, -1, span=run_cell)
    if got is not None:
        return got
    # the completion tables pay for themselves from k = 5 on (k = 4 at 888 samples:
    # 0.55 -> 0.69 s with them; k = 5 at 488 samples: 2.4 -> 0.85 s)
    ranges = (K.completion_ranges(t.W1, t.dist, reach, k, float(tau))
              if k >= _SPAN_RANGES_FROM else None)
    return _span_call(t, sp, dataclasses.replace(base, seeds=seeds, ranges=ranges),
                      budget=budget, tabs=_span_tabs(t, sp, k, tau, reach),
                      reach_t=by_start(reach),
                      lengths=(lmin, lmax))


