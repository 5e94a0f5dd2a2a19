"""Episode and plan rows of a results file, read defensively, in the project vocabulary.

A results file is data written by other runs and other versions: every field is type-checked
here, and a row with a field of the wrong type is reported as malformed (and skipped by the
report), never an exception. Rows without a ``controller`` ran the ``virtual`` mode.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping
from typing import Any

from ..config import EPISODE_DEFAULTS
from .claims import PAPER_OBJECT_NAMES, Cell

__all__ = [
    "OUTCOMES",
    "EPS_CAP_MARGIN",
    "object_label",
    "display_name",
    "is_capped",
    "episode_fields",
    "valid_episodes",
    "as_mapping",
    "plan_summary",
    "fmt",
    "eps_text",
    "success_cells",
]

OUTCOMES = ("delivered", "escaped", "jammed", "timeout", "unstable")
FAILED = OUTCOMES[1:]
#: eps* within this of the robot radius (m) counts as the cap of the test when the plan
#: does not say ``eps_star_capped`` (rounding of the bisection, not a tolerance)
EPS_CAP_MARGIN = 1e-12


def round6(x: float) -> float:
    return round(float(x), 6)


def object_label(obj: str, planar_mode: str | None = None) -> str:
    """``obj``, or ``"obj [projection]"`` when the planar mode is not the default band."""
    return obj if planar_mode in (None, "", "band") else f"{obj} [{planar_mode}]"


def base_label(label: str) -> str:
    return label.split(" [", 1)[0]


def display_name(label: str) -> str:
    """Return the readable object name: ``"ball (c) [projection]"``."""
    base = base_label(label)
    return PAPER_OBJECT_NAMES.get(base, base) + label[len(base):]


def is_capped(eps_star: float | None, robot_radius: float, flag: Any = None) -> bool:
    """Whether eps* is the cap of the shrunk-radius test (it reached the robot radius)."""
    if isinstance(flag, bool):
        return flag
    return eps_star is not None and eps_star >= robot_radius - EPS_CAP_MARGIN


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError
    return float(v) if math.isfinite(v) else None


def _opt_num(v: Any) -> float | None:
    return None if v is None else _num(v)


def as_mapping(v: Any) -> Mapping[str, Any]:
    """``v`` if it is a mapping, else an empty one (rows are data, not trusted)."""
    return v if isinstance(v, Mapping) else {}


def first_of(d: Mapping[str, Any], *names: str) -> Any:
    for n in names:
        if d.get(n) is not None:
            return d[n]
    return None


def episode_fields(row: Mapping[str, Any]) -> dict[str, Any] | None:
    """Flatten and type-check one episode row (no time series); ``None`` if malformed.

    Names follow the project vocabulary (``shape_spec`` is the object label with its planar
    mode, ``robot_count``, ``eps_star``, ``controller`` ...). Rows without a controller
    ran the ``virtual`` mode. Error rows give ``outcome = "error"``.
    """
    try:
        return _fields(row)
    except (TypeError, ValueError, KeyError):
        return None


def _fields(row: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(row, Mapping):
        raise TypeError
    spec, res = row.get("spec"), row.get("result")
    status = row.get("status")
    if not isinstance(spec, Mapping) or status not in ("ok", "error"):
        raise TypeError
    if status == "ok" and not isinstance(res, Mapping):
        raise TypeError
    res = res if isinstance(res, Mapping) else {}
    obj, k = first_of(spec, "shape_spec", "object"), first_of(spec, "robot_count", "robots")
    mode = EPISODE_DEFAULTS.get(spec, "planar_mode")
    controller = (first_of(spec, "controller") or first_of(res, "controller")
                  or EPISODE_DEFAULTS.controller)
    seed = spec.get("seed")
    if not (isinstance(obj, str) and isinstance(mode, str) and isinstance(controller, str)):
        raise TypeError
    for v in (k, seed):
        if isinstance(v, bool) or not isinstance(v, int):
            raise TypeError
    period, noise = _num(spec.get("period")), _num(spec.get("noise"))
    if period is None or noise is None:
        raise ValueError
    grid = row.get("grid")
    out = {"key": row.get("key"), "status": status, "label": row.get("label"),
           "grid": grid if isinstance(grid, str) else None,
           "shape_spec": object_label(obj, mode), "object": obj, "planar_mode": mode,
           "controller": controller, "robot_count": k, "period": period, "noise": noise,
           "seed": seed}
    outcome = res.get("outcome")
    if status == "ok":
        if outcome not in OUTCOMES:
            raise ValueError
        success = res.get("success", outcome == "delivered")
        if not isinstance(success, bool):
            raise TypeError
    else:
        outcome, success = "error", None
    kind = res.get("escape_kind")
    if kind is not None and not isinstance(kind, str):
        raise TypeError
    out.update(outcome=outcome, success=success,
               escape_kind=(kind or "unclassified") if outcome == "escaped" else kind,
               max_formation_error=_opt_num(res.get("max_formation_error")),
               mean_formation_error=_opt_num(res.get("mean_formation_error")),
               eps_star=_opt_num(first_of(res, "eps_star", "tolerance")),
               tipped=outcome == "tipped" or (outcome == "escaped"
                                               and "tipped over" in str(res.get("reason", ""))),
               sim_seconds=_opt_num(res.get("sim_seconds")),
               wall_seconds=_opt_num(first_of(res, "wall_seconds")),
               error=row.get("error") if isinstance(row.get("error"), str) else None)
    return out


def valid_episodes(episodes: Iterable[Mapping[str, Any]]) -> tuple[list[dict], list[dict]]:
    """(flat fields of the well-formed rows, ``{"key", "reason"}`` of the skipped ones)."""
    good, bad = [], []
    for row in episodes:
        f = episode_fields(row)
        if f is None:
            key = row.get("key") if isinstance(row, Mapping) else None
            bad.append({"key": key if isinstance(key, str) else None,
                        "reason": "malformed episode row (wrong or missing field types)"})
        else:
            good.append(f)
    return good, bad


def plan_label(row: Mapping[str, Any], mode: str = "band") -> str:
    return object_label(str(first_of(row, "shape_spec", "object")), row.get("planar_mode", mode))


def plan_ok(row: Any) -> bool:
    if not isinstance(row, Mapping) or row.get("status") != "ok":
        return False
    k = first_of(row, "robot_count", "k")
    return (isinstance(row.get("plan"), Mapping) and isinstance(k, int)
            and not isinstance(k, bool) and isinstance(first_of(row, "shape_spec", "object"), str))


def plan_summary(row: Mapping[str, Any], mode: str, robot_radius: float) -> dict[str, Any]:
    """Summarise one plan row in vocabulary names (``eps_star``, ``eps_star_capped``, ``robot_count``)."""
    plan = as_mapping(row.get("plan"))
    eps = plan.get("eps_star", plan.get("tolerance"))
    eps = eps if isinstance(eps, (int, float)) and not isinstance(eps, bool) else None
    obj = first_of(row, "shape_spec", "object")
    return {"key": row.get("key"), "shape_spec": plan_label(row, mode) if isinstance(obj, str)
            else None, "request": row.get("request"),
            "robot_count": first_of(row, "robot_count", "k"), "status": row.get("status"),
            "error": row.get("error"), "eps_star": eps,
            "eps_star_capped": is_capped(eps, robot_radius, plan.get("eps_star_capped")),
            "tau_max": plan.get("tau_max"), "e_t": plan.get("e_t"),
            "verdict": plan.get("verdict"), "plan_seconds": row.get("plan_seconds")}


def fmt(v: Any, digits: int = 4) -> str:
    """Format a number for tables: ``"-"`` for None or non-finite, else ``digits`` significant."""
    if v is None or isinstance(v, bool):
        return "-" if v is None else str(v)
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else "-"
    return str(v)


def eps_text(eps_star: float | None, capped: bool, robot_radius: float) -> str:
    """Format eps* for printing: ``"0.0321"``, or ``">= 0.15 (cap of the test)"`` when capped.

    Examples
    --------
    >>> eps_text(0.15, True, 0.15), eps_text(0.03214, False, 0.15)
    ('>= 0.15 (cap of the test)', '0.03214')
    """
    if eps_star is None:
        return "-"
    return f">= {robot_radius:g} (cap of the test)" if capped else fmt(eps_star)


def success_cells(episodes: Iterable[Mapping[str, Any]]) -> dict[tuple, Cell]:
    """Group episode rows (or their `episode_fields`) into `Cell` s.

    Keys are ``(shape_spec, controller, robot_count, period, noise)`` with periods and noises
    rounded to 6 decimals. Error rows count in `Cell.errors`, not in ``n``; malformed
    rows are ignored.
    """
    acc: dict[tuple, dict] = defaultdict(lambda: {"n": 0, "s": 0, "e": 0, "o": Counter(),
                                                  "x": Counter()})
    for row in episodes:
        f = dict(row) if "spec" not in row and "outcome" in row else episode_fields(row)
        if f is None:
            continue
        key = (f["shape_spec"], f["controller"], f["robot_count"], round6(f["period"]),
               round6(f["noise"]))
        a = acc[key]
        if f["status"] != "ok":
            a["e"] += 1
            continue
        a["n"] += 1
        a["s"] += bool(f["success"])
        a["o"][f["outcome"]] += 1
        if f["outcome"] == "escaped":
            a["x"][f["escape_kind"]] += 1
    return {k: Cell(k[0], k[1], k[2], k[3], k[4], n=a["n"], successes=a["s"], errors=a["e"],
                    outcomes=tuple(sorted(a["o"].items())),
                    escape_kinds=tuple(sorted(a["x"].items())))
            for k, a in sorted(acc.items())}
