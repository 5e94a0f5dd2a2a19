"""Shape values: `Shape`, `Polygon` and `Disk` (immutable, metres).

A shape lives in the user's **object frame**: pose ``(0, 0, 0)`` is the shape exactly as
given. Point arrays are ``(N, 2)``.

Examples
--------
>>> from robocage.shapes import Polygon
>>> sq = Polygon([[0, 0], [1, 0], [1, 1], [0, 1]], name="square")
>>> sq.centroid.tolist()
[0.5, 0.5]
>>> sq.with_mass(2.0).mass
2.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon as _ShapelyPolygon
from shapely.geometry.base import BaseGeometry

from .._json import SCHEMA_VERSION
from .._result import ResultMixin, as_axes, short_repr
from ..config import GEOMETRY_TOL
from ..errors import InvalidParameterError, InvalidShapeError
from ._common import (
    PLANAR_MODES,
    SOLIDS,
    as_points,
    check_positive,
    exterior_of,
    optional_positive,
    transform_points,
)

__all__ = ["Shape", "Polygon", "Disk", "AnyShape"]


# --------------------------------------------------------------------------- shapes


@dataclass(frozen=True, eq=False)
class Shape(ResultMixin):
    """Common interface of planar shapes (abstract; use `Polygon` or `Disk`).

    Attributes
    ----------
    name : str
        A label used in output (e.g. ``"paper:a"`` or ``"rect:1,0.6"``).
    height : float or None
        Height (m) of the solid for simulation (extrusion height of a prism or cylinder,
        height of a mesh); ``None`` for a ball.
    mass : float or None
        Mass (kg) of the solid for simulation; ``None`` = the simulation's default (5 kg).
    solid : {"prism", "cylinder", "ball", "mesh"}
        What the 3-D object is. Any other value is an `InvalidShapeError`.
    planar_mode : {"footprint", "band", "projection"}
        How the planar caging shape was obtained from the solid: ``"footprint"`` (prisms
        and upright cylinders), ``"band"`` (the part of the solid inside the robots' height
        band, projected) or ``"projection"`` (whole ground projection, as in the paper).
    source : MeshSource or None
        Where a mesh shape came from (`robocage.shapes.from_mesh`); ``None`` otherwise.
    """

    name: str = field(default="", kw_only=True)
    height: float | None = field(default=None, kw_only=True)
    mass: float | None = field(default=None, kw_only=True)
    solid: str = field(default="prism", kw_only=True)
    planar_mode: str = field(default="footprint", kw_only=True)
    source: Any = field(default=None, kw_only=True, repr=False)

    kind: str = field(default="shape", init=False, repr=False)

    def _check_meta(self) -> None:
        if not isinstance(self.name, str):
            object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "height", optional_positive("shape height", self.height))
        object.__setattr__(self, "mass", optional_positive("shape mass", self.mass))
        solid = self.solid
        if not isinstance(solid, str) or solid not in SOLIDS:
            raise InvalidShapeError(f"unknown solid {solid!r} (use {', '.join(SOLIDS)})"[:200])
        src_h = getattr(self.source, "height", None)
        if solid == "mesh" and src_h and self.height is not None \
                and abs(self.height - src_h) > GEOMETRY_TOL.length * max(1.0, src_h):
            raise InvalidShapeError(f"the height of a mesh shape is the mesh's ({src_h:g} m); "
                                    "it cannot be set")
        mode = self.planar_mode
        if not isinstance(mode, str) or mode not in PLANAR_MODES:
            raise InvalidShapeError(f"unknown planar mode {mode!r} "
                                    f"(use {', '.join(PLANAR_MODES)})"[:200])

    def with_height(self, height: float | None) -> Shape:
        """Return the same shape with the solid's height set to ``height`` (m, or None)."""
        return dataclasses.replace(self, height=height)

    def with_mass(self, mass: float | None) -> Shape:
        """Return the same shape with the solid's mass set to ``mass`` (kg, or None = default)."""
        return dataclasses.replace(self, mass=mass)

    # interface ------------------------------------------------------------------
    @property
    def area(self) -> float:  # pragma: no cover - abstract
        """Area (m^2) of the planar shape."""
        raise NotImplementedError

    @property
    def rho(self) -> float:
        """Largest distance (m) from the reference point to any point of the shape."""
        raise NotImplementedError  # pragma: no cover - abstract

    @property
    def is_convex(self) -> bool:
        """Whether the planar shape is convex."""
        raise NotImplementedError  # pragma: no cover - abstract

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` (m) in the object frame."""
        raise NotImplementedError  # pragma: no cover - abstract

    def centred(self) -> Shape:
        """Return the same shape translated so that its centroid is the origin."""
        raise NotImplementedError  # pragma: no cover - abstract

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:
        """Return the shape at ``pose`` as a shapely polygon (world frame, m)."""
        raise NotImplementedError  # pragma: no cover - abstract

    def signed_distance(self, points: Any) -> np.ndarray:
        """Signed distance (m) of object-frame points ``(N, 2)`` to the boundary; < 0 inside."""
        raise NotImplementedError  # pragma: no cover - abstract

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        """Return the nearest boundary point ``(N, 2)`` of each object-frame point ``(N, 2)``."""
        raise NotImplementedError  # pragma: no cover - abstract

    def scaled(self, factor: float) -> Shape:
        """Return the shape scaled by ``factor`` about the object-frame origin (height too)."""
        raise NotImplementedError  # pragma: no cover - abstract

    def to_json(self) -> dict:
        """Return the JSON form (``type``, geometry, ``centroid`` and the solid's keys)."""
        raise NotImplementedError  # pragma: no cover - abstract

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw the shape (object frame, m); see `robocage.viz.shape.plot_shape`.

        Returns the matplotlib ``Axes``.
        """
        from ..viz.shape import plot_shape

        out = plot_shape(self, ax=ax, **kwargs)
        return ax if ax is not None else as_axes(out)

    def _meta_json(self) -> dict:
        out = {
            "name": self.name,
            "height": self.height,
            "mass": self.mass,
            "solid": self.solid,
            "planar_mode": self.planar_mode,
            "centroid": [float(c) for c in self.centroid],
        }
        if self.source is not None:
            out["source"] = self.source.to_json()
        return out

    def _meta(self, **changes: Any) -> dict:
        d = {"name": self.name, "height": self.height, "mass": self.mass, "solid": self.solid,
             "planar_mode": self.planar_mode, "source": self.source}
        d.update(changes)
        return d


@dataclass(frozen=True, eq=False)
class Polygon(Shape):
    """A simple polygon (convex or not), counter-clockwise, in the coordinates it was given in.

    Parameters
    ----------
    vertices : array_like, shape (N, 2), or shapely.Polygon
        Vertices in order (either orientation); repeated consecutive vertices and a closing
        vertex equal to the first are dropped. A shapely ``Polygon`` without holes is taken
        by its exterior ring.

    Raises
    ------
    InvalidShapeError
        Fewer than 3 distinct vertices, NaN/inf, zero area, self-intersection, a shapely
        polygon with holes, a ``MultiPolygon`` or ``GeometryCollection``.
    LimitExceededError
        A coordinate beyond the size limit (1000 km).
    """

    vertices: Any = field(default_factory=lambda: np.zeros((0, 2)))

    kind: str = field(default="polygon", init=False, repr=False)

    def __repr__(self) -> str:
        return short_repr(self, "name", "solid", "planar_mode", "area",
                          head=f"{len(self.vertices)} vertices")

    def __post_init__(self) -> None:
        self._check_meta()
        raw = self.vertices
        if isinstance(raw, BaseGeometry):
            raw = exterior_of(raw)
        v = as_points("polygon vertices", raw)
        # drop consecutive duplicates
        tol = GEOMETRY_TOL.length
        if len(v) > 1:
            step = np.hypot(*(v[1:] - v[:-1]).T)
            v = v[np.concatenate([[True], step > tol])]
        if len(v) > 1 and np.linalg.norm(v[0] - v[-1]) <= tol:
            v = v[:-1]
        if len(v) < 3:
            raise InvalidShapeError(f"a polygon needs at least 3 distinct vertices, got {len(v)}")
        poly = _ShapelyPolygon(v)
        scale = max(1.0, float(np.abs(v).max()))
        flat = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)[-1] <= tol * scale
        if flat or abs(poly.area) <= GEOMETRY_TOL.area * scale**2 and poly.is_valid:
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

    def centred(self) -> Polygon:
        """Return the same polygon translated so that its centroid is the origin.

        The internal reference frame of the certifier: rotations about the centroid keep the
        motion bound ``rho`` small. Map results back with ``+ self.centroid``. A mesh
        shape's ``source`` is not carried over (its 3-D mesh stays in the user's frame).
        """
        c = self.centroid
        if float(np.hypot(c[0], c[1])) <= GEOMETRY_TOL.centre_snap * max(1.0, self.rho):
            return self
        return Polygon(self.vertices - c, **self._meta(source=None))  # the mesh is not moved

    @property
    def edges(self) -> np.ndarray:
        """Edge segments, shape ``(N, 2, 2)``: ``edges[i] = (v_i, v_{i+1})``."""
        v = self.vertices
        return np.stack([v, np.roll(v, -1, axis=0)], axis=1)

    @property
    def area(self) -> float:
        """Area (m^2) of the polygon."""
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

    @property
    def perimeter(self) -> float:
        """Perimeter (m) of the polygon."""
        d = np.diff(np.vstack([self.vertices, self.vertices[:1]]), axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())

    @property
    def rho(self) -> float:
        """Largest distance (m) from the object-frame origin to a point of the polygon."""
        return float(np.hypot(self.vertices[:, 0], self.vertices[:, 1]).max())

    @property
    def is_convex(self) -> bool:
        """Whether the polygon is convex (collinear vertices allowed)."""
        v = self.vertices
        a = np.roll(v, -1, axis=0) - v
        b = np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0)
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        return bool(np.all(cross >= -GEOMETRY_TOL.length * max(1.0, self.rho) ** 2))

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:  # noqa: ARG002
        """Return the polygon at ``pose`` as a shapely polygon (exact; ``quad_segs`` is unused)."""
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
        """Return the nearest boundary point ``(N, 2)`` of each object-frame point ``(N, 2)``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q, d = self._edge_projection(p)
        return q[np.arange(len(p)), d.argmin(axis=1)]

    def scaled(self, factor: float) -> Polygon:
        """Return the polygon scaled by ``factor`` about the object-frame origin (height too)."""
        f = check_positive("scale factor", factor)
        h = None if self.height is None else self.height * f
        return Polygon(self.vertices * f, **self._meta(height=h, source=None))

    def to_json(self) -> dict:
        """Return the JSON form: ``type``, ``vertices`` (N, 2) and the solid's keys."""
        return {"schema_version": SCHEMA_VERSION, "type": "polygon",
                "vertices": self.vertices.tolist(), **self._meta_json()}


@dataclass(frozen=True, eq=False)
class Disk(Shape):
    """A disk of radius ``radius`` (m) centred at ``center`` ``(2,)`` of the object frame."""

    radius: float = 1.0
    center: tuple[float, float] = field(default=(0.0, 0.0), kw_only=True)
    kind: str = field(default="disk", init=False, repr=False)

    def __repr__(self) -> str:
        return short_repr(self, "radius", "name", "solid", "planar_mode")

    def __post_init__(self) -> None:
        if self.solid == "prism":  # a disk's extrusion is an upright cylinder
            object.__setattr__(self, "solid", "cylinder")
        self._check_meta()
        if self.solid not in ("cylinder", "ball"):
            raise InvalidShapeError(f"a circle's solid is cylinder or ball, not {self.solid!r}")
        try:
            r = check_positive("circle radius", self.radius)
        except InvalidParameterError as exc:
            raise InvalidShapeError(str(exc)) from None
        optional_positive("circle radius", r)
        try:
            cx, cy = self.center
        except (TypeError, ValueError):
            raise InvalidShapeError(f"circle center must be [x, y], got {self.center!r}"[:200]) from None
        c = as_points("circle center", [[cx, cy]])[0]
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))

    @property
    def centroid(self) -> np.ndarray:
        """Return the centre ``(2,)`` (m) in the object frame."""
        c = np.array(self.center, dtype=float)
        c.setflags(write=False)
        return c

    def centred(self) -> Disk:
        """Return the same disk moved to the origin (see `Polygon.centred`)."""
        if self.center == (0.0, 0.0):
            return self
        return Disk(self.radius, **self._meta())

    @property
    def area(self) -> float:
        """Area (m^2) of the disk."""
        return math.pi * self.radius**2

    @property
    def perimeter(self) -> float:
        """Perimeter (m) of the disk."""
        return 2.0 * math.pi * self.radius

    @property
    def rho(self) -> float:
        """Largest distance (m) from the object-frame origin to a point of the disk."""
        return self.radius + math.hypot(*self.center)

    @property
    def is_convex(self) -> bool:
        """Always true."""
        return True

    def to_shapely(self, pose: Any = (0.0, 0.0, 0.0), quad_segs: int = 64) -> _ShapelyPolygon:
        """Return an inscribed polygon of the disk at ``pose`` (vertices on the circle)."""
        x, y = transform_points(np.array([self.center]), pose)[0]
        return shapely.Point(x, y).buffer(self.radius, quad_segs=quad_segs)

    def contains(self, points: Any) -> np.ndarray:
        """Whether each point ``(N, 2)`` (object frame) is in the closed disk."""
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        return np.hypot(p[:, 0], p[:, 1]) <= self.radius

    def signed_distance(self, points: Any) -> np.ndarray:
        """Signed distance (m) of object-frame points ``(N, 2)`` to the circle; < 0 inside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        return np.hypot(p[:, 0], p[:, 1]) - self.radius

    def nearest_boundary_point(self, points: Any) -> np.ndarray:
        """Return the nearest circle point ``(N, 2)`` of each object-frame point ``(N, 2)``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.centroid
        n = np.hypot(p[:, 0], p[:, 1])
        safe = np.where(n > 0, n, 1.0)
        u = np.where((n > 0)[:, None], p / safe[:, None], np.array([1.0, 0.0]))
        return u * self.radius + self.centroid

    def scaled(self, factor: float) -> Disk:
        """Return the disk scaled by ``factor`` about the object-frame origin (height too)."""
        f = check_positive("scale factor", factor)
        h = None if self.height is None else self.height * f
        return Disk(self.radius * f, **self._meta(height=h, source=None),
                    center=(self.center[0] * f, self.center[1] * f))

    def to_json(self) -> dict:
        """Return the JSON form: ``type`` ``"circle"``, ``radius``, ``center`` and the solid's keys."""
        d: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "type": "circle",
                             "radius": self.radius, **self._meta_json()}
        if self.center != (0.0, 0.0):
            d["center"] = list(self.center)
        return d



AnyShape = Polygon | Disk  # or a MultiPiece (shapes.multi), see parse_shape
