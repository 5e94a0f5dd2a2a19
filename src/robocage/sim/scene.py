"""The transport scene, built in code with `mujoco.MjSpec`.

Layout (world frame, metres, x towards the goal, z up)::

    start area | up 0.2 rad | flat top | down 0.2 rad | goal region
    x = 0        x0 .. x1     x1 .. x2   x2 .. x3       gx0 .. gx1

* The ground is a plane; the ridge is three static boxes (up slope, flat top, down
  slope) whose top faces meet edge to edge, so the surface has no steps.
* The object is a free body (one free joint) with every contact frictionless
  (``condim=1``: friction 0 with ``condim=3`` lets a box sink into a slope; see
  ``docs/design.md``). Prisms are the planar polygon extruded by ``shape.height`` (a non-convex
  polygon is split into triangles, each a convex mesh, because MuJoCo collides meshes by
  their convex hulls); an upright cylinder is a cylinder geom; the ball is a sphere.
* Robots are upright cylinders on three slide joints (x, y actuated by velocity servos,
  z passive so they ride the slopes). Their ground contact is frictionless too, so the
  servos alone decide their motion (ground friction makes robots lag their commands).
  A robot body sits at its start position, so slide-joint ``qpos`` is the displacement
  from there (``qpos`` of a slide joint is relative to the body's position);
  `Scene.robot_xy` converts to world coordinates. The terrain contact of a robot is
  one small sphere ("wheel") under its centre: a robot cannot tilt (slide joints only), so
  one contact suffices; on a slope the upright cylinder's uphill rim therefore dips up to
  ``r tan(slope)`` (3 cm) into the slope surface visually (it does not collide with the
  terrain, only with the object and the other robots).

Angles are radians everywhere (``compiler.degree`` is switched off so the written MJCF
says ``angle="radian"``); orientations are given as quaternions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..config import PAPER
from ..errors import InvalidParameterError, SimulationError
from ..shapes import Shape, check_nonnegative, check_positive
from ._mj import mujoco
from .solids import OBJECT_BIT, ROBOT_BIT, TERRAIN_BIT, add_object, add_robots, ball_radius, solid_of

__all__ = [
    "SceneConfig",
    "Course",
    "Scene",
    "ball_radius",
    "make_course",
    "build_scene",
]


@dataclass(frozen=True)
class SceneConfig:
    """Physical parameters of the scene (SI units: m, kg, s, N, rad).

    Attributes
    ----------
    robot_radius, robot_height : float
        Robot cylinder size (m). Paper: 0.15 and 0.28.
    robot_mass : float
        Mass of one robot (kg).
    robot_kv : float
        Velocity-servo gain (N per m/s) of each planar actuator; the servo time constant is
        ``robot_mass / robot_kv`` (3.3 ms by default); on a 0.2 rad slope the
        steady velocity lag is ``robot_mass g tan(slope) / robot_kv`` (0.007 m/s).
    robot_force : float
        Force limit (N) of each planar actuator.
    object_mass : float
        Mass of the object (kg); friction is always 0.
    object_density : float or None
        Density (kg/m^3) of the object; when given it sets the mass from the solid's
        volume instead of ``object_mass``.
    slope : float
        Inclination of both ridge slopes (rad). Paper: 0.2.
    ridge_height, ridge_top : float
        Height of the ridge (m) and length of its flat top (m).
    margin : float
        Free distance (m) between the formation's outer edge and the ridge foot at the
        start, and between the ridge's far foot and the goal region.
    goal_size : float or None
        Side (m) of the square goal region; ``None`` = ``max(2, 2 * formation radius + 0.5)``.
    half_width : float
        Half width (m) of the ridge in y.
    timestep : float
        Physics step (s), at most 0.002.
    obstacles : tuple of (x, y, radius)
        Optional static posts (m) that the potential-field path avoids.
    """

    robot_radius: float = PAPER.robot_radius
    robot_height: float = PAPER.robot_height
    robot_mass: float = 10.0
    robot_kv: float = 3000.0
    robot_force: float = 200.0
    object_mass: float = 5.0
    object_density: float | None = None
    slope: float = PAPER.slope
    ridge_height: float = 0.25
    ridge_top: float = 0.6
    margin: float = 0.5
    goal_size: float | None = None
    half_width: float = 5.0
    timestep: float = 0.002
    obstacles: tuple = ()

    def __post_init__(self) -> None:
        for name in ("robot_radius", "robot_height", "robot_mass", "robot_kv", "robot_force",
                     "object_mass", "ridge_height", "half_width", "timestep"):
            check_positive(name, getattr(self, name))
        for name in ("ridge_top", "margin"):
            check_nonnegative(name, getattr(self, name))
        s = check_positive("slope", self.slope)
        if s >= math.pi / 2 - 1e-6:
            raise InvalidParameterError(f"slope must be below pi/2 rad, got {s!r}")
        if self.timestep > 0.002 + 1e-15:
            raise InvalidParameterError(f"timestep must be <= 0.002 s, got {self.timestep!r}")
        if self.goal_size is not None:
            check_positive("goal_size", self.goal_size)
        if self.object_density is not None:
            check_positive("object_density", self.object_density)
        obs = []
        for ob in self.obstacles:
            try:
                x, y, r = (float(v) for v in ob)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"obstacle must be (x, y, radius), got {ob!r}") from None
            if not all(math.isfinite(v) for v in (x, y, r)) or r <= 0:
                raise InvalidParameterError(f"obstacle must be finite with radius > 0, got {ob!r}")
            obs.append((x, y, r))
        object.__setattr__(self, "obstacles", tuple(obs))

    def to_json(self) -> dict:
        """Return the parameters as plain JSON."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["obstacles"] = [list(o) for o in self.obstacles]
        return out

    @classmethod
    def from_json(cls, data: dict) -> SceneConfig:
        """Inverse of `to_json`."""
        d = dict(data)
        d["obstacles"] = tuple(tuple(o) for o in d.get("obstacles", ()))
        return cls(**d)


@dataclass(frozen=True)
class Course:
    """The course geometry derived from a `SceneConfig` and the formation size.

    Attributes
    ----------
    start : (float, float)
        Start position (m) of the object reference point (the formation centre).
    x0, x1, x2, x3 : float
        Ridge foot, top start, top end and far foot (m, along x).
    slope, ridge_height : float
        Slope (rad) and ridge height (m).
    goal_box : (xmin, xmax, ymin, ymax)
        The goal region (m): delivered means the object reference point is inside.
    goal : (float, float)
        End of the leader path: the goal region's centre (m).
    formation_radius : float
        Largest distance (m) from the formation centre to a robot's outer edge.
    """

    start: tuple[float, float]
    x0: float
    x1: float
    x2: float
    x3: float
    slope: float
    ridge_height: float
    goal_box: tuple[float, float, float, float]
    goal: tuple[float, float]
    formation_radius: float
    half_width: float

    def terrain_height(self, x: Any) -> np.ndarray:
        """Ground height (m) at abscissae ``x`` (any shape)."""
        x = np.asarray(x, dtype=float)
        up = np.clip((x - self.x0) / max(self.x1 - self.x0, 1e-12), 0.0, 1.0)
        down = np.clip((self.x3 - x) / max(self.x3 - self.x2, 1e-12), 0.0, 1.0)
        return self.ridge_height * np.minimum(up, down)

    def in_goal(self, xy: Any) -> bool:
        """Whether the point ``xy`` (m) lies in the goal region."""
        x, y = float(xy[0]), float(xy[1])
        gx0, gx1, gy0, gy1 = self.goal_box
        return gx0 <= x <= gx1 and gy0 <= y <= gy1

    def to_json(self) -> dict:
        """Return the course as plain JSON."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def make_course(config: SceneConfig, formation_radius: float) -> Course:
    """Lay the course out for a formation of outer radius ``formation_radius`` (m)."""
    fr = check_positive("formation radius", formation_radius)
    run = config.ridge_height / math.tan(config.slope)
    x0 = fr + config.margin
    x1 = x0 + run
    x2 = x1 + config.ridge_top
    x3 = x2 + run
    size = config.goal_size if config.goal_size is not None else max(2.0, 2 * fr + 0.5)
    gx0 = x3 + fr + config.margin
    box = (gx0, gx0 + size, -size / 2, size / 2)
    return Course(start=(0.0, 0.0), x0=x0, x1=x1, x2=x2, x3=x3, slope=config.slope,
                  ridge_height=config.ridge_height, goal_box=box, goal=(gx0 + size / 2, 0.0),
                  formation_radius=fr, half_width=config.half_width)


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: the MuJoCo model plus the indices the controller needs.

    Attributes
    ----------
    model : mujoco.MjModel
    xml : str
        The MJCF text of the scene (opens in MuJoCo's viewer; reloads with
        ``mujoco.MjModel.from_xml_string``).
    shape : Shape
        The planar caging shape of the object.
    solid : str
        ``"prism"``, ``"cylinder"`` or ``"ball"``.
    object_height : float
        Prism/cylinder height, or ball diameter (m).
    object_radius3d : float or None
        Ball radius (m) for a ball, else None.
    object_mass : float
        Mass of the object (kg).
    object_rest_z : float
        Height (m) of the object body origin above flat ground at rest. The body origin
        is the object frame's origin (lifted to the solid's mid-height for prisms and
        cylinders, to the centre for a ball, at the ground for a mesh).
    course : Course
    config : SceneConfig
    k : int
        Number of robots.
    robot_origin : ndarray, shape (k, 2)
        World position (m) of each robot body at ``qpos = 0``.
    object_points : ndarray, shape (M, 3)
        Points in the object body frame whose convex hull is the solid (for a ball: the
        centre only; add `object_radius3d`).
    """

    model: Any
    xml: str
    shape: Shape
    solid: str
    object_height: float
    object_radius3d: float | None
    object_mass: float
    object_rest_z: float
    course: Course
    config: SceneConfig
    k: int
    robot_origin: np.ndarray
    object_points: np.ndarray
    start_pose: tuple[float, float, float]
    robot_qadr: np.ndarray = field(repr=False)
    robot_vadr: np.ndarray = field(repr=False)
    object_qadr: int = field(repr=False)
    object_vadr: int = field(repr=False)
    object_body: int = field(repr=False)
    robot_geoms: np.ndarray = field(repr=False)
    object_geoms: np.ndarray = field(repr=False)

    # state access ---------------------------------------------------------------
    def make_data(self):
        """Return a fresh `mujoco.MjData` at the start configuration (forward computed)."""
        d = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, d)
        return d

    def robot_xy(self, data) -> np.ndarray:
        """World positions (m) of the robot centres, shape ``(k, 2)``."""
        return self.robot_origin + data.qpos[self.robot_qadr[:, :2]]

    def robot_z(self, data) -> np.ndarray:
        """Height (m) of each robot's bottom face above z = 0, shape ``(k,)``."""
        return data.qpos[self.robot_qadr[:, 2]].copy()

    def robot_velocity(self, data) -> np.ndarray:
        """Planar velocities (m/s) of the robots, shape ``(k, 2)``."""
        return data.qvel[self.robot_vadr[:, :2]].copy()

    def object_position(self, data) -> np.ndarray:
        """World position (m) of the object reference point, shape ``(3,)``."""
        return data.qpos[self.object_qadr:self.object_qadr + 3].copy()

    def object_pose(self, data) -> tuple[float, float, float]:
        """Return the planar pose ``(x, y, theta)`` of the object frame.

        Position of the body origin and heading of the body x axis projected on the ground.
        """
        q = data.qpos[self.object_qadr:self.object_qadr + 7]
        w, x, y, z = q[3], q[4], q[5], q[6]
        r00 = 1 - 2 * (y * y + z * z)
        r10 = 2 * (x * y + w * z)
        return float(q[0]), float(q[1]), math.atan2(r10, r00)

    def object_tilt(self, data) -> float:
        """Angle (rad) between the object's body z axis and the world z axis."""
        q = data.qpos[self.object_qadr + 3:self.object_qadr + 7]
        w, x, y, z = q
        r22 = 1 - 2 * (x * x + y * y)
        n = w * w + x * x + y * y + z * z
        return math.acos(max(-1.0, min(1.0, r22 / n if n > 0 else 1.0)))

    def object_points_world(self, data) -> np.ndarray:
        """Return the object's hull points in world coordinates, shape ``(M, 3)``."""
        b = self.object_body
        rot = data.xmat[b].reshape(3, 3)
        return self.object_points @ rot.T + data.xpos[b]

    def to_xml(self) -> str:
        """Return the MJCF text."""
        return self.xml

    def write_mjcf(self, path) -> str:
        """Write the MJCF scene to ``path`` and return the path."""
        import os

        p = os.fspath(path)
        parent = os.path.dirname(p)
        if parent:
            os.makedirs(parent, exist_ok=True)
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(self.xml)
        return p


def new_spec(name: str, cfg: SceneConfig) -> Any:
    """Return an empty ``mujoco.MjSpec`` with the options every robocage scene uses.

    Radians, ``cfg.timestep``, the implicit-fast integrator, pyramidal cones, no automatic
    reset (NaN must reach the monitor as outcome "unstable", not be hidden by a silent
    reset), a 640 x 480 offscreen buffer.
    """
    s = mujoco.MjSpec()
    s.modelname = name
    s.compiler.degree = False
    s.option.timestep = cfg.timestep
    s.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    s.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    s.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    s.visual.global_.offwidth = 640
    s.visual.global_.offheight = 480
    return s


def build_scene(shape: Shape, robots_world: Any, config: SceneConfig | None = None,
                start_pose: Any = (0.0, 0.0, 0.0), course: Course | None = None) -> Scene:
    """Build and compile the transport scene.

    Parameters
    ----------
    shape : Shape
        Planar caging shape of the object with its metadata (``solid``, ``height``).
    robots_world : array_like, shape (k, 2)
        Start positions (m, world frame) of the robot centres.
    config : SceneConfig, optional
    start_pose : (x, y, theta)
        Start pose of the object (m, m, rad).
    course : Course, optional
        Default: `make_course` with the formation radius measured from
        ``robots_world`` around ``start_pose``.

    Returns
    -------
    Scene

    Raises
    ------
    InvalidParameterError
        Bad robot positions or sizes. SimulationError if MuJoCo refuses the model.
    """
    cfg = config or SceneConfig()
    pts = np.asarray(robots_world, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
        raise InvalidParameterError(f"robot positions must have shape (k, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise InvalidParameterError("robot positions contain NaN or infinite values")
    sx, sy, sth = (float(v) for v in start_pose)
    k = len(pts)
    r, h = cfg.robot_radius, cfg.robot_height
    if course is None:
        fr = float(np.max(np.hypot(pts[:, 0] - sx, pts[:, 1] - sy))) + r
        course = make_course(cfg, max(fr, shape.rho + 2 * r))
    solid = solid_of(shape)

    s = new_spec("robocage_transport", cfg)
    s.stat.center = [0.5 * (course.start[0] + course.goal[0]), 0.0, 0.0]
    s.stat.extent = max(4.0, course.goal_box[1] - course.start[0])

    tex = s.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                        rgb1=[0.82, 0.82, 0.80], rgb2=[0.70, 0.70, 0.68])
    mat = s.add_material(name="grid", texrepeat=[1, 1], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name

    wb = s.worldbody
    frictionless = dict(condim=1, friction=[0.0, 0.0, 0.0])
    extent = max(20.0, course.goal_box[1] + 5.0, course.half_width + 2.0)
    wb.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[extent, extent, 0.1],
                material="grid", contype=TERRAIN_BIT, conaffinity=TERRAIN_BIT, **frictionless)
    wb.add_light(name="sun", pos=[course.goal[0] / 2, 0, 8], dir=[0, 0, -1],
                 diffuse=[0.8, 0.8, 0.8], castshadow=False)
    _add_ridge(wb, course, dict(contype=TERRAIN_BIT, conaffinity=TERRAIN_BIT, **frictionless))
    gx0, gx1, gy0, gy1 = course.goal_box
    wb.add_geom(name="goal_region", type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[(gx0 + gx1) / 2, (gy0 + gy1) / 2, 0.001],
                size=[(gx1 - gx0) / 2, (gy1 - gy0) / 2, 0.001], rgba=[0.2, 0.8, 0.3, 0.35],
                contype=0, conaffinity=0, group=2)
    fr = course.formation_radius
    wb.add_geom(name="start_area", type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[course.start[0], course.start[1], 0.001], size=[fr, fr, 0.001],
                rgba=[0.3, 0.4, 0.9, 0.25], contype=0, conaffinity=0, group=2)
    for i, (ox, oy, orad) in enumerate(cfg.obstacles):
        wb.add_geom(name=f"obstacle{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    pos=[ox, oy, 0.5], size=[orad, 0.5, 0], rgba=[0.4, 0.4, 0.4, 1],
                    contype=TERRAIN_BIT | ROBOT_BIT, conaffinity=TERRAIN_BIT, **frictionless)
    wb.add_camera(name="overview", pos=[course.goal[0] / 2, -course.goal[0] * 0.9 - 3,
                                        course.goal[0] * 0.6 + 2],
                  quat=_look_quat(elev=0.55), mode=mujoco.mjtCamLight.mjCAMLIGHT_FIXED)

    # object ------------------------------------------------------------------------
    obj_bits = dict(contype=OBJECT_BIT, conaffinity=TERRAIN_BIT | ROBOT_BIT, **frictionless)
    ob, obj_pts, height, z0, r3d, m_obj = add_object(s, wb, shape, solid, cfg, (sx, sy, sth),
                                                       obj_bits)

    dist = max(3.0, 3.0 * course.formation_radius)
    ob.add_camera(name="follow", pos=[0.0, -dist, 0.6 * dist], quat=_look_quat(elev=0.54),
                  mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM)

    # robots --------------------------------------------------------------------------
    add_robots(s, pts, np.zeros(len(pts)), r, h, cfg, frictionless)

    try:
        model = s.compile()
        xml = s.to_xml()
    except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError with the compiler message
        raise SimulationError(f"MuJoCo could not compile the scene: {exc}") from None

    jid = lambda name: model.joint(name).id  # noqa: E731
    qadr = np.array([[model.jnt_qposadr[jid(f"robot{i}_{a}")] for a in "xyz"] for i in range(k)])
    vadr = np.array([[model.jnt_dofadr[jid(f"robot{i}_{a}")] for a in "xyz"] for i in range(k)])
    oj = jid("object")
    obody = model.body("object").id
    ogeoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] == obody])
    rgeoms = np.array([model.geom(f"robot{i}").id for i in range(k)])
    obj_pts.setflags(write=False)
    origin = pts.copy()
    origin.setflags(write=False)
    return Scene(model=model, xml=xml, shape=shape, solid=solid, object_height=height,
                 object_radius3d=r3d, object_mass=m_obj, object_rest_z=z0, course=course,
                 config=cfg, k=k, robot_origin=origin,
                 object_points=obj_pts, start_pose=(sx, sy, sth), robot_qadr=qadr,
                 robot_vadr=vadr, object_qadr=int(model.jnt_qposadr[oj]),
                 object_vadr=int(model.jnt_dofadr[oj]), object_body=int(obody),
                 robot_geoms=rgeoms, object_geoms=ogeoms)


def _add_ridge(body, course: Course, bits: dict) -> None:
    """Add the ridge: three static boxes whose top faces are the two slopes and the top.

    Box collisions are cheaper than a mesh. Each slope box is tilted about y by the
    slope; its top face runs exactly from the foot (z = 0) to the top edge (z = H) and the
    box extends below the ground, so the surface has no steps.
    """
    W, H, sl = course.half_width, course.ridge_height, course.slope
    thick = 0.1
    rgba = [0.62, 0.55, 0.45, 1]
    length = math.hypot(course.x1 - course.x0, H)  # along the slope
    ext = 0.5  # extension below the ground at the foot, along the slope
    for name, xa, sign in (("ridge_up", course.x0, 1.0), ("ridge_down", course.x3, -1.0)):
        # unit vector along the slope surface, going up from the foot
        u = np.array([sign * math.cos(sl), math.sin(sl)])
        nrm = np.array([-sign * math.sin(sl), math.cos(sl)])  # surface normal (x, z)
        a = np.array([xa, 0.0]) - ext * u  # lower end of the top face (below ground)
        b = np.array([xa, 0.0]) + length * u  # upper end: the top edge
        mid = 0.5 * (a + b) - thick * nrm
        ang = -sign * sl  # rotation about +y turning +x into u
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[float(mid[0]), 0.0, float(mid[1])],
                      quat=[math.cos(ang / 2), 0.0, math.sin(ang / 2), 0.0],
                      size=[0.5 * (length + ext), W, thick], rgba=rgba, **bits)
    top = max(course.x2 - course.x1, 1e-3)
    body.add_geom(name="ridge_top", type=mujoco.mjtGeom.mjGEOM_BOX,
                  pos=[0.5 * (course.x1 + course.x2), 0.0, H - thick],
                  size=[0.5 * top, W, thick], rgba=rgba, **bits)


def _look_quat(elev: float) -> list[float]:
    """Quaternion of a camera looking along +y, tilted down by ``elev`` rad."""
    # camera looks along its -z axis; rotate about x by (pi/2 - elev)
    a = math.pi / 2 - elev
    return [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]
