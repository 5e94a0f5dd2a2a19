"""Real files as they ship: several bodies, open shells, decomposition gaps, nested pieces.

Every case is made by a seeded generator and checked against an independent reference:
the section of the fused solid against the shapely union of the bodies' own sections (each
body alone is one clean convex solid, whose section is exact), volumes against the boolean
union's analytic value, distances against the construction.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import trimesh

from robocage.minkowski import boundary_samples
from robocage.shapes import MultiPiece, Polygon, from_mesh, parse_shape
from robocage.shapes._bodies import one_solid


def _box(size, at):
    return trimesh.creation.box(size).apply_translation(np.asarray(at, float) + 0.5 * np.asarray(size))


def _section_reference(bodies, zmax=0.28):
    """Union of each convex body's exact slab section (a convex polygon: hull of the clip)."""
    polys = []
    for b in bodies:
        sl = b.slice_plane([0, 0, zmax], [0, 0, -1], cap=True) if b.bounds[1][2] > zmax else b
        if sl is None or len(sl.vertices) == 0:
            continue
        polys.append(shapely.MultiPoint(sl.vertices[:, :2]).convex_hull)
    return shapely.union_all(polys)


@pytest.mark.parametrize("seed", range(4))
def test_overlapping_convex_hulls_fuse_into_one_object(seed):
    rng = np.random.default_rng(seed)
    bodies = []
    for _ in range(rng.integers(3, 7)):  # a chain of overlapping random hulls on the ground
        c = np.array([0.0, 0.0]) if not bodies else bodies[-1].centroid[:2] + rng.uniform(-0.15, 0.15, 2)
        pts = np.column_stack([c + rng.uniform(-0.2, 0.2, (12, 2)), rng.uniform(0.0, 0.5, 12)])
        pts[:3, 2] = 0.0
        bodies.append(trimesh.convex.convex_hull(pts))
    zmin = min(b.bounds[0][2] for b in bodies)
    mesh = trimesh.util.concatenate(bodies)
    shape = from_mesh(mesh)
    src = shape.source
    assert src.bodies.found == len(bodies) and src.bodies.fused in ("union", "single")
    ref = _section_reference([b.copy().apply_translation([0, 0, -zmin]) for b in bodies])
    got = shape.to_shapely()
    # the fused section is the union of the bodies' sections, holes filled
    assert got.symmetric_difference(shapely.Polygon(ref.exterior)).area < 1e-6 * ref.area
    # the solid's volume is the union's, less than the sum when the hulls overlap
    total = sum(b.volume for b in bodies)
    assert src.volume <= total * (1 + 1e-9)


def test_blocks_touching_face_to_face_are_one_object():
    a = _box((0.4, 0.4, 0.3), (0.0, 0.0, 0.0))
    b = _box((0.4, 0.4, 0.3), (0.4, 0.0, 0.0))  # shares the face x = 0.4
    s = from_mesh(trimesh.util.concatenate([a, b]))
    assert s.source.bodies.found == 2 and s.source.bodies.objects == 1
    assert s.area == pytest.approx(0.32, rel=1e-9)


@pytest.mark.parametrize("gap", [2e-6, 5e-5, 3e-4])
def test_decomposition_gaps_are_welded_and_reported(gap):
    a = _box((0.4, 0.4, 0.3), (0.0, 0.0, 0.0))
    b = _box((0.4, 0.4, 0.3), (0.4 + gap, 0.0, 0.0))
    s = from_mesh(trimesh.util.concatenate([a, b]))
    src = s.source
    # a gap below the weld is a decomposition's gap: the bodies count as touching
    assert src.bodies.objects == 1 and src.bodies.found == 2
    # welded by at least half the gap, at most the weld limit (0.005 r), and within it
    assert 0.5 * gap <= src.weld <= 0.005 * 0.15 + 1e-12
    true = shapely.union(a_sec := shapely.box(0, 0, 0.4, 0.4), shapely.box(0.4 + gap, 0, 0.8 + gap, 0.4))
    got = s.to_shapely()
    assert got.covers(a_sec) and got.hausdorff_distance(true) <= src.weld + 1e-9
    assert "separate objects" not in src.bodies.describe()


def test_separate_objects_beyond_the_weld_are_one_object_of_two_pieces():
    a = _box((0.4, 0.4, 0.3), (0.0, 0.0, 0.0))
    b = _box((0.4, 0.4, 0.3), (0.5, 0.0, 0.0))
    s = from_mesh(trimesh.util.concatenate([a, b]))
    assert isinstance(s, MultiPiece) and len(s.pieces) == 2 and s.source.weld == 0.0
    assert s.source.bodies.objects == 2 and s.source.bodies.gap == pytest.approx(0.1, rel=1e-9)
    assert "0.1 m apart" in s.source.bodies.describe()
    assert s.gaps()[0, 1] == pytest.approx(0.1, rel=1e-9)


def test_open_shells_close_together_or_are_hulled():
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    # the panels of one shell, each its own body (vertices not shared, as at texture
    # seams): merged by position into the closed shell
    panels = [trimesh.Trimesh(ball.vertices[f], np.arange(3).reshape(1, 3), process=False)
              for f in ball.faces]
    solid, rep = one_solid(trimesh.util.concatenate(panels))
    assert rep.found == 1 and rep.hulled == 0 and rep.dropped == 0
    assert solid.volume == pytest.approx(ball.volume, rel=1e-6)
    # a box with one face missing: closed by filling the hole
    box = trimesh.creation.box((0.5, 0.5, 0.5))
    box.update_faces(box.face_normals[:, 2] < 0.5)
    solid, rep = one_solid(box)
    assert rep.closed == 1 and solid.volume == pytest.approx(0.125, rel=1e-9)
    # a bowl (an open shell that no hole filling closes simply) is hulled, and said so
    bowl = ball.copy()
    bowl.update_faces(bowl.triangles_center[:, 2] < 0.1)
    shape = from_mesh(bowl)
    assert "hulled open bodies" in shape.source.repairs or "filled holes" in shape.source.repairs
    assert shape.area > 0


def test_a_piece_inside_a_hole_is_filled_with_the_hole():
    ring = trimesh.creation.annulus(r_min=0.3, r_max=0.5, height=0.2).apply_translation([0, 0, 0.1])
    stud = trimesh.creation.cylinder(radius=0.1, height=0.2).apply_translation([0, 0, 0.1])
    s = from_mesh(trimesh.util.concatenate([ring, stud]))
    assert s.area == pytest.approx(np.pi * 0.25, rel=2e-2)  # the outer disk, hole and stud filled


@pytest.mark.parametrize("seed", range(6))
def test_samples_near_flat_concave_vertices_stay_on_the_grown_outline(seed):
    rng = np.random.default_rng(seed)
    dent = 10.0 ** rng.uniform(-12, -7)
    x = rng.uniform(0.1, 0.3)
    poly = parse_shape(f"polygon:0,0;{x},0;{x + 0.001},{dent};0.4,0;0.4,0.4;0,0.4")
    s = boundary_samples(poly, 0.15)
    d = poly.signed_distance(s.points)
    assert np.all(np.abs(d - 0.15) < 1e-6)


def test_samples_at_a_nanometre_edge_with_a_reflex_turn_stay_on_the_outline():
    # a mesh section's 5 nm edge turning 0.3 rad the wrong way passes the cross-product
    # convexity test; the exact convex sampler must not be used on it
    a = np.array([0.3, 0.0])
    d = 5e-9 * np.array([np.cos(0.3), np.sin(0.3)])
    v = np.array([[0, 0], a, a + d, [0.6, 0.0], [0.6, 0.5], [0, 0.5]])
    poly = Polygon(v)
    s = boundary_samples(poly, 0.15)
    assert np.all(np.abs(poly.signed_distance(s.points) - 0.15) < 1e-6)
