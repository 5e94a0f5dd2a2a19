"""The JSON documents the commands print and write, in the one vocabulary.

Each function starts from a result's own ``to_json()`` and returns the command's output
document: the names of ``docs/vocabulary.md`` (``robot_count``, ``robot_positions``,
``contact_points``, ``eps_star``, ``eps_star_capped``, ``plan_seconds``, ...), a
``schema_version`` and the planar mode. Older field names that a result may still use are
renamed here, so every command's output validates against its schema in ``docs/schema/``
whatever the version of the result classes.
"""

from __future__ import annotations

import math
from typing import Any

from .._json import SCHEMA_VERSION, plain

__all__ = ["vocabulary", "plan_document", "check_document", "episode_document",
           "is_capped", "CAP_TOLERANCE"]

#: eps* within this of the robot radius (m) is the cap of the sufficient test
CAP_TOLERANCE = 1e-9

# old name -> new name; "seconds" is renamed by context (see ``seconds_as``)
_RENAMES = {
    "positions": "robot_positions",
    "plan_positions": "robot_positions",
    "contacts": "contact_points",
    "tolerance": "eps_star",
    "eps": "eps_star",
    "capped": "eps_star_capped",
    "object": "shape_spec",
}


def vocabulary(doc: Any, seconds_as: str = "wall_seconds",
               nested: dict[str, str] | None = None) -> Any:
    """Rename legacy keys of ``doc`` (recursively) to the vocabulary's names.

    ``robots`` becomes ``robot_count`` when it is a number and ``robot_positions`` when it
    is a list; ``k`` becomes ``robot_count``; ``seconds`` becomes ``seconds_as`` at this
    level and ``nested[key]`` inside the value of ``key``. A new name that is already
    present wins over the old one.

    Examples
    --------
    >>> vocabulary({"robots": 3, "positions": [[0, 1]], "seconds": 1.5}, "plan_seconds")
    {'robot_count': 3, 'robot_positions': [[0, 1]], 'plan_seconds': 1.5}
    """
    nested = nested or {}
    if isinstance(doc, list):
        return [vocabulary(v, seconds_as, nested) for v in doc]
    if not isinstance(doc, dict):
        return doc
    out: dict[str, Any] = {}
    for key, value in doc.items():
        new: str = _RENAMES.get(key) or key
        if key == "robots":
            new = "robot_positions" if isinstance(value, list) else "robot_count"
        elif key == "k":
            new = "robot_count"
        elif key == "seconds":
            new = seconds_as
        elif key == "object" and not isinstance(value, str):
            new = "shape"
        if new != key and new in doc:
            continue  # the new name is there already
        out[new] = vocabulary(value, nested.get(key, seconds_as), nested)
    return out


def is_capped(eps: Any, robot_radius: Any, resolution: Any = 0.0) -> bool:
    """True when eps* reached the robot radius, the cap of the sufficient test.

    Within the bisection's ``resolution`` of the radius the test cannot tell eps* from the
    cap, so that counts as reaching it.

    Examples
    --------
    >>> is_capped(0.1499999989, 0.15, 1e-3), is_capped(0.12, 0.15, 1e-3)
    (True, False)
    """
    try:
        e, r = float(eps), float(robot_radius)
        res = float(resolution or 0.0)
    except (TypeError, ValueError):
        return False
    return math.isfinite(e) and e >= r - max(res, CAP_TOLERANCE)


def _planar_mode(doc: dict) -> str:
    shape = doc.get("shape")
    mode = doc.get("planar_mode") or (shape.get("planar_mode") if isinstance(shape, dict)
                                      else None)
    return str(mode or "footprint")


def _finish(doc: dict) -> dict:
    doc.setdefault("planar_mode", _planar_mode(doc))
    doc["schema_version"] = SCHEMA_VERSION
    return doc


def plan_document(plan: Any) -> dict:
    """The JSON output of ``robocage plan`` for a :class:`~robocage.planner.Plan`."""
    doc = vocabulary(plain(plan.to_json()), "plan_seconds",
                     {"tried": "certify_seconds", "candidates": "certify_seconds"})
    doc.pop("schema_version", None)
    params = doc.get("params") or {}
    resolution = doc.get("eps_star_resolution", params.get("resolution", 0.0))
    doc["eps_star_capped"] = bool(doc.get("eps_star_capped")) or is_capped(
        doc.get("eps_star"), doc.get("robot_radius"), resolution)
    if "centroid" not in doc and hasattr(plan.shape, "centroid"):
        doc["centroid"] = plain(plan.shape.centroid)
    return _finish(doc)


def check_document(result: Any, tolerance: Any = None) -> dict:
    """The JSON output of ``robocage check``: the verdict and, if computed, eps*."""
    doc = vocabulary(plain(result.to_json()), "certify_seconds")
    doc.pop("schema_version", None)
    detail = None
    if tolerance is not None:
        detail = vocabulary(plain(tolerance.to_json()), "certify_seconds")
        detail.pop("schema_version", None)
        detail.setdefault("eps_star_capped", False)
    caged_at_zero = detail is not None and detail.get("verdict_at_zero") == "caged"
    doc["eps_star"] = detail.get("eps_star") if caged_at_zero and detail else None
    doc["eps_star_capped"] = bool(caged_at_zero and detail and detail.get("eps_star_capped"))
    doc["eps_star_resolution"] = (None if detail is None else
                                  detail.get("eps_star_resolution", detail.get("resolution")))
    doc["eps_star_detail"] = detail
    return _finish(doc)


def episode_document(result: Any) -> dict:
    """The JSON output of ``robocage simulate`` (also its ``metrics.json``)."""
    base = plain(result.to_json())
    doc = vocabulary(base, "wall_seconds")
    doc.pop("schema_version", None)
    spec = getattr(result, "spec", None)
    if "spec" not in doc and spec is not None and hasattr(spec, "to_json"):
        doc["spec"] = vocabulary(plain(spec.to_json()), "wall_seconds")
    if "config" not in doc and isinstance(getattr(result, "config", None), dict):
        doc["config"] = plain(result.config)
    if "controller" not in doc:
        control = (doc.get("config") or {}).get("control") or {}
        doc["controller"] = str(control.get("mode") or "virtual")
    doc["eps_star_capped"] = bool(doc.get("eps_star_capped")) or is_capped(
        doc.get("eps_star"), doc.get("robot_radius"), doc.get("eps_star_resolution", 1e-3))
    return _finish(doc)
