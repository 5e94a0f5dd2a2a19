"""Certified caging test: analytic thresholds, invariance, escape re-checks, bad input."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import shapely

from robocage import reference
from robocage.cspace import (
    CageResult,
    CageTolerance,
    c_obstacle,
    cage_tolerance,
    check_cage,
    pose_clearance,
    verify_path,
)
from robocage.errors import (
    CollisionError,
    InvalidInputError,
    InvalidParameterError,
    InvalidShapeError,
    ShapeFileError,
)
from robocage.shapes import circle, equilateral_triangle, paper_object, polygon, rotation

BOX = paper_object("a")
L_SHAPE = polygon(np.array([[0, 0], [1, 0], [1, 0.35], [0.35, 0.35], [0.35, 1], [0, 1]]) * 0.5)


def ring(n: int, a: float, phase: float = 0.0, centre=(0.0, 0.0)) -> np.ndarray:
    ang = phase + 2 * np.pi * np.arange(n) / n
    return np.column_stack([a * np.cos(ang), a * np.sin(ang)]) + np.asarray(centre)


def box_cross(d: float) -> np.ndarray:
    """Four robots near the middle of each side of the 1 x 0.6 box, centres d from it."""
    return np.array([[0.5 + d, 0], [-0.5 - d, 0], [0, 0.3 + d], [0, -0.3 - d]])


def hull_ring(shape, r: float, gap: float, n: int) -> np.ndarray:
    """n robots evenly (by arc length) on the convex hull of ``shape`` grown by r + gap."""
    import shapely

    from robocage.minkowski import boundary_samples
    from robocage.shapes import Polygon

    hull = Polygon(np.asarray(shapely.convex_hull(shape.to_shapely()).exterior.coords)[:-1])
    return boundary_samples(hull, r + gap, count=n).points + np.zeros(2)


def independent_path_check(shape, robots, r, path, step=1e-3):
    """Re-check a pose path with the numpy-only clearance of robocage.reference.

    Samples every piece so that no object point moves more than ``step`` between samples
    and requires g_a + g_b > motion between consecutive samples (a Lipschitz proof), and
    that the path ends beyond R_c + rho + r from the mean robot position.
    """
    path = np.asarray(path)
    rho = 0.0 if not hasattr(shape, "vertices") else shape.rho
    pts = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=False):
        mot = math.hypot(*(b[:2] - a[:2])) + rho * abs(b[2] - a[2])
        n = max(1, int(math.ceil(mot / step)))
        t = np.linspace(0, 1, n + 1)[1:, None]
        pts.append(a + t * (b - a))
    q = np.vstack(pts)
    g = reference.clearance(shape, robots, r, q)
    mot = np.hypot(*np.diff(q[:, :2], axis=0).T) + rho * np.abs(np.diff(q[:, 2]))
    assert np.all(g > 0), f"path collides: min clearance {g.min()}"
    assert np.all(g[:-1] + g[1:] > mot), "samples too sparse for a Lipschitz proof"
    c = np.asarray(robots, dtype=float)
    cbar = c.mean(axis=0)
    far = np.hypot(*(c - cbar).T).max() + shape.rho + r
    assert np.hypot(*(q[-1, :2] - cbar)) > far
    return float(g.min())


def assert_escape_ok(res: CageResult) -> None:
    assert res.verdict == "escapes"
    assert res.escape_path is not None and res.escape_path.shape[1] == 3
    assert np.allclose(res.escape_path[0], res.pose)
    assert res.path_check.ok
    independent_path_check(res.shape, res.robot_positions, res.robot_radius, res.escape_path)


# --------------------------------------------------------------------------- disk object


@pytest.mark.parametrize("n", [3, 4, 6])
@pytest.mark.parametrize("side", [-1, 1])
def test_disk_ring_threshold(n, side):
    # caged iff 2 a sin(pi/n) - 2 r < 2 R
    R, r = 0.3, 0.1
    a_star = (R + r) / math.sin(math.pi / n)
    a = a_star * (1 + 0.02 * side)
    assert a >= R + r
    res = check_cage(circle(R), ring(n, a, phase=0.3), r, (0.0, 0.0, 0.7))
    gap = 2 * a * math.sin(math.pi / n) - 2 * r
    assert (gap < 2 * R) == (side < 0)
    if side < 0:
        assert res.verdict == "caged"
        assert res.escape_path is None
        assert 0 < res.band <= 1e-3
    else:
        assert_escape_ok(res)


def test_disk_ring_point_robots():
    R = 0.3
    a_star = R / math.sin(math.pi / 4)
    assert check_cage(circle(R), ring(4, 0.98 * a_star), 0.0).verdict == "caged"
    assert_escape_ok(check_cage(circle(R), ring(4, 1.02 * a_star), 0.0))


def test_exactly_at_threshold_is_not_certified():
    # gap == diameter: the true answer is "escapes" (touching is free) but no margin is left
    R, r, n = 0.3, 0.1, 4
    a = (R + r) / math.sin(math.pi / n)
    res = check_cage(circle(R), ring(n, a), r)
    assert res.verdict == "uncertain"
    assert res.band > 0
    assert res.escape_path is None


# --------------------------------------------------------------------------- polygons


def test_box_cross_caged_and_escapes():
    caged = check_cage(BOX, box_cross(0.18), 0.15)
    assert caged.verdict == "caged" and caged.escape_path is None
    assert caged.slabs == 0 and "combinatorial" in caged.approximation  # no slabs needed
    slab = check_cage(BOX, box_cross(0.18), 0.15, combinatorial=False)
    assert slab.verdict == "caged" and slab.slabs >= 32
    esc = check_cage(BOX, box_cross(0.5), 0.15)
    assert_escape_ok(esc)


def test_box_escape_needs_rotation():
    # at theta = 0 the box cannot translate out, yet it escapes by rotating
    res = check_cage(BOX, box_cross(0.35), 0.15)
    assert_escape_ok(res)
    assert np.ptp(res.escape_path[:, 2]) > 0.05


def test_triangle_three_robots():
    tri = equilateral_triangle(1.0)
    # robots at the middle of each side, centres 0.17 from the side
    mids = 0.5 * (tri.vertices + np.roll(tri.vertices, -1, axis=0))
    out = mids / np.hypot(*mids.T)[:, None]
    assert check_cage(tri, mids + 0.17 * out, 0.15).verdict == "caged"
    assert_escape_ok(check_cage(tri, mids + 0.6 * out, 0.15))


def test_nonconvex_polygon_caged_and_escapes():
    robots = hull_ring(L_SHAPE, 0.1, 0.012, 10)  # 11 would overlap each other
    assert check_cage(L_SHAPE, robots, 0.1).verdict == "caged"
    assert_escape_ok(check_cage(L_SHAPE, robots[::3], 0.1))


def test_point_robots_polygon():
    # point robots at the corners of a square around a triangle: the gaps are wide
    tri = equilateral_triangle(0.6)
    res = check_cage(tri, ring(4, 0.5), 0.0)
    assert_escape_ok(res)
    # many point robots close around it: caged (rotation blocked too)
    dense = ring(24, tri.rho + 0.02)
    assert check_cage(tri, dense, 0.0).verdict == "caged"


def test_start_touching_a_robot_is_allowed():
    # the robot touches the box side exactly: free (closed free space), still caged
    robots = box_cross(0.15)
    res = check_cage(BOX, robots, 0.15)
    assert abs(res.start_clearance) < 1e-12
    assert res.verdict == "caged"


# --------------------------------------------------------------------------- invariance


@pytest.mark.parametrize("case", ["box_caged", "box_escapes", "L_caged", "disk_escapes"])
def test_rigid_motion_invariance(case):
    rng = np.random.default_rng(7)
    if case.startswith("box"):
        shape, robots, r = BOX, box_cross(0.18 if case == "box_caged" else 0.35), 0.15
    elif case == "L_caged":
        shape, robots, r = L_SHAPE, hull_ring(L_SHAPE, 0.1, 0.015, 10), 0.1
    else:
        shape, robots, r = circle(0.3), ring(3, 0.8), 0.1
    base = check_cage(shape, robots, r, (0.0, 0.0, 0.0))
    assert base.verdict in ("caged", "escapes")
    for _ in range(2):
        phi = rng.uniform(-np.pi, np.pi)
        t = rng.uniform(-5, 5, 2)
        moved = robots @ rotation(phi).T + t
        res = check_cage(shape, moved, r, (t[0], t[1], phi))
        assert res.verdict == base.verdict
        if res.verdict == "escapes":
            independent_path_check(shape, moved, r, res.escape_path)


def test_disk_tolerance_matches_analytic_and_scales():
    R, r, n = 0.3, 0.12, 4
    a = 0.5
    truth = r - (a * math.sin(math.pi / n) - R)  # radius reduction at which the gap opens
    tol = cage_tolerance(circle(R), ring(n, a), r, resolution=1e-3)
    assert isinstance(tol, CageTolerance)
    assert tol.verdict_at_zero == "caged" and not tol.eps_star_capped
    assert tol.eps_star <= truth + 1e-12  # never above the truth
    assert tol.eps_star >= truth - tol.eps_star_resolution - 2e-4
    assert tol.eps_star_resolution <= 1e-3
    s = 3.0
    big = cage_tolerance(circle(R * s), ring(n, a * s), r * s, resolution=s * 1e-3, band=s * 0.01)
    assert big.eps_star == pytest.approx(s * tol.eps_star, abs=s * 1e-3)


def test_box_tolerance_scales_and_is_sound():
    tol = cage_tolerance(BOX, box_cross(0.18), 0.15, resolution=2e-3)
    assert 0 < tol.eps_star < 0.15 and tol.eps_star_resolution <= 2e-3
    # proven: with radius r - eps the check is caged
    assert check_cage(BOX, box_cross(0.18), 0.15 - tol.eps_star).verdict == "caged"
    # escapes clearly for much smaller robots (sanity: the cage is not trivially strong)
    assert check_cage(BOX, box_cross(0.18), 0.15 - tol.eps_star - 0.05).verdict != "caged"
    s = 2.0
    big = cage_tolerance(BOX.scaled(s), s * box_cross(0.18), s * 0.15, resolution=s * 2e-3,
                         band=s * 0.01)
    assert big.eps_star == pytest.approx(s * tol.eps_star, abs=s * 2.5e-3)


@pytest.mark.parametrize("combinatorial", [True, False])
def test_tolerance_require_stops_early_and_agrees_with_analytic(combinatorial):
    """``require`` decides the requirement with one check and is consistent with the
    analytic disk threshold on both sides (slab engine and combinatorial proofs)."""
    R, r, n, a = 0.3, 0.12, 4, 0.5
    truth = r - (a * math.sin(math.pi / n) - R)  # about 0.066 m
    full = cage_tolerance(circle(R), ring(n, a), r, resolution=1e-3,
                          combinatorial=combinatorial)
    above = cage_tolerance(circle(R), ring(n, a), r, resolution=1e-3, require=truth + 0.01,
                           combinatorial=combinatorial)
    assert above.eps_star < truth + 0.01 and above.upper == truth + 0.01
    assert above.upper_verdict != "caged"
    # one check past the combinatorial bound, or far fewer slab checks than the full search
    assert above.checks <= full.checks + 1 if combinatorial else above.checks < full.checks
    below = cage_tolerance(circle(R), ring(n, a), r, resolution=1e-3, require=0.02,
                           combinatorial=combinatorial)
    assert 0.02 <= below.eps_star <= truth + 1e-12
    assert below.eps_star >= truth - below.eps_star_resolution - 2e-4
    assert abs(below.eps_star - full.eps_star) <= 1e-3 + 2e-4
    with pytest.raises(InvalidParameterError):
        cage_tolerance(circle(R), ring(n, a), r, require=-0.01)


def test_tolerance_bracket_for_large_and_small_eps():
    """The doubling bracket finds eps* near the cap and near zero (analytic disk cages)."""
    R, n = 0.3, 6
    for a, r in ((0.62, 0.1), (0.78, 0.1)):  # eps* 0.09 and 0.01 m
        truth = r - (a * math.sin(math.pi / n) - R)
        tol = cage_tolerance(circle(R), ring(n, a), r, resolution=1e-3, combinatorial=False)
        assert truth - 1.2e-3 <= tol.eps_star <= truth + 1e-12, (a, tol)


@pytest.mark.parametrize("d", [0.3, 0.35])
def test_no_escape_search_stops_on_a_path_at_the_band(d):
    """Without the escape search, a path to the unbounded component through slabs at the
    band ends the run (``uncertain``); the escape search on the same scene proves that
    no proof was lost: the box really escapes (path re-checked independently)."""
    quick = check_cage(BOX, box_cross(d), 0.15, find_escape=False)
    assert quick.verdict == "uncertain" and "path to the unbounded component" in quick.approximation
    assert quick.band <= 0.01
    full = check_cage(BOX, box_cross(d), 0.15)
    assert full.verdict == "escapes"
    independent_path_check(BOX, box_cross(d), 0.15, full.escape_path)


def test_tolerance_require_on_formations_that_miss_it():
    """A formation that escapes keeps its certified escape; one caged with eps* below
    require stops at require with the proven combinatorial bound."""
    esc = cage_tolerance(BOX, box_cross(0.35), 0.15, require=0.01)
    assert esc.verdict_at_zero == "escapes" and esc.eps_star == 0.0
    full = cage_tolerance(BOX, box_cross(0.18), 0.15, resolution=2e-3)
    miss = cage_tolerance(BOX, box_cross(0.18), 0.15, require=full.upper + 0.01)
    assert miss.verdict_at_zero == "caged" and miss.eps_star <= full.upper
    assert miss.upper == pytest.approx(full.upper + 0.01) and miss.upper_verdict != "caged"
    # its eps_star is proven: the cage holds with the radii reduced by it
    assert check_cage(BOX, box_cross(0.18), 0.15 - miss.eps_star).verdict == "caged"


@pytest.mark.parametrize("d,r", [(0.18, 0.12), (0.25, 0.15), (0.3, 0.12)])
def test_lazy_slabs_give_the_result_of_all_slabs(monkeypatch, d, r):
    """Slabs built lazily outward from the start give exactly the verdict, partition and
    band of building every slab (a chunk larger than the circle builds all at once)."""
    from robocage.cspace import _engine

    args = (BOX, box_cross(d), r)
    lazy = [check_cage(*args, combinatorial=False, find_escape=fe) for fe in (False, True)]
    monkeypatch.setattr(_engine, "_LAZY_CHUNK", 10**6)
    full = [check_cage(*args, combinatorial=False, find_escape=fe) for fe in (False, True)]
    for a, b in zip(lazy, full, strict=True):
        assert (a.verdict, a.slabs, a.band) == (b.verdict, b.slabs, b.band)


@pytest.mark.parametrize("d,r", [(0.25, 0.15), (0.3, 0.12), (0.34, 0.12)])
def test_lazy_escape_sets_give_the_result_of_all_sets(monkeypatch, d, r):
    """The escape search builds the certainly-free sets of a slab only when its search
    gets next to it: the verdict, partition, band and escape path are exactly those of
    building the sets of every reachable slab first, from fewer sets."""
    from robocage.cspace import _engine

    args = (BOX, box_cross(d), r)
    built = {}
    runs = {}
    orig_escape = _engine.Engine.escape
    for eager in (False, True):
        def escape(self, slabs, reach, _eager=eager):
            if _eager:
                self.ensure("outer", [slabs[q] for q in sorted(reach)])
                self.ensure_edges("outer", self.pairs(slabs, reach))
            got = orig_escape(self, slabs, reach)
            built[_eager] = len(self.outer.parts)
            return got

        monkeypatch.setattr(_engine.Engine, "escape", escape)
        runs[eager] = check_cage(*args, combinatorial=False)
    lazy, full = runs[False], runs[True]
    assert (lazy.verdict, lazy.slabs, lazy.band) == (full.verdict, full.slabs, full.band)
    if full.escape_path is None:
        assert lazy.escape_path is None
    else:
        assert np.array_equal(lazy.escape_path, full.escape_path)
    assert built[False] <= built[True]


#: A 2 m x 0.1 m bar among six robots (the plan of rect:2.0,0.1; eps* = 0.0225 m).
BAR_ROBOTS = [[-0.3968, -0.2195], [0.382, -0.2195], [1.1695, -0.0349], [0.4018, 0.2195],
              [-0.387, 0.2195], [-1.1695, 0.0199]]


@pytest.mark.parametrize("r", [0.15, 0.14, 0.12, 0.1])
def test_settled_path_gives_the_verdict_of_the_whole_reachable_set(monkeypatch, r):
    """Without the escape search, a run stops as soon as the slabs built hold a path to
    the unbounded component through slabs at the band; building the whole reachable set
    first gives the same verdict (such slabs are never split), at more cost."""
    from robocage.cspace import _engine
    from robocage.shapes import rectangle

    bar = rectangle(2.0, 0.1)
    built = {}
    runs = {}
    orig_reach = _engine.Engine.reach
    for settle in (True, False):
        def reach(self, slabs, settle=False, hint=None, _on=settle):
            got = orig_reach(self, slabs, settle=settle and _on, hint=hint)
            built[_on] = len(self.inner.parts)
            return got

        monkeypatch.setattr(_engine.Engine, "reach", reach)
        runs[settle] = check_cage(bar, BAR_ROBOTS, r, find_escape=False, combinatorial=False)
    assert runs[True].verdict == runs[False].verdict
    if runs[True].verdict == "uncertain":
        assert built[True] <= built[False]
    if r == 0.1:  # well below the cage: the path is found among the first slabs
        assert runs[True].verdict == "uncertain" and built[True] < built[False]


#: The 1.5 m U among four robots (about its plan at robot radius 0.15 m): the checks that
#: fail turn the object nearly half around before it gets out.
U_ROBOTS = [[-0.2398, 0.1415], [0.7282, 0.6398], [1.7398, 0.2551], [0.7718, -0.2398]]


@pytest.mark.slow
def test_escape_route_hints_change_only_the_work(monkeypatch):
    """cage_tolerance hands each check the escape route of the last failed one (before any
    failure, the last route a refinement closed), whose slabs a check without escape search
    builds first. That only orders the work: every check gets the same verdict (and a
    proof the same partition and band) as without hints, and the U's checks build a
    quarter fewer slabs."""
    from robocage.cspace import _engine

    u = polygon([(0, 0), (1.5, 0), (1.5, 1), (1, 1), (1, 0.4), (0.5, 0.4), (0.5, 1), (0, 1)])
    orig_run = _engine.Engine.run
    logs: dict = {}
    for use in (True, False):
        log = logs[use] = []

        def run(self, find_escape, tight=False, slabs=None, hint=None, _use=use, _log=log):
            out = orig_run(self, find_escape, tight, slabs, hint if _use else None)
            proof = (tuple(out.slabs), out.band) if out.verdict == "caged" else None
            _log.append((self.r, out.verdict, proof, len(self.inner.parts)))
            return out

        monkeypatch.setattr(_engine.Engine, "run", run)
        logs[use].append(cage_tolerance(u, U_ROBOTS, 0.15, require=0.01))
    with_hints, without = logs[True], logs[False]
    same = [dataclasses.replace(t[-1], certify_seconds=0.0) for t in (with_hints, without)]
    assert same[0] == same[1]  # the same tolerance result
    assert [e[:3] for e in with_hints[:-1]] == [e[:3] for e in without[:-1]]
    assert sum(e[1] != "caged" for e in without[:-1]) >= 3  # failed checks to learn from
    assert sum(e[3] for e in with_hints[:-1]) < 0.85 * sum(e[3] for e in without[:-1])


def test_tolerance_not_caged_and_capped():
    open_ = cage_tolerance(circle(0.3), ring(3, 0.9), 0.1)
    assert open_.eps_star == 0.0 and open_.verdict_at_zero == "escapes"
    # the escape found at zero comes with it, re-checkable (and kept out of the JSON)
    assert verify_path(circle(0.3), ring(3, 0.9), 0.1, open_.escape_path).ok
    assert "escape_path" not in open_.to_json()
    # even point robots cage it: eps* capped at r
    capped = cage_tolerance(circle(0.3), ring(6, 0.42), 0.1)
    assert capped.eps_star_capped and capped.eps_star == 0.1
    assert capped.escape_path is None
    json.dumps(capped.to_json(), allow_nan=False)


# --------------------------------------------------------------------------- results


def test_result_is_immutable_and_json():
    res = check_cage(BOX, box_cross(0.5), 0.15)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.verdict = "caged"  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.escape_path[0, 0] = 1.0
    data = json.loads(json.dumps(res.to_json(), allow_nan=False))
    assert data["verdict"] == "escapes" and len(data["escape_path"]) == len(res.escape_path)
    assert "theta slabs" in data["approximation"]
    again = check_cage(BOX, box_cross(0.5), 0.15)
    assert np.array_equal(again.escape_path, res.escape_path)  # deterministic


def test_clearance_matches_reference_and_shapely():
    rng = np.random.default_rng(3)
    robots = rng.uniform(-1, 1, (5, 2))
    poses = np.column_stack([rng.uniform(-1, 1, (300, 2)), rng.uniform(-4, 4, 300)])
    for shape in (BOX, L_SHAPE, circle(0.3)):
        g = pose_clearance(shape, robots, 0.1, poses)
        assert np.allclose(g, reference.clearance(shape, robots, 0.1, poses), atol=1e-12)
        for p, gi in zip(poses[:20], g[:20], strict=False):
            geo = shape.to_shapely(p, quad_segs=256)
            d = min(geo.exterior.distance(shapely.Point(c)) for c in robots)
            inside = any(geo.contains(shapely.Point(c)) for c in robots)
            if not inside:
                assert gi == pytest.approx(d - 0.1, abs=2e-5)


def test_verify_path_rejects_collisions_and_short_paths():
    robots = ring(4, 0.6)
    disk = circle(0.2)
    through = np.array([[0, 0, 0], [0.6, 0.0, 0.0], [3.0, 0.0, 0.0]])
    assert not verify_path(disk, robots, 0.15, through).ok
    short = np.array([[0, 0, 0], [0.3, 0.3, 0.0]])
    chk = verify_path(disk, robots, 0.15, short)
    assert not chk.ok and "reach" in chk.reason
    good = np.array([[0, 0, 0], [2.0, 2.0, 0.0]])
    assert verify_path(disk, robots, 0.15, good).ok


def test_c_obstacle_slice_contains_colliding_positions():
    rng = np.random.default_rng(5)
    robots = ring(3, 0.7)
    co_in = c_obstacle(BOX, robots, 0.15, 0.4, inscribed=True)
    co_out = c_obstacle(BOX, robots, 0.15, 0.4, inscribed=False)
    pts = rng.uniform(-1.5, 1.5, (400, 2))
    g = pose_clearance(BOX, robots, 0.15, np.column_stack([pts, np.full(400, 0.4)]))
    ins = shapely.contains_xy(co_in, pts[:, 0], pts[:, 1])
    outs = shapely.contains_xy(co_out, pts[:, 0], pts[:, 1])
    assert np.all(g[ins] < 0)  # inscribed: only colliding positions
    assert np.all(outs[g < 0])  # circumscribed: every colliding position


# --------------------------------------------------------------------------- bad input


def test_bad_input_raises_typed_errors(tmp_path):
    good = ring(3, 0.8)
    with pytest.raises(InvalidShapeError):
        check_cage("polygon:0,0;1,1;1,0;0,1", good, 0.1)  # self-intersecting
    with pytest.raises(InvalidShapeError):
        check_cage("blob:1", good, 0.1)
    with pytest.raises(InvalidShapeError):
        check_cage("rect:nan,1", good, 0.1)
    bad_file = tmp_path / "bad.json"
    bad_file.write_text("{not json")
    with pytest.raises(ShapeFileError):
        check_cage(str(bad_file), good, 0.1)
    with pytest.raises(ShapeFileError):
        check_cage(str(tmp_path / "missing.json"), good, 0.1)
    with pytest.raises(InvalidInputError):
        check_cage(BOX, [[np.nan, 0.0], [1, 1], [2, 2]], 0.1)
    with pytest.raises(InvalidInputError):
        check_cage(BOX, [[1, 2, 3]], 0.1)
    with pytest.raises(InvalidInputError):
        check_cage(BOX, [], 0.1)
    with pytest.raises(InvalidParameterError):
        check_cage(BOX, good, -0.1)
    with pytest.raises(InvalidParameterError):
        check_cage(BOX, good, float("nan"))
    with pytest.raises(InvalidParameterError):
        check_cage(BOX, good, 0.1, (0.0, float("nan"), 0.0))
    with pytest.raises(InvalidParameterError):
        check_cage(BOX, good, 0.1, band=0.0)
    with pytest.raises(InvalidParameterError):
        cage_tolerance(BOX, good, 0.1, resolution=-1.0)
    with pytest.raises(CollisionError):
        check_cage(BOX, [[0.3, 0.0], [2, 2], [3, 3]], 0.1)
    # every one of them is also a ValueError or OSError for callers that do not know robocage
    with pytest.raises(ValueError):
        check_cage(BOX, good, -0.1)


def test_tight_proof_meets_requested_band():
    coarse = check_cage(BOX, box_cross(0.18), 0.15, band=0.01, combinatorial=False)
    tight = check_cage(BOX, box_cross(0.18), 0.15, band=0.01, tight=True, combinatorial=False)
    assert coarse.verdict == tight.verdict == "caged"
    assert coarse.band > 0.01 >= tight.band  # a coarse proof reports its larger margin
    assert tight.slabs > coarse.slabs
    # an unresolved verdict reports a band no larger than requested
    unres = check_cage(BOX, box_cross(0.25), 0.15, band=0.05, combinatorial=False)
    assert unres.verdict == "uncertain" and unres.band <= 0.05
    assert "requested band reached" in unres.approximation
    # ... and the same scene is resolved at the default band
    assert check_cage(BOX, box_cross(0.25), 0.15).verdict == "caged"
