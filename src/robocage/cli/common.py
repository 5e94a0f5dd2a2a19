"""Argument helpers shared by the subcommands: shapes, points, options, outputs.

Every subcommand takes its object with ``--shape`` (built-in syntax, a JSON shape file or
a mesh file) and validates every output path *before* it starts work, under one policy
(`robocage._result.check_output_place`): missing folders are created when writing;
special file systems (``/proc``, ``/sys``, ``/dev``), devices and read-only places are
refused. A result that was computed is never lost
because writing it failed: `write_or_fallback` writes it to a temporary path instead
and says where.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import _json
from .._result import (
    FIGURE_SUFFIXES,
    JSON_SUFFIXES,
    check_output_path,
    check_output_place,
    make_parents,
)
from ..errors import InvalidInputError, InvalidParameterError, OutputError
from ..limits import LIMITS
from ._types import limited

__all__ = ["MAX_SAMPLES", "MESH_SUFFIXES", "SHAPE_HELP", "add_shape_argument",
           "check_mesh_options", "shape_from_args", "parse_points", "parse_floats",
           "parse_size", "print_json", "dumps", "check_figure_path", "check_json_path",
           "check_output_dir", "write_or_fallback", "format_eps", "shape_label",
           "source_line", "warn"]

#: file suffixes read as 3-D meshes (with trimesh)
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")

SHAPE_HELP = ("rect:W,H | triangle:S | regular:N,R | circle:R | polygon:x1,y1;x2,y2;... | "
              "pieces:x1,y1;...|x1,y1;... (several rigid pieces) | "
              "paper:a..d | FILE.json | mesh FILE (.stl .obj .ply .glb .gltf .off); "
              "lengths in m, coordinates kept as given (object frame)")

#: most boundary samples ``plan --samples`` accepts (the planner's own limit)
MAX_SAMPLES = int(LIMITS["samples"].hi)

#: largest accepted object height, mass and density (`robocage.limits.LIMITS`)
MAX_HEIGHT_M = float(LIMITS["height"].hi)
MAX_MASS_KG = float(LIMITS["mass"].hi)
MAX_DENSITY = float(LIMITS["density"].hi)


def warn(message: str) -> None:
    """One ``robocage: warning: ...`` line on stderr."""
    print(f"robocage: warning: {message}", file=sys.stderr)


def finite_positive(name: str, value: Any, upper: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0 or v > upper:
        raise InvalidParameterError(f"{name} must be in (0, {upper:g}], got {value!r}")
    return v


def add_shape_argument(parser: argparse.ArgumentParser, *, required: bool = True,
                       height: bool = True) -> None:
    """Add ``--shape`` and the options that say how a shape is read.

    ``--planar-mode`` (band / projection / footprint), ``--units`` and ``--up`` (mesh files
    only) and, with ``height``, ``--height`` (object height in m).
    """
    parser.add_argument("--shape", required=required, metavar="SHAPE", help=SHAPE_HELP)
    parser.add_argument("--planar-mode", choices=("band", "projection", "footprint"),
                        default="band",
                        help="planar caging shape of a 3-D object: band = what robots of "
                             "robot height can touch (default), projection = whole ground "
                             "projection, footprint = the contact face")
    parser.add_argument("--units", choices=("m", "cm", "mm"), default=None,
                        help="length units of a mesh file (default m; CAD files are often mm)")
    parser.add_argument("--up", choices=("z", "y"), default=None,
                        help="up axis of a mesh file (default z)")
    if height:
        parser.add_argument("--height", type=limited("height"), default=None, metavar="M",
                            help="object height in m (default: the shape's own, 0.4 m for "
                                 "built-in shapes)")


def _is_mesh(spec: str) -> bool:
    return spec.lower().endswith(MESH_SUFFIXES)


def check_mesh_options(spec: Any, units: str | None, up: str | None) -> bool:
    """Whether ``spec`` names a mesh file; ``--units`` or ``--up`` on another shape is an error."""
    is_mesh = isinstance(spec, str) and _is_mesh(spec.strip())
    if not is_mesh and (units is not None or up is not None):
        flag = "--units" if units is not None else "--up"
        raise InvalidParameterError(f"{flag} applies to mesh files only "
                                    f"({', '.join(MESH_SUFFIXES)}), not to {spec!r}")
    return is_mesh


def shape_from_args(args: argparse.Namespace, attr: str = "shape") -> Any:
    """Parse ``args.<attr>`` with the planar mode, units, up axis and height options."""
    from .. import shapes

    spec = getattr(args, attr)
    mode = getattr(args, "planar_mode", "band") or "band"
    units, up = getattr(args, "units", None), getattr(args, "up", None)
    robot_height = getattr(args, "robot_height", None)
    is_mesh = check_mesh_options(spec, units, up)
    kw: dict[str, Any] = {}
    if robot_height is not None:
        kw["robot_height"] = robot_height
    robot_radius = getattr(args, "robot_radius", None)
    if is_mesh:
        kw.update(units=units or "m", up=up or "z")
        if robot_radius is not None:  # holes no robot fits into are filled
            kw["robot_radius"] = robot_radius
    shape = shapes.parse_shape(spec, mode, **kw)
    height = getattr(args, "height", None)
    if height is not None:
        h = finite_positive("--height", height, MAX_HEIGHT_M)
        try:
            shape = dataclasses.replace(shape, height=h)
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError(f"--height cannot be set on this shape: {exc}") from None
    return shape


def shape_label(shape: Any) -> str:
    """A short name: the shape's name, or ``polygon, N vertices`` for a long raw spec."""
    name = str(getattr(shape, "name", "") or "")
    if name and len(name) <= 32:
        return name
    verts = getattr(shape, "vertices", None)
    if verts is not None:
        return f"polygon, {len(verts)} vertices"
    return type(shape).__name__.lower()


def source_line(doc: dict) -> str | None:
    """One text line about a mesh source (file, units, faces, section, holes, repairs)."""
    shape = doc.get("shape")
    src = doc.get("source") or (shape.get("source") if isinstance(shape, dict) else None)
    if not isinstance(src, dict):
        return None
    parts = [f"mesh {src.get('file')}", f"sha256 {str(src.get('sha256', ''))[:12]}",
             f"units {src.get('units')}", f"up {src.get('up')}", f"{src.get('faces')} faces"]
    if src.get("section_area") is not None:
        parts.append(f"section area {float(src['section_area']):.4g} m^2")
    holes = src.get("holes_filled") or []
    parts.append(f"{len(holes)} hole(s) no robot fits into filled" if holes else "no holes filled")
    if src.get("repairs"):
        parts.append("repaired: " + ", ".join(map(str, src["repairs"])))
    bodies = src.get("bodies")
    if isinstance(bodies, dict):
        from ..shapes import BodyReport

        try:
            parts.append(BodyReport.from_json(bodies).describe())
        except (KeyError, TypeError, ValueError):
            parts.append("bodies: unreadable record")
    if src.get("weld"):
        parts.append(f"gaps up to {2 * float(src['weld']):.2g} m welded")
    pieces = shape.get("pieces") if isinstance(shape, dict) else None
    if isinstance(pieces, list) and len(pieces) > 1:
        parts.append(f"section of {len(pieces)} pieces, moved as one rigid object")
    return "; ".join(parts)


def parse_points(text: str, name: str = "--robots") -> np.ndarray:
    """Parse ``'[[x, y], ...]'`` (JSON) into an ``(N, 2)`` float array (m)."""
    if len(text) > 1_000_000:
        raise InvalidInputError(f"{name} is longer than 1,000,000 characters")
    try:
        data = json.loads(text)
        arr = np.asarray(data, dtype=float)
    except (json.JSONDecodeError, TypeError, ValueError, RecursionError, OverflowError):
        raise InvalidInputError(f"{name} must be a JSON list of [x, y] pairs, got "
                                f"{text[:60]!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) == 0:
        raise InvalidInputError(f"{name} must be a non-empty list of [x, y] pairs")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or infinite coordinates")
    return arr


def parse_floats(text: str, count: int, name: str) -> tuple[float, ...]:
    """Parse ``'a,b,c'`` into ``count`` finite floats."""
    try:
        vals = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise InvalidParameterError(f"{name} must be {count} comma-separated numbers, "
                                    f"got {text[:60]!r}") from None
    if len(vals) != count or not all(math.isfinite(v) for v in vals):
        raise InvalidParameterError(f"{name} must be {count} finite comma-separated numbers, "
                                    f"got {text[:60]!r}")
    return vals


def parse_size(text: str, name: str = "--size") -> tuple[int, int]:
    """Parse ``WxH`` pixels (each 16..4096)."""
    w, sep, h = text.lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        size = (0, 0)
    if not sep or not all(16 <= v <= 4096 for v in size):
        raise InvalidParameterError(f"{name} must be WxH pixels, each 16..4096, got {text[:40]!r}")
    return size


def dumps(data: Any) -> str:
    """The one JSON encoding (`robocage._json.dumps`)."""
    return _json.dumps(data)


def print_json(data: Any) -> None:
    """Print one JSON object on stdout."""
    sys.stdout.write(_json.dumps(data) + "\n")


def check_figure_path(path: str | None, flag: str = "--plot") -> Path | None:
    """Validate a figure output path (``.png``, ``.pdf``, ``.svg``) before any work."""
    return None if path is None else check_output_path(path, FIGURE_SUFFIXES, what=flag)


def check_json_path(path: str | None, flag: str) -> Path | None:
    """Validate a JSON output path before any work."""
    return None if path is None else check_output_path(path, JSON_SUFFIXES, what=flag)


def check_output_dir(path: str | None, flag: str = "--out") -> Path | None:
    """Validate an output folder before any work (`robocage._result.check_output_place`).

    The folder may exist (it must then be a writable directory) or not (it and its missing
    parents are created when writing; the nearest existing ancestor must be a writable
    directory). Special file systems (``/proc``, ``/sys``, ``/dev``) are refused.
    """
    if path is None:
        return None
    return check_output_place(path, flag, directory=True)


def write_or_fallback(write: Callable[[Path], Any], path: Path | str, what: str) -> Path:
    """Call ``write(path)``; if that fails with an OS error, write to a temporary path.

    The result is never lost: on failure a warning line names the fallback path, which is
    returned. A second failure raises `OutputError`.
    """
    p = Path(path)
    try:
        make_parents(p)  # the one policy: missing folders are created
        write(p)
        return p
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
    fd, tmp = tempfile.mkstemp(prefix=f"robocage-{p.stem}-", suffix=p.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
    except OSError as exc:
        raise OutputError(f"could not write {what} to {p} ({reason}) nor to {tmp} "
                          f"({exc.strerror})") from None
    warn(f"could not write {what} to {p} ({reason}); wrote it to {tmp} instead")
    return Path(tmp)


def format_eps(eps: float | None, capped: bool = False, unit: str = "m") -> str:
    """eps* for text output: ``0.0360 m``, ``>= 0.15 m (cap of the test)`` or ``none``.

    Examples
    --------
    >>> format_eps(0.15, capped=True)
    '>= 0.15 m (cap of the test)'
    >>> format_eps(0.036)
    '0.0360 m'
    >>> format_eps(None)
    'none'
    """
    if eps is None or not math.isfinite(eps):
        return "none"
    if capped:
        return f">= {eps:g} {unit} (cap of the test)"
    return f"{eps:.4f} {unit}"
