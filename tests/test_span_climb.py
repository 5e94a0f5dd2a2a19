"""The tau_max search in parts (:func:`robocage.planner.span_search._climb`)."""

from __future__ import annotations

import numpy as np
import pytest

from robocage.planner import brute_force_search, build_tables, fast_search, span_search
from robocage.shapes import parse_shape

_STAR = "polygon:1,0;0.3,0.3;0,1;-0.3,0.3;-1,0;-0.3,-0.3;0,-1;0.3,-0.3"
_L = "polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1"


@pytest.mark.parametrize(("spec", "samples"), [(_STAR, 24), (_STAR, 32), (_L, 30)])
@pytest.mark.parametrize("k", [4, 5, 6])
@pytest.mark.parametrize("part", [1, 50, 400])
def test_climb_from_nothing_equals_brute_force(monkeypatch, spec, samples, k, part):
    """From no lower bound at all, in parts of about ``part`` candidate checks (the first
    ones stop before any formation; then the tables are rebuilt above each better one),
    and with the symmetric star's many ties of e_t: tau_max and its lexicographically
    first formation are the brute force's."""
    t = build_tables(parse_shape(spec), 0.1, samples=samples)
    b = brute_force_search(t, k, top_m=1)
    builds = []
    reachable = span_search.reachable

    def counted(*args):
        builds.append(args[2:])
        return reachable(*args)

    monkeypatch.setattr(span_search, "reachable", counted)
    scan_ns = span_search._CLIMB_SHARE * span_search._REACH_NS * (k - 1) * t.n ** 2 / part
    done, et, idx = span_search._climb(t, span_search._SpanTables.of(t), k, -np.inf,
                                       -np.inf, 10**9, scan_ns)
    assert done
    assert (et, tuple(int(i) for i in idx)) == (b.tau_max, b.tau_max_indices)
    assert len(builds) >= 2  # it climbed
    # each build above the last, none above tau_max but by one step
    thresholds = [float(a[0]) for a in builds]
    assert thresholds == sorted(thresholds)
    assert thresholds[-1] <= np.nextafter(b.tau_max, np.inf)


@pytest.mark.parametrize("table_ns", [1e9, 3e-4, 1e-4])
@pytest.mark.parametrize("k", [5, 6])
def test_search_with_a_climb_that_runs_out(monkeypatch, k, table_ns):
    """The climb in parts of a few checks (``_CLIMB_SHARE``), allowed all the checks it
    needs or only some (small ``_TABLE_NS``: then the search with span tables finishes
    above its best formation): the whole search is the brute force's."""
    monkeypatch.setattr(span_search, "_CLIMB_SHARE", 1e-5)
    monkeypatch.setattr(span_search, "_TABLE_NS", table_ns)
    t = build_tables(parse_shape(_STAR), 0.1, samples=28)
    b = brute_force_search(t, k, top_m=4)
    f = fast_search(t, k, top_m=4)
    assert (f.tau_max, f.tau_max_indices) == (b.tau_max, b.tau_max_indices)
    assert f.candidates == b.candidates


def test_climb_parts_and_one_run_agree(monkeypatch):
    """On the default sampling of the 1 m L at k = 8 (where the parts pay: the best e_t
    rises above the tables' threshold), parts of any size give the same search."""
    t = build_tables(parse_shape(_L), 0.15)
    ref = fast_search(t, 8)
    for share in (1e-3, 0.05, 1e6):
        monkeypatch.setattr(span_search, "_CLIMB_SHARE", share)
        f = fast_search(t, 8)
        assert (f.tau_max, f.tau_max_indices, f.candidates) == (
            ref.tau_max, ref.tau_max_indices, ref.candidates)
