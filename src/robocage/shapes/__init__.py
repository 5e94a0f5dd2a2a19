"""Planar object shapes: immutable polygon and disk values, and 3-D meshes.

Conventions:

* Lengths in metres, angles in radians, masses in kilograms, point arrays of shape ``(N, 2)``.
* The **object frame** is the frame the user gave the shape in: pose ``(0, 0, 0)`` is the
  shape exactly as given, never re-centred. The area centroid is reported
  (`Polygon.centroid`, and ``centroid`` in the JSON form) and may serve as an internal
  reference (`Shape.centred`), but it is never imposed on the user's coordinates. The
  built-in constructors (``rect``, ``triangle``, ``regular``, ``circle``, ``paper``) define
  their shapes with the centroid at the origin.
* A **pose** ``(x, y, theta)`` rotates the shape by ``theta`` counter-clockwise about the
  object-frame origin, then translates it by ``(x, y)``.
* Every shape carries the solid it stands for: ``solid`` (prism, cylinder, ball, mesh),
  ``height`` (m), ``mass`` (kg, ``None`` = the simulation's default of 5 kg) and
  ``planar_mode`` (footprint, band, projection); `Shape.with_height` and
  `Shape.with_mass` change them.
* Meshes (`from_mesh`) become polygons with a ``source`` record
  (`MeshSource`) that holds the 3-D mesh for the simulation.

Modules: `core` (the values), `constructors`,
`parse` (the shape syntax and JSON), `mesh`.

Examples
--------
>>> from robocage.shapes import rectangle, parse_shape
>>> box = rectangle(1.0, 0.6)
>>> round(box.area, 6)
0.6
>>> parse_shape("circle:0.5").radius
0.5
>>> import shapely
>>> parse_shape(shapely.Polygon([(0, 0), (2, 0), (0, 1)])).centroid.round(6).tolist()
[0.666667, 0.333333]
"""

from __future__ import annotations

from ._bodies import BodyReport
from ._common import Pose, as_pose, check_nonnegative, check_positive, rotation, transform_points
from .constructors import (
                           PAPER_OBJECTS,
                           circle,
                           equilateral_triangle,
                           paper_object,
                           polygon,
                           rectangle,
                           regular_polygon,
)
from .core import AnyShape, Disk, Polygon, Shape
from .mesh import MeshSource, from_mesh
from .multi import MultiPiece
from .parse import MESH_SUFFIXES, is_mesh_path, load_shape_file, parse_shape, shape_from_json

__all__ = [
    "Pose",
    "Shape",
    "Polygon",
    "Disk",
    "MultiPiece",
    "AnyShape",
    "MeshSource",
    "BodyReport",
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
    "from_mesh",
    "MESH_SUFFIXES",
    "is_mesh_path",
    "rotation",
    "transform_points",
    "as_pose",
    "check_positive",
    "check_nonnegative",
]
