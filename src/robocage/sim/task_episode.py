"""Simulate the whole task of a `robocage.world.TaskPlan`: gather, close the cage, carry.

The references come from the task plan:

* **gather**: each robot follows its approach path at the plan's speed from the plan's
  start time (all at once after their delays with the ``parallel`` schedule, one at a time
  with the ``sequential`` one), waits at its standoff point, then all close in together to
  their slots; after a settling second the carry starts;
* **carry**: the object pose moves along the route (translations at ``speed``, turns in
  place at ``speed / R`` with ``R`` the footprint's radius, so its outermost point moves at
  ``speed``) and each robot's slot is the plan's robot position at that pose.

Each robot runs its own sampled controller (own period and clock phase, own noise), as in
`robocage.sim.control`: at each of its ticks it commands the constant velocity that
reaches its target one period later (bounded by ``max_speed``) and holds it. ``virtual``:
the target is its reference slot one period ahead plus a Gaussian control error.
``leader`` (the paper's scheme, during the carry): one robot (the first in the formation)
tracks its reference slot; each follower reads the leader's measured position (noise
``noise``) and aims at its offset from it, turned by the route's heading, with no
feed-forward, so it lags the moving leader by about speed x period.

Outcomes (the first that happens): ``delivered`` (the object frame's origin in the goal
region during the carry), ``escaped`` (planar: the object's origin leaves the robots'
convex hull after the cage closed; vertical: the object rises above the robots),
``robot-wall collision`` (a robot body in contact with a wall or obstacle deeper than 1 mm),
``tipped`` (the object tilts beyond 0.6 rad), ``jammed`` (the object moves less than 2 cm in
5 s of the carry while its reference moves, or is not delivered 10 s after the reference
ended), ``timeout``.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ._mj import mujoco
from .result import rigid_fit_residuals
from .task_result import TASK_OUTCOMES, TaskEpisodeConfig, TaskEpisodeResult
from .world_scene import WorldScene, build_world_scene

__all__ = ["TASK_OUTCOMES", "TaskEpisodeConfig", "TaskEpisodeResult", "TaskSim", "run_task_episode"]

#: Sampling interval (s) of the monitor and the recorded series.
_SAMPLE = 0.05
_SETTLE = 1.0
_TIP = 0.6
_JAM_WINDOW = 5.0
_JAM_MOVE = 0.02
_END_GRACE = 10.0


def _polyline_at(wp: np.ndarray, s: float) -> np.ndarray:
    d = np.hypot(*np.diff(wp, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(d)])
    if s <= 0 or len(wp) == 1:
        return wp[0]
    if s >= cum[-1]:
        return wp[-1]
    i = int(np.searchsorted(cum, s, side="right")) - 1
    f = (s - cum[i]) / max(d[i], 1e-12)
    return wp[i] + f * (wp[i + 1] - wp[i])


def _polyline_xy(wp: list, d: list, cum: list, s: float) -> tuple[float, float]:
    """`_polyline_at` on float lists (``d``, ``cum``: segment lengths, cumulated from 0)."""
    if s <= 0 or len(wp) == 1:
        return wp[0]
    if s >= cum[-1]:
        return wp[-1]
    i = bisect.bisect_right(cum, s) - 1
    f = (s - cum[i]) / max(d[i], 1e-12)
    (x0, y0), (x1, y1) = wp[i], wp[i + 1]
    return x0 + f * (x1 - x0), y0 + f * (y1 - y0)


class _References:
    """Reference slot of every robot at time t (module docstring).

    `slot_xy` and `pose_xyt` are the per-tick forms (Python floats, no array allocation);
    `slot`, `pose` and `carry_slots` return arrays. Both give the same numbers.
    """

    def __init__(self, task: Any, speed: float) -> None:
        g = task.gather
        self.k = len(g.slots)
        self.slots = np.asarray(g.slots)
        self.offs = np.asarray(g.standoffs)
        self.starts = np.asarray(g.starts)
        self.paths = {p.slot: p for p in g.paths}
        self.gather_speed = max((p.length / max(p.end_time - p.start_time, 1e-12) for p in g.paths
                                 if p.end_time > p.start_time), default=0.3)
        self.t_close0 = max((p.end_time for p in g.paths), default=0.0)
        self.t_close1 = self.t_close0 + g.close_time
        self.t_carry = self.t_close1 + _SETTLE
        self.pos = np.asarray(task.plan.robot_positions, dtype=float)
        route = task.route.poses
        R = task.route.footprint.radius
        seg = []
        for a, b in zip(route[:-1], route[1:]):
            dur = max(math.hypot(*(b[:2] - a[:2])), abs(b[2] - a[2]) * R) / speed
            seg.append(dur)
        self.route = np.asarray(route)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.t_end = self.t_carry + float(self.cum[-1])
        # the same data as Python floats for the per-tick forms
        self._route = [tuple(r) for r in self.route.tolist()]
        self._cum = self.cum.tolist()
        self._slots = [tuple(v) for v in self.slots.tolist()]
        self._pos = [tuple(v) for v in self.pos.tolist()]
        self._offs = [tuple(v) for v in self.offs.tolist()]
        self._paths: dict[int, tuple[float, list, list, list]] = {}
        for i, p in self.paths.items():
            wp = np.asarray(p.waypoints, dtype=float)
            d = np.hypot(*np.diff(wp, axis=0).T)
            cum = np.concatenate([[0.0], np.cumsum(d)])
            self._paths[i] = (float(p.start_time), [tuple(v) for v in wp.tolist()], d.tolist(),
                              cum.tolist())

    def pose(self, t: float) -> np.ndarray:
        return np.array(self.pose_xyt(t))

    def pose_xyt(self, t: float) -> tuple[float, float, float]:
        """Return the reference object pose ``(x, y, theta)`` at time ``t`` (s) as floats."""
        tc = t - self.t_carry
        route = self._route
        if tc <= 0 or len(route) == 1:
            return route[0]
        cum = self._cum
        if tc >= cum[-1]:
            return route[-1]
        i = bisect.bisect_right(cum, tc) - 1
        f = (tc - cum[i]) / max(cum[i + 1] - cum[i], 1e-12)
        (x0, y0, h0), (x1, y1, h1) = route[i], route[i + 1]
        return (x0 + f * (x1 - x0), y0 + f * (y1 - y0), h0 + f * (h1 - h0))

    def carry_slots(self, t: float) -> np.ndarray:
        return np.array(self.carry_slots_xy(t))

    def carry_slots_xy(self, t: float) -> list[tuple[float, float]]:
        """Return the formation's slots at the reference pose of time ``t`` (s), as floats.

        Each slot is ``(x + px cos - py sin, y + px sin + py cos)``, written out rather than
        a matrix product, whose BLAS kernel (fused multiply-add or not) depends on the CPU.
        """
        x, y, th = self.pose_xyt(t)
        c, s = math.cos(th), math.sin(th)
        return [(x + (px * c - py * s), y + (px * s + py * c)) for px, py in self._pos]

    def slot(self, i: int, t: float) -> np.ndarray:
        return np.array(self.slot_xy(i, t))

    def slot_xy(self, i: int, t: float) -> tuple[float, float]:
        """Return robot ``i``'s reference slot ``(x, y)`` (m) at time ``t`` (s) as floats."""
        if t >= self.t_carry:
            x, y, th = self.pose_xyt(t)
            c, s = math.cos(th), math.sin(th)
            px, py = self._pos[i]
            return x + (px * c - py * s), y + (px * s + py * c)
        if t >= self.t_close1:
            return self._slots[i]
        ox, oy = self._offs[i]
        if t >= self.t_close0:
            f = (t - self.t_close0) / max(self.t_close1 - self.t_close0, 1e-12)
            sx, sy = self._slots[i]
            return ox + f * (sx - ox), oy + f * (sy - oy)
        p = self._paths.get(i)
        if p is None:
            return ox, oy
        start, wp, d, cum = p
        if t <= start:
            return wp[0]
        return _polyline_xy(wp, d, cum, (t - start) * self.gather_speed)


def _hull_contains(points: np.ndarray, xy: np.ndarray) -> bool:
    """Whether ``xy`` lies in the convex hull of ``points`` (k, 2).

    It does iff no angular gap of the points seen from ``xy`` exceeds pi.
    """
    d = points - xy
    if np.any(np.hypot(d[:, 0], d[:, 1]) < 1e-12):
        return True
    a = np.sort(np.arctan2(d[:, 1], d[:, 0]))
    gaps = np.diff(np.concatenate([a, a[:1] + 2 * math.pi]))
    return bool(gaps.max() <= math.pi)


#: Half-width (rad) of the band around pi in which `_hull_contains_xy` defers to
#: `_hull_contains` (math.atan2 and numpy's arctan2 agree to a few ulps, far inside it).
_GAP_BAND = 1e-9


def _hull_contains_xy(rx: list, ry: list, px: float, py: float) -> bool:
    """`_hull_contains` on float lists: the same answer, without arrays.

    The largest angular gap is computed with `math.atan2`; only within `_GAP_BAND` of pi,
    or with a point within 1e-6 m of ``(px, py)``, is the array version asked.
    """
    a = []
    for x, y in zip(rx, ry):
        dx, dy = x - px, y - py
        if dx * dx + dy * dy < 1e-12:
            return _hull_contains(np.column_stack([rx, ry]), np.array([px, py]))
        a.append(math.atan2(dy, dx))
    a.sort()
    gap = a[0] + 2 * math.pi - a[-1]
    for u, v in zip(a, a[1:]):
        if v - u > gap:
            gap = v - u
    if abs(gap - math.pi) <= _GAP_BAND:
        return _hull_contains(np.column_stack([rx, ry]), np.array([px, py]))
    return gap < math.pi


class TaskSim:
    """The task's physics with its monitor, stepped by whoever commands the robots.

    `run_task_episode` drives it with the built-in controllers; the environments of
    `robocage.envs.world_env` with the agents' actions. Robot ``i`` of the scene stands
    at the start assigned to slot ``i`` of the plan.

    Parameters
    ----------
    task : robocage.world.TaskPlan
        With ``status == "planned"``.
    config : TaskEpisodeConfig, optional
    """

    def __init__(self, task: Any, config: TaskEpisodeConfig | None = None) -> None:
        import shapely  # noqa: F401 - fail early when missing

        cfg = config or TaskEpisodeConfig()
        if task.status != "planned":
            raise InvalidParameterError(f"the task is not planned ({task.status}: {task.reason})")
        self._t_wall = time.perf_counter()
        self.task = task
        self.config = cfg
        self.world = task.world
        pl = task.plan
        self.r = pl.robot_radius
        scfg = cfg.scene
        if abs(scfg.robot_radius - self.r) > 1e-12:
            from dataclasses import replace

            scfg = replace(scfg, robot_radius=self.r)
        self.scene_config = scfg
        self.ref = _References(task, cfg.speed)
        self.k = self.ref.k
        self.scene: WorldScene = build_world_scene(self.world, pl.shape, self.ref.starts, scfg)
        self.model = self.scene.model
        self.data = self.scene.make_data()
        self.dt = float(self.model.opt.timestep)
        self._setup = time.perf_counter() - self._t_wall
        self.max_time = cfg.max_time if cfg.max_time is not None else self.ref.t_end + 30.0
        self.t = 0.0
        self.done = False
        self.outcome = "timeout"
        self.kind: str | None = None
        self.reason = f"not delivered in {self.max_time:.1f} s"
        self._deliver: float | None = None
        self._next_sample = 0.0
        self._start_xy = np.array(self.world.object_pose[:2])
        self._closed_t = self.ref.t_close0 + (task.gather.closed_at or 1.0) * (
            self.ref.t_close1 - self.ref.t_close0)
        self._times: list[float] = []
        self._q: list[list[float]] = []  # qpos at each sample
        self._opose: list[tuple[float, float, float]] = []
        self._n_carry = 0  # samples that reached the carry checks (they end the series)
        self._carry0: int | None = None  # index of the first of them
        self._jam: deque = deque()
        self._physics = 0.0
        m = self.model
        self._vadr = np.array([[m.jnt_dofadr[m.joint(f"robot{i}_{a}").id] for a in "xy"]
                               for i in range(self.k)])
        sc = self.scene
        self._qx = [int(a) for a in sc.robot_qadr[:, 0]]
        self._qy = [int(a) for a in sc.robot_qadr[:, 1]]
        self._ox = [float(v) for v in sc.robot_origin[:, 0]]
        self._oy = [float(v) for v in sc.robot_origin[:, 1]]
        self._oq = int(sc.object_qadr)
        # robot-wall geom pairs, for a vectorised screen of the contact list
        rw = np.zeros((m.ngeom, m.ngeom), dtype=bool)
        if len(sc.wall_geoms):
            rw[np.ix_(sc.robot_geoms, sc.wall_geoms)] = True
            rw[np.ix_(sc.wall_geoms, sc.robot_geoms)] = True
        self._rw = rw if len(sc.wall_geoms) else None
        self._anchor = [(math.nan, math.nan)] * self.k  # see _near_wall
        self._anchor_d = [math.nan] * self.k
        self._top0 = sc.object_rest_z + scfg.robot_height  # the rise test at ground height 0
        self._goal_box = tuple(float(v) for v in self.world.goal_geometry.bounds)
        self._metrics_n = 0  # samples folded into the metrics below
        self._gather_disp = 0.0
        self._min_clear = math.inf
        self._max_err = 0.0
        self._path_len = 0.0
        self._last_xy: tuple[float, float] | None = None

    def robot_xy(self) -> np.ndarray:
        """World positions (m) of the robot centres, shape ``(k, 2)``."""
        return self.scene.robot_xy(self.data)

    def robot_velocity(self) -> np.ndarray:
        """Planar velocities (m/s) of the robots, shape ``(k, 2)``."""
        return self.data.qvel[self._vadr].copy()

    def object_pose(self) -> np.ndarray:
        """Planar pose ``(x, y, theta)`` of the object frame."""
        return np.array(self.scene.object_pose(self.data))

    def step_to(self, t_target: float, commands: Any) -> bool:
        """Hold the velocity ``commands`` (k, 2) (m/s) until ``t_target`` (s) or an outcome.

        Returns whether the episode is over.
        """
        if self.done:
            return True
        self.data.ctrl[:2 * self.k] = np.asarray(commands, dtype=float).reshape(-1)
        return self._advance(float(t_target))

    def _advance(self, t_target: float) -> bool:
        """Physics with the current ``data.ctrl`` to ``t_target`` (s), sampling on the way."""
        if t_target > self.max_time:
            t_target = self.max_time
        m, d, dt = self.model, self.data, self.dt
        step, clock = mujoco.mj_step, time.perf_counter
        t = self.t
        end = t_target - 1e-12
        while t < end and not self.done:
            # the steps to the next sample or to the target, rounded to the physics step: a
            # rounding that falls short of the target adds one more step. Nothing is decided
            # between them, so they run as one mj_step call (the clock adds them one by one,
            # as stepping them one call at a time would)
            ns = self._next_sample
            total = 0
            while True:
                n = int(round(((t_target if t_target < ns else ns) - t) / dt))
                n = n if n > 1 else 1
                total += n
                t += n * dt
                if t + 1e-12 >= ns or not t < end:
                    break
            p0 = clock()
            step(m, d, total)
            self._physics += clock() - p0
            if t + 1e-12 >= ns:
                self._next_sample = ns + _SAMPLE
                self.t = t
                self._monitor()
        self.t = t
        if not self.done and t >= self.max_time - 1e-12:
            self.done = True
        return self.done

    def _stop(self, outcome: str, reason: str, kind: str | None = None) -> None:
        self.done = True
        self.outcome, self.reason, self.kind = outcome, reason, kind

    def _monitor(self) -> None:  # noqa: PLR0911 - one exit per outcome
        """Record a sample and decide the outcome, on floats (no arrays, no shapely).

        Metrics that do not decide the outcome (wall clearance, gather displacement,
        formation error, path length) are computed from the recorded samples, vectorised,
        by `_fold_metrics`.
        """
        t = self.t
        ref = self.ref
        ql = self.data.qpos.tolist()
        oq = self._oq
        px, py = ql[oq], ql[oq + 1]
        w, x, y, z = ql[oq + 3], ql[oq + 4], ql[oq + 5], ql[oq + 6]
        pose = (px, py, math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))
        self._times.append(t)
        self._q.append(ql)
        self._opose.append(pose)
        if not (math.isfinite(pose[0]) and math.isfinite(pose[1]) and math.isfinite(pose[2])):
            return self._stop("escaped", "the simulation became unstable")
        if self._rw is not None and self._near_wall(ql) and self.data.ncon:
            con = self.data.contact
            dist = con.dist
            if dist.min() < -1e-3 and np.any(self._rw[con.geom[:, 0], con.geom[:, 1]] & (dist < -1e-3)):
                hits = self.scene.robot_wall_contacts(self.data)
                if hits:
                    return self._stop("robot-wall collision",
                                      f"robot {hits[0][0]} hit a wall at t = {t:.2f} s")
        nq = w * w + x * x + y * y + z * z
        r22 = 1 - 2 * (x * x + y * y) / (nq if nq > 0 else 1.0)
        if math.acos(max(-1.0, min(1.0, r22))) > _TIP:
            return self._stop("tipped", f"the object tilted beyond {_TIP} rad at t = {t:.2f} s")
        if t >= ref.t_close1:
            # the floor height is >= 0, so below the rise test at height 0 it cannot pass
            oz = ql[oq + 2]
            if oz > self._top0:
                ground = float(self.world.terrain_height(np.array(pose[:2])))
                top = self.scene.object_rest_z + ground + self.scene_config.robot_height
                if oz > top:
                    return self._stop("escaped", f"the object rose above the robots at t = {t:.2f} s",
                                      "vertical")
            ox, oy, qx, qy = self._ox, self._oy, self._qx, self._qy
            rx = [ox[i] + ql[qx[i]] for i in range(self.k)]
            ry = [oy[i] + ql[qy[i]] for i in range(self.k)]
            if not _hull_contains_xy(rx, ry, px, py):
                return self._stop("escaped", f"the object left the robots' hull at t = {t:.2f} s", "planar")
        if t >= ref.t_carry:
            if self._carry0 is None:
                self._carry0 = len(self._times) - 1
            self._n_carry += 1
            gx0, gy0, gx1, gy1 = self._goal_box
            if gx0 <= px <= gx1 and gy0 <= py <= gy1 and self.world.in_goal(pose[:2]):
                self._deliver = t - ref.t_carry
                return self._stop("delivered", "")
            jam = self._jam
            jam.append((t, px, py))
            while jam and jam[0][0] < t - _JAM_WINDOW:
                jam.popleft()
            if t - ref.t_carry > _JAM_WINDOW and t < ref.t_end:
                moved = float(np.hypot(jam[-1][1] - jam[0][1], jam[-1][2] - jam[0][2]))
                if moved < _JAM_MOVE:
                    return self._stop("jammed", f"the object did not move for {_JAM_WINDOW:g} s "
                                      f"at t = {t:.2f} s")
            if t > ref.t_end + _END_GRACE:
                return self._stop("jammed", f"not delivered {_END_GRACE:g} s after the reference ended")
        return None

    def _near_wall(self, ql: list[float]) -> bool:
        """Whether a robot's disk may overlap a wall (else no robot-wall contact exists).

        The distance to a set is 1-Lipschitz: a robot that was ``D`` from the blocked
        region at its anchor point and has moved ``u`` since is at least ``D - u`` from it.
        While that bound exceeds ``r`` plus a millimetre for every robot, its disk (the
        footprint of its collision cylinder) is off every wall, and MuJoCo has no contact
        between them. Otherwise the robot's anchor is refreshed with an exact distance.
        """
        import shapely

        anchor, dist = self._anchor, self._anchor_d
        ox, oy, qx, qy = self._ox, self._oy, self._qx, self._qy
        need = self.r + 1e-3
        near = False
        for i in range(self.k):
            x, y = ox[i] + ql[qx[i]], oy[i] + ql[qy[i]]
            ax, ay = anchor[i]
            if dist[i] - math.hypot(x - ax, y - ay) > need:
                continue
            anchor[i] = (x, y)
            dist[i] = float(shapely.distance(shapely.Point(x, y), self.world.blocked))
            if not dist[i] > need:  # NaN positions are near too
                near = True
        return near

    def _series(self, i0: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return times (T,), robot centres (T, k, 2) and object poses (T, 3) from sample ``i0``."""
        q = np.array(self._q[i0:], dtype=float).reshape(-1, self.model.nq)
        xy = self.scene.robot_origin[None] + q[:, self.scene.robot_qadr[:, :2]]
        return (np.array(self._times[i0:], dtype=float), xy,
                np.array(self._opose[i0:], dtype=float).reshape(-1, 3))

    def _least_clearance(self, xy: np.ndarray, stride: int = 16) -> float:
        """Least gap (m) between a robot's disk and the blocked region over samples ``xy``.

        ``xy`` is (T, k, 2); a sample with a non-finite robot position does not count. Exact
        distances are computed at every ``stride``-th sample; the distance to a set is
        1-Lipschitz, so a sample ``u`` metres from such an anchor is at least ``D - u`` away
        and is computed exactly only when that bound is below the least exact gap found:
        the result is the minimum over all samples.
        """
        import shapely

        blocked = self.world.blocked
        xy = xy[np.isfinite(xy).all(axis=(1, 2))]
        if len(xy) == 0:
            return math.inf
        T, k = xy.shape[0], xy.shape[1]
        idx = np.arange(0, T, stride)
        d_anchor = shapely.distance(shapely.points(xy[idx].reshape(-1, 2)), blocked).reshape(-1, k)
        best = float(d_anchor.min())
        near = np.repeat(np.arange(len(idx)), stride)[:T]  # each sample's anchor
        lower = d_anchor[near] - np.hypot(*(xy - xy[idx][near]).transpose(2, 0, 1))
        cand = np.nonzero((lower < best).any(axis=1))[0]
        if len(cand):
            d = shapely.distance(shapely.points(xy[cand].reshape(-1, 2)), blocked)
            best = min(best, float(d.min()))
        return best - self.r

    def _fold_metrics(self) -> None:
        """Fold the samples recorded since the last call into the episode's metrics.

        Every sample counts for the wall clearance and (before the cage closed) the gather
        displacement, except a last one with a non-finite pose; the carry metrics count the
        samples that reached the carry checks (all carry samples but one that ended the
        episode earlier in the checks).
        """
        n = len(self._times)
        i0 = self._metrics_n
        if n == i0:
            return
        times, xy, pose = self._series(i0)
        ok = np.isfinite(pose).all(axis=1)
        if ok.any():
            self._min_clear = min(self._min_clear, self._least_clearance(xy[ok]))
            pre = ok & (times < self._closed_t)
            if pre.any():
                disp = np.hypot(pose[pre, 0] - self._start_xy[0], pose[pre, 1] - self._start_xy[1])
                self._gather_disp = max(self._gather_disp, float(disp.max()))
        if self._carry0 is not None:
            c0 = max(self._carry0, i0)
            c1 = self._carry0 + self._n_carry
            if c1 > c0:
                sl = slice(c0 - i0, c1 - i0)
                err = rigid_fit_residuals(self.ref.pos, xy[sl]).max(axis=1)
                self._max_err = max(self._max_err, float(err.max()))
                pts = pose[sl, :2]
                last = self._last_xy
                if last is not None:
                    pts = np.vstack([last, pts])
                steps = np.hypot(*np.diff(pts, axis=0).T).tolist()
                total = self._path_len
                for v in steps:
                    total += v
                self._path_len = total
                self._last_xy = (float(pts[-1, 0]), float(pts[-1, 1]))
        self._metrics_n = n

    def result(self) -> TaskEpisodeResult:
        """Return the episode so far as a `TaskEpisodeResult`."""
        self._fold_metrics()
        t = self.t
        ref = self.ref
        cfg = self.config
        times, rxy, opose = self._series()
        return TaskEpisodeResult(
            outcome=self.outcome, escape_kind=self.kind, reason=self.reason,
            controller=cfg.controller, period=cfg.period, noise=cfg.noise, seed=cfg.seed,
            gather_time=ref.t_close1 if t >= ref.t_close1 else None, deliver_time=self._deliver,
            path_length=self._path_len, gather_displacement=self._gather_disp,
            min_wall_clearance=self._min_clear,
            max_formation_error=self._max_err if t >= ref.t_carry else None,
            eps_star_route=None if self.task.certificate is None else self.task.certificate.eps_star_min,
            sim_seconds=t, wall_seconds=time.perf_counter() - self._t_wall,
            physics_seconds=self._physics, times=times, robot_xy=rxy, object_pose=opose,
            setup_seconds=self._setup, gather_schedule=getattr(self.task.gather, "schedule", "sequential"))


def run_task_episode(task: Any, config: TaskEpisodeConfig | None = None) -> TaskEpisodeResult:
    """Simulate the gather and the carry of a planned task (module docstring).

    Parameters
    ----------
    task : robocage.world.TaskPlan
        With ``status == "planned"``.
    config : TaskEpisodeConfig, optional

    Raises
    ------
    InvalidParameterError
        The task is not planned.
    """
    cfg = config or TaskEpisodeConfig()
    sim = TaskSim(task, cfg)
    ref = sim.ref
    k = sim.k
    rng = np.random.default_rng(cfg.seed)
    rngs = [np.random.default_rng(s) for s in rng.integers(0, 2**63, size=k)]
    period = cfg.period
    next_tick = [g.uniform(0, period) for g in rngs]
    # each robot's Gaussian draws, in blocks: the same stream as normal(0, noise, 2) per tick
    bufs: list[list[float]] = [[] for _ in range(k)]
    at = [0] * k
    noise = cfg.noise
    vmax = cfg.max_speed
    vmax2 = (vmax * (1 - 1e-9)) ** 2
    hypot = np.hypot  # numpy's (libm) hypot, as the array form used
    leader_mode = cfg.controller == "leader"
    leader = 0
    pos = ref.pos.tolist()
    ctrl = sim.data.ctrl
    ctrl[:2 * k] = 0.0
    qpos = sim.data.qpos
    ox, oy, qx, qy = sim._ox, sim._oy, sim._qx, sim._qy
    slot_xy, pose_xyt, t_carry = ref.slot_xy, ref.pose_xyt, ref.t_carry
    advance = sim._advance
    robots = range(k)
    done = sim.done
    while not done:
        t = sim.t
        due = t + 1e-12
        q = qpos.tolist()
        for i in robots:
            if next_tick[i] > due:
                continue
            j = at[i]
            b = bufs[i]
            if j + 2 > len(b):
                b = bufs[i] = rngs[i].standard_normal(256).tolist()
                j = 0
            at[i] = j + 2
            ex, ey = noise * b[j], noise * b[j + 1]
            if leader_mode and t >= t_carry and i != leader:
                lx = ox[leader] + q[qx[leader]] + ex
                ly = oy[leader] + q[qy[leader]] + ey
                th = pose_xyt(t)[2]
                c, s = math.cos(th), math.sin(th)
                dx, dy = pos[i][0] - pos[leader][0], pos[i][1] - pos[leader][1]
                tx, ty = lx + (dx * c + dy * -s), ly + (dx * s + dy * c)
            else:
                sx, sy = slot_xy(i, t + period)
                tx, ty = sx + ex, sy + ey
            vx = (tx - (ox[i] + q[qx[i]])) / period
            vy = (ty - (oy[i] + q[qy[i]])) / period
            if vx * vx + vy * vy >= vmax2:  # else |v| < vmax for sure (hypot within 1 ulp)
                sp = float(hypot(vx, vy))
                if sp > vmax:
                    f = vmax / sp
                    vx, vy = vx * f, vy * f
            ctrl[2 * i] = vx
            ctrl[2 * i + 1] = vy
            next_tick[i] += period
        done = advance(min(next_tick))
    return sim.result()
