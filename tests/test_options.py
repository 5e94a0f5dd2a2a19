"""Options objects of the 1.0 API: `PlanOptions`, `ToleranceOptions`, one table of episode defaults.

An options object and the keyword call it replaces give the same result (compared as JSON,
timings left out); bad values, unknown names and mixed calls fail with one typed line.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math

import numpy as np
import pytest

import robocage
from robocage.config import EPISODE_DEFAULTS
from robocage.cspace import CageTolerance, ToleranceOptions, Verdict, cage_tolerance
from robocage.errors import InvalidParameterError, LimitExceededError
from robocage.planner import Plan, PlanOptions, plan
from robocage.shapes import circle, paper_object


def _untimed(doc):
    """The JSON document without its wall times (every key ending in ``seconds``)."""
    if isinstance(doc, dict):
        return {k: _untimed(v) for k, v in doc.items() if not k.endswith("seconds")}
    if isinstance(doc, list):
        return [_untimed(v) for v in doc]
    return doc


def _ring(n, a):
    ang = 2 * np.pi * np.arange(n) / n
    return np.column_stack([a * np.cos(ang), a * np.sin(ang)])


# --------------------------------------------------------------------------- PlanOptions


@pytest.fixture(scope="module")
def keyword_plan():
    return plan(paper_object("b"), 0.15, samples=120, robot_count=3, candidates=2)


def test_options_give_the_plan_of_the_keyword_call(keyword_plan):
    opts = PlanOptions(samples=120, robot_count=3, candidates=2)
    by_options = plan(paper_object("b"), 0.15, options=opts)
    assert _untimed(by_options.to_json()) == _untimed(keyword_plan.to_json())
    # and the top-level name is the same class
    assert robocage.PlanOptions is PlanOptions


def test_plan_records_its_options_and_they_plan_it_again(keyword_plan):
    rec = keyword_plan.params["options"]
    assert rec["samples"] == 120 and rec["robot_count"] == 3 and rec["candidates"] == 2
    assert rec["beta"] == 0.1  # resolved for the prism (None = automatic)
    # through a JSON file: the stored options plan the same formation
    stored = Plan.from_json(json.loads(json.dumps(keyword_plan.to_json())))
    again = plan(paper_object("b"), 0.15, options=PlanOptions.from_json(stored.params["options"]))
    assert _untimed(again.to_json()) == _untimed(keyword_plan.to_json())


def test_an_override_wins_over_options():
    opts = PlanOptions(alpha=0.9, samples=120, certify=False)
    mixed = plan(paper_object("b"), 0.15, options=opts, alpha=0.5)
    direct = plan(paper_object("b"), 0.15, alpha=0.5, samples=120, certify=False)
    assert mixed.params["options"]["alpha"] == 0.5
    assert _untimed(mixed.to_json()) == _untimed(direct.to_json())
    assert opts.alpha == 0.9  # the options object itself is unchanged (frozen)


def test_the_ball_resolves_beta_to_the_papers_ball_value():
    p = plan(paper_object("c"), 0.15, options=PlanOptions(samples=120, certify=False))
    assert p.params["options"]["beta"] == 0.01 == p.params["beta"]


def test_unknown_keyword_names_it_and_the_valid_ones():
    with pytest.raises(InvalidParameterError) as exc:
        plan(paper_object("b"), alpah=0.5)
    msg = str(exc.value)
    assert "\n" not in msg and "'alpah'" in msg
    for name in PlanOptions.names():
        assert name in msg
    with pytest.raises(InvalidParameterError, match="options must be a PlanOptions"):
        plan(paper_object("b"), options={"alpha": 0.5})


@pytest.mark.parametrize("bad, error, words", [
    (dict(alpha=1.5), InvalidParameterError, "alpha must be in [0, 1]"),
    (dict(alpha=math.nan), InvalidParameterError, "alpha"),
    (dict(require=-0.01), InvalidParameterError, "require must be >= 0"),
    (dict(beta=-1.0), InvalidParameterError, "beta must be >= 0"),
    (dict(robot_count=2), InvalidParameterError, "robot_count must be at least 3, got 2"),
    (dict(robot_count=3.5), InvalidParameterError, "robot_count must be an integer"),
    (dict(max_robots=65), LimitExceededError, "max_robots 65 is above the limit of 64"),
    (dict(candidates=0), InvalidParameterError, "candidates must be at least 1"),
    (dict(band=0.0), InvalidParameterError, "band must be > 0"),
    (dict(resolution=-1e-3), InvalidParameterError, "resolution must be > 0"),
    (dict(samples=2), InvalidParameterError, "samples must be an integer >= 3"),
    (dict(samples=5000), LimitExceededError, "over the limit of 4000 (max_samples)"),
    (dict(certify="no"), InvalidParameterError, "certify must be True or False"),
    (dict(simplify=1), InvalidParameterError, "simplify must be True or False"),
    (dict(max_vertices=True), InvalidParameterError, "max_vertices must be an integer"),
])
def test_plan_options_refuse_bad_values_in_one_line(bad, error, words):
    with pytest.raises(error) as exc:
        PlanOptions(**bad)
    assert words in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(error):  # the keyword call says the same
        plan(paper_object("b"), **bad)


def test_plan_options_normalise_and_replace():
    opts = PlanOptions(require=np.float64(0.02), samples=np.int64(200), robot_count=4.0)
    assert type(opts.require) is float and type(opts.samples) is int
    assert type(opts.robot_count) is int and opts.robot_count == 4
    other = opts.replace(alpha=0.8)
    assert other.alpha == 0.8 and other.samples == 200 and opts.alpha == 0.7
    assert other == PlanOptions(require=0.02, samples=200, robot_count=4, alpha=0.8)
    with pytest.raises(InvalidParameterError, match="alpha must be in"):
        opts.replace(alpha=2.0)
    with pytest.raises(InvalidParameterError, match="unknown option 'k'"):
        opts.replace(k=4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.alpha = 0.1  # type: ignore[misc]
    with pytest.raises(TypeError):
        PlanOptions(0.02)  # type: ignore[misc]  # keyword-only


def test_plan_options_json_round_trip():
    opts = PlanOptions(alpha=0.8, beta=0.05, samples=300, robot_count=5, certify=False,
                       simplify=False, max_vertices=500)
    doc = json.loads(json.dumps(opts.to_json()))
    assert list(doc) == list(PlanOptions.names())
    assert PlanOptions.from_json(doc) == opts
    assert PlanOptions.from_json({}) == PlanOptions()
    assert PlanOptions().to_json()["beta"] is None and PlanOptions().to_json()["samples"] is None
    with pytest.raises(InvalidParameterError, match="unknown option 'robots'"):
        PlanOptions.from_json({"robots": 3})
    with pytest.raises(InvalidParameterError, match="must be an object"):
        PlanOptions.from_json([1, 2])


def test_plan_signature_is_shape_radius_options():
    sig = inspect.signature(plan)
    assert list(sig.parameters) == ["shape", "robot_radius", "options", "overrides"]
    assert sig.parameters["options"].kind is inspect.Parameter.KEYWORD_ONLY


# --------------------------------------------------------------------------- ToleranceOptions

R, r, N, A = 0.3, 0.12, 4, 0.5
TRUTH = r - (A * math.sin(math.pi / N) - R)  # the radius reduction at which the gap opens


def test_tolerance_options_give_the_result_of_the_keyword_call():
    kw = cage_tolerance(circle(R), _ring(N, A), r, resolution=2e-3, require=0.02)
    opts = cage_tolerance(circle(R), _ring(N, A), r,
                          options=ToleranceOptions(resolution=2e-3, require=0.02))
    assert _untimed(opts.to_json()) == _untimed(kw.to_json())
    # and it is the analytic tolerance of the disk's ring cage, from below
    assert TRUTH - opts.eps_star_resolution - 2e-4 <= opts.eps_star <= TRUTH + 1e-12
    # an override wins over the options
    mixed = cage_tolerance(circle(R), _ring(N, A), r,
                           options=ToleranceOptions(resolution=0.05), resolution=2e-3,
                           require=0.02)
    assert _untimed(mixed.to_json()) == _untimed(kw.to_json())
    assert robocage.ToleranceOptions is ToleranceOptions


def test_tolerance_unknown_keyword_and_bad_values():
    with pytest.raises(InvalidParameterError) as exc:
        cage_tolerance(circle(R), _ring(N, A), r, resolutoin=1e-3)
    msg = str(exc.value)
    assert "'resolutoin'" in msg and all(n in msg for n in ToleranceOptions.names())
    for bad, words in [(dict(resolution=0.0), "resolution must be > 0"),
                       (dict(band=-1.0), "band must be > 0"),
                       (dict(require=-0.01), "require must be >= 0"),
                       (dict(max_slabs=10), "max_slabs must be >= 32"),
                       (dict(max_slabs=2.5), "max_slabs must be an integer"),
                       (dict(slabs="yes"), "slabs must be True or False")]:
        with pytest.raises(InvalidParameterError, match=words.replace("(", r"\(")):
            ToleranceOptions(**bad)
        with pytest.raises(InvalidParameterError):
            cage_tolerance(circle(R), _ring(N, A), r, **bad)


def test_tolerance_options_replace_and_json_round_trip():
    opts = ToleranceOptions(resolution=2e-3, slabs=True, max_slabs=256)
    assert opts.replace(require=0.01).require == 0.01 and opts.require == 0.0
    doc = json.loads(json.dumps(opts.to_json()))
    assert ToleranceOptions.from_json(doc) == opts
    with pytest.raises(InvalidParameterError, match="unknown option 'eps'"):
        opts.replace(eps=0.1)


def test_cage_tolerance_result_is_built_by_keyword():
    with pytest.raises(TypeError):
        CageTolerance(0.1, 0.0, 0.1, None, Verdict.CAGED, False, 1, 0.0, 0.01, 0.15)  # type: ignore[misc]
    t = CageTolerance(eps_star=0.15, eps_star_resolution=0.0, upper=0.15, upper_verdict=None,
                      verdict_at_zero=Verdict.CAGED, eps_star_capped=True, checks=2,
                      certify_seconds=0.0, band=0.01, robot_radius=0.15)
    assert t.describe() == "eps* >= 15 cm = r (cap of the test)"


# --------------------------------------------------------------------------- episode defaults


def test_episode_spec_defaults_are_the_one_table():
    from robocage.sim import EpisodeSpec

    spec_defaults = {f.name: f.default for f in dataclasses.fields(EpisodeSpec)}
    for f in dataclasses.fields(EPISODE_DEFAULTS):
        assert spec_defaults[f.name] == getattr(EPISODE_DEFAULTS, f.name), f.name
    # the 0.1 positional order stays, the fields added since are keyword-only
    params = inspect.signature(EpisodeSpec).parameters
    assert list(params)[:10] == ["shape_spec", "robot_count", "period", "noise", "seed",
                                 "robot_radius", "robot_height", "planar_mode", "speed_noise",
                                 "max_time"]
    assert params["controller"].kind is inspect.Parameter.KEYWORD_ONLY
    s = EpisodeSpec("paper:b", 3, 0.128)
    assert s.period == 0.128 and EpisodeSpec.from_json(s.to_json()) == s


def test_simulate_flags_default_to_the_table():
    """``robocage simulate --shape X`` builds the spec ``EpisodeSpec(X)``: no second default."""
    import argparse

    from robocage.cli import simulate
    from robocage.sim import EpisodeSpec

    parser = argparse.ArgumentParser()
    simulate.register(parser.add_subparsers())
    args = parser.parse_args(["simulate", "--shape", "paper:b"])
    assert simulate._spec(args) == EpisodeSpec("paper:b")


def test_episode_spec_bad_input_is_one_typed_line():
    from robocage.sim import EpisodeSpec

    for kw, words in [(dict(), "shape_spec must be a non-empty"),
                      (dict(shape_spec="paper:b", robot_cont=3), "unknown episode spec field"),
                      (dict(shape_spec="paper:b", period=0.0), "period")]:
        with pytest.raises(InvalidParameterError, match=words):
            EpisodeSpec(**kw)
    with pytest.warns(DeprecationWarning), pytest.raises(InvalidParameterError, match="not both"):
        EpisodeSpec("paper:b", 3, robots=4)
