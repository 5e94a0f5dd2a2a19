"""The whole task in a world as environments: one agent per robot, or one agent for all.

Both environments run `robocage.sim.task_episode.TaskSim` (the world in MuJoCo, the
gather then the carry, the same outcome monitor as ``robocage task --simulate``) on a task
planned by `robocage.world.task.plan_task` (or given).

* `WorldTransportParallelEnv`: a PettingZoo ``ParallelEnv``. Each robot is an agent
  (``robot0`` .. ``robot{k-1}``), an independent process with its own control period and
  clock phase: one `step` advances the physics by
  ``step_time`` seconds; within it, each agent's action takes effect at its own ticks
  (``phase_i + n * period_i``) and is held until its next tick.
* `WorldTransportEnv`, registered as ``robocage/WorldTransport-v0`` (``world=``): the
  same with one Gymnasium agent commanding every robot (observations concatenated in robot
  order, actions ``(k, 2)``).

Observation of agent ``i`` (``Box`` of length ``11 + 2 (k - 1)``, float32, metres, seconds), as
the robot perceives it (each position with Gaussian noise of ``noise`` metres, the object's
heading with ``noise / rho`` radians, ``rho`` the object's size):

==========  ======  ===================================================================
index       size    meaning
==========  ======  ===================================================================
0           2       own position (world)
2           2       own velocity
4           2       the object's origin, relative to the robot
6           2       cos, sin of the object's heading
8           2       the robot's planned slot one period ahead, relative to the robot
                    (gather: its approach path, the close-in; carry: the route's slot)
10          2 (k-1) the other robots, relative to the robot, in robot order
last        1       time to the robot's next tick
==========  ======  ===================================================================

Action of agent ``i``: ``Box(-max_speed, max_speed, (2,))``, a planar velocity (m/s); its
norm is clipped to ``max_speed``. Reward (shared by all agents): the decrease of the object's
distance (m) to the goal region over the step, ``+10`` when delivered, ``-10`` when the task
fails (escaped, robot-wall collision, tipped, jammed). Episodes end with the task's outcome
(terminations), or ``timeout`` (truncations).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["WorldTransportParallelEnv", "WorldTransportEnv", "WORLD_ENV_ID", "parallel_env"]

WORLD_ENV_ID = "robocage/WorldTransport-v0"
_REWARD_DELIVERED = 10.0
_REWARD_FAILURE = -10.0


class _Core:
    """The shared stepping of both environments."""

    def __init__(self, world: Any = "paper-ridge", shape: Any = "paper:b", *,  # noqa: PLR0913
                 robot_count: int | None = None, task: Any = None, period: float = 0.064,
                 periods: Any = None, noise: float = 0.01, speed: float = 0.2,
                 max_speed: float = 0.6, step_time: float | None = None,
                 max_time: float | None = None) -> None:
        from ..world import World, load_world
        from ..world.task import plan_task

        if task is None:
            w = world if isinstance(world, World) else load_world(world)
            task = plan_task(w, shape, robot_count=robot_count)
        if task.status != "planned":
            raise InvalidParameterError(f"the task cannot be simulated: {task.status} ({task.reason})")
        self.task = task
        self.k = task.plan.robot_count
        per = np.full(self.k, float(period)) if periods is None else np.asarray(periods, dtype=float)
        if per.shape != (self.k,) or not np.all(np.isfinite(per)) or np.any(per <= 0):
            raise InvalidParameterError(f"periods must be {self.k} positive numbers, got {periods!r}")
        for name, v in (("noise", noise), ("speed", speed), ("max_speed", max_speed)):
            if not (math.isfinite(v) and v >= 0) or (name != "noise" and v <= 0):
                raise InvalidParameterError(f"{name} must be a finite number > 0 (>= 0 for noise), got {v!r}")
        self.periods = per
        self.noise = float(noise)
        self.speed = float(speed)
        self.max_speed = float(max_speed)
        self.step_time = float(step_time) if step_time is not None else float(per.min())
        self.max_time = max_time
        self.rho = float(task.plan.shape.rho)
        self.sim: Any = None
        self.obs_size = 11 + 2 * (self.k - 1)

    def reset(self, seed: int | None) -> None:
        from ..sim.task_episode import TaskEpisodeConfig, TaskSim

        s = 0 if seed is None else int(seed)
        cfg = TaskEpisodeConfig(period=float(self.periods.min()), noise=self.noise, seed=s,
                                speed=self.speed, max_speed=self.max_speed, max_time=self.max_time)
        self.sim = TaskSim(self.task, cfg)
        rng = np.random.default_rng(s)
        self.rngs = [np.random.default_rng(v) for v in rng.integers(0, 2**63, size=self.k)]
        self.next_tick = np.array([g.uniform(0, p) for g, p in zip(self.rngs, self.periods)])
        self.cmd = np.zeros((self.k, 2))
        self.wanted = np.zeros((self.k, 2))
        self.dist = self._goal_distance()

    def _goal_distance(self) -> float:
        import shapely

        x, y, _ = self.sim.object_pose()
        return float(shapely.distance(shapely.Point(x, y), self.task.world.goal_geometry))

    def observe(self, i: int) -> np.ndarray:
        sim = self.sim
        g = self.rngs[i]
        xy = sim.robot_xy()
        vel = sim.robot_velocity()
        pose = sim.object_pose()
        own = xy[i] + g.normal(0, self.noise, 2)
        obj = pose[:2] + g.normal(0, self.noise, 2) - own
        th = pose[2] + g.normal(0, self.noise / max(self.rho, 1e-9))
        slot = sim.ref.slot(i, sim.t + self.periods[i]) - own
        others = [xy[j] + g.normal(0, self.noise, 2) - own for j in range(self.k) if j != i]
        tick = max(0.0, float(self.next_tick[i] - sim.t))
        parts = [own, vel[i], obj, [math.cos(th), math.sin(th)], slot, *others, [tick]]
        return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts]).astype(np.float32)

    def step(self, actions: np.ndarray) -> float:
        sim = self.sim
        a = np.asarray(actions, dtype=float).reshape(self.k, 2)
        a = np.where(np.isfinite(a), a, 0.0)
        norm = np.hypot(a[:, 0], a[:, 1])
        scale = np.where(norm > self.max_speed, self.max_speed / np.maximum(norm, 1e-12), 1.0)
        self.wanted = a * scale[:, None]
        end = sim.t + self.step_time
        while not sim.done and sim.t < end - 1e-12:
            due = self.next_tick <= sim.t + 1e-12
            self.cmd[due] = self.wanted[due]
            self.next_tick[due] += self.periods[due]
            sim.step_to(min(end, float(self.next_tick.min())), self.cmd)
        before = self.dist
        self.dist = self._goal_distance()
        reward = before - self.dist
        if sim.done:
            if sim.outcome == "delivered":
                reward += _REWARD_DELIVERED
            elif sim.outcome != "timeout":
                reward += _REWARD_FAILURE
        return float(reward)

    def info(self) -> dict:
        sim = self.sim
        out = {"time": sim.t, "outcome": sim.outcome if sim.done else None,
               "phase": "carry" if sim.t >= sim.ref.t_carry else "gather"}
        if sim.done:
            out["result"] = sim.result().to_json()
        return out


def _obs_box(size: int) -> Any:
    from gymnasium import spaces

    return spaces.Box(-np.inf, np.inf, (size,), dtype=np.float32)


try:  # PettingZoo is optional (the rl extra)
    import pettingzoo as _pettingzoo

    _ParallelBase: Any = _pettingzoo.ParallelEnv
except ImportError:  # pragma: no cover - without pettingzoo only the Gymnasium env is usable
    _ParallelBase = object


class WorldTransportParallelEnv(_ParallelBase):
    """The whole task as a PettingZoo ``ParallelEnv``: one agent per robot (module docstring).

    Parameters
    ----------
    world : str or World
        A packaged world's name, a world file, or a `robocage.world.World`.
    shape : Shape or str
        The object.
    robot_count : int, optional
        k (default: the planner's least certified k).
    task : TaskPlan, optional
        A planned task to use instead of planning one.
    period : float
        Control period (s) of every robot, unless ``periods`` gives one per robot.
    periods : array_like, shape (k,), optional
    noise : float
        Perception noise (m, 1 sigma).
    speed : float
        Carry speed (m/s) of the route's reference (the slots in the observations).
    max_speed : float
        Bound (m/s) of each action's norm.
    step_time : float, optional
        Simulated seconds per step (default the shortest period).
    max_time : float, optional
        Time limit (s) (default the planned duration plus 30 s).
    """

    metadata = {"render_modes": [], "name": "robocage_world_transport_v0", "is_parallelizable": True}

    def __init__(self, world: Any = "paper-ridge", shape: Any = "paper:b", **kw: Any) -> None:
        self._core = _Core(world, shape, **kw)
        self.possible_agents = [f"robot{i}" for i in range(self._core.k)]
        self.agents: list[str] = []
        self.render_mode = None

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> Any:  # noqa: ARG002 - every agent's is alike
        """Return the agent's observation space (module docstring)."""
        return _obs_box(self._core.obs_size)

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> Any:  # noqa: ARG002
        """Return the agent's action space: a planar velocity (m/s)."""
        from gymnasium import spaces

        m = self._core.max_speed
        return spaces.Box(-m, m, (2,), dtype=np.float32)

    def reset(self, seed: int | None = None,
              options: dict | None = None) -> tuple[dict, dict]:  # noqa: ARG002 - no options
        """Start a new episode (the robots at their starts, the object at its start pose)."""
        self._core.reset(seed)
        self.agents = list(self.possible_agents)
        obs = {a: self._core.observe(i) for i, a in enumerate(self.possible_agents)}
        info = self._core.info()
        return obs, {a: dict(info) for a in self.agents}

    def step(self, actions: dict) -> tuple[dict, dict, dict, dict, dict]:
        """Apply each agent's action at its own ticks for ``step_time`` seconds."""
        core = self._core
        a = np.zeros((core.k, 2))
        for i, name in enumerate(self.possible_agents):
            if name in actions and actions[name] is not None:
                a[i] = np.asarray(actions[name], dtype=float).reshape(2)
        reward = core.step(a)
        done = core.sim.done
        timeout = done and core.sim.outcome == "timeout"
        obs = {n: core.observe(i) for i, n in enumerate(self.possible_agents) if n in self.agents}
        rewards = {n: reward for n in self.agents}
        terms = {n: done and not timeout for n in self.agents}
        truncs = {n: timeout for n in self.agents}
        info = core.info()
        infos = {n: dict(info) for n in self.agents}
        if done:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> None:
        """No rendering (use ``robocage task --video`` for an animation)."""
        return None

    def close(self) -> None:
        """Release the simulation."""
        self._core.sim = None

    def state(self) -> np.ndarray:
        """Return the global state: every agent's observation, concatenated in robot order."""
        return np.concatenate([self._core.observe(i) for i in range(self._core.k)])

    def slot_policy(self, agent: str, observation: np.ndarray) -> np.ndarray:
        """Scripted action: reach the planned slot in one period (the built-in controller)."""
        i = self.possible_agents.index(agent)
        v = np.asarray(observation[8:10], dtype=float) / self._core.periods[i]
        n = float(np.hypot(*v))
        m = self._core.max_speed
        return (v * (m / n if n > m else 1.0)).astype(np.float32)


def parallel_env(**kw: Any) -> WorldTransportParallelEnv:
    """PettingZoo's constructor convention: `WorldTransportParallelEnv` ``(**kw)``."""
    return WorldTransportParallelEnv(**kw)


try:
    import gymnasium as _gym

    _EnvBase: Any = _gym.Env
except ImportError:  # pragma: no cover - gymnasium is the rl extra
    _EnvBase = object


class WorldTransportEnv(_EnvBase):
    """The whole task as a Gymnasium environment with one agent commanding every robot.

    Same parameters as `WorldTransportParallelEnv`; observations are the robots'
    concatenated (``k * (11 + 2 (k - 1))`` values), actions ``(k, 2)`` velocities (m/s).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, world: Any = "paper-ridge", shape: Any = "paper:b", **kw: Any) -> None:
        from gymnasium import spaces

        self._core = _Core(world, shape, **kw)
        k = self._core.k
        self.observation_space = _obs_box(k * self._core.obs_size)
        m = self._core.max_speed
        self.action_space = spaces.Box(-m, m, (k, 2), dtype=np.float32)
        self.render_mode = None

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._core.observe(i) for i in range(self._core.k)])

    def reset(self, *, seed: int | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:  # noqa: ARG002 - no options
        """Start a new episode."""
        super().reset(seed=seed)
        self._core.reset(seed)
        return self._obs(), self._core.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Apply the robots' velocities at their own ticks for ``step_time`` seconds."""
        reward = self._core.step(np.asarray(action, dtype=float))
        sim = self._core.sim
        timeout = sim.done and sim.outcome == "timeout"
        return self._obs(), reward, bool(sim.done and not timeout), bool(timeout), self._core.info()

    def slot_policy(self, observation: np.ndarray) -> np.ndarray:
        """Scripted actions (k, 2): every robot reaches its planned slot in one period."""
        n = self._core.obs_size
        obs = np.asarray(observation).reshape(self._core.k, n)
        v = obs[:, 8:10] / self._core.periods[:, None]
        norm = np.hypot(v[:, 0], v[:, 1])
        m = self._core.max_speed
        return (v * np.where(norm > m, m / np.maximum(norm, 1e-12), 1.0)[:, None]).astype(np.float32)
