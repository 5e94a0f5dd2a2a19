"""The exact formation search over boundary samples (fast) and its brute-force reference.

See :mod:`robocage.planner` for the method. Lengths are metres, angles radians; index
tuples are increasing sample indices (boundary order).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import numpy as np

from .. import _kernels as K
from ..config import PAPER, PLANNER_TOL
from ..errors import InvalidParameterError, SearchBudgetError
from ..immobilization import ANGLE_TOL
from ..shapes import check_nonnegative
from .tables import SearchTables, _int_param

__all__ = ["TIE_RULE", "Candidate", "FormationSearch", "fast_search"]

#: The documented tie rule of the formation choice.
TIE_RULE = ("smallest scatter, then largest e_t, then lexicographically smallest index "
            "tuple (i_1 < ... < i_k)")

_MAX_FORMATIONS = 200_000_000
_MAX_SCANS = 1_500_000_000
_EXACT_COUNT_LIMIT = 20_000_000
#: Candidate checks allowed to the non-convex searches of one k (about 3-5 s).
_SPAN_MAX_SCANS = 120_000_000
_NO_RANGE = np.zeros((3, 1, 1, 1))
_NO_GRID = np.zeros(2)
_ALL_STARTS = np.zeros(0, dtype=np.bool_)
_NO_CENT = np.zeros((1, 1, 1, 2))
#: Lengths of the centred completion tables of a mu-cell (its ends and evenly between).
_CENT_GRID = 3
#: At most about this many mu-cells per round (each builds its window's tables).
_MAX_CELLS = 48.0
#: Relative widening of the mean range of the first and last cell's centred bound.
_EDGE_REL = 1e-9
#: Smallest k whose non-convex top-list search uses the completion tables.
_SPAN_RANGES_FROM = 5
_TINY = 1e-300  # guards divisions by a zero length

class Candidate(NamedTuple):
    """A member of T_tau: sample ``indices`` (increasing), ``e_t`` (m), ``scatter`` (m^3)."""

    indices: tuple
    e_t: float
    scatter: float


@dataclass(frozen=True, kw_only=True)
class FormationSearch:
    """Result of the formation search at one robot count k.

    Attributes
    ----------
    k : int
    tau_max : float or None
        Max e_t (m) over immobilizing formations; None if there is none.
    tau : float or None
        ``alpha * tau_max`` (m).
    alpha : float
    count : int
        ``|T_tau|``.
    candidates : tuple of (indices, e_t, scatter)
        The best formations of T_tau under :data:`TIE_RULE`, best first.
    tau_max_indices : tuple of int or None
        The lexicographically first formation attaining tau_max.
    seconds : float
    method : str
        ``"fast"`` or ``"brute-force"``.
    count_exact : bool
        False when ``count`` is an upper bound (non-convex shapes with a large T_tau: the
        number of boundary-order formations with e_t >= tau, immobilizing or not) or
        beyond 2^53.
    """

    k: int
    tau_max: float | None
    tau: float | None
    alpha: float
    count: int
    candidates: tuple
    tau_max_indices: tuple | None
    seconds: float
    method: str
    count_exact: bool = True

    @property
    def best(self):
        """The best candidate ``(indices, e_t, scatter)`` or None."""
        return self.candidates[0] if self.candidates else None

    def to_json(self) -> dict:
        """Plain-JSON form."""
        return {"robot_count": self.k, "tau_max": self.tau_max, "tau": self.tau, "alpha": self.alpha,
                "count": self.count, "count_exact": self.count_exact,
                "seconds": self.seconds, "method": self.method,
                "tau_max_indices": None if self.tau_max_indices is None
                else list(self.tau_max_indices),
                "candidates": [{"indices": list(i), "e_t": e, "scatter": s}
                               for i, e, s in self.candidates]}


def _none(k: int, a: float, t0: float, method: str) -> FormationSearch:
    """Return the search result when no feasible immobilizing formation of k samples exists."""
    return FormationSearch(k=k, tau_max=None, tau=None, alpha=a, count=0, candidates=(),
                           tau_max_indices=None, seconds=time.perf_counter() - t0,
                           method=method)


def _reach_tables(t: SearchTables, k: int, tau: float) -> tuple[np.ndarray, float]:
    """Reachability tables ``(k-1, N, N)`` at threshold tau and the number of k-cycles."""
    return K.reach_tables(t.W1, t.Wc, int(k), float(tau))


def _seeds(n: int, k: int) -> np.ndarray:
    """Equally spaced formations (one per start), sorted, to seed the scatter pruning."""
    s = np.arange(n)[:, None]
    f = np.sort((s + (np.arange(k)[None, :] * n) // k) % n, axis=1)
    return np.ascontiguousarray(np.unique(f, axis=0).astype(np.int64))


def _edge_range(t: SearchTables, tau: float, W1=None, Wc=None) -> tuple[float, float]:
    W1 = t.W1 if W1 is None else W1
    Wc = t.Wc if Wc is None else Wc
    allowed = np.concatenate([t.dist[(W1 >= tau) & np.isfinite(W1)],
                              t.dist[(Wc >= tau) & np.isfinite(Wc)]])
    if allowed.size == 0:
        return 0.0, 0.0
    return float(allowed.min()), float(allowed.max())


@dataclass(frozen=True, kw_only=True)
class _Run:
    """One depth-first search run, built by keyword.

    What to look for: see :func:`robocage._kernels.enumerate_cycles`.
    """

    k: int
    tau: float
    top_m: int
    lmin: float
    lmax: float
    max_scans: int
    cap: int = 0
    only_start: int = -1
    prune: bool = False
    seeds: np.ndarray | None = None
    stop_after: int = 0
    init: tuple | None = None
    mu_lo: float = -np.inf
    mu_hi: float = np.inf
    maximize: bool = False
    et_floor: float = -np.inf
    ranges: np.ndarray | None = None
    win_lo: float = -np.inf
    win_hi: float = np.inf
    cent: np.ndarray | None = None
    cgrid: np.ndarray | None = None
    cent_lo: float = -np.inf
    cent_hi: float = np.inf
    starts: np.ndarray | None = None

    def cell(self) -> K.Cell:
        return K.Cell(int(self.only_start), float(self.mu_lo), float(self.mu_hi),
                      float(self.win_lo), float(self.win_hi),
                      _ALL_STARTS if self.starts is None else self.starts)

    def search(self, t: SearchTables, check_span: bool) -> K.Search:
        return K.Search(int(self.k), float(self.tau), int(self.top_m), int(self.cap),
                        bool(self.prune), int(self.stop_after), int(max(self.max_scans, 0)),
                        bool(self.maximize), float(self.et_floor), float(t.min_sep),
                        float(math.pi - ANGLE_TOL), bool(check_span))

    def bound(self, t: SearchTables) -> K.Bound:
        margin = PLANNER_TOL.scatter_abs * max(self.lmax, _TINY) ** 3
        if t.samples.exact:
            arc = np.ascontiguousarray(t.samples.s, dtype=np.float64)
            length = float(t.samples.length)
        else:  # no exact arc lengths: no arc bound on the remaining chords
            arc, length = np.zeros(t.n), 1e300
        rng = self.ranges if self.ranges is not None else _NO_RANGE
        cgrid, cent = _NO_GRID, _NO_CENT
        if self.cent is not None and self.cgrid is not None:
            cgrid, cent = self.cgrid, self.cent
        return K.Bound(float(self.lmin), float(self.lmax), float(margin), arc, length,
                       self.ranges is not None, rng, cent is not _NO_CENT, cgrid, cent,
                       float(self.cent_lo), float(self.cent_hi))

    def top(self) -> K.TopInit:
        if self.init is None:
            return K.TopInit(np.full(self.top_m, np.inf), np.full(self.top_m, -np.inf),
                             np.full((self.top_m, self.k), -1, dtype=np.int64), 0)
        return K.TopInit(self.init[0], self.init[1], self.init[2], int(self.init[3]))

    def seed_rows(self) -> np.ndarray:
        if self.seeds is None:
            return np.zeros((0, self.k), dtype=np.int64)
        return np.ascontiguousarray(self.seeds, dtype=np.int64)


def _kernel_call(t: SearchTables, W1: np.ndarray, Wc: np.ndarray, reach: np.ndarray,
                 run: _Run) -> tuple:
    pr = K.Pairs(W1, Wc, t.dist, t.angles)
    res = K.enumerate_cycles(pr, reach, run.search(t, not t.monotone), run.bound(t),
                             run.seed_rows(), run.top(),
                             run.cell())
    if not res[-1] and run.stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={run.k} exceeded its budget of "
            f"{run.max_scans:.3g} candidate checks on {t.n} samples: use fewer samples")
    return res[:-1]


def _enumerate(t: SearchTables, k: int, tau: float, top_m: int, cap: int = 0,  # noqa: PLR0913
               max_formations: int = _MAX_FORMATIONS, only_start: int = -1,
               prune: bool = False, stop_after: int = 0, max_scans: int = _MAX_SCANS):
    """Run the T_tau enumeration; returns the kernel's tuple plus the matrix cycle count.

    With ``prune`` (convex O+ only), the top list is first seeded with polished equally
    spaced formations; then, if it is full with worst scatter sigma, the search is split
    by the mean adjacent distance mu of the formations: every formation with scatter <=
    sigma has all its distances within ``sqrt(k sigma / mu)`` of mu, so each mu-cell only
    needs the edges in a narrow length window, with its own reachability tables (strong
    pruning of paths that cannot close). Each formation belongs to exactly one cell, so
    the top list is the same as without the split.

    Before that, when T_tau is large, the cells are searched under an *aspiration cut*
    just above the best seed's scatter: the top list is padded with sentinels of scatter
    ``cut`` (:func:`_with_sentinels`), so the windows are as narrow as that cut allows.
    A round that ends with no sentinel held has found top_m members below the cut and
    is the exact answer; otherwise the cut grows (:func:`_aspiration_growth`) until it
    reaches the seeds' own worst scatter.
    """
    reach, count = _reach_tables(t, k, tau)
    if count > max_formations and not prune and stop_after == 0:
        raise InvalidParameterError(
            f"T_tau would hold {count:.3g} formations (> {max_formations:.3g}) for k={k}: "
            "use fewer --samples or a larger --alpha")
    lmin, lmax = _edge_range(t, tau)
    base = _Run(k=k, tau=tau, top_m=top_m, lmin=lmin, lmax=lmax, max_scans=max_scans)
    if not prune:
        res = _kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
            base, cap=cap, only_start=only_start, stop_after=stop_after))
        return res + (count,)
    # 1. seeds only (a start s beyond the last sample: no DFS)
    targets = np.array([f * t.samples.length / k
                        for f in (0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)])
    seeds = np.concatenate([_seeds(t.n, k),
                            K.guided_seeds(t.W1, t.dist, reach, k, float(tau), targets)])
    res = _kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
        base, only_start=t.n, prune=True, seeds=seeds))
    got = _top_by_cells(t, k, tau, base, reach, count, res, only_start)
    if got is None:
        ranges = K.completion_ranges(t.W1, t.dist, reach, k, float(tau))
        res = _kernel_call(t, t.W1, t.Wc, reach, dataclasses.replace(
            base, cap=cap, only_start=only_start, prune=True, stop_after=stop_after,
            init=(res[1], res[2], res[3], res[4]), ranges=ranges))
        return res + (count,)
    return got + (np.empty(0), np.empty(0), count)


def _top_by_cells(t: SearchTables, k: int, tau: float, base: _Run,  # noqa: PLR0913
                  reach: np.ndarray, count: float, seeded: tuple, only_start: int,
                  span: Callable | None = None) -> tuple | None:
    """Find the exact top list by the mu-cells (:func:`_cells`) from the seeded one.

    ``seeded`` holds the top list of the seeds in positions 1-4 (kernel outputs), whose
    worst scatter is sigma when it is full. When T_tau (``count`` cycles of the pair
    tables) is large, the cells are first searched under an aspiration cut just above the
    best seed's scatter, growing; then under sigma. None when the top list is not full
    and no aspiration round found it, or when the windows would span most edge lengths:
    the caller then searches without cells.
    """
    top_m, lmin, lmax = base.top_m, base.lmin, base.lmax
    init = (seeded[1], seeded[2], seeded[3], seeded[4])
    sigma = float(seeded[1][top_m - 1]) if seeded[4] == top_m else np.inf
    cut = float(seeded[1][0]) * _ASPIRATION_START + _ASPIRATION_FLOOR * lmax ** 3
    aspire = (lmax > 0.0 and seeded[4] > 0 and count > _ASPIRATION_MIN_COUNT * top_m
              and sigma > _ASPIRATION_MIN_GAIN * cut)
    # non-convex: a window of half-width delta = sqrt(k c / mu) around a cell of means
    # (scatter cut c) that spans much of the edge lengths prunes little, and its sparse
    # tables cost more than the one span-aware search without cells; such rounds are
    # left to that search (judged at the best seed's mean). The convex search without
    # cells is slower still: its cells always run.
    mu_ref = 1.0
    if span is not None and seeded[4] > 0:
        i = seeded[3][0]
        mu_ref = float(np.mean(t.dist[i, np.roll(i, -1)]))

    def narrow(c: float) -> bool:  # a cell's window is 4 delta wide
        return span is None or (4.0 * math.sqrt(k * c / max(mu_ref, _TINY))
                                < _WIDE_WINDOW * (lmax - lmin))

    aspire = aspire and narrow(cut)
    if not aspire and not (np.isfinite(sigma) and lmax > 0.0 and narrow(sigma)):
        return None
    mu_rng = _mu_range(t, k, tau, reach, lmin, lmax)
    work = _cell_work(t, k, tau)
    if aspire:
        # mu-cells under an aspiration cut just above the best seed's scatter (narrow
        # edge windows, strong pruning), widened until top_m members lie below it;
        # every round is exact for the formations under its cut
        got_init = init
        while cut < min(sigma, lmax ** 3) and narrow(cut):
            got = _cells(t, k, tau, base, mu_rng, _with_sentinels(got_init, cut, t.n), cut,
                         only_start, work, span)
            if not np.any(got[3][:, 0] >= t.n):  # no sentinel left
                return got
            got_init = got[1:5]
            cut *= _aspiration_growth(int(np.sum(got[3][:, 0] < t.n)), top_m, k)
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
#: members lie below it (:func:`_aspiration_growth`).
_ASPIRATION_START = 1.25
_ASPIRATION_FLOOR = 1e-10
#: Aspiration only pays when the matrix count of T_tau exceeds this multiple of top_m.
_ASPIRATION_MIN_COUNT = 16
#: ... and when the seeds' worst scatter is more than this multiple of the first cut
#: (seeds already that tight leave a round under the cut little to gain).
_ASPIRATION_MIN_GAIN = 2.0


def _aspiration_growth(found: int, top_m: int, k: int) -> float:
    """Factor for the next aspiration cut after a round that found ``found`` < top_m members.

    The members within scatter c are the formations whose k - 1 free distance deviations
    lie in a ball of radius ~sqrt(c), so their number grows like c^((k-1)/2): the factor
    aims at top_m members with 50% to spare, between 4 and 64.
    """
    want = (top_m / max(found, 1)) ** (2.0 / max(k - 1, 1))
    return float(min(64.0, max(4.0, 1.5 * want)))


def _with_sentinels(init: tuple, cut: float, n: int) -> tuple:
    """Replace every entry of the top list ``init`` above ``cut`` (or a sentinel) by a sentinel.

    A sentinel has scatter ``cut``, e_t -inf and indices ``n`` (no real sample), so it
    ranks after every real formation of scatter <= cut; while the list is full the
    pruned search then cuts every branch that cannot reach scatter ``cut``. A sentinel
    still held at the end means fewer than top_m members have scatter <= cut.
    """
    sc, et, idx, fill = (np.array(init[0]), np.array(init[1]), np.array(init[2]),
                         int(init[3]))
    over = (np.arange(len(sc)) >= fill) | (sc > cut) | (idx[:, 0] >= n)
    sc[over], et[over], idx[over] = cut, -np.inf, n
    return sc, et, idx, len(sc)


def _cell_work(t: SearchTables, k: int, tau: float) -> tuple:
    """Build what the mu-cells of one search share.

    The edge lists at tau and the dense buffers of the window tables (each cell sets and
    then clears its own entries).
    """
    dord, dsort = _sorted_rows(t)
    return (K.edge_lists(t.W1, t.Wc, dord, dsort, float(tau)),
            np.zeros((k - 1, t.n, t.n), dtype=np.bool_), np.empty((3, k - 1, t.n, t.n)),
            np.empty((k - 1, t.n, t.n, _CENT_GRID)), np.empty(t.n, dtype=np.bool_))


def _cells(t: SearchTables, k: int, tau: float, base: _Run, mu_rng: tuple,  # noqa: PLR0913
           init: tuple, sigma: float, only_start: int, work: tuple,
           span: Callable | None = None) -> tuple:
    """Search the mu-cells of ``mu_rng`` for the top list under the scatter bound sigma.

    Every formation with scatter <= sigma has all its adjacent distances within
    ``sqrt(k sigma / mu)`` of its mean mu, so each cell of mean distances only needs the
    edges in that window, with its own reachability tables. Returns the kernel's first
    seven outputs (visited, top_sc, top_et, top_idx, nfill, best_et, best_idx).

    ``work`` is :func:`_cell_work`. ``span(reach_t, run)`` runs the span-aware search of a
    cell instead of the convex one (with the window's reachability laid out by start,
    ``reach_t[h, s, nx]``).
    """
    mu_min, mu_max = mu_rng
    lmin, lmax = base.lmin, base.lmax
    sig = sigma * (1.0 + PLANNER_TOL.scatter_bound) + PLANNER_TOL.scatter_abs * lmax ** 3
    visited = 0
    best_et, best_idx = -np.inf, np.full(k, -1, dtype=np.int64)
    el, reach, ranges, cent, starts = work
    ent = np.empty(1 << 16, dtype=np.int64)
    mu_a = mu_min
    cells = 0
    while mu_a <= mu_max:
        delta = math.sqrt(k * sig / max(mu_a, _TINY))
        width = max(2.0 * delta, (mu_max - mu_min) / _MAX_CELLS, PLANNER_TOL.scatter_abs)
        mu_b = mu_a + width
        lo, hi = mu_a - delta, mu_b + delta
        # every formation of the cell has its mean in [mu_a, mu_b] (mu_rng bounds them all;
        # the outer cells widened for the leaves' own rounding)
        c_lo = mu_a * (1.0 - _EDGE_REL) if cells == 0 else mu_a
        c_hi = mu_b * (1.0 + _EDGE_REL) if mu_b > mu_max else mu_b
        cgrid = np.linspace(c_lo, c_hi, _CENT_GRID)
        closes, ent, used = K.window_tables(t.W1, t.dist, el, int(k), float(tau), float(lo),
                                            float(hi), cgrid, reach, span is not None,
                                            ranges, cent, ent, starts)
        cells += 1
        if closes:
            res = (span or partial(_kernel_call, t, t.W1, t.Wc))(reach, _Run(
                k=k, tau=tau, top_m=base.top_m, lmin=max(lmin, lo), lmax=min(lmax, hi),
                max_scans=base.max_scans, only_start=only_start, prune=True, init=init,
                mu_lo=mu_a if cells > 1 else -np.inf,
                mu_hi=mu_b if mu_b <= mu_max else np.inf, ranges=ranges, win_lo=lo,
                win_hi=hi, cent=cent, cgrid=cgrid, cent_lo=c_lo, cent_hi=c_hi, starts=starts))
            init = (res[1], res[2], res[3], res[4])
            visited += int(res[0])
            if res[5] > best_et:
                best_et, best_idx = res[5], res[6]
        K.clear_window(reach, span is not None, ent, used)
        mu_a = mu_b
    return (visited, init[0], init[1], init[2], init[3], best_et, best_idx)


def _sorted_rows(t: SearchTables) -> tuple[np.ndarray, np.ndarray]:
    """Each row's samples sorted by distance ``(N, N)`` and those distances (cached)."""
    got = t._cache.get("dsorted")
    if got is None:
        dord = np.ascontiguousarray(np.argsort(t.dist, axis=1, kind="stable"))
        dsort = np.ascontiguousarray(np.take_along_axis(t.dist, dord, axis=1))
        got = t._cache["dsorted"] = (dord, dsort)
    return got


class _SpanTables:
    """Angle classes of the samples and the distance-sorted rows.

    For the span-aware search (non-convex O+); built once per :class:`SearchTables` (see
    :meth:`of`).
    """

    def __init__(self, t: SearchTables):
        (self.val, self.cls, self.ptr, self.items, self.sparse, self.lg, self.up, self.dn,
         self.group, self.bits) = K.angle_classes(t.angles, math.pi - ANGLE_TOL)
        self.dord, self.dsort = _sorted_rows(t)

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
    """Build the span tables of :func:`robocage._kernels.span_cycles` at threshold tau.

    Path masks and the joint table of the last two samples, from ``reach``.
    """
    M = K.span_masks(t.W1, reach, k, tau, sp.bits)
    use_pairs = k >= 4
    if use_pairs:
        J, g16c, ext = K.span_pairs(t.W1, reach, tau, sp.group, sp.cls)
    else:
        J, g16c = np.zeros((1, 1, 16), dtype=np.uint16), np.zeros(1, dtype=np.int64)
        ext = np.full((16, 2), -1, dtype=np.int64)
    return K.SpanTabs(sp.cls, int(sp.classes), sp.ptr, sp.items, sp.sparse, sp.lg, sp.up,
                      sp.dn, sp.group, M, sp.dord, sp.dsort, bool(use_pairs), J, g16c, ext)


def _span_call(t: SearchTables, sp: _SpanTables, run: _Run, *, budget: list,  # noqa: PLR0913
               reach: np.ndarray | None = None, tabs: K.SpanTabs | None = None,
               reach_t: np.ndarray | None = None, lengths: tuple | None = None) -> tuple:
    """One run of :func:`robocage._kernels.span_cycles` at threshold ``run.tau``.

    ``budget`` is a one-element list of the candidate checks still allowed; it is
    decreased, and SearchBudgetError raised when a search does not finish within it.
    ``tabs`` (:func:`_span_tabs`), ``reach_t`` (``reach[h, s, nx]``) and the edge
    ``lengths`` ``(lmin, lmax)`` may be given (the mu-cells: the span tables of all the
    edges at tau are a sound relaxation of a window's); else they are built from
    ``reach``.
    """
    k, tau = run.k, float(run.tau)
    if tabs is None or reach_t is None:
        if reach is None:
            reach, _ = _reach_tables(t, k, tau)
        tabs = _span_tabs(t, sp, k, tau, reach)
        reach_t = np.ascontiguousarray(reach.transpose(0, 2, 1))
    lmin, lmax = _edge_range(t, tau) if lengths is None else lengths
    run = dataclasses.replace(run, lmin=lmin, lmax=lmax, max_scans=int(max(budget[0], 0)))
    res = K.span_cycles(K.Pairs(t.W1, t.Wc, t.dist, t.angles), reach_t,
                        run.search(t, True), run.bound(t), tabs, run.seed_rows(), run.top(),
                        run.cell())
    budget[0] -= int(res[10])
    if not res[9] and run.stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={k} exceeded its budget of candidate checks on "
            f"{t.n} samples")
    return res


#: Thresholds of the guided lower bound of tau_max: ``lb + f (ub - lb)`` for each f (ub
#: the pair tables' bottleneck bound; ``f ub`` without a finite lb).
_GUIDED_LEVELS = (0.5,)


def _guided_lower_bound(t: SearchTables, k: int, lb: float) -> float:
    """Raise the lower bound lb of tau_max with greedy formations above thresholds.

    At each threshold between lb and the pair tables' upper bound, the greedy formations
    of :func:`robocage._kernels.guided_seeds` (edges >= the threshold) are polished on
    e_t; the best immobilizing one is a real formation, so its e_t is a lower bound of
    tau_max. The branch and bound then only follows edges above it (for the 5-point
    star at k = 4 the bound rises from 0.353 to tau_max = 0.435 m).
    """
    ub = float(K.bottleneck_cycle(t.W1, t.Wc, k, -np.inf))  # ignores the span
    if not np.isfinite(ub):
        return lb
    pr = K.Pairs(t.W1, t.Wc, t.dist, t.angles)
    targets = np.array([f * t.samples.length / k for f in (0.7, 0.8, 0.9, 1.0)])
    for f in _GUIDED_LEVELS:
        level = lb + f * (ub - lb) if np.isfinite(lb) else f * ub
        if not level > lb:
            break
        reach, _ = _reach_tables(t, k, level)
        seeds = K.guided_seeds(t.W1, t.dist, reach, k, float(level), targets)
        got, _ = K.polish_et(seeds, pr, math.pi - ANGLE_TOL, k, float(t.min_sep))
        if got > lb:
            return float(got)
    return lb


def _span_run(k: int, tau: float, top_m: int, **kw: Any) -> _Run:
    """Build a :class:`_Run` for :func:`_span_call` (lengths and budget filled in there)."""
    return _Run(k=k, tau=tau, top_m=top_m, lmin=0.0, lmax=0.0, max_scans=0, **kw)


def _span_search(t: SearchTables, k: int, a: float, top_m: int, max_scans: int,
                 t0: float, exact_limit: int) -> FormationSearch:
    """Run the exact search for non-monotone normals (non-convex O+), see :func:`fast_search`.

    1. Lower bound of tau_max: equally spaced formations polished by a local search on
       e_t (immobilizing ones only).
    2. tau_max: branch and bound on e_t (edges strictly above the incumbent, starting
       just below the lower bound), with span pruning; exact, and its formation is the
       lexicographically first attaining tau_max (lexicographic depth-first order).
    3. T_tau: exact count and top list by the span-pruned search when the boundary-order
       cycles with e_t >= tau are at most ``_EXACT_COUNT_LIMIT``; otherwise branch and
       bound on the scatter (top list exact, ``|T_tau|`` reported as that upper bound).
    """
    sp = _SpanTables.of(t)
    lim = math.pi - ANGLE_TOL
    budget = [int(max_scans)]
    lb, _ = K.polish_et(_seeds(t.n, k), K.Pairs(t.W1, t.Wc, t.dist, t.angles), lim, k,
                        float(t.min_sep))
    lb = _guided_lower_bound(t, k, float(lb))
    if np.isfinite(lb):
        thr, floor = float(lb), float(np.nextafter(lb, -np.inf))
    else:
        thr, floor = -np.inf, -np.inf
    res = _span_call(t, sp, _span_run(k, thr, 1, maximize=True, et_floor=floor),
                     budget=budget)
    if res[6][0] < 0:
        return _none(k, a, t0, "fast")
    tmax = float(res[5])
    tidx = tuple(int(i) for i in res[6])
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    reach, sup = _reach_tables(t, k, tau)
    prune = sup > exact_limit
    if not prune:
        res = _span_call(t, sp, _span_run(k, tau, top_m), budget=budget, reach=reach)
        count = int(res[0])
    else:
        targets = np.array([f * t.samples.length / k
                            for f in (0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)])
        seeds = np.concatenate([_seeds(t.n, k),
                                K.guided_seeds(t.W1, t.dist, reach, k, float(tau), targets),
                                np.array([tidx], dtype=np.int64)])
        res = _span_top(t, sp, k, tau, top_m, seeds, reach, sup, budget)
        count = int(round(sup))
    nfill = int(res[4])
    if nfill == 0:  # pragma: no cover - the tau_max formation is a member
        raise RuntimeError("formation search inconsistent: T_tau is empty")
    cands = tuple(Candidate(tuple(int(i) for i in res[3][q]), float(res[2][q]),
                            float(res[1][q])) for q in range(nfill))
    return FormationSearch(k=k, tau_max=tmax, tau=tau, alpha=a, count=count,
                           candidates=cands, tau_max_indices=tidx,
                           seconds=time.perf_counter() - t0, method="fast",
                           count_exact=(not prune) and count < 2**53)


def _span_top(t: SearchTables, sp: _SpanTables, k: int, tau: float, top_m: int,  # noqa: PLR0913
              seeds: np.ndarray, reach: np.ndarray, count: float, budget: list) -> tuple:
    """Find the exact top list of T_tau by branch and bound on the scatter (non-convex O+).

    The seeds (polished) start the top list; the mu-cells (:func:`_top_by_cells`) are
    then searched by the span-aware search, each with its window's reachability and
    completion tables and the span tables of all the edges
    at tau (a superset of a window's paths, so their pruning stays sound). When the cells
    cannot be used, one search with the completion tables. Returns the kernel's outputs
    (top list in positions 1-4).
    """
    tabs = _span_tabs(t, sp, k, tau, reach)
    reach_t = np.ascontiguousarray(reach.transpose(0, 2, 1))
    lmin, lmax = _edge_range(t, tau)
    base = _span_run(k, tau, top_m, prune=True)
    res = _span_call(t, sp, dataclasses.replace(base, seeds=seeds, only_start=t.n),
                     budget=budget, tabs=tabs, reach_t=reach_t, lengths=(lmin, lmax))
    def run_cell(reach_w: np.ndarray, run: _Run) -> tuple:
        return _span_call(t, sp, run, budget=budget, tabs=tabs, reach_t=reach_w,
                          lengths=(run.lmin, run.lmax))

    got = _top_by_cells(t, k, tau, dataclasses.replace(base, lmin=lmin, lmax=lmax), reach,
                        count, res, -1, span=run_cell)
    if got is not None:
        return got
    # the completion tables pay for themselves from k = 5 on (k = 4 at 888 samples:
    # 0.55 -> 0.69 s with them; k = 5 at 488 samples: 2.4 -> 0.85 s)
    ranges = (K.completion_ranges(t.W1, t.dist, reach, k, float(tau))
              if k >= _SPAN_RANGES_FROM else None)
    return _span_call(t, sp, dataclasses.replace(base, seeds=seeds, ranges=ranges),
                      budget=budget, tabs=tabs, reach_t=reach_t, lengths=(lmin, lmax))


def _mu_range(t: SearchTables, k: int, tau: float, reach: np.ndarray, lmin: float,
              lmax: float) -> tuple[float, float]:
    """Bound the mean adjacent distance (m) of the k-cycles with every edge >= tau.

    Every member of T_tau is such a cycle; the range is slightly widened for rounding.
    """
    pmin, pmax = K.perimeter_range(t.W1, t.Wc, t.dist, reach, k, float(tau))
    return (max(lmin, pmin / k * (1.0 - PLANNER_TOL.scatter_abs)),
            min(lmax, pmax / k * (1.0 + PLANNER_TOL.scatter_abs)))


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
        ``_MAX_SCANS`` for convex O+, ``_SPAN_MAX_SCANS`` shared by the non-convex
        searches); SearchBudgetError when exceeded.
    exact_count_limit : int
        ``|T_tau|`` is counted exactly (leaf by leaf) when its superset (cycles of the
        pair tables) holds at most this many formations; otherwise it is reported as that
        upper bound (``count_exact`` False) and only the top list is searched exactly.

    Returns
    -------
    FormationSearch

    Raises
    ------
    SearchBudgetError
        The search did not finish within its budget (use fewer samples).
    """
    k = _int_param("k", k, 3)
    a = _alpha(alpha)
    t0 = time.perf_counter()
    n = tables.n
    if k > n:
        return _none(k, a, t0, "fast")
    if not tables.monotone:
        return _span_search(tables, k, a, top_m,
                            _SPAN_MAX_SCANS if max_scans is None else int(max_scans), t0,
                            int(exact_count_limit))
    scans = _MAX_SCANS if max_scans is None else int(max_scans)
    lb = K.equal_spacing_bound(tables.W1, tables.Wc, k)
    # upper bound: the bottleneck k-cycle over feasible adjacent pairs (non-adjacent pairs
    # may still be closer than 2r for k >= 4)
    ub = K.bottleneck_cycle(tables.W1, tables.Wc, k, lb)
    if not np.isfinite(ub):
        return _none(k, a, t0, "fast")
    # the lexicographically first feasible formation attaining the bound, if any
    res = _enumerate(tables, k, float(ub), 1, max_formations=max_formations, stop_after=1,
                     max_scans=scans)
    if int(res[4]) > 0 and res[5] == ub:
        tmax, best_idx = float(ub), res[6]
    else:  # non-adjacent pairs too close at the bound: branch and bound on e_t
        found = _max_feasible_et(tables, k, scans)
        if found is None:
            return _none(k, a, t0, "fast")
        tmax, best_idx = found
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    # convex: every cycle of the threshold graph is immobilizing; the DFS prunes on the
    # scatter and checks every pair's separation
    (_, top_sc, top_et, top_idx, nfill, _, _, _, _, mcount) = _enumerate(
        tables, k, tau, top_m, max_formations=max_formations, prune=True, max_scans=scans)
    count = int(round(mcount))
    count_exact = True
    if k >= 4 and K.separation_conflict(tables.dist, float(tables.min_sep)):
        # the matrix count may hold formations whose non-adjacent robots overlap: count
        # the feasible ones exactly when that is affordable, else report the upper bound
        if mcount <= exact_count_limit:
            count = int(_enumerate(tables, k, tau, 1, max_formations=max_formations,
                                   max_scans=scans)[0])
        else:
            count_exact = False
    if count == 0 or nfill == 0:  # pragma: no cover - consistency
        raise RuntimeError(f"formation search inconsistent: T_tau empty at tau_max {tmax}")
    cands = tuple(Candidate(tuple(int(i) for i in top_idx[q]), float(top_et[q]),
                            float(top_sc[q])) for q in range(nfill))
    return FormationSearch(k=k, tau_max=tmax, tau=tau, alpha=a, count=int(count),
                           candidates=cands, tau_max_indices=tuple(int(i) for i in best_idx),
                           seconds=time.perf_counter() - t0, method="fast",
                           count_exact=count_exact and count < 2**53)


def _max_feasible_et(t: SearchTables, k: int, scans: int):
    """Find (tau_max, indices) by branch and bound on e_t from a polished lower bound.

    None when no feasible immobilizing formation exists; the maximiser is the
    lexicographically first.
    """
    lb, _ = K.polish_et(_seeds(t.n, k), K.Pairs(t.W1, t.Wc, t.dist, t.angles),
                        math.pi - ANGLE_TOL, k, float(t.min_sep))
    floor = float(np.nextafter(lb, -np.inf)) if np.isfinite(lb) else -np.inf
    reach, _ = _reach_tables(t, k, floor)
    lmin, lmax = _edge_range(t, floor)
    res = _kernel_call(t, t.W1, t.Wc, reach, _Run(k=k, tau=floor, top_m=1, lmin=lmin,
                                                   lmax=lmax, max_scans=scans, maximize=True,
                                                   et_floor=floor))
    if res[6][0] < 0:
        return None
    return float(res[5]), res[6]


def _alpha(alpha: Any) -> float:
    a = check_nonnegative("alpha", alpha)
    if a > 1.0:
        raise InvalidParameterError(f"alpha must be in [0, 1], got {a!r}")
    return a
