"""How an escape happened: planar, vertical (over a robot's rim) or tunnelling."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from robocage.planner import plan as make_plan  # noqa: E402
from robocage.sim import Episode, EpisodeSpec, EscapeKind  # noqa: E402

pytestmark = pytest.mark.sim


def _pos(p):
    """Planned robot positions under either the 0.2 or the 0.1 attribute name."""
    return np.asarray(p.robot_positions if hasattr(p, "robot_positions") else p.positions)


@pytest.fixture(scope="module")
def ball_plan():
    return make_plan(EpisodeSpec("paper:c", robot_count=3).shape(), robot_radius=0.15, robot_count=3)


def _pushed_ball(plan, force):
    """Robots hold still; a horizontal force pushes the ball against robot 0."""
    p0 = _pos(plan)[0]
    u = p0 / np.linalg.norm(p0)

    def push(t, model, data):
        data.xfrc_applied[model.body("object").id, :3] = [force * u[0], force * u[1], 0.0]

    ep = Episode(EpisodeSpec("paper:c", robot_count=3, max_time=8.0), plan, disturbance=push)
    while not ep.done:
        ep.step(np.zeros((3, 2)))
    return ep, ep.result()


def test_ball_pushed_against_a_robot_rides_over_its_rim(ball_plan):
    """A 0.5 m ball against 0.28 m robots: 100 N lifts it onto robot 0's rim and over."""
    ep, res = _pushed_ball(ball_plan, 100.0)
    assert res.outcome == "escaped" and res.escape_kind == EscapeKind.VERTICAL, res.reason
    assert res.to_json()["escape_kind"] == "vertical"
    # the ball went over robot 0, not between robots: it rose above the robots' top rims
    assert np.nanmax(res.object_z) > 0.5 + 0.2
    # the evidence alone (robot centre under the ball, little 3-D penetration) says so too
    assert ep.monitor.escape_kind(res.sim_seconds) == EscapeKind.VERTICAL
    assert ep.monitor.last_overlap > 0.1


def test_kind_from_synthetic_evidence(ball_plan):
    ep = Episode(EpisodeSpec("paper:c", robot_count=3, max_time=1.0), ball_plan)
    mon = ep.monitor
    rob = np.asarray(_pos(ball_plan))[None].repeat(5, axis=0)
    poses = np.zeros((5, 3))
    calm = np.full(5, 0.002)
    mon.history = lambda t0: (rob, poses, calm)
    assert mon.escape_kind(1.0) == EscapeKind.PLANAR
    assert mon.escape_kind(1.0, lifted=True) == EscapeKind.VERTICAL
    deep = calm.copy()
    deep[3] = 0.08  # 8 cm inside a robot
    mon.history = lambda t0: (rob, poses, deep)
    assert mon.escape_kind(1.0) == EscapeKind.TUNNELLING
    under = rob.copy()
    under[2, 0] *= 0.5  # robot 0 halfway to the centre, under the ball, no penetration
    mon.history = lambda t0: (under, poses, calm)
    assert mon.escape_kind(1.0) == EscapeKind.VERTICAL
    # a robot under the ball and deep inside it is a penetration, not a ride over the rim
    deep2 = calm.copy()
    deep2[2] = 0.08
    mon.history = lambda t0: (under, poses, deep2)
    assert mon.escape_kind(1.0) == EscapeKind.TUNNELLING


def test_no_false_evidence_in_a_normal_ball_transport(ball_plan):
    ep = Episode(EpisodeSpec("paper:c", robot_count=3, max_time=60.0, noise=0.02, seed=3),
                 ball_plan)
    while not ep.done:
        ep.step()
    res = ep.result()
    assert res.outcome == "delivered"
    under = ep.monitor.under_object(res.robot_xy, res.object_pose)
    assert under.max() < ep.config.monitor.overlap_depth
    assert ep.monitor.escape_kind(res.sim_seconds) == EscapeKind.PLANAR


def test_certified_check_shrinks_robots_pressed_together():
    """Two robots 1 mm closer than 2 r (soft contact) are not an input error of the check:
    the radius is shrunk to half their distance, which can only make caging harder."""
    from robocage.shapes import parse_shape
    from robocage.sim import CageChecker

    shape = parse_shape("paper:b")
    calls = []

    def fake_check(shp, robots, r, pose):
        calls.append(r)
        return "caged"

    cert = CageChecker(shape, 0.15, True, 0.25, 40, check=fake_check)
    robots = np.array([[0.0, -0.8], [0.299, -0.8], [0.0, 0.9]])
    assert cert.check(0.0, robots, (0.0, 0.0, 0.0)) == "caged"
    assert calls[0] == pytest.approx(0.1495 - 1e-4)
    assert cert.max_shrink == pytest.approx(0.15 - calls[0])


def test_certified_check_propagates_bugs_and_keeps_uncertain_for_real_uncertainty():
    from robocage.errors import SearchBudgetError
    from robocage.shapes import parse_shape
    from robocage.sim import CageChecker

    shape = parse_shape("paper:b")
    robots = np.array([[0.0, -0.8], [0.7, 0.4], [-0.7, 0.4]])

    def budget(*args, **kw):
        raise SearchBudgetError("slab budget spent")

    cert = CageChecker(shape, 0.15, True, 0.25, 40, check=budget)
    assert cert.check(0.0, robots, (0.0, 0.0, 0.0)) == "uncertain"
    assert cert.verdict == "uncertain" and "budget" in cert.note

    def bug(*args, **kw):
        raise ZeroDivisionError("a bug")

    cert = CageChecker(shape, 0.15, True, 0.25, 40, check=bug)
    with pytest.raises(ZeroDivisionError):
        cert.check(0.0, robots, (0.0, 0.0, 0.0))


def test_old_rows_load_as_virtual():
    spec = EpisodeSpec.from_json({"object": "paper:b", "robots": 3, "period": 0.256})
    assert spec.controller == "virtual" and spec.shape_spec == "paper:b"
