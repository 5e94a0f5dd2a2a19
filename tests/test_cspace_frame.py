"""The certifier in the user's object frame, input validation, limits and the result protocol."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from robocage import reference
from robocage.config import CERTIFIER_TOL
from robocage.cspace import CageResult, CageTolerance, Verdict, cage_tolerance, check_cage
from robocage.errors import CollisionError, InvalidInputError, InvalidParameterError, LimitExceededError
from robocage.shapes import Disk, Polygon, circle, polygon, rectangle, rotation

SQUARE = polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
SQUARE_ROBOTS = np.array([[1.2, 0.5], [-0.2, 0.5], [0.5, 1.2], [0.5, -0.2]])
L_SHAPE = polygon(np.array([[0, 0], [1, 0], [1, 0.35], [0.35, 0.35], [0.35, 1], [0, 1]]) * 0.8)


def transformed(shape: Polygon, robots: np.ndarray, theta: float, shift: np.ndarray):
    """The same scene drawn in another frame: vertices and robots moved rigidly."""
    rot = rotation(theta)
    return (Polygon(shape.vertices @ rot.T + shift), np.asarray(robots) @ rot.T + shift)


def dense_path_clearance(shape, robots, r, path, step=2e-3):
    """Smallest exact clearance (numpy reference, no shared code) on a dense linear
    interpolation of the user-frame path."""
    q = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=False):
        mot = math.hypot(*(b[:2] - a[:2])) + shape.rho * abs(b[2] - a[2])
        m = max(1, int(math.ceil(mot / step)))
        q.extend(a + (b - a) * t for t in np.linspace(0, 1, m + 1)[1:])
    return float(reference.clearance(shape, robots, r, np.array(q)).min())


@pytest.mark.parametrize("combinatorial", [True, False])
def test_unit_square_in_the_user_frame_is_caged(combinatorial):
    res = check_cage(SQUARE, SQUARE_ROBOTS, 0.15, combinatorial=combinatorial)
    assert res.verdict == Verdict.CAGED == "caged"
    assert res.robot_positions.tolist() == SQUARE_ROBOTS.tolist()
    assert np.allclose(res.shape.centroid, [0.5, 0.5])


@pytest.mark.parametrize("theta,shift", [(0.7, (3.0, -2.0)), (-2.1, (-40.0, 15.0))])
@pytest.mark.parametrize("case", ["box-caged", "box-escapes", "L-caged", "L-escapes"])
def test_rigid_transform_keeps_verdict_and_eps(case, theta, shift):
    shift = np.array(shift)
    if case.startswith("box"):
        shape = rectangle(1.0, 0.6)
        d = 0.18 if case.endswith("caged") else 0.4
        robots = np.array([[0.5 + d, 0], [-0.5 - d, 0], [0, 0.3 + d], [0, -0.3 - d]])
    else:
        shape = L_SHAPE
        c = np.array(shape.centroid)
        a = np.arange(5) * 2 * np.pi / 5 + 0.3
        rad = 0.75 if case.endswith("caged") else 1.05
        robots = c + rad * np.column_stack([np.cos(a), np.sin(a)])
    base = check_cage(shape, robots, 0.15)
    moved_shape, moved_robots = transformed(shape, robots, theta, shift)
    moved = check_cage(moved_shape, moved_robots, 0.15)
    assert base.verdict == moved.verdict
    assert base.verdict != "uncertain"
    if base.verdict == "escapes":
        # the path is in the user frame: re-check it independently there
        assert dense_path_clearance(moved_shape, moved_robots, 0.15, moved.escape_path) > 0
        assert dense_path_clearance(shape, robots, 0.15, base.escape_path) > 0
    else:
        t0 = cage_tolerance(shape, robots, 0.15)
        t1 = cage_tolerance(moved_shape, moved_robots, 0.15)
        assert t0.eps_star > 0
        assert t1.eps_star == pytest.approx(t0.eps_star, abs=2e-3)


def test_pose_is_about_the_frame_origin():
    # the square rotated by pi about the origin occupies [-1, 0]^2: robots around that cage it
    robots = -SQUARE_ROBOTS
    assert check_cage(SQUARE, robots, 0.15, (0.0, 0.0, math.pi)).verdict == "caged"
    assert check_cage(SQUARE, robots, 0.15).verdict == "escapes"  # at pose 0 it is outside


def test_off_centre_disk():
    disk = Disk(0.4, center=(3.0, -2.0))
    ring = np.array([[3.0 + 0.6 * math.cos(a), -2.0 + 0.6 * math.sin(a)]
                     for a in np.arange(4) * np.pi / 2])
    assert check_cage(disk, ring, 0.15).verdict == "caged"
    small = Disk(0.2, center=(3.0, -2.0))
    esc = check_cage(small, ring, 0.15)
    assert esc.verdict == "escapes"
    assert dense_path_clearance(small, ring, 0.15, esc.escape_path) > 0
    assert check_cage(disk, ring, 0.15, combinatorial=False).verdict == "caged"


@pytest.mark.parametrize("fn", [check_cage, cage_tolerance])
def test_overlapping_or_identical_robots_are_invalid(fn):
    with pytest.raises(CollisionError, match="overlap each other"):
        fn(rectangle(1.0, 0.6), [[0.8, 0], [-0.8, 0], [0, 0.5], [0.2, 0.5]], 0.15)
    with pytest.raises(CollisionError, match="overlap each other"):
        fn(rectangle(1.0, 0.6), [[0.8, 0], [0.8, 0], [0, 0.5]], 0.0)
    with pytest.raises(InvalidInputError):
        fn(rectangle(1.0, 0.6), [[0.8, float("nan")], [-0.8, 0]], 0.15)
    with pytest.raises(InvalidInputError):
        fn(rectangle(1.0, 0.6), [[0.8, 0], [-0.8, 0]], float("inf"))
    with pytest.raises(InvalidInputError):
        fn(rectangle(1.0, 0.6), [[0.8, 0], [-0.8, 0]], 0.15, (0.0, float("nan"), 0.0))
    # exactly 2r apart is feasible (touching robots)
    fn(rectangle(1.0, 0.6), [[0.8, 0], [-0.8, 0], [0.0, 0.6], [0.3, 0.6]], 0.15)


def test_limits_fail_at_once_with_the_limit_named():
    big = polygon(np.column_stack([np.cos(np.linspace(0, 6.28, 5000, endpoint=False)),
                                   np.sin(np.linspace(0, 6.28, 5000, endpoint=False))]))
    assert len(big.vertices) <= CERTIFIER_TOL.max_vertices
    with pytest.raises(LimitExceededError, match="max_scene_size"):
        check_cage(rectangle(2e4, 2e4), [[1.1e4, 0], [-1.1e4, 0], [0, 1.1e4]], 0.15)
    with pytest.raises(LimitExceededError, match="max_coordinate"):
        check_cage(rectangle(1, 1), [[1e9, 0], [1e9 + 1, 0]], 0.15, (1e9, 0, 0))
    with pytest.raises(LimitExceededError, match="min_band_fraction"):
        check_cage(rectangle(1, 1), [[1, 0], [-1, 0]], 0.15, band=1e-9)
    with pytest.raises(InvalidParameterError, match="max_slabs"):
        check_cage(rectangle(1, 1), [[1, 0], [-1, 0]], 0.15, max_slabs=10**9)


def test_a_1km_object_checks_quickly():
    s = 1000.0
    shape = rectangle(s, 0.6 * s)
    caged = check_cage(shape, [[s / 2 + 0.2, 0], [-s / 2 - 0.2, 0], [0, 0.3 * s + 0.2],
                               [0, -0.3 * s - 0.2]], 0.15)
    assert caged.verdict == "caged" and caged.certify_seconds < 2.0
    esc = check_cage(shape, [[s / 2 + 0.2, 0], [-s / 2 - 0.2, 0], [0, 0.3 * s + 0.2]], 0.15)
    assert esc.verdict == "escapes" and esc.certify_seconds < 5.0


def test_result_protocol_and_vocabulary(tmp_path):
    res = check_cage(SQUARE, SQUARE_ROBOTS, 0.15)
    data = json.loads(json.dumps(res.to_json(), allow_nan=False))
    assert data["schema_version"] and data["verdict"] == "caged"
    assert data["robot_positions"] == SQUARE_ROBOTS.tolist() and data["robot_count"] == 4
    assert "certify_seconds" in data and "seconds" not in data and "robots" not in data
    with pytest.warns(DeprecationWarning):
        assert res.robots is res.robot_positions
    with pytest.warns(DeprecationWarning):
        assert res.seconds == res.certify_seconds
    with pytest.raises(AttributeError):
        res.verdict = Verdict.ESCAPES  # type: ignore[misc]
    assert isinstance(res, CageResult)
    out = res.save(tmp_path / "check.json")
    assert json.loads(out.read_text())["verdict"] == "caged"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        ax = res.plot()
    from matplotlib.axes import Axes

    assert isinstance(ax, Axes)
    tol = cage_tolerance(SQUARE, SQUARE_ROBOTS, 0.15)
    assert isinstance(tol, CageTolerance)
    tj = tol.to_json()
    assert tj["schema_version"] and tj["eps_star"] == tol.eps_star
    assert {"eps_star_resolution", "eps_star_capped", "certify_seconds"} <= set(tj)
    with pytest.warns(DeprecationWarning):
        assert tol.eps == tol.eps_star
    assert isinstance(tol.plot(), Axes)
    tol.save(tmp_path / "tol.png")


def test_capped_tolerance_says_cap_of_the_test():
    ring = [[0.5 * math.cos(a), 0.5 * math.sin(a)] for a in np.arange(6) * np.pi / 3]
    tol = cage_tolerance(circle(0.4), ring, 0.05)
    assert tol.eps_star_capped and tol.eps_star == 0.05
    assert "(cap of the test)" in str(tol) and ">= 5 cm" in tol.describe()
    assert tol.to_json()["summary"] == tol.describe()
    open_ = cage_tolerance(circle(0.1), ring, 0.05)
    assert open_.to_json()["eps_star"] is None and open_.verdict_at_zero == "escapes"


def test_rotation_limited_proof_blocks_rotation_independently():
    # at the blocking orientations every position enclosed by the robots' ring collides
    # (checked with the numpy reference clearance on a dense grid, no shared code)
    import shapely

    from robocage.cspace._cycle import ring_curve
    from robocage.cspace.api import _Scene

    box = rectangle(1.0, 0.6)
    d = 0.25
    robots = np.array([[0.5 + d, 0], [-0.5 - d, 0], [0, 0.3 + d], [0, -0.3 - d]])
    res = check_cage(box, robots, 0.15)
    assert res.verdict == "caged" and "rotation-limited" in res.approximation
    scene = _Scene(box, robots, (0.0, 0.0, 0.0), 0.01, 2048)
    proof = scene.blocked(0.15)
    assert proof is not None and proof.alpha < 0.0 < proof.beta
    piece = scene._piece[0]
    order = np.argsort(np.arctan2(robots[:, 1], robots[:, 0]))
    for th in (proof.alpha, proof.beta):
        curve = ring_curve(piece, robots, order, 0.15, th, 1e-9)
        region = shapely.Polygon(curve)
        xs = np.linspace(*region.bounds[::2], 80)
        ys = np.linspace(*region.bounds[1::2], 80)
        pts = np.array([(x, y) for x in xs for y in ys])
        pts = pts[shapely.contains_xy(region, pts[:, 0], pts[:, 1])]
        g = reference.clearance(box, robots, 0.15, np.column_stack([pts, np.full(len(pts), th)]))
        assert len(pts) > 100 and g.max() < 0.0


@pytest.mark.parametrize("d", [0.25, 0.35])
def test_free_point_rejection_agrees_with_the_covering_test(d):
    """The covering test of the rotation-limited proof first looks for a point of the ring's
    region that clears every robot (exact distance to the piece): wherever it finds one,
    the union of the inscribed obstacles (GEOS) does not cover the region, and the
    reference clearance says that point is free; on the escaping formation it rejects
    most angles."""
    import shapely

    from robocage.cspace._blocked import _free_inside, _inscribed_dilation, _piece_shape
    from robocage.cspace._cycle import ring_curve
    from robocage.cspace._geom import mirror_place
    from robocage.cspace.api import _Scene

    box = rectangle(1.0, 0.6)
    robots = np.array([[0.5 + d, 0], [-0.5 - d, 0], [0, 0.3 + d], [0, -0.3 - d]])
    scene = _Scene(box, robots, (0.0, 0.0, 0.0), 0.01, 2048)
    scene.cycle(0.15)
    piece = scene._piece[0]
    order = np.argsort(np.arctan2(robots[:, 1], robots[:, 0]))
    geom = _inscribed_dilation(piece, _piece_shape(piece), 0.15 - 1e-9)
    rejected = tested = 0
    for th in np.linspace(-1.2, 1.2, 49):
        curve = ring_curve(piece, robots, order, 0.15, th, 1e-9)
        if curve is None:
            continue
        region = shapely.Polygon(curve)
        if not region.is_valid or region.area <= 0:
            continue
        tested += 1
        if _free_inside(piece, robots, 0.15, th, region):
            rejected += 1
            union = shapely.union_all(mirror_place(geom, robots, np.array([th]))[0])
            assert not union.covers(region)
            x = np.array(region.representative_point().coords[0])
            g = reference.clearance(box, robots, 0.15, np.array([[x[0], x[1], th]]))
            cen = region.centroid
            if g[0] <= 0.0 and region.contains(cen):
                g = reference.clearance(box, robots, 0.15,
                                        np.array([[cen.x, cen.y, th]]))
            assert g[0] > 0.0
    assert tested >= 10
    if d == 0.35:
        assert rejected > tested // 2


def test_point_robots_closer_than_the_least_width_cage_at_every_radius():
    from robocage.shapes import equilateral_triangle

    tri = equilateral_triangle(1.0)  # least width sqrt(3) / 2 = 0.866 m
    c = np.asarray(tri.centroid)
    close = ring_of(3, 0.49, c)  # gaps 0.849 m < 0.866 m
    res = check_cage(tri, close, 0.0)
    assert res.verdict == "caged" and "combinatorial" in res.approximation
    tol = cage_tolerance(tri, close, 0.15)
    assert tol.eps_star_capped and "(cap of the test)" in tol.describe()
    wide = ring_of(3, 0.53, c)  # gaps 0.918 m: the triangle passes a gap edge first
    assert check_cage(tri, wide, 0.0).verdict != "caged"


def ring_of(k, a, centre):
    ang = 0.3 + np.arange(k) * 2 * np.pi / k
    return np.asarray(centre) + a * np.column_stack([np.cos(ang), np.sin(ang)])
