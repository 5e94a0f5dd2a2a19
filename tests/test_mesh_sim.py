"""The MuJoCo side of mesh objects: geoms, decomposition cache, mass/inertia, MJCF round trip."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import trimesh

mujoco = pytest.importorskip("mujoco")

from robocage.errors import InvalidParameterError  # noqa: E402
from robocage.shapes import from_mesh  # noqa: E402
from robocage.sim.meshbody import Decomposition, add_mesh_object, cache_dir  # noqa: E402

L_FOOT = [(0, 0), (0.8, 0), (0.8, 0.3), (0.3, 0.3), (0.3, 0.8), (0, 0.8)]


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOCAGE_CACHE", str(tmp_path / "cache"))


def _l_prism():
    return from_mesh(trimesh.creation.extrude_polygon(shapely.Polygon(L_FOOT), 0.3))


def _scene(shape, z=0.05, **kw):
    s = mujoco.MjSpec()
    s.compiler.degree = False
    s.option.timestep = 0.002
    s.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1],
                         condim=1)
    b = s.worldbody.add_body(name="object", pos=[0.2, -0.1, z])
    b.add_freejoint(name="object")
    info = add_mesh_object(s, b, shape, **kw)
    return s, info


def test_l_prism_rests_and_has_the_mesh_inertia():
    shape = _l_prism()
    s, info = _scene(shape, mass=3.0, decomposition=Decomposition("coacd", threshold=0.05))
    assert info.decomposition == "coacd" and info.parts >= 2 and not info.cached
    model = s.compile()
    body = model.body("object").id
    tm = shape.source.trimesh()
    tm.density = 3.0 / tm.volume
    assert model.body_mass[body] == pytest.approx(3.0)
    # MuJoCo stores the principal moments; compare with trimesh's eigenvalues
    ref = np.sort(np.linalg.eigvalsh(tm.moment_inertia))
    assert np.sort(model.body_inertia[body]) == pytest.approx(ref, rel=1e-6)
    # MuJoCo's inertial frame is at trimesh's centre of mass (body frame)
    assert model.body_ipos[body] == pytest.approx(tm.center_mass, abs=1e-9)
    d = mujoco.MjData(model)
    for _ in range(1000):  # 2 s: falls 5 cm and settles on the ground
        mujoco.mj_step(model, d)
    assert abs(d.qpos[2]) < 5e-3  # resting: the body origin (the mesh's z = 0) on the ground
    assert np.abs(d.qvel).max() < 1e-2
    # every geom is frictionless with condim 1
    g = [model.geom(n).id for n in info.geom_names]
    assert (model.geom_condim[g] == 1).all() and (model.geom_friction[g, 0] == 0).all()


def test_box_is_one_geom_and_density_sets_mass():
    shape = from_mesh(trimesh.creation.box((1.0, 0.6, 0.4)))
    s, info = _scene(shape, density=100.0)
    assert info.decomposition == "convex" and info.parts == 1
    assert info.mass == pytest.approx(100.0 * 0.24)
    model = s.compile()
    ref = np.array([0.6**2 + 0.4**2, 1.0 + 0.4**2, 1.0 + 0.6**2]) * 24.0 / 12
    assert np.sort(model.body_inertia[model.body("object").id]) == pytest.approx(np.sort(ref))
    # default mass: the shape's mass, else 5 kg
    assert _scene(shape)[1].mass == 5.0
    assert _scene(shape.with_mass(2.5))[1].mass == 2.5
    with pytest.raises(InvalidParameterError):
        _scene(shape, mass=1.0, density=1.0)
    with pytest.raises(InvalidParameterError):
        _scene(shape, decomposition="voxels")


def test_decomposition_is_cached_by_hash_and_options():
    shape = _l_prism()
    _, first = _scene(shape)
    _, second = _scene(shape)
    assert not first.cached and second.cached and second.parts == first.parts
    assert len(list(cache_dir().glob("*.npz"))) == 1
    _, other = _scene(shape, decomposition=Decomposition(threshold=0.2))
    assert not other.cached and len(list(cache_dir().glob("*.npz"))) == 2


def test_mjcf_carries_the_meshes_and_reloads(tmp_path, monkeypatch):
    shape = _l_prism()
    s, info = _scene(shape)
    m0 = s.compile()
    inline = mujoco.MjModel.from_xml_string(s.to_xml())
    assert inline.nmesh == info.parts and inline.body_mass[1] == pytest.approx(m0.body_mass[1])
    # files next to the scene: written into asset_dir, referenced by name
    out = tmp_path / "scene"
    s2, info2 = _scene(shape, asset_dir=out)
    s2.compile()
    (out / "scene.xml").write_text(s2.to_xml())
    monkeypatch.chdir(tmp_path)  # anywhere else
    assert sorted(p.name for p in out.glob("*.stl")) == sorted(f"{n}.stl" for n in info2.mesh_names)
    assert "meshdir" not in s2.to_xml() and 'file="object0.stl"' in s2.to_xml()
    back = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))  # resolved next to the XML
    assert back.nmesh == info2.parts
    def verts(model):  # the set of vertices (STL files order and repeat them differently)
        return np.unique(np.round(model.mesh_vert, 5), axis=0)

    assert np.allclose(verts(back), verts(m0), atol=2e-5)  # STL is float32
    assert back.body_mass[1] == pytest.approx(m0.body_mass[1])


def test_l_prism_mesh_is_planned_certified_and_delivered(tmp_path):
    """End to end: an L-prism STL is planned, certified and carried over the ridge."""
    from robocage.planner import plan
    from robocage.sim.scene import build_scene

    stl = tmp_path / "l_prism.stl"
    trimesh.creation.extrude_polygon(shapely.Polygon(L_FOOT), 0.3).export(stl)
    shape = from_mesh(stl)
    p = plan(shape, robot_count=4)
    pos = np.asarray(p.robot_positions if hasattr(p, "robot_positions") else p.positions)
    assert str(getattr(p.verdict, "value", p.verdict)) == "caged"
    scene = build_scene(shape, pos)
    if scene.solid != "mesh":
        pytest.skip("this simulation builds mesh shapes as extruded prisms (mesh support "
                    "lands with the sim package)")
    assert scene.model.nmesh >= 2  # CoACD parts of the L
    from robocage.sim import EpisodeSpec, run_episode

    res = run_episode(EpisodeSpec(shape_spec=str(stl), robot_count=4, max_time=60.0), p)
    assert str(getattr(res.outcome, "value", res.outcome)) == "delivered"
