"""Boundary samples and the pair tables every formation search works on.

Lengths are metres, angles radians. Arrays are ``(N,)`` over the N boundary samples or
``(N, N)`` over ordered pairs of samples.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, LimitExceededError
from ..immobilization import gap_tables, unwrapped_angles
from ..minkowski import BoundarySamples, boundary_samples
from ..robustness import DifferenceBody, difference_body, pair_tables
from ..shapes import Disk, Polygon, Shape, check_nonnegative

__all__ = ["MAX_SAMPLES", "SearchTables", "build_tables"]

#: Largest number of boundary samples a search may use: the pair tables hold a few
#: (N, N) float arrays (about 0.75 GB at this N), the reachability tables (k-1, N, N).
MAX_SAMPLES = 4000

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
        Forward / closing edge weights (``-inf`` = forbidden), see `robocage._kernels`.
        Pairs of samples closer than ``min_sep`` are forbidden edges.
    min_sep : float
        Feasibility: the robot centres of a formation are pairwise at least ``min_sep`` =
        2 r apart (m); the searches check the non-adjacent pairs as they extend a prefix.
    """

    samples: BoundarySamples
    body: DifferenceBody
    depth: np.ndarray
    dist: np.ndarray
    angles: np.ndarray
    monotone: bool
    W1: np.ndarray
    Wc: np.ndarray
    min_sep: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of samples N."""
        return len(self.angles)

    def work(self, name: str, shape: tuple, dtype: Any) -> np.ndarray:
        """Return this thread's work array ``name``, kept for later calls of the same shape.

        Zero when new; afterwards it holds what the last user left (the kernels that take
        one say what they need of it). The searches' large temporaries (span tables,
        window tables: up to 9 (N, N) planes of 8 bytes) live here: allocated afresh for
        each search they were faulted in page by page, about 6 us a page on a small
        virtual machine (up to 15 ms of a 35 ms search at 488 samples).
        """
        bufs = self._cache.setdefault(("work", threading.get_ident()), {})
        a = bufs.get(name)
        if a is None or a.shape != shape or a.dtype != dtype:
            a = bufs[name] = np.zeros(shape, dtype=dtype)
        return a


def build_tables(shape: Shape, robot_radius: float, samples: int | None = None,
                 spacing: float | None = None, *,
                 max_samples: int = MAX_SAMPLES) -> SearchTables:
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
    max_samples : int
        Limit on the number of samples (default `MAX_SAMPLES`), checked before any
        table is allocated.

    Raises
    ------
    LimitExceededError
        The sampling needs more than ``max_samples`` samples.
    """
    r = check_nonnegative("robot radius", robot_radius)
    limit = int_param("max_samples", max_samples, 3)
    if samples is not None:
        n = int_param("samples", samples, 3)
        _check_samples(n, limit, "--samples")
        bs = boundary_samples(shape, r, count=n)
    else:
        n = sample_count(shape, r, spacing)
        _check_samples(n, limit, f"{0.01 if spacing is None else spacing:g} m spacing")
        bs = boundary_samples(shape, r, spacing=spacing)
    body = difference_body(shape, r)
    depth, dist = pair_tables(bs.points, body)
    uw = unwrapped_angles(bs.normals)
    n = len(bs)
    min_sep = 2.0 * r
    sep = dist >= min_sep
    if uw is not None:
        angles, wraps = uw
        fwd, clo = gap_tables(angles, wraps)
        W1 = np.where(fwd & sep, depth, -np.inf)
        Wc = np.where(clo & sep, depth, -np.inf)
        monotone = True
    else:
        angles = bs.angles
        upper = np.triu(np.ones((n, n), dtype=bool), 1)
        W1 = np.where(upper & sep, depth, -np.inf)
        Wc = np.where(upper.T & sep, depth, -np.inf)
        monotone = False
    for a in (depth, dist, angles, W1, Wc):
        a.setflags(write=False)
    return SearchTables(bs, body, depth, dist, np.ascontiguousarray(angles), monotone,
                        np.ascontiguousarray(W1), np.ascontiguousarray(Wc), min_sep)


def int_param(name: str, value: Any, lo: int) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be an integer, got {value!r}") from None
    if v != value or v < lo:
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    return v



def sample_count(shape: Shape, robot_radius: float, spacing: float | None = None,
                 min_count: int = 360) -> int:
    """Count the samples `robocage.minkowski.boundary_samples` takes at ``spacing``.

    ``spacing`` in m (default 0.01); from the perimeter of O+ (an upper bound for non-convex
    O+).
    """
    sp = 0.01 if spacing is None else float(spacing)
    if not (np.isfinite(sp) and sp > 0):
        raise InvalidParameterError(f"sample spacing must be > 0, got {spacing!r}")
    if not isinstance(shape, Polygon | Disk):
        raise InvalidParameterError(f"unsupported shape type {type(shape).__name__}")
    perim = float(shape.perimeter) + 2.0 * np.pi * float(robot_radius)
    if not np.isfinite(perim):
        raise LimitExceededError(f"the object's perimeter {perim!r} m is not finite")
    return max(int(min_count), int(np.ceil(perim / sp)))


def _check_samples(n: int, limit: int, what: str) -> None:
    if n > limit:
        raise LimitExceededError(
            f"the search needs {n} boundary samples ({what}), over the limit of {limit} "
            "(max_samples): use fewer samples or a coarser spacing")
