"""The JSON documents the commands print and write, in the one vocabulary.

Each function starts from a result's own ``to_json()``, which already uses the names of
``docs/vocabulary.md`` (``robot_count``, ``robot_positions``, ``contact_points``,
``eps_star``, ``eps_star_capped``, ``plan_seconds``, ...), and returns the command's output
document: the result's fields plus what the command adds, a ``schema_version`` and the
planar mode, so every command's output validates against its schema in ``docs/schema/``.
"""

from __future__ import annotations

from typing import Any

from .._json import SCHEMA_VERSION, plain

__all__ = ["vocabulary", "plan_document", "check_document", "episode_document"]


def _planar_mode(doc: dict) -> str:
    shape = doc.get("shape")
    mode = doc.get("planar_mode") or (shape.get("planar_mode") if isinstance(shape, dict)
                                      else None)
    return str(mode or "footprint")


def vocabulary(doc: dict) -> dict:
    """``doc`` (a result's ``to_json()``) as an output document: ``planar_mode`` (from the
    shape when the result has none) and the current ``schema_version``.

    Examples
    --------
    >>> d = vocabulary({"robot_count": 3, "shape": {"planar_mode": "band"}})
    >>> d["planar_mode"], d["schema_version"] == SCHEMA_VERSION
    ('band', True)
    """
    doc.setdefault("planar_mode", _planar_mode(doc))
    doc["schema_version"] = SCHEMA_VERSION
    return doc


def plan_document(plan: Any) -> dict:
    """The JSON output of ``robocage plan`` for a `Plan`."""
    return vocabulary(plain(plan.to_json()))


def check_document(result: Any, tolerance: Any = None) -> dict:
    """The JSON output of ``robocage check``: the verdict and, if computed, eps*."""
    doc = plain(result.to_json())
    detail = None if tolerance is None else plain(tolerance.to_json())
    if detail is not None:
        detail.pop("schema_version", None)
    caged_at_zero = detail is not None and detail["verdict_at_zero"] == "caged"
    doc["eps_star"] = detail["eps_star"] if caged_at_zero and detail else None
    doc["eps_star_capped"] = bool(caged_at_zero and detail and detail["eps_star_capped"])
    doc["eps_star_resolution"] = None if detail is None else detail["eps_star_resolution"]
    doc["eps_star_detail"] = detail
    return vocabulary(doc)


def episode_document(result: Any) -> dict:
    """The JSON output of ``robocage simulate`` (also its ``metrics.json``)."""
    doc = plain(result.to_json())
    doc["spec"] = plain(result.spec.to_json())
    doc["config"] = plain(result.config)
    return vocabulary(doc)
