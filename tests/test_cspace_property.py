"""Property tests of the certified check against analytic truths and the grid reference.

Cases near the caging threshold (within 1 mm) are generated on purpose: the combinatorial
proofs decide them exactly, and nothing may contradict the independent brute force.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint

from robocage import reference
from robocage.cspace import cage_tolerance, check_cage
from robocage.shapes import Polygon, circle

FAST = settings(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=5, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def ring(k, a, phase=0.0, centre=(0.0, 0.0)):
    ang = phase + np.arange(k) * 2 * math.pi / k
    return np.asarray(centre) + a * np.column_stack([np.cos(ang), np.sin(ang)])


def min_width(v: np.ndarray) -> float:
    """Least width of a convex polygon by brute force over edge normals (test's own code)."""
    best = math.inf
    for i in range(len(v)):
        e = v[(i + 1) % len(v)] - v[i]
        n = np.array([e[1], -e[0]]) / math.hypot(*e)
        p = v @ n
        best = min(best, float(p.max() - p.min()))
    return best


def random_convex(seed: int, size: float) -> Polygon:
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(9, 2)) * np.array([1.0, rng.uniform(0.4, 1.0)])
    hull = np.asarray(MultiPoint(pts).convex_hull.exterior.coords)[:-1]
    hull = hull / np.abs(hull).max() * size
    return Polygon(hull)


def random_star(seed: int, size: float) -> Polygon:
    rng = np.random.default_rng(seed)
    n = 9
    ang = np.sort(rng.uniform(0, 2 * math.pi, n))
    rad = size * rng.uniform(0.55, 1.0, n)
    return Polygon(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))


@FAST
@given(R=st.floats(0.2, 0.5), r=st.floats(0.05, 0.15), k=st.integers(3, 6),
       delta=st.floats(-1e-3, 1e-3), phase=st.floats(0, 2 * math.pi),
       centre=st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
def test_disk_ring_within_a_millimetre_of_the_threshold(R, r, k, delta, phase, centre):
    # truth (analytic): a disk in a ring of k robots is caged iff the chord between adjacent
    # robot centres is below 2 (R + r); the disk's centre is off the frame origin on purpose
    assume(abs(delta) >= 1e-6)
    chord = 2 * (R + r) + delta
    a = chord / (2 * math.sin(math.pi / k))
    assume(a > R + r + 1e-4)  # the start pose is free
    disk = circle(R) if centre == (0.0, 0.0) else type(circle(R))(R, center=centre)
    res = check_cage(disk, ring(k, a, phase, centre), r)
    if delta < 0:
        assert res.verdict == "caged"  # exact: the combinatorial proof has no band
    else:
        assert res.verdict != "caged"


@FAST
@given(seed=st.integers(0, 10_000), k=st.integers(3, 7), delta=st.floats(-1e-3, 1e-3),
       theta0=st.floats(0, 2 * math.pi))
def test_gate_threshold_of_random_convex_polygons(seed, k, delta, theta0):
    # robots on a ring whose largest gap is w_min + 2r - delta: for delta > 0 no orientation
    # lets the polygon through any gap, so it is caged (gate lemma, checked here with the
    # test's own min-width); the certified check must prove it, within 1 mm of the threshold
    shape = random_convex(seed, 0.4)
    wmin = min_width(shape.vertices)
    c = np.asarray(shape.centroid)
    a = 0.9 * float(shape.rho) + 0.3
    robots = ring(k, a, 0.3, c)
    gap = 2 * a * math.sin(math.pi / k)
    r = 0.5 * (gap - wmin + delta)
    assume(0.02 < r < 0.5 * gap)  # feasible, robots of useful size
    pose = (c[0] - (math.cos(theta0) * c[0] - math.sin(theta0) * c[1]),
            c[1] - (math.sin(theta0) * c[0] + math.cos(theta0) * c[1]), theta0)
    # the start must be free: the polygon rotated about its centroid stays inside the ring
    g = reference.clearance(shape, robots, r, np.array([pose]))[0]
    assume(g > 1e-4)
    res = check_cage(shape, robots, r, pose)
    if delta > 1e-7:
        assert res.verdict == "caged", (seed, k, delta)
    tol = cage_tolerance(shape, robots, r, pose) if res.verdict == "caged" else None
    if tol is not None:
        # the shrunk-radius cage holds at eps* - resolution (never over-estimated)
        shrunk = max(0.0, r - tol.eps_star)
        assert check_cage(shape, robots, shrunk, pose).verdict == "caged"


def _reference_agrees(shape, robots, r, pose):
    fast = check_cage(shape, robots, r, pose)
    ref = reference.reference_cage(shape, robots, r, pose, band=0.03)
    assert {fast.verdict, ref.verdict} != {"caged", "escapes"}, (fast.verdict, ref.verdict)
    # the slab engine alone without escape search (lazy slabs, stop on a path at the band)
    slab = check_cage(shape, robots, r, pose, combinatorial=False, find_escape=False)
    assert slab.verdict in ("caged", "uncertain")
    assert "escapes" not in (fast.verdict, ref.verdict) or slab.verdict != "caged"
    return fast.verdict, ref.verdict


@SLOW
@given(seed=st.integers(0, 10_000), convex=st.booleans(), k=st.integers(3, 6),
       spread=st.floats(0.0, 0.12), near=st.booleans(), theta0=st.floats(0, 2 * math.pi))
def test_random_shapes_never_contradict_the_reference(seed, convex, k, spread, near, theta0):
    shape = random_convex(seed, 0.3) if convex else random_star(seed, 0.3)
    hull = np.asarray(MultiPoint(shape.vertices).convex_hull.exterior.coords)[:-1]
    wmin = min_width(hull[::-1] if not MultiPoint(hull).convex_hull.exterior.is_ccw else hull)
    c = np.asarray(shape.centroid)
    a = float(np.hypot(*(shape.vertices - c).T).max()) + 0.09 + spread
    robots = ring(k, a, 0.2, c)
    gap = 2 * a * math.sin(math.pi / k)
    # near: the radius puts the hull's gate lemma within 1 mm of its threshold
    r = 0.5 * (gap - wmin) + (5e-4 if seed % 2 else -5e-4) if near else 0.08
    assume(0.02 < r < 0.5 * gap and a > r + 0.01)
    pose = (c[0] - (math.cos(theta0) * c[0] - math.sin(theta0) * c[1]),
            c[1] - (math.sin(theta0) * c[0] + math.cos(theta0) * c[1]), theta0)
    assume(reference.clearance(shape, robots, r, np.array([pose]))[0] > 1e-3)
    _reference_agrees(shape, robots, r, pose)
