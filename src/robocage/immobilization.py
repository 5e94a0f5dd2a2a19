"""First-order translational immobilization by frictionless point contacts.

A robot touching ``O+ = O (+) disk(r)`` at a boundary point acts, to first order, as a
frictionless point contact whose outward normal is the normal of ``O+`` there. A set of
contacts **translationally immobilizes** the object iff the outward normals positively span
the plane, i.e. sorted by angle every cyclic gap is strictly less than pi. This
holds for any shape, convex or not.

For a convex ``O+`` the normal angle is monotone along the boundary, so for contacts taken
in boundary order the angular gaps are the gaps between *consecutive* contacts: the test
decomposes into adjacent pairs (`gap_tables`), which is what makes the planner's
search fast.

A gap is counted as "< pi" only if it is below ``pi - ANGLE_TOL``: formations that are
immobilizing only within floating-point rounding (e.g. three contacts on a rectangle's
edges, one gap being pi up to 1e-16) are rejected.

Examples
--------
>>> import numpy as np
>>> positively_spans(np.array([[1.0, 0.0], [-0.5, 0.9], [-0.5, -0.9]]))
True
>>> positively_spans(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]))
False
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .config import PLANNER_TOL
from .errors import InvalidInputError

__all__ = [
    "ANGLE_TOL",
    "normal_angles",
    "angular_gaps",
    "max_angular_gap",
    "positively_spans",
    "is_immobilizing",
    "unwrapped_angles",
    "gap_tables",
]

#: Margin (rad) below pi that every angular gap must respect to count as immobilizing.
ANGLE_TOL = PLANNER_TOL.immobilization_angle


def _normals(normals: Any) -> np.ndarray:
    try:
        n = np.asarray(normals, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError("normals must be an (N, 2) array of numbers") from None
    if n.ndim != 2 or n.shape[1] != 2:
        raise InvalidInputError(f"normals must have shape (N, 2), got {n.shape}")
    if not np.all(np.isfinite(n)):
        raise InvalidInputError("normals contain NaN or infinite values")
    if np.any(np.hypot(n[:, 0], n[:, 1]) == 0.0):
        raise InvalidInputError("normals contain a zero vector")
    return n


def normal_angles(normals: Any) -> np.ndarray:
    """Angles (rad, in ``[0, 2 pi)``) of normal vectors ``(N, 2)``; shape ``(N,)``."""
    n = _normals(normals)
    return np.mod(np.arctan2(n[:, 1], n[:, 0]), 2.0 * math.pi)


def angular_gaps(angles: Any) -> np.ndarray:
    """Cyclic gaps (rad) between angles sorted increasingly; shape ``(N,)``, sum 2 pi."""
    a = np.sort(np.mod(np.asarray(angles, dtype=float).reshape(-1), 2.0 * math.pi))
    if a.size == 0:
        return np.array([2.0 * math.pi])
    return np.append(np.diff(a), a[0] + 2.0 * math.pi - a[-1])


def max_angular_gap(normals: Any) -> float:
    """Largest cyclic gap (rad) between the angles of the normals ``(N, 2)``."""
    return float(angular_gaps(normal_angles(normals)).max())


def positively_spans(normals: Any, tol: float = ANGLE_TOL) -> bool:
    """Tell whether the vectors ``(N, 2)`` positively span R^2 (every gap < ``pi - tol``)."""
    n = _normals(normals)
    if len(n) < 3:
        return False
    return bool(max_angular_gap(n) < math.pi - tol)


def is_immobilizing(normals: Any, tol: float = ANGLE_TOL) -> bool:
    """First-order translational immobilization by frictionless contacts with these normals.

    Parameters
    ----------
    normals : array_like, shape (k, 2)
        Outward normals of ``O+`` at the contacts (any order, any shape).
    tol : float
        Margin (rad) below pi for the angular gaps.
    """
    return positively_spans(normals, tol)


def unwrapped_angles(normals: Any, tol: float = PLANNER_TOL.unwrap_angle
                     ) -> tuple[np.ndarray, np.ndarray] | None:
    """Return the normal angles with their wrap counts along the boundary (None if not monotone).

    Parameters
    ----------
    normals : array_like, shape (N, 2)
        Normals in boundary (counter-clockwise) order.
    tol : float
        Backward steps (rad) smaller than this are rounding and treated as zero.

    Returns
    -------
    (angles, wraps) or None
        ``angles`` (N,) in ``[0, 2 pi)`` as `normal_angles`, and ``wraps`` (N,) int
        in {0, 1}: the unwrapped angle is ``angles + 2 pi * wraps``, non-decreasing, spanning
        at most 2 pi. None when the normal angle is not monotone (a non-convex ``O+``), so
        that the pair decomposition of `gap_tables` does not apply.
    """
    a = normal_angles(normals)
    d = np.diff(a)
    wrap_step = d < -math.pi  # crossing angle 0 forwards
    back = (d < -tol) & ~wrap_step
    if np.any(back):
        return None
    wraps = np.concatenate([[0], np.cumsum(wrap_step)]).astype(np.int64)
    if wraps[-1] > 1:
        return None
    unwrapped_last = a[-1] + 2.0 * math.pi * wraps[-1]
    # the last sample may share the first one's normal (an edge and the next arc start)
    if unwrapped_last - a[0] > 2.0 * math.pi + tol:
        return None
    return a, wraps


def gap_tables(angles: np.ndarray, wraps: np.ndarray,
               tol: float = ANGLE_TOL) -> tuple[np.ndarray, np.ndarray]:
    """Pair tables of the immobilization test for monotone normal angles.

    Parameters
    ----------
    angles, wraps : ndarray, shape (N,)
        From `unwrapped_angles`.
    tol : float
        Margin (rad) below pi.

    Returns
    -------
    forward : ndarray of bool, shape (N, N)
        ``forward[a, b]`` for ``a < b``: the angular gap from sample a to sample b is
        < ``pi - tol`` (False on and below the diagonal).
    closing : ndarray of bool, shape (N, N)
        ``closing[j, s]`` for ``j > s``: the wrap-around gap from sample j back to sample s
        (through angle 2 pi) is < ``pi - tol`` (False on and above the diagonal).

    Notes
    -----
    A formation ``i_1 < ... < i_k`` is immobilizing iff ``forward[i_t, i_{t+1}]`` for every t
    and ``closing[i_k, i_1]``. Each gap is computed with the same floating-point operations
    as `angular_gaps` applies to the sorted angles of the formation, so both tests
    agree exactly.
    """
    a = np.asarray(angles, dtype=float)
    w = np.asarray(wraps)
    n = len(a)
    two_pi = 2.0 * math.pi
    same = w[:, None] == w[None, :]
    # gap from a (row) forward to b (column), a < b
    fwd = np.where(same, a[None, :] - a[:, None], (a[None, :] + two_pi) - a[:, None])
    # wrap gap from j (row) to s (column), j > s
    clo = np.where(same, (a[None, :] + two_pi) - a[:, None], a[None, :] - a[:, None])
    lim = math.pi - tol
    upper = np.triu(np.ones((n, n), dtype=bool), 1)
    forward = upper & (fwd < lim)
    closing = upper.T & (clo < lim)
    return forward, closing
