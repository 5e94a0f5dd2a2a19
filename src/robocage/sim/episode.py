"""One transport episode: plan -> scene -> formation control -> outcome and metrics.

Outcomes (checked at every recording tick, every ``record_dt`` = 16 ms of simulated time):

``unstable``
    NaN/inf in the state, a MuJoCo bad-state warning, a velocity above
    ``MonitorConfig.max_velocity`` or a MuJoCo error. Reported, never raised.
``escaped``
    The object left the cage. Exact, cheap test: the convex hull of the object's whole
    horizontal projection is farther than the robot radius from the convex hull of the
    robot centres, so the object can translate away along the separating direction
    without touching a robot (it has escaped by definition). When the object's reference
    point is outside the robots' convex hull (a robot may still push it from behind), the
    certified caging test :func:`robocage.cspace.check_cage` decides (rate limited); its
    verdict ``escapes`` ends the episode as ``escaped``. A formation error above the
    plan's tolerance alone does not end it: the certified test is run (sparsely) and the
    instants where the cage was open are reported in ``cage_open_times``. An
    object lifted above the robots' top or tipped over (tilt > ``max_tilt``) has left the
    planar cage too (reason says which).
``jammed``
    A robot-object contact force above ``jam_force`` or a penetration above
    ``jam_depth`` sustained for ``jam_time``; or no progress (the object's position along
    the leader's path, taken at its nearest waypoint, did not advance by ``progress``
    metres within ``stall_time``).
``delivered``
    The leader has finished its path, the object reference point has been in the goal
    region for ``settle_time`` and the cage still holds (no escape by the exact test,
    and the certified test does not say ``escapes``; its verdict is reported).
``timeout``
    ``spec.max_time`` of simulated time elapsed first.

The planar tests use the horizontal projection of the object's pose (position of the
reference point, heading of the body x axis); on the 0.2 rad slopes this ignores the
object's tilt, which the result states in ``approximations``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, fields
from typing import Any, Callable

import numpy as np

from ..config import PAPER
from ..errors import InvalidInputError, InvalidParameterError
from ..shapes import Shape, check_nonnegative, check_positive, parse_shape, transform_points
from ._mj import mujoco
from .control import ControlConfig, LeaderPath, RobotControllers, potential_field_path
from .scene import Scene, SceneConfig, build_scene

__all__ = [
    "OUTCOMES",
    "EpisodeSpec",
    "MonitorConfig",
    "EpisodeConfig",
    "EpisodeResult",
    "run_episode",
    "rigid_fit_residuals",
]

OUTCOMES = ("delivered", "escaped", "jammed", "timeout", "unstable")


@dataclass(frozen=True)
class EpisodeSpec:
    """What to simulate; every field is a plain JSON value.

    Attributes
    ----------
    object : str
        Shape specification (``paper:a``, ``rect:1,0.6``, ...; see :func:`parse_shape`).
    robots : int or None
        Number of robots; ``None`` = the planner's least number.
    period : float
        Control period (s) of every robot (each with its own random phase).
    noise : float
        Standard deviation (m) of each robot's Gaussian position error per tick.
    seed : int
        Seeds phases and noise; same spec -> same outcome and metrics.
    robot_radius, robot_height : float
        Robot cylinder size (m).
    planar_mode : {"band", "projection"}
        Planar shape of a ball (see :func:`robocage.shapes.paper_object`).
    speed_noise : float
        Standard deviation (m/s) of additive noise on each velocity command.
    max_time : float
        Simulated time limit (s).
    """

    object: str
    robots: int | None = None
    period: float = 0.064
    noise: float = PAPER.control_noise
    seed: int = 0
    robot_radius: float = PAPER.robot_radius
    robot_height: float = PAPER.robot_height
    planar_mode: str = "band"
    speed_noise: float = 0.0
    max_time: float = 120.0

    def __post_init__(self) -> None:
        if not isinstance(self.object, str) or not self.object.strip():
            raise InvalidParameterError("object must be a non-empty shape specification string")
        if self.robots is not None:
            if isinstance(self.robots, bool) or not isinstance(self.robots, (int, np.integer)) \
                    or int(self.robots) < 2:
                raise InvalidParameterError(f"robots must be an integer >= 2 or None, got {self.robots!r}")
            object.__setattr__(self, "robots", int(self.robots))
        p = check_positive("period", self.period)
        if p < 0.002:
            raise InvalidParameterError(f"period must be >= 0.002 s (one physics step), got {p!r}")
        object.__setattr__(self, "period", p)
        object.__setattr__(self, "noise", check_nonnegative("noise", self.noise))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InvalidParameterError(f"seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "robot_radius", check_positive("robot_radius", self.robot_radius))
        object.__setattr__(self, "robot_height", check_positive("robot_height", self.robot_height))
        if self.planar_mode not in ("band", "projection"):
            raise InvalidParameterError(f"planar_mode must be 'band' or 'projection', got {self.planar_mode!r}")
        object.__setattr__(self, "speed_noise", check_nonnegative("speed_noise", self.speed_noise))
        object.__setattr__(self, "max_time", check_positive("max_time", self.max_time))

    def to_json(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_json(cls, data: dict) -> "EpisodeSpec":
        if not isinstance(data, dict):
            raise InvalidParameterError("episode spec JSON must be an object")
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise InvalidParameterError(f"unknown episode spec field(s): {', '.join(sorted(unknown))}")
        return cls(**data)

    def key(self) -> str:
        """A stable, file-name-safe string identifying this episode."""
        blob = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha1(blob.encode()).hexdigest()[:10]
        name = "".join(ch if ch.isalnum() else "_" for ch in self.object)[:24]
        k = "auto" if self.robots is None else str(self.robots)
        return f"{name}-k{k}-T{self.period:g}-n{self.noise:g}-s{self.seed}-{digest}"

    def shape(self) -> Shape:
        """The planar caging shape of :attr:`object`."""
        return parse_shape(self.object, mode=self.planar_mode, robot_height=self.robot_height)


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the outcome monitor (SI units)."""

    jam_force: float = 150.0
    jam_depth: float = 0.02
    jam_time: float = 0.5
    stall_time: float = 10.0
    progress: float = 0.02
    settle_time: float = 0.5
    max_velocity: float = 50.0
    max_tilt: float = 0.8
    cage_check_interval: float = 0.25
    max_cage_checks: int = 40
    open_check_interval: float = 1.0
    max_open_checks: int = 10

    def __post_init__(self) -> None:
        for f in fields(self):
            check_positive(f.name, getattr(self, f.name))

    def to_json(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything about an episode that is not in :class:`EpisodeSpec` (defaults = the
    standard scenario ``ridge-v1``)."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    record_dt: float = 0.016
    certify: bool = True
    scenario: str = "ridge-v1"

    def __post_init__(self) -> None:
        check_positive("record_dt", self.record_dt)

    def to_json(self) -> dict:
        return {"scene": self.scene.to_json(), "control": self.control.to_json(),
                "monitor": self.monitor.to_json(), "record_dt": self.record_dt,
                "certify": self.certify, "scenario": self.scenario}


def rigid_fit_residuals(planned: Any, actual: Any) -> np.ndarray:
    """Distance of each robot from the least-squares rigid placement of the plan.

    Parameters
    ----------
    planned : array_like, shape (k, 2)
        Planned positions (m) in the object frame.
    actual : array_like, shape (k, 2) or (T, k, 2)
        Robot positions (m) in the world.

    Returns
    -------
    ndarray, shape (k,) or (T, k)
        The residual (m) of each robot after the best rotation + translation of the
        planned formation (2-D Kabsch). Because the cage is invariant under rigid motions,
        ``max(residual) <= eps*`` means every robot is within the plan's tolerance of a
        rigidly placed planned formation, so the cage still holds.
    """
    P = np.asarray(planned, dtype=float)
    Q = np.asarray(actual, dtype=float)
    single = Q.ndim == 2
    if single:
        Q = Q[None]
    Pc = P - P.mean(axis=0)
    Qm = Q.mean(axis=1, keepdims=True)
    Qc = Q - Qm
    a = np.einsum("ki,tki->t", Pc, Qc)  # sum p.q
    b = np.einsum("k,tk->t", Pc[:, 0], Qc[:, :, 1]) - np.einsum("k,tk->t", Pc[:, 1], Qc[:, :, 0])
    th = np.arctan2(b, a)
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    fx = c * Pc[None, :, 0] - s * Pc[None, :, 1]
    fy = s * Pc[None, :, 0] + c * Pc[None, :, 1]
    res = np.hypot(Qc[:, :, 0] - fx, Qc[:, :, 1] - fy)
    return res[0] if single else res


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _downsample(n: int, limit: int) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def _finite_or_none(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    """The outcome, metrics and recorded time series of one episode.

    Series are sampled every ``record_dt`` seconds (T samples); arrays are read-only.

    Attributes
    ----------
    spec : EpisodeSpec
    outcome : str
        One of :data:`OUTCOMES`.
    success : bool
        ``outcome == "delivered"``.
    reason : str
        One line: why the episode ended.
    max_formation_error : float
        Largest rigid-fit residual (m) of any robot over the episode (see
        :func:`rigid_fit_residuals`), to compare with ``tolerance``.
    max_tracking_error : float
        Largest distance (m) of a robot from its formation slot behind the leader.
    tolerance : float or None
        The plan's eps* (m).
    sim_seconds, wall_seconds, realtime_factor : float
        Simulated time (s), wall time of the episode without planning (s), their ratio.
    time_to_goal : float or None
        First time (s) the object reference point entered the goal region.
    cage_verdict : str or None
        Last verdict of the certified caging test on an escape suspicion or at delivery
        (``caged``/``escapes``/``uncertain``); ``None`` if it never ran.
    cage_checks : int
        Number of certified tests run.
    cage_open_times : tuple of float
        Times (s) at which the formation error exceeded the plan's tolerance and the
        certified test found the cage open (``escapes``) although the object had not left
        (rate limited: at most ``MonitorConfig.max_open_checks`` checks).
    t : ndarray, shape (T,)
    robot_xy : ndarray, shape (T, k, 2)
    object_pose : ndarray, shape (T, 3)
        ``(x, y, theta)`` of the object reference point (m, m, rad).
    object_z : ndarray, shape (T,)
    leader_xy : ndarray, shape (T, 2)
    pairs : ndarray, shape (P, 2)
        Robot index pairs of :attr:`distances` (all pairs).
    distances : ndarray, shape (T, P)
        Inter-robot centre distances (m); row 0 is the initial formation.
    deviation : ndarray, shape (T, k)
        Rigid-fit residual (m) of each robot.
    tracking : ndarray, shape (T, k)
        Distance (m) of each robot from its formation slot.
    contact_force : ndarray, shape (T,)
        Largest robot-object normal contact force (N).
    qpos : ndarray, shape (T, nq)
        MuJoCo ``qpos`` (for replay and rendering).
    """

    spec: EpisodeSpec
    outcome: str
    success: bool
    reason: str
    max_formation_error: float
    max_tracking_error: float
    tolerance: float | None
    sim_seconds: float
    wall_seconds: float
    realtime_factor: float
    time_to_goal: float | None
    cage_verdict: str | None
    cage_checks: int
    cage_open_times: tuple
    plan_positions: np.ndarray
    plan_seconds: float
    course: dict
    t: np.ndarray = field(repr=False)
    robot_xy: np.ndarray = field(repr=False)
    object_pose: np.ndarray = field(repr=False)
    object_z: np.ndarray = field(repr=False)
    leader_xy: np.ndarray = field(repr=False)
    pairs: np.ndarray = field(repr=False)
    distances: np.ndarray = field(repr=False)
    deviation: np.ndarray = field(repr=False)
    tracking: np.ndarray = field(repr=False)
    contact_force: np.ndarray = field(repr=False)
    qpos: np.ndarray = field(repr=False)
    mjcf: str = field(repr=False)
    approximations: dict = field(repr=False, default_factory=dict)
    config: dict = field(repr=False, default_factory=dict)

    @property
    def robots(self) -> int:
        return int(self.plan_positions.shape[0])

    def to_json(self, series: bool = False, max_samples: int = 400) -> dict:
        """Summary fields (plain JSON types); with ``series`` also downsampled series."""
        s = self.spec
        out = {
            "outcome": self.outcome,
            "success": bool(self.success),
            "reason": self.reason,
            "object": s.object,
            "robots": self.robots,
            "period": s.period,
            "noise": s.noise,
            "speed_noise": s.speed_noise,
            "seed": s.seed,
            "robot_radius": s.robot_radius,
            "robot_height": s.robot_height,
            "planar_mode": s.planar_mode,
            "max_time": s.max_time,
            "key": s.key(),
            "max_formation_error": _finite_or_none(self.max_formation_error),
            "max_tracking_error": _finite_or_none(self.max_tracking_error),
            "tolerance": _finite_or_none(self.tolerance),
            "within_tolerance": (None if self.tolerance is None or not
                                 math.isfinite(self.max_formation_error)
                                 else bool(self.max_formation_error <= self.tolerance)),
            "sim_seconds": float(self.sim_seconds),
            "wall_seconds": float(self.wall_seconds),
            "realtime_factor": _finite_or_none(self.realtime_factor),
            "plan_seconds": float(self.plan_seconds),
            "time_to_goal": _finite_or_none(self.time_to_goal),
            "cage_verdict": self.cage_verdict,
            "cage_checks": int(self.cage_checks),
            "cage_open_times": [float(x) for x in self.cage_open_times],
            "plan_positions": self.plan_positions.tolist(),
            "max_contact_force": (float(np.nanmax(self.contact_force))
                                  if self.contact_force.size and
                                  np.isfinite(self.contact_force).any() else 0.0),
            "course": self.course,
            "approximations": dict(self.approximations),
            "scenario": self.config.get("scenario"),
        }
        if series:
            idx = _downsample(len(self.t), max_samples)
            clean = lambda a: np.where(np.isfinite(a), a, np.nan).tolist()  # noqa: E731
            out["series"] = {
                "t": self.t[idx].tolist(),
                "robot_xy": clean(self.robot_xy[idx]),
                "object_pose": clean(self.object_pose[idx]),
                "leader_xy": self.leader_xy[idx].tolist(),
                "pairs": self.pairs.tolist(),
                "distances": clean(self.distances[idx]),
                "deviation": clean(self.deviation[idx]),
                "tracking": clean(self.tracking[idx]),
            }
            out["series"] = json.loads(json.dumps(out["series"]).replace("NaN", "null"))
        return out

    # plots -------------------------------------------------------------------------
    def plot_distances(self, path=None, ax=None):
        """Inter-robot distances over time against their initial values (paper Figs. 10-13)."""
        from ..viz.sim import plot_distances

        return plot_distances(self, path=path, ax=ax)

    def plot_paths(self, path=None, ax=None):
        """Top view: course, object path, robot paths, start and end formations."""
        from ..viz.sim import plot_paths

        return plot_paths(self, path=path, ax=ax)

    def plot(self, path=None):
        """Both figures side by side."""
        from ..viz.sim import plot_episode

        return plot_episode(self, path=path)

    def animate(self, path, fps: int = 10, max_frames: int = 150) -> str:
        """Top-view animation (``.gif`` with Pillow, ``.mp4`` with imageio-ffmpeg)."""
        from ..viz.sim import animate_topview

        return animate_topview(self, path, fps=fps, max_frames=max_frames)

    def save(self, out_dir, figures: bool = True) -> dict:
        """Write ``trajectory.npz``, ``metrics.json``, ``scene.xml`` and (with
        ``figures``) ``distances.png`` and ``paths.png`` to ``out_dir``; return the paths."""
        d = os.fspath(out_dir)
        os.makedirs(d, exist_ok=True)
        paths = {}
        p = os.path.join(d, "trajectory.npz")
        np.savez_compressed(p, t=self.t, robot_xy=self.robot_xy, object_pose=self.object_pose,
                            object_z=self.object_z, leader_xy=self.leader_xy, pairs=self.pairs,
                            distances=self.distances, deviation=self.deviation,
                            tracking=self.tracking, contact_force=self.contact_force,
                            qpos=self.qpos, plan_positions=self.plan_positions)
        paths["trajectory"] = p
        p = os.path.join(d, "metrics.json")
        with open(p, "w", encoding="utf-8") as fh:
            json.dump({**self.to_json(), "spec": self.spec.to_json(), "config": self.config},
                      fh, indent=2, allow_nan=False)
        paths["metrics"] = p
        p = os.path.join(d, "scene.xml")
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(self.mjcf)
        paths["scene"] = p
        if figures:
            paths["distances_figure"] = self.plot_distances(os.path.join(d, "distances.png"))
            paths["paths_figure"] = self.plot_paths(os.path.join(d, "paths.png"))
        return paths


# ----------------------------------------------------------------------------- helpers


def _plan_for(spec: EpisodeSpec, shape: Shape, plan: Any):
    if plan is None:
        from ..planner import plan as make_plan

        t0 = time.perf_counter()
        pl = make_plan(shape, robot_radius=spec.robot_radius, robots=spec.robots)
        return pl, time.perf_counter() - t0
    for attr in ("positions", "robot_radius"):
        if not hasattr(plan, attr):
            raise InvalidInputError(f"plan has no {attr!r}: pass a robocage.planner.Plan")
    pos = np.asarray(plan.positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 2 or not np.all(np.isfinite(pos)):
        raise InvalidInputError(f"plan positions must be a finite (k, 2) array, got shape {pos.shape}")
    if spec.robots is not None and len(pos) != spec.robots:
        raise InvalidInputError(f"plan has {len(pos)} robots but the spec asks for {spec.robots}")
    if abs(float(plan.robot_radius) - spec.robot_radius) > 1e-9:
        raise InvalidInputError(f"plan robot radius {plan.robot_radius} differs from the spec's "
                                f"{spec.robot_radius}")
    ps = getattr(plan, "shape", None)
    if ps is not None and (abs(ps.area - shape.area) > 1e-6 * max(1.0, shape.area)
                           or abs(ps.rho - shape.rho) > 1e-6 * max(1.0, shape.rho)):
        raise InvalidInputError(f"plan is for shape {getattr(ps, 'name', '?')!r}, not {spec.object!r}")
    return plan, 0.0


class _Certifier:
    """Rate-limited calls of the certified caging test.

    Two budgets: ``escape`` checks (the object's reference point left the robots' hull, or
    the final delivery check) and ``open`` checks (the formation error exceeds the plan's
    tolerance while the object is still inside: is the cage open at that instant?).
    """

    def __init__(self, shape: Shape, robot_radius: float, enabled: bool, interval: float,
                 limit: int) -> None:
        self.shape, self.r = shape, robot_radius
        self.interval, self.limit = interval, limit
        self.last_t = {"escape": -math.inf, "open": -math.inf}
        self.counts = {"escape": 0, "open": 0}
        self.verdict: str | None = None
        self.open_times: list[float] = []
        self.max_shrink = 0.0
        self.fn: Callable | None = None
        self.note = "certified test not run"
        if enabled:
            try:
                from ..cspace import check_cage

                self.fn = check_cage
                self.note = "robocage.cspace.check_cage on the horizontal projection"
            except ImportError:
                self.note = "robocage.cspace unavailable: escapes decided by the exact hull test only"

    @property
    def count(self) -> int:
        return self.counts["escape"] + self.counts["open"]

    def due(self, t: float, interval: float | None = None, limit: int | None = None,
            kind: str = "escape") -> bool:
        iv = self.interval if interval is None else interval
        lim = self.limit if limit is None else limit
        return self.fn is not None and self.counts[kind] < lim and t - self.last_t[kind] >= iv

    def check(self, t: float, robots: np.ndarray, pose: tuple, kind: str = "escape") -> str | None:
        if self.fn is None:
            return None
        self.last_t[kind] = t
        self.counts[kind] += 1
        # soft contacts let a pushing robot overlap the object by ~1 mm, which the test
        # would reject; shrink the robots by the overlap (+0.1 mm): a cage proven for
        # smaller robots holds for the real ones
        c, sn = math.cos(pose[2]), math.sin(pose[2])
        rel = np.asarray(robots, dtype=float) - np.array(pose[:2])
        local = np.column_stack([c * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + c * rel[:, 1]])
        clearance = float(np.min(self.shape.signed_distance(local))) - self.r
        r_eff = self.r
        if clearance < 1e-4:
            r_eff = self.r + min(clearance, 0.0) - 1e-4
            self.max_shrink = max(self.max_shrink, self.r - r_eff)
        try:
            if r_eff <= 0:
                raise ValueError(f"robots overlap the object by {-clearance:.3g} m")
            res = self.fn(self.shape, robots, r_eff, pose=pose)
            verdict = str(getattr(res, "verdict", res))
        except Exception as exc:  # noqa: BLE001 - a failed certificate is "uncertain"
            verdict = "uncertain"
            self.note = f"certified test failed once: {type(exc).__name__}: {exc}"
        if kind == "escape":
            self.verdict = verdict
        return verdict


def _hull(points: np.ndarray):
    import shapely

    return shapely.convex_hull(shapely.multipoints(points))


def _separated(scene: Scene, data, robots: np.ndarray, r: float) -> bool:
    """Exact sufficient escape test (see the module docstring)."""
    import shapely

    hull_r = _hull(robots)
    if scene.object_radius3d is not None:
        c = data.xpos[scene.object_body]
        return bool(shapely.distance(shapely.points(c[0], c[1]), hull_r)
                    > scene.object_radius3d + r)
    pts = scene.object_points_world(data)[:, :2]
    return bool(shapely.distance(_hull(pts), hull_r) > r)


def _outside_hull(robots: np.ndarray, xy: tuple) -> bool:
    import shapely

    return not bool(shapely.contains_xy(_hull(robots), xy[0], xy[1]))



class _Loop:
    """The stepping loop of one episode (state kept in attributes; see run_episode)."""

    def __init__(self, scene: Scene, d, leader: LeaderPath, ctl: RobotControllers,
                 offsets: np.ndarray, tolerance: float | None, certifier: _Certifier,
                 mon: MonitorConfig, spec: EpisodeSpec, record_dt: float,
                 disturbance: Callable | None) -> None:
        m = scene.model
        self.scene, self.m, self.d = scene, m, d
        self.leader, self.ctl, self.certifier, self.mon = leader, ctl, certifier, mon
        self.spec = spec
        self.tolerance = tolerance
        self.disturbance = disturbance
        self.dt = float(m.opt.timestep)
        self.rec_steps = max(1, int(round(record_dt / self.dt)))
        self.max_steps = int(math.ceil(spec.max_time / self.dt))
        k = scene.k
        self.k = k
        # series buffers grow by doubling (max_time may be long, episodes usually end early)
        n_rec = min(self.max_steps // self.rec_steps + 2, 4096)
        self.T_t = np.full(n_rec, np.nan)
        self.T_rob = np.full((n_rec, k, 2), np.nan)
        self.T_obj = np.full((n_rec, 3), np.nan)
        self.T_z = np.full(n_rec, np.nan)
        self.T_lead = np.full((n_rec, 2), np.nan)
        self.T_force = np.full(n_rec, np.nan)
        self.T_qpos = np.full((n_rec, m.nq), np.nan)
        self.n = 0
        self.step = 0
        self.outcome: str | None = None
        self.reason = ""
        self.time_to_goal: float | None = None
        self.act_x = [m.actuator(f"robot{i}_vx").id for i in range(k)]
        self.act_y = [m.actuator(f"robot{i}_vy").id for i in range(k)]
        self.obj_geoms = frozenset(int(g) for g in scene.object_geoms)
        self.rob_geoms = frozenset(int(g) for g in scene.robot_geoms)
        self.qx = [int(a) for a in scene.robot_qadr[:, 0]]
        self.qy = [int(a) for a in scene.robot_qadr[:, 1]]
        self.qz = [int(a) for a in scene.robot_qadr[:, 2]]
        self.ox = [float(v) for v in scene.robot_origin[:, 0]]
        self.oy = [float(v) for v in scene.robot_origin[:, 1]]
        self.oq = scene.object_qadr
        P = np.asarray(offsets, dtype=float)
        pc = P - P.mean(axis=0)
        self.pcx = [float(v) for v in pc[:, 0]]
        self.pcy = [float(v) for v in pc[:, 1]]
        area2 = float(np.dot(P[:, 0], np.roll(P[:, 1], -1)) - np.dot(np.roll(P[:, 0], -1), P[:, 1]))
        self.orient = 1.0 if area2 >= 0 else -1.0
        self.check_tilt = scene.solid != "ball"
        self.goal = scene.course.goal
        self.in_goal_since: float | None = None
        self.jam_since: float | None = None
        self.waypoints = np.asarray(leader.waypoints)
        self.best_s = 0.0
        self.best_s_t = 0.0

    def _grow(self) -> None:
        for name in ("T_t", "T_rob", "T_obj", "T_z", "T_lead", "T_force", "T_qpos"):
            a = getattr(self, name)
            b = np.full((2 * len(a),) + a.shape[1:], np.nan)
            b[:len(a)] = a
            setattr(self, name, b)

    def _stop(self, outcome: str, reason: str) -> bool:
        self.outcome, self.reason = outcome, reason
        return True

    def run(self) -> None:
        m, d, ctl = self.m, self.d, self.ctl
        next_tick = ctl.next_tick
        ctrl = d.ctrl
        next_rec = 0
        step = 0
        k = self.k
        qx, qy, ox, oy = self.qx, self.qy, self.ox, self.oy
        dt = self.dt
        while True:
            nxt = min(min(next_tick), next_rec)
            if nxt > step:
                try:
                    mujoco.mj_step(m, d, nxt - step)
                except Exception as exc:  # noqa: BLE001 - physics trouble is an outcome
                    self.step = nxt
                    self._stop("unstable", f"MuJoCo error: {type(exc).__name__}: {exc}")
                    return
                step = nxt
            self.step = step
            t = step * dt
            q = d.qpos
            for i in range(k):
                if next_tick[i] == step:
                    x, y = ox[i] + q[qx[i]], oy[i] + q[qy[i]]
                    if not (math.isfinite(x) and math.isfinite(y)):
                        self._stop("unstable", f"NaN or inf in robot {i}'s position at t = {t:.3f} s")
                        return
                    v = ctl.tick(i, t, x, y, self.leader)
                    ctrl[self.act_x[i]] = v[0]
                    ctrl[self.act_y[i]] = v[1]
            if step == next_rec:
                next_rec += self.rec_steps
                if self._record_and_check(t):
                    return
                if step >= self.max_steps:
                    self._stop("timeout", f"max_time {self.spec.max_time:g} s reached")
                    return

    def _record_and_check(self, t: float) -> bool:
        """Record one sample and run the outcome checks; True when the episode ends."""
        m, d, scene, mon = self.m, self.d, self.scene, self.mon
        if self.disturbance is not None:
            self.disturbance(t, m, d)
        q = d.qpos
        ql = q.tolist()
        vl = d.qvel.tolist()
        # a NaN or inf anywhere makes the sum non-finite
        if not (math.isfinite(math.fsum(ql)) and math.isfinite(math.fsum(vl))):
            return self._stop("unstable", f"NaN or inf in the state at t = {t:.3f} s")
        if self.n % 16 == 0:  # NaN persists (no auto-reset), so a sparse check suffices
            warn = d.warning
            for w in _BAD_WARNINGS:
                if warn[w].number:
                    return self._stop("unstable", f"MuJoCo reported a bad state at t = {t:.3f} s")
        vmax = max(map(abs, vl))
        if vmax > mon.max_velocity:
            return self._stop("unstable", f"velocity blow-up ({vmax:.3g}) at t = {t:.3f} s")
        k = self.k
        rx = [self.ox[i] + ql[self.qx[i]] for i in range(k)]
        ry = [self.oy[i] + ql[self.qy[i]] for i in range(k)]
        oq = self.oq
        px, py = ql[oq], ql[oq + 1]
        qw, qi, qj, qk = ql[oq + 3], ql[oq + 4], ql[oq + 5], ql[oq + 6]
        pose = (px, py, math.atan2(2 * (qi * qj + qw * qk), 1 - 2 * (qj * qj + qk * qk)))
        lx, ly = self.leader.position_xy(t)
        n = self.n
        if n >= len(self.T_t):
            self._grow()
        self.T_t[n] = t
        self.T_rob[n, :, 0] = rx
        self.T_rob[n, :, 1] = ry
        self.T_obj[n] = pose
        self.T_z[n] = ql[oq + 2]
        self.T_lead[n] = (lx, ly)
        self.T_qpos[n] = q
        # robot-object contacts: largest normal force and penetration
        fmax, depth = 0.0, 0.0
        if d.ncon:
            con = d.contact
            og, rg = self.obj_geoms, self.rob_geoms
            for j, (g1, g2) in enumerate(con.geom.tolist()):
                if (g1 in og and g2 in rg) or (g2 in og and g1 in rg):
                    fmax = max(fmax, float(d.efc_force[con.efc_address[j]]))
                    depth = max(depth, -float(con.dist[j]))
        self.T_force[n] = fmax
        self.n = n + 1
        # out of the planar band: lifted above the robots (the body origin lies inside the
        # solid, so its lowest point can only be above the robots if the origin is) or tipped
        rtop = max(ql[a] for a in self.qz) + self.spec.robot_height
        if ql[self.oq + 2] > rtop:
            zmin = float(scene.object_points_world(d)[:, 2].min()) - (scene.object_radius3d or 0.0)
            if zmin > rtop:
                return self._stop("escaped", f"object lifted above the robots at t = {t:.3f} s")
        if self.check_tilt:
            nq2 = qw * qw + qi * qi + qj * qj + qk * qk
            tilt = math.acos(max(-1.0, min(1.0, (nq2 - 2 * (qi * qi + qj * qj)) / nq2)))
            if tilt > mon.max_tilt:
                return self._stop("escaped", f"object tipped over (tilt {tilt:.2f} rad) at t = {t:.3f} s")
        # formation error (rigid-fit residual, as rigid_fit_residuals)
        mx, my = sum(rx) / k, sum(ry) / k
        a_ = b_ = 0.0
        for i in range(k):
            qcx, qcy = rx[i] - mx, ry[i] - my
            a_ += self.pcx[i] * qcx + self.pcy[i] * qcy
            b_ += self.pcx[i] * qcy - self.pcy[i] * qcx
        nrm = math.hypot(a_, b_)
        c, s = (a_ / nrm, b_ / nrm) if nrm > 0 else (1.0, 0.0)
        dmax = 0.0
        for i in range(k):
            fx = c * self.pcx[i] - s * self.pcy[i]
            fy = s * self.pcx[i] + c * self.pcy[i]
            dmax = max(dmax, math.hypot(rx[i] - mx - fx, ry[i] - my - fy))
        # escape. The reference point lies in the object's projection; inside the robots'
        # polygon (plan order; every edge sees it on the same side) the hulls intersect.
        inside = True
        o = self.orient
        for i in range(k):
            j = (i + 1) % k
            if o * ((rx[j] - rx[i]) * (py - ry[i]) - (ry[j] - ry[i]) * (px - rx[i])) < 0:
                inside = False
                break
        outside = False
        if not inside:
            rob = np.column_stack([rx, ry])
            outside = _outside_hull(rob, pose)
            if outside and _separated(scene, d, rob, self.spec.robot_radius):
                verdict = self.certifier.check(t, rob, pose)
                return self._stop("escaped", f"object separated from the robots' hull at "
                                  f"t = {t:.3f} s (certified test: {verdict or 'not run'})")
        cert = self.certifier
        if outside and cert.due(t):
            # the reference point left the robots' hull: has the object left the cage?
            rob = np.column_stack([rx, ry])
            if cert.check(t, rob, pose) == "escapes":
                return self._stop("escaped", f"object outside the robots' hull and the certified "
                                  f"test says escapes at t = {t:.3f} s")
        elif (self.tolerance is not None and dmax > self.tolerance
              and cert.due(t, mon.open_check_interval, mon.max_open_checks, kind="open")):
            # not proven caged by the tolerance: is the cage open at this instant? (the
            # object has not left, so this is recorded, not an outcome)
            rob = np.column_stack([rx, ry])
            if cert.check(t, rob, pose, kind="open") == "escapes":
                cert.open_times.append(t)
        # jam: squeezing, or no progress towards the goal
        if fmax > mon.jam_force or depth > mon.jam_depth:
            if self.jam_since is None:
                self.jam_since = t
            elif t - self.jam_since >= mon.jam_time:
                return self._stop("jammed", f"robots squeeze the object (force {fmax:.0f} N, "
                                  f"depth {depth * 1000:.0f} mm) for {mon.jam_time:g} s at "
                                  f"t = {t:.3f} s")
        else:
            self.jam_since = None
        if n % 16 == 0:  # progress = arc length of the path point nearest to the object
            wp = self.waypoints
            j = int(np.argmin((wp[:, 0] - px) ** 2 + (wp[:, 1] - py) ** 2))
            s_obj = float(self.leader.s[j])
            if s_obj > self.best_s + mon.progress:
                self.best_s, self.best_s_t = s_obj, t
            elif t - self.best_s_t > mon.stall_time and t > self.leader.t_start + mon.stall_time:
                return self._stop("jammed", f"no progress along the path for {mon.stall_time:g} s "
                                  f"at t = {t:.3f} s")
        # delivery
        if scene.course.in_goal(pose):
            if self.time_to_goal is None:
                self.time_to_goal = t
            if self.in_goal_since is None:
                self.in_goal_since = t
            lead = self.leader
            if lead.finished(t) and t - max(self.in_goal_since, lead.t_end) >= mon.settle_time:
                rob = np.column_stack([rx, ry])
                verdict = self.certifier.check(t, rob, pose)
                if verdict == "escapes":
                    return self._stop("escaped", f"certified test: escapes in the goal at t = {t:.3f} s")
                return self._stop("delivered", f"object in the goal region and still caged at "
                                  f"t = {t:.3f} s (certified test: {verdict or 'not run'})")
        else:
            self.in_goal_since = None
        return False


_BAD_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                 mujoco.mjtWarning.mjWARN_BADQPOS)


# ----------------------------------------------------------------------------- episode


def run_episode(spec: EpisodeSpec, plan: Any = None, *, config: EpisodeConfig | None = None,
                disturbance: Callable[[float, Any, Any], None] | None = None) -> EpisodeResult:
    """Simulate one transport episode.

    Parameters
    ----------
    spec : EpisodeSpec
    plan : robocage.planner.Plan, optional
        Reused if given (its robot count and radius must match ``spec``); computed with
        :func:`robocage.planner.plan` otherwise.
    config : EpisodeConfig, optional
        Scene, controller and monitor parameters (default scenario ``ridge-v1``).
    disturbance : callable ``(t, model, data)``, optional
        Called at every recording tick before the checks; may change ``data`` (used to
        inject faults in tests).

    Returns
    -------
    EpisodeResult
        Physics trouble is the outcome ``unstable``, never an exception.

    Raises
    ------
    InvalidInputError
        Bad spec, shape or plan (typed errors from :mod:`robocage.errors`).
    """
    if not isinstance(spec, EpisodeSpec):
        raise InvalidInputError(f"spec must be an EpisodeSpec, got {type(spec).__name__}")
    cfg = config or EpisodeConfig()
    if not isinstance(cfg, EpisodeConfig):
        raise InvalidInputError(f"config must be an EpisodeConfig, got {type(cfg).__name__}")
    shape = spec.shape()
    scfg = cfg.scene
    if (scfg.robot_radius, scfg.robot_height) != (spec.robot_radius, spec.robot_height):
        from dataclasses import replace

        scfg = replace(scfg, robot_radius=spec.robot_radius, robot_height=spec.robot_height)
    pl, plan_seconds = _plan_for(spec, shape, plan)
    offsets = np.asarray(pl.positions, dtype=float)
    k = len(offsets)
    tolerance = getattr(pl, "tolerance", None)
    tolerance = None if tolerance is None else float(tolerance)

    wall0 = time.perf_counter()
    start_pose = (0.0, 0.0, 0.0)
    robots0 = transform_points(offsets, start_pose)
    scene = build_scene(shape, robots0, scfg, start_pose=start_pose)
    course = scene.course
    m = scene.model
    d = scene.make_data()
    dt = float(m.opt.timestep)
    ctl = cfg.control
    waypoints = potential_field_path(course.start, course.goal, scfg.obstacles,
                                     clearance=course.formation_radius, step=ctl.path_step)
    leader = LeaderPath(waypoints, ctl.leader_speed, ctl.leader_accel, heading=start_pose[2],
                        t_start=ctl.start_delay)
    periods: Any = spec.period
    if ctl.periods is not None:
        if len(ctl.periods) != k:
            raise InvalidParameterError(f"control periods list {len(ctl.periods)} values for {k} robots")
        periods = np.asarray(ctl.periods)
    robots_ctl = RobotControllers(offsets, periods, dt, ctl, spec.noise, spec.speed_noise,
                                  spec.seed)
    mon = cfg.monitor
    certifier = _Certifier(shape, spec.robot_radius, cfg.certify, mon.cage_check_interval,
                           mon.max_cage_checks)
    loop = _Loop(scene, d, leader, robots_ctl, offsets, tolerance, certifier, mon, spec,
                 cfg.record_dt, disturbance)
    loop.run()
    wall = time.perf_counter() - wall0
    n = loop.n
    sim_t = loop.step * dt
    sl = slice(0, n)
    ii, jj = np.triu_indices(k, 1)
    pairs = np.column_stack([ii, jj])
    rob_s = loop.T_rob[sl]
    dist = np.hypot(rob_s[:, ii, 0] - rob_s[:, jj, 0], rob_s[:, ii, 1] - rob_s[:, jj, 1])
    with np.errstate(invalid="ignore"):
        dev_s = rigid_fit_residuals(offsets, rob_s) if n else np.zeros((0, k))
        slots = loop.T_lead[sl][:, None, :] + robots_ctl.slot_offsets(leader.heading)[None]
        trk_s = np.hypot(*(rob_s - slots).transpose(2, 0, 1)) if n else np.zeros((0, k))
    max_dev = float(np.nanmax(dev_s)) if np.isfinite(dev_s).any() else math.nan
    max_trk = float(np.nanmax(trk_s)) if np.isfinite(trk_s).any() else math.nan
    approx = {
        "planar_test": "horizontal projection of the object pose (tilt on slopes ignored)",
        "escape_test": "exact: convex hulls of object projection and robot centres farther "
                       "apart than the robot radius",
        "certified_test": certifier.note,
        "certified_radius_shrink": (f"robot radius reduced by up to {certifier.max_shrink * 1000:.2f} mm "
                                    "in the certified test (soft-contact overlap)"
                                    if certifier.max_shrink > 0 else "none"),
        "formation_error": "rigid-fit (Kabsch) residual of robots vs the planned formation",
        "ball_radius_3d": scene.object_radius3d,
        "planar_shape": f"{shape.name} ({getattr(shape, 'planar_mode', '')})",
        "tick_grid": f"ticks and phases rounded to the {dt * 1000:g} ms physics step",
    }
    outcome, reason, time_to_goal = loop.outcome, loop.reason, loop.time_to_goal
    return EpisodeResult(
        spec=spec, outcome=outcome or "timeout", success=outcome == "delivered", reason=reason,
        max_formation_error=max_dev, max_tracking_error=max_trk, tolerance=tolerance,
        sim_seconds=sim_t, wall_seconds=wall,
        realtime_factor=sim_t / wall if wall > 0 else math.inf,
        time_to_goal=time_to_goal, cage_verdict=certifier.verdict, cage_checks=certifier.count,
        cage_open_times=tuple(certifier.open_times),
        plan_positions=_ro(offsets.copy()), plan_seconds=plan_seconds,
        course=course.to_json(), t=_ro(loop.T_t[sl]), robot_xy=_ro(rob_s),
        object_pose=_ro(loop.T_obj[sl]), object_z=_ro(loop.T_z[sl]),
        leader_xy=_ro(loop.T_lead[sl]), pairs=_ro(pairs), distances=_ro(dist),
        deviation=_ro(dev_s), tracking=_ro(trk_s), contact_force=_ro(loop.T_force[sl]),
        qpos=_ro(loop.T_qpos[sl]), mjcf=scene.xml, approximations=approx, config=cfg.to_json(),
    )
