"""Re-certify a stored plan before it is used: nothing read from a file is trusted.

A plan read back from a file (``simulate --plan``, the plan rows of a results file on
resume, a replay of a results file's episode) is checked before any episode uses it:

1. **its shape**: the SHA-256 of the stored shape's planar geometry equals that of the
   shape the episode asks for (when one is given; name, mass and height aside);
2. **its robots**: ``robot_count`` finite ``(k, 2)`` robot centres, k within the robot-count
   limit (3..64), the robot radius of the episode, robots pairwise at least ``2 r`` apart
   and clear of the object;
3. **its verdict**: the certified caging test (`robocage.cspace.check_cage`, a few
   ms) is run again on the stored robots, and must give the stored verdict.

A mismatch is a `StoredPlanError` naming the file (and row) and
what differs; it is never an episode.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from .._json import dumps
from ..errors import CollisionError, InvalidInputError, RobocageError, StoredPlanError
from ..limits import LIMITS
from .options import PlanOptions

__all__ = ["shape_digest", "verify_plan"]

#: relative slack of the pairwise-distance test (rounding of stored decimals)
_SPACING_SLACK = 1e-9


#: shape JSON fields that do not change the planar caging shape (left out of the digest)
_NOT_GEOMETRY = ("name", "mass", "height", "schema_version", "centroid")


def shape_digest(shape: Any) -> str:
    """Return the SHA-256 (hex) of a shape's planar geometry.

    That is its canonical JSON (``shape.to_json()``, keys sorted) without its name, mass,
    height and reported centroid.
    """
    doc = {k: v for k, v in shape.to_json().items() if k not in _NOT_GEOMETRY}
    return hashlib.sha256(dumps(doc, sort_keys=True).encode()).hexdigest()


def verify_plan(plan: Any, source: str, *, shape: Any = None,  # noqa: PLR0913
                robot_radius: float | None = None, robot_count: int | None = None,
                hint: str = "plan it again") -> None:
    """Raise `StoredPlanError` unless the stored ``plan`` re-certifies.

    Parameters
    ----------
    plan : robocage.planner.Plan
        The plan as read back (`Plan.from_json`).
    source : str
        Where it was read, for the message (``"plan file p.json"``, ``"results file r.jsonl
        line 3 (plan row 'plan|paper:b|3|...')"``).
    shape : Shape, optional
        The shape the plan is used for; its digest must equal the stored shape's.
    robot_radius : float, optional
        The robot radius (m) the plan is used with.
    robot_count : int, optional
        The robot count the plan is used with.
    hint : str
        What the user can do, ending the message.
    """
    def fail(what: str) -> StoredPlanError:
        return StoredPlanError(f"{source}: stored plan does not re-certify: {what}"
                               + (f"; {hint}" if hint else ""))

    if shape is not None and shape_digest(shape) != shape_digest(plan.shape):
        raise fail(f"it is for shape {getattr(plan.shape, 'name', '?')!r} (sha256 "
                   f"{shape_digest(plan.shape)[:12]}), not {getattr(shape, 'name', '?')!r} "
                   f"(sha256 {shape_digest(shape)[:12]})")
    pos = np.asarray(plan.robot_positions, dtype=float)
    k = int(plan.robot_count)
    lim = LIMITS["robot_count"]
    if lim.problem(k) is not None:
        raise fail(f"robot_count {k} is outside {lim.range_text}")
    if pos.shape != (k, 2) or not np.all(np.isfinite(pos)):
        raise fail(f"robot_positions must be {k} finite [x, y] pairs, got shape {pos.shape}")
    if robot_count is not None and k != int(robot_count):
        raise fail(f"it has {k} robots, the episode asks for {robot_count}")
    r = float(plan.robot_radius)
    if robot_radius is not None and abs(r - float(robot_radius)) > 1e-9 * max(1.0, r):
        raise fail(f"its robot radius is {r:g} m, the episode's is {float(robot_radius):g} m")
    gaps = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    gaps[np.diag_indices(k)] = np.inf
    if gaps.min() < 2.0 * r * (1.0 - _SPACING_SLACK):
        i, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
        raise fail(f"robots {i} and {j} are {gaps[i, j]:.4g} m apart, less than two robot "
                   f"radii ({2 * r:g} m)")
    from ..cspace import check_cage

    band = PlanOptions().band  # the plan's own band, else the planner's default
    if hasattr(plan.params, "get"):
        band = plan.params.get("band", band)
    try:
        got = check_cage(plan.shape, pos, r, band=float(band)).verdict
    except CollisionError as exc:
        raise fail(f"the robots overlap the object ({exc})") from None
    except (InvalidInputError, RobocageError) as exc:
        raise fail(f"the caging test refuses it ({exc})") from None
    if str(got) != str(plan.verdict):
        raise fail(f"the stored verdict is {plan.verdict}, the certified test now gives {got}")
