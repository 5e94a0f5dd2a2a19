"""Versions of everything that changes results, recorded in every sweep row.

A sweep row is only comparable with rows made by the same code and physics engine. Each
row carries ``versions = {"package": ..., "planner": ..., "scenario": ..., "mujoco": ...}``
(`versions`), and a sweep refuses to add rows to a results file written by other
versions unless asked to. MuJoCo is recorded because its releases change trajectories (the
same episode ends 0.5 rad apart in the object's final heading under 4.0.1 and 4.1.0); its
version is read from the installed distribution, without importing it.

* `PLANNER_VERSION`: bump when a change to the formation search or the certificate
  can change a plan (robot count, positions, eps*).
* `SCENARIO_VERSION`: bump when a change to the simulated scene, controller or
  monitor can change an episode's outcome or metrics.

Examples
--------
>>> sorted(versions())
['mujoco', 'package', 'planner', 'scenario']
"""

from __future__ import annotations

__all__ = ["PLANNER_VERSION", "SCENARIO_VERSION", "versions"]

#: version of the planner and certifier's results (bump on any change of a plan)
#: 2: eps* bracketed by doubling steps, large polygons planned on an approximation
PLANNER_VERSION = "2"

#: version of the simulated scenario (scene, controllers, monitor; bump on any change)
SCENARIO_VERSION = "ridge-v1.1"


def versions() -> dict[str, str]:
    """Return the versions of the package, planner, scenario and MuJoCo, as plain strings.

    ``mujoco`` is ``"none"`` when MuJoCo is not installed.
    """
    from importlib import metadata

    from . import __version__

    try:
        physics = metadata.version("mujoco")
    except metadata.PackageNotFoundError:
        physics = "none"
    return {"package": str(__version__), "planner": PLANNER_VERSION,
            "scenario": SCENARIO_VERSION, "mujoco": physics}
