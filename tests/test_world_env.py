"""The whole task as environments: PettingZoo's API test, a scripted policy that delivers,
each robot's own control period, determinism, and the Gymnasium checker."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")
pettingzoo = pytest.importorskip("pettingzoo")

from robocage.envs.world_env import WorldTransportEnv, WorldTransportParallelEnv  # noqa: E402
from robocage.world import load_world  # noqa: E402
from robocage.world.task import plan_task  # noqa: E402

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def task():
    return plan_task(load_world("doorway"), "paper:b")


def test_parallel_api_test_passes(task):
    from pettingzoo.test import parallel_api_test

    parallel_api_test(WorldTransportParallelEnv(task=task), num_cycles=100)


def test_scripted_agents_gather_and_deliver(task):
    env = WorldTransportParallelEnv(task=task, noise=0.0)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"robot0", "robot1", "robot2"}
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    phases = set()
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step({a: env.slot_policy(a, obs[a]) for a in env.agents})
        phases.add(infos["robot0"]["phase"])
    assert infos["robot0"]["outcome"] == "delivered"
    assert all(terms.values()) and not any(truncs.values())
    assert phases == {"gather", "carry"}
    assert infos["robot0"]["result"]["gather_displacement"] < 1e-3


def test_each_robot_acts_at_its_own_period(task):
    periods = [0.064, 0.128, 0.256]
    env = WorldTransportParallelEnv(task=task, periods=periods, step_time=0.064)
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    changes = np.zeros(3, dtype=int)
    last = env._core.cmd.copy()
    steps = 40
    for _ in range(steps):
        env.step({a: rng.uniform(-0.05, 0.05, 2) for a in env.agents})
        changes += np.any(env._core.cmd != last, axis=1)
        last = env._core.cmd.copy()
    for i, p in enumerate(periods):
        assert changes[i] <= int(np.ceil(steps * 0.064 / p)) + 1
    assert changes[0] > changes[2]


def test_reset_is_deterministic(task):
    env = WorldTransportParallelEnv(task=task)
    a, _ = env.reset(seed=7)
    env.step({n: np.array([0.1, 0.0], dtype=np.float32) for n in env.agents})
    b, _ = env.reset(seed=7)
    assert all(np.array_equal(a[n], b[n]) for n in a)


def test_gymnasium_world_env(task):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import robocage.envs  # noqa: F401 - registers the ids

    assert "robocage/WorldTransport-v0" in gym.registry
    env = WorldTransportEnv(task=task, noise=0.0)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(env.slot_policy(obs))
        done = term or trunc
    assert info["outcome"] == "delivered"
