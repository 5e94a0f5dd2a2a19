"""Gather: bring the robots from their starts to the caging slots without pushing the object.

The slots are the plan's robot positions placed at the object's start pose. Each slot has a
*standoff* point, ``standoff`` metres out along the slot's outward normal. The gather runs
in two phases:

1. **Approach.** Each robot drives from its start to its standoff point on a
   collision-free path that keeps its disk off the walls and off the object dilated by a
   keep-out gap. Robots are assigned to slots by least total distance (Hungarian). Paths
   are searched on a grid (A*, with obstacles dilated by half a grid diagonal so that grid
   moves are collision-free), shortened by string pulling and every segment checked
   exactly (shapely distances). Two schedules:

   * ``parallel`` (the default): every robot's path also keeps off every other robot's start
     and standoff point where it can (else off their standoff points only, else off the
     walls and the object only). All robots drive at the same speed, each after its own
     delay: prioritised planning in the order of the robots' distance to their standoff
     points, nearest first, each robot taking the least delay (on a ``_DELAY_STEP`` grid,
     up to the last arrival of the robots before it) at which it stays ``2 r + _GAP / 2``
     apart from every robot scheduled before it over the whole gather (waiting at their
     starts, moving, standing at their standoff points), sampled every
     ``_GAP / (4 * speed)`` seconds (two robots close in by at most ``2 * speed * dt``
     between samples, so they never come within ``2 r``). With the first kind of paths,
     waiting for every earlier robot is always such a delay. Every rotation of the order is
     tried and the shortest schedule kept; the whole schedule is checked again on the
     sample grid.
   * ``sequential``, one robot at a time: each path keeps off every other robot where it
     stands (the robots already gathered at their standoff points, the others at their
     starts); the next orders are tried when a robot finds no path. Used when asked for,
     or when the parallel schedule finds no paths (``Gather.schedule`` says which, and
     ``schedule_note`` why).
2. **Close**: all robots move together, straight and at the same speed, from their standoff
   points to their slots. The plan checks this motion at fine steps: the robots stay at least
   ``2 r`` apart, off the walls, and off the object (so it is never touched, let alone pushed,
   before the cage holds). The cage is certified (`robocage.cspace.check_cage`) at
   fractions ``s`` of the close-in; ``closed_at`` is the least sampled ``s`` from which every
   later sample is proven caged, and eps* at the slots is `robocage.cspace.cage_tolerance`.

The object's *displacement margin* is the least gap (m) between a robot and the object over
the whole gather: positive means no contact, so a rigid, quasi-static object is not displaced.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._json import readonly
from ..errors import InvalidParameterError
from ._grid import astar
from .model import World, placed_geometry

__all__ = ["RobotPath", "Gather", "plan_gather", "gather_slots", "gather_positions", "SCHEDULES"]

#: Gap (m) kept between two robots' edges, and between a robot and a wall, on the approach.
_GAP = 0.02
#: Samples of the close-in motion checked for contacts, and fractions certified.
_CLOSE_SAMPLES = 200
_CLOSE_CERTIFY = 11
#: Grid (s) of the parallel schedule's delays.
_DELAY_STEP = 0.1
#: The gather schedules.
SCHEDULES = ("parallel", "sequential")


@dataclass(frozen=True, eq=False)
class RobotPath:
    """One robot's approach.

    Attributes
    ----------
    robot : int
        Index of the robot (its start in the world's start list).
    slot : int
        Index of its slot (the plan's robot position).
    waypoints : ndarray, shape (M, 2)
        Path (m) from the start to the standoff point.
    length : float
        Path length (m).
    start_time, end_time : float
        When the robot moves (s), at the gather speed (it stands at its start before and at
        its standoff point after).
    clearance_walls, clearance_object, clearance_robots : float
        Least gap (m) of its disk to the walls, to the object, to the other robots' disks
        (``sequential``: where they stand while it moves; ``parallel``: over the whole
        schedule, on its sample grid).
    """

    robot: int
    slot: int
    waypoints: np.ndarray
    length: float
    start_time: float
    end_time: float
    clearance_walls: float
    clearance_object: float
    clearance_robots: float

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"robot": self.robot, "slot": self.slot, "waypoints": self.waypoints.tolist(),
                "length": self.length, "start_time": self.start_time, "end_time": self.end_time,
                "clearance_walls": self.clearance_walls, "clearance_object": self.clearance_object,
                "clearance_robots": self.clearance_robots}


@dataclass(frozen=True, eq=False)
class Gather:
    """The gather plan (module docstring).

    Attributes
    ----------
    found : bool
    reason : str
        Why not ("" when found).
    starts, standoffs, slots : ndarray, shape (k, 2)
        Per slot: the assigned robot's start, its standoff point, the slot (m, world).
    paths : tuple of RobotPath
        In the order the robots were scheduled.
    standoff : float
        Standoff distance (m) used.
    close_time : float
        Duration (s) of the close-in.
    gather_time : float
        Total duration (s): the approach (the last arrival) plus the close-in.
    displacement_margin : float
        Least robot-object gap (m) over the gather (approach and close-in); > 0: untouched.
    min_separation : float
        Least gap (m) between two robots' edges over the close-in.
    closed_at : float or None
        Least sampled fraction of the close-in from which the cage is proven (None: never).
    verdict, eps_star, eps_star_capped :
        Certificate of the formation at the slots.
    plan_seconds, certify_seconds : float
    schedule : str
        ``parallel`` or ``sequential`` (module docstring): the schedule used.
    schedule_note : str
        Why the sequential schedule was used when the parallel one was asked for ("" else).
    """

    found: bool
    reason: str
    starts: np.ndarray
    standoffs: np.ndarray
    slots: np.ndarray
    paths: tuple
    standoff: float
    close_time: float
    gather_time: float
    displacement_margin: float | None
    min_separation: float | None
    closed_at: float | None
    verdict: str
    eps_star: float | None
    eps_star_capped: bool
    plan_seconds: float
    certify_seconds: float
    schedule: str = "sequential"
    schedule_note: str = ""

    def positions_at(self, t: Any) -> np.ndarray:
        """Robot centres (m) per slot at plan time(s) ``t`` (s), shape ``(k, 2)`` or ``(T, k, 2)``.

        Approach only (the robots stand at their standoff points after it); see
        `gather_positions`.
        """
        wps = {p.slot: (p.waypoints, p.start_time, p.end_time) for p in self.paths}
        return gather_positions([wps.get(i, (self.standoffs[i:i + 1], 0.0, 0.0))
                                 for i in range(len(self.slots))], t)

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"found": self.found, "reason": self.reason, "starts": self.starts.tolist(),
                "standoffs": self.standoffs.tolist(), "slots": self.slots.tolist(),
                "paths": [p.to_json() for p in self.paths], "standoff": self.standoff,
                "close_time": self.close_time, "gather_time": self.gather_time,
                "displacement_margin": self.displacement_margin,
                "min_separation": self.min_separation, "closed_at": self.closed_at,
                "verdict": self.verdict, "eps_star": self.eps_star,
                "eps_star_capped": self.eps_star_capped, "plan_seconds": self.plan_seconds,
                "certify_seconds": self.certify_seconds, "schedule": self.schedule,
                "schedule_note": self.schedule_note}


def _place(points: np.ndarray, pose: Any) -> np.ndarray:
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    return np.asarray(points, dtype=float) @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def gather_slots(world: World, robot_positions: Any, normals: Any,
                 standoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Slots and standoff points (k, 2) (m, world) of a formation at the object's start pose."""
    pose = world.object_pose
    slots = _place(np.asarray(robot_positions, dtype=float), pose)
    nrm = _place(np.asarray(normals, dtype=float), (0.0, 0.0, pose[2]))
    nrm = nrm / np.hypot(nrm[:, 0], nrm[:, 1])[:, None]
    return slots, slots + standoff * nrm


def gather_positions(paths: Any, t: Any) -> np.ndarray:
    """Positions (m) of robots moving at constant speed along polylines, at time(s) ``t``.

    Parameters
    ----------
    paths : sequence of (waypoints (M, 2), start_time, end_time)
        Each robot stands at ``waypoints[0]`` until ``start_time`` (s), moves along the
        polyline at constant speed and stands at ``waypoints[-1]`` from ``end_time`` on.
    t : float or array_like, shape (T,)

    Returns
    -------
    ndarray, shape (k, 2) or (T, k, 2)
    """
    ts = np.asarray(t, dtype=float)
    tt = ts.reshape(-1)
    out = np.empty((len(tt), len(paths), 2))
    for j, (wp, t0, t1) in enumerate(paths):
        w = np.asarray(wp, dtype=float).reshape(-1, 2)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(w, axis=0).T))])
        if len(w) == 1 or cum[-1] <= 0 or t1 <= t0:
            out[:, j] = np.where((tt >= t1)[:, None], w[-1], w[0])
            continue
        s = np.clip((tt - t0) / (t1 - t0), 0.0, 1.0) * cum[-1]
        out[:, j, 0] = np.interp(s, cum, w[:, 0])
        out[:, j, 1] = np.interp(s, cum, w[:, 1])
    return out.reshape(ts.shape + (len(paths), 2))


def _min_separation(pos: np.ndarray) -> float:
    """Least distance (m) between two robots over samples ``pos`` (T, k, 2)."""
    k = pos.shape[1]
    if k < 2 or len(pos) == 0:
        return math.inf
    ii, jj = np.triu_indices(k, 1)
    return float(np.hypot(*(pos[:, ii] - pos[:, jj]).transpose(2, 0, 1)).min())


def _parallel_schedule(wps: dict, order: list, r: float, speed: float) -> tuple[dict | None, float]:
    """Delays (s) per slot for paths ``wps`` (slot -> (M, 2)) in priority ``order``.

    Returns the delays and the makespan (s), or ``(None, inf)`` when a robot finds no delay
    up to the last arrival of the robots before it (possible only when a path crosses
    another robot's start). See the module docstring.
    """
    need = 2 * r + _GAP / 2
    dt = _GAP / (4 * speed)
    dur = {s: float(np.sum(np.hypot(*np.diff(w, axis=0).T))) / speed for s, w in wps.items()}
    delays: dict = {}
    for slot in order:
        horizon = max((delays[q] + dur[q] for q in delays), default=0.0)
        tau = 0.0
        while delays:
            # the whole time, standing included: a path may cross a waiting robot's start
            t = np.arange(0.0, max(horizon, tau + dur[slot]) + 2 * dt, dt)
            mine = gather_positions([(wps[slot], tau, tau + dur[slot])], t)[:, 0]
            others = gather_positions([(wps[q], tq, tq + dur[q]) for q, tq in delays.items()], t)
            if np.hypot(*(others - mine[:, None]).transpose(2, 0, 1)).min() >= need:
                break
            if tau >= horizon:
                return None, math.inf
            tau = min(horizon, tau + _DELAY_STEP)
        delays[slot] = tau
    return delays, max((delays[q] + dur[q] for q in delays), default=0.0)


def _path_2d(free_geom: Any, start: np.ndarray, goal: np.ndarray, bounds: tuple,
             h: float) -> np.ndarray | None:
    """Grid A* path (M, 2) of a point from start to goal avoiding ``free_geom``.

    ``free_geom`` (shapely) is the dilated obstacles; segments are exactly checked; None when
    there is no path.
    """
    import shapely

    from ._grid import grid_for
    grid = grid_for(bounds, (float(start[0]), float(start[1])), h)
    X, Y = grid.xy()
    inflated = free_geom.buffer(h * math.sqrt(2) / 2 + 1e-6, quad_segs=4)
    shapely.prepare(inflated)
    free = ~shapely.intersects_xy(inflated, X, Y)
    if not free.any():
        return None
    d_goal = np.hypot(X - goal[0], Y - goal[1])
    # goal nodes: free nodes from which the straight segment to the goal is exactly free
    near = free & (d_goal <= 1.5 * h)
    goal_mask = np.zeros_like(free)
    for i, j in zip(*np.nonzero(near)):
        seg = shapely.LineString([(X[i, j], Y[i, j]), tuple(goal)])
        if not seg.intersects(free_geom):
            goal_mask[i, j] = True
    si, sj = grid.node(float(start[0]), float(start[1]))
    if not goal_mask.any() or not (0 <= si < grid.nx and 0 <= sj < grid.ny) or not free[si, sj]:
        return None
    heur = np.where(goal_mask, 0.0, np.maximum(d_goal - 1.5 * h, 0.0))
    path = astar(free[:, :, None], goal_mask, heur, (si, sj, 0), h, 0.0, False)
    if len(path) == 0:
        return None
    pts = np.column_stack([grid.x0 + h * (path // grid.ny), grid.y0 + h * (path % grid.ny)])
    pts = np.vstack([start, pts[1:] if len(pts) > 1 else pts[:0], goal])
    if len(pts) >= 2 and np.hypot(*(pts[1] - pts[0])) < 1e-12:
        pts = pts[1:]
    # string pulling, each shortcut exactly checked
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        k = len(pts) - 1
        while k > i + 1 and shapely.LineString([tuple(pts[i]), tuple(pts[k])]).intersects(free_geom):
            k -= 1
        out.append(pts[k])
        i = k
    res = np.array(out)
    for a, b in zip(res[:-1], res[1:]):
        if shapely.LineString([tuple(a), tuple(b)]).intersects(free_geom):
            return None  # the first move off the start or onto the goal is blocked
    return res


def _plan_sequential(world: World, st: np.ndarray, offs: np.ndarray, robot_of: np.ndarray,  # noqa: PLR0913
                     base_order: list, fixed: Any, walls: Any, obj: Any, r: float, step: float,
                     speed: float) -> tuple[list, float] | str:
    """One robot at a time (module docstring): the paths and the least object gap, or why not."""
    import shapely

    k = len(st)
    reason = "no order of the robots finds every approach path"
    paths: list = []
    for rot in range(k):
        order = base_order[rot:] + base_order[:rot]
        where = {int(robot_of[s]): st[robot_of[s]] for s in range(k)}  # robot -> current position
        paths = []
        failed = False
        for slot in order:
            rb = int(robot_of[slot])
            others = [shapely.Point(p).buffer(2 * r + _GAP, quad_segs=8)
                      for q, p in where.items() if q != rb]
            geom = shapely.union_all([fixed, *others])
            shapely.prepare(geom)
            wp = _path_2d(geom, st[rb], offs[slot], world.bounds, step)
            if wp is None:
                failed = True
                reason = (f"robot {rb} finds no path from {np.round(st[rb], 3).tolist()} to its "
                          f"standoff point {np.round(offs[slot], 3).tolist()}")
                break
            paths.append((rb, int(slot), wp))
            where[rb] = offs[slot]
        if not failed:
            break
    else:
        return reason
    # timing and exact clearances of the approach
    out = []
    tcur = 0.0
    where = {int(robot_of[s]): st[robot_of[s]] for s in range(k)}
    margin = np.inf
    for rb, slot, wp in paths:
        line = shapely.LineString(wp) if len(wp) > 1 else shapely.Point(wp[0])
        length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T))) if len(wp) > 1 else 0.0
        cw = float(line.distance(walls)) - r
        co = float(line.distance(obj)) - r
        others = [np.asarray(p) for q, p in where.items() if q != rb]
        cr = min(float(line.distance(shapely.Point(p))) - 2 * r for p in others) if others else math.inf
        margin = min(margin, co)
        out.append(RobotPath(rb, slot, readonly(wp), length, tcur, tcur + length / speed, cw, co, cr))
        tcur += length / speed
        where[rb] = offs[slot]
    return out, float(margin)


def _plan_parallel(world: World, st: np.ndarray, offs: np.ndarray, robot_of: np.ndarray,  # noqa: PLR0913
                   base_order: list, fixed: Any, walls: Any, obj: Any, r: float, step: float,
                   speed: float) -> tuple[list, float] | str:
    """All robots at once, each after its delay (module docstring), or why not."""
    import shapely

    k = len(st)
    slot_of = np.empty(k, dtype=int)
    slot_of[robot_of] = np.arange(k)
    wps: dict = {}
    for slot in range(k):
        rb = int(robot_of[slot])
        wp = None
        # around the others' starts and standoff points; else around their standoff points only,
        # else around the walls and the object only (then the delays keep it off robots still
        # waiting at their starts or already standing at their standoff points)
        for avoid in ((st, offs), (offs,), ()):
            others = [shapely.Point(pts[slot_of[q]] if pts is offs else pts[q]).buffer(
                2 * r + _GAP, quad_segs=8) for q in range(k) if q != rb for pts in avoid]
            geom = shapely.union_all([fixed, *others])
            shapely.prepare(geom)
            wp = _path_2d(geom, st[rb], offs[slot], world.bounds, step)
            if wp is not None:
                break
        if wp is None:
            return (f"robot {rb} finds no path from {np.round(st[rb], 3).tolist()} to its standoff "
                    f"point {np.round(offs[slot], 3).tolist()}")
        wps[slot] = wp
    best: tuple | None = None
    for rot in range(k):
        order = [int(s) for s in base_order[rot:] + base_order[:rot]]
        delays, span = _parallel_schedule(wps, order, r, speed)
        if delays is not None and (best is None or span < best[2] - 1e-9):
            best = (order, delays, span)
    if best is None:
        return ("no order of delays keeps the robots apart (a path crosses a robot waiting at its "
                "start or standing at its standoff point)")
    order, delays, span = best
    length = {s: float(np.sum(np.hypot(*np.diff(w, axis=0).T))) for s, w in wps.items()}
    # the whole schedule on the sample grid
    t = np.arange(0.0, span + _GAP / (4 * speed), _GAP / (4 * speed))
    spec = [(wps[s], delays[s], delays[s] + length[s] / speed) for s in range(k)]
    pos = gather_positions(spec, t)
    if _min_separation(pos) < 2 * r + _GAP / 2 - 1e-9:
        return "the delays found leave two robots too close"
    out = []
    margin = np.inf
    for slot in order:
        wp = wps[slot]
        line = shapely.LineString(wp) if len(wp) > 1 else shapely.Point(wp[0])
        cw = float(line.distance(walls)) - r
        co = float(line.distance(obj)) - r
        d = np.hypot(*(pos[:, [q for q in range(k) if q != slot]] - pos[:, slot:slot + 1]).transpose(2, 0, 1))
        cr = float(d.min()) - 2 * r if k > 1 else math.inf
        margin = min(margin, co)
        out.append(RobotPath(int(robot_of[slot]), slot, readonly(wp), length[slot], delays[slot],
                             delays[slot] + length[slot] / speed, cw, co, cr))
    return out, float(margin)


def plan_gather(world: World, shape: Any, robot_positions: Any, normals: Any,  # noqa: PLR0913
                robot_radius: float,
                starts: Any, *, standoff: float = 0.3, speed: float = 0.3, close_speed: float = 0.05,
                step: float = 0.05, keep_out: float | None = None, certify: bool = True,
                schedule: str = "parallel") -> Gather:
    """Plan the gather (module docstring).

    Parameters
    ----------
    world : World
    shape : Shape
        The object (object frame); it stands at ``world.object_pose``.
    robot_positions, normals : array_like, shape (k, 2)
        The formation (m) and its outward normals (object frame): ``Plan.robot_positions``,
        ``Plan.normals``.
    robot_radius : float
        Robot radius r (m).
    starts : array_like, shape (k, 2)
        Robot start positions (m, world).
    standoff : float
        Distance (m) of the standoff points out from the slots; halved (down to 2 cm) while
        a standoff point is in a wall or too close to another.
    speed, close_speed : float
        Approach and close-in speeds (m/s).
    step : float
        Grid step (m) of the approach search.
    keep_out : float, optional
        Least gap (m) between a robot and the object on the approach; default
        ``standoff / 2``.
    certify : bool
        Certify the cage as it closes (``check_cage`` at fractions of the close-in and
        ``cage_tolerance`` at the slots).
    schedule : {"parallel", "sequential"}
        The approach schedule (module docstring); ``parallel`` falls back to
        ``sequential`` when it finds no paths.

    Returns
    -------
    Gather
    """
    import shapely
    from scipy.optimize import linear_sum_assignment

    t0 = time.perf_counter()
    r = float(robot_radius)
    pos = np.asarray(robot_positions, dtype=float).reshape(-1, 2)
    k = len(pos)
    st = np.asarray(starts, dtype=float).reshape(-1, 2)
    if len(st) != k:
        raise InvalidParameterError(f"gather needs {k} starts, got {len(st)}")
    if schedule not in SCHEDULES:
        raise InvalidParameterError(f"gather schedule must be one of {', '.join(SCHEDULES)}, "
                                    f"got {schedule!r}")
    for name, v in (("standoff", standoff), ("speed", speed), ("close_speed", close_speed), ("step", step)):
        if not (v > 0 and math.isfinite(v)):
            raise InvalidParameterError(f"gather {name} must be > 0, got {v!r}")
    obj = placed_geometry(shape, world.object_pose)
    walls = world.blocked
    empty = np.zeros((0, 2))

    def fail(reason: str, slots=empty, offs=empty, starts_=empty) -> Gather:
        return Gather(False, reason, readonly(starts_), readonly(offs), readonly(slots), (), standoff,
                      0.0, 0.0, None, None, None, "uncertain", None, False, time.perf_counter() - t0, 0.0)

    # standoff points: off the walls and apart
    d = float(standoff)
    while True:
        slots, offs = gather_slots(world, pos, normals, d)
        ok = all(walls.distance(shapely.Point(p)) >= r + _GAP for p in offs)
        dd = np.hypot(*(offs[:, None, :] - offs[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(dd, np.inf)
        ok = ok and dd.min() >= 2 * r + _GAP
        if ok or d <= 0.02:
            break
        d = max(0.02, d / 2)
    if not ok:
        return fail("no standoff points off the walls: the object stands too close to a wall "
                    "for its robots to gather", slots, offs)
    if any(walls.distance(shapely.Point(p)) < r for p in slots):
        return fail("a caging slot overlaps a wall: the cage cannot be formed at the start pose",
                    slots, offs)
    ko = d / 2 if keep_out is None else float(keep_out)
    obj_gap = np.array([obj.distance(shapely.Point(p)) - r for p in offs])
    ko = min(ko, float(obj_gap.min()) - 1e-3)
    if ko <= 0:
        return fail("a standoff point touches the object", slots, offs)

    cost = np.hypot(*(st[:, None, :] - offs[None, :, :]).transpose(2, 0, 1))
    rows, cols = linear_sum_assignment(cost)
    robot_of = np.empty(k, dtype=int)
    robot_of[cols] = rows  # slot -> robot
    base_order = list(np.argsort(cost[rows, cols], kind="stable"))  # slots, nearest first
    walls_r = walls.buffer(r + _GAP, quad_segs=8)
    obj_r = obj.buffer(r + ko, quad_segs=16)
    fixed = shapely.union_all([walls_r, obj_r])
    out: list = []
    margin = np.inf
    used, note = "sequential", ""
    if schedule == "parallel":
        par = _plan_parallel(world, st, offs, robot_of, base_order, fixed, walls, obj, r, step, speed)
        if isinstance(par, str):
            note = f"parallel schedule: {par}; sequential used"
        else:
            out, margin = par
            used = "parallel"
    if used == "sequential":
        seq = _plan_sequential(world, st, offs, robot_of, base_order, fixed, walls, obj, r, step,
                               speed)
        if isinstance(seq, str):
            return fail(seq, slots, offs, st[robot_of])
        out, margin = seq
    tcur = max((p.end_time for p in out), default=0.0)

    # close-in: all together, straight, same speed
    s = np.linspace(0.0, 1.0, _CLOSE_SAMPLES + 1)
    traj = offs[None, :, :] + s[:, None, None] * (slots - offs)[None, :, :]  # (S, k, 2)
    pts = shapely.points(traj.reshape(-1, 2))
    gap_obj = (shapely.distance(pts, obj).reshape(len(s), k) - r)
    gap_wall = (shapely.distance(pts, walls).reshape(len(s), k) - r)
    dd = np.hypot(*(traj[:, :, None, :] - traj[:, None, :, :]).transpose(3, 0, 1, 2))
    iu = np.triu_indices(k, 1)
    sep = float(dd[:, iu[0], iu[1]].min()) - 2 * r
    margin = float(min(margin, gap_obj.min()))
    close_time = float(np.max(np.hypot(*(slots - offs).T))) / close_speed
    plan_s = time.perf_counter() - t0
    if gap_wall.min() < 0 or sep < 0 or margin <= 0:
        why = ("a robot touches a wall" if gap_wall.min() < 0 else
               "two robots touch" if sep < 0 else "a robot touches the object")
        return Gather(False, f"the close-in fails: {why}", readonly(st[robot_of]),
                      readonly(offs), readonly(slots), tuple(out), d, close_time,
                      tcur + close_time, margin, sep, None, "uncertain", None, False, plan_s,
                      0.0, used, note)
    verdict, eps, capped, closed_at = "uncertain", None, False, None
    t1 = time.perf_counter()
    if certify:
        from ..cspace import cage_tolerance, check_cage

        fr = np.linspace(0.0, 1.0, _CLOSE_CERTIFY)
        caged = []
        for f in fr:
            c = offs + f * (slots - offs)
            res = check_cage(shape, c, r, world.object_pose, find_escape=False)
            caged.append(str(res.verdict) == "caged")
        closed_at = None
        for q in range(len(fr) - 1, -1, -1):
            if not caged[q]:
                break
            closed_at = float(fr[q])
        tol = cage_tolerance(shape, slots, r, world.object_pose)
        verdict = str(tol.verdict_at_zero)
        eps = float(tol.eps_star) if verdict == "caged" else None
        capped = bool(tol.eps_star_capped)
    cert_s = time.perf_counter() - t1
    return Gather(True, "", readonly(st[robot_of]), readonly(offs), readonly(slots), tuple(out),
                  d, close_time, tcur + close_time, margin, sep, closed_at, verdict, eps, capped,
                  plan_s, cert_s, used, note)
