"""The task plan in a world: plan the cage, gather the robots, route the formation, certify it.

`plan_task` runs, for one world, object and robot count:

1. `robocage.plan` (the least certified k, or the given one);
2. the robots' starts (`World.robot_starts`) and the gather (`plan_gather`);
3. the route of the formation's footprint (`plan_route`); when none fits, the
   narrowest passage and the alternatives that could fit: another formation of the same k
   (``alpha`` 0.5 and 0.9 instead of 0.7), more robots (k + 1, k + 2), each with its
   footprint's width and whether a route exists; the first that fits is used;
4. the certificate along the route (`certify_route`).

The result `TaskPlan` is geometry only; the simulation of both phases uses it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from .._result import ResultMixin
from ..config import PAPER
from ..errors import NotCageableError
from .certificate import RouteCertificate, certify_route
from .gather import Gather, plan_gather
from .model import World
from .route import Route, formation_footprint, plan_route

__all__ = ["TaskPlan", "plan_task", "TASK_STATUSES"]

#: ``planned``: gather, route and certificate done; ``no-route``: no route fits (see
#: ``route.passage`` and ``alternatives``); ``no-gather``: the robots cannot gather.
TASK_STATUSES = ("planned", "no-route", "no-gather")


@dataclass(frozen=True, eq=False)
class TaskPlan(ResultMixin):
    """The task plan (module docstring); ``save(path)`` writes its JSON or its top view.

    Attributes
    ----------
    world : World
    plan : Plan
        The formation used (the alternative's when the first did not fit).
    status : str
        One of `TASK_STATUSES`.
    reason : str
    formation_error : float
        Expected formation error (m) the footprint was inflated by.
    robot_starts : ndarray, shape (k, 2)
    gather : Gather or None
    route : Route
        The route of the formation used (or the failed first route).
    first_route : Route or None
        The first formation's failed route, when an alternative is used.
    certificate : RouteCertificate or None
    alternatives : tuple of dict
        What was tried when the first formation did not fit.
    plan_seconds : float
        Wall time (s) of the whole task plan; ``gather.plan_seconds``,
        ``route.plan_seconds`` and ``certificate.certify_seconds`` split it.
    """

    world: World
    plan: Any
    status: str
    reason: str
    formation_error: float
    robot_starts: Any
    gather: Gather | None
    route: Route
    first_route: Route | None
    certificate: RouteCertificate | None
    alternatives: tuple
    plan_seconds: float

    def to_json(self) -> dict:
        """Plain JSON (schema ``task``)."""
        from .._json import SCHEMA_VERSION, plain

        p = self.plan
        return plain({
            "schema_version": SCHEMA_VERSION, "status": self.status, "reason": self.reason,
            "world": self.world.to_json(), "shape": p.shape.to_json(),
            "robot_count": p.robot_count, "robot_radius": p.robot_radius,
            "robot_positions": p.robot_positions, "normals": p.normals, "verdict": p.verdict,
            "eps_star": p.eps_star, "planar_mode": p.shape.planar_mode,
            "formation_error": self.formation_error, "robot_starts": self.robot_starts,
            "gather": None if self.gather is None else self.gather.to_json(),
            "route": self.route.to_json(),
            "first_route": None if self.first_route is None else self.first_route.to_json(),
            "certificate": None if self.certificate is None else self.certificate.to_json(),
            "alternatives": list(self.alternatives), "plan_seconds": self.plan_seconds,
        })

    def plot(self, ax: Any = None, **kw: Any) -> Any:
        """Top view of the task (delegates to `robocage.viz.world.plot_task`)."""
        from ..viz.world import plot_task

        return plot_task(self, ax=ax, **kw)


def _alternatives(world: World, shape: Any, plan: Any, formation_error: float, route_kw: dict,
                  plan_kw: dict) -> tuple[list, Any, Route | None]:
    from ..planner import plan as make_plan

    out = []
    k = plan.robot_count
    trials = [(f"another formation of {k} robots (alpha 0.5)", dict(robot_count=k, alpha=0.5)),
              (f"another formation of {k} robots (alpha 0.9)", dict(robot_count=k, alpha=0.9))]
    trials += [(f"{k + d} robots", dict(robot_count=k + d)) for d in (1, 2)
               if k + d <= plan_kw.get("max_robots", PAPER.max_robots)]
    for label, kw in trials:
        try:
            alt = make_plan(shape, plan.robot_radius, **{**plan_kw, **kw})
        except NotCageableError as exc:
            out.append({"alternative": label, "found": False, "reason": str(exc)})
            continue
        if alt.verdict != "caged":
            out.append({"alternative": label, "found": False,
                        "reason": f"the formation is not certified ({alt.verdict})"})
            continue
        fp = formation_footprint(alt.shape, alt.robot_positions, alt.robot_radius, formation_error)
        rt = plan_route(world, fp, **route_kw)
        out.append({"alternative": label, "found": rt.found, "robot_count": alt.robot_count,
                    "formation_min_width": fp.min_width, "formation_max_width": fp.max_width,
                    "eps_star": alt.eps_star, "reason": rt.reason})
        if rt.found:
            return out, alt, rt
    return out, None, None


def plan_task(world: World, shape: Any, *, robot_count: int | None = None,  # noqa: PLR0913
              robot_radius: float = PAPER.robot_radius, robot_height: float = PAPER.robot_height,
              formation_error: float = 0.02, standoff: float = 0.3, step: float = 0.05,
              headings: int = 36, rotate: str = "auto", alternatives: bool = True,
              certify: bool = True, spacing: float = 0.1, plan: Any = None,
              route_planner: str = "grid", gather_schedule: str = "parallel") -> TaskPlan:
    """Plan the whole task in ``world`` (module docstring).

    Parameters
    ----------
    world : World
    shape : Shape or str
        The object (parsed by `robocage.shapes.parse_shape`).
    robot_count : int, optional
        k; default the planner's least certified k.
    robot_radius, robot_height : float
        Robot size (m).
    formation_error : float
        Expected formation error (m) of the controller: the footprint is inflated by it and
        the certificate compares eps* with it.
    standoff : float
        Gather standoff (m), see `plan_gather`.
    gather_schedule : {"parallel", "sequential"}
        The robots' approach schedule, see `plan_gather` (``parallel`` falls back to
        ``sequential``; ``TaskPlan.gather.schedule`` says which was used).
    step, headings, rotate :
        Route grid (see `plan_route`); ``step`` is also the gather grid.
    route_planner : str
        ``grid`` or ``ompl`` (see `plan_route`).
    alternatives : bool
        Try other formations and more robots when no route fits.
    certify : bool
        Certify the gather's closing and the route.
    spacing : float
        Largest distance (m) between two certified samples of the route.
    plan : Plan, optional
        A plan to use instead of planning one.
    """
    from ..planner import plan as make_plan
    from ..shapes import parse_shape

    t0 = time.perf_counter()
    shp = parse_shape(shape)
    plan_kw: dict = {}
    pl = plan if plan is not None else make_plan(shp, robot_radius, robot_count=robot_count, **plan_kw)
    route_kw: dict[str, Any] = dict(step=step, headings=headings, rotate=rotate, planner=route_planner)
    fp = formation_footprint(pl.shape, pl.robot_positions, pl.robot_radius, formation_error)
    route = plan_route(world, fp, **route_kw)
    first = None
    alts: list = []
    if not route.found and alternatives:
        alts, alt, alt_route = _alternatives(world, shp, pl, formation_error, route_kw, plan_kw)
        if alt is not None and alt_route is not None:
            first, pl, route = route, alt, alt_route
    starts = world.robot_starts(pl.robot_count, pl.shape, pl.robot_radius)
    gather = plan_gather(world, pl.shape, pl.robot_positions, pl.normals, pl.robot_radius, starts,
                         standoff=standoff, step=step, certify=certify, schedule=gather_schedule)
    cert = None
    if route.found and certify:
        cert = certify_route(world, pl.shape, pl.robot_positions, pl.robot_radius, route.poses,
                             route.footprint, robot_height=robot_height, spacing=spacing)
    if not route.found:
        status = "no-route"
        ps = route.passage
        reason = (f"no route fits: {route.reason}" + (
            f"; the narrowest passage is {ps.width:.3f} m wide at ({ps.where[0]:.2f}, {ps.where[1]:.2f}), "
            f"the formation is {ps.formation_min_width:.3f} m wide at its narrowest "
            f"({ps.formation_max_width:.3f} m at its widest)" if ps is not None else
            "; the start's region does not reach the goal"))
        if not gather.found:
            reason += f"; the gather fails too: {gather.reason}"
    elif not gather.found:
        status, reason = "no-gather", gather.reason
    else:
        status, reason = "planned", ""
    return TaskPlan(world, pl, status, reason, float(formation_error), starts, gather, route, first,
                    cert, tuple(alts), time.perf_counter() - t0)
