"""What breaks a cage: the search finds a known threshold, through the sweep, resumably."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from robocage.errors import InvalidParameterError
from robocage.experiments.breaking import (
    PointStats,
    breaking_point,
    breaking_search,
    next_values,
    run_breaking_experiment,
)
from robocage.experiments.sweep import read_results

FIXTURES = Path(__file__).parent / "fixtures"
sys.path.insert(0, str(FIXTURES))  # synthetic episodes, importable by spawned workers
from breaking_episodes import NOISE_BREAK, SPEED_BREAK  # noqa: E402


def _toy_evaluate(threshold, seeds=10):
    """In-process evaluation: seed s holds while value <= threshold * (0.7 + 0.06 (s + .5))."""
    calls = []

    def evaluate(batch):
        calls.append(list(batch))
        out = {}
        for sid, v in batch:
            ok = sum(v <= threshold / 1.03 * (0.7 + 0.06 * (s + 0.5)) for s in range(seeds))
            out[(sid, v)] = PointStats(v, seeds, ok)
        return out

    return evaluate, calls


@pytest.mark.parametrize("threshold", [0.012, 0.05, 0.2])
def test_search_brackets_a_known_threshold(threshold):
    evaluate, calls = _toy_evaluate(threshold)
    grid = (0.005, 0.02, 0.08, 0.32)
    pts = breaking_search(evaluate, {"s": grid}, steps=6)["s"]
    lo, hi = breaking_point(pts)
    assert lo < threshold <= hi
    assert hi / lo < 4 ** (1 / 2 ** 5)  # six geometric bisections of a factor-4 bracket
    assert pts[hi].rate < 0.5 <= pts[lo].rate
    assert len(calls) == 1 + 6  # the grid, then one midpoint per round


def test_search_edge_cases_and_batching():
    evaluate, calls = _toy_evaluate(0.05)
    pts = breaking_search(evaluate, {"never": (0.001, 0.002), "always": (1.0, 2.0),
                                     "mid": (0.01, 0.1)}, steps=2)
    assert breaking_point(pts["never"]) == (0.002, None)  # never broke
    assert breaking_point(pts["always"]) == (None, 1.0)  # broke at the smallest value
    assert len(pts["mid"]) == 4 and len(pts["never"]) == 2
    assert [len(c) for c in calls] == [6, 1, 1]  # every search's grid in one batch
    assert next_values({}, (0.1, 0.2), 3) == [0.1, 0.2]


def test_breaking_experiment_through_the_sweep_finds_the_threshold_and_resumes(tmp_path):
    kw = dict(objects=["paper:b"], robots=["least"], axes=["noise", "leader_speed"],
              controller="virtual", steps=3, workers=1, progress=False,
              episode="breaking_episodes:threshold_episode", planner="toy_episodes:toy_plan")
    res = run_breaking_experiment(tmp_path, seeds=10, **kw)
    rows = {r.axis: r for r in res.rows}
    noise, speed = rows["noise"], rows["leader_speed"]
    assert noise.holds_at < NOISE_BREAK <= noise.breaking_value
    assert speed.holds_at < SPEED_BREAK <= speed.breaking_value
    assert noise.eps_star == pytest.approx(0.012)  # the toy plan: 0.004 k
    assert noise.error_at_breaking == pytest.approx(1.2 * noise.breaking_value)
    assert noise.ratio == pytest.approx(noise.error_at_breaking / 0.012)
    assert noise.verdict.startswith("eps* held") and noise.planar_below_eps == 0
    assert noise.failures["planar"] > 0 and noise.failures["vertical"] > 0
    assert "safe, sufficient" in res.objects["paper:b"]
    assert all(p.n == 10 for p in noise.points)
    data = json.loads((tmp_path / "breaking.json").read_text())
    assert data["schema_version"] and data["rows"][0]["robot_count"] == 3
    assert "| paper:b |" in (tmp_path / "breaking.md").read_text()
    assert (tmp_path / "breaking.png").read_bytes()[:4] == b"\x89PNG"
    def episodes():
        return [r for r in read_results(tmp_path / "results.jsonl")[0]
                if r["type"] == "episode"]

    before = episodes()
    assert len(before) == 10 * (len(noise.points) + len(speed.points))
    # rerun: every point is already in the results file, nothing runs again
    again = run_breaking_experiment(tmp_path, seeds=10, figures=False, **kw)
    assert episodes() == before
    assert again.to_json()["rows"] == res.to_json()["rows"]


def test_planar_escape_below_eps_is_a_finding(tmp_path):
    res = run_breaking_experiment(
        tmp_path, seeds=10, objects=["paper:b"], robots=["least"], axes=["noise"],
        controller="virtual", steps=1, workers=1, progress=False, figures=False,
        episode="breaking_episodes:early_break_episode", planner="toy_episodes:toy_plan")
    (row,) = res.rows
    assert row.planar_below_eps > 0 and row.verdict.startswith("finding")
    assert "did NOT predict" in res.objects["paper:b"]


def test_breaking_parameters_are_checked(tmp_path):
    with pytest.raises(InvalidParameterError, match="seeds"):
        run_breaking_experiment(tmp_path, seeds=2)
    with pytest.raises(InvalidParameterError, match="axes"):
        run_breaking_experiment(tmp_path, seeds=10, axes=["gravity"])


def test_controlled_episode_keys_and_fields():
    from robocage.experiments.controlled import _episode_key
    from robocage.sim import EpisodeSpec

    spec = {"object": "paper:b", "robots": 3, "period": 0.064, "noise": 0.01, "seed": 0}
    assert _episode_key(spec) == EpisodeSpec.from_json(spec).key()  # virtual: unchanged
    assert _episode_key({**spec, "controller": "leader"}) != _episode_key(spec)
    assert _episode_key({**spec, "leader_speed": 0.5}) != _episode_key(
        {**spec, "leader_speed": 0.6})
    with pytest.raises(InvalidParameterError, match="unknown episode spec"):
        _episode_key({**spec, "gravity": 0})


@pytest.mark.slow
@pytest.mark.sim
def test_controlled_episode_runs_with_a_leader_speed():
    pytest.importorskip("mujoco")
    from robocage.experiments.controlled import simulate_controlled

    spec = {"object": "paper:b", "robots": 3, "period": 0.064, "noise": 0.01, "seed": 0,
            "max_time": 2.0}
    slow = simulate_controlled({**spec, "leader_speed": 0.1})
    fast = simulate_controlled({**spec, "leader_speed": 0.5})
    assert (slow["leader_speed"], fast["leader_speed"]) == (0.1, 0.5)
    assert slow["controller"] == "virtual"
    assert slow["outcome"] == fast["outcome"] == "timeout"
