"""Validation and rigid-motion helpers shared by the shape modules (lengths in metres)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import GEOMETRY_TOL
from ..errors import InvalidParameterError, InvalidShapeError, LimitExceededError
from ..limits import fmt

__all__ = ["Pose", "check_positive", "check_nonnegative", "rotation", "as_pose",
           "transform_points"]

Pose = tuple[float, float, float]

SOLIDS = ("prism", "cylinder", "ball", "mesh")
PLANAR_MODES = ("footprint", "band", "projection")


def finite_float(name: str, value: Any) -> float:
    """``value`` as a finite float, or `InvalidParameterError`."""
    if isinstance(value, (bool, np.bool_, str, bytes)):  # '0.15' is text, not a length
        raise InvalidParameterError(f"{name} must be a number, got {value!r}"[:200])
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}"[:200]) from None
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be finite, got {v!r}")
    return v


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise `InvalidParameterError` unless finite and > 0."""
    v = finite_float(name, value)
    if v <= 0.0:
        raise InvalidParameterError(f"{name} must be > 0, got {v!r}")
    return v


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise `InvalidParameterError` unless finite and >= 0."""
    v = finite_float(name, value)
    if v < 0.0:
        raise InvalidParameterError(f"{name} must be >= 0, got {v!r}")
    return v


def check_size_limit(name: str, value: float) -> float:
    """Raise `LimitExceededError` if ``|value|`` exceeds the coordinate limit."""
    lim = GEOMETRY_TOL.max_coordinate
    if abs(value) > lim:
        raise LimitExceededError(f"{name} {fmt(float(value), 'm')} exceeds the limit of "
                                 f"{fmt(float(lim), 'm')} (1000 km)")
    return value


def shape_size(name: str, value: Any) -> float:
    """A positive, finite size (m) within the coordinate limit, or a typed shape error."""
    try:
        v = check_positive(name, value)
    except InvalidParameterError as exc:
        raise InvalidShapeError(str(exc)) from None
    return check_size_limit(name, v)


def optional_positive(name: str, value: Any) -> float | None:
    """``None`` or a positive finite float within the size limit, else InvalidShapeError."""
    if value is None:
        return None
    return shape_size(name, value)


def rotation(theta: float) -> np.ndarray:
    """Return the 2x2 counter-clockwise rotation matrix of angle ``theta`` (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def as_pose(pose: Any) -> Pose:
    """Validate a pose ``(x, y, theta)`` (m, m, rad) and return it as a tuple of floats."""
    try:
        arr = np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"pose must be (x, y, theta), got {pose!r}"[:200]) from None
    if arr.shape != (3,):
        raise InvalidParameterError(f"pose must have 3 numbers (x, y, theta), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"pose must be finite, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def transform_points(points: np.ndarray, pose: Any) -> np.ndarray:
    """Map object-frame points ``(N, 2)`` (m) to the world for the object at ``pose``."""
    x, y, th = as_pose(pose)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return pts @ rotation(th).T + np.array([x, y])


def as_points(name: str, points: Any) -> np.ndarray:
    """``points`` as a finite ``(N, 2)`` float array within the coordinate limit."""
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidShapeError(f"{name} must be a list of [x, y] pairs") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidShapeError(f"{name} must have shape (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidShapeError(f"{name} contains NaN or infinite coordinates")
    if arr.size:
        check_size_limit(f"{name}: coordinate", float(np.abs(arr).max()))
    return arr


def exterior_of(geom: Any) -> np.ndarray:
    """The exterior ring ``(N, 2)`` of a shapely ``Polygon`` without holes.

    A polygon with holes, a ``MultiPolygon``, a ``GeometryCollection`` or any other geometry
    is an `InvalidShapeError`.
    """
    kind = geom.geom_type
    if kind != "Polygon":
        n = len(getattr(geom, "geoms", ()))
        extra = f" of {n} parts" if n else ""
        raise InvalidShapeError(f"a shape must be one shapely Polygon, got a {kind}{extra}")
    if geom.is_empty:
        raise InvalidShapeError("a shape cannot be an empty shapely Polygon")
    holes = len(geom.interiors)
    if holes:
        raise InvalidShapeError(f"shapely Polygon has {holes} hole(s); robocage shapes are "
                                "simple polygons (pass Polygon(p.exterior))")
    xy = np.asarray(geom.exterior.coords, dtype=float)
    if xy.ndim != 2 or xy.shape[1] < 2:
        raise InvalidShapeError("shapely Polygon has no coordinates")
    return xy[:-1, :2]
