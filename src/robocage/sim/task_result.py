"""The configuration and the result of a whole-task episode (`robocage.sim.task_episode`).

``TASK_OUTCOMES`` are the outcomes in the order they are tested; the episode loop itself
is in `robocage.sim.task_episode`, which re-exports these names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidParameterError
from .scene import SceneConfig

__all__ = ["TASK_OUTCOMES", "TaskEpisodeConfig", "TaskEpisodeResult"]

TASK_OUTCOMES = ("delivered", "escaped", "robot-wall collision", "tipped", "jammed", "timeout")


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
    gather_schedule : str
        The plan's approach schedule that was executed, ``parallel`` or ``sequential``.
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
    setup_seconds : float
        Wall time (s) of building the scene (included in ``wall_seconds``).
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
    setup_seconds: float = 0.0
    gather_schedule: str = "sequential"

    @property
    def physics_share(self) -> float:
        """Share of the episode loop's wall time (setup excluded) spent inside ``mj_step``."""
        return self.physics_seconds / max(self.wall_seconds - self.setup_seconds, 1e-9)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_seconds / max(self.wall_seconds, 1e-9)

    def to_json(self) -> dict:
        """Plain JSON (metrics, without the series)."""
        return {"outcome": self.outcome, "escape_kind": self.escape_kind, "reason": self.reason,
                "controller": self.controller, "period": self.period, "noise": self.noise,
                "seed": self.seed, "gather_time": self.gather_time,
                "gather_schedule": self.gather_schedule,
                "deliver_time": self.deliver_time, "path_length": self.path_length,
                "gather_displacement": self.gather_displacement,
                "min_wall_clearance": self.min_wall_clearance,
                "max_formation_error": self.max_formation_error,
                "eps_star_route": self.eps_star_route, "sim_seconds": self.sim_seconds,
                "wall_seconds": self.wall_seconds, "physics_seconds": self.physics_seconds,
                "setup_seconds": self.setup_seconds, "physics_share": self.physics_share,
                "real_time_factor": self.real_time_factor}


# references ------------------------------------------------------------------------------
