"""OMPL's route planner for `robocage.world.route.plan_route` (``planner="ompl"``).

RRTConnect in SE(2) and OMPL's path simplifier, seeded; every state OMPL tries is checked
by the caller's ``pose_free`` (the footprint against the walls) and every motion by its
``motion_free`` (the exact swept footprint, a ``MotionValidator``), so its routes are
collision-free; `robocage.world.route` checks the result again. The checks come from the
route module, which imports this one (not the other way round).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .model import World


def ompl_route(world: World, start: tuple, rotate: str, seed: int, time_limit: float,  # noqa: PLR0913
               pose_free: Callable[[float, float, float], bool],
               motion_free: Callable[[np.ndarray, np.ndarray], bool]) -> tuple[np.ndarray | None, str]:
    """Route by OMPL (RRTConnect in SE(2), then its path simplifier), or None and why.

    ``pose_free(x, y, theta)``: the footprint at that pose is off the walls;
    ``motion_free(a, b)``: so is its sweep over the linear move from pose ``a`` to ``b``
    (each ``(3,)``, headings unwrapped).
    """
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        from ..errors import MissingDependencyError

        raise MissingDependencyError("the ompl route planner needs OMPL's Python wheels: "
                                     "pip install ompl") from None
    import shapely

    ou.setLogLevel(ou.LOG_NONE)
    keep = rotate == "never"
    free = pose_free

    def pose_of(st: Any) -> tuple[float, float, float]:
        return (st.getX(), st.getY(), start[2] if keep else st.getYaw())

    class _ExactMotion(ob.MotionValidator):
        """Every motion OMPL tries is checked by the exact swept footprint (sound)."""

        def checkMotion(self, s1: Any, s2: Any, *_: Any) -> bool:  # noqa: N802 - OMPL's name
            a, b = np.array(pose_of(s1)), np.array(pose_of(s2))
            # OMPL interpolates the yaw the short way round
            b[2] = a[2] + math.remainder(b[2] - a[2], 2 * math.pi)
            return motion_free(a, b)

    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = world.bounds
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda st: free(*pose_of(st)))
    validator = _ExactMotion(si)
    si.setMotionValidator(validator)
    si.setup()
    # the goal: a free pose in the goal region, the start heading first, then others
    rng = np.random.default_rng(seed)
    gpoly = shapely.Polygon(world.goal)
    c = gpoly.representative_point()
    gx0, gy0, gx1, gy1 = gpoly.bounds
    cands = [(c.x, c.y)] + [(rng.uniform(gx0, gx1), rng.uniform(gy0, gy1)) for _ in range(400)]
    heads = [start[2]] if keep else [start[2] + k * math.pi / 12 for k in range(24)]
    goal = next(((x, y, h) for x, y in cands if gpoly.contains(shapely.Point(x, y))
                 for h in heads if free(x, y, h)), None)
    if goal is None:
        return None, "OMPL: no free pose found in the goal region"
    pdef = ob.ProblemDefinition(si)
    s0 = space.allocState()
    s0.setX(start[0])
    s0.setY(start[1])
    s0.setYaw(start[2])
    s1 = space.allocState()
    s1.setX(goal[0])
    s1.setY(goal[1])
    s1.setYaw(goal[2])
    pdef.setStartAndGoalStates(s0, s1)
    planner = og.RRTConnect(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    ou.RNG.setSeed(int(seed) + 1)
    solved = planner.solve(float(time_limit))
    if not solved or not pdef.hasExactSolution():
        return None, f"OMPL found no route in {time_limit:g} s (not a proof that none exists)"
    path = pdef.getSolutionPath()
    og.PathSimplifier(si).simplifyMax(path)
    poses = np.array([(st.getX(), st.getY(), start[2] if keep else st.getYaw())
                      for st in path.getStates()])
    # unwrap the headings (OMPL's yaw is in [-pi, pi))
    poses[:, 2] = np.unwrap(poses[:, 2])
    poses[:, 2] += start[2] - poses[0, 2]
    poses[0] = start
    return poses, ""
