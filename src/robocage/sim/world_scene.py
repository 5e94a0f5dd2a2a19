"""A world in MuJoCo: floor, walls and obstacles, ridges and ramps, the object and its robots.

Built in code with `mujoco.MjSpec`, like `robocage.sim.scene` (whose physical
parameters, `SceneConfig`, it takes): the ground is a plane; each
wall or obstacle is a static prism (its convex pieces as convex meshes, colliding with the
object and the robots' bodies); each terrain feature is three static boxes whose top faces
are its up slope, flat top and down slope, turned to the feature's direction; the object is
a free body (frictionless, ``condim=1``); robots are upright cylinders on three slide joints
(x, y velocity servos, z passive so they ride the slopes) with one wheel sphere touching the
terrain. Robot bodies sit at their start positions (slide-joint ``qpos`` is the displacement
from there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import SimulationError
from ._mj import mujoco
from .scene import SceneConfig, new_spec
from .solids import OBJECT_BIT, ROBOT_BIT, TERRAIN_BIT, add_object, add_robots, prism_vertices, solid_of

__all__ = ["WorldScene", "build_world_scene"]


@dataclass(frozen=True, eq=False)
class WorldScene:
    """A compiled world scene (module docstring).

    Attributes
    ----------
    model : mujoco.MjModel
    world : robocage.world.World
    shape : Shape
    k : int
        Number of robots.
    robot_origin : ndarray, shape (k, 2)
        World position (m) of each robot body at ``qpos = 0``.
    object_rest_z : float
        Height (m) of the object body origin above flat ground at rest.
    config : SceneConfig
    """

    model: Any
    world: Any
    shape: Any
    k: int
    robot_origin: np.ndarray
    object_rest_z: float
    config: SceneConfig
    robot_qadr: np.ndarray = field(repr=False)
    object_qadr: int = field(repr=False)
    robot_geoms: np.ndarray = field(repr=False)
    wall_geoms: np.ndarray = field(repr=False)
    object_geoms: np.ndarray = field(repr=False)

    def make_data(self) -> Any:
        """Return a fresh `mujoco.MjData` at the start (forward computed)."""
        d = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, d)
        return d

    def robot_xy(self, data: Any) -> np.ndarray:
        """World positions (m) of the robot centres, shape ``(k, 2)``."""
        return self.robot_origin + data.qpos[self.robot_qadr[:, :2]]

    def object_pose(self, data: Any) -> tuple[float, float, float]:
        """Planar pose ``(x, y, theta)`` of the object frame (heading of the body x axis)."""
        q = data.qpos[self.object_qadr:self.object_qadr + 7]
        w, x, y, z = q[3], q[4], q[5], q[6]
        return float(q[0]), float(q[1]), math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))

    def object_z(self, data: Any) -> float:
        """Height (m) of the object body origin."""
        return float(data.qpos[self.object_qadr + 2])

    def object_tilt(self, data: Any) -> float:
        """Angle (rad) between the object's body z axis and the world z axis."""
        w, x, y, z = data.qpos[self.object_qadr + 3:self.object_qadr + 7]
        n = w * w + x * x + y * y + z * z
        r22 = 1 - 2 * (x * x + y * y) / (n if n > 0 else 1.0)
        return math.acos(max(-1.0, min(1.0, r22)))

    def robot_wall_contacts(self, data: Any, depth: float = 1e-3) -> list[tuple[int, int]]:
        """Pairs ``(robot index, wall geom id)`` in contact deeper than ``depth`` (m)."""
        n = int(data.ncon)
        if n == 0 or len(self.wall_geoms) == 0:
            return []
        is_wall, robot_of = self._lookup
        con = data.contact
        g1 = np.asarray(con.geom1[:n])
        g2 = np.asarray(con.geom2[:n])
        deep = np.asarray(con.dist[:n]) < -depth
        out = []
        for a, b in ((g1, g2), (g2, g1)):
            hit = deep & is_wall[a] & (robot_of[b] >= 0)
            out += [(int(robot_of[rg]), int(w)) for w, rg in zip(a[hit], b[hit])]
        return out

    @cached_property
    def _lookup(self) -> tuple[np.ndarray, np.ndarray]:
        is_wall = np.zeros(self.model.ngeom, dtype=bool)
        is_wall[self.wall_geoms] = True
        robot_of = np.full(self.model.ngeom, -1, dtype=int)
        robot_of[self.robot_geoms] = np.arange(len(self.robot_geoms))
        return is_wall, robot_of


def _quat_mul(a: list[float], b: list[float]) -> list[float]:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]


def _add_feature(body: Any, f: Any, bits: dict, index: int) -> None:
    """Three static boxes: the up slope, the flat top and the down slope of feature ``f``."""
    u = np.array([math.cos(f.direction), math.sin(f.direction)])
    qz = [math.cos(f.direction / 2), 0.0, 0.0, math.sin(f.direction / 2)]
    H = f.height
    W = f.width / 2
    thick = 0.1
    ext = 0.5
    rgba = [0.62, 0.55, 0.45, 1]
    up, top, down = f.runs
    for part, s_foot, sign, sl in (("up", 0.0, 1.0, f.slope), ("down", up + top + down, -1.0, f.down_slope)):
        length = math.hypot(H / math.tan(sl), H)
        us = np.array([sign * math.cos(sl), math.sin(sl)])  # along the surface (s, z), going up
        nrm = np.array([-sign * math.sin(sl), math.cos(sl)])
        a = np.array([s_foot, 0.0]) - ext * us
        b = np.array([s_foot, 0.0]) + length * us
        mid = 0.5 * (a + b) - thick * nrm
        ang = -sign * sl
        qy = [math.cos(ang / 2), 0.0, math.sin(ang / 2), 0.0]
        xy = f.foot + mid[0] * u
        body.add_geom(name=f"terrain{index}_{part}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[float(xy[0]), float(xy[1]), float(mid[1])], quat=_quat_mul(qz, qy),
                      size=[0.5 * (length + ext), W, thick], rgba=rgba, **bits)
    if top > 0:
        xy = f.foot + (up + top / 2) * u
        body.add_geom(name=f"terrain{index}_top", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[float(xy[0]), float(xy[1]), H - thick], quat=qz,
                      size=[0.5 * top, W, thick], rgba=rgba, **bits)


def _pieces(polygon: np.ndarray) -> list[np.ndarray]:
    import shapely

    g = shapely.Polygon(polygon)
    if abs(g.convex_hull.area - g.area) <= 1e-9 * max(g.area, 1.0):
        return [np.asarray(polygon, dtype=float)]
    return [np.asarray(t.exterior.coords)[:-1] for t in
            shapely.get_parts(shapely.constrained_delaunay_triangles(g)) if t.area > 1e-12]


def build_world_scene(world: Any, shape: Any, robot_starts: Any,
                      config: SceneConfig | None = None) -> WorldScene:
    """Build and compile the MuJoCo scene of ``world`` (module docstring).

    Parameters
    ----------
    world : robocage.world.World
    shape : Shape
        The object (placed at ``world.object_pose``).
    robot_starts : array_like, shape (k, 2)
        Start positions (m, world) of the robot centres.
    config : SceneConfig, optional
        Robot and object parameters (its ridge fields are not used: the world's terrain is).

    Raises
    ------
    SimulationError
        MuJoCo refuses the model.
    """
    cfg = config or SceneConfig()
    pts = np.asarray(robot_starts, dtype=float).reshape(-1, 2)
    k = len(pts)
    r, h = cfg.robot_radius, cfg.robot_height
    solid = solid_of(shape)
    s = new_spec(f"robocage_world_{world.name}", cfg)
    xmin, ymin, xmax, ymax = world.bounds
    s.stat.center = [0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.0]
    s.stat.extent = max(4.0, xmax - xmin, ymax - ymin)
    wb = s.worldbody
    frictionless = dict(condim=1, friction=[0.0, 0.0, 0.0])
    half = max(xmax - xmin, ymax - ymin)
    wb.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                pos=[0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.0], size=[half, half, 0.1],
                rgba=[0.8, 0.8, 0.78, 1], contype=TERRAIN_BIT, conaffinity=TERRAIN_BIT, **frictionless)
    wb.add_light(name="sun", pos=[0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 10], dir=[0, 0, -1],
                 diffuse=[0.8, 0.8, 0.8], castshadow=False)
    tbits = dict(contype=TERRAIN_BIT, conaffinity=TERRAIN_BIT, **frictionless)
    for i, f in enumerate(world.terrain):
        _add_feature(wb, f, tbits, i)
    wall_names = []
    wbits = dict(contype=TERRAIN_BIT | ROBOT_BIT, conaffinity=TERRAIN_BIT, **frictionless)
    for i, solid_ in enumerate(world.solids):
        grey = [0.3, 0.3, 0.3, 1] if i < len(world.walls) else [0.55, 0.55, 0.55, 1]
        for j, piece in enumerate(_pieces(solid_.polygon)):
            name = f"solid{i}_{j}"
            z = solid_.height / 2
            s.add_mesh(name=name, uservert=prism_vertices(piece, solid_.height))
            wb.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=[0, 0, z],
                        rgba=grey, **wbits)
            wall_names.append(name)
    gx = world.goal
    wb.add_geom(name="goal_region", type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[float(gx[:, 0].mean()), float(gx[:, 1].mean()), 0.001],
                size=[float(np.ptp(gx[:, 0])) / 2, float(np.ptp(gx[:, 1])) / 2, 0.001],
                rgba=[0.2, 0.8, 0.3, 0.35], contype=0, conaffinity=0, group=2)
    obj_bits = dict(contype=OBJECT_BIT, conaffinity=TERRAIN_BIT | ROBOT_BIT, **frictionless)
    _, _, _, z0, _, _ = add_object(s, wb, shape, solid, cfg, world.object_pose, obj_bits)
    add_robots(s, pts, world.terrain_height(pts), r, h, cfg, frictionless)
    try:
        model = s.compile()
    except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError with the compiler message
        raise SimulationError(f"MuJoCo could not compile the world scene: {exc}") from None
    jid = lambda name: model.joint(name).id  # noqa: E731
    qadr = np.array([[model.jnt_qposadr[jid(f"robot{i}_{a}")] for a in "xyz"] for i in range(k)])
    obody = model.body("object").id
    ogeoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] == obody])
    origin = pts.copy()
    origin.setflags(write=False)
    return WorldScene(model=model, world=world, shape=shape, k=k, robot_origin=origin,
                      object_rest_z=float(z0), config=cfg, robot_qadr=qadr,
                      object_qadr=int(model.jnt_qposadr[jid("object")]),
                      robot_geoms=np.array([model.geom(f"robot{i}").id for i in range(k)]),
                      wall_geoms=np.array([model.geom(n).id for n in wall_names], dtype=int),
                      object_geoms=ogeoms)
