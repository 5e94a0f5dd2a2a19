"""Minkowski sums and boundary samples, checked against shapely's exact distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from robocage.errors import InvalidParameterError
from robocage.minkowski import arc_error, boundary_samples, dilate, quad_segs_for
from robocage.shapes import Disk, polygon, rectangle, regular_polygon

L_SHAPE = polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
SHAPES = [rectangle(1.0, 0.6), regular_polygon(5, 0.7), Disk(0.45), L_SHAPE]


def _exact_dist(shape, pts):
    g = shape.to_shapely(quad_segs=2048) if isinstance(shape, Disk) else shape.to_shapely()
    if isinstance(shape, Disk):
        return np.hypot(*pts.T) - shape.radius
    return np.array([g.distance(shapely.Point(p)) for p in pts])


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
@pytest.mark.parametrize("r", [0.15, 0.05])
def test_samples_lie_on_dilated_boundary(shape, r):
    s = boundary_samples(shape, r, count=250)
    assert s.points.shape == (250, 2) and s.normals.shape == (250, 2)
    assert np.allclose(_exact_dist(shape, s.points), r, atol=1e-9)
    assert np.allclose(np.hypot(*s.normals.T), 1.0)
    # the normal points away from the nearest object point
    q = shape.nearest_boundary_point(s.points)
    assert np.allclose((s.points - q) / r, s.normals, atol=1e-7)
    # samples go round counter-clockwise once: winding angle 2 pi
    d = np.diff(np.unwrap(np.arctan2(s.points[:, 1], s.points[:, 0] + 0.0)))
    if not isinstance(shape, type(L_SHAPE)) or shape.is_convex:
        assert np.all(d > 0)


def test_convex_perimeter_and_spacing():
    box = rectangle(1.0, 0.6)
    s = boundary_samples(box, 0.15)
    assert s.length == pytest.approx(3.2 + 2 * math.pi * 0.15)
    assert len(s) == max(360, math.ceil(s.length / 0.01))
    gaps = np.hypot(*np.diff(s.points, axis=0).T)
    assert gaps.max() <= 0.01 + 1e-12
    # the exact perimeter matches a fine polygonal buffer
    assert s.length == pytest.approx(box.to_shapely().buffer(0.15, quad_segs=512).length, rel=1e-5)


def test_normals_monotone_for_convex():
    s = boundary_samples(regular_polygon(3, 0.6), 0.15, count=400)
    a = np.unwrap(s.angles)
    assert np.all(np.diff(a) >= -1e-12)
    assert a[-1] - a[0] <= 2 * math.pi + 1e-9  # the last sample shares the first edge normal


def test_point_robots_sample_edges():
    box = rectangle(1.0, 0.6)
    s = boundary_samples(box, 0.0, count=64)
    assert np.allclose(box.signed_distance(s.points), 0.0, atol=1e-12)
    # edge normals only: axis directions
    assert np.allclose(np.abs(s.normals).max(axis=1), 1.0)


def test_bad_arguments():
    with pytest.raises(InvalidParameterError):
        boundary_samples(rectangle(1, 1), -0.1)
    with pytest.raises(InvalidParameterError):
        boundary_samples(rectangle(1, 1), float("nan"))
    with pytest.raises(InvalidParameterError):
        boundary_samples(rectangle(1, 1), 0.1, count=2)
    with pytest.raises(InvalidParameterError):
        boundary_samples(rectangle(1, 1), 0.1, spacing=0.0)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
@pytest.mark.parametrize("r", [0.15, -0.08])
def test_dilation_inner_and_outer_are_sound(shape, r):
    if isinstance(shape, Disk) and r < 0:
        r = -0.2
    inner = dilate(shape, r, inscribed=True, max_error=1e-3)
    outer = dilate(shape, r, inscribed=False, max_error=1e-3)
    assert inner.error <= 1e-3 + 1e-12 and outer.error <= 2e-3
    assert outer.polygon.covers(inner.polygon)
    # every vertex of the inner polygon is in the true set, every point of the true boundary
    # (exact samples of O (+) B_r) is inside the outer polygon.
    vi = shapely.get_coordinates(inner.polygon)
    sd = shape.signed_distance(vi)
    assert np.all(sd <= r + 1e-9)
    if r > 0:
        true_pts = boundary_samples(shape, r, count=500).points
        assert np.all(shapely.intersects_xy(outer.polygon.buffer(1e-9), *true_pts.T))
        # the inner polygon is within `error` of the true boundary
        gap = shapely.distance(inner.polygon.exterior, shapely.points(true_pts))
        assert np.all(gap <= inner.error + 1e-9)
    else:
        # erosion: inner polygon points are at least |r| inside the object
        assert np.all(sd <= r + 1e-9)
        dense = shapely.get_coordinates(shapely.segmentize(inner.polygon, 0.01))
        assert np.all(shape.signed_distance(dense) <= r + 1e-9)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(radius=st.floats(0.01, 5.0), err=st.floats(1e-6, 1e-2))
def test_quad_segs_bound(radius, err):
    q = quad_segs_for(radius, err)
    assert arc_error(radius, q) <= err * (1 + 1e-9) or q == 1
    if q > 1:
        assert arc_error(radius, q - 1) > err


def test_dilation_survives_an_overlay_failure():
    """A seven-vertex polygon whose ring of rectangles and fans has a degenerate hole (a
    rounding leftover): GEOS's union of the shape with that ring gave an invalid
    MultiPolygon (two overlapping parts, 0.34 + 0.63 m^2), and sampling its boundary
    raised AttributeError. The dilation is one polygon, between the inner and outer
    bounds of the true area, and its boundary samples lie at distance r."""
    shape = polygon([[0.5491529379754014, 0.1964824330399281],
                     [0.3214666687626922, 0.2951383082612042],
                     [-0.11592678477701733, 0.43793866742155757],
                     [-0.20390510891434652, 0.22632693934546025],
                     [-0.3473289614276309, -0.30945539846149617],
                     [-0.2246655927533976, -0.2752917511608677],
                     [-0.24627378457538085, -0.36987165887515444]])
    inner = dilate(shape, 0.1)
    outer = dilate(shape, 0.1, inscribed=False)
    true_area = shape.to_shapely().buffer(0.1, quad_segs=256).area
    assert inner.polygon.geom_type == "Polygon" and inner.polygon.is_valid
    assert inner.polygon.area <= true_area <= outer.polygon.area
    assert outer.polygon.covers(inner.polygon)
    pts = boundary_samples(shape, 0.1, count=51).points
    assert np.allclose(_exact_dist(shape, pts), 0.1, atol=1e-9)
