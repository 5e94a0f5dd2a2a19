"""Adversarial soundness tests of the certified caging test (cspace, reference, minkowski).

Every check here is against something that shares no code with the module under test:
dense samples of the exact (numpy-only) clearance of :mod:`robocage.reference`, shapely
distances of the transformed polygon, analytic thresholds, or rigid-motion invariance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from robocage import reference
from robocage.minkowski import dilate
from robocage.shapes import Polygon, polygon

# --------------------------------------------------------------------------- helpers


def boundary_points(geom, n: int = 4000) -> np.ndarray:
    """Dense points (N, 2) on every ring of a (multi)polygon, holes of area < 1e-12 skipped."""
    out = []
    for part in shapely.get_parts(geom):
        rings = [part.exterior] + [h for h in part.interiors if shapely.Polygon(h).area > 1e-12]
        for ring in rings:
            t = np.linspace(0.0, 1.0, n)
            out.append(shapely.get_coordinates(
                shapely.line_interpolate_point(ring, t, normalized=True)))
    return np.vstack(out) if out else np.zeros((0, 2))


def star(radii, phase: float = 0.0) -> Polygon:
    """Star-shaped polygon with the given vertex radii at equal angles (m)."""
    radii = np.asarray(radii, dtype=float)
    a = phase + 2 * np.pi * np.arange(len(radii)) / len(radii)
    return polygon(np.column_stack([radii * np.cos(a), radii * np.sin(a)]))


def exact_sd(shape: Polygon, pts: np.ndarray) -> np.ndarray:
    """Signed distance (m) to the polygon by shapely, independent of Polygon.signed_distance."""
    geo = shapely.Polygon(shape.vertices)
    d = shapely.distance(geo.exterior, shapely.points(pts))
    inside = shapely.contains_xy(geo, pts[:, 0], pts[:, 1])
    return np.where(inside, -d, d)


# --------------------------------------------------------------------------- dilate soundness


def test_regression_erosion_around_odd_reflex_angle_is_a_subset():
    # GEOS buffer fillets may span up to 1.5 angle quanta, so the old "scale the erosion
    # radius by 1 / cos(quantum / 2)" left chords 1.7e-6 m inside the excluded disk.
    dent = polygon([[0, 0], [1, 0.02], [2, 0], [2, 1], [0, 1]])  # reflex vertex, 2.3 deg turn
    for r in (0.3, 0.1):
        ero = dilate(dent, -r, inscribed=True, max_error=1e-5).polygon
        depth = -exact_sd(dent, boundary_points(ero, 20000))
        assert depth.min() >= r - 1e-12


def test_regression_circumscribed_dilation_contains_true_boundary():
    # many vertices with an exterior angle of 1.45 angle quanta: GEOS rounds to one piece
    q = 16
    ext = 1.45 * math.pi / (2 * q)
    n = int(2 * math.pi / ext)
    pts, x, a = [], np.zeros(2), 0.0
    for _ in range(n):
        pts.append(x.copy())
        x = x + np.array([math.cos(a), math.sin(a)])
        a += ext
    shape = polygon(np.array(pts))
    r = 1.0
    outer = dilate(shape, r, inscribed=False, quad_segs=q).polygon
    # points exactly at distance r: project dense points of a fine offset onto the level set
    fine = shapely.Polygon(shape.vertices).buffer(r, quad_segs=256)
    cand = boundary_points(fine, 6000)
    near = shape.nearest_boundary_point(cand)
    d = cand - near
    true_pts = near + r * d / np.hypot(d[:, 0], d[:, 1])[:, None]
    assert np.all(shapely.intersects_xy(outer, true_pts[:, 0], true_pts[:, 1]))


@st.composite
def random_star(draw):
    k = draw(st.integers(5, 11))
    radii = draw(st.lists(st.floats(0.3, 1.0), min_size=k, max_size=k))
    phase = draw(st.floats(0.0, 1.0))
    return star(radii, phase)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=random_star(), r=st.sampled_from([0.3, 0.05, -0.03, -0.12]),
       err=st.sampled_from([1e-2, 1e-3, 1e-5]), seed=st.integers(0, 2**16))
def test_dilate_subset_superset_and_error_on_random_nonconvex(shape, r, err, seed):
    rng = np.random.default_rng(seed)
    inner = dilate(shape, r, inscribed=True, max_error=err)
    outer = dilate(shape, r, inscribed=False, max_error=err)
    assert inner.error <= err * (1 + 1e-9) + 1e-12 and outer.error <= err * (1 + 1e-9) + 1e-12
    x = rng.uniform(-1.4, 1.4, (6000, 2))
    sd = exact_sd(shape, x)
    i_in = shapely.intersects_xy(inner.polygon, x[:, 0], x[:, 1])
    o_in = shapely.intersects_xy(outer.polygon, x[:, 0], x[:, 1])
    assert np.all(sd[i_in] <= r + 1e-12)  # subset
    assert np.all(o_in[sd <= r])  # superset
    assert np.all(i_in[sd <= r - inner.error - 1e-12])  # Hausdorff error of the subset
    assert np.all(sd[o_in] <= r + outer.error + 1e-12)  # ... and of the superset
    # the boundaries too (the worst points of a chord are not vertices)
    if not inner.polygon.is_empty:
        assert exact_sd(shape, boundary_points(inner.polygon, 3000)).max() <= r + 1e-12
    if not outer.polygon.is_empty:
        assert exact_sd(shape, boundary_points(outer.polygon, 3000)).min() >= r - 1e-12


# --------------------------------------------------------------------------- cspace sets


from robocage import cspace  # noqa: E402  (after the dilate tests on purpose)
from robocage.cspace import cage_tolerance, check_cage, verify_path  # noqa: E402
from robocage.shapes import Disk, circle, rectangle, rotation  # noqa: E402


def slab_set_extremes(shape, robots, r, key, *, pose=(0.0, 0.0, 0.0), band=0.01, nb=1500,
                      nth=17):
    """Largest clearance on the inner obstacles and smallest clearance - kappa on the boundary
    of the outer obstacles of one theta slab, over dense boundary samples and dense theta.

    Soundness needs the first < 0 (inner obstacles collide at every theta of the slab) and
    the second >= 0 (outside the outer obstacles the clearance is >= kappa).
    """
    robots = np.asarray(robots, dtype=float)
    eng = cspace._engine.Engine(shape, robots, r, pose, band, 1 << 20)
    lo, hi = eng.lohi(key)
    ths = eng.base + np.linspace(lo, hi, nth)
    out = []
    for kind in ("inner", "outer"):
        geom = eng._dilation(eng.radius(kind, key[0]), kind == "inner", eng.arc_error(key[0]))
        if geom.is_empty:
            out.append(-np.inf if kind == "inner" else np.inf)
            continue
        obst = shapely.union_all(cspace._mirror_place(geom, robots,
                                                      np.array([eng.mid_angle(key)]))[0])
        pts = boundary_points(obst, nb)
        q = np.column_stack([np.repeat(pts, nth, axis=0), np.tile(ths, len(pts))])
        g = reference.clearance(shape, robots, r, q)
        out.append(g.max() if kind == "inner" else g.min() - eng.kappa)
    return tuple(out)


def notch_needle() -> Polygon:
    """Thin bar 2 x 0.05 with a shallow V notch near one tip (reflex vertex near rho)."""
    hw, depth = 0.02, 0.008
    return polygon([[-1, -0.025], [1, -0.025], [1, 0.025], [0.98 + hw, 0.025],
                    [0.98, 0.025 - depth], [0.98 - hw, 0.025], [-1, 0.025]])


def test_regression_inner_obstacle_collides_near_a_reflex_vertex():
    # with the GEOS-buffer erosion, the inner obstacle of a point robot sitting in the
    # notch contained positions that are free (clearance +2.7e-5 m) at level-3 slabs
    shape = notch_needle()
    robots = [shape.vertices[4] + np.array([0.0, 0.001]), [5.0, 5.0]]
    worst_in, worst_out = slab_set_extremes(shape, robots, 0.0, (3, 0))
    assert worst_in < 0.0
    assert worst_out >= -1e-12


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(shape=st.one_of(random_star(), st.sampled_from([rectangle(1.0, 0.6), rectangle(1.2, 0.05),
                                                          notch_needle()])),
       r=st.sampled_from([0.0, 0.004, 0.05, 0.15]), level=st.integers(0, 6),
       slab=st.integers(0, 10**6), seed=st.integers(0, 2**16))
def test_inner_and_outer_slab_sets_are_sound(shape, r, level, slab, seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 4))
    # robots near the shape (some inside its hull, in concavities): the sets must still be sound
    robots = rng.uniform(-1.0, 1.0, (k, 2)) * (shape.rho + r)
    key = (level, slab % (32 * 2**level))
    worst_in, worst_out = slab_set_extremes(shape, robots, r, key, nb=600, nth=9)
    assert worst_in < 0.0
    assert worst_out >= -1e-12


# --------------------------------------------------------------------------- independent re-check


def shapely_clearance(shape, robots, r, poses) -> np.ndarray:
    """Clearance (m) by shapely distances of the transformed polygon to the robot points."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    robots = np.asarray(robots, dtype=float)
    if isinstance(shape, Disk):
        d = np.hypot(robots[None, :, 0] - poses[:, None, 0], robots[None, :, 1] - poses[:, None, 1])
        return (d - shape.radius).min(axis=1) - r
    v = np.asarray(shape.vertices)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    x = poses[:, None, 0] + c[:, None] * v[None, :, 0] - s[:, None] * v[None, :, 1]
    y = poses[:, None, 1] + s[:, None] * v[None, :, 0] + c[:, None] * v[None, :, 1]
    polys = shapely.polygons(np.stack([x, y], axis=-1))
    pts = shapely.points(robots)
    outside = shapely.distance(polys[:, None], pts[None, :])
    to_ring = shapely.distance(shapely.get_exterior_ring(polys)[:, None], pts[None, :])
    inside = shapely.contains(polys[:, None], pts[None, :])
    return np.where(inside, -to_ring, outside).min(axis=1) - r


def assert_escape_independently(shape, robots, r, path) -> float:
    """Prove a pose path free with shapely clearances (adaptive Lipschitz bisection)."""
    path = np.asarray(path, dtype=float)
    robots = np.asarray(robots, dtype=float)
    rho = 0.0 if isinstance(shape, Disk) else float(np.hypot(*np.asarray(shape.vertices).T).max())
    size = shape.radius if isinstance(shape, Disk) else rho
    cbar = robots.mean(axis=0)
    assert np.hypot(*(path[-1, :2] - cbar)) > np.hypot(*(robots - cbar).T).max() + size + r
    qa, qb = path[:-1], path[1:]
    ga, gb = shapely_clearance(shape, robots, r, qa), shapely_clearance(shape, robots, r, qb)
    gmin = min(ga.min(), gb.min())
    assert gmin > 0
    for _ in range(60):
        mot = np.hypot(*(qb[:, :2] - qa[:, :2]).T) + rho * np.abs(qb[:, 2] - qa[:, 2])
        bad = ga + gb <= mot * (1 + 1e-9) + 1e-13
        if not bad.any():
            return float(gmin)
        qa, qb, ga, gb = qa[bad], qb[bad], ga[bad], gb[bad]
        assert len(qa) < 200_000, "escape path not resolved"
        qm = 0.5 * (qa + qb)
        gm = shapely_clearance(shape, robots, r, qm)
        gmin = min(gmin, float(gm.min()))
        assert gm.min() > 0, f"escape path collides (clearance {gm.min():.3g} m)"
        qa, qb = np.concatenate([qa, qm]), np.concatenate([qm, qb])
        ga, gb = np.concatenate([ga, gm]), np.concatenate([gm, gb])
    raise AssertionError("escape path not resolved")


def verdict(shape, robots, r, pose=(0.0, 0.0, 0.0), **kw) -> str:
    """check_cage verdict; an escape path is re-proven independently before it counts."""
    res = check_cage(shape, robots, r, pose, **kw)
    if res.verdict == "escapes":
        assert np.array_equal(res.escape_path[0], np.asarray(res.pose, dtype=float))
        assert_escape_independently(shape, robots, r, res.escape_path)
    return res.verdict


# --------------------------------------------------------------------------- analytic scenes


def c_shape(mouth: float) -> Polygon:
    """1 x 1 square ring (wall 0.2, pocket 0.6 x 0.6) with a slot of width ``mouth`` (m)."""
    h = mouth / 2
    return polygon([[-0.5, -0.5], [0.5, -0.5], [0.5, -h], [0.3, -h], [0.3, -0.3], [-0.3, -0.3],
                    [-0.3, 0.3], [0.3, 0.3], [0.3, h], [0.5, h], [0.5, 0.5], [-0.5, 0.5]])


@pytest.mark.parametrize("mouth,r", [(0.25, 0.14), (0.25, 0.13), (0.25, 0.12), (0.29, 0.15),
                                     (0.31, 0.15)])
def test_one_robot_cages_a_c_shape_iff_the_slot_is_narrower_than_the_robot(mouth, r):
    # one robot in the pocket: it can only leave through the slot (truth: caged iff mouth < 2r)
    shape = c_shape(mouth)
    robot = -np.zeros(2)[None, :]  # pocket centre in the object frame
    v = verdict(shape, robot, r)
    assert v == ("caged" if mouth < 2 * r else "escapes")


def test_two_robots_cage_a_u_but_one_does_not():
    # a U with a narrow slot: robot A deep in the slot, robot B right under the base
    u = polygon([[-0.3, -0.3], [0.3, -0.3], [0.3, 0.3], [0.12, 0.3], [0.12, -0.1],
                 [-0.12, -0.1], [-0.12, 0.3], [-0.3, 0.3]])
    off = -np.zeros(2)
    a = off + [0.0, 0.03]  # slot is 0.24 wide, robot 0.22: it cannot turn much
    b = off + [0.0, -0.3 - 0.115]
    assert verdict(u, [a, b], 0.11) == "caged"
    assert verdict(u, [a], 0.11) == "escapes"  # the U slides off robot A
    assert verdict(u, [b], 0.11) == "escapes"


def gate_lemma_caged(robots, p0, min_width, r) -> bool:
    """Sufficient caging condition for a centrally symmetric convex object (no shared code).

    The object centre must leave the convex hull of the robot centres through a hull edge
    (a robot itself is never on the centre's path); there, the chord of the r-grown object
    along that edge passes through the centre, so it is at least ``min_width + 2 r`` long
    and lies between the two robots. Hence if every hull edge is shorter, the object is
    caged (given the robots are in convex position around the start).
    """
    hull = shapely.convex_hull(shapely.MultiPoint(np.asarray(robots)))
    if hull.geom_type != "Polygon" or not hull.contains(shapely.Point(p0)):
        return False
    ring = np.asarray(hull.exterior.coords)
    if len(ring) - 1 != len(robots):
        return False  # a robot inside the hull: keep the lemma's setting simple
    return bool(np.all(np.hypot(*np.diff(ring, axis=0).T) < min_width + 2 * r))


def box_cross(d, w=1.0, h=0.6):
    return np.array([[w / 2 + d, 0], [-w / 2 - d, 0], [0, h / 2 + d], [0, -h / 2 - d]])


@pytest.mark.parametrize("d", [0.16, 0.2, 0.228])
def test_box_cross_below_the_gate_lemma_threshold_is_caged(d):
    # gates sqrt((0.5 + d)^2 + (0.3 + d)^2) < 0.6 + 2 r  <=>  d < 0.2285 (r = 0.15)
    assert gate_lemma_caged(box_cross(d), (0, 0), 0.6, 0.15)
    assert verdict(rectangle(1.0, 0.6), box_cross(d), 0.15) == "caged"


def test_box_cross_translational_escape_threshold():
    # at theta = 0 the box lifts over the side robot iff d >= h/2 + 2r = 0.6 (r = 0.15)
    assert verdict(rectangle(1.0, 0.6), box_cross(0.62), 0.15) == "escapes"
    # well before that it escapes by rotating (d between the gate lemma and 0.6)
    assert verdict(rectangle(1.0, 0.6), box_cross(0.35), 0.15) == "escapes"


@settings(max_examples=16, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(w=st.floats(0.3, 1.0), aspect=st.floats(0.3, 1.0), r=st.sampled_from([0.05, 0.15]),
       gap=st.floats(0.0, 0.03), f=st.floats(0.7, 2.2), theta0=st.floats(0.0, 2 * math.pi),
       jitter=st.floats(0.0, 0.4), seed=st.integers(0, 2**16))
def _gate_lemma_case(w, aspect, r, gap, f, theta0, jitter, seed):
    """Robots in convex position on the grown boundary of a rectangle, spaced near the gate
    lemma's threshold; when the lemma proves a cage the fast test must not report an
    (independently re-proven) escape."""
    from robocage.minkowski import boundary_samples

    rng = np.random.default_rng(seed)
    h = w * aspect
    box = rectangle(w, h)
    turned = Polygon(box.vertices @ rotation(theta0).T)
    per = boundary_samples(turned, r + gap, count=64).length
    n = int(min(16, max(3, math.ceil(per / (f * (h + 2 * r))))))
    dense = boundary_samples(turned, r + gap, count=8 * n).points
    idx = (np.arange(n) * 8 + np.round(jitter * rng.uniform(-4, 4, n))).astype(int) % (8 * n)
    robots = dense[np.unique(idx)]
    gaps = np.hypot(*(robots[:, None] - robots[None]).transpose(2, 0, 1))
    # robots are solid: overlapping formations are invalid input (not a caging question)
    assume(gaps[np.triu_indices(len(robots), 1)].min() >= 2 * r)
    v = verdict(box, robots, r, (0.0, 0.0, theta0))
    if gate_lemma_caged(robots, (0.0, 0.0), h, r):
        assert v != "escapes"
        _GATE_OUTCOMES.append(("lemma", v))
    else:
        _GATE_OUTCOMES.append(("open", v))


_GATE_OUTCOMES: list = []


def test_gate_lemma_never_contradicted():
    _GATE_OUTCOMES.clear()
    _gate_lemma_case()
    kinds = {v for k, v in _GATE_OUTCOMES}
    assert any(k == "lemma" for k, _ in _GATE_OUTCOMES), _GATE_OUTCOMES
    assert {"caged", "escapes"} <= kinds, _GATE_OUTCOMES


def disk_enclosed(robots, p0, reach) -> bool:
    """Analytic caging proof for a disk (no shared code): the segments between robot centres
    closer than ``2 reach`` (``reach = R + r``) lie in the union of the open C-obstacle
    disks; if they enclose ``p0``, its free component is bounded."""
    c = np.asarray(robots, dtype=float)
    segs = [shapely.LineString([c[i], c[j]]) for i in range(len(c)) for j in range(i + 1, len(c))
            if math.dist(c[i], c[j]) < 2 * reach]
    if not segs:
        return False
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(
        shapely.union_all(segs))))
    return bool(np.any(shapely.contains_xy(faces, p0[0], p0[1]))) if len(faces) else False


@settings(max_examples=25, deadline=None, derandomize=True)
@given(n=st.integers(2, 9), R=st.floats(0.05, 0.5), r=st.sampled_from([0.0, 0.02, 0.15]),
       spread=st.floats(0.6, 1.6), seed=st.integers(0, 2**16))
def test_disk_among_random_robots_matches_analytic_enclosure(n, R, r, spread, seed):
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-0.2, 0.2, 2) * (R + r)
    # n robots clear of the start disk and of each other (overlapping robots are invalid input)
    placed: list = []
    for _ in range(50 * n):
        if len(placed) == n:
            break
        c = rng.uniform(-1, 1, 2) * spread * (R + r) * 1.5
        if math.hypot(*(c - p0)) >= R + r and all(math.hypot(*(c - q)) > 2 * r for q in placed):
            placed.append(c)
    assume(len(placed) >= 2)
    robots = np.array(placed)
    v = verdict(circle(R), robots, r, (p0[0], p0[1], 0.3))
    enclosed = disk_enclosed(robots, p0, R + r)
    if enclosed:
        assert v != "escapes"
    ref = reference.reference_cage(circle(R), robots, r, (p0[0], p0[1], 0.3), band=0.002)
    assert {v, ref.verdict} != {"caged", "escapes"}
    if ref.verdict == "caged":
        assert v == "caged"  # the fast test is exact for disks up to its 1e-4 m arcs


def test_disk_threshold_just_inside_and_outside():
    R, r, n = 0.3, 0.1, 5
    a_star = (R + r) / math.sin(math.pi / n)
    ring = lambda a: a * np.column_stack([np.cos(2 * np.pi * np.arange(n) / n),  # noqa: E731
                                          np.sin(2 * np.pi * np.arange(n) / n)])
    for rel in (1e-12, 1e-9, 1e-6):
        assert verdict(circle(R), ring(a_star * (1 - rel)), r) in ("caged", "uncertain")
        assert verdict(circle(R), ring(a_star * (1 + rel)), r) in ("escapes", "uncertain")
    assert verdict(circle(R), ring(a_star), r) == "uncertain"
    assert verdict(circle(R), ring(a_star * (1 - 1e-3)), r) == "caged"
    # the gap exceeds the diameter by 8e-4 m: an escape needs clearance band / 4 < 4e-4 m
    assert verdict(circle(R), ring(a_star * (1 + 1e-3)), r) == "uncertain"
    assert verdict(circle(R), ring(a_star * (1 + 1e-3)), r, band=1e-3) == "escapes"


# --------------------------------------------------------------------------- invariance


@pytest.mark.parametrize("d,expected", [(0.18, "caged"), (0.25, "caged"), (0.29, "escapes")])
@pytest.mark.parametrize("scale,offset", [(1e-3, 0.0), (1e3, 0.0), (1.0, 1e4), (1e-3, 1e4),
                                          (1.0, -3e5)])
def test_scale_and_far_offset_keep_the_verdict(d, expected, scale, offset):
    # regression: at scale 1e-3 with a 1e4 offset the numeric margin (1e-9 times the
    # coordinate magnitude) used to exceed the band, so every verdict was "uncertain";
    # check_cage now works in a frame centred at the robots
    box = rectangle(1.0, 0.6).scaled(scale)
    robots = box_cross(d) * scale + offset
    assert verdict(box, robots, 0.15 * scale, (offset, offset, 0.0), band=0.01 * scale) == expected


@pytest.mark.parametrize("theta0", [1e-13, -1e-13, 2 * math.pi / 64, 2 * math.pi - 1e-13,
                                    2 * math.pi, -math.pi, 1e3, -1e4 + 0.3])
def test_start_angle_edge_cases(theta0):
    # the whole scene turned with the start angle, including angles on (initial) slab
    # boundaries and far outside [0, 2 pi)
    box = rectangle(1.0, 0.6)
    for d, expected in ((0.25, "caged"), (0.29, "escapes")):
        robots = box_cross(d) @ rotation(theta0).T
        assert verdict(box, robots, 0.15, (0.0, 0.0, theta0)) == expected


# --------------------------------------------------------------------------- verify_path


@pytest.mark.parametrize("eps,ok", [(1e-4, True), (1e-6, True), (-1e-7, False), (-1e-10, False)])
def test_verify_path_grazing_a_robot(eps, ok):
    # a disk slides past a robot at lateral distance R + r + eps; the closest approach is
    # not a sample (asymmetric path), so only the Lipschitz bisection can find it
    R, r = 0.3, 0.1
    robots = np.array([[0.0, 0.0], [0.0, 5.0]])
    path = np.array([[-10.0, R + r + eps, 0.0], [7.3, R + r + eps, 0.0]])
    chk = verify_path(circle(R), robots, r, path)
    assert chk.ok is ok
    if ok:
        assert eps <= chk.min_clearance <= eps + 1e-5
        assert_escape_independently(circle(R), robots, r, path)


def test_verify_path_sees_collisions_during_rotation():
    needle = rectangle(1.0, 0.02)
    robots = np.array([[0.1, 0.45]])
    # two full turns in one straight piece: the tip sweeps through the robot
    spin = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 4 * math.pi], [5.0, 0.0, 4 * math.pi]])
    assert not verify_path(needle, robots, 0.02, spin).ok
    # the same end poses without turning are fine
    assert verify_path(needle, robots, 0.02, [[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]]).ok
    # and a path that stays near the robots does not prove an escape
    short = verify_path(needle, robots, 0.02, [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    assert not short.ok and "reach" in short.reason


# --------------------------------------------------------------------------- robot counts


@settings(max_examples=10, deadline=None, derandomize=True)
@given(shape=st.sampled_from([rectangle(1.0, 0.6), rectangle(1.0, 0.03), circle(0.3)]),
       angle=st.floats(0, 2 * math.pi), gap=st.floats(0.0, 0.05),
       r=st.sampled_from([0.0, 0.15]), theta0=st.floats(0, 2 * math.pi))
def test_one_robot_never_cages_a_convex_object(shape, angle, gap, r, theta0):
    # a separating line exists: translating away from the robot is free forever
    size = shape.rho if isinstance(shape, Polygon) else shape.radius
    robot = (size + r + gap) * np.array([[math.cos(angle), math.sin(angle)]])
    assume(shapely_clearance(shape, robot, r, [(0.0, 0.0, theta0)])[0] >= 0)
    assert verdict(shape, robot, r, (0.0, 0.0, theta0)) != "caged"


# --------------------------------------------------------------------------- tolerance


def test_tolerance_of_the_c_shape_is_below_the_exact_value():
    # one robot in the pocket: with radius r - eps it escapes iff 2 (r - eps) <= mouth, so
    # eps* = r - mouth / 2 exactly; the bisection must stay below it and resolve it
    mouth, r = 0.25, 0.15
    shape = c_shape(mouth)
    robot = -np.zeros(2)[None, :]
    tol = cage_tolerance(shape, robot, r, resolution=2e-3)
    truth = r - mouth / 2
    assert tol.verdict_at_zero == "caged" and not tol.eps_star_capped
    assert tol.eps_star <= truth
    assert tol.eps_star >= truth - tol.eps_star_resolution - 0.01  # within resolution + band
    # just above the truth the shrunk-radius cage is open: never "caged"
    assert check_cage(shape, robot, r - truth - 1e-6).verdict != "caged"


# --------------------------------------------------------------------------- path consistency


def free_segment(shape, robots, r, a, b) -> bool:
    """Lipschitz proof (shapely clearances) that the straight pose segment a-b is free."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rho = 0.0 if isinstance(shape, Disk) else shape.rho
    mot = math.hypot(*(b[:2] - a[:2])) + rho * abs(b[2] - a[2])
    n = max(1, int(math.ceil(mot / 2e-3)))
    q = a + np.linspace(0, 1, n + 1)[:, None] * (b - a)
    g = shapely_clearance(shape, robots, r, q)
    return bool(np.all(g > 0) and np.all(g[:-1] + g[1:] > mot / n))


@pytest.mark.parametrize("case", ["box", "L", "needle"])
def test_every_pose_on_an_escape_path_escapes_and_caged_neighbours_are_caged(case):
    """Poses connected to the start are in the same free component: same truth."""
    rng = np.random.default_rng(11)
    if case == "box":
        shape, robots, r = rectangle(1.0, 0.6), box_cross(0.29), 0.15
        caged_robots = box_cross(0.22)
    elif case == "L":
        shape = polygon(np.array([[0, 0], [1, 0], [1, 0.35], [0.35, 0.35], [0.35, 1], [0, 1]]) * 0.5)
        robots, r = c_ring(shape, 0.1, 0.03, 5), 0.1
        caged_robots = c_ring(shape, 0.1, 0.012, 10)  # 11 would overlap each other
    else:
        shape, r = rectangle(0.4, 0.02), 0.02
        robots = needle_ring(0.03, 36)
        caged_robots = None  # covered by test_needle_ring_needs_alignment (slow to prove)
    res = check_cage(shape, robots, r)
    assert res.verdict == "escapes"
    assert_escape_independently(shape, robots, r, res.escape_path)
    path = res.escape_path
    for t in (0.25, 0.5, 0.75):
        i = int(t * (len(path) - 1))
        q = path[i] + 0.5 * (path[i + 1] - path[i])
        assert check_cage(shape, robots, r, tuple(q)).verdict != "caged"
    if caged_robots is None:
        return
    base = check_cage(shape, caged_robots, r, band=0.005)
    assert base.verdict == "caged"
    tried = 0
    for _ in range(40):
        q = rng.normal(0, 1, 3) * np.array([0.02, 0.02, 0.05])
        if free_segment(shape, caged_robots, r, (0.0, 0.0, 0.0), q):
            tried += 1
            assert check_cage(shape, caged_robots, r, tuple(q), band=0.005).verdict != "escapes"
        if tried == 3:
            break
    assert tried >= 1


def c_ring(shape, r, gap, n):
    """n robots evenly on the convex hull of ``shape`` grown by r + gap."""
    from robocage.minkowski import boundary_samples

    hull = Polygon(np.asarray(shapely.convex_hull(shape.to_shapely()).exterior.coords)[:-1])
    return boundary_samples(hull, r + gap, count=n).points + np.zeros(2)


def needle_ring(gap, n, r=0.02):
    """n robots on a circle with gaps (between robot disks) of ``gap`` m at angles 2 pi k / n."""
    a = (gap + 2 * r) / (2 * math.sin(math.pi / n))
    ang = (np.arange(n) + 0.5) * 2 * math.pi / n
    return a * np.column_stack([np.cos(ang), np.sin(ang)])


@pytest.mark.parametrize("gap,band,expected", [(0.014, 0.002, "caged"), (0.026, 0.002, "escapes"),
                                               (0.03, 0.01, "escapes")])
def test_needle_ring_needs_alignment(gap, band, expected):
    # a 0.4 x 0.02 needle inside 36 robots (r = 0.02, ring radius 0.31-0.36 > half length):
    # by the gate lemma it is caged iff every gap < 0.02; otherwise it turns to a gap and
    # slides out radially (analytic escape). Started misaligned by 0.07 rad.
    shape, r = rectangle(0.4, 0.02), 0.02
    robots = needle_ring(gap, 36)
    assert gate_lemma_caged(robots, (0, 0), 0.02, r) == (gap < 0.02)
    assert verdict(shape, robots, r, (0.0, 0.0, 0.07), band=band) == expected


def test_touching_start_is_never_caged_when_the_object_escapes():
    box = rectangle(1.0, 0.6)
    robots = box_cross(0.5)
    # the box shifted right until its side touches the right robot exactly
    pose = (0.5 - 0.15, 0.0, 0.0)
    assert abs(shapely_clearance(box, robots, 0.15, [pose])[0]) < 1e-12
    res = check_cage(box, robots, 0.15, pose)
    assert res.verdict == "uncertain"
    assert "touches a robot" in res.approximation


@pytest.mark.parametrize("r,expected", [(0.15, "caged"), (0.10, "escapes")])
def test_c_shape_reference_agrees(r, expected):
    # the brute-force grid settles the one-robot pocket scene at band 0.02 (3-4 s each)
    shape = c_shape(0.25)
    robot = -np.zeros(2)[None, :]
    assert reference.reference_cage(shape, robot, r, band=0.02).verdict == expected
    assert verdict(shape, robot, r) == expected


def test_free_component_with_a_hole_and_an_island():
    # disk between a ring of 16 robots and one robot at the centre: the start's free slice
    # is an annulus (a polygon with a hole); the centre robot's obstacle is the island
    R, r, a = 0.1, 0.05, 0.6
    ang = np.arange(16) * np.pi / 8
    robots = np.vstack([a * np.column_stack([np.cos(ang), np.sin(ang)]), [[0.0, 0.0]]])
    start = (0.3, 0.05, 0.0)  # between the centre robot (reach 0.15) and the ring (0.45)
    assert 2 * a * math.sin(math.pi / 16) < 2 * (R + r)  # ring gaps closed
    assert disk_enclosed(robots, start[:2], R + r)
    assert verdict(circle(R), robots, r, start) == "caged"
    # open one gap of the ring: it escapes, around the island
    assert verdict(circle(R), np.delete(robots, 1, axis=0), r, start) == "escapes"
    # same for a box (rotation included): gate lemma 2 sin(pi / 20) < 0.1 + 2 r
    box = rectangle(0.2, 0.1)
    ang = np.arange(20) * np.pi / 10
    robots = np.vstack([np.column_stack([np.cos(ang), np.sin(ang)]), [[0.0, 0.0]]])
    assert gate_lemma_caged(robots[:-1], (0.55, 0.0), 0.1, 0.12)
    assert verdict(box, robots, 0.12, (0.55, 0.0, 0.3)) == "caged"
    assert verdict(box, np.delete(robots, 0, axis=0), 0.12, (0.55, 0.0, 0.3)) == "escapes"


def test_reference_clearance_rejects_bad_poses():
    from robocage.errors import InvalidInputError

    with pytest.raises(InvalidInputError):
        reference.clearance(rectangle(1, 1), [[2.0, 0.0]], 0.1, [[0.0, np.nan, 0.0]])
    with pytest.raises(InvalidInputError):
        reference.clearance(rectangle(1, 1), [[2.0, 0.0]], 0.1, [[0.0, 0.0]])


# --------------------------------------------------------------------------- one robot: exact truth


def spiral(turns=1.6, a=0.15, pitch=0.22, t=0.08, n=80) -> Polygon:
    """A thick polygonal spiral arm (m); its channel winds from the centre to the outside."""
    phi = np.linspace(0, 2 * math.pi * turns, n)
    rr = a + pitch * phi / (2 * math.pi)
    line = shapely.LineString(np.column_stack([rr * np.cos(phi), rr * np.sin(phi)]))
    g = shapely.simplify(line.buffer(t / 2, cap_style="flat", join_style="mitre"), 1e-4)
    return polygon(np.asarray(g.exterior.coords)[:-1])


def one_robot_truth(shape, x, r) -> str:
    """Exact caging truth for ONE robot, by a 2-D argument sharing no code with cspace.

    ``(p, theta) -> (Rot(-theta)(c - p), theta)`` maps the free configurations onto
    ``F x S^1`` with ``F = {x : dist(x, O) >= r}`` in the object frame, so the object is
    caged iff the robot's object-frame position lies in a bounded component of ``F``.
    Decided with a GEOS buffer slightly smaller (vertices on circles of radius < r: a
    subset of the dilation) and one 1 % larger (a superset despite its fillet rounding).
    """
    geo = shapely.Polygon(shape.vertices)
    box = shapely.box(-10, -10, 10, 10)
    out = []
    for obst in (geo.buffer(r * (1 - 1e-3), quad_segs=64) if r > 0 else geo,
                 geo.buffer(r * 1.01 + 1e-4, quad_segs=64)):
        comp = [p for p in shapely.get_parts(shapely.difference(box, obst))
                if p.covers(shapely.Point(x))]
        out.append(None if not comp else bool(comp[0].intersects(shapely.Point(-10, -10))))
    if out[0] is False:
        return "caged"
    if out[1] is True:
        return "escapes"
    return "uncertain"


ONE_ROBOT_SHAPES = [spiral(), c_shape(0.25), c_shape(0.2),
                    polygon([[0, 0], [1, 0], [1, 0.6], [0.85, 0.6], [0.85, 0.2], [0.6, 0.2],
                             [0.6, 0.6], [0.4, 0.6], [0.4, 0.2], [0.15, 0.2], [0.15, 0.6],
                             [0, 0.6]]),  # comb
                    star([0.5, 0.25] * 5)]


@settings(max_examples=24, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(si=st.integers(0, len(ONE_ROBOT_SHAPES) - 1), r=st.sampled_from([0.0, 0.05, 0.11, 0.14]),
       u=st.floats(-1, 1), v=st.floats(-1, 1), theta0=st.floats(0, 2 * math.pi),
       pocket=st.booleans())
@example(si=1, r=0.14, u=0.3, v=-0.5, theta0=1.0, pocket=True)
@example(si=2, r=0.11, u=-0.9, v=0.2, theta0=5.0, pocket=True)
@example(si=2, r=0.09, u=0.0, v=0.0, theta0=2.0, pocket=True)
@example(si=0, r=0.05, u=0.26, v=-0.26, theta0=0.4, pocket=False)
def _one_robot_case(si, r, u, v, theta0, pocket):
    shape = ONE_ROBOT_SHAPES[si]
    # object-frame robot position: random, or the middle of the C's pocket
    x = np.array([0.1 * u, 0.1 * v]) - np.zeros(2) if pocket and si in (1, 2) \
        else np.array([u, v]) * shape.rho
    assume(exact_sd(shape, x[None, :])[0] >= r + 1e-3)
    truth = one_robot_truth(shape, x, r)
    robot = (rotation(theta0) @ x)[None, :]
    got = verdict(shape, robot, r, (0.0, 0.0, theta0))
    assert got == truth or got == "uncertain", (truth, got)
    _ONE_ROBOT.append((si, truth, got))


_ONE_ROBOT: list = []


def test_one_robot_matches_the_exact_planar_truth():
    _ONE_ROBOT.clear()
    _one_robot_case()
    assert {"caged", "escapes"} <= {t for _, t, _ in _ONE_ROBOT}, _ONE_ROBOT
