"""One name per quantity: no output uses a second name for a quantity of the vocabulary.

Grep-style: walk every key of every JSON document the commands print or write and of the
published schemas, and fail on a name that ``docs/vocabulary.md`` replaced (``k``,
``robots``, ``positions``, ``plan_positions``, ``contacts``, ``tolerance``, ``seconds``,
``object``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from robocage import schema
from robocage.cli import main

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = set(schema.FORBIDDEN_KEYS)


def keys(doc, path=""):
    """Every (path, key) of a JSON document."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield f"{path}/{k}", k
            # free-form blobs whose keys are data, not field names
            if k not in ("params", "approximations", "config"):
                yield from keys(v, f"{path}/{k}")
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from keys(v, f"{path}/{i}")


def forbidden(doc):
    return sorted(p for p, k in keys(doc) if k in FORBIDDEN)


def _run(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_the_walker_finds_old_names():
    assert forbidden({"a": [{"robots": 3}], "seconds": 1}) == ["/a/0/robots", "/seconds"]


def test_plan_and_check_use_one_vocabulary(capsys):
    plan = _run(capsys, "plan", "--shape", "paper:b", "--samples", "120", "--json")
    check = _run(capsys, "check", "--shape", "paper:a", "--robots",
                 "[[0.68, 0], [-0.68, 0], [0, 0.48], [0, -0.48]]", "--tolerance",
                 "--resolution", "0.004", "--json")
    assert forbidden(plan) == [] and forbidden(check) == []
    # the same quantity has the same name in both
    for name in ("robot_positions", "robot_radius", "eps_star", "eps_star_capped", "verdict",
                 "planar_mode", "schema_version", "shape"):
        assert name in plan and name in check, name
    assert plan["schema_version"] == check["schema_version"]


@pytest.mark.sim
def test_simulate_uses_one_vocabulary(capsys, tmp_path):
    pytest.importorskip("mujoco")
    data = _run(capsys, "simulate", "--shape", "paper:b", "--robots", "3", "--max-time", "0.3",
                "--out", str(tmp_path), "--json")
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert forbidden(data) == [] and forbidden(metrics) == []
    assert data["robot_count"] == len(data["robot_positions"]) == 3


def test_schemas_and_vocabulary_doc_agree():
    text = (ROOT / "docs" / "vocabulary.md").read_text()
    documented = set(re.findall(r"`([a-z_]+)`", text))
    for name in schema.NAMES:
        props = set(schema.load(name)["properties"])
        assert not props & FORBIDDEN, name
    core = {"robot_count", "robot_positions", "contact_points", "eps_star", "eps_star_capped",
            "plan_seconds", "certify_seconds", "wall_seconds", "shape_spec", "controller",
            "planar_mode", "schema_version"}
    assert core <= documented
