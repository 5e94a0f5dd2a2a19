"""The sweep-config JSON Schema, built from `robocage.limits.LIMITS` (one table).

``sweep-config.schema.json`` (here and in ``docs/schema/``) is this function's output; a test
keeps them equal. After changing a limit, write both files again with::

    python -m robocage.schema._sweep_config
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..limits import LIMITS, MAX_EPISODES

__all__ = ["build"]

ROBOT_LABEL = r"^\s*([Ll][Ee][Aa][Ss][Tt]|[Pp][Aa][Pp][Ee][Rr])(\s*\+\s*[0-9]{1,2})?\s*$"


def _one_or_list(item: dict, title: str, what: str) -> dict:
    return {"title": title, "description": f"{what}, or a non-empty list of them",
            "anyOf": [item, {"type": "array", "minItems": 1, "items": item}]}


def build() -> dict[str, Any]:
    """Return the JSON Schema (draft 2020-12) of a sweep configuration."""
    defs: dict[str, Any] = {name: lim.json_schema() for name, lim in LIMITS.items()}
    labels = "a robot count (3..64), 'least', 'least+N', 'paper' or 'paper+N'"
    defs.update({
        "shape_spec": {"title": "shape_spec", "type": "string", "pattern": r"\S",
                       "description": "a shape specification (paper:a, rect:W,H, a file, ...)"},
        "robot_label": {"title": "robots entry",
                        "description": labels,
                        "anyOf": [{"$ref": "#/$defs/robot_count"},
                                  {"type": "string", "pattern": ROBOT_LABEL}]},
        "controller": {"title": "controller", "enum": ["virtual", "leader"],
                       "description": "a controller mode: virtual or leader"},
        "objects": _one_or_list({"$ref": "#/$defs/shape_spec"}, "objects", "a shape specification"),
        "robots": _one_or_list({"$ref": "#/$defs/robot_label"}, "robots", labels),
        "controllers": _one_or_list({"$ref": "#/$defs/controller"}, "controllers",
                                   "a controller mode (virtual, leader)"),
        "periods": _one_or_list({"$ref": "#/$defs/period"}, "periods",
                               f"a control period in s, {LIMITS['period'].range_text}"),
        "noises": _one_or_list({"$ref": "#/$defs/noise"}, "noises",
                              f"a control noise level in m, {LIMITS['noise'].range_text}"),
        "seed_list": {"title": "seeds", "type": "array", "minItems": 1,
                      "items": {"$ref": "#/$defs/seed"}},
        "seeds_axis": {"title": "seeds",
                       "description": f"a number of seeds ({LIMITS['seeds'].range_text}: seeds "
                                      "0..N-1) or a non-empty list of seeds",
                       "anyOf": [{"$ref": "#/$defs/seeds"}, {"$ref": "#/$defs/seed_list"}]},
        "defaults": {
            "title": "defaults", "type": "object",
            "description": "a table of episode-spec fields shared by the episodes (not the "
                           "grid axes' fields)",
            "propertyNames": {"not": {"enum": ["object", "robots", "period", "noise", "seed",
                                               "controller"]}},
            "properties": {
                **{n: {"$ref": f"#/$defs/{n}"} for n in ("max_time", "speed_noise", "robot_radius",
                                                         "robot_height", "height", "mass", "density")},
                "planar_mode": {"title": "planar_mode", "enum": ["band", "projection"],
                                "description": "band or projection"},
                "units": {"title": "units", "enum": ["m", "cm", "mm"], "description": "m, cm or mm"},
                "up": {"title": "up", "enum": ["z", "y"], "description": "z or y"},
            },
            "additionalProperties": {"title": "a [defaults] value", "type": ["string", "number"],
                                     "description": "a number or a string"},
        },
    })
    axes = {"objects": {"$ref": "#/$defs/objects"}, "robots": {"$ref": "#/$defs/robots"},
            "controllers": {"$ref": "#/$defs/controllers"}, "periods": {"$ref": "#/$defs/periods"},
            "noises": {"$ref": "#/$defs/noises"}, "seeds": {"$ref": "#/$defs/seeds_axis"},
            "series_seeds": {"$ref": "#/$defs/series_seeds"}}
    defs["grid"] = {"title": "[[grid]]", "description": "a table", "type": "object",
                    "additionalProperties": False,
                    "required": ["objects", "periods", "noises", "seeds"],
                    "properties": {"name": {"title": "name", "type": "string", "minLength": 1,
                                            "description": "a non-empty string"},
                                   **axes, "defaults": {"$ref": "#/$defs/defaults"}}}
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://robocage.invalid/schema/sweep-config.schema.json",
        "title": "robocage sweep configuration",
        "description": (
            "A sweep configuration (TOML, read by robocage sweep and load_config). Its grids are "
            "the top-level axes (the grid 'main') and/or [[grid]] tables; each is the product "
            "objects x robots x controllers x periods x noises x seeds. Every bound is the one "
            "of the matching command-line flag (robocage.limits). Rules a schema cannot say, "
            f"checked as well: all grids together hold at most {MAX_EPISODES} episodes "
            "(MAX_EPISODES), counted before any grid is built; grid names are unique; at least "
            "one grid; mass and density are not both given; lists and tables nest at most 32 deep."),
        "type": "object", "additionalProperties": False,
        "properties": {
            "name": {"title": "name", "type": "string", "description": "a string"},
            "results": {"title": "results", "type": "string", "minLength": 1,
                        "description": "a results file path (relative to the configuration)"},
            "episode": {"title": "episode", "type": "string", "pattern": r"\S",
                        "description": "a built-in name or an entry point"},
            "planner": {"title": "planner", "type": "string",
                        "description": "a built-in name, an entry point, or '' for none"},
            "defaults": {"$ref": "#/$defs/defaults"},
            "grid": {"title": "grid", "description": "a [[grid]] table or an array of them",
                     "anyOf": [{"$ref": "#/$defs/grid"},
                               {"type": "array", "items": {"$ref": "#/$defs/grid"}}]},
            **axes,
        },
        "$defs": defs,
    }
    return schema


def main(root: str = ".") -> None:
    """Write the schema into the package and ``docs/schema/`` under ``root``."""
    text = json.dumps(build(), indent=2) + "\n"
    for rel in ("src/robocage/schema", "docs/schema"):
        (Path(root) / rel / "sweep-config.schema.json").write_text(text)


if __name__ == "__main__":  # pragma: no cover
    main(*sys.argv[1:])
