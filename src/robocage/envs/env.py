"""``RidgeTransportEnv``: the caging transport over the ridge as a Gymnasium environment.

The scene, the virtual leader's path and the outcome monitor are those of
`robocage.sim.run_episode` (scenario ``ridge-v1``); the agent replaces the robots'
formation controllers. One `step` applies one planar velocity
command per robot for one control period (``period`` seconds, all robots together).

Observation (``Dict``; with ``flat=True`` the same values concatenated in this order into
one ``Box`` of length ``9 + 6 k``), world frame, metres, radians, seconds:

=====================  =========  ==========================================================
key                    shape      meaning
=====================  =========  ==========================================================
``object_pose``        (3,)       ``x, y, theta`` of the object reference point
``object_velocity``    (3,)       ``vx, vy, omega``
``robot_positions``    (k, 2)     robot centres
``robot_velocities``   (k, 2)     planar robot velocities
``slots``              (k, 2)     formation slots at the END of this control period: the
                                  virtual leader one period ahead plus the certified plan's
                                  robot positions (the target the built-in controller aims at)
``goal``               (2,)       centre of the goal region
``time``               (1,)       simulated time
=====================  =========  ==========================================================

Action: ``Box(-max_speed, max_speed, (k, 2))``, velocity commands (m/s). Each command is
bounded like the built-in controller's: its norm is clipped to ``max_speed`` and its change
from the previous command to ``max_accel * period``. With ``noise > 0`` each command first gets
Gaussian noise of standard deviation ``noise / period`` (m/s) per component (a position error
of ``noise`` metres after one period: the controllers' control error), then the bounds.

Reward per step (`RewardWeights`)::

    progress * (d_goal_before - d_goal_after)                   # metres towards the goal
  - formation * (formation_error / eps_star) ** 2 * period      # deviation, in units of eps*
  + delivered        if the outcome is delivered
  + failure          if the outcome is escaped, jammed or unstable (failure < 0)

``d_goal`` is the distance (m) from the object reference point to the goal centre;
``formation_error`` is the largest rigid-fit residual (m) of a robot against the planned
formation (`robocage.sim.rigid_fit_residuals`).

Termination: the monitor's outcome ``delivered``, ``escaped``, ``jammed`` or ``unstable``.
Truncation: ``max_time`` reached (outcome ``timeout``). ``info``: ``outcome`` (``None`` while
running), ``reason``, ``formation_error`` (m), ``eps_star`` (m), ``time`` (s).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import PAPER
from ..errors import InvalidParameterError, SimulationError

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - the rl extra
    from ..errors import MissingDependencyError

    raise MissingDependencyError("robocage.envs needs gymnasium: pip install 'robocage[rl]'") from exc

__all__ = ["RewardWeights", "EnvOptions", "RidgeTransportEnv", "OBSERVATION_KEYS"]

#: keys of the Dict observation, in the order of the flat layout
OBSERVATION_KEYS = ("object_pose", "object_velocity", "robot_positions", "robot_velocities",
                    "slots", "goal", "time")

_FAILURES = ("escaped", "jammed", "unstable")


def _action_array(action: Any, k: int) -> np.ndarray:
    """Return ``action`` as a ``(k, 2)`` float array (m/s), or a typed error naming that shape.

    A flat ``(2k,)`` action (robot after robot) is accepted too.
    """
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"action must be a numeric array of shape ({k}, 2) (m/s, "
                                    f"one [vx, vy] per robot), got {type(action).__name__}") \
            from None
    if a.shape == (2 * k,):
        a = a.reshape(k, 2)
    if a.shape != (k, 2):
        raise InvalidParameterError(f"action must have shape ({k}, 2) (m/s, one [vx, vy] per "
                                    f"robot), got shape {a.shape}")
    return a


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the module docstring).

    Attributes
    ----------
    progress : float
        Per metre of progress towards the goal centre.
    formation : float
        Per second spent at a formation error equal to eps* (quadratic in the error).
    delivered : float
        Terminal bonus on delivery.
    failure : float
        Terminal term on escaped, jammed or unstable (negative).
    """

    progress: float = 1.0
    formation: float = 0.1
    delivered: float = 10.0
    failure: float = -10.0


@dataclass(frozen=True)
class EnvOptions:
    """Less common settings of `RidgeTransportEnv`.

    Attributes
    ----------
    render_size : (int, int)
        ``(width, height)`` of ``rgb_array`` frames (pixels).
    flat : bool
        One flat ``Box`` observation instead of the ``Dict``.
    reward_weights : RewardWeights
    plan : robocage.planner.Plan or None
        A plan to use instead of planning (must match the object and robot size).
    """

    render_size: tuple[int, int] = (960, 540)
    flat: bool = False
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    plan: Any = None

    def __post_init__(self) -> None:
        try:
            w, h = (int(v) for v in self.render_size)
        except (TypeError, ValueError):
            raise InvalidParameterError(f"render_size must be (width, height), got "
                                        f"{self.render_size!r}") from None
        if not (16 <= w <= 4096 and 16 <= h <= 4096):
            raise InvalidParameterError(f"render_size must be within 16..4096 pixels, got {w}x{h}")
        object.__setattr__(self, "render_size", (w, h))
        if not isinstance(self.reward_weights, RewardWeights):
            raise InvalidParameterError("reward_weights must be a RewardWeights")


def available_render_modes() -> list[str]:
    """``["rgb_array", "human"]``, without ``human`` on a Linux machine with no display."""
    import os
    import sys

    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return ["rgb_array"] if headless else ["rgb_array", "human"]


class RidgeTransportEnv(gym.Env):
    """Cooperative caging transport of an object over a ridge by k robots.

    Parameters
    ----------
    object : str or Shape
        Anything `robocage.shapes.parse_shape` takes (``"paper:b"``,
        ``"rect:1,0.6"``, a polygon spec, a shape or mesh file, a shapely polygon, a
        `Shape`); default ``"paper:b"``. A mesh given by its file is
        simulated as the real mesh; a shape object as its planar shape extruded.
    robot_count : int, optional
        Number of robots; default the planner's least certified number.
    period : float
        Control period (s): the duration of one step.
    noise : float
        Control error (m, 1 sigma) added to every command (see the module docstring).
    robot_radius : float
        Robot radius (m).
    max_time : float
        Simulated time limit (s); reaching it truncates the episode.
    render_mode : {None, "rgb_array", "human"}
    options : EnvOptions, optional
        Frame size, flat observation, reward weights, a precomputed plan.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 16}

    def __init__(self, object: Any = "paper:b", robot_count: int | None = None,
                 period: float = 0.064, noise: float = 0.0,
                 robot_radius: float = PAPER.robot_radius, max_time: float = 60.0,
                 render_mode: str | None = None, options: EnvOptions | None = None) -> None:
        from ._episode import SteppedEpisode, make_spec

        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InvalidParameterError(f"render_mode must be None, 'rgb_array' or 'human', "
                                        f"got {render_mode!r}")
        from ..shapes import parse_shape

        opt = options or EnvOptions()
        if not isinstance(opt, EnvOptions):
            raise InvalidParameterError(f"options must be an EnvOptions, got {type(opt).__name__}")
        shape = parse_shape(object)
        label = object if isinstance(object, str) else shape.name
        self.spec_episode = make_spec(label, robot_count, period=period, noise=noise,
                                      robot_radius=robot_radius, max_time=max_time)
        self.sim = SteppedEpisode(self.spec_episode, plan=opt.plan,
                                  shape=None if isinstance(object, str) else shape)
        self.k = k = self.sim.k
        self.period = self.sim.period
        self.noise = float(noise)
        self.max_time = float(max_time)
        self.eps_star = self.sim.eps_star
        self.weights = opt.reward_weights
        self.render_mode = render_mode
        self.render_size = (int(opt.render_size[0]), int(opt.render_size[1]))
        self.flat = bool(opt.flat)
        ctl = self.sim.control
        self.max_speed = float(ctl.max_speed)
        self.max_accel = float(ctl.max_accel)
        self.goal = np.array(self.sim.scene.course.goal, dtype=float)
        self.goal_box = tuple(float(v) for v in self.sim.scene.course.goal_box)
        self.robot_positions_planned = self.sim.offsets.copy()
        pc = self.sim.offsets - self.sim.offsets.mean(axis=0)
        self._pc = [complex(x, y) for x, y in pc.tolist()]
        inf = np.inf
        box = lambda *shape: spaces.Box(-inf, inf, shape=shape, dtype=np.float64)  # noqa: E731
        self._dict_space = spaces.Dict({
            "object_pose": box(3), "object_velocity": box(3), "robot_positions": box(k, 2),
            "robot_velocities": box(k, 2), "slots": box(k, 2), "goal": box(2),
            "time": spaces.Box(0.0, inf, shape=(1,), dtype=np.float64)})
        self.observation_space = box(9 + 6 * k) if self.flat else self._dict_space
        self.action_space = spaces.Box(-self.max_speed, self.max_speed, shape=(k, 2),
                                       dtype=np.float32)
        self._v = np.zeros((k, 2))
        self._d_goal = 0.0
        self._renderer: Any = None
        self._viewer: Any = None
        self._vdata: Any = None
        self._wall0: float | None = None
        # rendering plays in real time: one frame per control period
        # and ``human`` is offered only where a viewer window can open (what check_env tries)
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.period)),
                         "render_modes": available_render_modes()}
        self._started = False
        self._ended = False

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Place the robots on the certified plan around the object at pose (0, 0, 0).

        ``seed`` seeds the control noise; ``options`` is accepted for the Gymnasium API and
        must be empty.
        """
        super().reset(seed=seed)
        if options:
            raise InvalidParameterError(f"reset takes no options, got {sorted(options)}")
        self.sim.reset()
        self._v = np.zeros((self.k, 2))
        st = self.sim.state()
        self._d_goal = float(math.hypot(st.object_pose[0] - self.goal[0],
                                        st.object_pose[1] - self.goal[1]))
        self._started = True
        self._ended = False
        obs = self._observe(st)
        info = self._info(st)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: Any):
        """Apply the velocity commands ``action`` (m/s, shape (k, 2)) for one period."""
        if not self._started:
            raise InvalidParameterError("call reset() before step()")
        if self._ended or self.sim.outcome is not None:
            raise InvalidParameterError("the episode has ended: call reset()")
        a = _action_array(action, self.k)
        if not np.all(np.isfinite(a)):
            raise InvalidParameterError("action contains NaN or infinite values")
        if self.noise > 0:  # the control error, before the bounds (as the controllers do)
            a = a + self.np_random.normal(0.0, self.noise / self.period, size=a.shape)
        v = self._v = self._bound(a)
        self.sim.step(v)
        st = self.sim.state()
        outcome = self.sim.outcome
        d_goal = float(math.hypot(st.object_pose[0] - self.goal[0],
                                  st.object_pose[1] - self.goal[1]))
        if not math.isfinite(d_goal):
            d_goal = self._d_goal
        w = self.weights
        err = self._formation_error(st.robot_positions)
        reward = w.progress * (self._d_goal - d_goal)
        if self.eps_star and math.isfinite(err):
            reward -= w.formation * (err / self.eps_star) ** 2 * self.period
        self._d_goal = d_goal
        truncated = outcome == "timeout" or (outcome is None and st.t >= self.max_time - 1e-12)
        terminated = outcome is not None and outcome != "timeout"
        self._ended = terminated or truncated
        if outcome == "delivered":
            reward += w.delivered
        elif outcome in _FAILURES:
            reward += w.failure
        obs = self._observe(st)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), bool(terminated), bool(truncated), self._info(st, err)

    def render(self):
        """Return an RGB frame (``rgb_array``) or update the passive viewer (``human``)."""
        if self.render_mode is None:
            return None
        if not self._started:
            raise InvalidParameterError("call reset() before render()")
        if self.render_mode == "human":
            return self._render_human()
        from ..sim.render import FrameRenderer

        if self._renderer is None:
            w, h = self.render_size
            self._renderer = FrameRenderer(self.sim.model, w, h)
        return self._renderer.render(self.sim.data, camera="follow",
                                     robots_xy=self.sim.state().robot_positions)

    def close(self) -> None:
        """Release the renderer and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # ------------------------------------------------------------------ helpers
    @property
    def outcome(self) -> str | None:
        """The monitor's outcome of the current episode (``None`` while it runs)."""
        return self.sim.outcome

    def _bound(self, a: np.ndarray) -> np.ndarray:
        """Clip each command's norm to max_speed and its change to max_accel * period."""
        vmax, lim = self.max_speed, self.max_accel * self.period
        out = np.empty((self.k, 2))
        prev = self._v.tolist()
        for i, (vx, vy) in enumerate(a.tolist()):  # k is small: plain floats are faster
            sp = math.hypot(vx, vy)
            if sp > vmax:
                vx, vy = vx * vmax / sp, vy * vmax / sp
            px, py = prev[i]
            dx, dy = vx - px, vy - py
            dv = math.hypot(dx, dy)
            if dv > lim:
                vx, vy = px + dx * lim / dv, py + dy * lim / dv
            out[i, 0], out[i, 1] = vx, vy
        return out

    def _formation_error(self, rob: np.ndarray) -> float:
        """Largest rigid-fit residual (m) of a robot, as `robocage.sim.rigid_fit_residuals`.

        In complex numbers: with the centred plan ``p`` and centred positions ``q``, the best
        rotation is ``z / |z|`` for ``z = sum(conj(p) q)``; the residuals are ``|q - rot p|``.
        """
        q = [complex(x, y) for x, y in rob.tolist()]  # k is small: Python complex is fastest
        mean = sum(q) / len(q)
        if not (math.isfinite(mean.real) and math.isfinite(mean.imag)):
            return math.nan
        q = [v - mean for v in q]
        z = sum(p.conjugate() * v for p, v in zip(self._pc, q, strict=True))
        rot = z / abs(z) if abs(z) > 0 else 1.0
        return max(abs(v - rot * p) for p, v in zip(self._pc, q, strict=True))

    def _observe(self, st: Any):
        obs = {
            "object_pose": st.object_pose,
            "object_velocity": st.object_velocity,
            "robot_positions": st.robot_positions,
            "robot_velocities": st.robot_velocities,
            "slots": self.sim.slots(st.t + self.period),
            "goal": self.goal.copy(),
            "time": np.array([st.t]),
        }
        d = self.sim.data
        if not math.isfinite(float(d.qpos.sum() + d.qvel.sum())):  # keep the obs finite
            # (NaN also ends the episode as unstable at the next monitor tick)
            for key, val in obs.items():
                obs[key] = np.nan_to_num(val, nan=0.0, posinf=1e6, neginf=-1e6)
        if self.flat:
            return np.concatenate([obs[key].ravel() for key in OBSERVATION_KEYS])
        return obs

    def _info(self, st: Any, err: float | None = None) -> dict:
        if err is None:
            err = self._formation_error(st.robot_positions)
        return {"outcome": self.sim.outcome, "reason": self.sim.reason,
                "formation_error": err, "eps_star": self.eps_star, "time": st.t}

    def _render_human(self) -> None:
        """Show the state in the passive viewer, paced to real time."""
        from ..sim._mj import mujoco

        if self._viewer is None:
            from ..sim.replay import open_viewer

            # the viewer keeps its own data: the simulator's is replaced on every reset
            self._vdata = mujoco.MjData(self.sim.model)
            self._viewer = open_viewer(self.sim.model, self._vdata)
        if not self._viewer.is_running():
            raise SimulationError("the MuJoCo viewer window was closed")
        t = self.sim.t
        if t == 0.0 or self._wall0 is None:
            self._wall0 = time.perf_counter()
        else:
            lag = t - (time.perf_counter() - self._wall0)
            if lag > 0:
                time.sleep(lag)
        with self._viewer.lock():
            self._vdata.qpos[:] = self.sim.data.qpos
            self._vdata.qvel[:] = self.sim.data.qvel
            mujoco.mj_forward(self.sim.model, self._vdata)
        self._viewer.sync()
        return None

