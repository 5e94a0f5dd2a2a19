"""Simulate the whole task of a `robocage.world.TaskPlan`: gather, close the cage, carry.

The references come from the task plan:

* **gather**: each robot follows its approach path (robots one at a time, at the plan's
  speed), waits at its standoff point, then all close in together to their slots;
  after a settling second the carry starts;
* **carry**: the object pose moves along the route (translations at ``speed``, turns in
  place at ``speed / R`` with ``R`` the footprint's radius, so its outermost point moves at
  ``speed``) and each robot's slot is the plan's robot position at that pose.

Each robot runs its own sampled controller (own period and clock phase, own noise), as in
`robocage.sim.control`: at each of its ticks it commands the constant velocity that
reaches its target one period later (bounded by ``max_speed``) and holds it. ``virtual``:
the target is its reference slot one period ahead plus a Gaussian control error.
``leader`` (the paper's scheme, during the carry): one robot (the first in the formation)
tracks its reference slot; each follower reads the leader's measured position (noise
``noise``) and aims at its offset from it, turned by the route's heading, with no
feed-forward, so it lags the moving leader by about speed x period.

Outcomes (the first that happens): ``delivered`` (the object frame's origin in the goal
region during the carry), ``escaped`` (planar: the object's origin leaves the robots'
convex hull after the cage closed; vertical: the object rises above the robots),
``robot-wall collision`` (a robot body in contact with a wall or obstacle deeper than 1 mm),
``tipped`` (the object tilts beyond 0.6 rad), ``jammed`` (the object moves less than 2 cm in
5 s of the carry while its reference moves, or is not delivered 10 s after the reference
ended), ``timeout``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ._mj import mujoco
from .result import rigid_fit_residuals
from .scene import SceneConfig
from .world_scene import WorldScene, build_world_scene

__all__ = ["TASK_OUTCOMES", "TaskEpisodeConfig", "TaskEpisodeResult", "TaskSim", "run_task_episode"]

TASK_OUTCOMES = ("delivered", "escaped", "robot-wall collision", "tipped", "jammed", "timeout")

#: Sampling interval (s) of the monitor and the recorded series.
_SAMPLE = 0.05
_SETTLE = 1.0
_TIP = 0.6
_JAM_WINDOW = 5.0
_JAM_MOVE = 0.02
_END_GRACE = 10.0


@dataclass(frozen=True)
class TaskEpisodeConfig:
    """Parameters of a task episode (SI units).

    Attributes
    ----------
    controller : str
        ``virtual`` or ``leader`` (for the carry; the gather is always ``virtual``).
    period : float
        Control period (s) of every robot.
    noise : float
        Control error (m, 1 sigma) of each target, and the leader's measurement noise.
    seed : int
    speed : float
        Carry speed (m/s) of the reference.
    max_speed : float
        Largest commanded robot speed (m/s).
    max_time : float or None
        Simulated time limit (s); default the planned duration plus 30 s.
    scene : SceneConfig
    """

    controller: str = "virtual"
    period: float = 0.064
    noise: float = 0.01
    seed: int = 0
    speed: float = 0.2
    max_speed: float = 0.6
    max_time: float | None = None
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        if self.controller not in ("virtual", "leader"):
            raise InvalidParameterError(f"controller must be virtual or leader, got {self.controller!r}")
        for name in ("period", "speed", "max_speed"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise InvalidParameterError(f"{name} must be > 0, got {v!r}")
        if not (self.noise >= 0 and math.isfinite(self.noise)):
            raise InvalidParameterError(f"noise must be >= 0, got {self.noise!r}")


@dataclass(frozen=True, eq=False)
class TaskEpisodeResult:
    """The simulated task.

    Attributes
    ----------
    outcome : str
        One of `TASK_OUTCOMES`.
    escape_kind : str or None
        ``planar`` or ``vertical`` when escaped.
    reason : str
    controller, period, noise, seed :
        As configured.
    gather_time : float or None
        Simulated time (s) at which the close-in ended.
    deliver_time : float or None
        Simulated time (s) from the start of the carry to delivery.
    path_length : float
        Length (m) of the object's path during the carry.
    gather_displacement : float
        Largest displacement (m) of the object from its start before the cage closed.
    min_wall_clearance : float
        Least gap (m) between a robot's disk and the walls, obstacles or floor edge.
    max_formation_error : float or None
        Largest robot residual (m) after the best rigid fit of the planned formation, over
        the carry; compare with ``eps_star_route`` (the least eps* along the route).
    eps_star_route : float or None
    sim_seconds, wall_seconds : float
    physics_seconds : float
        Wall time (s) spent inside ``mj_step`` (the rest is control, monitor and recording).
    times : ndarray, shape (T,)
    robot_xy : ndarray, shape (T, k, 2)
    object_pose : ndarray, shape (T, 3)
        The recorded series (every 0.05 s).
    """

    outcome: str
    escape_kind: str | None
    reason: str
    controller: str
    period: float
    noise: float
    seed: int
    gather_time: float | None
    deliver_time: float | None
    path_length: float
    gather_displacement: float
    min_wall_clearance: float
    max_formation_error: float | None
    eps_star_route: float | None
    sim_seconds: float
    wall_seconds: float
    physics_seconds: float
    times: np.ndarray = field(repr=False)
    robot_xy: np.ndarray = field(repr=False)
    object_pose: np.ndarray = field(repr=False)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_seconds / max(self.wall_seconds, 1e-9)

    def to_json(self) -> dict:
        """Plain JSON (metrics, without the series)."""
        return {"outcome": self.outcome, "escape_kind": self.escape_kind, "reason": self.reason,
                "controller": self.controller, "period": self.period, "noise": self.noise,
                "seed": self.seed, "gather_time": self.gather_time,
                "deliver_time": self.deliver_time, "path_length": self.path_length,
                "gather_displacement": self.gather_displacement,
                "min_wall_clearance": self.min_wall_clearance,
                "max_formation_error": self.max_formation_error,
                "eps_star_route": self.eps_star_route, "sim_seconds": self.sim_seconds,
                "wall_seconds": self.wall_seconds, "physics_seconds": self.physics_seconds,
                "real_time_factor": self.real_time_factor}


# references ------------------------------------------------------------------------------
def _polyline_at(wp: np.ndarray, s: float) -> np.ndarray:
    d = np.hypot(*np.diff(wp, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(d)])
    if s <= 0 or len(wp) == 1:
        return wp[0]
    if s >= cum[-1]:
        return wp[-1]
    i = int(np.searchsorted(cum, s, side="right")) - 1
    f = (s - cum[i]) / max(d[i], 1e-12)
    return wp[i] + f * (wp[i + 1] - wp[i])


class _References:
    """Reference slot of every robot at time t (module docstring)."""

    def __init__(self, task: Any, speed: float) -> None:
        g = task.gather
        self.k = len(g.slots)
        self.slots = np.asarray(g.slots)
        self.offs = np.asarray(g.standoffs)
        self.starts = np.asarray(g.starts)
        self.paths = {p.slot: p for p in g.paths}
        self.gather_speed = max((p.length / max(p.end_time - p.start_time, 1e-12) for p in g.paths
                                 if p.end_time > p.start_time), default=0.3)
        self.t_close0 = max((p.end_time for p in g.paths), default=0.0)
        self.t_close1 = self.t_close0 + g.close_time
        self.t_carry = self.t_close1 + _SETTLE
        self.pos = np.asarray(task.plan.robot_positions, dtype=float)
        route = task.route.poses
        R = task.route.footprint.radius
        seg = []
        for a, b in zip(route[:-1], route[1:]):
            dur = max(math.hypot(*(b[:2] - a[:2])), abs(b[2] - a[2]) * R) / speed
            seg.append(dur)
        self.route = np.asarray(route)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.t_end = self.t_carry + float(self.cum[-1])

    def pose(self, t: float) -> np.ndarray:
        tc = t - self.t_carry
        if tc <= 0 or len(self.route) == 1:
            return self.route[0]
        if tc >= self.cum[-1]:
            return self.route[-1]
        i = int(np.searchsorted(self.cum, tc, side="right")) - 1
        f = (tc - self.cum[i]) / max(self.cum[i + 1] - self.cum[i], 1e-12)
        return self.route[i] + f * (self.route[i + 1] - self.route[i])

    def carry_slots(self, t: float) -> np.ndarray:
        x, y, th = self.pose(t)
        c, s = math.cos(th), math.sin(th)
        return self.pos @ np.array([[c, s], [-s, c]]) + np.array([x, y])

    def slot(self, i: int, t: float) -> np.ndarray:
        if t >= self.t_carry:
            return self.carry_slots(t)[i]
        if t >= self.t_close1:
            return self.slots[i]
        if t >= self.t_close0:
            f = (t - self.t_close0) / max(self.t_close1 - self.t_close0, 1e-12)
            return self.offs[i] + f * (self.slots[i] - self.offs[i])
        p = self.paths.get(i)
        if p is None:
            return self.offs[i]
        if t <= p.start_time:
            return np.asarray(p.waypoints[0])
        return _polyline_at(np.asarray(p.waypoints), (t - p.start_time) * self.gather_speed)


def _hull_contains(points: np.ndarray, xy: np.ndarray) -> bool:
    """Whether ``xy`` lies in the convex hull of ``points`` (k, 2).

    It does iff no angular gap of the points seen from ``xy`` exceeds pi.
    """
    d = points - xy
    if np.any(np.hypot(d[:, 0], d[:, 1]) < 1e-12):
        return True
    a = np.sort(np.arctan2(d[:, 1], d[:, 0]))
    gaps = np.diff(np.concatenate([a, a[:1] + 2 * math.pi]))
    return bool(gaps.max() <= math.pi)


class TaskSim:
    """The task's physics with its monitor, stepped by whoever commands the robots.

    `run_task_episode` drives it with the built-in controllers; the environments of
    `robocage.envs.world_env` with the agents' actions. Robot ``i`` of the scene stands
    at the start assigned to slot ``i`` of the plan.

    Parameters
    ----------
    task : robocage.world.TaskPlan
        With ``status == "planned"``.
    config : TaskEpisodeConfig, optional
    """

    def __init__(self, task: Any, config: TaskEpisodeConfig | None = None) -> None:
        import shapely  # noqa: F401 - fail early when missing

        cfg = config or TaskEpisodeConfig()
        if task.status != "planned":
            raise InvalidParameterError(f"the task is not planned ({task.status}: {task.reason})")
        self._t_wall = time.perf_counter()
        self.task = task
        self.config = cfg
        self.world = task.world
        pl = task.plan
        self.r = pl.robot_radius
        scfg = cfg.scene
        if abs(scfg.robot_radius - self.r) > 1e-12:
            from dataclasses import replace

            scfg = replace(scfg, robot_radius=self.r)
        self.scene_config = scfg
        self.ref = _References(task, cfg.speed)
        self.k = self.ref.k
        self.scene: WorldScene = build_world_scene(self.world, pl.shape, self.ref.starts, scfg)
        self.model = self.scene.model
        self.data = self.scene.make_data()
        self.dt = float(self.model.opt.timestep)
        self.max_time = cfg.max_time if cfg.max_time is not None else self.ref.t_end + 30.0
        self.t = 0.0
        self.done = False
        self.outcome = "timeout"
        self.kind: str | None = None
        self.reason = f"not delivered in {self.max_time:.1f} s"
        self._deliver: float | None = None
        self._next_sample = 0.0
        self._start_xy = np.array(self.world.object_pose[:2])
        self._closed_t = self.ref.t_close0 + (task.gather.closed_at or 1.0) * (
            self.ref.t_close1 - self.ref.t_close0)
        self._times: list = []
        self._rxy: list = []
        self._opose: list = []
        self._gather_disp = 0.0
        self._min_clear = math.inf
        self._max_err = 0.0
        self._path_len = 0.0
        self._last_xy: np.ndarray | None = None
        self._jam: list[tuple[float, np.ndarray]] = []
        self._physics = 0.0
        self._ctrl_idx = np.arange(2 * self.k)
        self._vadr = np.array([[self.model.jnt_dofadr[self.model.joint(f"robot{i}_{a}").id] for a in "xy"]
                               for i in range(self.k)])

    def robot_xy(self) -> np.ndarray:
        """World positions (m) of the robot centres, shape ``(k, 2)``."""
        return self.scene.robot_xy(self.data)

    def robot_velocity(self) -> np.ndarray:
        """Planar velocities (m/s) of the robots, shape ``(k, 2)``."""
        return self.data.qvel[self._vadr].copy()

    def object_pose(self) -> np.ndarray:
        """Planar pose ``(x, y, theta)`` of the object frame."""
        return np.array(self.scene.object_pose(self.data))

    def step_to(self, t_target: float, commands: Any) -> bool:
        """Hold the velocity ``commands`` (k, 2) (m/s) until ``t_target`` (s) or an outcome.

        Returns whether the episode is over.
        """
        if self.done:
            return True
        self.data.ctrl[self._ctrl_idx] = np.asarray(commands, dtype=float).reshape(-1)
        t_target = min(float(t_target), self.max_time)
        while self.t < t_target - 1e-12 and not self.done:
            t_next = min(t_target, self._next_sample)
            n = max(1, int(round((t_next - self.t) / self.dt)))
            p0 = time.perf_counter()
            mujoco.mj_step(self.model, self.data, nstep=n)
            self._physics += time.perf_counter() - p0
            self.t += n * self.dt
            if self.t + 1e-12 >= self._next_sample:
                self._next_sample += _SAMPLE
                self._monitor()
        if not self.done and self.t >= self.max_time - 1e-12:
            self.done = True
        return self.done

    def _stop(self, outcome: str, reason: str, kind: str | None = None) -> None:
        self.done = True
        self.outcome, self.reason, self.kind = outcome, reason, kind

    def _monitor(self) -> None:  # noqa: PLR0911 - one exit per outcome
        import shapely

        t = self.t
        ref = self.ref
        world = self.world
        xy = self.robot_xy()
        pose = self.object_pose()
        self._times.append(t)
        self._rxy.append(xy.copy())
        self._opose.append(pose)
        if not np.all(np.isfinite(pose)):
            return self._stop("escaped", "the simulation became unstable")
        d = shapely.distance(shapely.points(xy), world.blocked) - self.r
        self._min_clear = min(self._min_clear, float(d.min()))
        if t < self._closed_t:
            self._gather_disp = max(self._gather_disp, float(np.hypot(*(pose[:2] - self._start_xy))))
        hits = self.scene.robot_wall_contacts(self.data)
        if hits:
            return self._stop("robot-wall collision", f"robot {hits[0][0]} hit a wall at t = {t:.2f} s")
        if self.scene.object_tilt(self.data) > _TIP:
            return self._stop("tipped", f"the object tilted beyond {_TIP} rad at t = {t:.2f} s")
        if t >= ref.t_close1:
            ground = float(world.terrain_height(pose[:2]))
            top = self.scene.object_rest_z + ground + self.scene_config.robot_height
            if self.scene.object_z(self.data) > top:
                return self._stop("escaped", f"the object rose above the robots at t = {t:.2f} s", "vertical")
            if not _hull_contains(xy, pose[:2]):
                return self._stop("escaped", f"the object left the robots' hull at t = {t:.2f} s", "planar")
        if t >= ref.t_carry:
            self._max_err = max(self._max_err, float(rigid_fit_residuals(ref.pos, xy).max()))
            if self._last_xy is not None:
                self._path_len += float(np.hypot(*(pose[:2] - self._last_xy)))
            self._last_xy = pose[:2].copy()
            if world.in_goal(pose[:2]):
                self._deliver = t - ref.t_carry
                return self._stop("delivered", "")
            self._jam.append((t, pose[:2].copy()))
            while self._jam and self._jam[0][0] < t - _JAM_WINDOW:
                self._jam.pop(0)
            moved = float(np.hypot(*(self._jam[-1][1] - self._jam[0][1])))
            if t - ref.t_carry > _JAM_WINDOW and t < ref.t_end and moved < _JAM_MOVE:
                return self._stop("jammed", f"the object did not move for {_JAM_WINDOW:g} s at t = {t:.2f} s")
            if t > ref.t_end + _END_GRACE:
                return self._stop("jammed", f"not delivered {_END_GRACE:g} s after the reference ended")
        return None

    def result(self) -> TaskEpisodeResult:
        """Return the episode so far as a `TaskEpisodeResult`."""
        t = self.t
        ref = self.ref
        cfg = self.config
        return TaskEpisodeResult(
            outcome=self.outcome, escape_kind=self.kind, reason=self.reason,
            controller=cfg.controller, period=cfg.period, noise=cfg.noise, seed=cfg.seed,
            gather_time=ref.t_close1 if t >= ref.t_close1 else None, deliver_time=self._deliver,
            path_length=self._path_len, gather_displacement=self._gather_disp,
            min_wall_clearance=self._min_clear,
            max_formation_error=self._max_err if t >= ref.t_carry else None,
            eps_star_route=None if self.task.certificate is None else self.task.certificate.eps_star_min,
            sim_seconds=t, wall_seconds=time.perf_counter() - self._t_wall,
            physics_seconds=self._physics, times=np.array(self._times),
            robot_xy=np.array(self._rxy), object_pose=np.array(self._opose))


def run_task_episode(task: Any, config: TaskEpisodeConfig | None = None) -> TaskEpisodeResult:
    """Simulate the gather and the carry of a planned task (module docstring).

    Parameters
    ----------
    task : robocage.world.TaskPlan
        With ``status == "planned"``.
    config : TaskEpisodeConfig, optional

    Raises
    ------
    InvalidParameterError
        The task is not planned.
    """
    cfg = config or TaskEpisodeConfig()
    sim = TaskSim(task, cfg)
    ref = sim.ref
    k = sim.k
    rng = np.random.default_rng(cfg.seed)
    rngs = [np.random.default_rng(s) for s in rng.integers(0, 2**63, size=k)]
    period = cfg.period
    next_tick = np.array([g.uniform(0, period) for g in rngs])
    cmd = np.zeros((k, 2))
    leader = 0
    while not sim.done:
        t = sim.t
        xy = sim.robot_xy()
        for i in np.nonzero(next_tick <= t + 1e-12)[0]:
            if cfg.controller == "leader" and t >= ref.t_carry and i != leader:
                lx = xy[leader] + rngs[i].normal(0, cfg.noise, 2)
                th = ref.pose(t)[2]
                c, s = math.cos(th), math.sin(th)
                target = lx + (ref.pos[i] - ref.pos[leader]) @ np.array([[c, s], [-s, c]])
            else:
                target = ref.slot(int(i), t + period) + rngs[i].normal(0, cfg.noise, 2)
            v = (target - xy[i]) / period
            sp = float(np.hypot(*v))
            if sp > cfg.max_speed:
                v *= cfg.max_speed / sp
            cmd[i] = v
            next_tick[i] += period
        sim.step_to(float(next_tick.min()), cmd)
    return sim.result()
