"""OMPL's route planner for `robocage.world.route.plan_route` (``planner="ompl"``).

RRTConnect in SE(2) and OMPL's path simplifier, seeded; every state OMPL tries is checked
against the walls and every motion by the exact swept footprint (a ``MotionValidator``), so
its routes are collision-free; `finish_ompl` checks the result again.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from .model import World, _ro
from .route import Footprint, Route, _segment_clearance, _swept, footprint_at, narrowest_passage


def ompl_route(world: World, fp: Footprint, start: tuple, rotate: str, seed: int,
                time_limit: float) -> tuple[np.ndarray | None, str]:
    """Route by OMPL (RRTConnect in SE(2), then its path simplifier), or None and why."""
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
    blocked = world.blocked
    keep = rotate == "never"

    def free(x: float, y: float, th: float) -> bool:
        return not blocked.intersects(shapely.Polygon(footprint_at(fp, (x, y, th))))

    def pose_of(st: Any) -> tuple[float, float, float]:
        return (st.getX(), st.getY(), start[2] if keep else st.getYaw())

    class _ExactMotion(ob.MotionValidator):
        """Every motion OMPL tries is checked by the exact swept footprint (sound)."""

        def checkMotion(self, s1: Any, s2: Any, *_: Any) -> bool:  # noqa: N802 - OMPL's name
            a, b = np.array(pose_of(s1)), np.array(pose_of(s2))
            # OMPL interpolates the yaw the short way round
            b[2] = a[2] + math.remainder(b[2] - a[2], 2 * math.pi)
            return not _swept(fp.hull, a, b).intersects(blocked)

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


def finish_ompl(world: World, fp: Footprint, start: tuple, rotate: str, seed: int,  # noqa: PLR0913
                 time_limit: float, step: float, t0: float) -> Route:
    poses, reason = ompl_route(world, fp, start, rotate, seed, time_limit)
    tried = ({"planner": "ompl", "found": poses is not None, "reason": reason},)
    if poses is not None:
        clear = min(_segment_clearance(world, fp.hull, poses[q], poses[q + 1])
                    for q in range(len(poses) - 1))
        if clear < 0:
            poses, reason = None, "OMPL's path failed the exact sweep check"
    if poses is None:
        return Route(False, _ro(np.zeros((0, 3))), 0.0, 0.0, "kept", step, 0, fp, None,
                     narrowest_passage(world, fp, step=step), reason, time.perf_counter() - t0,
                     tried)
    d = np.diff(poses, axis=0)
    rotation = float(np.sum(np.abs(d[:, 2])))
    return Route(True, _ro(poses), float(np.sum(np.hypot(d[:, 0], d[:, 1]))), rotation,
                 "rotated" if rotation > 1e-12 else "kept", step, 0, fp, clear, None, "",
                 time.perf_counter() - t0, tried)
