"""robocage: least-robot cooperative manipulation by certified robust caging.

The main API is exported lazily: ``import robocage`` is cheap, and the first use of a name
(for example ``robocage.plan``) imports the module that defines it.

>>> import robocage
>>> box = robocage.rectangle(1.0, 0.6)
>>> round(box.area, 6)
0.6

The geometry core (`robocage.shapes`, `robocage.minkowski`, `robocage.cspace`,
`robocage.immobilization`, `robocage.robustness`, `robocage.planner`) never
imports the simulation (`robocage.sim`) or plotting (`robocage.viz`). The
definitions behind every name are in ``docs/design.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all

__version__ = "1.0.0"

#: public name -> module that defines it (imported on first use)
_LAZY: dict[str, str] = {
    "plan": "robocage.planner",
    "Plan": "robocage.planner",
    "PlanOptions": "robocage.planner",
    "check_cage": "robocage.cspace",
    "cage_tolerance": "robocage.cspace",
    "CageResult": "robocage.cspace",
    "CageTolerance": "robocage.cspace",
    "ToleranceOptions": "robocage.cspace",
    "run_episode": "robocage.sim",
    "EpisodeSpec": "robocage.sim",
    "run_sweep": "robocage.experiments",
    "Shape": "robocage.shapes",
    "Polygon": "robocage.shapes",
    "Disk": "robocage.shapes",
    "polygon": "robocage.shapes",
    "rectangle": "robocage.shapes",
    "equilateral_triangle": "robocage.shapes",
    "regular_polygon": "robocage.shapes",
    "circle": "robocage.shapes",
    "paper_object": "robocage.shapes",
    "parse_shape": "robocage.shapes",
    "from_mesh": "robocage.shapes",
}

__all__ = ["__version__", *_LAZY, *_errors_all]

# gymnasium.make("robocage/RidgeTransport-v0") after import robocage, in either import order
# (without importing gymnasium or MuJoCo here)
from . import _gym  # noqa: E402

_gym.install()


def __getattr__(name: str) -> Any:
    """Import the module behind a public name on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'robocage' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from .cspace import (  # noqa: F401
        CageResult,
        CageTolerance,
        ToleranceOptions,
        cage_tolerance,
        check_cage,
    )
    from .planner import Plan, PlanOptions, plan  # noqa: F401
    from .shapes import (  # noqa: F401
        Disk,
        Polygon,
        Shape,
        circle,
        equilateral_triangle,
        paper_object,
        parse_shape,
        polygon,
        rectangle,
        regular_polygon,
    )
