"""Versions of everything that changes results, recorded in every sweep row.

A sweep row is only comparable with rows made by the same code. Each row carries
``versions = {"package": ..., "planner": ..., "scenario": ...}`` (:func:`versions`), and a
sweep refuses to add rows to a results file written by other versions unless asked to.

* :data:`PLANNER_VERSION`: bump when a change to the formation search or the certificate
  can change a plan (robot count, positions, eps*).
* :data:`SCENARIO_VERSION`: bump when a change to the simulated scene, controller or
  monitor can change an episode's outcome or metrics.

Examples
--------
>>> sorted(versions())
['package', 'planner', 'scenario']
"""

from __future__ import annotations

__all__ = ["PLANNER_VERSION", "SCENARIO_VERSION", "versions"]

#: version of the planner and certifier's results (bump on any change of a plan)
PLANNER_VERSION = "1"

#: version of the simulated scenario (scene, controllers, monitor; bump on any change)
SCENARIO_VERSION = "ridge-v1.1"


def versions() -> dict[str, str]:
    """Return the versions of the package, the planner and the scenario, as plain strings."""
    from . import __version__

    return {"package": str(__version__), "planner": PLANNER_VERSION,
            "scenario": SCENARIO_VERSION}
