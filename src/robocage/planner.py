"""The robust caging planner (paper Sections IV-V, Fig. 7) with certified robot count.

Pipeline, for each robot count k from the least k with an immobilizing formation up to
``max_robots`` (the paper's external (a)):

1. Sample the boundary of ``O+`` (:func:`robocage.minkowski.boundary_samples`).
2. Over formations ``i_1 < ... < i_k`` of samples (boundary order), immobilizing ones
   (:mod:`robocage.immobilization`): ``tau_max`` = max of ``e_t``
   (:mod:`robocage.robustness`), ``tau = alpha * tau_max``, ``T_tau`` = immobilizing
   formations with ``e_t >= tau``, the formation of ``T_tau`` with the smallest scatter.
3. Fine tuning (external (c)): every robot moves out along its normal by
   ``beta * tau_max``.
4. Certification by :mod:`robocage.cspace`: verdict and tolerance eps*. k is accepted when
   the verdict is ``caged`` and ``eps* >= require``; otherwise the next candidates of
   ``T_tau`` (at most ``candidates``, skipping symmetric copies) are tried, then k + 1.

**Exact over the samples.** The formation chosen is the one exhaustive enumeration over the
same samples chooses (:func:`brute_force_search`). Tie rule, applied in this order: smaller
scatter, then larger ``e_t``, then the lexicographically smaller index tuple
``(i_1, ..., i_k)`` with ``i_1`` the smallest index. Values are compared as computed
(floating point, same operations in both searches).

**Fast search (monotone normals: convex O+).** The immobilization test and ``e_t`` both
decompose into adjacent pairs, so ``tau_max`` is a bottleneck k-cycle problem solved by a
dynamic programme over the first index with incumbent pruning (numba). ``|T_tau|`` is
counted exactly by a counting programme over the same pair tables. The smallest scatter in
``T_tau`` is found by a depth-first search that only follows edges from which the cycle
can still be closed (reachability tables), with branch and bound on the scatter: the top
list is seeded by polished equally spaced / greedy formations, the search is split into
windows of the mean adjacent distance (a formation with scatter <= sigma has all its
distances within ``sqrt(k sigma / mean)`` of the mean), and the bound uses the exact range
of the length still to come (min/max-plus tables). Pruning never drops a formation of the
top list (floating-point margins included), so the choice equals brute force.

**Non-convex O+** (normal angle not monotone): the immobilization test does not
decompose into pairs, but it only depends on the *set* of normal angles. The search
(:func:`robocage._kernels.span_cycles`) runs over boundary-ordered formations and cuts a
prefix as soon as its angular gaps cannot be closed by the robots still to come: a gap
>= pi needs a sample inside it (and, when every remaining robot is needed, within pi of
both ends), and that sample must be one that can still follow (later in boundary order,
reachable through edges >= tau that close the cycle: path masks, and a joint table for the
last two samples). Angles are handled as classes of equal value, so these tests are exact
class ranges up to a 1e-10 rad margin; the exact positive-span test decides at the leaves.
``tau_max`` is a branch and bound on e_t from a polished lower bound; ``T_tau`` is counted
exactly when its superset (boundary-order cycles with e_t >= tau) is small, otherwise the
top list is found by branch and bound on the scatter (candidates gathered from the narrow
window of adjacent distances the worst kept scatter allows) and ``|T_tau|`` is reported as
that upper bound (``count_exact``). Depth there is a sound lower bound (see
:mod:`robocage.robustness`). At 1 cm sampling, k = 3 and 4 take about 1 s on a 2 m L.

**Budget.** Every depth-first search has a budget of candidate checks (``_MAX_SCANS``
convex, ``_SPAN_MAX_SCANS`` non-convex). When the search for a k exceeds it,
:func:`plan` halves the number of samples for that k until it fits (not below
``_MIN_FALLBACK_SAMPLES``), records it in the per-k log (``KTrial.samples`` /
``KTrial.sampling``) and in ``params["sampling"]``, and continues; larger k start at the
sampling that worked. The result is then exact over those coarser samples.

Examples
--------
>>> from robocage.shapes import paper_object
>>> p = plan(paper_object("b"), certify=False)   # doctest: +SKIP
>>> p.k                                           # doctest: +SKIP
3
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _kernels as K
from .config import PAPER
from .errors import InvalidInputError, InvalidParameterError, NotCageableError
from .immobilization import ANGLE_TOL, angular_gaps, gap_tables, unwrapped_angles
from .minkowski import BoundarySamples, boundary_samples
from .robustness import DifferenceBody, difference_body, pair_tables
from .shapes import Disk, Polygon, Shape, as_pose, check_nonnegative, check_positive, \
    shape_from_json, transform_points

__all__ = [
    "TIE_RULE",
    "SearchBudgetError",
    "SearchTables",
    "FormationSearch",
    "CandidateTrial",
    "KTrial",
    "Plan",
    "build_tables",
    "fast_search",
    "brute_force_search",
    "tau_profile",
    "plan",
]

#: The documented tie rule of the formation choice.
TIE_RULE = ("smallest scatter, then largest e_t, then lexicographically smallest index "
            "tuple (i_1 < ... < i_k)")

_MAX_FORMATIONS = 200_000_000
_MAX_SCANS = 1_500_000_000
_EXACT_COUNT_LIMIT = 20_000_000
#: Candidate checks allowed to the non-convex searches of one k (about 3-5 s).
_SPAN_MAX_SCANS = 120_000_000
_NO_RANGE = np.zeros((1, 1, 1))


class SearchBudgetError(InvalidParameterError):
    """The exact search would take longer than its budget (too many samples for this k)."""


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True, eq=False)
class SearchTables:
    """Pair tables over the boundary samples, shared by the fast and brute-force searches.

    Attributes
    ----------
    samples : BoundarySamples
        N samples of the boundary of O+ (object frame).
    body : DifferenceBody
        The difference body used for depths.
    depth : ndarray, shape (N, N)
        ``depth[a, b]`` = depth of ``c_b - c_a`` in D (m), symmetric.
    dist : ndarray, shape (N, N)
        Distances between samples (m), symmetric.
    angles : ndarray, shape (N,)
        Normal angles (rad, [0, 2 pi)).
    monotone : bool
        True if the normal angle is monotone along the boundary (convex O+): pair
        decomposition of the immobilization test.
    W1, Wc : ndarray, shape (N, N)
        Forward / closing edge weights (``-inf`` = forbidden), see :mod:`robocage._kernels`.
    """

    samples: BoundarySamples
    body: DifferenceBody
    depth: np.ndarray
    dist: np.ndarray
    angles: np.ndarray
    monotone: bool
    W1: np.ndarray
    Wc: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return len(self.angles)


def build_tables(shape: Shape, robot_radius: float, samples: int | None = None,
                 spacing: float | None = None) -> SearchTables:
    """Sample O+ and build the pair tables (depth, distance, immobilization gaps).

    Parameters
    ----------
    shape : Polygon or Disk
    robot_radius : float
        r >= 0 (m).
    samples : int, optional
        Number of boundary samples (default: spacing <= ``spacing`` and at least 360).
    spacing : float, optional
        Largest arc length between samples (m), default 0.01.
    """
    r = check_nonnegative("robot radius", robot_radius)
    if samples is not None:
        n = _int_param("samples", samples, 3)
        bs = boundary_samples(shape, r, count=n)
    else:
        bs = boundary_samples(shape, r, spacing=spacing)
    body = difference_body(shape, r)
    depth, dist = pair_tables(bs.points, body)
    uw = unwrapped_angles(bs.normals)
    n = len(bs)
    if uw is not None:
        angles, wraps = uw
        fwd, clo = gap_tables(angles, wraps)
        W1 = np.where(fwd, depth, -np.inf)
        Wc = np.where(clo, depth, -np.inf)
        monotone = True
    else:
        angles = bs.angles
        upper = np.triu(np.ones((n, n), dtype=bool), 1)
        W1 = np.where(upper, depth, -np.inf)
        Wc = np.where(upper.T, depth, -np.inf)
        monotone = False
    for a in (depth, dist, angles, W1, Wc):
        a.setflags(write=False)
    return SearchTables(bs, body, depth, dist, np.ascontiguousarray(angles), monotone,
                        np.ascontiguousarray(W1), np.ascontiguousarray(Wc))


def _int_param(name: str, value: Any, lo: int) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be an integer, got {value!r}") from None
    if v != value or v < lo:
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    return v


# --------------------------------------------------------------------------- search


@dataclass(frozen=True)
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
        return self.candidates[0] if self.candidates else None

    def to_json(self) -> dict:
        return {"k": self.k, "tau_max": self.tau_max, "tau": self.tau, "alpha": self.alpha,
                "count": self.count, "count_exact": self.count_exact,
                "seconds": self.seconds, "method": self.method,
                "tau_max_indices": None if self.tau_max_indices is None
                else list(self.tau_max_indices),
                "candidates": [{"indices": list(i), "e_t": e, "scatter": s}
                               for i, e, s in self.candidates]}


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


def _kernel_call(t, W1, Wc, reach, k, tau, top_m, cap, only_start, prune, lmin, lmax,
                 seeds, stop_after, max_scans, init, mu_lo=-np.inf, mu_hi=np.inf,
                 maximize=False, et_floor=-np.inf, ranges=None):
    margin = 1e-12 * max(lmax, 1e-300) ** 3
    if t.samples.exact:
        arc, length = np.ascontiguousarray(t.samples.s, dtype=np.float64), float(t.samples.length)
    else:  # no exact arc lengths: no arc bound on the remaining chords
        arc, length = np.zeros(t.n), 1e300
    if init is None:
        init = (np.full(top_m, np.inf), np.full(top_m, -np.inf),
                np.full((top_m, k), -1, dtype=np.int64), 0)
    res = K.enumerate_cycles(W1, Wc, t.dist, reach, k, float(tau), int(top_m), t.angles,
                             not t.monotone, math.pi - ANGLE_TOL, int(cap), int(only_start),
                             bool(prune), lmin, lmax, margin, arc, length, seeds,
                             int(stop_after), int(max_scans),
                             init[0], init[1], init[2], int(init[3]), float(mu_lo),
                             float(mu_hi), bool(maximize), float(et_floor),
                             ranges is not None,
                             ranges[0] if ranges is not None else _NO_RANGE,
                             ranges[1] if ranges is not None else _NO_RANGE)
    if not res[-1] and stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={k} exceeded its budget of {max_scans:.3g} "
            f"candidate checks on {t.n} samples: use fewer samples")
    return res[:-1]


def _enumerate(t: SearchTables, k: int, tau: float, top_m: int, cap: int = 0,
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
    """
    reach, count = _reach_tables(t, k, tau)
    if count > max_formations and not prune and stop_after == 0:
        raise InvalidParameterError(
            f"T_tau would hold {count:.3g} formations (> {max_formations:.3g}) for k={k}: "
            "use fewer --samples or a larger --alpha")
    lmin, lmax = _edge_range(t, tau)
    empty = np.zeros((0, k), dtype=np.int64)
    if not prune:
        res = _kernel_call(t, t.W1, t.Wc, reach, k, tau, top_m, cap, only_start, False,
                           lmin, lmax, empty, stop_after, max_scans, None)
        return res + (count,)
    # 1. seeds only (a start s beyond the last sample: no DFS)
    targets = np.array([f * t.samples.length / k
                        for f in (0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)])
    seeds = np.concatenate([_seeds(t.n, k),
                            K.guided_seeds(t.W1, t.Wc, t.dist, reach, k, float(tau), targets)])
    res = _kernel_call(t, t.W1, t.Wc, reach, k, tau, top_m, 0, t.n, True, lmin, lmax,
                       np.ascontiguousarray(seeds), 0, max_scans, None)
    init = (res[1], res[2], res[3], res[4])
    sigma = float(res[1][top_m - 1]) if res[4] == top_m else np.inf
    if not np.isfinite(sigma) or lmax <= 0.0:
        ranges = K.completion_ranges(t.W1, t.Wc, t.dist, reach, k, float(tau))
        res = _kernel_call(t, t.W1, t.Wc, reach, k, tau, top_m, cap, only_start, True,
                           lmin, lmax, empty, stop_after, max_scans, init, ranges=ranges)
        return res + (count,)
    # 2. mu-cells over the exact range of the mean distance of the members of T_tau
    pmin, pmax = K.perimeter_range(t.W1, t.Wc, t.dist, reach, k, float(tau))
    mu_min = max(lmin, pmin / k * (1.0 - 1e-12))
    mu_max = min(lmax, pmax / k * (1.0 + 1e-12))
    sig = sigma * (1.0 + 1e-9) + 1e-12 * lmax ** 3
    visited = 0
    best_et, best_idx = -np.inf, np.full(k, -1, dtype=np.int64)
    mu_a = mu_min
    cells = 0
    while mu_a <= mu_max:
        delta = math.sqrt(k * sig / max(mu_a, 1e-300))
        width = max(2.0 * delta, (mu_max - mu_min) / 48.0, 1e-12)
        mu_b = mu_a + width
        lo, hi = mu_a - delta, mu_b + delta
        inwin = (t.dist >= lo) & (t.dist <= hi)
        W1w = np.where(inwin, t.W1, -np.inf)
        Wcw = np.where(inwin, t.Wc, -np.inf)
        rw, cw = _reach_tables_w(W1w, Wcw, k, tau)
        cells += 1
        if cw > 0:
            ranges = K.completion_ranges(W1w, Wcw, t.dist, rw, k, float(tau))
            res = _kernel_call(t, W1w, Wcw, rw, k, tau, top_m, 0, only_start, True,
                               max(lmin, lo), min(lmax, hi), empty, 0, max_scans, init,
                               mu_a if cells > 1 else -np.inf,
                               mu_b if mu_b <= mu_max else np.inf, ranges=ranges)
            init = (res[1], res[2], res[3], res[4])
            visited += int(res[0])
            if res[5] > best_et:
                best_et, best_idx = res[5], res[6]
        mu_a = mu_b
    return (visited, init[0], init[1], init[2], init[3], best_et, best_idx,
            np.empty(0), np.empty(0), count)


def _reach_tables_w(W1: np.ndarray, Wc: np.ndarray, k: int, tau: float):
    return K.reach_tables(np.ascontiguousarray(W1), np.ascontiguousarray(Wc), int(k),
                          float(tau))


class _SpanTables:
    """Angle classes of the samples and the distance-sorted rows, for the span-aware
    search (non-convex O+); built once per :class:`SearchTables` (see :meth:`of`)."""

    def __init__(self, t: SearchTables):
        (self.val, self.cls, self.ptr, self.items, self.sparse, self.lg, self.up, self.dn,
         self.group, self.bits) = K.angle_classes(t.angles, math.pi - ANGLE_TOL)
        self.dord = np.ascontiguousarray(np.argsort(t.dist, axis=1, kind="stable"))
        self.dsort = np.ascontiguousarray(np.take_along_axis(t.dist, self.dord, axis=1))

    @classmethod
    def of(cls, t: SearchTables) -> "_SpanTables":
        sp = t._cache.get("span")
        if sp is None:
            sp = t._cache["span"] = cls(t)
        return sp

    @property
    def classes(self) -> int:
        return len(self.val)


def _span_call(t: SearchTables, sp: _SpanTables, k: int, tau: float, top_m: int, *,
               budget: list, prune: bool = False, seeds: np.ndarray | None = None,
               stop_after: int = 0, maximize: bool = False, et_floor: float = -np.inf,
               cap: int = 0, reach: np.ndarray | None = None, ranges=None):
    """One run of :func:`robocage._kernels.span_cycles` at threshold tau.

    ``budget`` is a one-element list of the candidate checks still allowed; it is
    decreased, and SearchBudgetError raised when a search does not finish within it.
    """
    if reach is None:
        reach, _ = _reach_tables(t, k, tau)
    M = K.span_masks(t.W1, reach, k, float(tau), sp.bits)
    use_pairs = k >= 4
    if use_pairs:
        J, g16c, ext = K.span_pairs(t.W1, reach, float(tau), sp.group, sp.cls)
    else:
        J, g16c = np.zeros((1, 1, 16), dtype=np.uint16), np.zeros(1, dtype=np.int64)
        ext = np.full((16, 2), -1, dtype=np.int64)
    reach_t = np.ascontiguousarray(reach.transpose(0, 2, 1))
    lmin, lmax = _edge_range(t, tau)
    margin = 1e-12 * max(lmax, 1e-300) ** 3
    if t.samples.exact:
        arc, length = np.ascontiguousarray(t.samples.s, dtype=np.float64), float(t.samples.length)
    else:
        arc, length = np.zeros(t.n), 1e300
    init = (np.full(top_m, np.inf), np.full(top_m, -np.inf),
            np.full((top_m, k), -1, dtype=np.int64), 0)
    if seeds is None:
        seeds = np.zeros((0, k), dtype=np.int64)
    res = K.span_cycles(t.W1, t.Wc, t.dist, reach_t, M, int(k), float(tau), int(top_m),
                        t.angles, math.pi - ANGLE_TOL, sp.cls, sp.classes, sp.ptr, sp.items,
                        sp.sparse, sp.lg, sp.up, sp.dn, sp.group, sp.dord, sp.dsort,
                        use_pairs, J, g16c, ext, int(cap), bool(prune),
                        lmin, lmax, margin, arc, length, np.ascontiguousarray(seeds),
                        int(stop_after), int(max(budget[0], 0)), init[0], init[1], init[2],
                        int(init[3]), bool(maximize), float(et_floor), ranges is not None,
                        ranges[0] if ranges is not None else _NO_RANGE,
                        ranges[1] if ranges is not None else _NO_RANGE)
    budget[0] -= int(res[10])
    if not res[9] and stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={k} exceeded its budget of candidate checks on "
            f"{t.n} samples")
    return res


def _span_search(t: SearchTables, k: int, a: float, top_m: int, max_scans: int,
                 t0: float) -> FormationSearch:
    """The exact search for non-monotone normals (non-convex O+), see :func:`fast_search`.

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
    lb, _ = K.polish_et(_seeds(t.n, k), t.W1, t.Wc, t.dist, t.angles, lim, k)
    if np.isfinite(lb):
        thr, floor = float(lb), float(np.nextafter(lb, -np.inf))
    else:
        thr, floor = -np.inf, -np.inf
    res = _span_call(t, sp, k, thr, 1, budget=budget, maximize=True, et_floor=floor)
    if res[6][0] < 0:
        return FormationSearch(k, None, None, a, 0, (), None, time.perf_counter() - t0, "fast")
    tmax = float(res[5])
    tidx = tuple(int(i) for i in res[6])
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    reach, sup = _reach_tables(t, k, tau)
    prune = sup > _EXACT_COUNT_LIMIT
    if not prune:
        res = _span_call(t, sp, k, tau, top_m, budget=budget, reach=reach)
        count = int(res[0])
    else:
        targets = np.array([f * t.samples.length / k
                            for f in (0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)])
        seeds = np.concatenate([_seeds(t.n, k),
                                K.guided_seeds(t.W1, t.Wc, t.dist, reach, k, float(tau),
                                               targets),
                                np.array([tidx], dtype=np.int64)])
        res = _span_call(t, sp, k, tau, top_m, budget=budget, reach=reach, prune=True,
                         seeds=seeds)
        count = int(round(sup))
    nfill = int(res[4])
    if nfill == 0:  # pragma: no cover - the tau_max formation is a member
        raise RuntimeError("formation search inconsistent: T_tau is empty")
    cands = tuple((tuple(int(i) for i in res[3][q]), float(res[2][q]), float(res[1][q]))
                  for q in range(nfill))
    return FormationSearch(k, tmax, tau, a, count, cands, tidx, time.perf_counter() - t0,
                           "fast", (not prune) and count < 2**53)


def fast_search(tables: SearchTables, k: int, alpha: float = PAPER.alpha, *,
                top_m: int = 64, max_formations: int = _MAX_FORMATIONS,
                max_scans: int | None = None) -> FormationSearch:
    """The exact formation search over the samples (fast).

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
        return FormationSearch(k, None, None, a, 0, (), None, time.perf_counter() - t0, "fast")
    if not tables.monotone:
        return _span_search(tables, k, a, top_m,
                            _SPAN_MAX_SCANS if max_scans is None else int(max_scans), t0)
    scans = _MAX_SCANS if max_scans is None else int(max_scans)
    lb = K.equal_spacing_bound(tables.W1, tables.Wc, k)
    tmax = K.bottleneck_cycle(tables.W1, tables.Wc, k, lb)
    tmax = float(tmax) if np.isfinite(tmax) else None
    if tmax is None:
        return FormationSearch(k, None, None, a, 0, (), None, time.perf_counter() - t0, "fast")
    tau = a * tmax
    if tau > tmax:  # rounding for alpha = 1
        tau = tmax
    # convex: every cycle of the threshold graph is immobilizing, so the matrix count is
    # |T_tau| and the DFS prunes on the scatter
    (_, top_sc, top_et, top_idx, nfill, best_et, best_idx, _, _, mcount) = _enumerate(
        tables, k, tau, top_m, max_formations=max_formations, prune=True, max_scans=scans)
    count = int(round(mcount))
    count_exact = True
    # the lexicographically first formation attaining tau_max (T_{tau_max} is small)
    res = _enumerate(tables, k, tmax, 1, max_formations=max_formations, stop_after=1,
                     max_scans=scans)
    best_et, best_idx = res[5], res[6]
    if count == 0 or nfill == 0 or best_et != tmax:  # pragma: no cover - consistency
        raise RuntimeError(f"formation search inconsistent: tau_max {tmax} vs {best_et}")
    cands = tuple((tuple(int(i) for i in top_idx[q]), float(top_et[q]), float(top_sc[q]))
                  for q in range(nfill))
    return FormationSearch(k, tmax, tau, a, int(count), cands,
                           tuple(int(i) for i in best_idx), time.perf_counter() - t0, "fast",
                           count_exact and count < 2**53)


def _alpha(alpha: Any) -> float:
    a = check_nonnegative("alpha", alpha)
    if a > 1.0:
        raise InvalidParameterError(f"alpha must be in [0, 1], got {a!r}")
    return a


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
    (:func:`robocage.immobilization.angular_gaps`), e_t is the min depth over the cyclic
    boundary-order pairs and the scatter uses the same formula; it shares only the depth
    and distance tables with :func:`fast_search`.
    """
    k = _int_param("k", k, 3)
    a = _alpha(alpha)
    t0 = time.perf_counter()
    n = tables.n
    ang = tables.angles
    dep = tables.depth
    dist = tables.dist
    lim = math.pi - ANGLE_TOL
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
        imm = gaps.max(axis=1) < lim
        c = c[imm]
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
        return FormationSearch(k, None, None, a, 0, (), None, time.perf_counter() - t0,
                               "brute-force")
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
    cands = tuple((tuple(int(i) for i in c[q]), float(et[q]), float(sc[q])) for q in order)
    return FormationSearch(k, tmax, tau, a, count, cands, tmax_idx,
                           time.perf_counter() - t0, "brute-force")


# --------------------------------------------------------------------------- symmetry


def _symmetries(shape: Shape) -> list[np.ndarray]:
    """Orthogonal 2x2 maps (about the centroid) that map a polygon onto itself."""
    if not isinstance(shape, Polygon):
        return [np.eye(2)]
    v = shape.vertices
    scale = max(1.0, float(np.abs(v).max()))
    tol = 1e-9 * scale
    out = []
    r0 = math.hypot(*v[0])
    th0 = math.atan2(v[0, 1], v[0, 0])
    for j in range(len(v)):
        if abs(math.hypot(*v[j]) - r0) > tol:
            continue
        thj = math.atan2(v[j, 1], v[j, 0])
        phi = thj - th0
        c, s = math.cos(phi), math.sin(phi)
        rot = np.array([[c, -s], [s, c]])
        psi = th0 + thj  # reflection across the line at angle psi / 2
        c2, s2 = math.cos(psi), math.sin(psi)
        ref = np.array([[c2, s2], [s2, -c2]])
        for g in (rot, ref):
            img = v @ g.T
            dmin = np.hypot(*(img[:, None, :] - v[None, :, :]).transpose(2, 0, 1)).min(axis=1)
            if np.all(dmin <= tol) and not any(np.allclose(g, h) for h in out):
                out.append(g)
    return out or [np.eye(2)]


def _congruent(shape: Shape, syms: list[np.ndarray], a: np.ndarray, b: np.ndarray,
               tol: float) -> bool:
    """True if some symmetry of the shape maps contact set a (k, 2) onto b within tol."""
    if len(a) != len(b):
        return False
    if isinstance(shape, Disk):
        # a disk's symmetries are all rotations and reflections: compare the cyclic
        # sequences of angular gaps up to shift and reversal
        ga = angular_gaps(np.arctan2(a[:, 1], a[:, 0]))
        gb = angular_gaps(np.arctan2(b[:, 1], b[:, 0]))
        rad = float(np.hypot(*a[0]))
        atol = tol / max(rad, 1e-12)
        k = len(ga)
        for seq in (gb, gb[::-1]):
            for sft in range(k):
                if np.all(np.abs(np.roll(seq, sft) - ga) <= atol):
                    return True
        return False
    for g in syms:
        img = a @ g.T
        dmin = np.hypot(*(img[:, None, :] - b[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        if np.all(dmin <= tol):
            return True
    return False


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class CandidateTrial:
    """One certified candidate formation (a member of T_tau, after fine tuning).

    Attributes
    ----------
    indices : tuple of int
        Sample indices (boundary order).
    e_t, scatter : float
        e_t (m) and scatter (m^2) before fine tuning.
    verdict : str
        ``caged`` / ``escapes`` / ``uncertain`` of the fine-tuned formation.
    tolerance : float or None
        eps* (m) when the verdict is caged.
    accepted : bool
        verdict caged and eps* >= require.
    seconds : float
        Certification time.
    note : str
        What certified it (or why it was not certified).
    """

    indices: tuple
    e_t: float
    scatter: float
    verdict: str
    tolerance: float | None
    accepted: bool
    seconds: float
    note: str = ""

    def to_json(self) -> dict:
        return {"indices": list(self.indices), "e_t": self.e_t, "scatter": self.scatter,
                "verdict": self.verdict, "tolerance": self.tolerance,
                "accepted": self.accepted, "seconds": self.seconds, "note": self.note}

    @classmethod
    def from_json(cls, d: dict) -> "CandidateTrial":
        return cls(tuple(int(i) for i in d["indices"]), float(d["e_t"]), float(d["scatter"]),
                   str(d["verdict"]), None if d["tolerance"] is None else float(d["tolerance"]),
                   bool(d["accepted"]), float(d["seconds"]), str(d.get("note", "")))


@dataclass(frozen=True)
class KTrial:
    """The per-k log of the robot count (paper's external (a)).

    Attributes
    ----------
    k : int
    immobilizing : bool
        Whether an immobilizing formation of k samples exists.
    tau_max, tau : float or None
        (m).
    t_tau_size : int
        ``|T_tau|`` (an upper bound when ``t_tau_exact`` is False).
    candidates : tuple of CandidateTrial
        Candidates certified, in order.
    accepted : bool
        The certified decision.
    paper_rule : bool
        The paper's switch alone: an immobilizing formation exists and
        ``tau_max >= require``.
    reason : str
        Why k was accepted or rejected (one line).
    search_seconds, certify_seconds : float
    t_tau_exact : bool
        False when ``t_tau_size`` is an upper bound.
    samples : int or None
        Boundary samples the search of this k ran on (None: not searched).
    sampling : str
        How the sampling was chosen, e.g. ``"default"`` or ``"888 samples: budget
        exceeded; searched on 444"``.
    """

    k: int
    immobilizing: bool
    tau_max: float | None
    tau: float | None
    t_tau_size: int
    candidates: tuple
    accepted: bool
    paper_rule: bool
    reason: str
    search_seconds: float
    certify_seconds: float
    t_tau_exact: bool = True
    samples: int | None = None
    sampling: str = ""

    @property
    def best_tolerance(self) -> float | None:
        vals = [c.tolerance for c in self.candidates if c.tolerance is not None]
        return max(vals) if vals else None

    def to_json(self) -> dict:
        return {"k": self.k, "immobilizing": self.immobilizing, "tau_max": self.tau_max,
                "tau": self.tau, "t_tau_size": self.t_tau_size,
                "t_tau_exact": self.t_tau_exact,
                "candidates": [c.to_json() for c in self.candidates],
                "accepted": self.accepted,
                "paper_rule": self.paper_rule,
                "paper_rule_text": "paper rule: tau_max >= require",
                "reason": self.reason, "search_seconds": self.search_seconds,
                "certify_seconds": self.certify_seconds,
                "verdict": self.candidates[0].verdict if self.candidates else None,
                "tolerance": self.best_tolerance, "samples": self.samples,
                "sampling": self.sampling}

    @classmethod
    def from_json(cls, d: dict) -> "KTrial":
        return cls(int(d["k"]), bool(d["immobilizing"]), _opt(d["tau_max"]), _opt(d["tau"]),
                   int(d["t_tau_size"]),
                   tuple(CandidateTrial.from_json(c) for c in d["candidates"]),
                   bool(d["accepted"]), bool(d["paper_rule"]), str(d["reason"]),
                   float(d["search_seconds"]), float(d["certify_seconds"]),
                   bool(d.get("t_tau_exact", True)),
                   None if d.get("samples") is None else int(d["samples"]),
                   str(d.get("sampling", "")))


def _opt(v):
    return None if v is None else float(v)


def _ro(a: Any, shape: tuple | None = None) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Plan:
    """A robust caging plan: k robots around the object, certified.

    All positions are in the **object frame** (reference = area centroid); the plan is
    certified with the object at pose (0, 0, 0).

    Attributes
    ----------
    shape : Polygon or Disk
    robot_radius : float
        (m).
    k : int
        Number of robots.
    indices : tuple of int
        Sample indices of the contacts (boundary order).
    contacts : ndarray, shape (k, 2)
        Contact positions on the boundary of O+ (m), before fine tuning.
    positions : ndarray, shape (k, 2)
        Robot centres after fine tuning (m): ``contacts + beta * tau_max * normals``.
    normals : ndarray, shape (k, 2)
        Outward unit normals of O+ at the contacts.
    e_t, tau_max, tau : float
        (m), before fine tuning.
    scatter : float
        (m^2), before fine tuning.
    verdict : str
        Certified verdict of ``positions``: caged / escapes / uncertain.
    tolerance : float or None
        eps* (m) of ``positions`` (None unless caged).
    accepted : bool
        verdict caged and tolerance >= require (False only with a fixed robot count).
    t_tau_size : int
        ``|T_tau|``.
    tried : tuple of KTrial
        Per-k log.
    params : dict
        Every parameter, the sampling and the approximations used.
    seconds : float
        Wall time (s) of :func:`plan`.
    """

    shape: Shape
    robot_radius: float
    k: int
    indices: tuple
    contacts: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    e_t: float
    tau_max: float
    tau: float
    scatter: float
    verdict: str
    tolerance: float | None
    accepted: bool
    t_tau_size: int
    tried: tuple
    params: dict = field(default_factory=dict)
    seconds: float = 0.0

    def world_positions(self, pose: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Robot centres ``(k, 2)`` in the world for the object at ``pose`` (x, y, theta)."""
        return transform_points(self.positions, as_pose(pose))

    def to_json(self) -> dict:
        """Plain-JSON form (lists, floats, strings); inverse of :meth:`from_json`."""
        return {
            "robots": self.k,
            "contacts": self.contacts.tolist(),
            "positions": self.positions.tolist(),
            "normals": self.normals.tolist(),
            "indices": list(self.indices),
            "e_t": self.e_t,
            "tau_max": self.tau_max,
            "tau": self.tau,
            "scatter": self.scatter,
            "verdict": self.verdict,
            "tolerance": self.tolerance,
            "accepted": self.accepted,
            "t_tau_size": self.t_tau_size,
            "tried": [t.to_json() for t in self.tried],
            "seconds": self.seconds,
            "shape": self.shape.to_json(),
            "robot_radius": self.robot_radius,
            "params": dict(self.params),
        }

    @classmethod
    def from_json(cls, data: dict) -> "Plan":
        """Rebuild a plan from :meth:`to_json` output (e.g. in a worker process)."""
        if not isinstance(data, dict):
            raise InvalidInputError("plan JSON must be an object")
        try:
            k = int(data["robots"])
            return cls(
                shape=shape_from_json(data["shape"]),
                robot_radius=float(data["robot_radius"]),
                k=k,
                indices=tuple(int(i) for i in data["indices"]),
                contacts=_ro(data["contacts"], (k, 2)),
                positions=_ro(data["positions"], (k, 2)),
                normals=_ro(data["normals"], (k, 2)),
                e_t=float(data["e_t"]), tau_max=float(data["tau_max"]),
                tau=float(data["tau"]), scatter=float(data["scatter"]),
                verdict=str(data["verdict"]),
                tolerance=_opt(data["tolerance"]),
                accepted=bool(data["accepted"]),
                t_tau_size=int(data["t_tau_size"]),
                tried=tuple(KTrial.from_json(t) for t in data["tried"]),
                params=dict(data.get("params", {})),
                seconds=float(data.get("seconds", 0.0)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(f"invalid plan JSON: {exc}") from None

    def tau_profile(self, **kwargs) -> dict:
        """|T_tau| and the best scatter as functions of tau (see :func:`tau_profile`)."""
        return tau_profile(self.shape, self.robot_radius, self.k, **kwargs)

    def plot(self, path: Any = None, *, profile: bool = True, **kwargs):
        """Figure: shape, O+, robots, adjacent C-obstacle intersections (paper Fig. 5) and
        |T_tau| / best scatter versus tau (Fig. 6). Saved to ``path`` if given."""
        from .viz.plan import plot_plan

        return plot_plan(self, path=path, profile=profile, **kwargs)


# --------------------------------------------------------------------------- profile


def tau_profile(shape: Shape, robot_radius: float, k: int, *, samples: int | None = None,
                max_formations: int = 3_000_000, points: int = 60) -> dict:
    """Size of T_tau and the smallest scatter in T_tau as functions of tau (paper Fig. 6).

    Every immobilizing formation is enumerated once (e_t, scatter), so the curves are exact
    over the samples used. To bound the work the boundary is re-sampled with the largest
    number of samples (at most the plan's default) for which the immobilizing formations
    number at most ``max_formations``; the number used is reported.

    Returns
    -------
    dict
        ``tau`` (points,), ``size`` (points,), ``best_scatter`` (points,) (NaN where T_tau is
        empty), ``tau_max``, ``samples``, ``formations``.
    """
    k = _int_param("k", k, 3)
    n = samples if samples is not None else len(boundary_samples(shape, robot_radius))
    n = int(n)
    while True:
        t = build_tables(shape, robot_radius, samples=n)
        _, count = _reach_tables(t, k, -np.inf)
        if count <= max_formations or n <= 3 * k:
            break
        n = max(3 * k, int(n * (max_formations / count) ** (1.0 / k) * 0.95))
    cap = int(count) + 1
    res = _enumerate(t, k, -np.inf, 1, cap=cap, max_formations=max(max_formations, cap))
    cnt = int(res[0])
    et = res[7][:cnt]
    sc = res[8][:cnt]
    if cnt == 0:
        return {"tau": [], "size": [], "best_scatter": [], "tau_max": None,
                "samples": n, "formations": 0}
    order = np.argsort(-et, kind="stable")
    et_s = et[order]
    best = np.minimum.accumulate(sc[order])
    tmax = float(et_s[0])
    taus = np.linspace(0.0, tmax, points)
    # |T_tau| = number with e_t >= tau
    pos = np.searchsorted(-et_s, -taus, side="right")
    size = pos.astype(int)
    bsc = np.where(pos > 0, best[np.maximum(pos - 1, 0)], np.nan)
    return {"tau": taus.tolist(), "size": size.tolist(),
            "best_scatter": [None if not np.isfinite(x) else float(x) for x in bsc],
            "tau_max": tmax, "samples": n, "formations": cnt}


# --------------------------------------------------------------------------- planning


def _certify(shape: Shape, positions: np.ndarray, r: float, band: float,
             resolution: float) -> tuple[str, float | None, str, float]:
    """(verdict, eps* or None, note, seconds) of robots at ``positions`` (object at 0)."""
    t0 = time.perf_counter()
    try:
        from . import cspace
    except ModuleNotFoundError as exc:
        if exc.name == "robocage.cspace":
            return ("uncertain", None, "not certified: robocage.cspace is not available",
                    time.perf_counter() - t0)
        raise
    tol = cspace.cage_tolerance(shape, positions, r, (0.0, 0.0, 0.0),
                                resolution=resolution, band=band)
    verdict = str(tol.verdict_at_zero)
    eps = float(tol.eps) if verdict == "caged" else None
    note = (f"robocage.cspace.cage_tolerance: {tol.checks} check(s), band {tol.band:g} m"
            + ("" if eps is None else
               f", eps* in [{tol.eps:.4f}, {tol.upper:.4f}] m"
               + (" (capped at the robot radius)" if tol.capped else "")))
    return verdict, eps, note, time.perf_counter() - t0


def plan(shape: Shape | str, robot_radius: float = PAPER.robot_radius, *,
         require: float = PAPER.require, alpha: float = PAPER.alpha,
         beta: float | None = None, samples: int | None = None, robots: int | None = None,
         max_robots: int = PAPER.max_robots, candidates: int = 4, band: float = 0.01,
         resolution: float = 1e-3, certify: bool = True) -> Plan:
    """Plan a certified robust cage with the least number of robots.

    Parameters
    ----------
    shape : Polygon, Disk or str
        The planar caging shape (a string is parsed by :func:`robocage.shapes.parse_shape`).
    robot_radius : float
        r (m), default 0.15.
    require : float
        Required tolerance eps* (m), default 0.01 (the paper's 1 cm control error).
    alpha : float
        ``tau = alpha * tau_max``, default 0.7.
    beta : float, optional
        Fine tuning ``beta * tau_max`` (default 0.1, or 0.01 when ``shape.solid == "ball"``).
    samples : int, optional
        Boundary samples (default: spacing <= 1 cm and at least 360).
    robots : int, optional
        Fix k (the plan is returned even if it does not meet ``require``; see ``accepted``).
    max_robots : int
        Largest k tried (default 8).
    candidates : int
        Candidates of T_tau certified per k before trying k + 1 (symmetric copies of a
        candidate already tried are skipped).
    band, resolution : float
        Passed to :func:`robocage.cspace.check_cage` / ``cage_tolerance`` (m).
    certify : bool
        If False (or if :mod:`robocage.cspace` is unavailable), no certification: verdict
        ``uncertain`` and k is accepted by the paper's rule ``tau_max >= require``.

    Returns
    -------
    Plan

    Raises
    ------
    NotCageableError
        No k up to ``max_robots`` qualifies (the message names the best found).
    """
    t_start = time.perf_counter()
    from .shapes import parse_shape

    shp = parse_shape(shape)
    r = check_nonnegative("robot radius", robot_radius)
    req = check_nonnegative("require", require)
    a = _alpha(alpha)
    if beta is None:
        b = PAPER.beta_ball if getattr(shp, "solid", "") == "ball" else PAPER.beta
    else:
        b = check_nonnegative("beta", beta)
    kmax = _int_param("max_robots", max_robots, 3)
    if robots is not None:
        kfix = _int_param("robots", robots, 3)
        ks = [kfix]
    else:
        ks = list(range(3, kmax + 1))
    ncand = _int_param("candidates", candidates, 1)
    band = check_positive("band", band)
    resolution = check_positive("resolution", resolution)

    tables = build_tables(shp, r, samples=samples)
    n_full = tables.n
    cache = {n_full: tables}
    syms = _symmetries(shp)
    use_cert = bool(certify)
    top_m = max(64, 16 * ncand)
    tried: list[KTrial] = []
    chosen = None  # (trial, cand tuple, FormationSearch, cert, tables)
    fallback = None
    n_start = n_full
    for k in ks:
        t_k = time.perf_counter()
        fs, tb, note = _search_k(shp, r, k, a, top_m, cache, n_start)
        if fs is None:
            tried.append(KTrial(k, False, None, None, 0, (), False, False,
                                f"not searched: {note}", time.perf_counter() - t_k, 0.0,
                                True, None, note))
            continue
        n_start = min(n_start, tb.n)  # larger k only get harder
        bs = tb.samples
        spacing = bs.length / len(bs)
        if fs.tau_max is None:
            tried.append(KTrial(k, False, None, None, 0, (), False, False,
                                f"no immobilizing formation of {k} samples",
                                time.perf_counter() - t_k, 0.0, True, tb.n, note))
            continue
        paper_ok = fs.tau_max >= req
        trials: list[CandidateTrial] = []
        done: list[np.ndarray] = []
        cert_secs = 0.0
        accepted = None
        for idx, et, sc in fs.candidates:
            if len(trials) >= ncand:
                break
            ii = np.array(idx)
            c = bs.points[ii]
            if any(_congruent(shp, syms, d, c, 1.01 * spacing) for d in done):
                continue
            done.append(c)
            pos = c + b * fs.tau_max * bs.normals[ii]
            if use_cert:
                verdict, eps, cnote, secs = _certify(shp, pos, r, band, resolution)
                if cnote.startswith("not certified"):
                    use_cert = False
            else:
                verdict, eps, cnote, secs = ("uncertain", None,
                                             "not certified (certify=False)", 0.0)
            cert_secs += secs
            if use_cert:
                ok = verdict == "caged" and eps is not None and eps >= req
            else:
                ok = paper_ok
            trials.append(CandidateTrial(idx, et, sc, verdict, eps, ok, secs, cnote))
            if ok:
                accepted = (idx, et, sc, pos)
                break
        where = "" if tb.n == n_full else f" on {tb.n} samples ({note})"
        if accepted is not None:
            if use_cert:
                t = trials[-1]
                reason = (f"accepted: candidate {len(trials)} certified caged with "
                          f"eps* {t.tolerance:.4f} m >= require {req:g} m{where}")
            else:
                reason = (f"accepted by the paper rule (not certified): tau_max "
                          f"{fs.tau_max:.4f} m >= require {req:g} m{where}")
        else:
            if use_cert:
                reason = (f"rejected: {len(trials)} candidate(s) not certified with eps* >= "
                          f"{req:g} m ({_verdicts(trials)}){where}")
            else:
                reason = (f"rejected by the paper rule: tau_max {fs.tau_max:.4f} m < "
                          f"{req:g} m{where}")
        kt = KTrial(k, True, fs.tau_max, fs.tau, fs.count, tuple(trials), accepted is not None,
                    bool(paper_ok), reason, fs.seconds, cert_secs, fs.count_exact, tb.n, note)
        tried.append(kt)
        if fallback is None and trials:
            first = fs.candidates[0]
            ii = np.array(first[0])
            fallback = (kt, first, fs, bs.points[ii] + b * fs.tau_max * bs.normals[ii],
                        trials[0], tb)
        if accepted is not None:
            chosen = (kt, accepted, fs, trials[-1], tb)
            break
    final = (chosen[4] if chosen is not None else fallback[5] if fallback is not None
             else tables)
    fbs = final.samples
    params = {
        "robot_radius": r, "require": req, "alpha": a, "beta": b, "samples": len(fbs),
        "spacing": fbs.length / len(fbs), "samples_default": n_full,
        "sampling": [f"k={t.k}: " + (f"searched on {t.samples} samples"
                                     if t.samples is not None else "not searched")
                     + ("" if t.sampling == "default" else f" ({t.sampling})")
                     for t in tried],
        "robots": robots, "max_robots": kmax, "candidates": ncand,
        "band": band, "resolution": resolution, "certified": use_cert,
        "angle_tol": ANGLE_TOL, "monotone_normals": tables.monotone,
        "search": "pair-decomposed DP + DFS" if tables.monotone
        else "DFS with span pruning of prefixes and positive-span test at the leaves "
             "(non-convex)",
        "search_budget": _MAX_SCANS if tables.monotone else _SPAN_MAX_SCANS,
        "depth": tables.body.approximation, "depth_error": tables.body.error,
        "samples_exact": fbs.exact, "tie_rule": TIE_RULE,
        "planar_mode": getattr(shp, "planar_mode", ""),
        "fine_tuning": f"positions = contacts + beta * tau_max * normals (beta {b:g})",
    }
    if chosen is None:
        if robots is not None and fallback is not None:
            kt, (idx, et, sc), fs, pos, ct, tb = fallback
            return _make_plan(shp, r, kt.k, idx, tb.samples, pos, et, fs, sc, ct, False,
                              tried, params, t_start)
        raise NotCageableError(_not_cageable_message(shp, tried, req, n_full))
    kt, (idx, et, sc, pos), fs, ct, tb = chosen
    return _make_plan(shp, r, kt.k, idx, tb.samples, pos, et, fs, sc, ct, True, tried,
                      params, t_start)


#: Coarsest sampling the budget fallback goes down to.
_MIN_FALLBACK_SAMPLES = 64


def _search_k(shp: Shape, r: float, k: int, a: float, top_m: int, cache: dict,
              n_start: int):
    """fast_search for one k, halving the samples while the search exceeds its budget.

    The search starts at ``n_start`` samples (the default sampling, or the coarser one a
    smaller k fell back to: the work grows with k). Returns ``(FormationSearch or None,
    SearchTables or None, note)``; ``note`` is ``"default"`` or says which samplings
    exceeded the budget.
    """
    n = n_start
    failed: list[int] = []
    n_full = max(cache)
    start = ("" if n_start == n_full else
             f"started at {n_start} samples as a smaller k exceeded the budget on more")
    while True:
        tb = cache.get(n)
        if tb is None:
            tb = cache[n] = build_tables(shp, r, samples=n)
        try:
            fs = fast_search(tb, k, a, top_m=top_m)
        except SearchBudgetError:
            failed.append(n)
            nxt = n // 2
            if nxt < max(_MIN_FALLBACK_SAMPLES, 3 * k):
                return None, None, "; ".join(
                    x for x in (start, "budget exceeded on "
                                + ", ".join(map(str, failed)) + " samples") if x)
            n = nxt
            continue
        notes = [x for x in (start, "budget exceeded on " + ", ".join(map(str, failed))
                             + " samples" if failed else "") if x]
        return fs, tb, "; ".join(notes) if notes else "default"


def _verdicts(trials) -> str:
    """'escapes x3, uncertain x1' (best eps* when one is caged)."""
    if not trials:
        return "no candidate"
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.verdict] = counts.get(t.verdict, 0) + 1
    out = ", ".join(f"{v} x{c}" for v, c in counts.items())
    tols = [t.tolerance for t in trials if t.tolerance is not None]
    if tols:
        out += f", best eps* {max(tols):.4f} m"
    return out


def _not_cageable_message(shp: Shape, tried: list, req: float, n_full: int) -> str:
    """One line: the k tried and why each failed, then the best found."""
    name = shp.name or type(shp).__name__.lower()
    ks = [t.k for t in tried]
    krange = f"{ks[0]}" if len(ks) == 1 else f"{ks[0]}..{ks[-1]}"
    parts = []
    for t in tried:
        if t.samples is None:
            parts.append(f"k={t.k} not searched ({t.sampling})")
            continue
        on = "" if t.samples == n_full else f" on {t.samples} samples"
        if not t.immobilizing:
            parts.append(f"k={t.k} no immobilizing formation{on}")
        else:
            parts.append(f"k={t.k} tau_max {_fmt_m(t.tau_max)}{on}: "
                         f"{_verdicts(t.candidates)}")
    searched = [t for t in tried if t.immobilizing and t.candidates]
    if not searched:
        best = "none (no k has a certified candidate)"
    else:
        bt = max(searched, key=lambda t: ((t.best_tolerance if t.best_tolerance is not None
                                           else -1.0),
                                          t.tau_max if t.tau_max is not None else -1.0))
        best = (f"k={bt.k}, tau_max {_fmt_m(bt.tau_max)}, verdict {bt.candidates[0].verdict}, "
                f"eps* {_fmt_m(bt.best_tolerance)}")
    return (f"no formation of {krange} robots is certified caged with eps* >= {req:g} m for "
            f"{name} ({n_full} samples): {'; '.join(parts)}; best found: {best}")


def _fmt_m(x) -> str:
    return "n/a" if x is None else f"{x:.4f} m"


def _make_plan(shp, r, k, idx, bs, pos, et, fs, sc, ct, accepted, tried, params, t_start):
    ii = np.array(idx)
    return Plan(shape=shp, robot_radius=r, k=k, indices=tuple(int(i) for i in idx),
                contacts=_ro(bs.points[ii]), positions=_ro(pos), normals=_ro(bs.normals[ii]),
                e_t=float(et), tau_max=float(fs.tau_max), tau=float(fs.tau),
                scatter=float(sc), verdict=ct.verdict, tolerance=ct.tolerance,
                accepted=bool(accepted), t_tau_size=int(fs.count), tried=tuple(tried),
                params=params, seconds=time.perf_counter() - t_start)
