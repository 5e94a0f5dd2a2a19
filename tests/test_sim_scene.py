"""The MuJoCo scene: geometry against independent references, MJCF round trip, physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidParameterError  # noqa: E402
from robocage.shapes import Disk, parse_shape, transform_points  # noqa: E402
from robocage.sim.scene import SceneConfig, ball_radius, build_scene, make_course  # noqa: E402

pytestmark = pytest.mark.sim


def _ring(shape, gap=0.05, k=4):
    a = np.linspace(0, 2 * np.pi, k, endpoint=False) + 0.3
    return np.column_stack([np.cos(a), np.sin(a)]) * (shape.rho + 0.15 + gap)


def _ray_down(model, data, xy, group_geoms):
    """Height of the first surface hit from above at xy among ``group_geoms``."""
    gid = np.zeros(1, dtype=np.int32)
    z0 = 5.0
    best = None
    dist = mujoco.mj_ray(model, data, np.array([xy[0], xy[1], z0]), np.array([0.0, 0.0, -1.0]),
                         None, 1, -1, gid)
    if dist >= 0 and gid[0] in group_geoms:
        best = z0 - dist
    return best


@pytest.mark.parametrize("spec", ["paper:a", "paper:b", "paper:c", "paper:d",
                                  "polygon:0,0;2,0;2,2;1,0.6;0,2"])
def test_mjcf_round_trip_and_frictionless(spec):
    shape = parse_shape(spec)
    scene = build_scene(shape, _ring(shape))
    m2 = mujoco.MjModel.from_xml_string(scene.xml)
    m = scene.model
    assert (m2.nq, m2.nv, m2.nu, m2.nbody, m2.ngeom) == (m.nq, m.nv, m.nu, m.nbody, m.ngeom)
    assert 'angle="radian"' in scene.xml
    colliding = (m.geom_contype | m.geom_conaffinity) != 0
    assert colliding.sum() >= 4 + 2 * scene.k
    # every contact is frictionless (friction 0 needs condim 1, see docs/design.md)
    assert np.all(m.geom_condim[colliding] == 1)
    assert np.all(m.geom_friction[colliding] == 0)
    assert m.opt.timestep <= 0.002
    # the XML keeps 6 digits; a mesh with isotropic inertia (equilateral triangle) may get
    # its principal axes permuted on reload, so compare frame-free quantities
    np.testing.assert_allclose(np.sort(m2.geom_size, axis=1), np.sort(m.geom_size, axis=1),
                               rtol=1e-4, atol=1e-5)
    d1, d2 = mujoco.MjData(m), mujoco.MjData(m2)
    mujoco.mj_forward(m, d1)
    mujoco.mj_forward(m2, d2)
    np.testing.assert_allclose(d2.xpos, d1.xpos, atol=1e-5)
    np.testing.assert_allclose(d2.geom_xpos, d1.geom_xpos, atol=1e-4)
    # orientations survive the XML (radians, not degrees): the tilted slope boxes included
    prim = m.geom_type != mujoco.mjtGeom.mjGEOM_MESH
    np.testing.assert_allclose(d2.geom_xmat[prim], d1.geom_xmat[prim], atol=1e-5)
    up = m.geom("ridge_up").id
    tilt = math.acos(float(d1.geom_xmat[up].reshape(3, 3)[2, 2]))
    assert tilt == pytest.approx(SceneConfig().slope, abs=1e-9)
    np.testing.assert_allclose(m2.body_mass, m.body_mass, rtol=1e-4)
    assert math.isclose(m.body_mass[m.body("object").id], SceneConfig().object_mass, rel_tol=1e-6)


@pytest.mark.parametrize("spec,pose", [("paper:b", (0.0, 0.0, 0.0)),
                                       ("paper:b", (0.3, -0.2, 0.7)),
                                       ("polygon:0,0;2,0;2,2;1,0.6;0,2", (0.1, 0.2, -0.4)),
                                       ("paper:a", (0.0, 0.1, 0.5))])
def test_object_footprint_matches_planar_shape(spec, pose):
    """Vertical rays hit the object's top face exactly where the planar shape (at the start
    pose, shapely) contains the point: checks extrusion, non-convex split and frames."""
    shape = parse_shape(spec)
    robots = transform_points(_ring(shape, gap=0.3), pose)
    scene = build_scene(shape, robots, start_pose=pose)
    d = scene.make_data()
    poly = shape.to_shapely(pose)
    rng = np.random.default_rng(1)
    xmin, ymin, xmax, ymax = poly.bounds
    pts = rng.uniform([xmin - 0.1, ymin - 0.1], [xmax + 0.1, ymax + 0.1], size=(150, 2))
    obj = set(int(g) for g in scene.object_geoms)
    checked = 0
    for p in pts:
        dist_edge = poly.exterior.distance(shapely.Point(p))
        if dist_edge < 2e-3:
            continue  # too close to the boundary to call
        z = _ray_down(scene.model, d, p, obj)
        inside = poly.contains(shapely.Point(p))
        assert (z is not None) == inside, (p, z, inside)
        if inside:
            assert z == pytest.approx(shape.height, abs=1e-6)
        checked += 1
    assert checked > 100
    assert scene.object_pose(d) == pytest.approx(pose, abs=1e-12)


def test_robot_positions_and_world_conversion():
    shape = parse_shape("paper:b")
    robots = _ring(shape, k=3)
    scene = build_scene(shape, robots)
    d = scene.make_data()
    np.testing.assert_allclose(scene.robot_xy(d), robots, atol=1e-12)
    # slide qpos is relative to the body position: moving the joint moves the world position
    d.qpos[scene.robot_qadr[1, 0]] = 0.25
    mujoco.mj_forward(scene.model, d)
    np.testing.assert_allclose(scene.robot_xy(d)[1], robots[1] + [0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(d.xpos[scene.model.body("robot1").id][:2], robots[1] + [0.25, 0.0],
                               atol=1e-12)


def test_terrain_profile_matches_ray_casting():
    shape = parse_shape("paper:b")
    scene = build_scene(shape, _ring(shape, k=3))
    d = scene.make_data()
    c = scene.course
    terrain = {int(scene.model.geom(n).id) for n in ("ground", "ridge_up", "ridge_top", "ridge_down")}
    for x in np.linspace(c.x0 - 0.5, c.x3 + 0.5, 41):
        z = _ray_down(scene.model, d, (x, 2.0), terrain)
        assert z == pytest.approx(float(c.terrain_height(x)), abs=1e-6)
    run = c.x1 - c.x0
    assert math.atan2(c.ridge_height, run) == pytest.approx(0.2, abs=1e-12)
    assert c.x0 > c.formation_radius  # the start formation is on flat ground
    assert c.goal_box[0] > c.x3 + c.formation_radius


def test_frictionless_object_slides_down_slope_at_g_sin_slope():
    """Left alone on the slope, the object accelerates at g sin(0.2) (within 2%)."""
    cfg = SceneConfig(ridge_height=1.2)  # a long slope so the test stays on it
    shape = parse_shape("paper:b")
    robots = np.array([[-3.0, 3.0], [-3.0, -3.0], [-3.5, 0.0]])  # far away
    course = make_course(cfg, 1.0)
    scene = build_scene(shape, robots, cfg, course=course)
    m, d = scene.model, scene.make_data()
    sl = cfg.slope
    x_mid = 0.5 * (course.x0 + course.x1) + 1.0
    z_mid = float(course.terrain_height(x_mid))
    oq = scene.object_qadr
    # rest the object's bottom face on the slope (pitch about y by -slope)
    d.qpos[oq:oq + 3] = [x_mid, 0.0, z_mid + shape.height / 2 / math.cos(sl) + 1e-4]
    d.qpos[oq + 3:oq + 7] = [math.cos(-sl / 2), 0.0, math.sin(-sl / 2), 0.0]
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, 100)  # settle the contact
    ts, ss = [], []
    u = np.array([-math.cos(sl), 0.0, -math.sin(sl)])  # down the slope
    for _ in range(40):
        mujoco.mj_step(m, d, 10)
        ts.append(d.time)
        ss.append(float(d.qpos[oq:oq + 3] @ u))
    acc = 2 * np.polyfit(ts, ss, 2)[0]
    assert acc == pytest.approx(9.81 * math.sin(sl), rel=0.02)
    assert abs(d.qpos[oq + 1]) < 1e-6  # no sideways drift


def test_ball_radius_inversion():
    assert ball_radius(parse_shape("paper:c", mode="band")) == 0.5
    assert ball_radius(parse_shape("paper:c", mode="projection")) == 0.5
    h = 0.28
    for R in (0.5, 0.7, 1.3):
        rho = math.sqrt(R * R - (R - h) ** 2)
        ball = Disk(rho, name="my-ball", solid="ball", planar_mode="band")
        assert ball_radius(ball, h) == pytest.approx(R, rel=1e-12)
    small = Disk(0.1, name="pebble", solid="ball", planar_mode="band")
    assert ball_radius(small, h) == pytest.approx(0.1)
    with pytest.raises(InvalidParameterError):
        ball_radius(parse_shape("paper:a"))


def test_ball_scene_is_a_sphere_of_radius_half_metre():
    shape = parse_shape("paper:c")
    scene = build_scene(shape, _ring(shape, k=3))
    g = scene.model.geom("object")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert g.size[0] == pytest.approx(0.5)
    assert scene.model.body("object").pos[2] == pytest.approx(0.5)
    cyl = build_scene(parse_shape("circle:0.6"), _ring(parse_shape("circle:0.6")))
    assert cyl.model.geom("object").type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER


@pytest.mark.parametrize("bad", [dict(timestep=0.004), dict(slope=-0.1), dict(robot_radius=0),
                                 dict(obstacles=((1.0, 2.0),))])
def test_scene_config_rejects_bad_values(bad):
    with pytest.raises(InvalidParameterError):
        SceneConfig(**bad)


def test_build_scene_rejects_bad_robot_array():
    shape = parse_shape("paper:b")
    with pytest.raises(InvalidParameterError):
        build_scene(shape, np.zeros((3, 3)))
    with pytest.raises(InvalidParameterError):
        build_scene(shape, [[0.0, np.nan], [1.0, 1.0]])
