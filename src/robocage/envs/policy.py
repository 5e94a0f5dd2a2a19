"""``FormationPolicy``: the virtual-leader formation controller, computed from observations.

At every step each robot aims at its slot at the end of the control period (the
observation's ``slots``, the virtual leader one period ahead plus the robot's planned
position), commands the constant velocity that reaches it in one period, and bounds the
command like `robocage.sim.RobotControllers`: norm at most ``max_speed``, change per
step at most ``max_accel * period``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..shapes import check_positive

__all__ = ["FormationPolicy"]


class FormationPolicy:
    """Scripted policy for `robocage.envs.RidgeTransportEnv`.

    Parameters
    ----------
    period : float
        Control period (s) of the environment.
    max_speed : float
        Speed bound (m/s) of a command.
    max_accel : float
        Bound (m/s^2) on the change of a command per step.
    flat_robot_count : int, optional
        Number of robots when the environment's observation is the flat ``Box``.

    Examples
    --------
    >>> import numpy as np
    >>> pol = FormationPolicy(period=0.1, max_speed=0.6, max_accel=2.0)
    >>> obs = {"robot_positions": np.zeros((2, 2)), "slots": np.array([[0.01, 0], [0, -0.01]])}
    >>> pol(obs).round(3).tolist()
    [[0.1, 0.0], [0.0, -0.1]]
    """

    def __init__(self, period: float, max_speed: float, max_accel: float,
                 flat_robot_count: int | None = None) -> None:
        self.period = check_positive("period", period)
        self.max_speed = check_positive("max_speed", max_speed)
        self.max_accel = check_positive("max_accel", max_accel)
        self.flat_robot_count = flat_robot_count
        self._v: np.ndarray | None = None

    @classmethod
    def from_env(cls, env: Any) -> FormationPolicy:
        """Make the policy matching an environment's period and command limits."""
        base = getattr(env, "unwrapped", env)
        return cls(base.period, base.max_speed, base.max_accel,
                   flat_robot_count=base.k if getattr(base, "flat", False) else None)

    def reset(self) -> None:
        """Forget the previous command (call after the environment's reset)."""
        self._v = None

    def _split(self, obs: Any) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(obs, dict):
            return (np.asarray(obs["robot_positions"], dtype=float),
                    np.asarray(obs["slots"], dtype=float))
        k = self.flat_robot_count
        if k is None:
            raise InvalidParameterError("a flat observation needs flat_robot_count")
        o = np.asarray(obs, dtype=float).ravel()
        if o.size != 9 + 6 * k:
            raise InvalidParameterError(f"flat observation has {o.size} values, expected {9 + 6 * k}")
        rob = o[6:6 + 2 * k].reshape(k, 2)
        slots = o[6 + 6 * k - 2 * k:6 + 6 * k].reshape(k, 2)
        return rob, slots

    def __call__(self, obs: Any) -> np.ndarray:
        """Return the velocity commands (m/s), shape ``(k, 2)``, for observation ``obs``."""
        rob, slots = self._split(obs)
        v = (slots - rob) / self.period
        sp = np.hypot(v[:, 0], v[:, 1])
        v = v * np.minimum(1.0, self.max_speed / np.maximum(sp, 1e-300))[:, None]
        if self._v is None or self._v.shape != v.shape:
            self._v = np.zeros_like(v)
        dv = v - self._v
        n = np.hypot(dv[:, 0], dv[:, 1])
        lim = self.max_accel * self.period
        v = self._v + dv * np.minimum(1.0, lim / np.maximum(n, 1e-300))[:, None]
        self._v = v
        return v
