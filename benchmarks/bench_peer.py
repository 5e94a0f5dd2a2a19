"""Peer comparison: the certified check against OMPL's RRTConnect searching SE(2) for an escape.

``python -m benchmarks peer`` (writes ``out/bench/bench_peer.json``). What a user would
otherwise pick is a sampling-based planner: it finds escapes, but it can only run out of
its budget on a cage, it never proves one. Seeded random convex, star-shaped and disk
objects sit among 3-5 robots placed near the caging threshold.

OMPL setup: ``SE2StateSpace`` (bounds: the robots' reach plus a margin), a shapely
validity checker (every robot centre at distance >= r from the object at the state),
motions checked every 0.5 % of the space extent, and a goal region of states whose
position is beyond ``R_c + rho + r`` from the mean robot position (from there the object
translates away freely), sampled on a circle for the bidirectional planner.

"Time to a right verdict": for a case the certified check calls ``escapes``, RRTConnect's
time to an escape path; for a ``caged`` case RRTConnect can only exhaust its budget. OMPL
needs the ``ompl`` wheel (a bench-only dependency); without it the benchmark says so.
"""

from __future__ import annotations

import math
import random
import statistics
import time

import numpy as np
import shapely
from shapely.geometry import MultiPoint

from robocage.cspace import check_cage
from robocage.shapes import Disk, Polygon, Shape

__all__ = ["main", "cases"]

BUDGET = 2.0  # seconds of RRTConnect per case


def _convex(rng: np.random.Generator) -> Polygon:
    pts = rng.normal(size=(10, 2)) * np.array([0.5, rng.uniform(0.25, 0.5)])
    hull = np.asarray(MultiPoint(pts).convex_hull.exterior.coords)[:-1]
    return Polygon(hull).centred()


def _star(rng: np.random.Generator) -> Polygon:
    n = int(rng.integers(5, 8))
    ang = np.arange(2 * n) * math.pi / n
    rad = np.where(np.arange(2 * n) % 2 == 0, 0.5, rng.uniform(0.25, 0.4))
    return Polygon(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])).centred()


def cases(seed: int = 0, per_kind: int = 5) -> list[tuple[str, Shape, np.ndarray, float]]:
    """Seeded ``(kind, shape, robots, r)`` with 3-5 robots on a ring near the threshold."""
    rng = np.random.default_rng(seed)
    out = []
    for kind in ("convex", "star", "disk"):
        made = 0
        while made < per_kind:
            shape: Shape = (_convex(rng) if kind == "convex" else _star(rng) if kind == "star"
                            else Disk(float(rng.uniform(0.3, 0.5))))
            r = 0.15
            k = int(rng.integers(3, 6))
            a = float(shape.rho) + r + float(rng.uniform(0.0, 0.25))
            ang = rng.uniform(0, 2 * math.pi) + np.arange(k) * 2 * math.pi / k
            ang += rng.normal(0, 0.15, k)
            robots = a * np.column_stack([np.cos(ang), np.sin(ang)])
            d = np.hypot(*(robots[:, None] - robots[None]).transpose(2, 0, 1))
            if d[np.triu_indices(k, 1)].min() < 2 * r:
                continue
            out.append((kind, shape, robots, r))
            made += 1
    return out


def _ompl_escape(shape: Shape, robots: np.ndarray, r: float, budget: float,
                 seed: int) -> float | None:
    """Seconds until RRTConnect finds an escape, or None when the budget ran out."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed)
    poly = shape.to_shapely(quad_segs=16)
    shapely.prepare(poly)
    cbar = robots.mean(axis=0)
    far = float(np.hypot(*(robots - cbar).T).max()) + float(shape.rho) + r
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, cbar[0] - far - 0.5)
    bounds.setHigh(0, cbar[0] + far + 0.5)
    bounds.setLow(1, cbar[1] - far - 0.5)
    bounds.setHigh(1, cbar[1] + far + 0.5)
    space.setBounds(bounds)
    space.setLongestValidSegmentFraction(0.005)
    setup = og.SimpleSetup(space)

    def valid(s) -> bool:
        x, y, th = s.getX(), s.getY(), s.getYaw()
        cs, sn = math.cos(th), math.sin(th)
        dx, dy = robots[:, 0] - x, robots[:, 1] - y
        loc = np.column_stack([cs * dx + sn * dy, -sn * dx + cs * dy])  # object frame
        return bool(np.all(shapely.distance(shapely.points(loc), poly) >= r))

    setup.setStateValidityChecker(valid)
    start = space.allocState()
    start.setX(0.0)
    start.setY(0.0)
    start.setYaw(0.0)
    setup.setStartState(start)
    pick = random.Random(seed)

    class Outside(ob.GoalSampleableRegion):
        def __init__(self, si):
            super().__init__(si)
            self.setThreshold(0.0)

        def distanceGoal(self, s):  # noqa: N802 - OMPL's name
            return max(0.0, far + 0.05 - math.hypot(s.getX() - cbar[0], s.getY() - cbar[1]))

        def sampleGoal(self, s):  # noqa: N802 - OMPL's name
            a = pick.uniform(0, 2 * math.pi)
            s.setX(cbar[0] + (far + 0.2) * math.cos(a))
            s.setY(cbar[1] + (far + 0.2) * math.sin(a))
            s.setYaw(pick.uniform(-math.pi, math.pi))

        def maxSampleCount(self):  # noqa: N802 - OMPL's name
            return 1 << 30

    goal = Outside(setup.getSpaceInformation())
    setup.setGoal(goal)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    t0 = time.perf_counter()
    solved = setup.solve(budget)
    dt = time.perf_counter() - t0
    return dt if solved and setup.haveExactSolutionPath() else None


def main(budget: float = BUDGET) -> dict:
    try:
        import ompl  # noqa: F401
    except ImportError:  # pragma: no cover - bench-only dependency
        print("bench_peer needs OMPL: pip install ompl")
        return {"skipped": "ompl is not installed"}
    rows = []
    check_cage(Disk(0.4), [[0.6, 0], [-0.6, 0], [0, 0.6], [0, -0.6]], 0.15)  # warm-up
    for i, (kind, shape, robots, r) in enumerate(cases()):
        t0 = time.perf_counter()
        res = check_cage(shape, robots, r)
        tc = time.perf_counter() - t0
        to = _ompl_escape(shape, robots, r, budget, seed=i + 1)
        rows.append({"kind": kind, "robot_count": len(robots), "verdict": res.verdict.value,
                     "certify_seconds": tc, "ompl_escape_seconds": to})
        print(f"{kind:6s} k={len(robots)}: check {res.verdict:9s} {tc * 1000:7.1f} ms | "
              f"RRTConnect " + ("escape in " + f"{to * 1000:7.1f} ms" if to is not None
                                else f"no escape in {budget:.0f} s"), flush=True)
    esc = [x for x in rows if x["verdict"] == "escapes"]
    cag = [x for x in rows if x["verdict"] == "caged"]
    contradictions = [x for x in cag if x["ompl_escape_seconds"] is not None]
    summary = {
        "cases": len(rows), "escapes": len(esc), "caged": len(cag),
        "uncertain": len(rows) - len(esc) - len(cag),
        "ompl_found_escapes": sum(x["ompl_escape_seconds"] is not None for x in esc),
        "ompl_proved_cages": 0, "contradictions": len(contradictions),
        "median_check_escape_ms": 1000 * statistics.median([x["certify_seconds"] for x in esc])
        if esc else None,
        "median_check_caged_ms": 1000 * statistics.median([x["certify_seconds"] for x in cag])
        if cag else None,
        "median_ompl_escape_ms": 1000 * statistics.median(
            [x["ompl_escape_seconds"] for x in esc if x["ompl_escape_seconds"] is not None])
        if any(x["ompl_escape_seconds"] is not None for x in esc) else None,
        "budget_seconds": budget,
    }
    print(summary, flush=True)
    return {"rows": rows, "summary": summary}


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2))
