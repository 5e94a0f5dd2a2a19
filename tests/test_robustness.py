"""Difference-body depth, e_t and scatter against independent references."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from robocage.errors import InvalidInputError
from robocage.minkowski import boundary_samples
from robocage.robustness import (
    adjacent_distances,
    convex_pieces,
    convex_signed_distance,
    difference_body,
    pair_tables,
    scatter,
    translational_robustness,
)
from robocage.shapes import Disk, Polygon, polygon, rectangle, regular_polygon, rotation

L_SHAPE = polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], name="L")


def _support_depth(vertices, r, v, m=20000):
    """depth(v) for a convex D = min_u h_D(u) - <u, v>, h_D(u) = h_O(u) + h_O(-u) + 2r."""
    t = np.linspace(0, 2 * math.pi, m, endpoint=False)
    u = np.column_stack([np.cos(t), np.sin(t)])
    proj = vertices @ u.T  # (V, m)
    h = proj.max(axis=0) - proj.min(axis=0) + 2 * r
    return (h[None, :] - v @ u.T).min(axis=1)


def _oplus(shape, r, q=256):
    return shape.to_shapely(quad_segs=q).buffer(r, quad_segs=q) if r > 0 else shape.to_shapely()


def test_disk_depth_is_analytic():
    body = difference_body(Disk(0.5), 0.15)
    v = np.array([[0.0, 0.0], [1.3, 0.0], [0.3, -0.4], [2.0, 2.0]])
    assert np.allclose(body.depth(v), 1.3 - np.hypot(*v.T))
    assert body.exact and body.convex


@pytest.mark.parametrize("shape", [rectangle(1.0, 0.6), regular_polygon(5, 0.5),
                                   polygon([[0, 0], [1.0, 0.1], [0.4, 0.8]])],
                         ids=lambda s: s.name)
@pytest.mark.parametrize("r", [0.0, 0.15])
def test_convex_depth_matches_support_function(shape, r):
    rng = np.random.default_rng(1)
    v = rng.uniform(-1.8, 1.8, size=(300, 2))
    body = difference_body(shape, r)
    assert body.exact
    ref = _support_depth(shape.vertices, r, v)
    assert np.allclose(body.depth(v), ref, atol=2e-4 * (1 + np.abs(v).max()))


@pytest.mark.parametrize("shape", [rectangle(1.0, 0.6), L_SHAPE], ids=lambda s: s.name)
def test_depth_outside_is_minus_distance_between_oplus_copies(shape):
    """For v outside D, -depth(v) = distance between O+ and O+ translated by v."""
    r = 0.15
    body = difference_body(shape, r)
    rng = np.random.default_rng(2)
    ang = rng.uniform(0, 2 * math.pi, 40)
    rad = 2.0 * shape.rho + 2 * r + rng.uniform(0.05, 0.8, 40)
    v = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    a = _oplus(shape, r)
    ref = np.array([-a.distance(shapely.affinity.translate(a, x, y)) for x, y in v])
    got = body.depth(v)
    assert np.all(ref < 0)
    assert np.allclose(got, ref, atol=max(body.error, 1e-6) + 1e-5)


def test_nonconvex_depth_sign_matches_intersection_and_is_lower_bound():
    r = 0.15
    body = difference_body(L_SHAPE, r)
    assert not body.convex and body.error > 0
    a = _oplus(L_SHAPE, r)
    rng = np.random.default_rng(3)
    v = rng.uniform(-3.0, 3.0, size=(200, 2))
    got = body.depth(v)
    meets = np.array([a.intersects(shapely.affinity.translate(a, x, y)) for x, y in v])
    # positive depth implies the two copies overlap (lower bound never claims more)
    assert np.all(meets[got > 1e-6])
    # a gap between the copies implies a non-positive depth
    assert np.all(got[~meets] <= 1e-9)


@st.composite
def star_polygons(draw):
    """Random star-shaped (mostly non-convex) polygons of 5-40 vertices."""
    n = draw(st.integers(5, 40))
    rad = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    a = np.cumsum(gaps) * (2 * math.pi / gaps.sum())  # sorted angles: a simple polygon
    pts = np.column_stack([rad * np.cos(a), rad * np.sin(a)])
    return Polygon(pts)


@settings(max_examples=25, derandomize=True, deadline=None)
@given(star_polygons())
def test_convex_pieces_tile_the_polygon_and_keep_the_kernel(shape):
    """Convex pieces are convex, tile the polygon, and give the same K = O (+) (-O) as
    the brute-force union over all pairs of triangles of its triangulation."""
    from shapely.geometry import MultiPoint

    from robocage.robustness import _nonconvex_kernel, _triangles

    poly = shape.to_shapely()
    pcs = convex_pieces(shape)
    assert len(pcs) <= len(_triangles(shape))
    for pc in pcs:
        cross = [(b - a)[0] * (c - b)[1] - (b - a)[1] * (c - b)[0]
                 for a, b, c in zip(pc, np.roll(pc, -1, 0), np.roll(pc, -2, 0))]
        assert min(cross) >= 0.0  # convex as computed, counter-clockwise
    assert sum(shapely.Polygon(pc).area for pc in pcs) == pytest.approx(poly.area, rel=1e-12)
    assert shapely.union_all([shapely.Polygon(pc) for pc in pcs]).symmetric_difference(
        poly).area <= 1e-12 * poly.area
    tri = _triangles(shape)
    brute = shapely.union_all([MultiPoint((a[:, None] - b[None]).reshape(-1, 2)).convex_hull
                               for a in tri for b in tri])
    k = _nonconvex_kernel(shape)
    assert k.symmetric_difference(brute).area <= 1e-9 * brute.area


def test_convex_pieces_of_an_l_and_a_comb():
    assert len(convex_pieces(L_SHAPE)) == 2
    comb = polygon([[0, 0], [5, 0], [5, 2], [4, 2], [4, 1], [3, 1], [3, 2], [2, 2], [2, 1],
                    [1, 1], [1, 2], [0, 2]])
    assert 4 <= len(convex_pieces(comb)) <= 2 * 4


@pytest.mark.parametrize("ns", [3, 31, 33, 284, 2000])
def test_boundary_distance_grid_equals_the_scan_over_all_segments(ns):
    """The grid-bucketed point-segment distance is bit-identical to the plain scan over
    every segment (points inside, on and far outside the polygon; degenerate segments)."""
    from robocage._kernels.distance import boundary_distance

    rng = np.random.default_rng(ns)
    ang = np.sort(rng.uniform(0, 2 * math.pi, ns))
    rad = rng.uniform(0.3, 1.5, ns)
    a = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    a[ns // 2] = a[ns // 2 - 1]  # a zero-length segment
    b = np.roll(a, -1, axis=0)
    p = np.concatenate([rng.uniform(-1.6, 1.6, (3000, 2)), rng.uniform(-40, 40, (300, 2)),
                        a[:50], 0.5 * (a[:50] + b[:50])])
    got = boundary_distance(p, a, b)
    # the plain scan: up to 32 segments at a time the kernel scans them all
    scan = np.min([boundary_distance(p, a[i:i + 32], b[i:i + 32])
                   for i in range(0, ns, 32)], axis=0)
    assert np.array_equal(got, scan)
    # and against GEOS (independent)
    ring = shapely.LinearRing(a)
    ref = shapely.distance(shapely.points(p[:500]), ring)
    assert np.allclose(got[:500], ref, atol=1e-12)


def test_convex_signed_distance_square():
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    p = np.array([[0.0, 0.0], [0.5, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert np.allclose(convex_signed_distance(sq, p), [-1.0, -0.5, 1.0, math.sqrt(2)])


def test_pair_tables_are_symmetric_and_match_depth():
    s = boundary_samples(regular_polygon(6, 0.4), 0.1, count=30)
    body = difference_body(regular_polygon(6, 0.4), 0.1)
    dep, dist = pair_tables(s.points, body)
    assert np.array_equal(dep, dep.T) and np.array_equal(dist, dist.T)
    assert dep[3, 17] == pytest.approx(body.depth(s.points[17] - s.points[3])[0])
    assert dist[3, 17] == pytest.approx(np.linalg.norm(s.points[17] - s.points[3]))
    # every pair of boundary points is in D (both points lie in O+)
    assert dep.min() >= -1e-9


@settings(max_examples=30, derandomize=True, deadline=None)
@given(st.lists(st.floats(0.1, 3.0), min_size=3, max_size=8))
def test_scatter_is_mean_times_population_variance(d):
    # points on a line are not needed: build a polygon whose adjacent distances are known
    pts = np.array([[0.0, 0.0]])
    k = len(d)
    # a star: points at radius d_i along angles, distances computed independently
    ang = np.linspace(0, 2 * math.pi, k, endpoint=False)
    pts = np.column_stack([np.array(d) * np.cos(ang), np.array(d) * np.sin(ang)])
    dd = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    assert np.allclose(adjacent_distances(pts), dd)
    assert scatter(pts) == pytest.approx(np.mean(dd) * np.var(dd), rel=1e-9, abs=1e-15)


def test_e_t_rigid_invariance_and_scaling():
    shape = polygon([[0, 0], [1.0, 0.1], [0.9, 0.7], [0.1, 0.5]])
    s = boundary_samples(shape, 0.1, count=40)
    c = s.points[[2, 12, 22, 33]]
    e = translational_robustness(shape, 0.1, c)
    rot = rotation(0.7)
    shape_r = Polygon(shape.vertices @ rot.T)
    e_r = translational_robustness(shape_r, 0.1, c @ rot.T)
    assert e_r == pytest.approx(e, abs=1e-12)
    e_s = translational_robustness(shape.scaled(2.5), 0.25, c * 2.5)
    assert e_s == pytest.approx(2.5 * e, rel=1e-12)


def test_bad_input():
    with pytest.raises(InvalidInputError):
        translational_robustness(Disk(1.0), 0.1, [[0.0, 1.0]])
    with pytest.raises(InvalidInputError):
        scatter(np.zeros((3, 3)))
