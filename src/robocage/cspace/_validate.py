"""Input validation, size limits and the internal (centroid) frame of the certifier.

Every public function of `robocage.cspace` takes positions in the user's object frame
(pose ``(0, 0, 0)`` is the shape exactly as given). Internally the certifier works in a
frame whose object origin is the area centroid ``c`` of the shape and whose world origin
is the mean robot position ``m``. With the centred shape ``O_c = O - c``, the object at user
pose ``(X, Y, theta)`` occupies ``(X, Y) + Rot(theta) O = (X, Y) + Rot(theta) c +
Rot(theta) O_c``, so the same placement in the internal frame is

    ``p = (X, Y) + Rot(theta) c - m``   and back   ``(X, Y) = p - Rot(theta) c + m``,

with robots at ``c_i - m``. Both frames describe the same sets exactly (a rigid change of
coordinates), so every verdict carries over; rounding in GEOS then scales with the size of
the scene rather than its offset, and the rotation bound ``rho`` is the smallest one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import CERTIFIER_TOL
from ..errors import (
    CollisionError,
    InvalidInputError,
    InvalidParameterError,
    InvalidShapeError,
    LimitExceededError,
)
from ..shapes import (
    Disk,
    MultiPiece,
    Polygon,
    Shape,
    as_pose,
    check_nonnegative,
    check_positive,
    parse_shape,
)

__all__: list[str] = []


def as_shape(shape: Any) -> Shape:
    """A `Polygon`, `Disk` or `MultiPiece` from a shape or a spec; checks the limits."""
    if isinstance(shape, (Polygon, Disk, MultiPiece)):
        shp: Shape = shape
    elif isinstance(shape, Shape):  # pragma: no cover - only the two concrete shapes exist
        raise InvalidShapeError(f"unsupported shape type {type(shape).__name__}")
    else:
        shp = parse_shape(shape)
    lim = CERTIFIER_TOL
    if isinstance(shp, Polygon) and len(shp.vertices) > lim.max_vertices:
        raise LimitExceededError(f"polygon has {len(shp.vertices)} vertices, above the limit "
                                 f"max_vertices={lim.max_vertices} of the caging test")
    if isinstance(shp, MultiPiece) and shp.vertex_count > lim.max_vertices:
        raise LimitExceededError(f"the pieces have {shp.vertex_count} vertices, above the limit "
                                 f"max_vertices={lim.max_vertices} of the caging test")
    return shp


def as_robots(robots: Any) -> np.ndarray:
    """Robot centres as a read-only float array of shape (k, 2); typed errors otherwise."""
    try:
        arr = np.array(robots, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError("robots must be a list of [x, y] pairs, shape (N, 2)") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise InvalidInputError(f"robots must have shape (N, 2) with N >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError("robots contain NaN or infinite coordinates")
    if len(arr) > CERTIFIER_TOL.max_robots:
        raise LimitExceededError(f"{len(arr)} robots, above the limit "
                                 f"max_robots={CERTIFIER_TOL.max_robots} of the caging test")
    arr.setflags(write=False)
    return arr


def check_feasible(robots: np.ndarray, r: float) -> None:
    """Robots are solid: centres pairwise >= 2r apart (identical centres always fail).

    Raises
    ------
    CollisionError
        Naming the first overlapping pair, its distance and ``2r``.
    """
    k = len(robots)
    if k < 2:
        return
    d = np.hypot(*(robots[:, None, :] - robots[None, :, :]).transpose(2, 0, 1))
    d[np.arange(k), np.arange(k)] = np.inf
    scale = max(1.0, float(np.abs(robots).max()))
    slack = CERTIFIER_TOL.numeric_margin * scale
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if d[i, j] <= slack or d[i, j] < 2.0 * r - slack:
        raise CollisionError(f"robots {min(i, j)} and {max(i, j)} overlap each other: centres "
                             f"{d[i, j]:.4g} m apart, below 2r = {2 * r:.4g} m")


def check_scene_size(shape: Shape, robots: np.ndarray, r: float, band: float) -> None:
    """Refuse scenes whose size is out of the certifier's range, before any allocation.

    The proof's rounding margin is ``numeric_margin`` times the scene size, and it must stay
    far below the requested ``band``; a scene that large could only end ``uncertain`` after
    spending the whole slab budget.
    """
    lim = CERTIFIER_TOL
    cbar = robots.mean(axis=0)
    if isinstance(shape, Polygon):  # radius about the centroid, without building a copy
        half = float(np.hypot(*(shape.vertices - shape.centroid).T).max())
    elif isinstance(shape, MultiPiece):
        c = shape.centroid
        half = max(float(np.hypot(*(p.vertices - c).T).max()) for p in shape.pieces)
    else:
        half = float(shape.radius)  # type: ignore[attr-defined]
    size = float(np.hypot(*(robots - cbar).T).max()) + 2.0 * half + r
    offset = max(float(np.abs(cbar).max()), float(np.abs(shape.centroid).max()))
    if not math.isfinite(size) or size > lim.max_scene_size:
        raise LimitExceededError(f"scene extends {size:.3g} m, above the limit "
                                 f"max_scene_size={lim.max_scene_size:g} m of the caging test")
    if not math.isfinite(offset) or offset > lim.max_coordinate:
        raise LimitExceededError(f"coordinates reach {offset:.3g} m, above the limit "
                                 f"max_coordinate={lim.max_coordinate:g} m of the caging test")
    if band < lim.min_band_fraction * max(1.0, size):
        raise LimitExceededError(f"band {band:.3g} m is below min_band_fraction="
                                 f"{lim.min_band_fraction:g} of the scene size {size:.3g} m")


@dataclass(frozen=True)
class Frame:
    """The internal frame (module docstring): centroid ``c`` (object) and offset ``m`` (world)."""

    c: np.ndarray  # (2,) centroid of the user's shape, object frame (m)
    m: np.ndarray  # (2,) mean robot position, user world frame (m)

    def pose_in(self, pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """User pose ``(X, Y, theta)`` -> internal pose."""
        x, y, th = pose
        cs, sn = math.cos(th), math.sin(th)
        cx, cy = float(self.c[0]), float(self.c[1])
        return (x + cs * cx - sn * cy - float(self.m[0]),
                y + sn * cx + cs * cy - float(self.m[1]), th)

    def poses_out(self, poses: np.ndarray) -> np.ndarray:
        """Internal poses (M, 3) -> user poses (M, 3)."""
        q = np.array(poses, dtype=float).reshape(-1, 3)
        cs, sn = np.cos(q[:, 2]), np.sin(q[:, 2])
        out = q.copy()
        out[:, 0] = q[:, 0] - (cs * self.c[0] - sn * self.c[1]) + self.m[0]
        out[:, 1] = q[:, 1] - (sn * self.c[0] + cs * self.c[1]) + self.m[1]
        return out

    def robots_in(self, robots: np.ndarray) -> np.ndarray:
        """User robot centres -> internal ones (k, 2)."""
        return np.asarray(robots, dtype=float) - self.m


def internal_frame(shape: Shape, robots: np.ndarray) -> tuple[Shape, Frame]:
    """The centred shape and the `Frame` mapping user coordinates to internal ones."""
    centred = shape.centred()
    # centred() keeps the shape itself when its centroid is already at the origin
    c = np.zeros(2) if centred is shape else np.array(shape.centroid, dtype=float)
    return centred, Frame(c=c, m=robots.mean(axis=0))


def check_start(g_user: float, margin: float) -> None:
    """The start pose may touch a robot but not overlap it (clearance >= -margin/2)."""
    if g_user < -0.5 * margin:
        raise CollisionError(f"the start pose overlaps a robot (clearance {g_user:.3g} m)")


def validated(shape: Any, robots: Any, robot_radius: float, pose: Any, band: float,
              max_slabs: int, n_slabs0: int) -> tuple[Shape, np.ndarray, float, tuple, float, int]:
    """Validate a scene: ``(shape, robots (k, 2), r, pose, band, max_slabs)``; typed errors."""
    shp = as_shape(shape)
    c = as_robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    p = as_pose(pose)
    b = check_positive("band", band)
    try:
        ms = int(max_slabs)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"max_slabs must be an integer, got {max_slabs!r}") from None
    if ms < n_slabs0:
        raise InvalidParameterError(f"max_slabs must be >= {n_slabs0}, got {max_slabs!r}")
    if ms > CERTIFIER_TOL.max_slabs:
        raise InvalidParameterError(f"max_slabs must be <= {CERTIFIER_TOL.max_slabs} "
                                    f"(limit max_slabs), got {max_slabs!r}")
    check_scene_size(shp, c, r, b)
    check_feasible(c, r)
    return shp, c, r, p, b, ms
