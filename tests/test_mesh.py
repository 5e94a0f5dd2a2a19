"""Meshes as caging objects: sections checked against analytic shapes and brute force."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
import shapely
import trimesh

from robocage.errors import InvalidParameterError, InvalidShapeError, MeshError, ShapeFileError
from robocage.shapes import MultiPiece, Polygon, circle, from_mesh, parse_shape, rectangle, shape_from_json

H = 0.28  # robot height (m)


def _box(ex=(1.0, 0.6, 0.4)):
    return trimesh.creation.box(ex)


def _overhang():
    """An x-z profile (notch under an overhang) extruded 0.6 m along y.

    Below z = 0.35 the solid spans x 0..1; above it (0.35..0.5) it overhangs to x = 1.6.
    """
    prof = shapely.Polygon([(0, 0), (1, 0), (1, 0.35), (1.6, 0.35), (1.6, 0.5), (0, 0.5)])
    m = trimesh.creation.extrude_polygon(prof, 0.6)
    m.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))
    return m  # y runs -0.6..0, z 0..0.5


def _same_polygon(a: shapely.Polygon, b: shapely.Polygon, tol: float) -> None:
    """Each within ``tol`` (m) of the other (boundaries, not only vertices)."""
    assert a.buffer(tol, quad_segs=2).covers(b) and b.buffer(tol, quad_segs=2).covers(a)
    assert abs(a.area - b.area) <= tol * max(1.0, a.length)


def test_box_section_is_exactly_the_rectangle():
    s = from_mesh(_box())
    ref = rectangle(1.0, 0.6)
    assert isinstance(s, Polygon) and s.solid == "mesh" and s.planar_mode == "band"
    _same_polygon(s.to_shapely(), ref.to_shapely(), 1e-9)
    # the same vertices in the same order (canonical first vertex), to 1e-9
    assert np.allclose(s.vertices, ref.vertices, atol=1e-9, rtol=0)
    assert s.height == pytest.approx(0.4, abs=1e-12)
    src = s.source
    assert src.faces == 12 and src.units == "m" and src.up == "z"
    assert src.section_area == pytest.approx(0.6, abs=1e-12)
    assert src.volume == pytest.approx(0.24, abs=1e-12)


def test_box_stl_in_millimetres_and_y_up(tmp_path):
    mm = _box((1000.0, 600.0, 400.0))
    mm.apply_translation([0, 0, 500.0])  # floating: it is put on the ground
    f = tmp_path / "box_mm.stl"
    mm.export(f)
    s = from_mesh(f, units="mm")
    assert np.allclose(s.vertices, rectangle(1.0, 0.6).vertices, atol=1e-9, rtol=0)
    assert s.source.file == str(f)
    assert s.source.sha256 == hashlib.sha256(f.read_bytes()).hexdigest()
    v, _ = s.source.mesh()
    assert v[:, 2].min() == 0.0 and v[:, 2].max() == pytest.approx(0.4)
    # in metres the same file is a 1 km box: a different shape, said in the source
    big = from_mesh(f, units="m")
    assert big.area == pytest.approx(600_000.0)
    # y-up file: (x, y, z) -> (x, -z, y); its ground plane is the file's x-z plane
    yup = _box((1.0, 0.4, 0.6))
    g = tmp_path / "box_yup.glb"
    yup.export(g)
    sy = from_mesh(g, up="y")
    # glTF stores float32: 0.3 is 0.30000001
    assert np.allclose(sy.vertices, rectangle(1.0, 0.6).vertices, atol=1e-7, rtol=0)
    assert sy.height == pytest.approx(0.4, abs=1e-7)
    # every command's parser takes the path and the options
    ps = parse_shape(str(f), units="mm")
    assert np.allclose(ps.vertices, s.vertices)
    with pytest.raises(InvalidParameterError, match="units"):
        from_mesh(f, units="inch")
    with pytest.raises(InvalidParameterError, match="mesh files only"):
        parse_shape("rect:1,0.6", units="mm")


def test_box_mesh_plans_like_the_rectangle():
    from robocage.planner import plan

    a = plan(from_mesh(_box()))
    b = plan(rectangle(1.0, 0.6))
    ka = getattr(a, "robot_count", None) or a.k
    kb = getattr(b, "robot_count", None) or b.k
    assert ka == kb
    pa = np.asarray(getattr(a, "robot_positions", None) if hasattr(a, "robot_positions")
                    else a.positions)
    pb = np.asarray(getattr(b, "robot_positions", None) if hasattr(b, "robot_positions")
                    else b.positions)
    assert np.abs(pa - pb).max() <= 1e-3


@pytest.mark.parametrize("subdivisions", [4, 5])
def test_icosphere_band_radius_within_chord_error(subdivisions):
    R = 0.5
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=R)
    edges = m.vertices[m.edges_unique]
    e_max = float(np.linalg.norm(edges[:, 0] - edges[:, 1], axis=1).max())
    chord = R * (1 - math.cos(math.asin(min(1.0, e_max / (2 * R)))))  # sagitta of an edge
    # the mesh's lowest point may sit up to `chord` above the true pole
    s = from_mesh(m)
    true_r = math.sqrt(R**2 - (R - H) ** 2)  # 0.449 m: the section at z = h
    rr = np.hypot(*s.centred().vertices.T)
    slope = (R - H) / true_r  # d(radius)/d(height) at z = h
    tol = chord + slope * chord + 1e-12
    assert abs(rr.max() - true_r) <= tol and abs(rr.min() - true_r) <= 2 * tol
    assert abs(true_r - 0.449) < 5e-4
    proj = from_mesh(m, planar_mode="projection")
    assert np.hypot(*proj.centred().vertices.T).max() == pytest.approx(R, abs=chord + 1e-12)


def test_cylinder_mesh_matches_circle():
    sections = 256
    s = from_mesh(trimesh.creation.cylinder(radius=1.0, height=0.4, sections=sections))
    rr = np.hypot(*s.vertices.T)
    assert len(s.vertices) == sections
    assert np.allclose(rr, 1.0, atol=1e-12)  # the vertices are on the circle
    ref = circle(1.0).to_shapely(quad_segs=sections // 4)
    # the inscribed polygons of the same circle differ by at most the chord error
    _same_polygon(s.to_shapely(), ref, 1 - math.cos(math.pi / sections) + 1e-12)
    assert s.area == pytest.approx(math.pi, rel=1e-3)


def test_band_and_projection_of_an_overhang():
    m = _overhang()
    band = from_mesh(m)
    proj = from_mesh(m, planar_mode="projection")
    # band: only the part below the robots' top, x 0..1; projection: out to x = 1.6
    _same_polygon(band.to_shapely(), shapely.box(0, -0.6, 1.0, 0.0), 1e-9)
    _same_polygon(proj.to_shapely(), shapely.box(0, -0.6, 1.6, 0.0), 1e-9)
    assert band.planar_mode == "band" and proj.planar_mode == "projection"
    # robots taller than the notch touch the overhang too
    tall = from_mesh(m, robot_height=0.4)
    _same_polygon(tall.to_shapely(), proj.to_shapely(), 1e-9)


def test_section_against_brute_force_slices():
    """The band of a non-convex, slanted solid against the union of many thin slices."""
    rng = np.random.default_rng(7)
    base = shapely.Polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    m = trimesh.creation.extrude_polygon(base, 0.6)
    # shear in x with height: the section grows in the band
    shear = np.eye(4)
    shear[0, 2] = 0.5
    m.apply_transform(shear)
    m.apply_transform(trimesh.transformations.rotation_matrix(rng.uniform(0, 6), [0, 0, 1]))
    s = from_mesh(m)
    v = m.vertices - [0, 0, m.vertices[:, 2].min()]
    m2 = trimesh.Trimesh(v, m.faces)
    slices = []
    for z in np.linspace(0, H, 57):
        sec = m2.section(plane_origin=[0, 0, z], plane_normal=[0, 0, 1])
        if sec is not None:
            planar, _ = sec.to_2D(to_2D=np.eye(4))
            slices.extend(planar.polygons_full)
    ref = shapely.union_all(slices)
    # slices every 5 mm of height: the shear moves the section 0.5 * 5 mm between them
    _same_polygon(s.to_shapely(), ref, 0.5 * H / 56 + 1e-9)
    assert s.to_shapely().buffer(1e-9).covers(ref)
    assert s.area == pytest.approx(3.0 + 0.5 * H * 2.0, abs=1e-9)  # the L swept by 0.14 m


def test_holes_are_filled_and_recorded():
    thin = from_mesh(trimesh.creation.annulus(r_min=0.1, r_max=0.5, height=0.2, sections=64))
    (hole,) = thin.source.holes_filled
    assert not hole["robot_fits"] and hole["inscribed_radius"] < 0.15
    assert thin.area == pytest.approx(shapely.Polygon(thin.vertices).area)
    wide = from_mesh(trimesh.creation.annulus(r_min=0.3, r_max=0.5, height=0.2, sections=64))
    (hole,) = wide.source.holes_filled
    assert hole["robot_fits"] and hole["inscribed_radius"] == pytest.approx(0.3, abs=0.01)


def test_json_round_trip_reloads_the_mesh(tmp_path, monkeypatch):
    f = tmp_path / "l.obj"
    _overhang().export(f)
    s = from_mesh(f, mass=3.0)
    data = json.loads(json.dumps(s.to_json()))
    assert data["source"]["file"] == str(f) and data["mass"] == 3.0
    assert data["centroid"] == pytest.approx(list(s.centroid))
    back = shape_from_json(data)
    assert np.array_equal(back.vertices, s.vertices) and back.solid == "mesh"
    v0, f0 = s.source.mesh()
    v1, f1 = back.source.mesh()  # read again from the file
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)
    # a relative path still reloads from another working directory
    monkeypatch.chdir(tmp_path)
    rel = from_mesh("l.obj")
    monkeypatch.chdir("/")
    v2, _ = shape_from_json(json.loads(json.dumps(rel.to_json()))).source.mesh()
    assert np.array_equal(v2, v0) and rel.source.file == "l.obj"
    f.write_text(f.read_text() + "\n# edited\n")
    again = shape_from_json(data)
    with pytest.raises(MeshError, match="changed"):
        again.source.mesh()


def _one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and 0 < len(msg) < 300
    return msg


def test_bad_meshes_are_one_line_mesh_errors(tmp_path):
    empty = tmp_path / "empty.stl"
    empty.write_bytes(b"")
    garbage = tmp_path / "garbage.ply"
    garbage.write_text("this is not a mesh at all\n")
    flat = _box((1.0, 1.0, 1.0))
    flat.vertices[:, 2] = 0.0  # top and bottom coincide
    shell = trimesh.creation.icosphere(subdivisions=2)
    shell.update_faces(shell.triangles_center[:, 2] < 0.3)  # an open bowl
    cases = [(empty, "empty"), (garbage, "no triangles|not a readable"), (flat, "zero volume"),
             (tmp_path / "missing.stl", "not found"), (tmp_path, "directory")]
    for src, word in cases:
        with pytest.raises(MeshError, match=word) as exc:
            from_mesh(src)
        _one_line(exc)
    with pytest.raises(ShapeFileError):  # MeshError is a ShapeFileError (and an OSError)
        parse_shape(str(garbage))


def test_mesh_height_comes_from_the_mesh_and_mass_can_be_set():
    s = from_mesh(_box())
    with pytest.raises(InvalidShapeError, match="height of a mesh"):
        s.with_height(1.0)
    assert s.with_mass(7.0).mass == 7.0 and s.with_mass(7.0).source is s.source
    moved = from_mesh(_box().apply_translation([3.0, 1.0, 0.0]))
    assert moved.source is not None and moved.centred().source is None  # never a shifted mesh


def test_repairable_hole_is_repaired():
    m = _box()
    m.update_faces(np.arange(len(m.faces)) != 0)  # one triangle missing
    s = from_mesh(m)
    assert "filled holes" in s.source.repairs
    assert np.allclose(s.vertices, rectangle(1.0, 0.6).vertices, atol=1e-9)


def test_a_table_section_is_its_legs():
    legs = [trimesh.creation.box((0.1, 0.1, 0.5),
                                 transform=trimesh.transformations.translation_matrix([x, y, 0.25]))
            for x in (0, 1) for y in (0, 1)]
    top = trimesh.creation.box((1.2, 1.2, 0.1),
                               transform=trimesh.transformations.translation_matrix([0.5, 0.5, 0.55]))
    table = trimesh.boolean.union(legs + [top])
    band = from_mesh(table)
    assert isinstance(band, MultiPiece) and len(band.pieces) == 4
    assert band.area == pytest.approx(0.04, rel=1e-6)
    got = sorted(np.round([p.centroid for p in band.pieces], 5).tolist())
    assert np.allclose(got, [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]], atol=1e-5)
    assert from_mesh(table, planar_mode="projection").area == pytest.approx(1.44, abs=1e-6)


def test_rigid_motion_in_the_plane_moves_the_section():
    m = _overhang()
    s0 = from_mesh(m)
    T = trimesh.transformations.rotation_matrix(0.7, [0, 0, 1])
    T[:3, 3] = [10.0, 5.0, 2.0]
    s1 = from_mesh(m.copy().apply_transform(T))
    moved = shapely.affinity.rotate(s0.to_shapely(), 0.7, origin=(0, 0), use_radians=True)
    moved = shapely.affinity.translate(moved, 10.0, 5.0)
    _same_polygon(s1.to_shapely(), moved, 1e-9)


def test_overhang_band_and_projection_plans_are_the_plans_of_their_sections():
    """Band: the robots see the 1.0 x 0.6 block under the overhang; projection: 1.6 x 0.6.
    Each plan is the rectangle's plan moved by the section's offset (user frame kept)."""
    from robocage.planner import plan

    def pos(p):
        return np.asarray(p.robot_positions if hasattr(p, "robot_positions") else p.positions)

    m = _overhang()
    band = plan(from_mesh(m), robot_count=4)
    ref = plan(rectangle(1.0, 0.6), robot_count=4)
    assert np.abs(pos(band) - [0.5, -0.3] - pos(ref)).max() <= 1e-3
    proj = plan(from_mesh(m, planar_mode="projection"), robot_count=5, samples=200)
    ref5 = plan(rectangle(1.6, 0.6), robot_count=5, samples=200)
    assert np.abs(pos(proj) - [0.8, -0.3] - pos(ref5)).max() <= 1e-3
    assert pos(proj)[:, 0].max() > 1.6 > pos(band)[:, 0].max()  # robots go round the overhang


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "glb", "gltf", "off"])
def test_every_mesh_format_reads_the_box(tmp_path, ext, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a .gltf export writes its buffers next to it
    f = tmp_path / f"box.{ext}"
    _box().export(f)
    s = parse_shape(str(f))
    assert s.solid == "mesh" and s.source.faces == 12
    assert np.allclose(s.vertices, rectangle(1.0, 0.6).vertices, atol=1e-7, rtol=0)


def test_overlapping_layers_are_united_exactly():
    """A block with a through slot at z 0.1..0.2: the slot's roof (down-facing) projects
    onto the bottom face, so the pieces overlap and the per-patch union is used."""
    from robocage.shapes._section import down_pieces, project_union

    block = trimesh.creation.box((1.0, 0.6, 0.4),
                                 transform=trimesh.transformations.translation_matrix([0, 0, 0.2]))
    slot = trimesh.creation.box((0.8, 1.0, 0.1),
                                transform=trimesh.transformations.translation_matrix([0.2, 0, 0.15]))
    m = block.difference(slot)  # the boolean engine works in float32: 0.3 is 0.30000001
    geom, method = project_union(down_pieces(m.vertices, m.faces, H))
    assert method in ("patches", "overlay")
    _same_polygon(geom, shapely.box(-0.5, -0.3, 0.5, 0.3), 1e-7)
    s = from_mesh(m)
    _same_polygon(s.to_shapely(), shapely.box(-0.5, -0.3, 0.5, 0.3), 1e-7)
    # robots lower than the slot's floor see the same; a section just inside the slot
    # (z = 0.1..0.15) is still the whole footprint, the bottom slab being under it
    _same_polygon(from_mesh(m, robot_height=0.15).to_shapely(), s.to_shapely(), 1e-9)


def test_json_shape_file_naming_a_mesh(tmp_path):
    (tmp_path / "parts").mkdir()
    _box((1000.0, 600.0, 400.0)).export(tmp_path / "parts" / "box.stl")
    doc = tmp_path / "parts" / "box.json"
    doc.write_text(json.dumps({"type": "mesh", "file": "box.stl", "units": "mm", "mass": 4.0}))
    s = parse_shape(str(doc))
    assert np.allclose(s.vertices, rectangle(1.0, 0.6).vertices, atol=1e-9)
    assert s.mass == 4.0 and s.source.units == "mm"
    doc.write_text(json.dumps({"type": "mesh", "file": "box.stl", "scale": 2}))
    with pytest.raises(InvalidShapeError, match="unknown key"):
        parse_shape(str(doc))


def test_random_prisms_section_to_their_footprint():
    """Seeded random star-shaped prisms, rotated and moved: the band is the footprint."""
    rng = np.random.default_rng(12)
    for _ in range(8):
        n = int(rng.integers(5, 14))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.uniform(0.3, 1.0, n)
        foot = shapely.Polygon(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
        if not foot.is_valid:
            continue
        m = trimesh.creation.extrude_polygon(foot, float(rng.uniform(0.05, 1.0)))
        th, dx, dy, dz = rng.uniform(0, 6), *rng.uniform(-5, 5, 2), rng.uniform(-2, 2)
        T = trimesh.transformations.rotation_matrix(th, [0, 0, 1])
        T[:3, 3] = [dx, dy, dz]
        m.apply_transform(T)
        ref = shapely.affinity.translate(
            shapely.affinity.rotate(foot, th, origin=(0, 0), use_radians=True), dx, dy)
        for mode in ("band", "projection"):
            _same_polygon(from_mesh(m, planar_mode=mode).to_shapely(), ref, 1e-9)
