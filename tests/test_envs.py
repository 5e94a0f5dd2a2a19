"""The Gymnasium environment ``robocage/RidgeTransport-v0`` and the scripted policy."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")
gym = pytest.importorskip("gymnasium")

from robocage.envs import ENV_ID, FormationPolicy, register_envs  # noqa: E402
from robocage.envs._episode import plan_attr  # noqa: E402
from robocage.envs.env import OBSERVATION_KEYS, EnvOptions, RidgeTransportEnv  # noqa: E402
from robocage.errors import InvalidParameterError  # noqa: E402

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def plan_b():
    from robocage.planner import plan
    from robocage.shapes import parse_shape

    return plan(parse_shape("paper:b"), 0.15, robot_count=3)


def _b(plan, flat=False, **kwargs):
    """paper:b with 3 robots on a shared plan (planning once per module)."""
    return RidgeTransportEnv("paper:b", robot_count=3, options=EnvOptions(plan=plan, flat=flat),
                             **kwargs)


def _drive(env, policy, seed=0):
    obs, info = env.reset(seed=seed)
    policy.reset()
    steps = 0
    while True:
        obs, reward, term, trunc, info = env.step(policy(obs))
        steps += 1
        if term or trunc:
            return info, term, trunc, steps


def test_registered_through_the_entry_point():
    import importlib
    import tomllib
    from pathlib import Path

    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    eps = tomllib.loads(pyproject.read_text())["project"]["entry-points"]["gymnasium.envs"]
    mod, _, fn = eps["robocage"].partition(":")
    assert getattr(importlib.import_module(mod), fn) is register_envs
    register_envs()
    register_envs()  # idempotent
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID, object="paper:b", robot_count=3, max_time=1.0)
    try:
        obs, info = env.reset(seed=0)
        assert set(obs) == set(OBSERVATION_KEYS)
        assert info["outcome"] is None
    finally:
        env.close()


def test_check_env_passes(plan_b):
    from gymnasium.utils.env_checker import check_env

    env = _b(plan_b, max_time=2.0)
    check_env(env, skip_render_check=True)
    flat = _b(plan_b, max_time=2.0, flat=True)
    check_env(flat, skip_render_check=True)


def test_observation_layout_and_reset_on_the_plan(plan_b):
    env = _b(plan_b, max_time=2.0)
    obs, info = env.reset(seed=3)
    k = 3
    assert obs["robot_positions"].shape == (k, 2) and obs["slots"].shape == (k, 2)
    # the robots start exactly on the certified plan around the object at pose 0
    planned = np.asarray(plan_attr(plan_b, "robot_positions", "positions"))
    np.testing.assert_allclose(obs["robot_positions"], planned, atol=1e-9)
    np.testing.assert_allclose(obs["object_pose"][:2], [0.0, 0.0], atol=1e-6)
    assert info["eps_star"] == pytest.approx(float(plan_attr(plan_b, "eps_star", "tolerance")))
    assert obs["time"][0] == 0.0
    flat = _b(plan_b, max_time=2.0, flat=True)
    fobs, _ = flat.reset(seed=3)
    assert fobs.shape == (9 + 6 * k,)
    np.testing.assert_array_equal(fobs, np.concatenate([obs[key].ravel() for key in OBSERVATION_KEYS]))
    # the flat policy reads the same positions and slots as the Dict one
    a = FormationPolicy.from_env(flat)(fobs)
    b = FormationPolicy.from_env(env)(obs)
    np.testing.assert_array_equal(a, b)


def test_same_seed_same_observations_over_100_steps(plan_b):
    env = _b(plan_b, noise=0.01, max_time=30.0)

    def trace(seed):
        obs, _ = env.reset(seed=seed)
        pol = FormationPolicy.from_env(env)
        act_rng = np.random.default_rng(7)
        out = []
        for _ in range(100):
            action = pol(obs) + act_rng.uniform(-0.05, 0.05, size=(3, 2))
            obs, r, term, trunc, _ = env.step(action)
            out.append(np.concatenate([obs[key].ravel() for key in OBSERVATION_KEYS] + [[r]]))
            if term or trunc:
                break
        return np.array(out)

    a, b, c = trace(5), trace(5), trace(6)
    assert len(a) == 100
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)  # the noise depends on the seed


def test_scripted_policy_delivers_paper_b_with_3(plan_b):
    env = _b(plan_b, period=0.064, max_time=60.0)
    info, term, trunc, steps = _drive(env, FormationPolicy.from_env(env))
    assert info["outcome"] == "delivered" and term and not trunc, info
    assert info["formation_error"] < info["eps_star"]
    # the built-in controller (own clock phases, same limits, no noise) delivers at about
    # the same time: the policy reproduces it from the observations alone
    from robocage.envs._episode import make_spec
    from robocage.sim import run_episode

    res = run_episode(make_spec("paper:b", 3, noise=0.0, max_time=60.0), plan_b)
    assert res.outcome == "delivered"
    assert info["time"] == pytest.approx(res.sim_seconds, abs=0.5)
    # the monitor ends the episode at its recording tick, inside the last control period
    assert (steps - 1) * env.period < info["time"] <= steps * env.period + 1e-9


def test_scripted_policy_delivers_paper_a_with_4_at_64ms():
    env = RidgeTransportEnv("paper:a", robot_count=4, period=0.064, noise=0.01, max_time=60.0)
    info, term, trunc, _ = _drive(env, FormationPolicy.from_env(env), seed=1)
    assert info["outcome"] == "delivered" and term, info


def test_reward_terms(plan_b):
    env = _b(plan_b, max_time=60.0)
    pol = FormationPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(pol(obs))
        total += r
        if term or trunc:
            break
    # progress telescopes to the start-to-final distance change; plus the delivery bonus,
    # minus a formation penalty that is tiny for the scripted policy
    d0 = math.hypot(*env.goal)
    d1 = math.hypot(obs["object_pose"][0] - env.goal[0], obs["object_pose"][1] - env.goal[1])
    expected = (d0 - d1) + env.weights.delivered
    assert total == pytest.approx(expected, abs=0.05)
    assert total < expected  # the deviation penalty is never a bonus


def test_random_actions_end_defined(plan_b):
    env = _b(plan_b, max_time=3.0)
    env.action_space.seed(0)
    ends = set()
    for seed in range(3):
        env.reset(seed=seed)
        while True:
            _, r, term, trunc, info = env.step(env.action_space.sample())
            assert math.isfinite(r)
            if term or trunc:
                break
        assert term != trunc
        assert info["outcome"] in ("escaped", "jammed", "unstable", "delivered", "timeout", None)
        if trunc:
            assert info["time"] >= 3.0 - 1e-9
        ends.add(info["outcome"])
    with pytest.raises(InvalidParameterError):
        env.step(env.action_space.sample())  # the episode has ended


def test_actions_are_bounded_like_the_controllers(plan_b):
    env = _b(plan_b, max_time=2.0)
    env.reset(seed=0)
    v = env._bound(np.array([[10.0, 0.0], [0.0, 0.0], [-3.0, 4.0]]))
    lim = env.max_accel * env.period
    assert np.all(np.hypot(v[:, 0], v[:, 1]) <= min(env.max_speed, lim) + 1e-12)
    with pytest.raises(InvalidParameterError):
        env.step(np.full((3, 2), np.nan))
    # a wrongly shaped action is a typed error naming the expected shape (not numpy's
    # "cannot reshape array of size 35 into shape (3,2)")
    for bad, got in ((np.zeros((5, 7)), r"\(5, 7\)"), (np.zeros(5), r"\(5,\)"),
                     ([[1, 2], [3]], "list")):
        with pytest.raises(InvalidParameterError, match=rf"action must .*shape \(3, 2\).*{got}"):
            env.step(bad)
    env.step(np.zeros(6))  # flat, robot after robot: accepted


def test_bad_arguments():
    with pytest.raises(InvalidParameterError):
        RidgeTransportEnv("paper:b", robot_count=3, render_mode="video")
    with pytest.raises(InvalidParameterError):
        RidgeTransportEnv("paper:b", robot_count=3, period=-1.0)
    with pytest.raises(InvalidParameterError):
        EnvOptions(render_size=(10, 10**6))
    with pytest.raises(InvalidParameterError):
        EnvOptions(render_size="big")
    env = RidgeTransportEnv("paper:b", robot_count=3, max_time=1.0)
    with pytest.raises(InvalidParameterError):
        env.step(np.zeros((3, 2)))  # before reset
    with pytest.raises(InvalidParameterError):
        env.reset(seed=0, options={"anything": 1})


@pytest.mark.slow
def test_object_given_as_a_shape():
    from robocage.shapes import rectangle

    shape = rectangle(1.0, 0.6)
    env = RidgeTransportEnv(shape, robot_count=4, max_time=0.5)
    obs, info = env.reset(seed=0)
    ref = RidgeTransportEnv("rect:1.0,0.6", robot_count=4, max_time=0.5)
    obs2, _ = ref.reset(seed=0)
    np.testing.assert_allclose(obs["robot_positions"], obs2["robot_positions"], atol=1e-9)
    assert info["eps_star"] == pytest.approx(ref.eps_star)
    env.close()
    ref.close()


def test_human_mode_without_display_is_a_typed_error(plan_b, monkeypatch):
    import sys

    from robocage.errors import SimulationError

    if sys.platform in ("darwin", "win32"):
        pytest.skip("a display is assumed here")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = _b(plan_b, render_mode="human", max_time=1.0)
    with pytest.raises(SimulationError, match="no display"):
        env.reset(seed=0)


def test_formation_error_equals_the_rigid_fit_reference(plan_b):
    from robocage.sim import rigid_fit_residuals

    env = _b(plan_b, max_time=1.0)
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    planned = np.asarray(plan_attr(plan_b, "robot_positions", "positions"))
    c, s = np.cos(0.9), np.sin(0.9)
    for _ in range(20):
        rob = planned @ np.array([[c, s], [-s, c]]) + [4.0, -2.0] + rng.normal(0, 0.02, (3, 2))
        ref = float(np.max(rigid_fit_residuals(planned, rob)))
        assert env._formation_error(rob) == pytest.approx(ref, abs=1e-12)
    assert env._formation_error(planned + [1.0, 1.0]) == pytest.approx(0.0, abs=1e-12)


def test_human_mode_paces_a_viewer_in_real_time(plan_b, monkeypatch):
    import contextlib
    import time

    from robocage.sim import replay

    synced = []

    class FakeViewer:
        def __init__(self, data):
            self.data = data

        def is_running(self):
            return True

        def lock(self):
            return contextlib.nullcontext()

        def sync(self):
            synced.append(self.data.qpos.copy())

        def close(self):
            pass

    monkeypatch.setattr(replay, "open_viewer", lambda m, d, key_callback=None: FakeViewer(d))
    env = _b(plan_b, render_mode="human", max_time=5.0)
    assert env.metadata["render_fps"] == 16  # one frame per 64 ms period
    obs, _ = env.reset(seed=0)
    pol = FormationPolicy.from_env(env)
    t0 = time.perf_counter()
    for _ in range(5):
        obs, *_ = env.step(pol(obs))
    wall = time.perf_counter() - t0
    assert len(synced) == 6
    np.testing.assert_array_equal(synced[-1], env.sim.data.qpos)
    assert wall >= 5 * env.period * 0.95  # not faster than real time
    env.close()
