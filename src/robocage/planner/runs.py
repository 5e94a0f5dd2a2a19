"""One formation search run: its result types, parameters and the convex kernel call.

Shared by the convex search (`.search`), its mean-distance cells (`.cells`)
and the non-convex search (`.span_search`). Lengths are metres; index tuples are
increasing sample indices (boundary order).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .. import _kernels as K
from ..config import PLANNER_TOL
from ..errors import InvalidParameterError, SearchBudgetError
from ..immobilization import ANGLE_TOL
from ..shapes import check_nonnegative
from .tables import SearchTables

__all__ = ["TIE_RULE", "Candidate", "FormationSearch"]

#: The documented tie rule of the formation choice.
TIE_RULE = ("smallest scatter, then largest e_t, then lexicographically smallest index "
            "tuple (i_1 < ... < i_k)")

MAX_SCANS = 1_500_000_000
_NO_RANGE = np.zeros((3, 1, 1, 1))
_NO_GRID = np.zeros(2)
_ALL_STARTS = np.zeros(0, dtype=np.bool_)
_NO_SLOT = np.zeros((1, 1, 1), dtype=np.int32)
_NO_VALS = np.zeros((1, 5))
TINY = 1e-300  # guards divisions by a zero length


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
        The best formations of T_tau under `TIE_RULE`, best first.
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


def no_formation(k: int, a: float, t0: float, method: str) -> FormationSearch:
    """Return the search result when no feasible immobilizing formation of k samples exists."""
    return FormationSearch(k=k, tau_max=None, tau=None, alpha=a, count=0, candidates=(),
                           tau_max_indices=None, seconds=time.perf_counter() - t0,
                           method=method)


def reach_tables(t: SearchTables, k: int, tau: float) -> tuple[np.ndarray, float]:
    """Reachability tables ``(k-1, N, N)`` at threshold tau and the number of k-cycles."""
    return K.reach_tables(t.W1, t.Wc, int(k), float(tau))


def reachable(t: SearchTables, k: int, tau: float) -> np.ndarray:
    """Build the reachability tables of `reach_tables` alone.

    By 0/1 counts in int32: faster where the count of k-cycles is not needed.
    """
    return K.reachability(t.W1, t.Wc, int(k), float(tau))


def by_start(reach: np.ndarray) -> np.ndarray:
    """Lay the reachability tables out by start: ``reach_t[h, s, nx] = reach[h, nx, s]``.

    Contiguous in nx, which the searches scan.
    """
    return np.ascontiguousarray(reach.transpose(0, 2, 1))


def spaced_seeds(n: int, k: int) -> np.ndarray:
    """Equally spaced formations (one per start), sorted, to seed the scatter pruning."""
    s = np.arange(n)[:, None]
    f = np.sort((s + (np.arange(k)[None, :] * n) // k) % n, axis=1)
    return np.ascontiguousarray(np.unique(f, axis=0).astype(np.int64))


#: Target adjacent distances of the greedy seeds, as fractions of perimeter / k.
_GUIDE_FRACTIONS = (0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)


def guided(t: SearchTables, k: int, tau: float, reach: np.ndarray,
            fractions: tuple = _GUIDE_FRACTIONS) -> np.ndarray:
    """Build greedy members of T_tau (`robocage._kernels.guided_seeds`).

    One per start and target distance ``f * perimeter / k`` for f in ``fractions``; rows of
    -1 where there is none.
    """
    targets = np.array([f * t.samples.length / k for f in fractions])
    return K.guided_seeds(t.W1, t.dist, reach, k, float(tau), targets)


def start_seeds(t: SearchTables, k: int, tau: float, reach: np.ndarray) -> np.ndarray:
    """Build the seeds of the pruned top-list searches: equally spaced and greedy ones."""
    return np.concatenate([spaced_seeds(t.n, k), guided(t, k, tau, reach)])


def edge_length_range(t: SearchTables, tau: float) -> tuple[float, float]:
    """Shortest and longest edge (m) of weight >= tau; (0, 0) when there is none."""
    lo, hi = K.edge_range(t.W1, t.Wc, t.dist, float(tau))
    if lo > hi:
        return 0.0, 0.0
    return float(lo), float(hi)


@dataclass(frozen=True, kw_only=True)
class SearchRun:
    """One depth-first search run, built by keyword.

    What to look for: see `robocage._kernels.enumerate_cycles`.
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
    init: K.TopInit | None = None
    mu_lo: float = -np.inf
    mu_hi: float = np.inf
    maximize: bool = False
    et_floor: float = -np.inf
    ranges: np.ndarray | None = None
    win_lo: float = -np.inf
    win_hi: float = np.inf
    slot: np.ndarray | None = None
    vals: np.ndarray | None = None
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
        margin = PLANNER_TOL.scatter_abs * max(self.lmax, TINY) ** 3
        if t.samples.exact:
            arc = np.ascontiguousarray(t.samples.s, dtype=np.float64)
            length = float(t.samples.length)
        else:  # no exact arc lengths: no arc bound on the remaining chords
            arc, length = np.zeros(t.n), 1e300
        rng = self.ranges if self.ranges is not None else _NO_RANGE
        cgrid, slot, vals = _NO_GRID, _NO_SLOT, _NO_VALS
        if self.slot is not None and self.vals is not None and self.cgrid is not None:
            cgrid, slot, vals = self.cgrid, self.slot, self.vals
        return K.Bound(float(self.lmin), float(self.lmax), float(margin), arc, length,
                       self.ranges is not None, rng, slot is not _NO_SLOT, cgrid, slot, vals,
                       float(self.cent_lo), float(self.cent_hi))

    def top(self) -> K.TopInit:
        if self.init is None:
            return K.TopInit(np.full(self.top_m, np.inf), np.full(self.top_m, -np.inf),
                             np.full((self.top_m, self.k), -1, dtype=np.int64), 0)
        return self.init

    def seed_rows(self) -> np.ndarray:
        if self.seeds is None:
            return np.zeros((0, self.k), dtype=np.int64)
        return np.ascontiguousarray(self.seeds, dtype=np.int64)


def kernel_call(t: SearchTables, W1: np.ndarray, Wc: np.ndarray, reach: np.ndarray,
                 run: SearchRun) -> K.Cycles:
    """One run of `robocage._kernels.enumerate_cycles`.

    Raises SearchBudgetError when it ran out of its candidate checks (unless it was to
    stop after ``run.stop_after`` members).
    """
    pr = K.Pairs(W1, Wc, t.dist, t.angles)
    res = K.enumerate_cycles(pr, reach, run.search(t, not t.monotone), run.bound(t),
                             run.seed_rows(), run.top(),
                             run.cell())
    if not res.complete and run.stop_after == 0:
        raise SearchBudgetError(
            f"exact formation search for k={run.k} exceeded its budget of "
            f"{run.max_scans:.3g} candidate checks on {t.n} samples: use fewer samples")
    return res


def sorted_rows(t: SearchTables) -> tuple[np.ndarray, np.ndarray]:
    """Each row's samples sorted by distance ``(N, N)`` and those distances (cached)."""
    got = t._cache.get("dsorted")
    if got is None:
        dord = np.ascontiguousarray(np.argsort(t.dist, axis=1, kind="stable"))
        dsort = np.ascontiguousarray(np.take_along_axis(t.dist, dord, axis=1))
        got = t._cache["dsorted"] = (dord, dsort)
    return got


def check_alpha(alpha: Any) -> float:
    a = check_nonnegative("alpha", alpha)
    if a > 1.0:
        raise InvalidParameterError(f"alpha must be in [0, 1], got {a!r}")
    return a
