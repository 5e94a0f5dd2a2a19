"""Episodes: outcomes, metrics, determinism, spec/result contracts."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidInputError, InvalidParameterError  # noqa: E402
from robocage.planner import plan as make_plan  # noqa: E402
from robocage.shapes import rotation  # noqa: E402
from robocage.sim import (  # noqa: E402
    OUTCOMES,
    ControlConfig,
    EpisodeConfig,
    EpisodeResult,
    EpisodeSpec,
    rigid_fit_residuals,
    run_episode,
)

pytestmark = pytest.mark.sim


def _pos(p):
    """Planned robot positions under either the 0.2 or the 0.1 attribute name."""
    return np.asarray(p.robot_positions if hasattr(p, "robot_positions") else p.positions)


def _eps(p):
    return p.eps_star if hasattr(p, "eps_star") else p.tolerance


def _with_positions(p, pos):
    names = {f.name for f in dataclasses.fields(p)}
    return dataclasses.replace(p, **{"robot_positions" if "robot_positions" in names
                                     else "positions": pos})


@pytest.fixture(scope="module")
def plan_b():
    return make_plan("paper:b", robot_radius=0.15)


# ----------------------------------------------------------------------------- spec


def test_spec_json_round_trip_and_stable_key():
    s = EpisodeSpec("paper:b", robot_count=3, period=0.128, noise=0.02, seed=5)
    data = s.to_json()
    assert json.loads(json.dumps(data)) == data
    s2 = EpisodeSpec.from_json(data)
    assert s2 == s and s2.key() == s.key()
    assert s.key() != dataclasses.replace(s, seed=6).key()
    assert s.key() == "paper_b-k3-T0.128-n0.02-s5-" + s.key().rsplit("-", 1)[1]
    assert set(data) >= {"shape_spec", "robot_count", "period", "noise", "seed", "robot_radius",
                         "robot_height", "planar_mode", "speed_noise", "max_time", "controller"}


@pytest.mark.parametrize("bad", [dict(period=0), dict(period=0.001), dict(noise=-0.01),
                                 dict(seed=-1), dict(robot_count=1), dict(robot_count=2.5),
                                 dict(planar_mode="top"), dict(max_time=math.nan),
                                 dict(shape_spec=""), dict(controller="boss"),
                                 dict(mass=1.0, density=2.0), dict(height=-1.0)])
def test_spec_rejects_bad_values(bad):
    kw: dict = dict(shape_spec="paper:b")
    kw.update(bad)
    with pytest.raises(InvalidParameterError):
        EpisodeSpec(**kw)


def test_spec_from_json_rejects_unknown_fields():
    with pytest.raises(InvalidParameterError, match="unknown"):
        EpisodeSpec.from_json({"shape_spec": "paper:b", "speed": 3})


def test_plan_mismatch_is_a_typed_error(plan_b):
    with pytest.raises(InvalidInputError, match="robots"):
        run_episode(EpisodeSpec("paper:b", robot_count=4), plan_b)
    with pytest.raises(InvalidInputError, match="shape"):
        run_episode(EpisodeSpec("paper:a", robot_count=3), plan_b)
    with pytest.raises(InvalidInputError):
        run_episode({"shape_spec": "paper:b"})


# ----------------------------------------------------------------------------- metrics


@settings(max_examples=25, derandomize=True, deadline=None)
@given(theta=st.floats(-math.pi, math.pi), dx=st.floats(-5, 5), dy=st.floats(-5, 5),
       k=st.integers(3, 6))
def test_rigid_fit_residual_invariant_under_rigid_motion(theta, dx, dy, k):
    rng = np.random.default_rng(k)
    planned = rng.uniform(-1, 1, (k, 2))
    moved = planned @ rotation(theta).T + [dx, dy]
    assert np.abs(rigid_fit_residuals(planned, moved)).max() < 1e-9
    # a displaced robot: the residual is at most its displacement and positive
    bumped = moved.copy()
    bumped[0] += [0.05, 0.0]
    res = rigid_fit_residuals(planned, bumped)
    assert 0 < res.max() <= 0.05 + 1e-12
    # same residuals when the displacement is applied before the rigid motion
    pre = planned.copy()
    pre[0] += rotation(-theta) @ np.array([0.05, 0.0])
    np.testing.assert_allclose(rigid_fit_residuals(planned, pre @ rotation(theta).T + [dx, dy]),
                               res, atol=1e-9)


# ----------------------------------------------------------------------------- outcomes


def test_paper_b_three_robots_64ms_is_delivered(plan_b):
    spec = EpisodeSpec("paper:b", robot_count=3, period=0.064, noise=0.01, seed=0)
    res = run_episode(spec, plan_b)
    assert res.outcome == "delivered", res.reason
    assert res.success and res.time_to_goal is not None
    assert res.cage_verdict == "caged"  # proven at delivery (robots shrunk by the contact overlap)
    # metrics: the formation error is measured and below the plan's tolerance
    assert res.eps_star == pytest.approx(_eps(plan_b))
    assert 0.005 < res.max_formation_error < res.eps_star
    # the object went over the ridge (it was lifted by the ridge height) into the goal
    assert np.nanmax(res.object_z) > 0.2 + 0.25 - 0.02
    assert res.object_pose[-1, 0] > res.course["goal_box"][0]
    assert res.realtime_factor > 5
    # inter-robot distances: row 0 is the initial formation
    d0 = np.hypot(*(res.robot_xy[0, res.pairs[:, 0]] - res.robot_xy[0, res.pairs[:, 1]]).T)
    np.testing.assert_allclose(res.distances[0], d0)
    out = res.to_json()
    json.dumps(out, allow_nan=False)
    for key in ("outcome", "success", "robot_count", "period", "noise", "seed",
                "max_formation_error", "mean_formation_error", "eps_star", "sim_seconds",
                "wall_seconds", "realtime_factor", "time_to_goal", "controller",
                "schema_version", "escape_kind", "shape_spec", "robot_positions"):
        assert key in out
    assert out["robot_count"] == 3 and out["outcome"] == "delivered"
    assert out["controller"] == "virtual" and out["escape_kind"] is None
    series = res.to_json(series=True, max_samples=50)["series"]
    assert len(series["t"]) == 50 and len(series["distances"][0]) == 3


def test_spread_formation_escape_is_detected(plan_b):
    """Robots 0.3 m farther out than planned (twice eps*): the object escapes between
    them, the certified test confirms it."""
    spread = _with_positions(plan_b, _pos(plan_b) + 0.3 * plan_b.normals)
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, seed=1, max_time=30), spread)
    assert res.outcome == "escaped", res.reason
    assert not res.success
    assert res.cage_verdict == "escapes"
    assert res.escape_kind == "planar"  # through the widened gaps, on the ground
    # measured against the real plan, the formation error was far beyond its tolerance
    err = rigid_fit_residuals(_pos(plan_b), res.robot_xy).max()
    assert err > 2 * _eps(plan_b)
    assert res.sim_seconds < 15


def test_squeezing_formation_is_jammed(plan_b):
    tight = _with_positions(plan_b, _pos(plan_b) - 0.1 * plan_b.normals)
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=30), tight)
    assert res.outcome == "jammed", res.reason
    assert np.nanmax(res.contact_force) > 150


def test_timeout(plan_b):
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=2.0), plan_b)
    assert res.outcome == "timeout"
    assert res.sim_seconds == pytest.approx(2.0, abs=0.02)
    assert res.time_to_goal is None


def test_injected_nan_gives_unstable_not_a_crash(plan_b):
    def inject(t, model, data):
        if t >= 1.0:
            data.qvel[0] = np.nan

    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=5.0), plan_b,
                      disturbance=inject)
    assert res.outcome == "unstable"
    assert "NaN" in res.reason
    assert res.sim_seconds == pytest.approx(1.0, abs=0.02)
    json.dumps(res.to_json(series=True), allow_nan=False)


def test_blow_up_gives_unstable(plan_b):
    def kick(t, model, data):
        if t >= 0.5:
            data.qvel[:] = 1e4

    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=3.0), plan_b,
                      disturbance=kick)
    assert res.outcome == "unstable"


def test_same_inputs_same_outcome_and_metrics(plan_b):
    spec = EpisodeSpec("paper:b", robot_count=3, period=0.128, noise=0.02, seed=3,
                       speed_noise=0.02, max_time=6.0)
    a = run_episode(spec, plan_b)
    b = run_episode(spec, plan_b)
    assert a.outcome == b.outcome and a.reason == b.reason
    for name in ("t", "robot_xy", "object_pose", "distances", "deviation", "contact_force", "qpos"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    ja, jb = a.to_json(), b.to_json()
    for volatile in ("wall_seconds", "realtime_factor", "plan_seconds", "setup_seconds"):
        ja.pop(volatile), jb.pop(volatile)
    assert ja == jb
    c = run_episode(dataclasses.replace(spec, seed=4), plan_b)
    assert not np.array_equal(a.robot_xy, c.robot_xy)


def test_per_robot_periods(plan_b):
    cfg = EpisodeConfig(control=ControlConfig(periods=(0.064, 0.128, 0.256)))
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=3.0), plan_b, config=cfg)
    assert res.outcome == "timeout"
    assert res.config["control"]["periods"] == [0.064, 0.128, 0.256]
    with pytest.raises(InvalidParameterError):
        run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=1.0), plan_b,
                    config=EpisodeConfig(control=ControlConfig(periods=(0.064, 0.128))))


def test_results_are_immutable_and_saved(plan_b, tmp_path):
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=3.0), plan_b)
    assert isinstance(res, EpisodeResult) and res.outcome in OUTCOMES
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.outcome = "delivered"
    with pytest.raises(ValueError):
        res.robot_xy[0, 0, 0] = 1.0
    paths = res.save_run(tmp_path / "ep")
    for key in ("trajectory", "metrics", "scene", "distances_figure", "paths_figure"):
        assert (tmp_path / "ep").joinpath(paths[key].rsplit("/", 1)[1]).stat().st_size > 0
    with np.load(paths["trajectory"]) as z:
        np.testing.assert_array_equal(z["robot_xy"], res.robot_xy)
    meta = json.loads((tmp_path / "ep" / "metrics.json").read_text())
    assert meta["spec"] == res.spec.to_json()
    m = mujoco.MjModel.from_xml_path(paths["scene"])
    assert m.nq == res.qpos.shape[1]
    # the result protocol: JSON by suffix (with schema_version), figures by suffix
    p = res.save(tmp_path / "ep.json")
    assert json.loads(p.read_text())["schema_version"] == res.to_json()["schema_version"]
    assert res.save(tmp_path / "ep.png").stat().st_size > 0
    from robocage.errors import OutputError

    with pytest.raises(OutputError):
        res.save(tmp_path / "ep.txt")
    with pytest.warns(DeprecationWarning):
        res.save(tmp_path / "ep_old")


def test_formation_error_beyond_tolerance_is_checked_not_an_outcome():
    """paper:a has a small eps*; 4 cm noise exceeds it. That alone is no escape: the
    certified test is run sparsely and open instants are reported."""
    pl = make_plan("paper:a", robot_radius=0.15)
    res = run_episode(EpisodeSpec("paper:a", robot_count=4, noise=0.04, max_time=4.0), pl)
    assert res.max_formation_error > res.eps_star
    assert res.outcome == "timeout", res.reason
    assert 1 <= res.cage_checks <= 10
    assert all(0 < t <= 4.0 for t in res.cage_open_times)
    assert isinstance(res.to_json()["cage_open_times"], list)


def test_certified_check_tolerates_soft_contact_overlap(plan_b):
    """A pushing robot overlaps the object by ~1 mm in soft contact; the certified test
    runs with robots shrunk by the overlap, which can only make caging harder."""
    from robocage.shapes import parse_shape
    from robocage.sim.monitor import CageChecker

    shape = parse_shape("paper:b")
    robots = np.array(_pos(plan_b))
    # push robot 0 onto the object (along its normal) so that it overlaps by 1 mm
    sd = float(shape.signed_distance(robots[:1])[0]) - 0.15
    robots[0] -= (sd + 0.001) * plan_b.normals[0]
    assert float(shape.signed_distance(robots[:1])[0]) - 0.15 == pytest.approx(-0.001, abs=1e-6)
    cert = CageChecker(shape, 0.15, True, 0.25, 40)
    assert cert.check(0.0, robots, (0.0, 0.0, 0.0)) == "caged"
    assert cert.max_shrink == pytest.approx(0.0011, abs=1e-6)


def test_series_buffers_grow_for_long_records(plan_b):
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=18.0), plan_b,
                      config=EpisodeConfig(record_dt=0.004))
    assert len(res.t) == 4501  # more than the initial 4096-sample buffer
    np.testing.assert_allclose(np.diff(res.t), 0.004)
    assert np.isfinite(res.qpos).all() and np.isfinite(res.robot_xy).all()


def test_no_progress_is_jammed(plan_b):
    """Robots that cannot keep up (1 mm/s speed bound) leave the object where it is."""
    from robocage.sim import MonitorConfig

    cfg = EpisodeConfig(control=ControlConfig(max_speed=0.001),
                        monitor=MonitorConfig(stall_time=3.0))
    res = run_episode(EpisodeSpec("paper:b", robot_count=3, max_time=20.0), plan_b, config=cfg)
    assert res.outcome == "jammed" and "no progress" in res.reason
    assert 3.0 < res.sim_seconds < 5.0
