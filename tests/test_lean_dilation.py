"""Lean dilations of the slab engine: inside (or around) the true set, within the error.

The reference is independent of the construction: the exact distance (GEOS) from points of
the lean polygon's boundary to the object. Every boundary point of an inscribed
approximation of ``O (+) disk(r)`` lies at distance ``[r - max_error, r]`` from ``O``, of a
circumscribed one at ``[r, r + max_error]``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from robocage.cspace._geom import lean_dilation, thinned
from robocage.minkowski import dilate
from robocage.shapes import Polygon


def _blob(seed: int, n: int, spikes: bool) -> Polygon:
    """A seeded star polygon: a tessellated blob, with slivers and near-flat vertices."""
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    rad = 0.3 + 0.05 * np.sin(3.0 * ang + seed) + rng.uniform(0.0, 0.002, n)
    if spikes:
        rad[rng.choice(n, 3, replace=False)] += 0.25  # slivers
        rad[rng.choice(n, 3, replace=False)] *= 0.5   # notches
    pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    return Polygon(pts)


def _boundary_distances(geom, shape: Polygon, step: float = 0.002) -> np.ndarray:
    lines = shapely.get_parts(geom.boundary)
    pts = []
    for ln in lines:
        n = max(2, int(ln.length / step))
        pts.append(shapely.get_coordinates(shapely.line_interpolate_point(
            ln, np.linspace(0.0, ln.length, n))))
    xy = np.vstack(pts)
    return shapely.distance(shapely.points(xy), shape.to_shapely())


CASES = [(s, n, sp) for s in range(4) for n, sp in ((48, False), (120, False), (60, True))]


@pytest.mark.parametrize(("seed", "n", "spikes"), CASES)
@pytest.mark.parametrize("inscribed", [True, False])
def test_lean_dilation_brackets_the_true_set(seed, n, spikes, inscribed):
    shape = _blob(seed, n, spikes)
    r, err = 0.14, 0.00075
    lean = lean_dilation(shape, r, inscribed, err)
    d = _boundary_distances(lean, shape)
    tol = 1e-9
    if inscribed:
        assert d.max() <= r + tol
        assert d.min() >= r - err - tol
    else:
        assert d.min() >= r - tol
        assert d.max() <= r + err + tol
    exact = dilate(shape, r, inscribed=inscribed, max_error=err).polygon
    # the point of it: fewer vertices than the exact construction at the same error
    assert shapely.get_num_coordinates(lean) < shapely.get_num_coordinates(exact)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("shrink", [True, False])
def test_thinned_is_one_sided_and_close(seed, shrink):
    shape = _blob(seed, 80, seed % 2 == 1)
    geom = dilate(shape, 0.1, inscribed=shrink, max_error=2e-4).polygon
    budget = 5e-4
    out = thinned(geom, budget, shrink)
    assert out.is_valid
    if shrink:
        assert geom.covers(out)
    else:
        assert out.covers(geom)
    assert geom.hausdorff_distance(out) <= budget * (1 + 1e-9) + 1e-12
    assert shapely.get_num_coordinates(out) <= shapely.get_num_coordinates(geom)


def test_thinned_keeps_a_polygon_with_a_hole_valid():
    ring = shapely.Polygon(
        [(math.cos(a), math.sin(a)) for a in np.linspace(0, 2 * math.pi, 400, endpoint=False)],
        [[(0.5 * math.cos(a), 0.5 * math.sin(a))
          for a in np.linspace(0, 2 * math.pi, 300, endpoint=False)]])
    for shrink in (True, False):
        out = thinned(ring, 1e-3, shrink)
        assert out.is_valid and len(out.interiors) == 1
        assert (ring.covers(out) if shrink else out.covers(ring))
        assert shapely.get_num_coordinates(out) < shapely.get_num_coordinates(ring)
