"""Which functions a sweep configuration may name: built-ins and registered entry points.

A sweep configuration is data, and data must never run code of its own choosing. The
``episode`` and ``planner`` entries of a configuration are therefore looked up, not
imported:

* a built-in name (``"simulate"`` for episodes, ``"plan"`` for planners; their full module
  paths are accepted too);
* the name or the ``module:function`` value of an entry point in the
  ``robocage.episodes`` group of an installed package (``pip install`` is the act of trust);
* any ``module:function`` only when the caller passes ``allow_code=True`` (CLI
  ``--allow-code``), which means: I trust this configuration file as I trust my own code.

Examples
--------
>>> resolve_target("simulate", "episode")
'robocage.experiments.tasks:simulate'
>>> resolve_target("builtins:exec", "planner")
Traceback (most recent call last):
...
robocage.errors.ConfigError: planner 'builtins:exec' is neither a built-in name (plan) nor a ...
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from ..errors import ConfigError

__all__ = ["ENTRY_POINT_GROUP", "BUILTIN_EPISODES", "BUILTIN_PLANNERS", "resolve_target",
           "load_target"]

#: entry-point group of episode (and planner) functions a configuration may name
ENTRY_POINT_GROUP = "robocage.episodes"

_EPISODE = "robocage.experiments.tasks:simulate"
_PLANNER = "robocage.experiments.tasks:plan_object"

#: built-in episode functions by name (and the module paths older configurations used)
BUILTIN_EPISODES = {"simulate": _EPISODE, _EPISODE: _EPISODE,
                    "robocage.experiments.sweep:simulate": _EPISODE}

#: built-in planner functions by name (and the module paths older configurations used)
BUILTIN_PLANNERS = {"plan": _PLANNER, _PLANNER: _PLANNER,
                    "robocage.experiments.sweep:plan_object": _PLANNER}


def _entry_points() -> dict[str, str]:
    from importlib.metadata import entry_points

    found: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found[ep.name] = ep.value
        found[ep.value] = ep.value
    return found


def resolve_target(name: Any, role: str, *, allow_code: bool = False) -> str:
    """Return the ``module:function`` a configuration's ``episode`` or ``planner`` entry means.

    Parameters
    ----------
    name : str
        The configuration's value.
    role : {"episode", "planner"}
    allow_code : bool
        Accept any ``module:function`` (the configuration is trusted as code).

    Raises
    ------
    ConfigError
        If ``name`` is not a string, or names an unregistered callable without
        ``allow_code``.
    """
    builtins = BUILTIN_EPISODES if role == "episode" else BUILTIN_PLANNERS
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{role} must be a non-empty string, got {name!r}")
    name = name.strip()
    if name in builtins:
        return builtins[name]
    registered = _entry_points()
    if name in registered:
        return registered[name]
    if allow_code:
        if ":" not in name or not all(name.partition(":")[::2]):
            raise ConfigError(f"{role} must be a built-in name or 'module:function', "
                              f"got {name!r}")
        return name
    short = ", ".join(k for k in builtins if ":" not in k)
    raise ConfigError(f"{role} {name!r} is neither a built-in name ({short}) nor a registered "
                      f"{ENTRY_POINT_GROUP} entry point; pass allow_code=True (--allow-code) "
                      "only if you trust this configuration to run its own code")


def load_target(target: str) -> Callable[..., Any]:
    """Import a resolved ``module:function`` (from `resolve_target`) and return it.

    Raises
    ------
    ConfigError
        If the module or the attribute cannot be found, or is not callable.
    """
    mod_name, _, attr = target.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ConfigError(f"cannot import module {mod_name!r} of {target!r}: {exc}") from None
    obj: Any = mod
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(f"module {mod_name!r} has no attribute {attr!r}") from None
    if not callable(obj):
        raise ConfigError(f"{target!r} is not callable")
    return obj
