"""Every command's real output validates against its published JSON Schema.

The schemas live in ``src/robocage/schema/`` (shipped in the wheel) and are published, byte
for byte, in ``docs/schema/``.
"""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from robocage import schema
from robocage._json import SCHEMA_VERSION
from robocage.cli import main
from robocage.errors import InvalidInputError

ROOT = Path(__file__).resolve().parents[1]
CAGED = "[[0.68, 0], [-0.68, 0], [0, 0.48], [0, -0.48]]"


def _run(capsys, *argv) -> dict:
    rc = main(list(argv))
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out)


@pytest.mark.parametrize("name", schema.NAMES)
def test_schemas_are_valid_draft_2020_12_and_published(name):
    data = schema.load(name)
    jsonschema.Draft202012Validator.check_schema(data)
    assert data["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    # rows are lines of one file (see its description); a world is an input file, where
    # schema_version is optional
    if name not in ("sweep-row", "world"):
        assert "schema_version" in data["required"]
    published = ROOT / "docs" / "schema" / f"{name}.schema.json"
    assert json.loads(published.read_text()) == data, f"docs/schema/{name} differs"


def test_validate_rejects_a_wrong_document():
    with pytest.raises(InvalidInputError, match="schema"):
        schema.validate({"schema_version": SCHEMA_VERSION, "robots": 3}, "plan")
    with pytest.raises(InvalidInputError, match="unknown schema"):
        schema.load("nope")


def test_plan_output_validates(capsys, tmp_path):
    data = _run(capsys, "plan", "--shape", "paper:b", "--samples", "120", "--json")
    schema.validate(data, "plan")
    assert data["schema_version"] == SCHEMA_VERSION
    out = tmp_path / "plan.json"
    _ = main(["plan", "--shape", "rect:1,0.6", "--samples", "200", "--out", str(out)])
    capsys.readouterr()
    schema.validate(json.loads(out.read_text()), "plan")


@pytest.mark.parametrize("robots, tolerance", [(CAGED, True), ("[[1,0],[-1,0],[0,0.8],[0,-0.8]]",
                                                                False)])
def test_check_output_validates(capsys, robots, tolerance):
    argv = ["check", "--shape", "paper:a", "--robots", robots, "--json", "--exit-zero"]
    data = _run(capsys, *argv, *(["--tolerance", "--resolution", "0.004"] if tolerance else []))
    schema.validate(data, "check")
    assert (data["eps_star"] is not None) == tolerance


@pytest.mark.sim
def test_simulate_output_and_metrics_validate(capsys, tmp_path):
    pytest.importorskip("mujoco")
    data = _run(capsys, "simulate", "--shape", "paper:b", "--robots", "3", "--max-time", "0.5",
                "--out", str(tmp_path), "--json")
    schema.validate(data, "simulate")
    schema.validate(json.loads((tmp_path / "metrics.json").read_text()), "simulate")


@pytest.mark.slow
@pytest.mark.sim
def test_sweep_rows_summary_and_report_validate(capsys, tmp_path):
    pytest.importorskip("mujoco")
    cfg = tmp_path / "tiny.toml"
    cfg.write_text('name = "tiny"\nobjects = ["paper:b"]\nrobots = [3]\nperiods = [0.064]\n'
                   'noises = [0.01]\nseeds = 1\nresults = "results.jsonl"\n'
                   '[defaults]\nmax_time = 0.5\n')
    summary = _run(capsys, "sweep", str(cfg), "--workers", "1", "--no-progress", "--json")
    schema.validate(summary, "sweep-summary")
    rows = [json.loads(line) for line in (tmp_path / "results.jsonl").read_text().splitlines()
            if line.strip()]
    assert {r["type"] for r in rows} >= {"plan", "episode"}
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_vocabulary import forbidden

    for row in rows:
        schema.validate(row, "sweep-row")
        # ``spec`` is the episode's input record, hashed into its key: its field names stay
        # those of the configuration file so that old results files resume
        assert forbidden({k: v for k, v in row.items() if k != "spec"}) == [], row["type"]
    assert forbidden(summary) == []
    report = _run(capsys, "report", str(tmp_path / "results.jsonl"), "--no-figures", "--json")
    schema.validate(report, "report-summary")
    assert forbidden(report) == []


@pytest.mark.parametrize("name", schema.INPUTS)
def test_input_schemas_are_valid_published_and_carry_the_cli_limits(name):
    from robocage.limits import LIMITS

    data = schema.load(name)
    jsonschema.Draft202012Validator.check_schema(data)
    published = ROOT / "docs" / "schema" / f"{name}.schema.json"
    assert json.loads(published.read_text()) == data, f"docs/schema/{name} differs"
    for key, lim in LIMITS.items():  # one table: the schema's bounds are the CLI's
        assert data["$defs"][key] == lim.json_schema(), key
    from robocage.schema._sweep_config import build

    assert data == build(), "write it again: python -m robocage.schema._sweep_config"


def test_the_packaged_configuration_validates_against_the_sweep_config_schema():
    import tomllib

    text = (ROOT / "src" / "robocage" / "data" / "paper.toml").read_text()
    schema.validate(tomllib.loads(text), "sweep-config")
    with pytest.raises(InvalidInputError, match="sweep-config input"):
        schema.validate({"objects": ["paper:a"], "periods": [11.0], "noises": [0.0],
                         "seeds": 1}, "sweep-config")
