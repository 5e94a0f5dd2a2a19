"""The steppable episode API: Episode.reset/step/observe/result, and run_episode over it."""

from __future__ import annotations

import json
import types

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidParameterError  # noqa: E402
from robocage.shapes import parse_shape  # noqa: E402
from robocage.sim import Episode, EpisodeSpec, Outcome, run_episode  # noqa: E402

pytestmark = pytest.mark.sim

# paper:b, 3 robots: the plan of 0.1, pinned so that the golden numbers below do not move
# with the planner
_POS = [[0.004279163193701585, -0.48910581838076633],
        [0.4247654677415922, 0.2424962653323359],
        [-0.42405415271241154, 0.24372829910306412]]


@pytest.fixture(scope="module")
def pinned_plan():
    return types.SimpleNamespace(positions=np.array(_POS), robot_radius=0.15,
                                 tolerance=0.14414062500000002, shape=parse_shape("paper:b"))


@pytest.mark.parametrize("period, seed, mfe, pose", [
    (0.064, 0, 0.02678692872970247, [6.908462810978146, 0.01579069061489607, -0.08724075354599035]),
    (0.256, 1, 0.03136687923666235, [7.040544628815672, -0.05521963781499996, -0.03626655352987941]),
])
def test_run_episode_reproduces_the_0_1_loop(pinned_plan, period, seed, mfe, pose):
    """Golden values recorded with the 0.1 monolithic loop (same plan, same seed).

    Recorded with MuJoCo 4.0.1, where the match is bit-for-bit. Other MuJoCo releases
    integrate contacts differently in the last digits, and the free object's final pose
    drifts far from these values (4.1.0: 0.5 rad), so the numbers are compared only on the
    release they were recorded with; the stepping-equals-run test below is release-free.
    """
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, period=period, seed=seed,
                                  max_time=30.0), pinned_plan)
    assert res.outcome == "delivered"
    assert len(res.t) == 1851
    if mujoco.__version__ != "4.0.1":
        pytest.skip(f"golden values recorded with MuJoCo 4.0.1, this is {mujoco.__version__}")
    assert res.max_formation_error == pytest.approx(mfe, rel=1e-9)
    np.testing.assert_allclose(res.object_pose[-1], pose, rtol=1e-9, atol=1e-12)


def test_manual_stepping_equals_run_episode(pinned_plan):
    spec = EpisodeSpec("paper:b", robot_count=3, period=0.128, noise=0.02, seed=3,
                       speed_noise=0.01, max_time=6.0)
    a = run_episode(spec, pinned_plan)
    ep = Episode(spec, pinned_plan)
    n = 0
    while not ep.done:
        obs = ep.step()
        n += 1
    b = ep.result()
    assert n == int(np.ceil(6.0 / 0.128))
    assert a.outcome == b.outcome == "timeout" and a.reason == b.reason
    for name in ("t", "robot_xy", "object_pose", "distances", "qpos", "contact_force"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # observation layout
    assert obs["robot_xy"].shape == (3, 2) and obs["slots"].shape == (3, 2)
    assert obs["object_pose"].shape == (3,) and obs["object_velocity"].shape == (6,)
    assert obs["outcome"] == "timeout"
    # reset gives the same episode again
    ep.reset()
    assert not ep.done and ep.time == 0.0
    while not ep.done:
        ep.step()
    np.testing.assert_array_equal(ep.result().qpos, a.qpos)


def test_commands_drive_the_robots(pinned_plan):
    ep = Episode(EpisodeSpec("paper:b", robot_count=3, max_time=5.0), pinned_plan)
    x0 = ep.observe()["robot_xy"].copy()
    v = np.zeros((3, 2))
    v[:, 1] = 0.2  # everyone sideways at 0.2 m/s, the object stays caged and is carried
    for _ in range(16):  # 16 periods of 64 ms
        obs = ep.step(v)
    moved = obs["robot_xy"] - x0
    np.testing.assert_allclose(moved[:, 1], 0.2 * 16 * 0.064, atol=0.02)
    np.testing.assert_allclose(moved[:, 0], 0.0, atol=0.01)
    # speed bound: 10 m/s is clipped to max_speed (0.6 m/s)
    ep.reset()
    for _ in range(5):
        obs = ep.step(np.tile([[10.0, 0.0]], (3, 1)))
    assert np.all(np.abs(obs["robot_velocity"][:, 0]) <= 0.6 + 1e-6)
    # back to the built-in controller after manual periods
    for _ in range(5):
        ep.step()
    assert ep.time == pytest.approx(10 * 0.064)
    with pytest.raises(InvalidParameterError):
        ep.step(np.zeros((2, 2)))
    with pytest.raises(InvalidParameterError):
        ep.step(np.full((3, 2), np.nan))


def test_result_mid_episode_is_a_timeout_record(pinned_plan):
    ep = Episode(EpisodeSpec("paper:b", robot_count=3, max_time=5.0), pinned_plan)
    for _ in range(10):
        ep.step()
    res = ep.result()
    assert res.outcome == Outcome.TIMEOUT and "not finished" in res.reason
    assert len(res.t) == 40  # 10 x 64 ms at 16 ms records
    json.dumps(res.to_json(series=True), allow_nan=False)


def test_spec_accepts_deprecated_keywords_with_a_warning():
    with pytest.warns(DeprecationWarning):
        old = EpisodeSpec(object="paper:b", robots=3, seed=2)
    new = EpisodeSpec("paper:b", robot_count=3, seed=2)
    assert old == new and old.key() == new.key()
    with pytest.warns(DeprecationWarning):
        assert new.robots == 3
    with pytest.warns(DeprecationWarning):
        assert new.object == "paper:b"
    # rows of 0.1 load silently and keep their key
    assert EpisodeSpec.from_json({"object": "paper:b", "robots": 3, "seed": 2}) == new
    # a non-default new field changes the key
    assert EpisodeSpec("paper:b", robot_count=3, seed=2, controller="leader").key() != new.key()
    with pytest.raises(InvalidParameterError):
        EpisodeSpec("paper:b", bogus=1)


def test_episode_keys_of_0_1_are_kept():
    """Sweep results of 0.1 resume: the key of a spec without new fields is unchanged."""
    spec = EpisodeSpec("paper:b", robot_count=3, period=0.128, noise=0.02, seed=5)
    assert spec.key() == "paper_b-k3-T0.128-n0.02-s5-259b93cebf"


def test_episode_takes_a_shape_object(pinned_plan):
    shp = parse_shape("paper:b")
    a = Episode(EpisodeSpec("paper:b", robot_count=3, max_time=1.0), pinned_plan).run()
    b = Episode(EpisodeSpec("my triangle", robot_count=3, max_time=1.0), pinned_plan,
                shape=shp).run()
    np.testing.assert_array_equal(a.qpos, b.qpos)
    from robocage.errors import InvalidInputError

    with pytest.raises(InvalidInputError):
        Episode(EpisodeSpec("paper:b", robot_count=3), pinned_plan, shape="paper:b")
