"""Configuration space of a planar object among disk robots, and the certified caging test.

The object (a `Polygon`, convex or not, or a
`Disk`) moves in ``R^2 x S^1``; ``k`` disk robots of radius ``r``
sit at fixed positions ``c_i``. With ``O`` the shape in its object frame, the object at pose
``(p, theta)`` (rotation about the object-frame origin, then translation) collides with
robot ``i`` iff ``dist(c_i, p + Rot(theta) O) < r``, i.e. iff ``p`` is in the open
C-obstacle ``CO_i(theta) = (c_i - Rot(theta) O) (+) B_r``. Touching is allowed: the free
space is closed. Every position in and out is in the user's object frame.

`check_cage` returns ``caged`` only with a proof, ``escapes`` only with an explicit
escape path that was re-checked collision-free, and ``uncertain`` otherwise, with the width
of the band it could not resolve. `cage_tolerance` gives the tolerance ``eps*``: the
largest robot displacement under which the cage is still proven.

The package is split along its seams: ``_validate`` (inputs, limits, internal frame),
``clearance`` (exact clearance, path re-check), ``_cycle`` (combinatorial proof),
``_approx`` (certified inner/outer approximations), ``_geom`` and ``_engine`` (theta-slab
engine), ``results`` and ``api``.

Examples
--------
>>> import numpy as np
>>> from robocage.shapes import circle
>>> ring = [[0.6 * np.cos(a), 0.6 * np.sin(a)] for a in np.arange(4) * np.pi / 2]
>>> check_cage(circle(0.4), ring, 0.15).verdict
<Verdict.CAGED: 'caged'>
>>> check_cage(circle(0.2), ring, 0.15).verdict == "escapes"
True
"""

from __future__ import annotations

from ._geom import c_obstacle, mirror_place
from .api import cage_tolerance, check_cage
from .clearance import PathCheck, pose_clearance, verify_path
from .options import ToleranceOptions
from .results import VERDICTS, CageResult, CageTolerance, Verdict

_mirror_place = mirror_place  # for the white-box soundness tests

__all__ = [
    "VERDICTS",
    "Verdict",
    "CageResult",
    "CageTolerance",
    "PathCheck",
    "check_cage",
    "cage_tolerance",
    "ToleranceOptions",
    "pose_clearance",
    "verify_path",
    "c_obstacle",
]
