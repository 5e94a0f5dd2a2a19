"""The outcome monitor of an episode: one method per termination outcome.

Outcomes (checked at every recording tick, every ``record_dt`` = 16 ms of simulated time):

``unstable``
    NaN/inf in the state, a MuJoCo bad-state warning, a velocity above
    ``MonitorConfig.max_velocity`` or a MuJoCo error. Reported, never raised.
``escaped``
    The object left the cage. Exact, cheap test: the convex hull of the object's whole
    horizontal projection is farther than the robot radius from the convex hull of the
    robot centres, so the object can translate away along the separating direction
    without touching a robot. When the object's reference point is outside the robots'
    convex hull (a robot may still push it from behind), the certified caging test
    `robocage.cspace.check_cage` decides (rate limited); its verdict ``escapes``
    ends the episode. A formation error above the plan's eps* alone does not end it: the
    certified test is run (sparsely) and the instants where the cage was open are
    reported in ``cage_open_times``. An object lifted above the robots' top or tipped over
    (tilt > ``max_tilt``) has left the planar cage too. Every escape has an
    `EscapeKind`, from the samples of the last ``rim_window`` seconds before the
    escape: ``vertical`` when it was lifted above the robots or tipped over, or when a robot
    centre got more than ``overlap_depth`` inside the object's whole ground projection
    while the 3-D contact penetration stayed below ``tunnel_depth`` (the object was above
    that robot: it rode over its rim); else ``tunnelling`` when the 3-D penetration
    exceeded ``tunnel_depth``; else ``planar`` (through a gap between robots, the escape the
    certificate is about).
``jammed``
    A robot-object contact force above ``jam_force`` or a penetration above
    ``jam_depth`` sustained for ``jam_time``; or no progress (the object's position along
    the path, taken at its nearest waypoint, did not advance by ``progress`` metres within
    ``stall_time``).
``delivered``
    The leader has finished its path, the object reference point has been in the goal
    region for ``settle_time`` and the cage still holds (no escape by the exact test, and
    the certified test does not say ``escapes``; its verdict is reported).
``timeout``
    ``spec.max_time`` of simulated time elapsed first.

The planar tests use the horizontal projection of the object's pose (position of the
reference point, heading of the body x axis); on the 0.2 rad slopes this ignores the
object's tilt, which the result states in ``approximations``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..config import SIM_TOL
from ..errors import CollisionError, LimitExceededError, SearchBudgetError
from ..shapes import Shape
from .scene import Scene
from .spec import MonitorConfig

__all__ = ["Outcome", "EscapeKind", "Stop", "Sample", "CageChecker", "Monitor", "OUTCOMES"]


class Outcome(enum.StrEnum):
    """How an episode ended (JSON: the string value)."""

    DELIVERED = "delivered"
    ESCAPED = "escaped"
    JAMMED = "jammed"
    TIMEOUT = "timeout"
    UNSTABLE = "unstable"


#: The outcome names, in the order of `Outcome`.
OUTCOMES = tuple(o.value for o in Outcome)


class EscapeKind(enum.StrEnum):
    """How the object escaped (module docstring)."""

    PLANAR = "planar"
    VERTICAL = "vertical"
    TUNNELLING = "tunnelling"


class Stop(NamedTuple):
    """The end of an episode: outcome, one-line reason, escape kind (escapes only)."""

    outcome: Outcome
    reason: str
    escape_kind: EscapeKind | None = None


class Sample(NamedTuple):
    """One recorded instant as the monitor sees it (m, rad, N, s).

    ``rx``/``ry`` are the robot centres, ``pose`` the object's planar pose, ``z`` the
    object reference point's height, ``quat`` its orientation ``(w, x, y, z)``, ``rtop``
    the highest robot top, ``force``/``depth`` the largest robot-object contact force
    and penetration, ``dmax`` the formation error (largest rigid-fit residual), ``n``
    the sample's index.
    """

    time: float
    rx: list[float]
    ry: list[float]
    pose: tuple[float, float, float]
    z: float
    quat: tuple[float, float, float, float]
    rtop: float
    force: float
    depth: float
    dmax: float
    n: int

    @property
    def t(self) -> float:
        """Time (s) of the sample."""
        return self.time


class CageChecker:
    """Rate-limited calls of the certified caging test.

    Soft contacts let robots overlap the object, and each other, by about a millimetre; the
    test then runs with the robot radius shrunk by the overlap plus a margin (a cage proven
    for smaller robots holds for the real ones). Two budgets: ``escape`` checks (the
    object's reference point left the robots' hull, or the final delivery check) and
    ``open`` checks (the formation error exceeds the plan's eps* while the object is still
    inside: is the cage open at that instant?). A check
    that cannot decide (robots pushed into the object or into each other by soft contacts
    beyond what a radius shrink absorbs, a spent search budget) is ``uncertain``; any other
    exception is a bug and propagates.
    """

    def __init__(self, shape: Shape, robot_radius: float, enabled: bool, interval: float,
                 limit: int, check: Callable[..., Any] | None = None) -> None:
        self.shape, self.r = shape, robot_radius
        self.interval, self.limit = interval, limit
        self.last_t = {"escape": -math.inf, "open": -math.inf}
        self.counts = {"escape": 0, "open": 0}
        self.verdict: str | None = None
        self.open_times: list[float] = []
        self.max_shrink = 0.0
        self.uncertain_reasons: list[str] = []
        self.fn: Callable[..., Any] | None = None
        self.note = "certified test not run"
        if enabled:
            if check is None:
                from ..cspace import check_cage as check
            self.fn = check
            self.note = "robocage.cspace.check_cage on the horizontal projection"

    @property
    def count(self) -> int:
        """Number of certified tests run."""
        return self.counts["escape"] + self.counts["open"]

    def due(self, t: float, interval: float | None = None, limit: int | None = None,
            kind: str = "escape") -> bool:
        """Whether a check of ``kind`` may run at time ``t`` (s) under its rate limit."""
        iv = self.interval if interval is None else interval
        lim = self.limit if limit is None else limit
        return self.fn is not None and self.counts[kind] < lim and t - self.last_t[kind] >= iv

    def check(self, t: float, robots: np.ndarray, pose: tuple, kind: str = "escape") -> str | None:
        """Run the certified test at time ``t`` (s) for robots ``(k, 2)`` (m).

        The object is at ``pose``; returns the verdict, or None when disabled.
        """
        if self.fn is None:
            return None
        self.last_t[kind] = t
        self.counts[kind] += 1
        # soft contacts let a pushing robot overlap the object by ~1 mm, which the test
        # would reject; shrink the robots by the overlap plus a margin: a cage proven for
        # smaller robots holds for the real ones
        c, sn = math.cos(pose[2]), math.sin(pose[2])
        rel = np.asarray(robots, dtype=float) - np.array(pose[:2])
        local = np.column_stack([c * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + c * rel[:, 1]])
        clearance = float(np.min(self.shape.signed_distance(local))) - self.r
        r_eff = self.r
        margin = SIM_TOL.contact_overlap_margin
        if clearance < margin:
            r_eff = self.r + min(clearance, 0.0) - margin
        # robots pressed together overlap a little too: shrink to half their distance
        rob = np.asarray(robots, dtype=float)
        ii, jj = np.triu_indices(len(rob), 1)
        if len(ii):
            half = 0.5 * float(np.min(np.hypot(*(rob[ii] - rob[jj]).T)))
            if half - margin < r_eff:
                r_eff = half - margin
        self.max_shrink = max(self.max_shrink, self.r - r_eff)
        if r_eff <= 0:
            return self._uncertain(kind, f"robots overlap the object by {-clearance:.3g} m")
        try:
            res = self.fn(self.shape, robots, r_eff, pose=pose)
        except (CollisionError, LimitExceededError, SearchBudgetError) as exc:
            return self._uncertain(kind, f"{type(exc).__name__}: {exc}")
        verdict = str(getattr(res, "verdict", res))
        if kind == "escape":
            self.verdict = verdict
        return verdict

    def _uncertain(self, kind: str, why: str) -> str:
        self.uncertain_reasons.append(why)
        self.note = f"certified test uncertain at least once: {why}"
        if kind == "escape":
            self.verdict = "uncertain"
        return "uncertain"


def _hull(points: np.ndarray) -> Any:
    import shapely

    return shapely.convex_hull(shapely.multipoints(points))


def separated(scene: Scene, data: Any, robots: np.ndarray, r: float) -> bool:
    """Exact sufficient escape test (module docstring).

    True when the object projection's hull is farther than ``r`` (m) from the robots' hull.
    """
    import shapely

    hull_r = _hull(robots)
    if scene.object_radius3d is not None:
        c = scene.object_points_world(data)[0]
        return bool(shapely.distance(shapely.points(c[0], c[1]), hull_r)
                    > scene.object_radius3d + r)
    pts = scene.object_points_world(data)[:, :2]
    return bool(shapely.distance(_hull(pts), hull_r) > r)


def _outside_hull(robots: np.ndarray, xy: tuple) -> bool:
    import shapely

    return not bool(shapely.contains_xy(_hull(robots), xy[0], xy[1]))


class Monitor:
    """Decides, at each recorded sample, whether and how the episode ends.

    Parameters
    ----------
    scene : Scene
    config : MonitorConfig
    checker : CageChecker
    eps_star : float or None
        The plan's tolerance (m).
    orient : float
        +1 if the planned robots are in counter-clockwise order, else -1.
    robot_radius : float
        Robot radius (m).
    path_s, waypoints : ndarray, shapes (N,), (N, 2)
        Arc length (m) of each leader path waypoint and the waypoints (m).
    """

    def __init__(self, scene: Scene, config: MonitorConfig, checker: CageChecker,
                 eps_star: float | None, orient: float, robot_radius: float,
                 path_s: np.ndarray, waypoints: np.ndarray) -> None:
        self.scene, self.cfg, self.checker = scene, config, checker
        self.eps_star = eps_star
        self.orient = orient
        self.r = robot_radius
        self.path_s = path_s
        self.waypoints = waypoints
        self.check_tilt = scene.solid != "ball"
        self.in_goal_since: float | None = None
        self.jam_since: float | None = None
        self.time_to_goal: float | None = None
        self.best_s = 0.0
        self.best_s_t = 0.0
        #: callable ``(t0) -> (robots (n, k, 2), poses (n, 3), depth (n,))`` giving the
        #: samples recorded since time ``t0``; set by the episode
        self.history: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        self.last_overlap = 0.0
        self._mesh_projection: Any = None

    # the escape kind -------------------------------------------------------------------
    def under_object(self, robots: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Return how far (m) the deepest robot centre lies inside the object's projection.

        ``robots`` (n, k, 2) and ``poses`` (n, 3) give ``(n,)`` depths (negative when every
        robot centre is outside the object's whole ground projection: a ball's full
        radius, a prism's footprint).
        """
        n, k = robots.shape[0], robots.shape[1]
        if n == 0:
            return np.zeros(0)
        sc = self.scene
        th = poses[:, 2][:, None]
        rel = robots - poses[:, None, :2]
        c, s = np.cos(th), np.sin(th)
        lx = c * rel[..., 0] + s * rel[..., 1]
        ly = -s * rel[..., 0] + c * rel[..., 1]
        if sc.object_radius3d is not None:
            cen = sc.object_points[0, :2]
            sd = np.hypot(lx - cen[0], ly - cen[1]) - sc.object_radius3d
        else:
            pts = np.column_stack([lx.reshape(-1), ly.reshape(-1)])
            sd = self._projection_distance(pts).reshape(n, k)
        return -sd.min(axis=1)

    def _projection_distance(self, pts: np.ndarray) -> np.ndarray:
        """Signed distance (m) of object-frame points to the object's ground projection."""
        import shapely

        sc = self.scene
        if sc.solid != "mesh":  # prisms and cylinders: the footprint is the planar shape
            return np.asarray(sc.shape.signed_distance(pts), dtype=float)
        if self._mesh_projection is None:  # the whole solid's projection (overhangs too)
            from ..terrain import ground_projection

            v, f = sc.shape.source.mesh()
            self._mesh_projection = ground_projection(v, f)
        geom = self._mesh_projection
        p = shapely.points(pts)
        d = shapely.distance(geom.boundary, p)
        return np.where(shapely.contains(geom, p), -d, d)

    def escape_kind(self, t: float, lifted: bool = False) -> EscapeKind:
        """Classify an escape at time ``t`` (s) from the samples of the last ``rim_window``."""
        if lifted:
            return EscapeKind.VERTICAL
        if self.history is None:
            return EscapeKind.PLANAR
        rob, poses, depth = self.history(t - self.cfg.rim_window)
        ok = np.isfinite(depth) & np.isfinite(poses).all(axis=1) & np.isfinite(rob).all(axis=(1, 2))
        rob, poses, depth = rob[ok], poses[ok], depth[ok]
        under = self.under_object(rob, poses)
        self.last_overlap = float(under.max()) if len(under) else 0.0
        if np.any((under > self.cfg.overlap_depth) & (depth <= self.cfg.tunnel_depth)):
            return EscapeKind.VERTICAL
        if np.any(depth > self.cfg.tunnel_depth):
            return EscapeKind.TUNNELLING
        return EscapeKind.PLANAR

    def _escape(self, t: float, reason: str, lifted: bool = False) -> Stop:
        return Stop(Outcome.ESCAPED, reason, self.escape_kind(t, lifted))

    # one method per outcome ------------------------------------------------------------
    def unstable(self, t: float, ql: list[float], vl: list[float], bad_warning: bool) -> Stop | None:
        """Detect NaN/inf in the state, a MuJoCo bad-state warning or a velocity blow-up."""
        # a NaN or inf anywhere makes the sum non-finite
        if not (math.isfinite(math.fsum(ql)) and math.isfinite(math.fsum(vl))):
            return Stop(Outcome.UNSTABLE, f"NaN or inf in the state at t = {t:.3f} s")
        if bad_warning:
            return Stop(Outcome.UNSTABLE, f"MuJoCo reported a bad state at t = {t:.3f} s")
        vmax = max(map(abs, vl))
        if vmax > self.cfg.max_velocity:
            return Stop(Outcome.UNSTABLE, f"velocity blow-up ({vmax:.3g}) at t = {t:.3f} s")
        return None

    def escaped(self, s: Sample, data: Any) -> Stop | None:
        """Detect an object lifted above the robots, tipped over or out of the cage."""
        t, pose = s.t, s.pose
        scene, mon = self.scene, self.cfg
        # out of the planar band: lifted above the robots (the body origin lies inside the
        # solid, so its lowest point can only be above the robots if the origin is) or tipped
        if s.z > s.rtop:
            zmin = float(scene.object_points_world(data)[:, 2].min()) - (scene.object_radius3d or 0.0)
            if zmin > s.rtop:
                return self._escape(t, f"object lifted above the robots at t = {t:.3f} s",
                                    lifted=True)
        if self.check_tilt:
            qw, qi, qj, qk = s.quat
            nq2 = qw * qw + qi * qi + qj * qj + qk * qk
            tilt = math.acos(max(-1.0, min(1.0, (nq2 - 2 * (qi * qi + qj * qj)) / nq2)))
            if tilt > mon.max_tilt:
                return self._escape(t, f"object tipped over (tilt {tilt:.2f} rad) at t = {t:.3f} s",
                                    lifted=True)
        rx, ry, k = s.rx, s.ry, len(s.rx)
        px, py = pose[0], pose[1]
        # the reference point lies in the object's projection; inside the robots' polygon
        # (plan order; every edge sees it on the same side) the hulls intersect
        inside = True
        o = self.orient
        for i in range(k):
            j = (i + 1) % k
            if o * ((rx[j] - rx[i]) * (py - ry[i]) - (ry[j] - ry[i]) * (px - rx[i])) < 0:
                inside = False
                break
        cert = self.checker
        outside = False
        if not inside:
            rob = np.column_stack([rx, ry])
            outside = _outside_hull(rob, pose)
            if outside and separated(scene, data, rob, self.r):
                verdict = cert.check(t, rob, pose)
                return self._escape(t, f"object separated from the robots' hull at "
                                    f"t = {t:.3f} s (certified test: {verdict or 'not run'})")
        if outside and cert.due(t):
            # the reference point left the robots' hull: has the object left the cage?
            rob = np.column_stack([rx, ry])
            if cert.check(t, rob, pose) == "escapes":
                return self._escape(t, f"object outside the robots' hull and the certified "
                                    f"test says escapes at t = {t:.3f} s")
        elif (self.eps_star is not None and s.dmax > self.eps_star
              and cert.due(t, mon.open_check_interval, mon.max_open_checks, kind="open")):
            # not proven caged by eps*: is the cage open at this instant? (the object has
            # not left, so this is recorded, not an outcome)
            rob = np.column_stack([rx, ry])
            if cert.check(t, rob, pose, kind="open") == "escapes":
                cert.open_times.append(t)
        return None

    def jammed(self, s: Sample, path_start: float) -> Stop | None:
        """Detect squeezing for ``jam_time``, or no progress along the path for ``stall_time``."""
        mon, t = self.cfg, s.t
        if s.force > mon.jam_force or s.depth > mon.jam_depth:
            if self.jam_since is None:
                self.jam_since = t
            elif t - self.jam_since >= mon.jam_time:
                return Stop(Outcome.JAMMED, f"robots squeeze the object (force {s.force:.0f} N, "
                            f"depth {s.depth * 1000:.0f} mm) for {mon.jam_time:g} s at "
                            f"t = {t:.3f} s")
        else:
            self.jam_since = None
        if s.n % 16 == 0:  # progress = arc length of the path point nearest to the object
            wp = self.waypoints
            px, py = s.pose[0], s.pose[1]
            j = int(np.argmin((wp[:, 0] - px) ** 2 + (wp[:, 1] - py) ** 2))
            s_obj = float(self.path_s[j])
            if s_obj > self.best_s + mon.progress:
                self.best_s, self.best_s_t = s_obj, t
            elif t - self.best_s_t > mon.stall_time and t > path_start + mon.stall_time:
                return Stop(Outcome.JAMMED, f"no progress along the path for {mon.stall_time:g} s "
                            f"at t = {t:.3f} s")
        return None

    def delivered(self, s: Sample, path_end: float) -> Stop | None:
        """Detect delivery: in the goal for ``settle_time`` after the path ended, still caged."""
        t, pose = s.t, s.pose
        if not self.scene.course.in_goal(pose):
            self.in_goal_since = None
            return None
        if self.time_to_goal is None:
            self.time_to_goal = t
        if self.in_goal_since is None:
            self.in_goal_since = t
        if t >= path_end and t - max(self.in_goal_since, path_end) >= self.cfg.settle_time:
            rob = np.column_stack([s.rx, s.ry])
            verdict = self.checker.check(t, rob, pose)
            if verdict == "escapes":
                return self._escape(t, f"certified test: escapes in the goal at t = {t:.3f} s")
            return Stop(Outcome.DELIVERED, f"object in the goal region and still caged at "
                        f"t = {t:.3f} s (certified test: {verdict or 'not run'})")
        return None

    def timeout(self, step: int, max_steps: int, max_time: float) -> Stop | None:
        """Detect that ``max_time`` (s) of simulated time has elapsed."""
        if step >= max_steps:
            return Stop(Outcome.TIMEOUT, f"max_time {max_time:g} s reached")
        return None
