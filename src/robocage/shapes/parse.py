"""The shape syntax shared by every command and the JSON form of shapes.

Shape JSON keys (lengths in metres, mass in kg):

``type``
    ``"polygon"`` (with ``vertices``: ``[[x, y], ...]``), ``"circle"`` (with ``radius`` and
    optional ``center``: ``[x, y]``) or ``"mesh"`` (with ``file``, relative to the JSON
    file, and optional ``units``, ``up``, ``planar_mode``, ``robot_height``,
    ``robot_radius``, ``mass``: read by `from_mesh`).
``name``
    A label for output.
``height``
    Height of the solid (m); default 0.4 for prisms and cylinders, ``null`` for a ball.
``mass``
    Mass of the solid (kg); ``null`` or absent = the simulation's default (5 kg).
``solid``
    ``"prism"`` (polygons), ``"cylinder"`` or ``"ball"`` (circles), ``"mesh"`` (a section of
    a mesh, with ``source``). Anything else is an error.
``planar_mode``
    ``"footprint"``, ``"band"`` or ``"projection"``.
``centroid``, ``schema_version``
    Written on output (the area centroid in the object frame; the JSON layout version);
    ignored on input.
``source``
    Where a mesh section came from (see `MeshSource`).

Vertices keep the coordinates they are given in (the object frame).

Examples
--------
>>> from robocage.shapes import parse_shape, shape_from_json
>>> parse_shape("polygon:0,0;1,0;1,1;0,1").centroid.tolist()
[0.5, 0.5]
>>> shape_from_json({"type": "circle", "radius": 0.3, "mass": 2.0}).mass
2.0
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from shapely.geometry.base import BaseGeometry

from .._io import read_text
from ..config import GEOMETRY_TOL, PAPER
from ..errors import InvalidParameterError, InvalidShapeError, ShapeFileError
from .constructors import circle, equilateral_triangle, paper_object, polygon, rectangle, regular_polygon
from .core import AnyShape, Disk, Polygon, Shape
from .multi import MultiPiece

__all__ = ["parse_shape", "load_shape_file", "shape_from_json", "MESH_SUFFIXES", "is_mesh_path"]

#: File name endings read as meshes (with trimesh).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")

_JSON_KEYS = {"type", "vertices", "pieces", "radius", "center", "name", "height", "mass", "solid",
              "planar_mode", "centroid", "source", "schema_version"}


def is_mesh_path(spec: Any) -> bool:
    """Whether ``spec`` is a path (string or PathLike) with a mesh file ending."""
    if not isinstance(spec, (str, os.PathLike)):
        return False
    return os.fspath(spec).strip().lower().endswith(MESH_SUFFIXES)


def _numbers(spec: str, body: str, count: int | None) -> list[float]:
    try:
        vals = [float(t) for t in body.split(",")]
    except ValueError:
        raise InvalidShapeError(f"shape {spec[:80]!r}: expected numbers after ':'") from None
    if count is not None and len(vals) != count:
        raise InvalidShapeError(f"shape {spec[:80]!r}: expected {count} number(s), got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise InvalidShapeError(f"shape {spec[:80]!r}: NaN or infinite size")
    return vals


def parse_shape(spec: Any, mode: str = "band", robot_height: float = PAPER.robot_height, *,
                units: str | None = None, up: str | None = None,
                robot_radius: float = PAPER.robot_radius) -> AnyShape:
    """Parse the shape syntax shared by every command.

    Parameters
    ----------
    spec : str, PathLike, Shape, shapely.Polygon, dict or trimesh.Trimesh
        ``rect:W,H`` | ``triangle:S`` | ``regular:N,R`` | ``circle:R`` |
        ``polygon:x1,y1;x2,y2;...`` | ``pieces:x1,y1;...|x1,y1;...`` (a multi-piece object:
        the polygons separated by ``|``) | ``paper:a`` ... ``paper:d`` | ``sample:bracket`` (a
        sample mesh shipped with robocage, see `robocage.data`) | a JSON shape file (see the
        module docstring) | a mesh file (``.stl .obj .ply .glb .gltf .off``, read by
        `from_mesh`). A `Shape` is returned unchanged; a
        shapely ``Polygon`` (without holes) becomes a `Polygon` in its coordinates; a
        dict is read as shape JSON.
    mode : {"band", "projection"}
        Planar mode of 3-D solids: ``paper:c`` and meshes.
    robot_height, robot_radius : float
        Robot cylinder size (m): the height band of ``band`` sections, and which holes of a
        mesh section a robot fits into.
    units : {"m", "cm", "mm"}, optional
        Length unit of a mesh file (default m; a sample mesh: its own unit). Only for meshes.
    up : {"z", "y"}, optional
        Up axis of a mesh file (default z). Only for meshes.

    Returns
    -------
    Polygon or Disk

    Raises
    ------
    InvalidShapeError, ShapeFileError, MeshError, LimitExceededError
        With a one-line message.
    """
    mesh_opts = {"units": units, "up": up}
    if isinstance(spec, Shape):
        return spec  # type: ignore[return-value]
    if type(spec).__module__.split(".")[0] == "trimesh":
        return _mesh(spec, mode, robot_height, robot_radius, mesh_opts)
    if isinstance(spec, BaseGeometry):
        return Polygon(spec, name="polygon", height=0.4)
    if isinstance(spec, dict):
        return shape_from_json(spec)
    if not isinstance(spec, (str, os.PathLike)):
        raise InvalidShapeError(f"shape must be a string, a path or a shapely Polygon, got "
                                f"{type(spec).__name__}")
    text = os.fspath(spec).strip()
    if not text:
        raise InvalidShapeError("empty shape specification")
    if is_mesh_path(text):
        return _mesh(text, mode, robot_height, robot_radius, mesh_opts)
    head, sep, body = text.partition(":")
    head_l = head.strip().lower()
    if sep and head_l == "sample":
        from ..data import SAMPLES, sample_mesh

        path = sample_mesh(body.strip())
        opts = {"units": units or SAMPLES[body.strip()][1], "up": up}
        return _mesh(str(path), mode, robot_height, robot_radius, opts)
    for key, val in mesh_opts.items():
        if val is not None:
            raise InvalidParameterError(f"{key} applies to mesh files only, not to {text[:60]!r}")
    known = {"rect", "triangle", "regular", "circle", "polygon", "paper", "pieces"}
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
        if head_l == "pieces":
            rings = [[_numbers(text, chunk, 2) for chunk in part.split(";") if chunk.strip()]
                     for part in body.split("|") if part.strip()]
            return MultiPiece(rings, name=text, height=0.4)  # type: ignore[return-value]
        pts = [_numbers(text, chunk, 2) for chunk in body.split(";") if chunk.strip()]
        return polygon(pts, name=text)
    if text.lower().endswith(".json") or os.path.exists(text):
        return load_shape_file(text)
    raise InvalidShapeError(
        f"unknown shape {text[:80]!r}: use rect:W,H, triangle:S, regular:N,R, circle:R, "
        "polygon:x1,y1;x2,y2;..., pieces:...|..., paper:a..d, sample:bracket, a JSON file or "
        "a mesh file "
        f"({' '.join(MESH_SUFFIXES)})"
    )


def _mesh(spec: Any, mode: str, robot_height: float, robot_radius: float,
          opts: dict) -> Polygon:
    from .._optional import require
    from .mesh import from_mesh

    require("trimesh", "reading a mesh")

    return from_mesh(spec, units=opts["units"] or "m", up=opts["up"] or "z", planar_mode=mode,
                     robot_height=robot_height, robot_radius=robot_radius)


def load_shape_file(path: Any) -> AnyShape:
    """Read a shape from a JSON file; raise `ShapeFileError` if unreadable."""
    p = os.fspath(path)
    text = read_text(p, "shape file", ShapeFileError, max_bytes=GEOMETRY_TOL.max_shape_file_bytes)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShapeFileError(f"shape file {p} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except RecursionError:
        raise ShapeFileError(f"shape file {p} is nested too deeply to be a shape") from None
    return shape_from_json(data, default_name=os.path.basename(p),
                           base_dir=os.path.dirname(os.path.abspath(p)))


_MESH_KEYS = {"type", "file", "units", "up", "planar_mode", "robot_height", "robot_radius",
              "name", "mass", "schema_version"}


def _mesh_from_json(data: dict, base_dir: str | None) -> Polygon:
    extra = sorted(str(k) for k in data if k not in _MESH_KEYS)
    if extra:
        raise InvalidShapeError(f"mesh shape JSON has unknown key(s) {', '.join(extra)[:80]} "
                                f"(known: {', '.join(sorted(_MESH_KEYS))})")
    f = data.get("file")
    if not isinstance(f, str) or not f.strip():
        raise InvalidShapeError('mesh shape JSON needs "file": "part.stl"')
    path = f if os.path.isabs(f) or base_dir is None else os.path.join(base_dir, f)
    from .mesh import from_mesh

    return from_mesh(path, units=data.get("units", "m"), up=data.get("up", "z"),
                     planar_mode=data.get("planar_mode", "band"),
                     robot_height=data.get("robot_height", PAPER.robot_height),
                     robot_radius=data.get("robot_radius", PAPER.robot_radius),
                     name=data.get("name"), mass=data.get("mass"))


def shape_from_json(data: Any, default_name: str = "shape", base_dir: str | None = None) -> AnyShape:
    """Build a shape from its JSON form (keys: see the module docstring).

    ``{"type": "mesh", "file": ..., "units": ..., "up": ..., "planar_mode": ...}`` reads a
    mesh file (relative to ``base_dir``, the JSON file's directory, when given).
    """
    if not isinstance(data, dict) or "type" not in data:
        raise InvalidShapeError('shape JSON must be an object with a "type" field')
    if str(data["type"]).lower() == "mesh":
        return _mesh_from_json(data, base_dir)
    extra = sorted(str(k) for k in data if k not in _JSON_KEYS)
    if extra:
        raise InvalidShapeError(f"shape JSON has unknown key(s) {', '.join(extra)[:80]} "
                                f"(known: {', '.join(sorted(_JSON_KEYS))})")
    kind = str(data["type"]).lower()
    name = data.get("name") or default_name
    if not isinstance(name, str):
        raise InvalidShapeError(f"shape name must be a string, got {type(name).__name__}")
    meta: dict[str, Any] = {"name": name, "mass": data.get("mass"),
                            "planar_mode": data.get("planar_mode", "footprint")}
    src = data.get("source")
    if src is not None:
        from .mesh import MeshSource

        meta["source"] = MeshSource.from_json(src)
    if kind == "polygon":
        if "vertices" not in data:
            raise InvalidShapeError('polygon JSON needs "vertices": [[x, y], ...]')
        return Polygon(data["vertices"], height=data.get("height", 0.4),
                       solid=data.get("solid", "prism"), **meta)
    if kind == "pieces":
        pieces = data.get("pieces")
        if not isinstance(pieces, list):
            raise InvalidShapeError('pieces JSON needs "pieces": [[[x, y], ...], ...]')
        return MultiPiece(pieces, height=data.get("height", 0.4),  # type: ignore[return-value]
                          solid=data.get("solid", "prism"), **meta)
    if kind in ("circle", "disk"):
        if "radius" not in data:
            raise InvalidShapeError('circle JSON needs "radius": R')
        r = data["radius"]
        if not isinstance(r, (int, float)) or isinstance(r, bool):
            raise InvalidShapeError(f"circle radius must be a number, got {r!r}"[:200])
        solid = data.get("solid", "cylinder")
        height = data.get("height", None if solid == "ball" else 0.4)
        center = data.get("center", (0.0, 0.0))
        if not isinstance(center, (list, tuple)):
            raise InvalidShapeError(f"circle center must be [x, y], got {center!r}"[:200])
        return Disk(r, center=tuple(center), height=height, solid=solid, **meta)
    raise InvalidShapeError(f'unknown shape type {str(data["type"])[:40]!r} '
                            '(use "polygon", "pieces", "circle" or "mesh")')
