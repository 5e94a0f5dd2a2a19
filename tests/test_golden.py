"""Golden plans of the paper objects, captured from robocage 0.1.0 before the 0.2.0 changes.

The files keep 0.1.0's field names (``robots``, ``positions``, ``contacts``, ``tolerance``)
and its frame (the centroid at the origin); they are mapped here to the 0.2.0 vocabulary
(``robot_count``, ``robot_positions``, ``contact_points``, ``eps_star``) and to the user's
frame (``- centroid``).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from robocage.planner import Plan, plan
from robocage.shapes import paper_object

GOLDEN = Path(__file__).parent / "golden"
CASES = {"paper-a": ("a", "band"), "paper-b": ("b", "band"), "paper-c": ("c", "band"),
         "paper-c-projection": ("c", "projection"), "paper-d": ("d", "band")}


@pytest.fixture(scope="module")
def plans():
    return {name: plan(paper_object(letter, mode)) for name, (letter, mode) in CASES.items()}


@pytest.mark.parametrize("name", sorted(CASES))
def test_paper_plans_are_the_golden_formations(name, plans):
    old = json.loads((GOLDEN / f"{name}.json").read_text())
    p = plans[name]
    assert p.robot_count == old["robots"]
    assert list(p.indices) == old["indices"]
    c = np.asarray(p.centroid)
    np.testing.assert_allclose(p.robot_positions - c, old["positions"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(p.contact_points - c, old["contacts"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(p.normals, old["normals"], rtol=0, atol=1e-9)
    for key in ("e_t", "tau_max", "tau"):
        assert getattr(p, key) == pytest.approx(old[key], rel=1e-9, abs=1e-12)
    assert p.scatter == pytest.approx(old["scatter"], rel=1e-6, abs=1e-15)
    assert p.verdict == old["verdict"] == old["check"]["verdict"] == "caged"
    assert p.accepted == old["accepted"]
    assert p.t_tau_size == old["t_tau_size"]
    # eps* is the certifier's proven lower bound: a faster or finer certifier may prove
    # more, never less than 0.1.0 did (within its bracket), and never beyond the radius
    res = old["cage_tolerance"]["resolution"]
    assert old["tolerance"] - res <= p.eps_star <= p.robot_radius
    assert p.eps_star_capped or not old["cage_tolerance"]["capped"]
    assert [t.robot_count for t in p.tried] == [t["k"] for t in old["tried"]]
    for t, o in zip(p.tried, old["tried"], strict=True):
        assert t.tau_max == pytest.approx(o["tau_max"], rel=1e-9)
        assert [list(c.indices) for c in t.candidates] == [c["indices"] for c in o["candidates"]]
        assert [c.verdict for c in t.candidates] == [c["verdict"] for c in o["candidates"]]


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_0_1_json_still_reads(name, plans):
    old = json.loads((GOLDEN / f"{name}.json").read_text())
    old["shape"] = plans[name].shape.to_json()
    old["robot_radius"] = 0.15
    q = Plan.from_json(old)
    assert q.robot_count == old["robots"] and q.eps_star == old["tolerance"]
    np.testing.assert_array_equal(q.robot_positions, old["positions"])
    assert [t.robot_count for t in q.tried] == [t["k"] for t in old["tried"]]


def test_plan_json_speaks_the_vocabulary(plans):
    d = plans["paper-a"].to_json()
    for key in ("schema_version", "robot_count", "robot_positions", "contact_points",
                "eps_star", "eps_star_capped", "plan_seconds", "search_seconds",
                "certify_seconds", "centroid", "planar_mode"):
        assert key in d
    for old in ("robots", "positions", "contacts", "tolerance", "seconds", "k"):
        assert old not in d
    assert "k" not in d["tried"][0] and "tolerance" not in d["tried"][0]
    q = Plan.from_json(json.loads(json.dumps(d)))
    np.testing.assert_array_equal(q.robot_positions, plans["paper-a"].robot_positions)
    assert q.tried == plans["paper-a"].tried


def test_deprecated_plan_names_warn(plans):
    p = plans["paper-b"]
    with pytest.warns(DeprecationWarning):
        assert p.k == p.robot_count
    with pytest.warns(DeprecationWarning):
        np.testing.assert_array_equal(p.positions, p.robot_positions)
    with pytest.warns(DeprecationWarning):
        assert p.tolerance == p.eps_star
    with pytest.raises(TypeError):
        p.params["alpha"] = 0.5  # read-only params
