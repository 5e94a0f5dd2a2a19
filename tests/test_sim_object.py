"""The simulated object: the user's frame, height, mass and density overrides."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from robocage.planner import plan as make_plan  # noqa: E402
from robocage.shapes import parse_shape  # noqa: E402
from robocage.sim import EpisodeSpec, SceneConfig, build_scene, run_episode  # noqa: E402

pytestmark = pytest.mark.sim


def test_off_centre_rectangle_keeps_the_user_frame():
    """A 1.0 x 0.6 box drawn at (0..1, 0..0.6): the body origin is the frame origin, the box
    geom sits at the centroid, and the robots planned in that frame cage it."""
    spec = "polygon:0,0;1,0;1,0.6;0,0.6"
    shp = parse_shape(spec)
    pl = make_plan(shp, robot_radius=0.15)
    pos = np.asarray(pl.robot_positions if hasattr(pl, "robot_positions") else pl.positions)
    assert np.allclose(pos.mean(axis=0), [0.5, 0.3], atol=0.1)  # around the box, user frame
    scene = build_scene(shp, pos)
    d = scene.make_data()
    g = scene.model.geom("object0")
    np.testing.assert_allclose(d.geom_xpos[g.id][:2], [0.5, 0.3], atol=1e-9)
    np.testing.assert_allclose(scene.object_pose(d), [0.0, 0.0, 0.0], atol=1e-12)
    res = run_episode(EpisodeSpec(spec, robot_count=len(pos), max_time=4.0), pl)
    assert res.outcome == "timeout"  # still caged and moving after 4 s
    # recorded poses are poses of the user frame: the box centre is the pose applied to
    # (0.5, 0.3); at t = 0 that is the drawn box exactly
    np.testing.assert_allclose(res.object_pose[0], [0.0, 0.0, 0.0], atol=2e-3)
    assert res.max_formation_error < 0.05
    np.testing.assert_allclose(res.robot_positions, pos)


def test_disk_centre_is_the_geom_position():
    shp = parse_shape("circle:1.0")
    moved = type(shp)(1.0, name="moved", height=0.4, center=(2.0, -1.0))
    ring = np.array([[2.0 + 1.3 * math.cos(a), -1.0 + 1.3 * math.sin(a)]
                     for a in np.linspace(0, 2 * math.pi, 3, endpoint=False)])
    scene = build_scene(moved, ring)
    d = scene.make_data()
    np.testing.assert_allclose(d.geom_xpos[scene.model.geom("object").id][:2], [2.0, -1.0])
    np.testing.assert_allclose(scene.object_points_world(d)[:, :2].mean(axis=0), [2.0, -1.0],
                               atol=1e-9)


def test_height_mass_and_density_overrides():
    pl = make_plan("paper:a", robot_radius=0.15)
    base = run_episode(EpisodeSpec("paper:a", robot_count=4, max_time=0.2), pl)
    assert base.object_mass == pytest.approx(5.0) and base.object_height == pytest.approx(0.4)
    res = run_episode(EpisodeSpec("paper:a", robot_count=4, max_time=0.2, height=0.25,
                                  mass=12.0), pl)
    assert res.object_height == pytest.approx(0.25) and res.object_mass == pytest.approx(12.0)
    out = res.to_json()
    assert out["object_mass"] == pytest.approx(12.0) and out["shape"]["height"] == 0.25
    json.dumps(out, allow_nan=False)
    # density: 1.0 x 0.6 x 0.4 m at 100 kg/m^3 = 24 kg
    res = run_episode(EpisodeSpec("paper:a", robot_count=4, max_time=0.2, density=100.0), pl)
    assert res.object_mass == pytest.approx(24.0)
    m = mujoco.MjModel.from_xml_string(res.mjcf)
    assert m.body("object").mass[0] == pytest.approx(24.0)
    # a ball by density: 4/3 pi 0.5^3 m^3
    scene = build_scene(parse_shape("paper:c"), [[0.8, 0.0], [-0.4, 0.7], [-0.4, -0.7]],
                        SceneConfig(object_density=10.0))
    assert scene.object_mass == pytest.approx(10.0 * 4 / 3 * math.pi * 0.125)


def test_mesh_object_is_simulated_as_the_mesh(tmp_path):
    import robocage.shapes as shapes

    if not hasattr(shapes, "from_mesh"):
        pytest.skip("robocage.shapes.from_mesh is not available in this tree")
    pytest.importorskip("robocage.sim.meshbody")
    trimesh = pytest.importorskip("trimesh")
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=[1.0, 0.6, 0.4]).export(path)
    shp = shapes.from_mesh(str(path))
    pl = make_plan("paper:a", robot_radius=0.15)  # the same 1.0 x 0.6 footprint
    spec = EpisodeSpec(str(path), robot_count=4, max_time=2.0, density=50.0)
    from robocage.sim import Episode

    ep = Episode(spec, pl)
    res = ep.run()
    # the escape evidence uses the whole mesh's projection: the robots are outside it
    under = ep.monitor.under_object(res.robot_xy, res.object_pose)
    assert np.all(under < -0.1)
    assert res.approximations["solid"] == "mesh"
    assert res.object_mass == pytest.approx(50.0 * 0.24, rel=1e-3)
    assert res.object_height == pytest.approx(0.4, abs=1e-6)
    # the body origin is the user frame's origin on the ground
    assert res.object_z[0] == pytest.approx(0.0, abs=2e-3)
    np.testing.assert_allclose(res.object_pose[0], [0.0, 0.0, 0.0], atol=2e-3)
    assert res.outcome == "timeout" and res.max_formation_error < 0.05
    assert shp.area == pytest.approx(0.6, rel=1e-6)
