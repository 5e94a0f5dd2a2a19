"""`PlanOptions`: every tuning knob of `robocage.planner.plan` in one immutable value.

``plan(shape, r, options=PlanOptions(alpha=0.9))`` is the 1.0 way to tune the planner;
``plan(shape, r, alpha=0.9)`` keeps working (a keyword is an override of one field). The
options a plan used are recorded in its JSON (``params["options"]``, with ``beta`` resolved
for the shape), so `PlanOptions.from_json` of them plans the same formation again.

Examples
--------
>>> from robocage.planner import PlanOptions
>>> opts = PlanOptions(robot_count=4, samples=200)
>>> opts.replace(alpha=0.9).alpha, opts.alpha
(0.9, 0.7)
>>> PlanOptions.from_json(opts.to_json()) == opts
True
>>> PlanOptions(alpha=1.5)
Traceback (most recent call last):
...
robocage.errors.InvalidParameterError: alpha must be in [0, 1], got 1.5
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._options import OptionsBase, flag
from ..config import CERTIFIER_TOL, PAPER
from ..errors import InvalidParameterError, LimitExceededError
from ..limits import check_limit
from ..shapes import check_nonnegative, check_positive
from .tables import MAX_SAMPLES

__all__ = ["MAX_INPUT_VERTICES", "MAX_NONCONVEX_VERTICES", "MAX_VERTICES", "PlanOptions"]

#: Largest polygon (vertex count) the planner accepts; simplify larger sections first
#: (the certifier offers a certified simplification).
MAX_VERTICES = 2000
#: Largest non-convex polygon planned exactly: its difference body is a union over pairs
#: of convex pieces (quadratic in their number; tables of a 160-vertex wavy polygon, 34
#: pieces, take about 0.9 s).
MAX_NONCONVEX_VERTICES = 160
#: Largest polygon accepted at all (the caging test's own limit, as every candidate is
#: certified on the polygon itself); above the exact limits the planner plans on a
#: certified outer approximation (``simplify``).
MAX_INPUT_VERTICES = CERTIFIER_TOL.max_vertices


@dataclass(frozen=True, kw_only=True)
class PlanOptions(OptionsBase):
    """The tuning knobs of `robocage.planner.plan`, validated on construction.

    Every field is keyword-only and a plain JSON value (`to_json`). Values are checked
    with the limits of `robocage.limits` (the same words as the ``plan`` command's flags)
    and stored normalised (``int`` counts, ``float`` lengths).

    Attributes
    ----------
    require : float
        Required tolerance eps* (m), default 0.01 (the paper's 1 cm control error).
    alpha : float
        ``tau = alpha * tau_max``, in [0, 1], default 0.7.
    beta : float or None
        Fine tuning ``beta * tau_max``; ``None`` (default) = 0.1, or 0.01 when
        ``shape.solid == "ball"`` (the plan records the value used).
    samples : int or None
        Boundary samples of O+ (default: spacing <= 1 cm and at least 360); at most
        ``max_samples``.
    robot_count : int or None
        Fix k, 3..64 (the plan is returned even if it does not meet ``require``; see
        ``Plan.accepted``); ``None`` = the least k from 3 to ``max_robots``.
    max_robots : int
        Largest k tried, 3..64 (default 8).
    candidates : int
        Candidates of T_tau certified per k, best first, before trying k + 1 (1..1000,
        default 4; symmetric copies of a candidate already tried are skipped); the first
        that meets the requirement is taken.
    band, resolution : float
        ``band`` and ``resolution`` (m) of `robocage.cspace.cage_tolerance` (defaults 0.01
        and 0.001), both > 0.
    certify : bool
        False (or if `robocage.cspace` is unavailable): no certification, verdict
        ``uncertain`` and k accepted by the paper's rule ``tau_max >= require``.
    max_samples : int
        Limit on the boundary samples of the search (default 4000), checked before any work.
    max_vertices, max_nonconvex_vertices : int
        Largest convex and non-convex polygon planned exactly (defaults 2000 and 160).
    simplify : bool
        A polygon over those limits is planned on a certified outer approximation (it
        contains the polygon, within a reported Hausdorff error of about 1-4 mm, and has
        at most the limit's vertices, so the robots never overlap the object); every
        candidate is then certified on the polygon itself, and ``params["planning_shape"]``
        says which. False: such a polygon raises LimitExceededError.
    max_input_vertices : int
        Largest polygon accepted at all (default 200,000 vertices, the caging test's limit).
    """

    OPTIONS_OF: ClassVar[str] = "plan()"
    OPTIONS_JSON: ClassVar[str] = "plan options"

    require: float = PAPER.require
    alpha: float = PAPER.alpha
    beta: float | None = None
    samples: int | None = None
    robot_count: int | None = None
    max_robots: int = PAPER.max_robots
    candidates: int = 4
    band: float = 0.01
    resolution: float = 1e-3
    certify: bool = True
    max_samples: int = MAX_SAMPLES
    max_vertices: int = MAX_VERTICES
    max_nonconvex_vertices: int = MAX_NONCONVEX_VERTICES
    simplify: bool = True
    max_input_vertices: int = MAX_INPUT_VERTICES

    def __post_init__(self) -> None:
        max_samples = _integer("max_samples", self.max_samples, 3)
        samples = None if self.samples is None else _integer("samples", self.samples, 3)
        if samples is not None and samples > max_samples:
            raise LimitExceededError(
                f"samples {samples} is over the limit of {max_samples} (max_samples): use "
                "fewer samples")
        values = {
            "require": check_nonnegative("require", self.require),
            "alpha": _fraction("alpha", self.alpha),
            "beta": None if self.beta is None else check_nonnegative("beta", self.beta),
            "samples": samples,
            "robot_count": None if self.robot_count is None
            else _count("robot_count", self.robot_count),
            "max_robots": _count("max_robots", self.max_robots),
            "candidates": _count("candidates", self.candidates),
            "band": check_positive("band", self.band),
            "resolution": check_positive("resolution", self.resolution),
            "certify": flag("certify", self.certify),
            "max_samples": max_samples,
            "max_vertices": _integer("max_vertices", self.max_vertices, 3),
            "max_nonconvex_vertices": _integer("max_nonconvex_vertices",
                                                 self.max_nonconvex_vertices, 3),
            "simplify": flag("simplify", self.simplify),
            "max_input_vertices": _integer("max_input_vertices", self.max_input_vertices, 3),
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)


def _count(name: str, value: Any) -> int:
    return int(check_limit(name, value))


def _integer(name: str, value: Any, lo: int) -> int:
    if isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"{name} must be an integer, got {value!r}")
    try:
        v = int(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"{name} must be an integer, got {value!r}") from None
    if v != value or v < lo:
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    return v


def _fraction(name: str, value: Any) -> float:
    v = check_nonnegative(name, value)
    if v > 1.0:
        raise InvalidParameterError(f"{name} must be in [0, 1], got {v!r}")
    return v

