"""A route in SE(2) for the caged formation's footprint, and the narrowest passage.

The footprint (`formation_footprint`) is the convex hull of the object and the robot
disks, each inflated by the formation error the controller is expected to have; it moves
rigidly with the object pose ``(x, y, theta)``. The route is searched on a grid of object
positions (step ``h``, aligned with the start) times ``headings`` equally spaced headings
from the start heading, by A*, on a configuration space that is *sound*:

* a node at heading ``theta_j`` is free only if the footprint swept over every heading of
  ``[theta_j - dtheta/2, theta_j + dtheta/2]`` (contained in the convex hull of the two end
  footprints dilated by the sagitta ``R (1 - cos(dtheta / 2))``, ``R`` the footprint's
  radius) stays off the walls, obstacles and the floor's edge with a margin ``h sqrt(2) / 2``;
* so a move to a neighbouring node (a translation of at most ``h sqrt 2``) or to a
  neighbouring heading at the same node never touches them (every intermediate pose is
  within ``h sqrt(2) / 2`` of a free node, or within the swept set of one).

The obstacle set at one heading is the union of ``O_i (+) (-P)`` over convex pieces ``O_i``
of the walls (triangulated when not convex), exact for convex sets; nodes are marked by the
mitred offset of that polygon, a superset of its ``delta`` neighbourhood. With
``rotate="auto"`` the route first keeps the start heading (one heading, the exact footprint),
and rotates only when no such route exists. The found path is shortened by string pulling
along runs of one heading, each new segment checked exactly (the swept hull against the
walls), and every segment of the result is checked again the same way.

When no route exists, `narrowest_passage` finds the bottleneck of the widest way from
the start to the goal (the largest disk clearance over all paths of the object's reference
point) and reports where it is and its width, to compare with the formation's width.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._json import readonly
from ..errors import InvalidParameterError, WorldError
from ._grid import Grid, astar, convex_hull_points, grid_for, minkowski_diff, raster_blocked
from .model import World

__all__ = ["Footprint", "Passage", "Route", "formation_footprint", "plan_route",
           "narrowest_passage", "sample_route", "footprint_at"]

#: Sides of the circumscribed polygon of a robot disk in the footprint.
_DISK_SIDES = 24
#: Numeric margin (m) added to every clearance test of the route.
_MARGIN = 1e-6
#: Largest number of grid states of a route search.
_MAX_STATES = 30_000_000


@dataclass(frozen=True, eq=False)
class Footprint:
    """The caged formation's footprint in the object frame.

    Attributes
    ----------
    hull : ndarray, shape (M, 2)
        Counter-clockwise convex polygon (m, object frame) containing the object and every
        robot disk inflated by ``formation_error``.
    radius : float
        Largest distance (m) from the object-frame origin to the hull.
    formation_error : float
        The inflation (m).
    min_width, max_width : float
        The hull's least and greatest width (m) over all directions.
    """

    hull: np.ndarray
    radius: float
    formation_error: float
    min_width: float
    max_width: float

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"hull": self.hull.tolist(), "radius": self.radius,
                "formation_error": self.formation_error, "min_width": self.min_width,
                "max_width": self.max_width}


def _widths(hull: np.ndarray) -> tuple[float, float]:
    from ._grid import halfplanes

    n, _ = halfplanes(hull)
    proj = hull @ n.T
    ext = proj.max(axis=0) - proj.min(axis=0)
    d = hull[:, None, :] - hull[None, :, :]
    return float(ext.min()), float(np.hypot(d[..., 0], d[..., 1]).max())


def formation_footprint(shape: Any, robot_positions: Any, robot_radius: float,
                        formation_error: float = 0.0) -> Footprint:
    """Return the footprint of the object and its robots (module docstring).

    Parameters
    ----------
    shape : Shape
        The object (object frame).
    robot_positions : array_like, shape (k, 2)
        Robot centres (m, object frame), e.g. ``Plan.robot_positions``.
    robot_radius : float
        Robot radius (m).
    formation_error : float
        Expected formation error (m): every robot and the object are inflated by it.
    """
    import shapely

    pos = np.asarray(robot_positions, dtype=float).reshape(-1, 2)
    r = float(robot_radius)
    e = float(formation_error)
    if not (r >= 0 and e >= 0 and math.isfinite(r) and math.isfinite(e)):
        raise InvalidParameterError("robot radius and formation error must be finite and >= 0")
    ang = 2 * math.pi * np.arange(_DISK_SIDES) / _DISK_SIDES
    unit = np.column_stack([np.cos(ang), np.sin(ang)]) / math.cos(math.pi / _DISK_SIDES)
    from ..shapes import Disk

    if isinstance(shape, Disk):  # circumscribed polygon of the grown disk
        pts = [np.asarray(shape.center, dtype=float) + unit * (shape.radius + e)]
    else:  # the hull grown by e with mitred corners contains the grown object
        hull = shape.to_shapely().convex_hull
        grown = hull.buffer(e, join_style="mitre") if e > 0 else hull
        pts = [np.asarray(shapely.get_coordinates(grown))]
    pts += [p + unit * (r + e) for p in pos]
    hull = convex_hull_points(np.concatenate(pts))
    rad = float(np.hypot(hull[:, 0], hull[:, 1]).max())
    wmin, wmax = _widths(hull)
    return Footprint(readonly(hull), rad, e, wmin, wmax)


def footprint_at(fp: Footprint | np.ndarray, pose: Any) -> np.ndarray:
    """Return the footprint hull (M, 2) placed at ``pose`` (m, world frame)."""
    hull = fp.hull if isinstance(fp, Footprint) else np.asarray(fp, dtype=float)
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    return hull @ np.array([[c, s], [-s, c]]) + np.array([x, y])


@dataclass(frozen=True, eq=False)
class Passage:
    """The bottleneck of the widest way from the start to the goal.

    Attributes
    ----------
    where : tuple of float
        Position (m) of the bottleneck (a grid node on the widest way).
    width : float
        Its width (m): twice the clearance of the widest way there (within one grid step).
    formation_min_width, formation_max_width : float
        The footprint's least and greatest width (m).
    """

    where: tuple[float, float]
    width: float
    formation_min_width: float
    formation_max_width: float

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"where": list(self.where), "width": self.width,
                "formation_min_width": self.formation_min_width,
                "formation_max_width": self.formation_max_width}


@dataclass(frozen=True, eq=False)
class Route:
    """A route of the object pose from the start to the goal region.

    Attributes
    ----------
    found : bool
    poses : ndarray, shape (M, 3)
        Waypoints ``(x, y, theta)`` (m, m, rad); the pose moves linearly between them. With
        the grid planner consecutive waypoints differ either in position (a straight
        translation at a fixed heading) or in heading (a turn in place about the object-frame
        origin), never both; OMPL's may do both. Empty when not found.
    length : float
        Length (m) of the translations.
    rotation : float
        Total turning (rad).
    heading : str
        ``kept`` (the start heading throughout) or ``rotated``.
    step, headings : float, int
        Grid step (m) and number of headings of the search.
    footprint : Footprint
    min_wall_clearance : float or None
        Least distance (m) between the swept footprint and the walls, obstacles or floor edge.
    passage : Passage or None
        When not found: the narrowest passage.
    reason : str
        Why no route was found ("" when found).
    plan_seconds : float
    """

    found: bool
    poses: np.ndarray
    length: float
    rotation: float
    heading: str
    step: float
    headings: int
    footprint: Footprint
    min_wall_clearance: float | None
    passage: Passage | None
    reason: str
    plan_seconds: float
    tried: tuple = field(default=())

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"found": self.found, "poses": self.poses.tolist(), "length": self.length,
                "rotation": self.rotation, "heading": self.heading, "step": self.step,
                "headings": self.headings, "footprint": self.footprint.to_json(),
                "min_wall_clearance": self.min_wall_clearance,
                "passage": None if self.passage is None else self.passage.to_json(),
                "reason": self.reason, "tried": list(self.tried), "plan_seconds": self.plan_seconds}


# configuration space ----------------------------------------------------------------------
def _convex_pieces(world: World, pad: float) -> list[np.ndarray]:
    import shapely

    out = []
    for s in world.solids:
        g = shapely.Polygon(s.polygon)
        if abs(g.convex_hull.area - g.area) <= 1e-9 * max(g.area, 1.0):
            out.append(np.asarray(s.polygon, dtype=float))
        else:
            tris = shapely.constrained_delaunay_triangles(g)
            for t in shapely.get_parts(tris):
                out.append(np.asarray(t.exterior.coords)[:-1])
    xmin, ymin, xmax, ymax = world.bounds
    P = pad
    for bx in ((xmin - P, ymin - P, xmin, ymax + P), (xmax, ymin - P, xmax + P, ymax + P),
               (xmin - P, ymin - P, xmax + P, ymin), (xmin - P, ymax, xmax + P, ymax + P)):
        x0, y0, x1, y1 = bx
        out.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    return out


def _goal_and_heuristic(world: World, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    import shapely

    X, Y = grid.xy()
    goal = shapely.contains_xy(world.goal_geometry, X, Y) | shapely.intersects_xy(world.goal_geometry, X, Y)
    pts = shapely.points(X.ravel(), Y.ravel())
    heur = shapely.distance(pts, world.goal_geometry).reshape(X.shape)
    return goal, np.where(goal, 0.0, heur)


def _blocked(grid: Grid, hull: np.ndarray, theta0: float, nt: int,
             pieces: list[np.ndarray]) -> np.ndarray:
    """free[nx, ny, nt] of the sound configuration space (module docstring)."""
    R = float(np.hypot(hull[:, 0], hull[:, 1]).max())
    blocked = np.zeros((grid.nx, grid.ny, nt), dtype=bool)
    base = grid.h * math.sqrt(2) / 2 + _MARGIN
    dth = 2 * math.pi / nt
    for t in range(nt):
        th = theta0 + t * dth
        if nt == 1:
            P = footprint_at(hull, (0, 0, th))
            delta = base
        else:
            P = convex_hull_points(np.concatenate([footprint_at(hull, (0, 0, th - dth / 2)),
                                                   footprint_at(hull, (0, 0, th + dth / 2))]))
            delta = base + R * (1 - math.cos(dth / 2))
        for piece in pieces:
            raster_blocked(blocked[:, :, t], grid.x0, grid.y0, grid.h, minkowski_diff(piece, P), delta)
    return ~blocked


# exact checks -----------------------------------------------------------------------------
def _swept(hull: np.ndarray, a: Any, b: Any) -> Any:
    """Shapely polygon containing the footprint over the move from pose a to pose b.

    The pose moves linearly in ``(x, y, theta)``. A translation sweeps the hull of the two end
    footprints exactly. With a turn, the move is split into steps of at most 15 degrees; a
    footprint point ``v`` follows ``p(t) + Rot(theta(t)) v`` with ``p`` and ``theta`` linear, so it
    stays within ``|v| sqrt(2) dtheta^2 / 8`` (linear interpolation error; the sagitta
    ``|v| (1 - cos(dtheta / 2))`` for a turn in place) of the chord between its end positions,
    which lies in the hull of the step's end footprints: each step's hull is grown by that.
    """
    import shapely

    if abs(a[2] - b[2]) < 1e-12:
        return shapely.Polygon(convex_hull_points(np.concatenate([footprint_at(hull, a),
                                                                  footprint_at(hull, b)])))
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dth = abs(b[2] - a[2])
    n = max(1, int(math.ceil(dth / (math.pi / 12))))
    R = float(np.hypot(hull[:, 0], hull[:, 1]).max())
    step = dth / n
    moves = np.hypot(a[0] - b[0], a[1] - b[1]) > 1e-12
    grow = R * (math.sqrt(2) * step * step / 8 if moves else 1 - math.cos(step / 2)) + _MARGIN
    parts = []
    for q in range(n):
        pa = a + (b - a) * q / n
        pb = a + (b - a) * (q + 1) / n
        h2 = convex_hull_points(np.concatenate([footprint_at(hull, pa), footprint_at(hull, pb)]))
        parts.append(shapely.Polygon(h2).buffer(grow, join_style="mitre"))
    return shapely.union_all(parts)


def _segment_clearance(world: World, hull: np.ndarray, a: Any, b: Any) -> float:
    g = _swept(hull, a, b)
    if g.intersects(world.blocked):
        return -1.0
    return float(g.distance(world.blocked))


def _pull(world: World, hull: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Shorten by string pulling along runs of one heading (each shortcut checked exactly)."""
    out = [poses[0]]
    i = 0
    n = len(poses)
    while i < n - 1:
        j = i + 1
        if abs(poses[j][2] - poses[i][2]) < 1e-12:
            # farthest k in the same-heading run visible from i
            k_end = j
            while k_end + 1 < n and abs(poses[k_end + 1][2] - poses[i][2]) < 1e-12:
                k_end += 1
            k = k_end
            while k > j and _segment_clearance(world, hull, poses[i], poses[k]) < 0:
                k -= 1
            j = k
        out.append(poses[j])
        i = j
    return np.array(out)


def _merge(poses: np.ndarray) -> np.ndarray:
    """Drop waypoints inside straight runs and inside turns in place."""
    if len(poses) <= 2:
        return poses
    out = [poses[0]]
    for q in range(1, len(poses) - 1):
        a, b, c = out[-1], poses[q], poses[q + 1]
        rot_ab = abs(b[2] - a[2]) > 1e-12
        rot_bc = abs(c[2] - b[2]) > 1e-12
        if rot_ab and rot_bc:
            continue  # one turn
        if not rot_ab and not rot_bc:
            d1 = b[:2] - a[:2]
            d2 = c[:2] - b[:2]
            if abs(d1[0] * d2[1] - d1[1] * d2[0]) < 1e-12 and d1 @ d2 > 0:
                continue  # collinear
        out.append(b)
    out.append(poses[-1])
    return np.array(out)


# the planner ------------------------------------------------------------------------------
def _search(world: World, fp: Footprint, start: tuple, nt: int, h: float,
            rot_weight: float) -> tuple[np.ndarray | None, str]:
    grid = grid_for(world.bounds, (start[0], start[1]), h)
    if grid.nx * grid.ny * nt > _MAX_STATES:
        raise WorldError(f"world {world.name}: the route grid would have {grid.nx * grid.ny * nt} "
                         f"states (limit {_MAX_STATES}); use a coarser step")
    pieces = _convex_pieces(world, fp.radius + 1.0)
    free = _blocked(grid, fp.hull, start[2], nt, pieces)
    goal, heur = _goal_and_heuristic(world, grid)
    si, sj = grid.node(start[0], start[1])
    if not (0 <= si < grid.nx and 0 <= sj < grid.ny) or not free[si, sj, 0]:
        return None, "the formation does not fit at the start pose with the grid's margins"
    if not np.any(goal & free.any(axis=2)):
        return None, "the formation fits nowhere in the goal region"
    dth = 2 * math.pi / nt
    path = astar(free, goal, heur, (si, sj, 0), h, rot_weight * fp.radius * dth, nt > 1)
    if len(path) == 0:
        return None, "no route on the grid"
    t = path % nt
    ij = path // nt
    jj = ij % grid.ny
    ii = ij // grid.ny
    th = start[2] + dth * t.astype(float)
    # unwrap headings so that consecutive turns are by +-dth
    steps = np.diff(t)
    steps = np.where(steps > nt // 2, steps - nt, np.where(steps < -(nt // 2), steps + nt, steps))
    th = start[2] + dth * np.concatenate([[0], np.cumsum(steps)]).astype(float)
    poses = np.column_stack([grid.x0 + grid.h * ii, grid.y0 + grid.h * jj, th])
    poses[0] = start
    return poses, ""


def plan_route(world: World, footprint: Footprint, *, step: float = 0.05,  # noqa: PLR0913
               headings: int = 36, rotate: str = "auto", rot_weight: float = 1.0,
               planner: str = "grid", seed: int = 0, time_limit: float = 2.0) -> Route:
    """Plan the object's route from ``world.object_pose`` to the goal region.

    Parameters
    ----------
    world : World
    footprint : Footprint
        The caged formation's footprint (`formation_footprint`).
    step : float
        Grid step (m) of object positions.
    headings : int
        Headings of the search when the formation turns (``2 pi / headings`` apart).
    rotate : str
        ``auto`` (keep the start heading when a route exists, else turn), ``never`` or
        ``always`` (search with turns from the start).
    rot_weight : float
        Cost of turning by ``dtheta`` is ``rot_weight * radius * dtheta`` (the arc length of
        the footprint's farthest point), against the length of translations.
    planner : str
        ``grid`` (the default, module docstring) or ``ompl``: OMPL's RRTConnect in SE(2) with
        its path simplifier (``seed``, ``time_limit`` s); every motion OMPL tries is checked
        by the exact swept footprint (a ``MotionValidator``), and the result's segments (which
        may move and turn at once) are checked again as the grid's are. OMPL cannot prove
        that no route exists: its failure says so.

    Returns
    -------
    Route
        ``found = False`` with the narrowest passage when no route exists on the grid.
    """
    t0 = time.perf_counter()
    if not (step > 0 and math.isfinite(step)):
        raise InvalidParameterError(f"route step must be > 0, got {step!r}")
    if int(headings) < 4:
        raise InvalidParameterError(f"route headings must be >= 4, got {headings!r}")
    if rotate not in ("auto", "never", "always"):
        raise InvalidParameterError(f"rotate must be auto, never or always, got {rotate!r}")
    if planner not in ("grid", "ompl"):
        raise InvalidParameterError(f"route planner must be grid or ompl, got {planner!r}")
    start = tuple(float(v) for v in world.object_pose)
    if planner == "ompl":
        return _ompl_route(world, footprint, start, rotate, seed, time_limit, step, t0)
    tried = []
    poses = None
    reason = ""
    nt_used = 1
    for nt in ((1,) if rotate == "never" else (int(headings),) if rotate == "always"
               else (1, int(headings))):
        poses, reason = _search(world, footprint, start, nt, step, rot_weight)
        tried.append({"headings": nt, "found": poses is not None, "reason": reason})
        nt_used = nt
        if poses is not None:
            break
    if poses is None:
        passage = narrowest_passage(world, footprint, step=step)
        return Route(False, readonly(np.zeros((0, 3))), 0.0, 0.0, "kept", step, nt_used, footprint,
                     None, passage, reason, time.perf_counter() - t0, tuple(tried))
    poses = _merge(_pull(world, footprint.hull, _merge(poses)))
    clear = min(_segment_clearance(world, footprint.hull, poses[q], poses[q + 1])
                for q in range(len(poses) - 1)) if len(poses) > 1 else float(
        world.blocked.distance(__import__("shapely").Polygon(footprint_at(footprint, poses[0]))))
    if clear < 0:
        raise WorldError("internal: a route segment failed its exact check")
    d = np.diff(poses, axis=0)
    length = float(np.sum(np.hypot(d[:, 0], d[:, 1])))
    rotation = float(np.sum(np.abs(d[:, 2])))
    return Route(True, readonly(poses), length, rotation, "rotated" if rotation > 1e-12 else "kept",
                 step, nt_used, footprint, clear, None, "", time.perf_counter() - t0, tuple(tried))


def _ompl_route(world: World, fp: Footprint, start: tuple, rotate: str, seed: int,  # noqa: PLR0913
                time_limit: float, step: float, t0: float) -> Route:
    """`plan_route` by OMPL (`robocage.world._ompl`), its path checked again exactly."""
    import shapely

    from ._ompl import ompl_route

    blocked = world.blocked

    def pose_free(x: float, y: float, th: float) -> bool:
        return not blocked.intersects(shapely.Polygon(footprint_at(fp, (x, y, th))))

    def motion_free(a: np.ndarray, b: np.ndarray) -> bool:
        return not _swept(fp.hull, a, b).intersects(blocked)

    poses, reason = ompl_route(world, start, rotate, seed, time_limit, pose_free, motion_free)
    tried = ({"planner": "ompl", "found": poses is not None, "reason": reason},)
    if poses is not None:
        clear = min(_segment_clearance(world, fp.hull, poses[q], poses[q + 1])
                    for q in range(len(poses) - 1))
        if clear < 0:
            poses, reason = None, "OMPL's path failed the exact sweep check"
    if poses is None:
        return Route(False, readonly(np.zeros((0, 3))), 0.0, 0.0, "kept", step, 0, fp, None,
                     narrowest_passage(world, fp, step=step), reason, time.perf_counter() - t0,
                     tried)
    d = np.diff(poses, axis=0)
    rotation = float(np.sum(np.abs(d[:, 2])))
    return Route(True, readonly(poses), float(np.sum(np.hypot(d[:, 0], d[:, 1]))), rotation,
                 "rotated" if rotation > 1e-12 else "kept", step, 0, fp, clear, None, "",
                 time.perf_counter() - t0, tried)


def sample_route(poses: Any, spacing: float = 0.05, angle: float = 0.05) -> np.ndarray:
    """Poses (N, 3) along a route at most ``spacing`` m and ``angle`` rad apart (ends included)."""
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(p) < 2:
        return p.copy()
    out = [p[0]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, int(math.ceil(max(np.hypot(*(b[:2] - a[:2])) / spacing, abs(b[2] - a[2]) / angle))))
        s = (np.arange(1, n + 1) / n)[:, None]
        out.extend(a + s * (b - a))
    return np.array(out)


def narrowest_passage(world: World, footprint: Footprint, *, step: float = 0.05) -> Passage | None:
    """Find the bottleneck of the widest way of the object's reference point to the goal.

    Over all grid paths of the reference point from the start to the goal region (8-connected
    nodes), the one whose least clearance to the walls, obstacles and floor edge is largest;
    its least clearance times two is the width. Nodes within the footprint's radius of the
    start (where the formation already stands) do not count. None when even that way is
    blocked (the start's region does not reach the goal).
    """
    import shapely
    from scipy import ndimage

    start = world.object_pose
    grid = grid_for(world.bounds, (start[0], start[1]), step)
    X, Y = grid.xy()
    clear = shapely.distance(shapely.points(X.ravel(), Y.ravel()), world.blocked).reshape(X.shape)
    clear = np.where(shapely.intersects_xy(world.blocked, X, Y), 0.0, clear)
    goal, heur = _goal_and_heuristic(world, grid)
    near = np.hypot(X - start[0], Y - start[1]) <= footprint.radius
    eff = np.where(near | goal, np.inf, clear)
    eff = np.where(clear <= 0, 0.0, eff)
    si, sj = grid.node(start[0], start[1])
    struct = np.ones((3, 3), dtype=bool)
    values = np.unique(eff[np.isfinite(eff) & (eff > 0)])

    def connects(t: float) -> bool:
        lab, _ = ndimage.label(eff >= t, structure=struct)
        s = lab[si, sj]
        return bool(s > 0 and np.any(lab[goal] == s))

    if len(values) == 0 or not connects(values[0]):
        return None
    lo, hi = 0, len(values) - 1
    if connects(values[hi]):
        lo = hi
    while hi - lo > 1:  # values[lo] connects, values[hi] does not
        mid = (lo + hi) // 2
        if connects(values[mid]):
            lo = mid
        else:
            hi = mid
    tstar = float(values[lo])
    free = (eff >= tstar)[:, :, None]
    path = astar(free, goal, heur, (si, sj, 0), step, 0.0, False)
    ii = path // grid.ny
    jj = path % grid.ny
    c = eff[ii, jj]
    q = int(np.argmin(c))
    where = (float(grid.x0 + step * ii[q]), float(grid.y0 + step * jj[q]))
    return Passage(where, 2 * float(clear[ii[q], jj[q]]), footprint.min_width, footprint.max_width)
