"""The object's solid in the MuJoCo scene: prisms, upright cylinders, balls and meshes.

The body origin is the object frame's origin (the user's coordinates), lifted to the
solid's mid-height for prisms and cylinders, to the centre height for a ball, and at the
ground for a mesh, so that every recorded pose is a pose of the user's frame. Every
contact is frictionless (``condim=1``). A prism is the planar polygon extruded by
``shape.height``: a rectangle is a box geom; any other polygon is split into convex
pieces (itself if convex, else constrained Delaunay triangles), each a convex mesh,
because MuJoCo collides meshes by their convex hulls. A mesh object is added by
`robocage.sim.meshbody.add_mesh_object` (the real solid, in convex parts), with the
body origin on the ground.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import SimulationError
from ..shapes import Disk, Polygon, Shape, check_positive
from ..terrain import ball_radius
from ._mj import mujoco

__all__ = ["ball_radius", "solid_of", "add_object", "quat_z"]

# collision bits: terrain-object, terrain-wheel, object-robot, robot-robot collide;
# robot bodies do not touch the terrain (their wheel does), wheels touch nothing else
TERRAIN_BIT, ROBOT_BIT, WHEEL_BIT, OBJECT_BIT = 1, 2, 4, 8


def quat_z(theta: float) -> list[float]:
    """Return the quaternion ``(w, x, y, z)`` of a rotation by ``theta`` (rad) about z."""
    return [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]


def prism_vertices(poly2d: np.ndarray, height: float) -> list[float]:
    out: list[float] = []
    for z in (-height / 2, height / 2):
        for x, y in poly2d:
            out += [float(x), float(y), z]
    return out


def _convex_pieces(shape: Polygon) -> list[np.ndarray]:
    """Return the polygon itself if convex, else its constrained Delaunay triangles."""
    if shape.is_convex:
        return [np.asarray(shape.vertices)]
    import shapely

    tris = shapely.constrained_delaunay_triangles(shape.to_shapely())
    pieces = []
    for g in shapely.get_parts(tris):
        c = np.asarray(g.exterior.coords)[:-1]
        if abs(g.area) > 1e-12:
            pieces.append(c)
    if not pieces:  # pragma: no cover - a valid polygon always triangulates
        raise SimulationError(f"cannot triangulate polygon {shape.name!r}")
    return pieces



def solid_of(shape: Shape) -> str:
    """Return how the scene models the solid: ``mesh``, ``ball``, ``cylinder`` or ``prism``."""
    solid = getattr(shape, "solid", "prism")
    src = getattr(shape, "source", None)
    if src is not None and hasattr(src, "mesh"):
        return "mesh"
    if isinstance(shape, Disk):
        return "ball" if solid == "ball" else "cylinder"
    return "prism"



def _prism_height(shape: Shape) -> float:
    if shape.height:
        return check_positive("object height", shape.height)
    src_h: Any = getattr(getattr(shape, "source", None), "height", None)
    if src_h:
        return check_positive("object height", src_h)
    return 0.4


def _object_mass(cfg: Any, volume: float) -> float:
    return cfg.object_mass if cfg.object_density is None else cfg.object_density * volume


def _ring(rad: float, centre: tuple[float, float], zs: tuple[float, ...], n: int = 48) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ring = np.column_stack([centre[0] + rad * np.cos(a), centre[1] + rad * np.sin(a)])
    return np.vstack([np.column_stack([ring, np.full(n, z)]) for z in zs])


def add_object(s: Any, wb: Any, shape: Shape, solid: str, cfg: Any,
                pose: tuple[float, float, float], bits: dict) -> tuple:
    """Add the object body; return ``(body, hull points, height, rest z, ball radius, mass)``.

    The body origin is the object frame's origin (the user's coordinates), lifted to the
    solid's mid-height (prism, cylinder), to the ball's centre height, or at the ground
    (mesh), so recorded poses are poses of the user's frame.
    """
    sx, sy, sth = pose
    h = cfg.robot_height
    rgba = [0.85, 0.35, 0.2, 1]
    cxy = np.asarray(getattr(shape, "center", (0.0, 0.0)), dtype=float)
    centre = (float(cxy[0]), float(cxy[1]))
    if solid == "mesh":
        from .meshbody import add_mesh_object  # the real mesh, in convex parts

        verts, _ = shape.source.mesh()
        height = float(np.max(verts[:, 2]))
        ob = wb.add_body(name="object", pos=[sx, sy, 0.0], quat=quat_z(sth))
        ob.add_freejoint(name="object")
        gk = dict(rgba=rgba, **bits)
        if cfg.object_density is not None:
            info = add_mesh_object(s, ob, shape, density=cfg.object_density, geom_kwargs=gk)
        else:
            info = add_mesh_object(s, ob, shape, mass=cfg.object_mass, geom_kwargs=gk)
        obj_pts = np.asarray(info.points, dtype=float)
        m_obj = float(info.mass)
        return ob, obj_pts, height, 0.0, None, m_obj
    if solid == "ball":
        R = ball_radius(shape, h)
        m_obj = _object_mass(cfg, 4.0 / 3.0 * math.pi * R ** 3)
        ob = wb.add_body(name="object", pos=[sx, sy, R], quat=quat_z(sth))
        ob.add_freejoint(name="object")
        ob.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[R, 0, 0],
                    pos=[centre[0], centre[1], 0.0], mass=m_obj, rgba=rgba, **bits)
        return ob, np.array([[centre[0], centre[1], 0.0]]), 2 * R, R, R, m_obj
    height = _prism_height(shape)
    z0 = height / 2
    ob = wb.add_body(name="object", pos=[sx, sy, z0], quat=quat_z(sth))
    ob.add_freejoint(name="object")
    if solid == "cylinder":
        rad = shape.radius  # type: ignore[attr-defined]
        m_obj = _object_mass(cfg, math.pi * rad * rad * height)
        ob.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[rad, height / 2, 0], pos=[centre[0], centre[1], 0.0], mass=m_obj,
                    rgba=rgba, **bits)
        return ob, _ring(rad, centre, (-height / 2, height / 2)), height, z0, None, m_obj
    m_obj = _object_mass(cfg, abs(float(shape.area)) * height)
    polys = list(getattr(shape, "pieces", ())) or [shape]  # a multi-piece object: one body
    v = np.vstack([np.asarray(p.vertices) for p in polys])
    obj_pts = np.vstack([np.column_stack([v, np.full(len(v), z)]) for z in
                         (-height / 2, height / 2)])
    rect = _rectangle_of(shape) if len(polys) == 1 else None
    if rect is not None:
        # a rectangle is a box geom: MuJoCo's box colliders are exact and cheaper
        hx, hy, ang, cx, cy = rect
        ob.add_geom(name="object0", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, height / 2],
                    pos=[cx, cy, 0.0], quat=quat_z(ang), mass=m_obj, rgba=rgba, **bits)
        return ob, obj_pts, height, z0, None, m_obj
    pieces = [c for p in polys for c in _convex_pieces(p)]
    areas = np.array([abs(_area(p)) for p in pieces])
    for j, piece in enumerate(pieces):
        s.add_mesh(name=f"object{j}", uservert=prism_vertices(piece, height))
        ob.add_geom(name=f"object{j}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"object{j}",
                    mass=m_obj * areas[j] / areas.sum(), rgba=rgba, **bits)
    return ob, obj_pts, height, z0, None, m_obj



def _rectangle_of(shape: Shape) -> tuple[float, float, float, float, float] | None:
    """``(half_x, half_y, angle, centre_x, centre_y)`` if ``shape`` is a rectangle."""
    if not isinstance(shape, Polygon) or len(shape.vertices) != 4:
        return None
    v = np.asarray(shape.vertices)
    e = np.roll(v, -1, axis=0) - v
    lens = np.hypot(e[:, 0], e[:, 1])
    tol = 1e-9 * max(1.0, float(lens.max()))
    for i in range(4):
        j = (i + 1) % 4
        if abs(float(e[i] @ e[j])) > tol * lens.max():
            return None
    if abs(lens[0] - lens[2]) > tol or abs(lens[1] - lens[3]) > tol:
        return None
    c = v.mean(axis=0)
    return (float(lens[0] / 2), float(lens[1] / 2), math.atan2(float(e[0, 1]), float(e[0, 0])),
            float(c[0]), float(c[1]))


def _area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


#: robot colours, one per robot in turn
_ROBOT_COLOURS = ([0.15, 0.45, 0.85, 1], [0.2, 0.7, 0.3, 1], [0.9, 0.7, 0.1, 1],
                  [0.6, 0.3, 0.8, 1], [0.1, 0.7, 0.7, 1], [0.8, 0.2, 0.5, 1])


def add_robots(s: Any, pts: Any, ground: Any, r: float, h: float, cfg: Any,
               frictionless: dict) -> None:
    """Add the robots: cylinders of radius ``r`` and height ``h`` (m) on slide joints.

    ``pts`` (k, 2) are their centres, ``ground`` (k,) the ground height under each (m).
    Each robot has x / y velocity actuators (gain ``cfg.robot_kv``, force limit
    ``cfg.robot_force``) and one small "wheel" sphere for its ground contact: the robot
    cannot tilt (slide joints only), so one contact is enough and much cheaper than the
    cylinder's rim contacts.
    """
    for i, (px, py) in enumerate(np.asarray(pts, dtype=float)):
        rb = s.worldbody.add_body(name=f"robot{i}",
                                  pos=[float(px), float(py), float(ground[i]) + h / 2])
        for ax, name in (([1, 0, 0], "x"), ([0, 1, 0], "y"), ([0, 0, 1], "z")):
            rb.add_joint(name=f"robot{i}_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=ax)
        rb.add_geom(name=f"robot{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, h / 2, 0],
                    mass=cfg.robot_mass, rgba=list(_ROBOT_COLOURS[i % len(_ROBOT_COLOURS)]),
                    contype=ROBOT_BIT, conaffinity=ROBOT_BIT, **frictionless)
        rw = min(0.05, r / 2, h / 4)
        rb.add_geom(name=f"robot{i}_wheel", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[rw, 0, 0],
                    pos=[0, 0, -h / 2 + rw], mass=1e-3 * cfg.robot_mass, group=3,
                    contype=WHEEL_BIT, conaffinity=TERRAIN_BIT, rgba=[0.2, 0.2, 0.2, 1],
                    **frictionless)
        for name in ("x", "y"):
            act = s.add_actuator(name=f"robot{i}_v{name}", target=f"robot{i}_{name}",
                                 trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_velocity(kv=cfg.robot_kv)
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-cfg.robot_force, cfg.robot_force]
