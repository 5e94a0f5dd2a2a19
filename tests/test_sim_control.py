"""Formation control: leader path, potential field, robot controllers, velocity tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidParameterError, SimulationError  # noqa: E402
from robocage.shapes import parse_shape  # noqa: E402
from robocage.sim.control import ControlConfig, LeaderPath, RobotControllers, potential_field_path  # noqa: E402
from robocage.sim.scene import build_scene  # noqa: E402

pytestmark = pytest.mark.sim


def test_leader_trapezoid_profile_is_analytic():
    path = LeaderPath([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], speed=0.5, accel=0.25, t_start=1.0)
    assert path.length == pytest.approx(7.0)
    ta = 0.5 / 0.25
    assert path.duration == pytest.approx(2 * ta + (7.0 - 0.5 * 0.5 / 0.25) / 0.5)
    assert path.arclength(0.5) == 0.0
    assert path.arclength(1.0 + 1.0) == pytest.approx(0.5 * 0.25 * 1.0)
    assert path.arclength(1.0 + ta + 2.0) == pytest.approx(0.5 * 0.25 * ta**2 + 0.5 * 2.0)
    np.testing.assert_allclose(path.position(path.t_end + 5), [3.0, 4.0])
    # position at arc length 4 lies on the second segment, 1 m up
    t4 = np.linspace(path.t_start, path.t_end, 20001)
    s = np.array([path.arclength(t) for t in t4])
    i = int(np.argmin(abs(s - 4.0)))
    np.testing.assert_allclose(path.position(t4[i]), [3.0, 1.0], atol=1e-3)
    v = np.diff(s) / np.diff(t4)
    assert v.max() <= 0.5 + 1e-9
    assert np.abs(np.diff(v) / np.diff(t4[1:])).max() <= 0.25 + 1e-6
    assert path.position(np.array([0.0, path.t_end])).shape == (2, 2)


def test_short_path_uses_triangular_profile():
    path = LeaderPath([[0.0, 0.0], [0.1, 0.0]], speed=1.0, accel=0.5)
    assert path.duration == pytest.approx(2 * math.sqrt(0.1 / 0.5))
    assert path.arclength(path.duration / 2) == pytest.approx(0.05)


def test_potential_field_path_straight_without_obstacles():
    p = potential_field_path((0.0, 0.0), (5.0, 1.0), step=0.05)
    np.testing.assert_allclose(p[0], [0, 0])
    np.testing.assert_allclose(p[-1], [5, 1])
    # on the segment: distance of every point from the line is ~0
    d = np.abs(p[:, 0] * 1.0 - p[:, 1] * 5.0) / math.hypot(5, 1)
    assert d.max() < 1e-9
    assert np.hypot(*np.diff(p, axis=0).T).max() <= 0.05 + 1e-12


def test_potential_field_path_avoids_obstacle_with_clearance():
    obstacle = (3.0, 0.0, 0.4)
    clearance = 0.8
    p = potential_field_path((0.0, 0.0), (6.0, 0.0), [obstacle], clearance=clearance,
                             step=0.02, influence=1.0)
    np.testing.assert_allclose(p[-1], [6, 0])
    dist = np.hypot(p[:, 0] - obstacle[0], p[:, 1] - obstacle[1])
    assert dist.min() > obstacle[2] + clearance
    assert np.abs(p[:, 1]).max() > obstacle[2] + clearance * 0.9  # really went around


def test_potential_field_rejects_start_inside_obstacle():
    with pytest.raises(SimulationError):
        potential_field_path((0.0, 0.0), (5.0, 0.0), [(0.2, 0.0, 0.5)], clearance=0.1)


def test_controllers_phases_are_seeded_and_within_period():
    cfg = ControlConfig()
    offs = np.zeros((5, 2))
    a = RobotControllers(offs, [0.064, 0.128, 0.256, 0.1, 0.03], 0.002, cfg, 0.01, 0.0, seed=7)
    b = RobotControllers(offs, [0.064, 0.128, 0.256, 0.1, 0.03], 0.002, cfg, 0.01, 0.0, seed=7)
    c = RobotControllers(offs, [0.064, 0.128, 0.256, 0.1, 0.03], 0.002, cfg, 0.01, 0.0, seed=8)
    assert a.phase_steps == b.phase_steps
    assert a.phase_steps != c.phase_steps
    assert a.period_steps == [32, 64, 128, 50, 15]
    assert all(0 <= p < n for p, n in zip(a.phase_steps, a.period_steps, strict=True))


def test_controller_without_noise_reaches_slot_in_one_period():
    cfg = ControlConfig(max_speed=10.0, max_accel=1e3)
    leader = LeaderPath([[0, 0], [10, 0]], speed=0.25, accel=0.25)
    ctl = RobotControllers([[0.5, 0.2]], 0.128, 0.002, cfg, 0.0, 0.0, seed=0)
    t = 3.0
    v = ctl.tick(0, t, 0.3, 0.1, leader)
    target = leader.position(t + 0.128) + [0.5, 0.2]
    np.testing.assert_allclose(np.array([0.3, 0.1]) + 0.128 * np.array(v), target, atol=1e-12)
    assert ctl.next_tick[0] == ctl.phase_steps[0] + 64


@settings(max_examples=40, derandomize=True, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), t=st.floats(0, 40),
       period=st.sampled_from([0.064, 0.128, 0.256]), noise=st.floats(0, 0.05),
       speed_noise=st.floats(0, 0.2))
def test_commands_bounded_in_speed_and_change(x, y, t, period, noise, speed_noise):
    cfg = ControlConfig(max_speed=0.6, max_accel=2.0)
    leader = LeaderPath([[0, 0], [8, 0]], speed=0.25, accel=0.25)
    ctl = RobotControllers([[0.4, -0.3]], period, 0.002, cfg, noise, speed_noise, seed=1)
    prev = np.zeros(2)
    for j in range(5):
        v = np.array(ctl.tick(0, t + j * period, x, y, leader))
        assert np.hypot(*v) <= 0.6 + 1e-12
        assert np.hypot(*(v - prev)) <= 2.0 * ctl.periods[0] + 1e-12
        prev = v


def test_controller_rejects_bad_periods():
    with pytest.raises(InvalidParameterError):
        RobotControllers(np.zeros((2, 2)), [0.064, -1.0], 0.002, ControlConfig(), 0.0, 0.0, 0)
    with pytest.raises(InvalidParameterError):
        ControlConfig(max_speed=0.0)
    with pytest.raises(InvalidParameterError):
        ControlConfig(periods=(0.064, 0.0))


@pytest.mark.parametrize("where", ["flat", "slope"])
def test_robots_track_commanded_velocity(where):
    """A robot commanded (vx, vy) moves at that velocity: on flat ground within 1%, up the
    0.2 rad slope within 3% (the servo lags by m g tan(0.2) / kv = 0.007 m/s there)."""
    shape = parse_shape("paper:b")
    robots = np.array([[-2.0, 2.0], [-2.0, -2.0], [-3.0, 0.0]])
    scene = build_scene(shape, robots)
    m, d = scene.model, scene.make_data()
    c = scene.course
    if where == "slope":
        # put robot 0 at the foot of the ridge, heading up the slope
        d.qpos[scene.robot_qadr[0, 0]] = c.x0 + 0.05 - robots[0, 0]
        cmd = (0.3, 0.0)
    else:
        cmd = (0.3, -0.2)
    mujoco.mj_forward(m, d)
    d.ctrl[m.actuator("robot0_vx").id] = cmd[0]
    d.ctrl[m.actuator("robot0_vy").id] = cmd[1]
    mujoco.mj_step(m, d, 250)  # 0.5 s transient
    p0 = scene.robot_xy(d)[0].copy()
    t0 = d.time
    mujoco.mj_step(m, d, 1000)
    v = (scene.robot_xy(d)[0] - p0) / (d.time - t0)
    rel = 0.01 if where == "flat" else 0.03
    np.testing.assert_allclose(v, cmd, atol=rel * 0.3)
    if where == "slope":
        # it climbed: its height follows the terrain under it
        x = scene.robot_xy(d)[0, 0]
        assert scene.robot_z(d)[0] == pytest.approx(float(c.terrain_height(x)), abs=0.01)
        assert scene.robot_z(d)[0] > 0.05
    # the others were not commanded and did not move
    np.testing.assert_allclose(scene.robot_xy(d)[1:], robots[1:], atol=1e-6)


def test_controller_without_lookahead_aims_at_current_slot():
    cfg = ControlConfig(max_speed=10.0, max_accel=1e3, lookahead=False)
    leader = LeaderPath([[0, 0], [10, 0]], speed=0.25, accel=0.25)
    ctl = RobotControllers([[0.5, 0.2]], 0.256, 0.002, cfg, 0.0, 0.0, seed=0)
    v = ctl.tick(0, 5.0, 0.3, 0.1, leader)
    target = leader.position(5.0) + [0.5, 0.2]
    np.testing.assert_allclose(np.array([0.3, 0.1]) + 0.256 * np.array(v), target, atol=1e-12)
