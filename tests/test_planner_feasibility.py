"""Feasible formations (robots pairwise >= 2r apart), the user's frame and the limits."""

import dataclasses
import math
import time

import numpy as np
import pytest

from robocage.errors import LimitExceededError, NotCageableError
from robocage.planner import brute_force_search, build_tables, fast_search, plan
from robocage.shapes import Disk, Polygon, polygon, rectangle, regular_polygon

L_SMALL = polygon([[0, 0], [0.6, 0], [0.6, 0.3], [0.3, 0.3], [0.3, 0.6], [0, 0.6]], name="L")
U_SMALL = polygon([[0, 0], [0.6, 0], [0.6, 0.5], [0.4, 0.5], [0.4, 0.2], [0.2, 0.2],
                   [0.2, 0.5], [0, 0.5]], name="U")
T_SMALL = polygon([[0, 0], [0.2, 0], [0.2, 0.4], [0.45, 0.4], [0.45, 0.55], [-0.25, 0.55],
                   [-0.25, 0.4], [0, 0.4]], name="T")
STAR_SMALL = polygon([[0.5, 0], [0.15, 0.15], [0, 0.5], [-0.15, 0.15], [-0.5, 0],
                      [-0.15, -0.15], [0, -0.5], [0.15, -0.15]], name="star")
# the robot radii make 2r comparable to the object: the constraint binds
CASES = [(rectangle(0.4, 0.3), 0.15, 26), (regular_polygon(6, 0.25), 0.12, 26),
         (Disk(0.2), 0.15, 28), (L_SMALL, 0.1, 24), (U_SMALL, 0.08, 24),
         (T_SMALL, 0.08, 24), (STAR_SMALL, 0.1, 24)]
IDS = ["rect", "hexagon", "disk", "L", "U", "T", "star"]


def _pairwise_min(points):
    d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return float(d.min())


@pytest.mark.parametrize("shape,r,n", CASES, ids=IDS)
@pytest.mark.parametrize("k", [3, 4, 5])
def test_fast_equals_brute_force_over_feasible_formations(shape, r, n, k):
    t = build_tables(shape, r, samples=n)
    fast, brute = fast_search(t, k), brute_force_search(t, k)
    assert fast.tau_max == brute.tau_max
    assert fast.tau_max_indices == brute.tau_max_indices
    assert fast.candidates == brute.candidates[:len(fast.candidates)]
    assert len(fast.candidates) == len(brute.candidates)
    if fast.count_exact:
        assert fast.count == brute.count
    else:
        assert fast.count >= brute.count
    pts = t.samples.points
    for idx, _, _ in brute.candidates:  # the reference itself only keeps feasible ones
        assert _pairwise_min(pts[list(idx)]) >= 2 * r
    if brute.tau_max_indices is not None:
        assert _pairwise_min(pts[list(brute.tau_max_indices)]) >= 2 * r


@pytest.mark.parametrize("case,k,what", [(3, 4, "tau_max"), (5, 4, "tau_max"),
                                         (0, 5, "count"), (2, 5, "count")],
                         ids=["L-4", "T-4", "rect-5", "disk-5"])
def test_the_constraint_binds_in_these_cases(case, k, what):
    """Without the constraint the reference would keep overlapping robots here."""
    shape, r, n = CASES[case]
    t = build_tables(shape, r, samples=n)
    loose = brute_force_search(dataclasses.replace(t, min_sep=0.0), k)
    tight = brute_force_search(t, k)
    if what == "tau_max":
        assert _pairwise_min(t.samples.points[list(loose.tau_max_indices)]) < 2 * r
        assert tight.tau_max < loose.tau_max
    else:
        assert tight.count < loose.count


def test_tiny_square_is_not_cageable_by_solid_robots():
    """0.1.0 returned robots 0.268 m apart with 2r = 0.30 m and called it certified."""
    t0 = time.perf_counter()
    with pytest.raises(NotCageableError) as info:
        plan("rect:0.001,0.001")
    msg = str(info.value)
    assert "feasible" in msg and "2r" in msg and "\n" not in msg
    assert time.perf_counter() - t0 < 60


def test_plans_never_place_overlapping_robots():
    for spec in ("rect:0.3,0.3", "regular:6,0.2", "circle:0.2"):
        try:
            p = plan(spec, certify=False)
        except NotCageableError:
            continue
        assert _pairwise_min(np.asarray(p.robot_positions)) >= 2 * p.robot_radius


@pytest.mark.slow
def test_two_metre_L_tau_max_formation_is_feasible():
    t = build_tables(polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]), 0.15)
    for k in (3, 4):
        fs = fast_search(t, k)
        assert _pairwise_min(t.samples.points[list(fs.tau_max_indices)]) >= 0.3


# --------------------------------------------------------------------------- frame


def _moved(shape: Polygon, theta: float, shift) -> Polygon:
    c, s = math.cos(theta), math.sin(theta)
    v = np.asarray(shape.vertices) @ np.array([[c, s], [-s, c]]) + shift
    return Polygon(v, name=shape.name, height=shape.height)


@pytest.mark.parametrize("shape", [rectangle(1.0, 0.6), L_SMALL.scaled(2.0)],
                         ids=["rect", "L"])
def test_plan_of_a_moved_polygon_is_the_moved_plan(shape):
    theta, shift = 0.7, np.array([10.0, 5.0])
    moved = _moved(shape, theta, shift)
    p, q = plan(shape, samples=160), plan(moved, samples=160)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, s], [-s, c]])
    assert q.robot_count == p.robot_count and q.indices == p.indices
    assert q.verdict == p.verdict and q.eps_star == p.eps_star
    np.testing.assert_allclose(q.robot_positions, p.robot_positions @ rot + shift,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(q.contact_points, p.contact_points @ rot + shift,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(q.normals, p.normals @ rot, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q.centroid, np.asarray(p.centroid) @ rot + shift, atol=1e-9)


def test_plan_positions_are_in_the_users_frame():
    square = polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    p = plan(square, certify=False)
    assert np.allclose(np.asarray(p.robot_positions).mean(axis=0), [0.5, 0.5], atol=0.2)
    assert np.allclose(square.signed_distance(p.contact_points), p.robot_radius, atol=1e-9)


# --------------------------------------------------------------------------- limits


@pytest.mark.parametrize("kwargs", [dict(shape="rect:1000,1000"),
                                    dict(shape="paper:a", samples=100_000_000)],
                         ids=["1km", "samples"])
def test_huge_sampling_fails_at_once_naming_the_limit(kwargs):
    t0 = time.perf_counter()
    with pytest.raises(LimitExceededError, match="max_samples"):
        plan(**kwargs)
    assert time.perf_counter() - t0 < 5


def _wavy(n, waves=7, amp=0.05):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rad = 0.5 + amp * np.sin(waves * a)
    return Polygon(np.column_stack([rad * np.cos(a), rad * np.sin(a)]))


def test_polygons_over_the_limits_fail_at_once_without_simplify():
    t0 = time.perf_counter()
    with pytest.raises(LimitExceededError, match="max_vertices"):
        plan(_wavy(20_000, waves=8, amp=0.025), simplify=False)
    with pytest.raises(LimitExceededError, match="max_nonconvex_vertices"):
        plan(_wavy(400), simplify=False)
    with pytest.raises(LimitExceededError, match="max_input_vertices"):
        plan(_wavy(400), max_input_vertices=399)
    assert time.perf_counter() - t0 < 5


def test_large_polygon_is_planned_on_an_outer_approximation_and_certified_on_itself():
    """A 2,000-vertex non-convex polygon: the search runs on a certified outer
    approximation, the robots keep at least r from the polygon itself (robots never
    overlap it), and the verdict is certified on the polygon itself: an independent
    check_cage of the reported positions on the user's polygon agrees."""
    import shapely

    from robocage import cspace

    big = _wavy(2_000)
    assert not big.is_convex
    p = plan(big)
    assert p.params["planning_shape"].startswith("outer approximation (")
    assert "certified on the object itself" in p.params["planning_shape"]
    poly = big.to_shapely()
    gaps = [poly.distance(shapely.Point(*q)) for q in p.robot_positions]
    assert min(gaps) >= p.robot_radius - 1e-9
    assert _pairwise_min(p.robot_positions) >= 2 * p.robot_radius - 1e-9
    assert p.verdict == "caged" and p.eps_star >= p.params["require"]
    again = cspace.check_cage(big, p.robot_positions, p.robot_radius - p.eps_star)
    assert again.verdict == "caged"
    # the same polygon rigidly moved gives the rigidly moved plan
    phi, t = 0.7, np.array([3.0, -2.0])
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    moved = plan(Polygon(big.vertices @ rot.T + t))
    assert moved.robot_count == p.robot_count
    assert np.allclose(moved.robot_positions, p.robot_positions @ rot.T + t, atol=1e-6)


def test_small_nonconvex_limit_still_refuses_when_asked():
    with pytest.raises(LimitExceededError, match="max_nonconvex_vertices"):
        plan(L_SMALL, max_nonconvex_vertices=5, simplify=False)
