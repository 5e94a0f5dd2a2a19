"""Planar object shapes: immutable polygon and disk values.

Conventions (DESIGN.md):

* Lengths in metres, angles in radians, point arrays of shape ``(N, 2)``.
* The **object frame** is the frame the user gave the shape in: pose ``(0, 0, 0)`` is the
  shape exactly as given, never re-centred. The area centroid is reported
  (:attr:`Polygon.centroid`) and may serve as an internal reference (:meth:`Shape.centred`),
  but it is never imposed on the user's coordinates. The built-in constructors
  (``rect``, ``triangle``, ``regular``, ``circle``, ``paper``) define their shapes with the
  centroid at the origin.
* A **pose** ``(x, y, theta)`` rotates the shape by ``theta`` counter-clockwise about the
  object-frame origin, then translates it by ``(x, y)``.

Examples
--------
>>> from robocage.shapes import rectangle, parse_shape
>>> box = rectangle(1.0, 0.6)
>>> round(box.area, 6)
0.6
>>> parse_shape("circle:0.5").radius
0.5
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Literal, Union

import numpy as np
import shapely
from shapely.geometry import Polygon as _ShapelyPolygon

from ._io import read_text
from .config import PAPER, TOL
from .errors import InvalidParameterError, InvalidShapeError, ShapeFileError

__all__ = [
    "Pose",
    "Shape",
    "Polygon",
    "Disk",
    "polygon",
    "rectangle",
    "equilateral_triangle",
    "regular_polygon",
    "circle",
    "paper_object",
    "PAPER_OBJECTS",
    "parse_shape",
    "load_shape_file",
    "shape_from_json",
    "rotation",
    "transform_points",
    "as_pose",
    "check_positive",
    "check_nonnegative",
]

Pose = tuple[float, float, float]
PlanarMode = Literal["band", "projection", "footprint"]


# --------------------------------------------------------------------------- helpers


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`InvalidParameterError` unless finite and > 0."""
    v = _finite_float(name, value)
    if v <= 0.0:
        raise InvalidParameterError(f"{name} must be > 0, got {v!r}")
    return v


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`InvalidParameterError` unless finite and >= 0."""
    v = _finite_float(name, value)
    if v < 0.0:
        raise InvalidParameterError(f"{name} must be >= 0, got {v!r}")
    return v


def _finite_float(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be finite, got {v!r}")
    return v


def rotation(theta: float) -> np.ndarray:
    """The 2x2 counter-clockwise rotation matrix of angle ``theta`` (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def as_pose(pose: Any) -> Pose:
    """Validate a pose ``(x, y, theta)`` and return it as a tuple of floats."""
    try:
        arr = np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"pose must be (x, y, theta), got {pose!r}") from None
    if arr.shape != (3,):
        raise InvalidParameterError(f"pose must have 3 numbers (x, y, theta), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"pose must be finite, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def transform_points(points: np.ndarray, pose: Any) -> np.ndarray:
    """Map object-frame points ``(N, 2)`` to the world for the object at ``pose``."""
    x, y, th = as_pose(pose)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return pts @ rotation(th).T + np.array([x, y])


def _as_points(name: str, points: Any) -> np.ndarray:
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InvalidShapeError(f"{name} must be a list of [x, y] pairs") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidShapeError(f"{name} must have shape (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidShapeError(f"{name} contains NaN or infinite coordinates")
    return arr


# --------------------------------------------------------------------------- shapes


@dataclass(frozen=True, eq=False)
class Shape:
    """Common interface of planar shapes (abstract; use :class:`Polygon` or :class:`Disk`).

    Attributes
    ----------
    name : str
        A label used in output (e.g. ``"paper:a"`` or ``"rect:1,0.6"``).
    height : float or None
        Extrusion height (m) for simulation; ``None`` for a ball.
    solid : str
        What the 3-D object is: ``"prism"``, ``"cylinder"``, ``"ball"``.
    planar_mode : str
        How the planar caging shape was obtained from the solid: ``"footprint"`` (prisms
        and upright cylinders), ``"band"`` (widest section inside the robots' height band)
        or ``"projection"`` (ground projection, as in the paper).
    """

    name: str = field(default="", kw_only=True)
    height: float | None = field(default=None, kw_only=True)
    solid: str = field(default="prism", kw_only=True)
    planar_mode: str = field(default="footprint", kw_only=True)

    kind: str = field(default="shape", init=False, repr=False)

    # interface ------------------------------------------------------------------
    @property
    def area(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def rho(self) -> float:
        """Largest distance (m) from the reference point to any point of the shape."""
        raise NotImplementedError  # pragma: no cover - abstract

    @property
    def is_convex(self) -> bool:
        raise NotImplementedError  # pragma: no cover - abstract

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` (m) in the object frame."""
        raise NotImplementedError  # pragma: no cover - abstract

    def centred(self) -> "Shape":
        """The same shape translated so that its centroid is the origin."""
        raise NotImplementedError  # pragma: no cover - abstract

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:
        raise NotImplementedError  # pragma: no cover - abstract

    def signed_distance(self, points: Any) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover - abstract

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover - abstract

    def scaled(self, factor: float) -> "Shape":
        raise NotImplementedError  # pragma: no cover - abstract

    def to_json(self) -> dict:
        raise NotImplementedError  # pragma: no cover - abstract

    def _meta_json(self) -> dict:
        return {
            "name": self.name,
            "height": self.height,
            "solid": self.solid,
            "planar_mode": self.planar_mode,
        }


@dataclass(frozen=True, eq=False)
class Polygon(Shape):
    """A simple polygon (convex or not), counter-clockwise, in the coordinates it was given in.

    Parameters
    ----------
    vertices : array_like, shape (N, 2)
        Vertices in order (either orientation); repeated consecutive vertices and a closing
        vertex equal to the first are dropped.

    Raises
    ------
    InvalidShapeError
        Fewer than 3 distinct vertices, NaN/inf, zero area or self-intersection.
    """

    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    kind: str = field(default="polygon", init=False, repr=False)

    def __post_init__(self) -> None:
        v = _as_points("polygon vertices", self.vertices)
        # drop consecutive duplicates (cyclically)
        keep = np.ones(len(v), dtype=bool)
        for i in range(len(v)):
            if np.linalg.norm(v[i] - v[i - 1]) <= TOL.length and i > 0:
                keep[i] = False
        v = v[keep]
        if len(v) > 1 and np.linalg.norm(v[0] - v[-1]) <= TOL.length:
            v = v[:-1]
        if len(v) < 3:
            raise InvalidShapeError(f"a polygon needs at least 3 distinct vertices, got {len(v)}")
        poly = _ShapelyPolygon(v)
        scale = max(1.0, float(np.abs(v).max()))
        flat = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)[-1] <= TOL.length * scale
        if flat or abs(poly.area) <= TOL.area * scale**2 and poly.is_valid:
            raise InvalidShapeError("polygon has zero area (all vertices collinear?)")
        if not poly.is_valid:
            reason = shapely.is_valid_reason(poly)
            raise InvalidShapeError(f"polygon is not simple ({reason})")
        if not poly.exterior.is_ccw:
            v = v[::-1].copy()
        v = v.copy()
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)

    # geometry ---------------------------------------------------------------------
    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` (m) in the object frame (reported, never imposed)."""
        x, y = self.vertices[:, 0], np.asarray(self.vertices[:, 1])
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cr = x * yn - xn * y
        a = 0.5 * float(cr.sum())
        c = np.array([float(((x + xn) * cr).sum()), float(((y + yn) * cr).sum())]) / (6.0 * a)
        c.setflags(write=False)
        return c

    def centred(self) -> "Polygon":
        """The same polygon translated so that its centroid is the origin.

        The internal reference frame of the certifier: rotations about the centroid keep the
        motion bound ``rho`` small. Map results back with ``+ self.centroid``.
        """
        c = self.centroid
        if float(np.hypot(c[0], c[1])) <= 1e-14 * max(1.0, self.rho):
            return self
        return Polygon(self.vertices - c, name=self.name, height=self.height, solid=self.solid,
                       planar_mode=self.planar_mode)

    @property
    def edges(self) -> np.ndarray:
        """Edge segments, shape ``(N, 2, 2)``: ``edges[i] = (v_i, v_{i+1})``."""
        v = self.vertices
        return np.stack([v, np.roll(v, -1, axis=0)], axis=1)

    @property
    def area(self) -> float:
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

    @property
    def perimeter(self) -> float:
        d = np.diff(np.vstack([self.vertices, self.vertices[:1]]), axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())

    @property
    def rho(self) -> float:
        """Largest distance (m) from the object-frame origin to a point of the polygon."""
        return float(np.hypot(self.vertices[:, 0], self.vertices[:, 1]).max())

    @property
    def is_convex(self) -> bool:
        v = self.vertices
        a = np.roll(v, -1, axis=0) - v
        b = np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0)
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        return bool(np.all(cross >= -TOL.length * max(1.0, self.rho) ** 2))

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:
        """The polygon at ``pose`` as a shapely polygon (exact; ``quad_segs`` is unused)."""
        return _ShapelyPolygon(transform_points(self.vertices, pose))

    def contains(self, points: Any) -> np.ndarray:
        """Whether each point ``(N, 2)`` (object frame) is in the closed polygon."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.asarray(shapely.intersects_xy(self.to_shapely(), p[:, 0], p[:, 1]))

    def _edge_projection(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.vertices[None, :, :]
        b = np.roll(self.vertices, -1, axis=0)[None, :, :]
        ab = b - a
        t = np.einsum("nmk,nmk->nm", p[:, None, :] - a, ab) / np.einsum("nmk,nmk->nm", ab, ab)
        t = np.clip(t, 0.0, 1.0)
        q = a + t[..., None] * ab  # (N, M, 2)
        d = np.hypot(*(p[:, None, :] - q).transpose(2, 0, 1))
        return q, d

    def signed_distance(self, points: Any) -> np.ndarray:
        """Signed distance (m) of object-frame points ``(N, 2)`` to the boundary; < 0 inside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        _, d = self._edge_projection(p)
        dist = d.min(axis=1)
        inside = shapely.contains_xy(self.to_shapely(), p[:, 0], p[:, 1])
        return np.where(inside, -dist, dist)

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        """The nearest boundary point ``(N, 2)`` of each object-frame point ``(N, 2)``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q, d = self._edge_projection(p)
        return q[np.arange(len(p)), d.argmin(axis=1)]

    def scaled(self, factor: float) -> "Polygon":
        f = check_positive("scale factor", factor)
        h = None if self.height is None else self.height * f
        return Polygon(self.vertices * f, name=self.name, height=h, solid=self.solid,
                       planar_mode=self.planar_mode)

    def to_json(self) -> dict:
        return {"type": "polygon", "vertices": self.vertices.tolist(), **self._meta_json()}


@dataclass(frozen=True, eq=False)
class Disk(Shape):
    """A disk of radius ``radius`` (m) centred at ``center`` ``(2,)`` of the object frame."""

    radius: float = 1.0
    center: tuple[float, float] = field(default=(0.0, 0.0), kw_only=True)
    kind: str = field(default="disk", init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            r = check_positive("circle radius", self.radius)
        except InvalidParameterError as exc:
            raise InvalidShapeError(str(exc)) from None
        c = _as_points("circle center", [self.center])[0]
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))

    @property
    def centroid(self) -> np.ndarray:
        """The centre ``(2,)`` (m) in the object frame."""
        c = np.array(self.center, dtype=float)
        c.setflags(write=False)
        return c

    def centred(self) -> "Disk":
        """The same disk moved to the origin (see :meth:`Polygon.centred`)."""
        if self.center == (0.0, 0.0):
            return self
        return Disk(self.radius, name=self.name, height=self.height, solid=self.solid,
                    planar_mode=self.planar_mode)

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    @property
    def perimeter(self) -> float:
        return 2.0 * math.pi * self.radius

    @property
    def rho(self) -> float:
        """Largest distance (m) from the object-frame origin to a point of the disk."""
        return self.radius + math.hypot(*self.center)

    @property
    def is_convex(self) -> bool:
        return True

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:
        """An inscribed polygon of the disk at ``pose`` (vertices on the circle)."""
        x, y = transform_points(np.array([self.center]), pose)[0]
        return shapely.Point(x, y).buffer(self.radius, quad_segs=quad_segs)

    def contains(self, points: Any) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        return np.hypot(p[:, 0], p[:, 1]) <= self.radius

    def signed_distance(self, points: Any) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        return np.hypot(p[:, 0], p[:, 1]) - self.radius

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        n = np.hypot(p[:, 0], p[:, 1])
        safe = np.where(n > 0, n, 1.0)
        u = np.where((n > 0)[:, None], p / safe[:, None], np.array([1.0, 0.0]))
        return u * self.radius + self.centroid

    def scaled(self, factor: float) -> "Disk":
        f = check_positive("scale factor", factor)
        h = None if self.height is None else self.height * f
        return Disk(self.radius * f, name=self.name, height=h, solid=self.solid,
                    planar_mode=self.planar_mode,
                    center=(self.center[0] * f, self.center[1] * f))

    def to_json(self) -> dict:
        d = {"type": "circle", "radius": self.radius, **self._meta_json()}
        if self.center != (0.0, 0.0):
            d["center"] = list(self.center)
        return d


AnyShape = Union[Polygon, Disk]

# --------------------------------------------------------------------------- constructors


def polygon(vertices: Any, name: str = "polygon", height: float | None = 0.4) -> Polygon:
    """A simple polygon from a vertex list ``(N, 2)``; see :class:`Polygon`."""
    return Polygon(vertices, name=name, height=height)


def rectangle(width: float, height_y: float, name: str | None = None,
              height: float | None = 0.4) -> Polygon:
    """Axis-aligned rectangle of ``width`` (x) by ``height_y`` (y) metres."""
    w = _shape_size("rectangle width", width)
    h = _shape_size("rectangle height", height_y)
    v = [[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]]
    return Polygon(v, name=name or f"rect:{w:g},{h:g}", height=height)


def equilateral_triangle(side: float, name: str | None = None,
                         height: float | None = 0.4) -> Polygon:
    """Equilateral triangle of side ``side`` (m), one edge parallel to the x axis."""
    s = _shape_size("triangle side", side)
    h = s * math.sqrt(3) / 2
    v = np.array([[0.0, 0.0], [s, 0.0], [s / 2, h]]) - np.array([s / 2, h / 3])
    return Polygon(v, name=name or f"triangle:{s:g}", height=height)


def regular_polygon(n: int, circumradius: float, name: str | None = None,
                    height: float | None = 0.4) -> Polygon:
    """Regular ``n``-gon with vertices on a circle of radius ``circumradius`` (m)."""
    try:
        n_int = int(n)
    except (TypeError, ValueError):
        raise InvalidShapeError(f"regular polygon needs an integer vertex count, got {n!r}") from None
    if n_int != n or n_int < 3:
        raise InvalidShapeError(f"regular polygon needs an integer n >= 3, got {n!r}")
    r = _shape_size("regular polygon radius", circumradius)
    a = 2 * math.pi * np.arange(n_int) / n_int
    v = np.column_stack([r * np.cos(a), r * np.sin(a)])
    return Polygon(v, name=name or f"regular:{n_int},{r:g}", height=height)


def circle(radius: float, name: str | None = None, height: float | None = 0.4) -> Disk:
    """Disk of ``radius`` (m) (an upright cylinder when simulated)."""
    r = _shape_size("circle radius", radius)
    return Disk(r, name=name or f"circle:{r:g}", height=height, solid="cylinder")


def _shape_size(name: str, value: Any) -> float:
    try:
        return check_positive(name, value)
    except InvalidParameterError as exc:
        raise InvalidShapeError(str(exc)) from None


#: The paper's objects (Section VI) with the sizes fixed in DESIGN.md.
PAPER_OBJECTS = {
    "a": "box, rectangle 1.0 x 0.6 m, height 0.4 m",
    "b": "triangular prism, equilateral side 1.0 m, height 0.4 m",
    "c": "ball, radius 0.5 m",
    "d": "upright cylinder, radius 1.0 m, height 0.4 m",
}


def paper_object(letter: str, mode: str = "band",
                 robot_height: float = PAPER.robot_height) -> AnyShape:
    """One of the paper's four objects as a planar caging shape.

    Parameters
    ----------
    letter : {"a", "b", "c", "d"}
    mode : {"band", "projection"}
        Only matters for the ball: ``"band"`` (default) uses the widest cross-section inside
        the robots' height band ``0 <= z <= robot_height`` (radius
        ``sqrt(0.5^2 - (0.5 - h)^2)`` = 0.449 m for h = 0.28), ``"projection"`` the ground
        projection (radius 0.5 m, what the paper used).
    robot_height : float
        Robot cylinder height (m).
    """
    key = str(letter).strip().lower()
    if key not in PAPER_OBJECTS:
        raise InvalidShapeError(f"unknown paper object {letter!r} (use a, b, c or d)")
    if mode not in ("band", "projection"):
        raise InvalidShapeError(f"unknown planar mode {mode!r} (use band or projection)")
    name = f"paper:{key}"
    if key == "a":
        s = rectangle(1.0, 0.6, name=name, height=0.4)
    elif key == "b":
        s = equilateral_triangle(1.0, name=name, height=0.4)
    elif key == "d":
        s = Disk(1.0, name=name, height=0.4, solid="cylinder")
    else:
        big_r = 0.5
        h = check_positive("robot height", robot_height)
        if mode == "band" and h < big_r:
            r = math.sqrt(big_r**2 - (big_r - h) ** 2)
        else:
            r = big_r
        return Disk(r, name=name, height=None, solid="ball", planar_mode=mode)
    return s


# --------------------------------------------------------------------------- parsing


def _numbers(spec: str, body: str, count: int | None) -> list[float]:
    try:
        vals = [float(t) for t in body.split(",")]
    except ValueError:
        raise InvalidShapeError(f"shape {spec!r}: expected numbers after ':'") from None
    if count is not None and len(vals) != count:
        raise InvalidShapeError(f"shape {spec!r}: expected {count} number(s), got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise InvalidShapeError(f"shape {spec!r}: NaN or infinite size")
    return vals


def parse_shape(spec: Any, mode: str = "band",
                robot_height: float = PAPER.robot_height) -> AnyShape:
    """Parse the CLI shape syntax shared by every command.

    ``rect:W,H`` | ``triangle:S`` | ``regular:N,R`` | ``circle:R`` |
    ``polygon:x1,y1;x2,y2;...`` | ``paper:a`` ... ``paper:d`` | a path to a JSON file
    (``{"type": "polygon", "vertices": [[x, y], ...]}`` or ``{"type": "circle", "radius": R}``).
    A :class:`Shape` is returned unchanged. ``mode`` and ``robot_height`` only affect ``paper:c``.
    """
    if isinstance(spec, Shape):
        return spec  # type: ignore[return-value]
    if not isinstance(spec, (str, os.PathLike)):
        raise InvalidShapeError(f"shape must be a string or a path, got {type(spec).__name__}")
    text = os.fspath(spec).strip()
    if not text:
        raise InvalidShapeError("empty shape specification")
    head, sep, body = text.partition(":")
    head_l = head.strip().lower()
    known = {"rect", "triangle", "regular", "circle", "polygon", "paper"}
    if sep and head_l in known:
        body = body.strip()
        if head_l == "rect":
            w, h = _numbers(text, body, 2)
            return rectangle(w, h, name=text)
        if head_l == "triangle":
            (s,) = _numbers(text, body, 1)
            return equilateral_triangle(s, name=text)
        if head_l == "regular":
            n, r = _numbers(text, body, 2)
            return regular_polygon(n, r, name=text)
        if head_l == "circle":
            (r,) = _numbers(text, body, 1)
            return circle(r, name=text)
        if head_l == "paper":
            return paper_object(body, mode=mode, robot_height=robot_height)
        pts = []
        for chunk in body.split(";"):
            if chunk.strip():
                pts.append(_numbers(text, chunk, 2))
        return polygon(pts, name=text)
    if text.lower().endswith(".json") or os.path.exists(text):
        return load_shape_file(text)
    raise InvalidShapeError(
        f"unknown shape {text!r}: use rect:W,H, triangle:S, regular:N,R, circle:R, "
        "polygon:x1,y1;x2,y2;..., paper:a..d or a JSON file"
    )


def load_shape_file(path: Any) -> AnyShape:
    """Read a shape from a JSON file; raise :class:`ShapeFileError` if unreadable."""
    p = os.fspath(path)
    text = read_text(p, "shape file", ShapeFileError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShapeFileError(f"shape file {p} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
    return shape_from_json(data, default_name=os.path.basename(p))


def shape_from_json(data: Any, default_name: str = "shape") -> AnyShape:
    """Build a shape from its JSON form (see :func:`parse_shape`)."""
    if not isinstance(data, dict) or "type" not in data:
        raise InvalidShapeError('shape JSON must be an object with a "type" field')
    kind = str(data["type"]).lower()
    name = str(data.get("name") or default_name)
    height = data.get("height", 0.4)
    if kind == "polygon":
        if "vertices" not in data:
            raise InvalidShapeError('polygon JSON needs "vertices": [[x, y], ...]')
        return Polygon(data["vertices"], name=name, height=height,
                       solid=str(data.get("solid", "prism")),
                       planar_mode=str(data.get("planar_mode", "footprint")))
    if kind in ("circle", "disk"):
        if "radius" not in data:
            raise InvalidShapeError('circle JSON needs "radius": R')
        r = data["radius"]
        if not isinstance(r, (int, float)) or isinstance(r, bool):
            raise InvalidShapeError(f"circle radius must be a number, got {r!r}")
        return Disk(float(r), name=name, height=height, center=tuple(data.get("center", (0.0, 0.0))),
                    solid=str(data.get("solid", "cylinder")),
                    planar_mode=str(data.get("planar_mode", "footprint")))
    raise InvalidShapeError(f'unknown shape type {data["type"]!r} (use "polygon" or "circle")')
