"""Episodes whose spec also sets the controller mode and the leader speed.

The sweeps of the paper experiment and of the breaking analysis name
`simulate_controlled`: one MuJoCo episode (`robocage.sim.run_episode`) whose
spec may carry ``controller`` (``"virtual"`` / ``"leader"``) and ``leader_speed`` (m/s). When
the simulation's episode spec has such a field the value goes there; otherwise into the
episode's `ControlConfig`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .._json import dumps
from ..errors import InvalidParameterError

__all__ = ["EPISODE", "simulate_controlled", "controller_supported", "has_controller_axis"]

#: the episode function of these sweeps (controller and leader speed as spec fields)
EPISODE = "robocage.experiments.controlled:simulate_controlled"
_CONTROL_FIELDS = ("controller", "leader_speed")


def _split_spec(spec: Mapping[str, Any]) -> tuple[dict, dict]:
    """(episode-spec fields, control fields the episode spec does not have).

    Anything else is left to `robocage.sim.EpisodeSpec.from_json` to accept (older
    field names) or reject (unknown fields).
    """
    from ..sim import EpisodeSpec

    names = {f.name for f in dataclasses.fields(EpisodeSpec)}
    extra = {k: spec[k] for k in _CONTROL_FIELDS if k in spec and k not in names}
    return {k: v for k, v in spec.items() if k not in extra}, extra


def controller_supported(mode: str) -> bool:
    """Whether the simulation offers the controller ``mode`` (``virtual`` always)."""
    from ..sim import ControlConfig, EpisodeSpec

    if mode == "virtual":
        return True
    fields = {f.name for f in dataclasses.fields(EpisodeSpec)} | {
        f.name for f in dataclasses.fields(ControlConfig)}
    return bool(fields & {"controller", "mode"})


def _control_config(extra: Mapping[str, Any]) -> Any:
    from ..sim import ControlConfig

    names = {f.name for f in dataclasses.fields(ControlConfig)}
    changes: dict[str, Any] = {}
    if "leader_speed" in extra:
        changes["leader_speed"] = float(extra["leader_speed"])
    mode = extra.get("controller")
    if mode is not None and mode != "virtual":
        field = next((n for n in ("mode", "controller") if n in names), None)
        if field is None:
            raise InvalidParameterError(f"controller {mode!r} is not available in this "
                                        "version of the simulation")
        changes[field] = mode
    return ControlConfig(**changes)


def simulate_controlled(spec: Mapping[str, Any], plan: Mapping[str, Any] | None = None,
                        series: bool = False) -> dict[str, Any]:
    """Run one MuJoCo episode whose spec may also set the controller mode and leader speed.

    ``controller`` and ``leader_speed`` (m/s) go to the episode's control configuration
    when the episode spec itself has no such field.
    """
    from ..planner import Plan
    from ..sim import EpisodeConfig, EpisodeSpec, run_episode

    base, extra = _split_spec(spec)
    cfg = EpisodeConfig(control=_control_config(extra)) if extra else None
    es = EpisodeSpec.from_json(base)
    p = Plan.from_json(dict(plan)) if plan is not None else None
    out = run_episode(es, plan=p, config=cfg).to_json(series=series)
    out.setdefault("controller", extra.get("controller", "virtual"))
    if "leader_speed" in extra:
        out["leader_speed"] = float(extra["leader_speed"])
    return out


def _episode_key(spec: Mapping[str, Any]) -> str:
    from ..sim import EpisodeSpec

    base, extra = _split_spec(spec)
    key = EpisodeSpec.from_json(base).key()
    if not extra:
        return key
    return key + "-" + hashlib.sha256(dumps(extra, sort_keys=True).encode()).hexdigest()[:8]


simulate_controlled.episode_key = _episode_key  # type: ignore[attr-defined]


def has_controller_axis() -> bool:
    """Whether sweep grids have a ``controllers`` axis (else the mode is an episode default)."""
    from .sweep import Grid

    return "controllers" in {f.name for f in dataclasses.fields(Grid)}


def run_trusted_sweep(cfg: Any, results: Path, **kw: Any) -> Any:
    """`run_sweep` of a configuration built here in code (trusted: ``allow_code``)."""
    import inspect

    from .sweep import run_sweep

    if "allow_code" in inspect.signature(run_sweep).parameters:
        kw["allow_code"] = True
    return run_sweep(cfg, results, **kw)
