"""The parallel gather schedule, checked by brute force over a fine time grid: no two robots
closer than 2 r at any sampled instant, none touching the walls or the object before the cage
closes, the close-in unchanged, faster than one robot at a time; crossing paths get a delay;
the sequential fallback says why it was used."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from robocage.errors import InvalidParameterError
from robocage.shapes import parse_shape
from robocage.world import gather as gather_mod
from robocage.world import load_world
from robocage.world.gather import _parallel_schedule, plan_gather

R = 0.15
# the planner's formations for the paper's box and triangle (as in test_task_plan), object frame
BOX = (parse_shape("paper:a"), np.array([[-0.077, -0.495], [0.695, -0.104], [0.072, 0.495], [-0.695, 0.109]]),
       np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]))
TRIANGLE = (parse_shape("paper:b"), np.array([[0.004, -0.489], [0.425, 0.242], [-0.424, 0.244]]),
            np.array([[0.0, -1.0], [0.866, 0.5], [-0.866, 0.5]]))

DT = 0.002  # s; at 0.3 m/s two robots close in by at most 1.2 mm between samples


def positions(paths, k, standoffs, t):
    """Robot centres per slot (T, k, 2), interpolated here from waypoints and times."""
    out = np.repeat(np.asarray(standoffs, dtype=float)[None], len(t), axis=0)
    for p in paths:
        wp = np.asarray(p.waypoints)
        seg = np.hypot(*np.diff(wp, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        frac = np.clip((t - p.start_time) / max(p.end_time - p.start_time, 1e-12), 0, 1)
        s = frac * cum[-1]
        for n, sv in enumerate(s):
            i = min(int(np.searchsorted(cum, sv, side="right")) - 1, len(seg) - 1)
            f = 0.0 if seg[i] == 0 else (sv - cum[i]) / seg[i]
            out[n, p.slot] = wp[i] + f * (wp[i + 1] - wp[i])
    return out


@pytest.mark.parametrize("name,formation", [("cluttered", BOX), ("corridor-turn", BOX),
                                            ("doorway", TRIANGLE), ("paper-ridge", TRIANGLE)])
def test_parallel_gather_keeps_robots_apart_and_off_the_object(name, formation):
    world = load_world(name)
    shape, pos, nrm = formation
    k = len(pos)
    starts = world.robot_starts(k, shape, R)
    g = plan_gather(world, shape, pos, nrm, R, starts)
    seq = plan_gather(world, shape, pos, nrm, R, starts, schedule="sequential", certify=False)
    assert g.found and g.schedule == "parallel", (g.reason, g.schedule_note)
    assert g.to_json()["schedule"] == "parallel"
    # robots move at the same time and the gather is shorter than one at a time
    assert sum(p.start_time < q.end_time and q.start_time < p.end_time
               for p in g.paths for q in g.paths if p is not q) > 0
    assert g.gather_time < seq.gather_time - 1.0
    t_end = max(p.end_time for p in g.paths)
    t = np.arange(0.0, t_end + DT, DT)
    xy = positions(g.paths, k, g.standoffs, t)
    assert np.allclose(xy[0], g.starts) and np.allclose(xy[-1], g.standoffs)
    ii, jj = np.triu_indices(k, 1)
    sep = np.hypot(*(xy[:, ii] - xy[:, jj]).transpose(2, 0, 1))
    assert sep.min() >= 2 * R  # brute force over every sampled instant
    pts = shapely.points(xy.reshape(-1, 2))
    assert shapely.distance(pts, world.blocked).min() >= R - 1e-9
    gap_obj = shapely.distance(pts, shape.to_shapely(world.object_pose)) - R
    assert gap_obj.min() > 0  # never touched (so not displaced) before the close-in
    assert g.displacement_margin > 0 and g.displacement_margin <= gap_obj.min() + 1e-9
    # the close-in and its certificate are the sequential plan's
    assert g.close_time == seq.close_time and g.closed_at is not None and g.verdict == "caged"


def test_crossing_paths_get_a_delay():
    # two robots on 4 m straight paths crossing at their midpoints: at the same time they collide
    wps = {0: np.array([[-2.0, 0.0], [2.0, 0.0]]), 1: np.array([[0.0, -2.0], [0.0, 2.0]])}
    delays, span = _parallel_schedule(wps, [0, 1], R, 0.3)
    assert delays[0] == 0.0 and 0.0 < delays[1] < 4.0 / 0.3  # waits, but less than a full path
    assert span == pytest.approx(delays[1] + 4.0 / 0.3)
    t = np.arange(0.0, span + DT, DT)
    a = np.column_stack([np.clip(t * 0.3, 0, 4) - 2, 0 * t])
    b = np.column_stack([0 * t, np.clip((t - delays[1]) * 0.3, 0, 4) - 2])
    assert np.hypot(*(a - b).T).min() >= 2 * R
    # without the delay they would have touched
    b0 = np.column_stack([0 * t, np.clip(t * 0.3, 0, 4) - 2])
    assert np.hypot(*(a - b0).T).min() < 2 * R


def test_sequential_fallback_says_why(monkeypatch):
    world = load_world("paper-ridge")
    shape, pos, nrm = TRIANGLE
    starts = world.robot_starts(3, shape, R)
    monkeypatch.setattr(gather_mod, "_plan_parallel", lambda *a, **kw: "no paths (forced)")
    g = plan_gather(world, shape, pos, nrm, R, starts, certify=False)
    assert g.found and g.schedule == "sequential"
    assert "no paths (forced)" in g.schedule_note and "sequential used" in g.schedule_note
    ends = sorted((p.start_time, p.end_time) for p in g.paths)
    assert all(b[0] >= a[1] - 1e-12 for a, b in zip(ends, ends[1:]))  # one at a time
    with pytest.raises(InvalidParameterError, match="schedule"):
        plan_gather(world, shape, pos, nrm, R, starts, schedule="together")


def test_a_path_over_a_standoff_point_is_scheduled_before_the_robot_parks_there():
    # robot 1 drives through robot 0's standoff point (0, 0) at t = 8 / 0.3 s; robot 0 may only
    # arrive there after it has passed, and if robot 0 goes first nothing can fix it
    wps = {0: np.array([[0.0, -4.0], [0.0, 0.0]]), 1: np.array([[-8.0, 0.0], [2.0, 0.0]])}
    assert _parallel_schedule(wps, [0, 1], R, 0.3) == (None, float("inf"))
    delays, span = _parallel_schedule(wps, [1, 0], R, 0.3)
    assert delays[1] == 0.0 and delays[0] > 0.0
    t = np.arange(0.0, span + DT, DT)
    a = np.column_stack([0 * t, np.clip((t - delays[0]) * 0.3, 0, 4) - 4])
    b = np.column_stack([np.clip(t * 0.3, 0, 10) - 8, 0 * t])
    assert np.hypot(*(a - b).T).min() >= 2 * R
