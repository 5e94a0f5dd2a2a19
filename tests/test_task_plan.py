"""The task plan in a world, checked independently: gather paths, the close-in, the route's
footprint against the walls, the narrowest passage against an analytic corridor, eps* along
the route against the terrain certificate, and the ``robocage task`` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from _world_text import MINIMAL_WORLD
from robocage import schema
from robocage.cli import main
from robocage.cspace import cage_tolerance, check_cage
from robocage.shapes import parse_shape
from robocage.terrain import ridge_tolerance
from robocage.world import load_world, world_from_json
from robocage.world.certificate import certify_route
from robocage.world.gather import plan_gather
from robocage.world.route import formation_footprint, plan_route, sample_route

R = 0.15
# formations the planner gives for the paper's box and triangle (mm-rounded), object frame
BOX = (parse_shape("paper:a"), np.array([[-0.077, -0.495], [0.695, -0.104], [0.072, 0.495], [-0.695, 0.109]]),
       np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]))
TRIANGLE = (parse_shape("paper:b"), np.array([[0.004, -0.489], [0.425, 0.242], [-0.424, 0.244]]),
            np.array([[0.0, -1.0], [0.866, 0.5], [-0.866, 0.5]]))
# the paper's cylinder (radius 1 m): 2.3 m wide at its narrowest
DISK = (parse_shape("circle:1.0"), np.array([[1.177, 0.092], [-0.669, 0.973], [-0.509, -1.066]]), None)
ERR = 0.02


def place(points, pose):
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    return np.asarray(points) @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def exact_footprint(shape, pos, pose, err):
    """The object and the robot disks at ``pose``, each grown by ``err`` (no hull)."""
    parts = [shape.to_shapely(tuple(pose)).buffer(err)]
    parts += [shapely.Point(p).buffer(R + err, quad_segs=32) for p in place(pos, pose)]
    return shapely.union_all(parts)


def extent_y(geom):
    return geom.bounds[3] - geom.bounds[1]


def floor_box(world):
    return shapely.box(*world.bounds)


@pytest.mark.parametrize("name", ["corridor-turn", "doorway", "cluttered"])
def test_route_footprint_never_touches_the_walls(name):
    world = load_world(name)
    shape, pos, _ = BOX
    fp = formation_footprint(shape, pos, R, ERR)
    route = plan_route(world, fp)
    assert route.found, route.reason
    assert np.allclose(route.poses[0], world.object_pose)
    assert world.in_goal(route.poses[-1][:2])
    # consecutive waypoints either translate or turn, never both
    d = np.diff(route.poses, axis=0)
    assert np.all((np.abs(d[:, 2]) < 1e-12) | (np.hypot(d[:, 0], d[:, 1]) < 1e-12))
    walls = world.solid_geometry
    inside = floor_box(world)
    for pose in sample_route(route.poses, spacing=0.02, angle=0.01):
        g = exact_footprint(shape, pos, pose, ERR)
        assert not g.intersects(walls), pose
        assert inside.contains(g), pose


def test_doorway_is_narrower_than_the_formation_in_one_orientation():
    world = load_world("doorway")
    shape, pos, _ = BOX
    door = 1.5
    across = {th: extent_y(exact_footprint(shape, pos, (0, 0, th), ERR)) for th in (0.0, math.pi / 2)}
    assert across[math.pi / 2] > door > across[0.0]  # the start heading does not pass
    fp = formation_footprint(shape, pos, R, ERR)
    assert not plan_route(world, fp, rotate="never").found
    route = plan_route(world, fp)
    assert route.found and route.heading == "rotated" and route.rotation > 0.1


def corridor_world(width, centre):
    lo, hi = centre - width / 2, centre + width / 2
    return world_from_json({
        "name": "narrow", "floor": {"bounds": [-3.0, -3.0, 12.0, 3.0]}, "object_pose": [0.0, 0.0, 0.0],
        "walls": [{"polygon": [[3.0, hi], [6.0, hi], [6.0, 3.0], [3.0, 3.0]], "height": 0.5},
                  {"polygon": [[3.0, -3.0], [6.0, -3.0], [6.0, lo], [3.0, lo]], "height": 0.5}],
        "goal": {"box": [9.0, -1.0, 11.0, 1.0]},
        "robot_starts": {"scatter": {"seed": 0, "region": [-2.8, -2.8, 2.0, 2.8]}}})


def test_narrowest_passage_is_the_corridor_width():
    width, centre = 1.3, 0.11
    world = corridor_world(width, centre)
    shape, pos, _ = DISK
    fp = formation_footprint(shape, pos, R, ERR)
    route = plan_route(world, fp, headings=12)
    assert not route.found
    ps = route.passage
    step = route.step
    assert abs(ps.width - width) <= step * math.sqrt(2)
    assert 3.0 - step <= ps.where[0] <= 6.0 + step and abs(ps.where[1] - centre) <= step
    assert ps.formation_min_width > width
    # the formation's narrowest width is the least extent of its exact footprint over headings
    ext = min(extent_y(exact_footprint(shape, pos, (0, 0, th), ERR)) for th in np.linspace(0, math.pi, 181))
    assert ps.formation_min_width == pytest.approx(ext, abs=0.01)


def test_a_wide_corridor_lets_the_box_formation_through():
    world = corridor_world(1.6, 0.11)
    shape, pos, _ = BOX
    route = plan_route(world, formation_footprint(shape, pos, R, ERR))
    assert route.found


@pytest.mark.parametrize("name,formation", [("corridor-turn", BOX), ("cluttered", BOX),
                                            ("paper-ridge", TRIANGLE)])
def test_gather_is_collision_free_and_never_touches_the_object(name, formation):
    world = load_world(name)
    shape, pos, nrm = formation
    k = len(pos)
    starts = world.robot_starts(k, shape, R)
    g = plan_gather(world, shape, pos, nrm, R, starts, schedule="sequential")
    assert g.found, g.reason
    assert g.schedule == "sequential" and g.schedule_note == ""
    obj = shape.to_shapely(world.object_pose)
    blocked = world.blocked
    where = {p.robot: np.asarray(starts[p.robot]) for p in g.paths}
    end = -1.0
    for path in g.paths:  # one robot at a time, the others standing
        assert path.start_time >= end - 1e-12
        end = path.end_time
        wp = path.waypoints
        assert np.allclose(wp[0], starts[path.robot]) and np.allclose(wp[-1], g.standoffs[path.slot])
        pts = sample_route(np.column_stack([wp, np.zeros(len(wp))]), spacing=0.005, angle=1.0)[:, :2]
        geo = shapely.points(pts)
        assert np.all(shapely.distance(geo, blocked) >= R - 1e-9)
        assert np.all(shapely.distance(geo, obj) > R)
        for q, p in where.items():
            if q != path.robot:
                assert np.all(np.hypot(*(pts - p).T) >= 2 * R - 1e-9)
        where[path.robot] = g.standoffs[path.slot]
    # the close-in: all together, straight, same speed
    s = np.linspace(0, 1, 1001)[:, None, None]
    traj = g.standoffs[None] + s * (g.slots - g.standoffs)[None]
    for step in traj:
        gaps = shapely.distance(shapely.points(step), obj) - R
        assert gaps.min() > 0
        d = np.hypot(*(step[:, None] - step[None]).transpose(2, 0, 1)) + np.eye(k) * 9
        assert d.min() >= 2 * R
    assert g.displacement_margin > 0
    assert np.allclose(g.slots, place(pos, world.object_pose))
    # certified as it stands at the slots, independently
    assert check_cage(shape, g.slots, R, world.object_pose).verdict == "caged"
    assert g.verdict == "caged" and g.closed_at is not None and g.closed_at <= 1.0
    assert check_cage(shape, g.standoffs + g.closed_at * (g.slots - g.standoffs), R,
                      world.object_pose).verdict == "caged"


def test_gather_fails_against_a_wall_with_a_reason():
    w = load_world("corridor-turn")
    shape, pos, nrm = DISK
    nrm = pos / np.hypot(*pos.T)[:, None]
    g = plan_gather(w, shape, pos, nrm, R, w.robot_starts(3, shape, R))
    assert not g.found and "wall" in g.reason


def test_certificate_on_the_ridge_matches_the_terrain_certificate():
    world = load_world("paper-ridge")
    shape, pos, _ = TRIANGLE
    fp = formation_footprint(shape, pos, R, ERR)
    route = plan_route(world, fp)
    assert route.found and route.heading == "kept"
    cert = certify_route(world, shape, pos, R, route.poses, fp)
    kinds = {c["terrain"] for c in cert.classes}
    assert kinds == {"flat", "up", "down", "transition"}
    assert set(cert.terrain) >= {"flat", "transition"}  # the foot and crest straddle two patches
    ridge = ridge_tolerance(shape, pos, R, slope=0.2)
    pure = {c["terrain"]: c["eps_star"] for c in cert.classes if c["terrain"] != "transition"}
    assert pure == pytest.approx({"flat": ridge.flat.eps_star, "up": ridge.up.eps_star,
                                  "down": ridge.down.eps_star})
    # the transition bound covers the pure positions next to the slope change too: no larger
    mixed = cert.eps_star[np.array(cert.terrain) == "transition"]
    assert {m for m, t in zip(cert.method, cert.terrain) if t == "transition"} == {"transition bound"}
    assert mixed.max() <= min(pure.values()) + 1e-3
    assert all("transition bound" in c["approximation"] for c in cert.classes if c["terrain"] == "transition")
    assert cert.eps_star_min == pytest.approx(cert.eps_star.min())
    assert cert.wall_clearance_min > 0
    # rigid invariance: eps* certified at a flat pose of the route, directly, is the shared one
    q = next(p for p, t in zip(cert.poses, cert.terrain) if t == "flat" and p[0] > 6)
    direct = cage_tolerance(shape, place(pos, q), R, tuple(q))
    flat = next(c["eps_star"] for c in cert.classes if c["terrain"] == "flat")
    assert direct.eps_star == pytest.approx(flat, abs=2e-3)


def test_certificate_rotated_route_is_certified_at_each_heading():
    world = load_world("doorway")
    shape, pos, _ = BOX
    fp = formation_footprint(shape, pos, R, ERR)
    route = plan_route(world, fp)
    cert = certify_route(world, shape, pos, R, route.poses, fp)
    assert cert.covered and cert.eps_star_min > ERR
    assert len(cert.poses) >= len(route.poses)
    q = cert.poses[len(cert.poses) // 2]
    direct = cage_tolerance(shape, place(pos, q), R, tuple(q))
    assert direct.eps_star == pytest.approx(cert.eps_star_min, abs=2e-3)


def test_cli_task_writes_a_schema_valid_plan(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["task", "--world", "corridor-turn", "--shape", "paper:b", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "status: planned" in text and "least eps*" in text
    doc = json.loads((out / "task.json").read_text())
    schema.validate(doc, "task")
    schema.validate(doc["world"], "world")
    assert (out / "task.png").stat().st_size > 1000
    assert doc["status"] == "planned" and doc["certificate"]["covered"]
    bad = {"k", "robots", "positions", "plan_positions", "contacts", "tolerance", "seconds", "object"}

    def keys(d):
        if isinstance(d, dict):
            for k, v in d.items():
                yield k
                yield from keys(v)
        elif isinstance(d, list):
            for v in d:
                yield from keys(v)

    assert not set(keys(doc)) & bad


def test_cli_task_says_where_no_route_fits(capsys):
    code = main(["task", "--world", "doorway", "--shape", "circle:1.0", "--robots", "3",
                 "--no-alternatives", "--headings", "12", "--json"])
    assert code == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "no-route"
    ps = doc["route"]["passage"]
    assert abs(ps["width"] - 1.5) <= 0.05 * math.sqrt(2) and ps["formation_min_width"] > 1.5
    assert "narrowest passage" in doc["reason"]


def test_cli_task_bad_world_is_one_line(capsys):
    assert main(["task", "--world", "nowhere", "--shape", "paper:b"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown world" in err


def test_no_route_tries_other_formations_and_more_robots():
    from robocage.world.task import plan_task

    task = plan_task(load_world("doorway"), "circle:1.0", robot_count=3, headings=8, step=0.1)
    assert task.status == "no-route" and task.first_route is None
    labels = [a["alternative"] for a in task.alternatives]
    assert labels == ["another formation of 3 robots (alpha 0.5)",
                      "another formation of 3 robots (alpha 0.9)", "4 robots", "5 robots"]
    for a in task.alternatives:  # a 2 m disk cannot pass a 1.5 m door with any formation
        assert not a["found"]
        if "formation_min_width" in a:
            assert a["formation_min_width"] > 2.0
    assert task.gather.found and task.certificate is None


LAB = MINIMAL_WORLD.replace('name = "tiny"', 'name = "lab"')


def test_cli_task_on_a_world_file_of_ones_own(tmp_path, capsys):
    p = tmp_path / "lab.toml"
    p.write_text(LAB)
    assert main(["task", "--world", str(p), "--shape", "paper:b", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "planned" and doc["world"]["name"] == "lab"
    # the given starts are used, in the plan's slot order
    given = np.array(json.loads(json.dumps(doc["world"]["robot_starts"]["given"])))[:3]
    assert sorted(map(tuple, np.round(doc["gather"]["starts"], 9))) == sorted(map(tuple, np.round(given, 9)))


@pytest.mark.parametrize("name", ["corridor-turn", "cluttered"])
def test_ompl_route_is_collision_free_and_seeded(name):
    pytest.importorskip("ompl")
    world = load_world(name)
    shape, pos, _ = BOX
    fp = formation_footprint(shape, pos, R, ERR)
    route = plan_route(world, fp, planner="ompl", seed=0, time_limit=20.0)
    assert route.found, route.reason
    assert np.allclose(route.poses[0], world.object_pose) and world.in_goal(route.poses[-1][:2])
    walls, inside = world.solid_geometry, floor_box(world)
    for pose in sample_route(route.poses, spacing=0.02, angle=0.01):
        g = exact_footprint(shape, pos, pose, ERR)
        assert not g.intersects(walls) and inside.contains(g), pose
    again = plan_route(world, fp, planner="ompl", seed=0, time_limit=20.0)
    assert np.array_equal(again.poses, route.poses)
