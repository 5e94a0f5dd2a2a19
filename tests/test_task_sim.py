"""The whole task simulated in MuJoCo: gather without touching the object, carry to the goal,
wall contacts detected, the leader's period effect, determinism."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

from robocage import schema  # noqa: E402
from robocage.cli import main  # noqa: E402
from robocage.world import load_world, world_from_json  # noqa: E402
from robocage.world.task import plan_task  # noqa: E402

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def doorway_task():
    return plan_task(load_world("doorway"), "paper:b")


def test_gather_and_carry_deliver_without_touching_the_object_first(doorway_task):
    from robocage.sim.task_episode import TaskEpisodeConfig, run_task_episode

    res = run_task_episode(doorway_task, TaskEpisodeConfig(seed=3))
    assert res.outcome == "delivered", res.reason
    assert res.gather_displacement < 1e-3  # measured in the physics before the cage closed
    assert res.min_wall_clearance > 0
    assert res.deliver_time > 0 and res.path_length >= 0.9 * doorway_task.route.length
    last = res.object_pose[-1]
    assert doorway_task.world.in_goal(last[:2])
    again = run_task_episode(doorway_task, TaskEpisodeConfig(seed=3))
    timing = {"wall_seconds": 0, "physics_seconds": 0, "setup_seconds": 0, "physics_share": 0,
              "real_time_factor": 0}
    assert again.to_json() | timing == res.to_json() | timing
    assert np.array_equal(again.robot_xy, res.robot_xy)


def test_leader_lags_more_at_longer_periods(doorway_task):
    from robocage.sim.task_episode import TaskEpisodeConfig, run_task_episode

    err = {}
    for period in (0.064, 0.256):
        res = run_task_episode(doorway_task, TaskEpisodeConfig(controller="leader", period=period,
                                                               noise=0.0, seed=1))
        assert res.outcome == "delivered", res.reason
        err[period] = res.max_formation_error
    assert err[0.256] > err[0.064]


def test_robot_wall_contact_is_detected():
    from robocage.shapes import parse_shape
    from robocage.sim.world_scene import build_world_scene

    doc = load_world("doorway").to_json()
    world = world_from_json(doc)
    shape = parse_shape("paper:b")
    # robot 1 stands 2 cm into the south wall's face at x = 3.0, robot 0 well away
    scene = build_world_scene(world, shape, [[-2.0, 2.0], [2.87, -1.5]])
    data = scene.make_data()
    hits = scene.robot_wall_contacts(data)
    assert hits and {h[0] for h in hits} == {1}
    clear = build_world_scene(world, shape, [[-2.0, 2.0], [2.5, -1.5]])
    assert clear.robot_wall_contacts(clear.make_data()) == []


@pytest.mark.slow
def test_cli_task_simulate_and_video(tmp_path, capsys):
    out = tmp_path / "run"
    video = tmp_path / "task.gif"
    code = main(["task", "--world", "doorway", "--shape", "paper:b", "--simulate", "--out", str(out),
                 "--video", str(video), "--speed", "0.4"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "simulation (virtual" in text and "delivered" in text
    doc = json.loads((out / "task.json").read_text())
    schema.validate(doc, "task")
    assert doc["episode"]["outcome"] == "delivered"
    assert video.stat().st_size > 10_000


def test_fast_monitor_paths_agree_with_their_exact_forms(doorway_task):
    import math

    import shapely

    from robocage.sim.task_episode import TaskSim, _hull_contains, _hull_contains_xy

    sim = TaskSim(doorway_task)
    rng = np.random.default_rng(7)
    # the least wall clearance over a random walk that brushes the walls: pruned by the
    # 1-Lipschitz bound against every sample computed exactly
    lo, hi = np.array(sim.world.bounds[:2]), np.array(sim.world.bounds[2:])
    walk = np.cumsum(rng.normal(0, 0.05, (600, sim.k, 2)), axis=0) + rng.uniform(lo, hi, (1, sim.k, 2))
    walk = np.clip(walk, lo - 0.3, hi + 0.3)
    exact = shapely.distance(shapely.points(walk.reshape(-1, 2)), sim.world.blocked).min() - sim.r
    assert sim._least_clearance(walk) == exact
    assert sim._least_clearance(walk, stride=1) == exact
    # the hull test on floats against the array form, points near the hull's edges included
    for _ in range(2000):
        pts = rng.normal(0, 1, (3, 2))
        p = pts[0] + rng.uniform(-0.2, 1.2) * (pts[1] - pts[0]) if rng.random() < 0.3 else rng.normal(0, 1, 2)
        assert _hull_contains_xy(list(pts[:, 0]), list(pts[:, 1]), float(p[0]), float(p[1])) == \
            _hull_contains(pts, p)
    assert math.isinf(sim._least_clearance(np.full((3, sim.k, 2), np.nan)))
