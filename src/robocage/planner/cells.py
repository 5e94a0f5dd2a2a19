"""The mean-distance cells of the pruned top-list searches (convex and non-convex).

See `top_by_cells` and the "formation search" section of the design notes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np

from .. import _kernels as K
from ..config import PLANNER_TOL
from .runs import TINY, SearchRun, kernel_call, sorted_rows
from .tables import SearchTables

__all__: list[str] = []

#: Lengths of the centred completion tables of a mu-cell (its ends and evenly between).
_CENT_GRID = 3
#: At most about this many mu-cells per round (each builds its window's tables).
_MAX_CELLS = 48.0
#: Relative widening of the mean range of the first and last cell's centred bound.
_EDGE_REL = 1e-9
#: The profile arrays of a cells' result (none kept).
_NO_PROFILE = np.empty(0)
#: Samples per block of the perimeter bounds (`_mu_range`).
_PERIMETER_BLOCK = 4


def top_by_cells(t: SearchTables, k: int, tau: float, base: SearchRun,  # noqa: PLR0913
                  count: float, seeded: K.Cycles | K.SpanCycles, only_start: int,
                  span: Callable | None = None) -> K.Cycles | None:
    """Find the exact top list by the mu-cells (`_cells`) from the seeded one.

    ``seeded`` holds the top list of the seeds (a search's result), whose worst scatter
    is sigma when it is full. When T_tau (``count`` cycles of the pair
    tables) is large, the cells are first searched under an aspiration cut just above the
    best seed's scatter, growing; then under sigma. None when the top list is not full
    and no aspiration round found it, or when the windows would span most edge lengths:
    the caller then searches without cells.
    """
    top_m, lmin, lmax = base.top_m, base.lmin, base.lmax
    init = seeded.top()
    sigma = float(seeded.top_sc[top_m - 1]) if seeded.fill == top_m else np.inf
    cut = float(seeded.top_sc[0]) * _ASPIRATION_START + _ASPIRATION_FLOOR * lmax ** 3
    aspire = (lmax > 0.0 and seeded.fill > 0 and count > _ASPIRATION_MIN_COUNT * top_m
              and sigma > _ASPIRATION_MIN_GAIN * cut)
    # non-convex: a window of half-width delta = sqrt(k c / mu) around a cell of means
    # (scatter cut c) that spans much of the edge lengths prunes little, and its sparse
    # tables cost more than the one span-aware search without cells; such rounds are
    # left to that search (judged at the best seed's mean). The convex search without
    # cells is slower still: its cells always run.
    mu_ref = 1.0
    if span is not None and seeded.fill > 0:
        i = seeded.top_idx[0]
        mu_ref = float(np.mean(t.dist[i, np.roll(i, -1)]))

    def narrow(c: float) -> bool:  # a cell's window is 4 delta wide
        return span is None or (4.0 * math.sqrt(k * c / max(mu_ref, TINY))
                                < _WIDE_WINDOW * (lmax - lmin))

    aspire = aspire and narrow(cut)
    if not aspire and not (np.isfinite(sigma) and lmax > 0.0 and narrow(sigma)):
        return None
    mu_rng = _mu_range(t, k, tau, lmin, lmax)
    work = _cell_work(t, k, tau)
    if aspire:
        # mu-cells under an aspiration cut just above the best seed's scatter (narrow
        # edge windows, strong pruning), widened until top_m members lie below it;
        # every round is exact for the formations under its cut
        got_init = init
        found_before = -1
        floor = _floor_cut(k, mu_rng)  # later rounds start at least there
        while cut < min(sigma, lmax ** 3) and narrow(cut):
            got = _cells(t, k, tau, base, mu_rng, _with_sentinels(got_init, cut, t.n), cut,
                         only_start, work, span)
            if not np.any(got.top_idx[:, 0] >= t.n):  # no sentinel left
                return got
            got_init = got.top()
            found = int(np.sum(got.top_idx[:, 0] < t.n))
            # the members found all lie far below the cut (the symmetric formations of a
            # symmetric shape: zero scatter up to rounding), or no new one did: the count
            # model of the growth does not hold there
            stalled = found == found_before or (
                found > 0 and float(got.top_sc[found - 1]) * _FAR_BELOW < cut)
            growth = _aspiration_growth(found, top_m, k, stalled=stalled)
            cut = max(cut, floor) * growth if stalled else max(cut * growth, floor)
            found_before = found
    if not (np.isfinite(sigma) and narrow(sigma)):
        return None
    # mu-cells under the seeds' worst scatter
    return _cells(t, k, tau, base, mu_rng, init, sigma, only_start, work, span)


#: A non-convex round of mu-cells runs only while its edge windows are narrower than
#: this fraction of the range of edge lengths (measured: 0.3-6% where the cells pay, 49%
#: for the 2 m L at k = 3 where they do not).
_WIDE_WINDOW = 0.25


#: The aspiration cut of the pruned top-list search starts at this multiple of the best
#: seed's scatter (plus ``_ASPIRATION_FLOOR * lmax**3`` m^3, so that a zero-scatter seed,
#: robots exactly evenly spread, gives a positive cut) and grows while fewer than top_m
#: members lie below it (`_aspiration_growth`).
_ASPIRATION_START = 1.25
_ASPIRATION_FLOOR = 1e-10
#: Aspiration only pays when the matrix count of T_tau exceeds this multiple of top_m.
_ASPIRATION_MIN_COUNT = 16
#: ... and when the seeds' worst scatter is more than this multiple of the first cut
#: (seeds already that tight leave a round under the cut little to gain).
_ASPIRATION_MIN_GAIN = 2.0


def _floor_cut(k: int, mu_rng: tuple) -> float:
    """Find the scatter cut (m^3) below which the cells of `_cells` keep their least width.

    A cell is ``max(2 delta, (mu_max - mu_min) / _MAX_CELLS)`` wide, with ``delta =
    sqrt(k c / mu)``: under this cut (at ``mu_min``) the cells and their windows are
    nearly those of any smaller cut, so a round costs about the same and a second
    aspiration round below it gains little (the 5-point star at k = 5 ran three such
    rounds, each finding the same 39 members). The first round keeps its own cut (raised
    to this one it was slower: 5-point star k = 5 58 -> 82 ms).
    """
    width = (mu_rng[1] - mu_rng[0]) / _MAX_CELLS
    return float(max(mu_rng[0], 0.0) * (0.5 * width) ** 2 / k)


#: The largest growth of the aspiration cut; members below 1 / this of the cut lie "far
#: below" it (`top_by_cells`).
_FAR_BELOW = 64.0


def _aspiration_growth(found: int, top_m: int, k: int, stalled: bool = False) -> float:
    """Factor for the next aspiration cut after a round that found ``found`` < top_m members.

    The members within scatter c are the formations whose k - 1 free distance deviations
    lie in a ball of radius ~sqrt(c), so their number grows like c^((k-1)/2): the factor
    aims at top_m members with 50% to spare, between 4 and 64. ``stalled`` (the round
    found no member the one before had not) says that model does not hold here: the
    members found sit far below the cut (a symmetric shape has many formations of nearly
    zero scatter) and the next ones lie an unknown way above it, so the cut grows by the
    largest factor (the 5-point star at k = 5: 11 rounds -> 5), from at least the floor
    cut (`_floor_cut`; a round found its 39 members of scatter 1e-13 m^3 under a
    cut of 3e-11, the next one the same 39 at the floor 3e-7, the third all 64 at 64
    times the floor: now the second).
    """
    if stalled:
        return _FAR_BELOW
    want = (top_m / max(found, 1)) ** (2.0 / max(k - 1, 1))
    return float(min(_FAR_BELOW, max(4.0, 1.5 * want)))


def _with_sentinels(init: K.TopInit, cut: float, n: int) -> K.TopInit:
    """Replace every entry of the top list ``init`` above ``cut`` (or a sentinel) by a sentinel.

    A sentinel has scatter ``cut``, e_t -inf and indices ``n`` (no real sample), so it
    ranks after every real formation of scatter <= cut; while the list is full the
    pruned search then cuts every branch that cannot reach scatter ``cut``. A sentinel
    still held at the end means fewer than top_m members have scatter <= cut.
    """
    sc, et, idx, fill = np.array(init.sc), np.array(init.et), np.array(init.idx), int(init.fill)
    over = (np.arange(len(sc)) >= fill) | (sc > cut) | (idx[:, 0] >= n)
    sc[over], et[over], idx[over] = cut, -np.inf, n
    return K.TopInit(sc, et, idx, len(sc))


def _cell_work(t: SearchTables, k: int, tau: float) -> tuple:
    """Build what the mu-cells of one search share.

    The edge lists at tau, the dense maps of the window tables, ``reach`` (bool) and
    ``slot`` (int32) (each cell sets and then clears its own entries), the first indices
    of a window's cycles, and the bit rows and head ranges of
    `robocage._kernels.window_closes`.
    """
    dord, dsort = sorted_rows(t)
    # reach and slot: t's work arrays, all clear again after each cell (`_cells`)
    return (K.edge_lists(t.W1, t.Wc, dord, dsort, float(tau)),
            t.work("cell reach", (k - 1, t.n, t.n), np.bool_),
            t.work("cell slot", (k - 1, t.n, t.n), np.int32), np.empty(t.n, dtype=np.bool_),
            np.empty((k - 1, t.n, (t.n + 63) // 64), dtype=np.uint64),
            np.empty((2, t.n), dtype=np.int64))


def _cells(t: SearchTables, k: int, tau: float, base: SearchRun, mu_rng: tuple,  # noqa: PLR0913
           init: K.TopInit, sigma: float, only_start: int, work: tuple,
           span: Callable | None = None) -> K.Cycles:
    """Search the mu-cells of ``mu_rng`` (`_mu_range`) for the top list under sigma.

    Every formation with scatter <= sigma has all its adjacent distances within
    ``sqrt(k sigma / mu)`` of its mean mu, so each cell of mean distances only needs the
    edges in that window, with its own reachability tables. Returns the formations
    visited, the top list and the best e_t of all the cells (`robocage._kernels.Cycles`
    without profile).

    ``work`` is `_cell_work`. ``span(reach_t, run)`` runs the span-aware search of a
    cell instead of the convex one (with the window's reachability laid out by start,
    ``reach_t[h, s, nx]``).
    """
    mu_min, mu_max, xmax, ymin = mu_rng
    lmin, lmax = base.lmin, base.lmax
    sig = sigma * (1.0 + PLANNER_TOL.scatter_bound) + PLANNER_TOL.scatter_abs * lmax ** 3
    visited = 0
    best_et, best_idx = -np.inf, np.full(k, -1, dtype=np.int64)
    el, reach, slot, starts, bits, heads = work
    ent = t.work("cell entries", (1 << 16,), np.int64)
    vals = t.work("cell values", (1 << 16, 3 + _CENT_GRID), np.float64)
    mu_a = mu_min
    cells = 0
    while mu_a <= mu_max:
        delta = math.sqrt(k * sig / max(mu_a, TINY))
        width = max(2.0 * delta, (mu_max - mu_min) / _MAX_CELLS, PLANNER_TOL.scatter_abs)
        mu_b = mu_a + width
        lo, hi = mu_a - delta, mu_b + delta
        # every formation of the cell has its mean in [mu_a, mu_b] (mu_rng bounds them all;
        # the outer cells widened for the leaves' own rounding)
        c_lo = mu_a * (1.0 - _EDGE_REL) if cells == 0 else mu_a
        c_hi = mu_b * (1.0 + _EDGE_REL) if mu_b > mu_max else mu_b
        cells += 1
        if lo > xmax or hi < ymin or not K.window_closes(t.W1, el, int(k), float(lo),
                                                         float(hi), bits, heads):
            # no cycle in the window (every cycle has an edge shorter than lo or longer
            # than hi, or the bit-row test finds none): its tables would be built for
            # nothing
            mu_a = mu_b
            continue
        cgrid = np.linspace(c_lo, c_hi, _CENT_GRID)
        # only the entries that the window's paths reach from their start (``bits``)
        closes, ent, vals, used = K.window_tables(t.W1, el, int(k), float(lo), float(hi),
                                                  cgrid, reach, span is not None, slot, vals,
                                                  ent, starts, bits, heads)
        try:
            if closes:
                res = (span or partial(kernel_call, t, t.W1, t.Wc))(reach, SearchRun(
                    k=k, tau=tau, top_m=base.top_m, lmin=max(lmin, lo), lmax=min(lmax, hi),
                    max_scans=base.max_scans, only_start=only_start, prune=True, init=init,
                    mu_lo=mu_a if cells > 1 else -np.inf,
                    mu_hi=mu_b if mu_b <= mu_max else np.inf, win_lo=lo, win_hi=hi,
                    slot=slot, vals=vals, cgrid=cgrid, cent_lo=c_lo, cent_hi=c_hi,
                    starts=starts))
                init = res.top()
                visited += int(res.members)
                if res.best_et > best_et:
                    best_et, best_idx = res.best_et, res.best_idx
        finally:  # clear even when the search stops (budget): t keeps the arrays
            K.clear_window(reach, span is not None, slot, ent, used)
        mu_a = mu_b
    return K.Cycles(visited, init.sc, init.et, init.idx, int(init.fill), float(best_et), best_idx,
                    _NO_PROFILE, _NO_PROFILE, True)


def _mu_range(t: SearchTables, k: int, tau: float, lmin: float,
              lmax: float) -> tuple[float, float, float, float]:
    """Bound the mean adjacent distance (m) of the k-cycles with every edge >= tau.

    Every member of T_tau is such a cycle; the range is slightly widened for rounding.
    It comes from the bounds of blocks of ``_PERIMETER_BLOCK`` samples (wider by 0.1-2 cm
    at 1 cm sampling, 3-10x cheaper than the samples' own programmes, convex or not: the
    cells out of range hold no cycle and cost one cheap test). Returns ``(mu_min, mu_max,
    xmax, ymin)``: no cycle has every edge longer than ``xmax`` or every edge shorter than
    ``ymin`` (`robocage._kernels.perimeter_bounds`).
    """
    pmin, pmax, xmax, ymin = K.perimeter_bounds(t.W1, t.Wc, t.dist, k, float(tau),
                                                _PERIMETER_BLOCK)
    return (max(lmin, pmin / k * (1.0 - PLANNER_TOL.scatter_abs)),
            min(lmax, pmax / k * (1.0 + PLANNER_TOL.scatter_abs)),
            float(xmax) * (1.0 + PLANNER_TOL.scatter_abs),
            float(ymin) * (1.0 - PLANNER_TOL.scatter_abs))
