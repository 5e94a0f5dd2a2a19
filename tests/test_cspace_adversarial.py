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
from hypothesis import HealthCheck, given, settings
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
    fine = shapely.Polygon(shape.vertices).buffer(r, quad_segs=2048)
    cand = boundary_points(fine, 20000)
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
