"""The leader-robot controller (the paper's Section V-B) against the virtual leader."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidParameterError  # noqa: E402
from robocage.sim import ControlConfig, EpisodeConfig, EpisodeSpec, RobotControllers, run_episode  # noqa: E402
from robocage.sim.control import LeaderPath  # noqa: E402

pytestmark = pytest.mark.sim

SEEDS = range(10)


@pytest.fixture(scope="module")
def plan_b():
    """paper:b with 3 robots, pinned (the 0.1 plan) so the numbers do not move with the planner."""
    import types

    from robocage.shapes import parse_shape

    pos = [[0.004279163193701585, -0.48910581838076633],
           [0.4247654677415922, 0.2424962653323359],
           [-0.42405415271241154, 0.24372829910306412]]
    return types.SimpleNamespace(positions=np.array(pos), robot_radius=0.15,
                                 tolerance=0.14414062500000002, shape=parse_shape("paper:b"))


def _errors(plan, mode, period):
    out = []
    for seed in SEEDS:
        res = run_episode(EpisodeSpec("paper:b", robot_count=3, period=period, seed=seed,
                                      controller=mode, max_time=15.0), plan)
        assert res.controller == mode and res.to_json()["controller"] == mode
        out.append((res.max_formation_error, res.mean_formation_error))
    return np.array(out)


@pytest.fixture(scope="module")
def sweep(plan_b):
    return {(mode, T): _errors(plan_b, mode, T) for mode in ("virtual", "leader")
            for T in (0.064, 0.256)}


def test_leader_mode_error_grows_with_the_period(sweep):
    """Followers lag the moving leader by about speed x period (Fig. 12 of the paper)."""
    lo, hi = sweep[("leader", 0.064)][:, 0], sweep[("leader", 0.256)][:, 0]
    spread = max(lo.std(ddof=1), hi.std(ddof=1))
    assert hi.mean() - lo.mean() > spread
    # the time-mean error shows the lag clearly: about 0.25 m/s x 0.192 s more lag
    mlo, mhi = sweep[("leader", 0.064)][:, 1], sweep[("leader", 0.256)][:, 1]
    assert mhi.mean() > 1.5 * mlo.mean()


def test_virtual_mode_error_hardly_depends_on_the_period(sweep):
    lo, hi = sweep[("virtual", 0.064)][:, 0], sweep[("virtual", 0.256)][:, 0]
    lead = sweep[("leader", 0.256)][:, 0].mean() - sweep[("leader", 0.064)][:, 0].mean()
    assert abs(hi.mean() - lo.mean()) < 0.5 * lead
    assert hi.mean() - lo.mean() < max(lo.std(ddof=1), hi.std(ddof=1))


def test_leader_mode_is_deterministic(plan_b):
    spec = EpisodeSpec("paper:b", robot_count=3, period=0.256, seed=4, controller="leader",
                       max_time=5.0)
    a, b = run_episode(spec, plan_b), run_episode(spec, plan_b)
    np.testing.assert_array_equal(a.qpos, b.qpos)
    assert a.leader_index == b.leader_index is not None


def test_default_leader_is_the_front_robot_and_can_be_chosen(plan_b):
    offsets = np.asarray(plan_b.positions)
    rc = RobotControllers(offsets, 0.064, 0.002, ControlConfig(mode="leader"), 0.0, 0.0, 0,
                          front=(1.0, 0.0))
    assert rc.leader_index == int(np.argmax(offsets[:, 0]))
    rc = RobotControllers(offsets, 0.064, 0.002, ControlConfig(mode="leader"), 0.0, 0.0, 0,
                          front=(-1.0, 0.0))
    assert rc.leader_index == int(np.argmin(offsets[:, 0]))
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=1.0, controller="leader"),
                      plan_b, config=EpisodeConfig(control=ControlConfig(leader=0)))
    assert res.leader_index == 0 and res.config["control"]["mode"] == "leader"
    with pytest.raises(InvalidParameterError):
        RobotControllers(offsets, 0.064, 0.002, ControlConfig(mode="leader", leader=3),
                         0.0, 0.0, 0)
    with pytest.raises(InvalidParameterError):
        ControlConfig(mode="boss")


def test_follower_aims_at_its_slot_relative_to_the_leader_without_feed_forward():
    """Noise-free follower: target = leader + (o_i - o_L), velocity reaches it in one period."""
    offsets = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    rc = RobotControllers(offsets, 0.1, 0.002, ControlConfig(mode="leader", max_speed=100,
                                                             max_accel=1e4), 0.0, 0.0, 0,
                          front=(1.0, 0.0))
    assert rc.leader_index == 0
    path = LeaderPath([[0.0, 0.0], [10.0, 0.0]], 1.0, 1.0)
    lead = (3.0, 0.5)  # the leader robot's true position
    v = rc.tick(1, 2.0, 0.0, 0.0, path, lead)
    target = np.array(lead) + offsets[1] - offsets[0]
    np.testing.assert_allclose(v, target / rc.periods[1])
