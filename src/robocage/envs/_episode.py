"""A steppable transport episode: the one place the environment touches the simulator.

`SteppedEpisode` wraps the simulator's steppable `robocage.sim.Episode`: the
same scene, virtual-leader path and outcome monitor as `robocage.sim.run_episode`,
but the caller's velocity commands drive the robots, one control period at a time. The
monitor runs at the same recording ticks (every ``record_dt`` = 16 ms), so an environment
episode ends for exactly the reasons a batch episode does.

The compiled MuJoCo model and the plan are built once per `SteppedEpisode` and
reused by every `SteppedEpisode.reset`.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..shapes import Shape

__all__ = ["EpisodeState", "SteppedEpisode", "make_spec", "plan_attr"]


def make_spec(shape_spec: str, robot_count: int | None = None, **kwargs: Any) -> Any:
    """An `robocage.sim.EpisodeSpec` (``shape_spec``, ``robot_count``, more fields)."""
    from ..sim import EpisodeSpec

    return EpisodeSpec(shape_spec=shape_spec, robot_count=robot_count, **kwargs)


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
        Reused if given; planned with `robocage.planner.plan` otherwise.
    config : robocage.sim.EpisodeConfig, optional
        Scene, control limits and monitor thresholds (default scenario ``ridge-v1``).
    shape : Shape, optional
        The planar shape, when the object is given as a shape rather than a spec string
        (``spec.shape_spec`` is then only its label).
    """

    def __init__(self, spec: Any, plan: Any = None, config: Any = None,
                 shape: Shape | None = None) -> None:
        from ..sim import Episode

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
        self.ep = ep = Episode(spec, plan, config)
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

    @property
    def data(self) -> Any:
        """The MuJoCo data of the current episode."""
        return self.ep.d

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

    def slots(self, t: float) -> np.ndarray:
        """Formation slots (m) at time ``t`` (s): the leader plus the planned offsets."""
        lx, ly = self.leader.position_xy(t)
        return self.slot_offsets + np.array([lx, ly])

    def __del__(self) -> None:
        d = getattr(self, "_tmpdir", None)
        if d:
            shutil.rmtree(d, ignore_errors=True)


