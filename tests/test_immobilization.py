"""Translational immobilization: positive spanning, monotone angles, pair tables."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from robocage.errors import InvalidInputError
from robocage.immobilization import (
    angular_gaps,
    gap_tables,
    is_immobilizing,
    max_angular_gap,
    normal_angles,
    positively_spans,
    unwrapped_angles,
)
from robocage.minkowski import boundary_samples
from robocage.shapes import Disk, polygon, rectangle, regular_polygon


def _unit(angles):
    a = np.asarray(angles, dtype=float)
    return np.column_stack([np.cos(a), np.sin(a)])


def _lp_positively_spans(n):
    """Independent check: 0 is a strictly positive combination of n and n spans R^2.

    Uses the fact that vectors positively span R^2 iff no nonzero u has u . n_i <= 0 for
    all i; probe u over a fine set of directions plus the normals' own perpendiculars.
    """
    cand = [np.array([math.cos(t), math.sin(t)]) for t in np.linspace(0, 2 * math.pi, 3601)]
    for v in n:
        for s in (1, -1):
            cand.append(s * np.array([-v[1], v[0]]))
    for u in cand:
        if np.all(n @ u <= 1e-12):
            return False
    return True


def test_examples():
    assert positively_spans(_unit([0, 2.0, 4.0]))
    assert not positively_spans(_unit([0, math.pi / 2, math.pi]))  # gap exactly pi
    assert not positively_spans(_unit([0, 1.0]))  # two vectors never span positively
    assert is_immobilizing(_unit([0.1, 1.7, 3.3, 4.9]))
    assert max_angular_gap(_unit([0, math.pi / 2])) == pytest.approx(1.5 * math.pi)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=3, max_size=7))
def test_positive_span_matches_halfplane_probe(angles):
    n = _unit(angles)
    gaps = angular_gaps(angles)
    assert gaps.sum() == pytest.approx(2 * math.pi)
    assume(abs(gaps.max() - math.pi) >= 1e-3)  # too close to call for the probe
    assert positively_spans(n) == _lp_positively_spans(n)


def test_invalid_normals():
    with pytest.raises(InvalidInputError):
        positively_spans(np.zeros((3, 3)))
    with pytest.raises(InvalidInputError):
        normal_angles([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(InvalidInputError):
        normal_angles([[np.nan, 0.0]])


@pytest.mark.parametrize("shape", [rectangle(1.0, 0.6), regular_polygon(5, 0.4), Disk(0.5)],
                         ids=lambda s: s.name)
@pytest.mark.parametrize("r", [0.0, 0.15])
def test_convex_samples_are_monotone(shape, r):
    s = boundary_samples(shape, r, count=97)
    res = unwrapped_angles(s.normals)
    assert res is not None
    a, w = res
    u = a + 2 * math.pi * w
    assert np.all(np.diff(u) >= -1e-12) and u[-1] - u[0] <= 2 * math.pi + 1e-12


def test_nonconvex_samples_are_not_monotone():
    ell = polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    s = boundary_samples(ell, 0.1, count=200)
    assert unwrapped_angles(s.normals) is None


@pytest.mark.parametrize("shape", [rectangle(1.0, 0.6), regular_polygon(5, 0.4), Disk(0.5)],
                         ids=lambda s: s.name)
def test_pair_tables_equal_sorting_test(shape):
    """Pair decomposition == sorting the k normal angles, for every formation (k = 3, 4)."""
    s = boundary_samples(shape, 0.1, count=23)
    a, w = unwrapped_angles(s.normals)
    fwd, clo = gap_tables(a, w)
    for k in (3, 4):
        for idx in itertools.combinations(range(len(s)), k):
            pair = all(fwd[idx[t], idx[t + 1]] for t in range(k - 1)) and clo[idx[-1], idx[0]]
            assert pair == positively_spans(s.normals[list(idx)]), idx


def test_rectangle_edges_need_four_contacts():
    box = rectangle(1.0, 0.6)
    s = boundary_samples(box, 0.0, count=40)
    found3 = any(positively_spans(s.normals[list(c)])
                 for c in itertools.combinations(range(40), 3))
    found4 = any(positively_spans(s.normals[list(c)])
                 for c in itertools.combinations(range(0, 40, 3), 4))
    assert not found3 and found4
