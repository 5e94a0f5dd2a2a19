"""A steppable transport episode: the one place the environment touches the simulator.

:class:`SteppedEpisode` builds the same scene, virtual-leader path and outcome monitor as
:func:`robocage.sim.run_episode`, but instead of running the built-in per-robot
controllers it applies the caller's velocity commands for one control period at a time.
The outcome checks are the episode's own monitor, run at the same recording ticks
(every ``record_dt`` = 16 ms), so an environment episode ends for exactly the reasons a
batch episode does.

The compiled MuJoCo model and the plan are built once per :class:`SteppedEpisode` and
reused by every :meth:`SteppedEpisode.reset`.

Two back ends, chosen once: the simulator's public steppable
:class:`robocage.sim.Episode` where it exists, else the batch episode's own stepping loop
driven period by period. Both run the same monitor at the same ticks.
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..shapes import Shape, transform_points

__all__ = ["EpisodeState", "SteppedEpisode", "stepped_episode", "make_spec", "plan_attr"]


def _steppable() -> Any:
    """The simulator's public steppable episode class, or None (older simulator)."""
    from .. import sim

    return getattr(sim, "Episode", None)


def _batch_module() -> Any:
    """The batch episode module, whose stepping loop the older back end drives.

    Looked up at run time (typed ``Any``): its private names exist only in simulators
    without the public steppable episode, where this back end is used.
    """
    import importlib

    return importlib.import_module("robocage.sim.episode")


def make_spec(shape_spec: str, robot_count: int | None = None, **kwargs: Any) -> Any:
    """An :class:`robocage.sim.EpisodeSpec` in the simulator's own field names."""
    from .. import sim

    EpisodeSpec: Any = sim.EpisodeSpec
    names = {f.name for f in fields(EpisodeSpec)}
    if "shape_spec" in names:
        return EpisodeSpec(shape_spec=shape_spec, robot_count=robot_count, **kwargs)
    return EpisodeSpec(object=shape_spec, robots=robot_count, **kwargs)


def plan_attr(obj: Any, *names: str) -> Any:
    """The first attribute of ``obj`` among ``names`` that is set (new names first)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for n in names:
            v = getattr(obj, n, None)
            if v is not None:
                return v
    return None


@dataclass(frozen=True)
class EpisodeState:
    """What the simulator reports after a control period (world frame, SI units).

    Attributes
    ----------
    t : float
        Simulated time (s).
    object_pose : ndarray, shape (3,)
        ``(x, y, theta)`` of the object reference point (m, m, rad).
    object_velocity : ndarray, shape (3,)
        ``(vx, vy, omega)`` (m/s, m/s, rad/s).
    robot_positions : ndarray, shape (k, 2)
        Robot centres (m).
    robot_velocities : ndarray, shape (k, 2)
        Planar robot velocities (m/s).
    leader : ndarray, shape (2,)
        The virtual leader (formation centre) at time ``t`` (m).
    """

    t: float
    object_pose: np.ndarray
    object_velocity: np.ndarray
    robot_positions: np.ndarray
    robot_velocities: np.ndarray
    leader: np.ndarray


class SteppedEpisode:
    """One transport episode advanced by external velocity commands.

    Parameters
    ----------
    spec : robocage.sim.EpisodeSpec
        Object, robot count and size, period and time limit (``noise`` is applied by the
        caller, not here).
    plan : robocage.planner.Plan, optional
        Reused if given; planned with :func:`robocage.planner.plan` otherwise.
    config : robocage.sim.EpisodeConfig, optional
        Scene, control limits and monitor thresholds (default scenario ``ridge-v1``).
    shape : Shape, optional
        The planar shape, when the object is given as a shape rather than a spec string
        (``spec.object`` is then only its label).
    """

    def __init__(self, spec: Any, plan: Any = None, config: Any = None,
                 shape: Shape | None = None) -> None:
        from dataclasses import replace

        from ..sim.control import LeaderPath, potential_field_path
        from ..sim.scene import build_scene

        batch = _batch_module()
        EpisodeConfig, _plan_for = batch.EpisodeConfig, batch._plan_for

        self.spec = spec
        self.config = cfg = config or EpisodeConfig()
        self.shape: Shape = spec.shape() if shape is None else shape
        scfg = cfg.scene
        if (scfg.robot_radius, scfg.robot_height) != (spec.robot_radius, spec.robot_height):
            scfg = replace(scfg, robot_radius=spec.robot_radius, robot_height=spec.robot_height)
        self.plan, self.plan_seconds = _plan_for(spec, self.shape, plan)
        self.offsets = np.asarray(plan_attr(self.plan, "robot_positions", "positions"), dtype=float)
        self.k = len(self.offsets)
        tol = plan_attr(self.plan, "eps_star", "tolerance")
        self.eps_star: float | None = None if tol is None else float(tol)
        self.scene = build_scene(self.shape, transform_points(self.offsets, (0.0, 0.0, 0.0)),
                                 scfg)
        self.model = self.scene.model
        self.dt = float(self.model.opt.timestep)
        ctl = cfg.control
        self.control = ctl
        course = self.scene.course
        waypoints = potential_field_path(course.start, course.goal, scfg.obstacles,
                                         clearance=course.formation_radius, step=ctl.path_step)
        self.leader = LeaderPath(waypoints, ctl.leader_speed, ctl.leader_accel, heading=0.0,
                                 t_start=ctl.start_delay)
        self.period_steps = max(1, int(round(spec.period / self.dt)))
        self.period = self.period_steps * self.dt
        self.rec_steps = max(1, int(round(cfg.record_dt / self.dt)))
        c, s = math.cos(self.leader.heading), math.sin(self.leader.heading)
        o = self.offsets
        self.slot_offsets = np.column_stack([c * o[:, 0] - s * o[:, 1],
                                             s * o[:, 0] + c * o[:, 1]])
        sc = self.scene
        self._qxy = np.asarray(sc.robot_qadr[:, :2])
        self._vxy = np.asarray(sc.robot_vadr[:, :2])
        self._origin = np.asarray(sc.robot_origin, dtype=float)
        m = self.model
        self._act = np.array([[m.actuator(f"robot{i}_v{a}").id for a in "xy"]
                              for i in range(self.k)])
        self._oq, self._ov = sc.object_qadr, sc.object_vadr
        self.loop: Any = None
        self.data: Any = None

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """A fresh episode: robots on the certified plan, object at pose (0, 0, 0)."""
        from ..sim.control import RobotControllers
        batch = _batch_module()
        _Certifier, _Loop = batch._Certifier, batch._Loop

        spec, cfg = self.spec, self.config
        self.data = self.scene.make_data()
        # the built-in controllers are not run; the monitor only reads their layout
        ctl = RobotControllers(self.offsets, spec.period, self.dt, cfg.control, 0.0, 0.0,
                               spec.seed)
        mon = cfg.monitor
        cert = _Certifier(self.shape, spec.robot_radius, cfg.certify, mon.cage_check_interval,
                          mon.max_cage_checks)
        self.loop = _Loop(self.scene, self.data, self.leader, ctl, self.offsets, self.eps_star,
                          cert, mon, spec, cfg.record_dt, None)
        # record tick 0 (the initial state), as run_episode does
        self.loop._record_and_check(0.0)
        self._next_rec = self.rec_steps

    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return self.loop.step * self.dt

    @property
    def outcome(self) -> str | None:
        """The monitor's outcome (``None`` while the episode runs)."""
        return self.loop.outcome

    @property
    def reason(self) -> str:
        """One line: why the episode ended (empty while it runs)."""
        return self.loop.reason

    # ------------------------------------------------------------------ stepping
    def step(self, velocities: np.ndarray) -> None:
        """Command planar velocities (m/s), shape ``(k, 2)``, for one control period.

        Physics runs on the model's step; the outcome monitor runs at every recording
        tick inside the period and stops the episode at the first outcome.
        """
        from ..sim._mj import mujoco

        loop = self.loop
        if loop is None:
            raise InvalidParameterError("call reset() before step()")
        if loop.outcome is not None:
            return
        d, m = self.data, self.model
        d.ctrl[self._act.ravel()] = np.asarray(velocities, dtype=float).ravel()
        end = loop.step + self.period_steps
        step = loop.step
        while step < end:
            nxt = min(end, self._next_rec)
            try:
                mujoco.mj_step(m, d, nxt - step)
            except Exception as exc:  # noqa: BLE001 - physics trouble is an outcome
                loop.step = nxt
                loop._stop("unstable", f"MuJoCo error: {type(exc).__name__}: {exc}")
                return
            step = loop.step = nxt
            if step == self._next_rec:
                self._next_rec += self.rec_steps
                if loop._record_and_check(step * self.dt):
                    return
                if step >= loop.max_steps:
                    loop._stop("timeout", f"max_time {self.spec.max_time:g} s reached")
                    return

    # ------------------------------------------------------------------ observing
    def state(self) -> EpisodeState:
        """The current state (copies; world frame)."""
        d = self.data
        q, v = d.qpos, d.qvel
        oq, ov = self._oq, self._ov
        w, x, y, z = q[oq + 3], q[oq + 4], q[oq + 5], q[oq + 6]
        theta = math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
        t = self.t
        return EpisodeState(
            t=t,
            object_pose=np.array([q[oq], q[oq + 1], theta]),
            object_velocity=np.array([v[ov], v[ov + 1], v[ov + 5]]),
            robot_positions=self._origin + q[self._qxy],
            robot_velocities=v[self._vxy],
            leader=np.array(self.leader.position_xy(t)),
        )

    def slots(self, t: float) -> np.ndarray:
        """Formation slots (m) at time ``t`` (s): the leader plus the planned offsets."""
        lx, ly = self.leader.position_xy(t)
        return self.slot_offsets + np.array([lx, ly])


class _ApiEpisode(SteppedEpisode):
    """:class:`SteppedEpisode` on the simulator's public :class:`robocage.sim.Episode`."""

    def __init__(self, spec: Any, plan: Any = None, config: Any = None,
                 shape: Shape | None = None) -> None:
        from dataclasses import replace

        episode_cls = _steppable()
        self._tmpdir: str | None = None
        if shape is not None:
            # the simulator takes shapes by specification: hand it the shape as a JSON file
            from .._json import dumps

            self._tmpdir = tempfile.mkdtemp(prefix="robocage-env-")
            path = os.path.join(self._tmpdir, "shape.json")
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(dumps(shape.to_json()))
            spec = replace(spec, shape_spec=path)
        self.spec = spec
        self.ep = ep = episode_cls(spec, plan, config)
        self.config = ep.config
        self.shape = ep.shape
        self.plan, self.plan_seconds = ep.plan, ep.plan_seconds
        self.offsets = np.asarray(ep.offsets, dtype=float)
        self.k = int(ep.k)
        self.eps_star = None if ep.eps_star is None else float(ep.eps_star)
        self.scene = ep.scene
        self.model = ep.scene.model
        self.dt = float(ep.dt)
        self.control = ep.config.control
        self.leader = ep.path
        self.period_steps = int(ep.period_steps)
        self.period = self.period_steps * self.dt
        c, s = math.cos(self.leader.heading), math.sin(self.leader.heading)
        o = self.offsets
        self.slot_offsets = np.column_stack([c * o[:, 0] - s * o[:, 1],
                                             s * o[:, 0] + c * o[:, 1]])
        self._obs: dict | None = None
        self.loop = None

    @property
    def data(self) -> Any:
        """The MuJoCo data of the current episode."""
        return self.ep.d

    @data.setter
    def data(self, value: Any) -> None:
        pass

    def reset(self) -> None:
        """A fresh episode: robots on the certified plan, object at pose (0, 0, 0)."""
        self._obs = self.ep.reset()

    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return float(self.ep.time)

    @property
    def outcome(self) -> str | None:
        """The monitor's outcome (``None`` while the episode runs)."""
        stop = self.ep.stop
        return None if stop is None else str(stop.outcome)

    @property
    def reason(self) -> str:
        """One line: why the episode ended (empty while it runs)."""
        stop = self.ep.stop
        return "" if stop is None else str(stop.reason)

    def step(self, velocities: np.ndarray) -> None:
        """Command planar velocities (m/s), shape ``(k, 2)``, for one control period."""
        if self.ep.stop is not None:
            return
        self._obs = self.ep.step(np.asarray(velocities, dtype=float).reshape(self.k, 2))

    def state(self) -> EpisodeState:
        """The current state (world frame)."""
        o = self._obs if self._obs is not None else self.ep.observe()
        ov = np.asarray(o["object_velocity"], dtype=float)
        t = float(o["t"])
        return EpisodeState(t=t, object_pose=np.asarray(o["object_pose"], dtype=float),
                            object_velocity=np.array([ov[0], ov[1], ov[-1]]),
                            robot_positions=np.asarray(o["robot_xy"], dtype=float),
                            robot_velocities=np.asarray(o["robot_velocity"], dtype=float),
                            leader=np.asarray(o["reference_xy"], dtype=float))

    def __del__(self) -> None:
        d = getattr(self, "_tmpdir", None)
        if d:
            import shutil

            shutil.rmtree(d, ignore_errors=True)



def stepped_episode(spec: Any, plan: Any = None, config: Any = None,
                    shape: Shape | None = None) -> SteppedEpisode:
    """A :class:`SteppedEpisode` on the best available simulator back end."""
    if _steppable() is not None:
        return _ApiEpisode(spec, plan, config, shape)
    return SteppedEpisode(spec, plan, config, shape)
