"""Objects of several rigid pieces (a table's legs): shapes, C-obstacles, certificate, plans.

The certificate is checked against the grid reference (its own numpy clearance, min over
the pieces), against monotonicity (robots that cage one piece cage the whole object), and
under rigid motions; plans against an independent check of their formation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import trimesh

import robocage
from robocage import reference
from robocage.cspace import cage_tolerance, check_cage
from robocage.errors import InvalidShapeError
from robocage.minkowski import boundary_samples, dilate
from robocage.shapes import MultiPiece, Polygon, from_mesh, parse_shape, shape_from_json


def _square(x, y, w):
    return [[x, y], [x + w, y], [x + w, y + w], [x, y + w]]


def _random_pieces(seed: int) -> MultiPiece:
    """2-4 random convex pieces, 2 cm to 40 cm apart (seeded)."""
    rng = np.random.default_rng(seed)
    polys: list[shapely.Polygon] = []
    while len(polys) < int(rng.integers(2, 5)):
        c = rng.uniform(-0.4, 0.4, 2)
        pts = c + rng.uniform(-0.15, 0.15, (8, 2))
        hull = shapely.MultiPoint(pts).convex_hull
        if hull.area < 0.004 or any(hull.distance(p) < 0.02 for p in polys):
            continue
        polys.append(hull)
    return MultiPiece([np.asarray(p.exterior.coords)[:-1] for p in polys], name=f"pieces-{seed}")


def _ring(k, a, phase, c):
    t = phase + 2 * np.pi * np.arange(k) / k
    return np.column_stack([c[0] + a * np.cos(t), c[1] + a * np.sin(t)])


def test_pieces_are_validated():
    with pytest.raises(InvalidShapeError, match="at least 2"):
        MultiPiece([_square(0, 0, 1)])
    with pytest.raises(InvalidShapeError, match="touch or overlap"):
        MultiPiece([_square(0, 0, 1), _square(1, 0, 1)])
    s = parse_shape("pieces:0,0;1,0;1,1;0,1|2,0;3,0;3,1;2,1")
    assert isinstance(s, MultiPiece) and s.area == pytest.approx(2.0)
    back = shape_from_json(s.to_json())
    assert isinstance(back, MultiPiece) and np.allclose(back.pieces[1].vertices, s.pieces[1].vertices)


@pytest.mark.parametrize("seed", range(5))
def test_dilation_is_the_union_of_the_pieces_dilations(seed):
    s = _random_pieces(seed)
    # fine GEOS buffers on both sides of the true set (chords / a radius past the tangents)
    exact = shapely.union_all([p.to_shapely().buffer(0.15, quad_segs=256) for p in s.pieces])
    big = shapely.union_all([p.to_shapely().buffer(0.15 / math.cos(math.pi / 512), quad_segs=256)
                             for p in s.pieces])
    inner = dilate(s, 0.15, inscribed=True).polygon
    outer = dilate(s, 0.15, inscribed=False).polygon
    assert inner.difference(big).area < 1e-12 and exact.difference(outer).area < 1e-12
    assert outer.area - inner.area < 2e-3 * exact.length
    d = s.signed_distance(np.array([[5.0, 5.0]]))[0]
    assert d == pytest.approx(min(p.to_shapely().distance(shapely.Point(5, 5)) for p in s.pieces))


def test_boundary_samples_of_joined_pieces_lie_on_the_grown_outline():
    s = MultiPiece([_square(0, 0, 0.4), _square(0.45, 0.0, 0.4)])  # 5 cm gap < 2r: joined
    bs = boundary_samples(s, 0.15)
    assert np.all(np.abs(s.signed_distance(bs.points) - 0.15) < 1e-6)
    far = MultiPiece([_square(0, 0, 0.4), _square(1.0, 0.0, 0.4)])
    with pytest.raises(InvalidShapeError, match="separate parts"):
        boundary_samples(far, 0.15)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_random_pieces_never_contradict_the_reference(seed):
    # even seeds: a tight ring (gaps of 1-20 cm between robots, mostly caged); odd seeds: a
    # loose ring of 4-8 robots (mostly escapes)
    s = _random_pieces(seed)
    rng = np.random.default_rng(100 + seed)
    c = np.asarray(s.centroid)
    rho = float(max(np.hypot(*(p.vertices - c).T).max() for p in s.pieces))
    r = 0.1
    if seed % 2 == 0:
        a = rho + r + rng.uniform(0.005, 0.05)
        gap = rng.uniform(0.01, 0.2)
        k = int(math.ceil(math.pi / math.asin(min(1.0, (2 * r + gap) / (2 * a)))))
    else:
        k = int(rng.integers(4, 9))
        a = rho + 0.1 + rng.uniform(0.0, 0.1)
    robots = _ring(k, a, rng.uniform(0, 2 * np.pi), c)
    assert reference.clearance(s, robots, r, np.array([[0.0, 0.0, 0.0]]))[0] > 1e-3
    fast = check_cage(s, robots, r)
    ref = reference.reference_cage(s, robots, r, band=0.05)
    assert {fast.verdict, ref.verdict} != {"caged", "escapes"}, (fast.verdict, ref.verdict)
    # the slab engine alone (no combinatorial proof), on the pieces' C-obstacles
    slab = check_cage(s, robots, r, combinatorial=False, find_escape=False)
    assert slab.verdict in ("caged", "uncertain")
    assert not (slab.verdict == "caged" and "escapes" in (fast.verdict, ref.verdict))
    if seed % 2 == 0 and ref.verdict == "caged":
        assert fast.verdict == "caged"


def test_robots_caging_one_piece_cage_the_object():
    a = Polygon(_square(-0.2, -0.2, 0.4))
    b = _square(1.2, -0.1, 0.2)  # far from the ring around a
    robots = _ring(6, 0.45, 0.1, (0.0, 0.0))
    alone = check_cage(a, robots, 0.15)
    both = check_cage(MultiPiece([a, b]), robots, 0.15)
    assert alone.verdict == "caged" and both.verdict == "caged"
    # a larger object has fewer free placements: its tolerance is at least the piece's
    assert cage_tolerance(MultiPiece([a, b]), robots, 0.15).eps_star >= \
        cage_tolerance(a, robots, 0.15).eps_star - 2e-3


def test_a_gap_wide_enough_for_a_robot_lets_the_object_pass_over_it():
    # two bars with a 0.5 m gap, one robot in the gap: the object slides along the gap
    s = MultiPiece([[[-1, -0.5], [1, -0.5], [1, -0.25], [-1, -0.25]],
                    [[-1, 0.25], [1, 0.25], [1, 0.5], [-1, 0.5]]])
    res = check_cage(s, [[0.0, 0.0]], 0.15)
    assert res.verdict == "escapes"


@pytest.mark.parametrize("seed", [1, 4])
def test_verdict_and_tolerance_are_rigid_motion_invariant(seed):
    s = _random_pieces(seed)
    c = np.asarray(s.centroid)
    rho = float(max(np.hypot(*(p.vertices - c).T).max() for p in s.pieces))
    robots = _ring(8, rho + 0.12, 0.3, c)
    t, (dx, dy) = 0.7, (3.0, -2.0)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    moved = MultiPiece([p.vertices @ rot.T + (dx, dy) for p in s.pieces])
    a = cage_tolerance(s, robots, 0.1)
    b = cage_tolerance(moved, robots @ rot.T + (dx, dy), 0.1)
    assert a.verdict_at_zero == b.verdict_at_zero
    assert a.eps_star == pytest.approx(b.eps_star, abs=2e-3)


def test_plan_of_two_close_pieces_is_certified_on_the_pieces():
    s = MultiPiece([_square(0, 0, 0.3), _square(0.35, 0.0, 0.3)], name="two blocks")
    plan = robocage.plan(s)
    assert plan.verdict == "caged" and plan.eps_star >= 0.01
    assert "envelope" in plan.params["planning_shape"]
    pos = plan.robot_positions
    assert np.min(s.signed_distance(pos)) >= 0.15 - 1e-9
    assert check_cage(s, pos, 0.15).verdict == "caged"  # an independent call
    assert check_cage(s, pos, 0.15 - plan.eps_star + 1e-3).verdict == "caged"


def _table(leg: float, span: float, top_z: float = 0.7) -> trimesh.Trimesh:
    parts = [trimesh.creation.box((span + leg, span + leg, 0.05)).apply_translation([0, 0, top_z])]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(trimesh.creation.box((leg, leg, top_z)).apply_translation(
                [sx * span / 2, sy * span / 2, top_z / 2]))
    return trimesh.util.concatenate(parts)


def test_a_table_mesh_is_its_legs_in_the_band_and_its_top_in_projection():
    table = _table(0.25, 0.8)
    band = from_mesh(table)
    assert isinstance(band, MultiPiece) and len(band.pieces) == 4
    assert band.area == pytest.approx(4 * 0.25**2, rel=1e-6)
    assert band.source.bodies.objects == 1  # legs and top overlap: one object
    proj = from_mesh(table, planar_mode="projection")
    assert isinstance(proj, Polygon) and proj.area == pytest.approx(1.05**2, rel=1e-6)


@pytest.mark.slow
def test_a_table_is_planned_and_certified_on_its_legs():
    legs = from_mesh(_table(0.3, 0.75))
    plan = robocage.plan(legs)
    assert plan.verdict == "caged"
    assert check_cage(legs, plan.robot_positions, 0.15).verdict == "caged"
    again = robocage.Plan.from_json(plan.to_json()) if hasattr(robocage, "Plan") else None
    if again is not None:
        assert isinstance(again.shape, MultiPiece)


def test_envelope_of_slender_pieces_is_their_hull():
    # four 2 cm legs on a 1 m square: no closing joins them (the shrink separates them again)
    thin = MultiPiece([_square(x, y, 0.02) for x in (0.0, 1.0) for y in (0.0, 1.0)])
    env, rad = thin.envelope()
    assert rad == math.inf and env.to_shapely().covers(thin.to_shapely())
    assert env.area == pytest.approx(1.02**2, rel=1e-6)
    # chunky pieces close together: a closing joins them, far smaller than the hull
    chunky = MultiPiece([_square(0, 0, 0.3), _square(0.35, 0.0, 0.3)])
    env2, rad2 = chunky.envelope()
    assert 0.025 <= rad2 <= 0.05 and env2.to_shapely().covers(chunky.to_shapely())
