"""Exact clearance of object poses and the dense re-check of escape paths.

Positions are in whatever frame the caller uses consistently (shape, robots and poses in
the same frame); the public functions take the user's object frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import CERTIFIER_TOL
from ..errors import InvalidInputError
from ..shapes import Disk, Shape, check_nonnegative
from ._validate import as_robots, as_shape

__all__ = ["PathCheck", "pose_clearance", "verify_path"]


def pose_clearance(shape: Shape, robots: Any, robot_radius: float, poses: Any) -> np.ndarray:
    """Exact clearance of the object at each pose: ``min_i dist(c_i, object) - r``.

    Parameters
    ----------
    shape : Polygon or Disk
        The object in its object frame.
    robots : array_like, shape (k, 2)
        Robot centres (m, world frame).
    robot_radius : float
        Robot radius r >= 0 (m).
    poses : array_like, shape (M, 3) or (3,)
        Object poses ``(x, y, theta)`` (m, m, rad).

    Returns
    -------
    ndarray, shape (M,)
        Signed clearance (m): the distance from the nearest robot disk to the object,
        negative when they overlap (minus the penetration of the robot centre into the
        shape when the centre is inside). The pose is free iff the value is >= 0.
    """
    shape = as_shape(shape)
    c = as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("poses contain NaN or infinite values")
    return clearance_of(shape, c, r, q)


def clearance_of(shape: Shape, c: np.ndarray, r: float, q: np.ndarray) -> np.ndarray:
    d = c[None, :, :] - q[:, None, :2]  # (M, k, 2) robot centre relative to object origin
    if isinstance(shape, Disk):
        cx, cy = shape.center
        if cx or cy:  # the disk centre at the pose: Rot(theta) center
            cs, sn = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
            d = d - np.stack([cs * cx - sn * cy, sn * cx + cs * cy], axis=-1)
        return np.hypot(d[..., 0], d[..., 1]).min(axis=1) - shape.radius - r
    cs, sn = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
    # object frame: Rot(-theta) d
    loc = np.stack([cs * d[..., 0] + sn * d[..., 1], -sn * d[..., 0] + cs * d[..., 1]], axis=-1)
    sd = shape.signed_distance(loc.reshape(-1, 2)).reshape(len(q), len(c))
    return sd.min(axis=1) - r


def _motion_rho(shape: Shape) -> float:
    """Largest speed of an object point per radian of rotation (0 for a disk)."""
    if isinstance(shape, Disk):  # a disk moves only with its centre
        return float(np.hypot(*shape.center))
    return float(shape.rho)


# --------------------------------------------------------------------------- path check


@dataclass(frozen=True)
class PathCheck:
    """Outcome of the dense collision re-check of a piecewise-linear pose path.

    Attributes
    ----------
    ok : bool
        True iff every pose of the path (not only the samples) was proven free and the end
        pose lies outside ``far_radius`` (so the object can translate to infinity).
    min_clearance : float
        Smallest exact clearance (m) over all samples.
    samples : int
        Number of poses at which the exact clearance was evaluated.
    far_radius : float
        ``R_c + rho + r`` (m): beyond this distance from ``far_centre`` every pose is free and
        moving radially outward stays free.
    end_distance : float
        Distance (m) of the last pose's position from ``far_centre``.
    reason : str
        Empty if ``ok``, else why the check failed.
    """

    ok: bool
    min_clearance: float
    samples: int
    far_radius: float
    end_distance: float
    reason: str = ""

    def to_json(self) -> dict:
        """Plain-JSON form of the re-check."""
        return {
            "ok": bool(self.ok),
            "min_clearance": float(self.min_clearance),
            "samples": int(self.samples),
            "far_radius": float(self.far_radius),
            "end_distance": float(self.end_distance),
            "reason": self.reason,
        }


def verify_path(shape: Shape, robots: Any, robot_radius: float, path: Any, *,
                max_samples: int = 200_000) -> PathCheck:
    """Re-check an escape path with the exact clearance on Lipschitz-dense samples.

    The path is the piecewise-linear interpolation (in ``x, y`` and unwrapped ``theta``) of
    the poses ``path``, shape (M, 3). Between two samples ``a`` and ``b`` no point of the
    object moves more than ``M_ab = |p_b - p_a| + rho |theta_b - theta_a|`` (arc-length
    bound), and a pose at fraction ``t`` has moved at most ``t M_ab`` from ``a`` and
    ``(1 - t) M_ab`` from ``b``. The clearance is 1-Lipschitz in that motion, so the whole
    piece is free if ``g(a) + g(b) > M_ab``. Pieces failing that test are bisected (only
    those) until every piece passes, a sample collides, or ``max_samples`` is reached.

    The end pose must satisfy ``|p - c_bar| > R_c + rho + r`` with ``c_bar`` the mean robot
    position and ``R_c`` the largest robot distance from it: then every object point is
    farther than ``r`` from every robot, and translating radially outward only increases
    ``|p - c_bar|``, so the object leaves to infinity.

    Returns
    -------
    PathCheck
    """
    shape = as_shape(shape)
    c = as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    q = np.array(path, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3 or len(q) == 0:
        raise InvalidInputError(f"path must have shape (M, 3), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("path contains NaN or infinite values")
    rho = _motion_rho(shape)
    cbar = c.mean(axis=0)
    far = float(np.hypot(*(c - cbar).T).max()) + float(shape.rho) + r
    end = float(np.hypot(*(q[-1, :2] - cbar)))
    scale = max(1.0, far)
    # rounding of the clearance grows with the magnitude of the coordinates
    tiny = CERTIFIER_TOL.path_rounding * max(scale, float(np.abs(c).max()), float(np.abs(q[:, :2]).max()))
    g = clearance_of(shape, c, r, q)
    samples = len(q)
    gmin = float(g.min())
    if gmin <= tiny:
        return PathCheck(False, gmin, samples, far, end, "a path vertex is not strictly free")
    pa, pb = q[:-1].copy(), q[1:].copy()
    ga, gb = g[:-1].copy(), g[1:].copy()
    while len(pa):
        mot = np.hypot(pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1]) + rho * np.abs(pb[:, 2] - pa[:, 2])
        bad = ga + gb <= mot + tiny
        if not bad.any():
            break
        pa, pb, ga, gb = pa[bad], pb[bad], ga[bad], gb[bad]
        if samples + len(pa) > max_samples:
            return PathCheck(False, gmin, samples, far, end,
                             f"not resolved within {max_samples} samples")
        pm = 0.5 * (pa + pb)
        gm = clearance_of(shape, c, r, pm)
        samples += len(pm)
        gmin = min(gmin, float(gm.min()))
        if gm.min() <= tiny:
            return PathCheck(False, gmin, samples, far, end, "a sample of the path collides")
        pa, pb = np.concatenate([pa, pm]), np.concatenate([pm, pb])
        ga, gb = np.concatenate([ga, gm]), np.concatenate([gm, gb])
    if not end > far + tiny:
        return PathCheck(False, gmin, samples, far, end,
                         "the path does not end outside the robots' reach")
    return PathCheck(True, gmin, samples, far, end, "")
