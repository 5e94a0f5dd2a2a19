"""Brute-force grid reference, and its agreement with check_cage on random small scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robocage.cspace import check_cage
from robocage.errors import InvalidInputError, InvalidParameterError, InvalidShapeError, LimitExceededError
from robocage.minkowski import boundary_samples
from robocage.reference import clearance, grid_for_band, reference_cage
from robocage.shapes import Disk, Polygon, circle, equilateral_triangle, polygon, rectangle

SHAPES = [
    rectangle(0.6, 0.35),
    equilateral_triangle(0.6),
    polygon(np.array([[0, 0], [1, 0], [1, 0.35], [0.35, 0.35], [0.35, 1], [0, 1]]) * 0.5),  # L
    polygon(np.array([[0, 0], [1, 0], [1, 1], [0.7, 1], [0.7, 0.3], [0.3, 0.3], [0.3, 1],
                      [0, 1]]) * 0.5),  # U
    circle(0.25),
]
MIN_WIDTH = [0.35, 0.52, 0.175, 0.15, 0.5]  # narrowest part of each shape (m)
REF_BAND = 0.04


def ring(n, a):
    ang = 2 * np.pi * np.arange(n) / n
    return np.column_stack([a * np.cos(ang), a * np.sin(ang)])


def test_clearance_against_shapely():
    rng = np.random.default_rng(11)
    robots = rng.uniform(-1, 1, (3, 2))
    poses = np.column_stack([rng.uniform(-1, 1, (60, 2)), rng.uniform(-3, 3, 60)])
    for shape in SHAPES:
        g = clearance(shape, robots, 0.05, poses)
        for p, gi in zip(poses, g, strict=False):
            geo = shape.to_shapely(p, quad_segs=512)
            pts = [shapely.Point(c) for c in robots]
            if any(geo.contains(q) for q in pts):
                assert gi < -0.05
            else:
                d = min(geo.exterior.distance(q) for q in pts)
                assert gi == pytest.approx(d - 0.05, abs=1e-5)


def test_grid_for_band_meets_band():
    for shape in SHAPES:
        h, nt = grid_for_band(shape, 0.03)
        rho = 0.0 if isinstance(shape, Disk) else shape.rho
        L = h * math.sqrt(2) / 2 + rho * (2 * math.pi / nt) / 2
        assert L <= 0.03 + 1e-12


@pytest.mark.parametrize("side", [-1, 1])
def test_reference_disk_ring_threshold(side):
    R, r, n = 0.3, 0.1, 4
    a = (R + r) / math.sin(math.pi / n) * (1 + 0.06 * side)
    res = reference_cage(circle(R), ring(n, a), r, band=0.01)
    assert res.verdict == ("caged" if side < 0 else "escapes")
    assert res.band <= 0.01
    json_ok = res.to_json()
    assert json_ok["grid"][2] == 1


def test_reference_box_rotation_matters():
    box = rectangle(1.0, 0.6)
    robots = np.array([[0.85, 0], [-0.85, 0], [0, 0.65], [0, -0.65]])
    # escapes only by rotating (at fixed theta the box cannot translate out)
    assert reference_cage(box, robots, 0.15, band=0.04).verdict == "escapes"
    assert check_cage(box, robots, 0.15).verdict == "escapes"


def test_reference_bad_input():
    with pytest.raises(InvalidShapeError):
        reference_cage("rect:1,1", ring(3, 1.0), 0.1, band=0.05)
    with pytest.raises(InvalidParameterError):
        reference_cage(circle(0.3), ring(3, 1.0), 0.1)
    with pytest.raises(InvalidParameterError):
        reference_cage(circle(0.3), ring(3, 1.0), -0.1, band=0.05)
    with pytest.raises(InvalidInputError):
        reference_cage(circle(0.3), [[1.0, np.inf]], 0.1, band=0.05)
    with pytest.raises(LimitExceededError, match="max_cells"):
        reference_cage(circle(0.3), ring(3, 1.0), 0.1, band=1e-4, max_cells=1000)
    with pytest.raises(LimitExceededError, match="max_cells"):  # 1 km: fails at once
        reference_cage(rectangle(1000.0, 1000.0), ring(4, 800.0), 0.15, band=0.01)


def _scene(si, kind, r, gap, frac, jitter, theta0, shift):
    """A caging-like formation (dense robots on the grown hull) or an open one (3-4 far robots)."""
    shape = SHAPES[si]
    if isinstance(shape, Polygon):
        turned = Polygon(shape.vertices @ np.array([[math.cos(theta0), math.sin(theta0)],
                                                    [-math.sin(theta0), math.cos(theta0)]]))
        hull = Polygon(np.asarray(shapely.convex_hull(turned.to_shapely()).exterior.coords)[:-1])
        off = np.zeros(2)
    else:
        hull, off = shape, np.zeros(2)
    if kind in ("cage", "edge"):
        # "edge": gaps between robots near the narrowest width of the shape
        f = frac if kind == "cage" else 0.6 + 2 * frac
        per = boundary_samples(hull, r + gap, count=64).length
        n = max(3, int(math.ceil(per / (2 * r + f * MIN_WIDTH[si]))))
    else:
        n = 3 + int(frac > 0.25)
        gap = 0.15 + gap * 15
    s = boundary_samples(hull, r + gap, count=n)
    step = s.length / n
    # jitter along the boundary by re-sampling at shifted arc lengths
    pts = boundary_samples(hull, r + gap, count=4 * n).points
    idx = (np.arange(n) * 4 + np.round(jitter * 4 * np.linspace(-1, 1, n))).astype(int) % (4 * n)
    robots = pts[idx] + off + shift
    assert step > 0
    return shape, robots, (shift[0], shift[1], theta0)


scene_args = st.tuples(
    st.integers(0, len(SHAPES) - 1),
    st.sampled_from(["cage", "open", "edge"]),
    st.floats(0.08, 0.12),
    st.floats(0.006, 0.02),
    st.floats(0.1, 0.4),
    st.floats(0.0, 0.25),
    st.floats(0.0, 2 * math.pi),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)).map(np.array),
)


def test_fast_test_agrees_with_reference_on_random_scenes():
    outcomes = []

    @settings(max_examples=18, derandomize=True, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(scene_args)
    def run(args):
        shape, robots, pose = _scene(*args)
        gaps = np.hypot(*(robots[:, None] - robots[None]).transpose(2, 0, 1))
        assume(gaps[np.triu_indices(len(robots), 1)].min() >= 2 * args[2])  # solid robots
        fast = check_cage(shape, robots, args[2], pose)
        ref = reference_cage(shape, robots, args[2], pose, band=REF_BAND)
        outcomes.append((args[0], args[1], fast.verdict, ref.verdict))
        if fast.verdict != "uncertain" and ref.verdict != "uncertain":
            assert fast.verdict == ref.verdict, (args, fast.verdict, ref.verdict)
        # a certain verdict of one side is never contradicted by the other
        assert {fast.verdict, ref.verdict} != {"caged", "escapes"}

    run()
    both = [o for o in outcomes if o[2] != "uncertain" and o[3] != "uncertain"]
    assert len(both) >= len(outcomes) // 2, outcomes
    assert any(o[2] == "caged" for o in both) and any(o[2] == "escapes" for o in both), outcomes
    # non-convex shapes are among the certain comparisons
    assert any(o[0] in (2, 3) for o in both), outcomes
    # the fast test is certain at least as often as the coarse reference
    assert sum(o[2] != "uncertain" for o in outcomes) >= sum(o[3] != "uncertain" for o in outcomes)
