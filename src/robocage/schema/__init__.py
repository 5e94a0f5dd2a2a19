"""JSON Schemas (draft 2020-12) of robocage's outputs and inputs, and a validator.

One schema per output: ``plan`` (``robocage plan``), ``check``, ``simulate`` (also the
episode's ``metrics.json``), ``sweep-row`` (one line of a results file), ``sweep-summary``,
``report-summary`` and ``task`` (``robocage task``). Each output carries ``schema_version``
(`robocage._json.SCHEMA_VERSION`); the field names follow ``docs/vocabulary.md``.
One schema per input: ``sweep-config`` (a sweep configuration, TOML; its bounds are those
of `robocage.limits.LIMITS`, the command line's) and ``world`` (a world file). The
same files are published in ``docs/schema/``.

Examples
--------
>>> from robocage import schema
>>> schema.load("plan")["title"]
'robocage plan'
>>> sorted(schema.NAMES)[:2]
['check', 'plan']
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from ..errors import InvalidInputError, MissingDependencyError

__all__ = ["NAMES", "INPUTS", "FORBIDDEN_KEYS", "load", "validate"]

#: the outputs that have a schema
NAMES = ("plan", "check", "simulate", "sweep-row", "sweep-summary", "report-summary", "world",
         "task")

#: the inputs whose bounds are the command line's (`robocage.limits.LIMITS`); the
#: world file's schema is listed with `NAMES`
INPUTS = ("sweep-config",)

#: names that no output may use (each quantity has one name; see docs/vocabulary.md)
FORBIDDEN_KEYS = ("k", "robots", "positions", "plan_positions", "contacts", "tolerance",
                  "seconds", "object")


@cache
def _text(name: str) -> str:
    if name not in NAMES + INPUTS:
        raise InvalidInputError(f"unknown schema {name!r} (use one of "
                                f"{', '.join(NAMES + INPUTS)})")
    return resources.files(__name__).joinpath(f"{name}.schema.json").read_text("utf-8")


def load(name: str) -> dict[str, Any]:
    """The JSON Schema of output or input ``name`` (a fresh dict)."""
    data: dict[str, Any] = json.loads(_text(name))
    return data


def validate(document: Any, name: str) -> None:
    """Check ``document`` against the schema of ``name``.

    Raises
    ------
    InvalidInputError
        One line naming the first violation and where it is.
    MissingDependencyError
        If the ``jsonschema`` package is missing (a core dependency since 1.0).
    """
    try:
        import jsonschema
    except ImportError:  # pragma: no cover - jsonschema is a core dependency
        raise MissingDependencyError("validating documents needs jsonschema: "
                                     "pip install jsonschema") from None
    validator = jsonschema.Draft202012Validator(load(name))
    error = jsonschema.exceptions.best_match(validator.iter_errors(document))
    if error is not None:
        where = "/".join(str(p) for p in error.absolute_path) or "(top level)"
        what = "input" if name in INPUTS else "output"
        raise InvalidInputError(f"{name} {what} does not match its schema at {where}: "
                                f"{error.message[:200]}")
