"""Formation control: potential-field path, two formation controllers, one controller per robot.

The paper's Section V-B: a leader follows a path from a potential-field planner and every
robot follows the leader while keeping its planned offset ``R'``. A reference point (the
object's start reference point carried along the path with a trapezoidal speed profile and
constant heading) moves along the path, and each robot runs its own sampled controller.
Two modes (``ControlConfig.mode``):

``virtual`` (default)
    Every robot tracks its slot on the perfect reference (below).
``leader`` (the paper's controller)
    One robot, the leader (by default the one nearest the front of the formation along
    the path's initial direction; ``ControlConfig.leader`` chooses it), tracks its slot on
    the reference exactly as in ``virtual`` mode, with its own period, phase and control
    error. Each follower ``i``, at its own ticks ``t``, reads the leader's current
    measured position ``x_L + N(0, sigma^2 I)`` and heading ``theta_L + N(0, (sigma /
    |o_i - o_L|)^2)`` (the control error as measurement noise; the heading noise moves the
    slot by about sigma) and aims at ``x_L + Rot(theta_L) (o_i - o_L)`` with no
    feed-forward. It lags the moving leader by about ``speed * T_i``, which deforms the
    formation as the period grows (the paper's Fig. 12).

The robots' velocity servos have a finite gain and a force limit (``SceneConfig.robot_kv``
and ``robot_force``), so contact forces can push a robot off its command; the lag of the
leader mode is kinematic and does not depend on that. In both modes each robot:

* its own period ``T_i`` (e.g. 64, 128 or 256 ms) and a random clock phase in ``[0, T_i)``;
* at each of its ticks ``t`` it aims at a target (``virtual``: where its slot will be one period
  later, ``p*_i = leader(t + T_i) + Rot(theta_L) offset_i`` (or, without look-ahead, at
  the slot at time ``t``), plus a Gaussian position
  error ``N(0, sigma^2 I)`` (the control error, sigma = 0.01 m by default);
* it commands the constant velocity that reaches that target in one period, bounded in
  speed (``max_speed``) and in change per tick (``max_accel * T_i``), optionally with
  additive Gaussian speed noise (m/s), and holds it until its next tick.

All random draws come from per-robot generators spawned from one seed.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, SimulationError
from ..shapes import check_nonnegative, check_positive

__all__ = [
    "CONTROLLERS",
    "ControlConfig",
    "potential_field_path",
    "LeaderPath",
    "RobotControllers",
]


#: The formation controller modes.
CONTROLLERS = ("virtual", "leader")


@dataclass(frozen=True)
class ControlConfig:
    """Parameters of the formation controller (m, s, rad).

    Attributes
    ----------
    leader_speed : float
        Cruise speed (m/s) of the virtual leader along its path.
    leader_accel : float
        Acceleration (m/s^2) of the leader's trapezoidal speed profile.
    max_speed : float
        Speed bound (m/s) of every robot's velocity command.
    max_accel : float
        Bound (m/s^2) on the change of a robot's velocity command: at most
        ``max_accel * T_i`` per tick.
    start_delay : float
        Time (s) the leader waits before moving (lets contacts settle).
    path_step : float
        Spacing (m) of the potential-field path's waypoints.
    periods : tuple of float or None
        Per-robot control periods (s), overriding the episode's single period (one per
        robot, e.g. ``(0.064, 0.128, 0.256)``).
    lookahead : bool
        Aim at the slot one period ahead (default, feed-forward of the leader's motion);
        ``False`` aims at the slot at the tick time (pure feedback: every robot lags the
        leader by about ``leader_speed * T``). In ``leader`` mode this applies to the
        leader robot; followers never use feed-forward.
    mode : {"virtual", "leader"}
        Formation controller (module docstring).
    leader : int or None
        Index of the leader robot in ``leader`` mode; ``None`` = the robot nearest the
        front of the formation along the path.
    """

    leader_speed: float = 0.25
    leader_accel: float = 0.25
    max_speed: float = 0.6
    max_accel: float = 2.0
    start_delay: float = 0.3
    path_step: float = 0.05
    periods: tuple | None = None
    lookahead: bool = True
    mode: str = "virtual"
    leader: int | None = None

    def __post_init__(self) -> None:
        if self.mode not in CONTROLLERS:
            raise InvalidParameterError(f"controller mode must be one of {', '.join(CONTROLLERS)}, "
                                        f"got {self.mode!r}")
        if self.leader is not None and (isinstance(self.leader, bool) or not isinstance(
                self.leader, (int, np.integer)) or int(self.leader) < 0):
            raise InvalidParameterError(f"leader must be a robot index >= 0 or None, got {self.leader!r}")
        for name in ("leader_speed", "leader_accel", "max_speed", "max_accel", "path_step"):
            check_positive(name, getattr(self, name))
        check_nonnegative("start_delay", self.start_delay)
        if self.periods is not None:
            per = tuple(check_positive("control period", p) for p in self.periods)
            if not per:
                raise InvalidParameterError("periods must list one period per robot")
            object.__setattr__(self, "periods", per)

    def to_json(self) -> dict:
        """Return the parameters as plain JSON."""
        out = dict(self.__dict__)
        out["periods"] = None if self.periods is None else list(self.periods)
        return out


def potential_field_path(start: Any, goal: Any, obstacles: Sequence = (), clearance: float = 0.0,
                         step: float = 0.05, influence: float = 1.0, k_rep: float = 0.5,
                         max_iter: int = 20000) -> np.ndarray:
    """Find a path from ``start`` to ``goal`` by descending an artificial potential.

    The potential is a conic attraction ``|p - goal|`` plus, for each disc obstacle
    ``(x, y, radius)``, the classic repulsion ``k_rep/2 (1/d - 1/influence)^2`` for
    ``d < influence``, where ``d`` is the distance from ``p`` to the obstacle inflated by
    ``clearance`` (the formation radius). A small circulation term (the repulsive gradient
    turned by 90 degrees, always to the same side) moves the path off the saddle in front
    of an obstacle centred on the straight line, the usual local-minimum trap.
    The path steps ``step`` metres along the normalised negative gradient.

    Parameters
    ----------
    start, goal : (x, y)
        Metres.
    obstacles : sequence of (x, y, radius)
    clearance : float
        Extra distance (m) kept from every obstacle (the formation's outer radius).

    Returns
    -------
    ndarray, shape (N, 2)
        Waypoints from ``start`` to exactly ``goal``.

    Raises
    ------
    SimulationError
        When the descent is trapped (no progress) or starts inside an inflated obstacle.
    """
    p = np.asarray(start, dtype=float).reshape(2)
    g = np.asarray(goal, dtype=float).reshape(2)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(g))):
        raise InvalidParameterError("path start and goal must be finite")
    check_positive("path step", step)
    obs = np.asarray([tuple(o) for o in obstacles], dtype=float).reshape(-1, 3)
    infl = obs[:, 2] + float(clearance)
    if len(obs) and np.any(np.hypot(*(p - obs[:, :2]).T) <= infl):
        raise SimulationError("path start lies inside an obstacle inflated by the formation radius")
    if len(obs) and np.any(np.hypot(*(g - obs[:, :2]).T) <= infl):
        raise SimulationError("path goal lies inside an obstacle inflated by the formation radius")
    pts = [p.copy()]
    best = float(np.linalg.norm(g - p))
    since_best = 0
    for _ in range(max_iter):
        diff = g - p
        dist = float(np.hypot(*diff))
        if dist <= step:
            break
        grad = -diff / dist
        if len(obs):
            rel = p - obs[:, :2]
            rc = np.hypot(rel[:, 0], rel[:, 1])
            d = np.maximum(rc - infl, 1e-6)
            near = d < influence
            if np.any(near):
                mag = k_rep * (1.0 / d[near] - 1.0 / influence) / d[near] ** 2
                u = rel[near] / rc[near, None]
                rep = (mag[:, None] * u).sum(axis=0)
                circ = (mag[:, None] * np.column_stack([-u[:, 1], u[:, 0]])).sum(axis=0)
                grad = grad - rep - 0.2 * circ
        n = float(np.hypot(*grad))
        if n < 1e-12:
            raise SimulationError("potential-field path stuck at a stationary point")
        p = p - step * grad / n
        pts.append(p.copy())
        if dist < best - 0.5 * step:
            best, since_best = dist, 0
        else:
            since_best += 1
            if since_best > 2000:
                raise SimulationError("potential-field path trapped in a local minimum")
    else:
        raise SimulationError("potential-field path did not reach the goal")
    pts.append(g.copy())
    return np.asarray(pts)


class LeaderPath:
    """A virtual leader moving along waypoints with a trapezoidal speed profile.

    Parameters
    ----------
    waypoints : array_like, shape (N, 2)
        Metres, N >= 2.
    speed, accel : float
        Cruise speed (m/s) and acceleration (m/s^2).
    heading : float
        Constant formation heading (rad).
    t_start : float
        Time (s) at which the leader starts moving.
    """

    def __init__(self, waypoints: Any, speed: float, accel: float, heading: float = 0.0,
                 t_start: float = 0.0) -> None:
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or len(w) < 2 or not np.all(np.isfinite(w)):
            raise InvalidParameterError("leader waypoints must be a finite (N >= 2, 2) array")
        self.waypoints = w
        seg = np.hypot(*np.diff(w, axis=0).T)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.s[-1])
        self._sl = self.s.tolist()
        self._wl = [tuple(p) for p in w.tolist()]
        self.speed = check_positive("leader speed", speed)
        self.accel = check_positive("leader accel", accel)
        self.heading = float(heading)
        self.t_start = float(t_start)
        L, v, a = self.length, self.speed, self.accel
        if v * v / a >= L:  # triangular profile
            self._ta = math.sqrt(L / a) if L > 0 else 0.0
            self._vpk = a * self._ta
            self._tc = 0.0
        else:
            self._ta = v / a
            self._vpk = v
            self._tc = (L - v * v / a) / v
        self.duration = 2 * self._ta + self._tc
        self.t_end = self.t_start + self.duration

    def arclength(self, t: float) -> float:
        """Distance (m) travelled along the path at time ``t`` (s)."""
        tau = t - self.t_start
        a, ta, tc, vp = self.accel, self._ta, self._tc, self._vpk
        if tau <= 0:
            return 0.0
        if tau < ta:
            return 0.5 * a * tau * tau
        if tau < ta + tc:
            return 0.5 * a * ta * ta + vp * (tau - ta)
        if tau < 2 * ta + tc:
            u = 2 * ta + tc - tau
            return self.length - 0.5 * a * u * u
        return self.length

    def position_xy(self, t: float) -> tuple[float, float]:
        """Leader position (m) at time ``t`` (s) as two floats."""
        s = self.arclength(t)
        w = self._wl
        i = bisect.bisect_right(self._sl, s) - 1
        if i >= len(w) - 1:
            return w[-1]
        s0, s1 = self._sl[i], self._sl[i + 1]
        f = 0.0 if s1 <= s0 else (s - s0) / (s1 - s0)
        (x0, y0), (x1, y1) = w[i], w[i + 1]
        return (x0 + f * (x1 - x0), y0 + f * (y1 - y0))

    def position(self, t: Any) -> np.ndarray:
        """Leader position (m) at time(s) ``t`` (s): shape ``(2,)`` or ``(T, 2)``."""
        ts = np.asarray(t, dtype=float)
        if ts.ndim == 0:
            return np.array(self.position_xy(float(ts)))
        return np.array([self.position_xy(float(x)) for x in ts.reshape(-1)]).reshape(ts.shape + (2,))

    def finished(self, t: float) -> bool:
        """Whether the leader has reached the path's end at time ``t`` (s)."""
        return t >= self.t_end


class RobotControllers:
    """The k independent robot controllers (state and update rule).

    Parameters
    ----------
    offsets : array_like, shape (k, 2)
        Planned positions (m) of the robots relative to the formation centre, in the
        leader frame (the plan's object-frame positions).
    periods : float or array_like, shape (k,)
        Control period (s) of each robot; rounded to a whole number of physics steps.
    dt : float
        Physics step (s); ticks are on the physics step grid.
    config : ControlConfig
    noise : float
        Standard deviation (m) of the Gaussian position error of each target.
    speed_noise : float
        Standard deviation (m/s) of additive Gaussian noise on each velocity command.
    seed : int
        Seeds the per-robot generators (phases and noise).
    front : (float, float), optional
        Direction of travel at the start (the path's first segment), rotated into the
        offsets' frame; picks the default leader robot in ``leader`` mode.

    Attributes
    ----------
    next_tick : list of int
        Physics step index of each robot's next tick.
    v_cmd : list of [vx, vy]
        Current velocity command (m/s) of each robot.
    leader_index : int or None
        The leader robot in ``leader`` mode, else None.
    """

    def __init__(self, offsets: Any, periods: Any, dt: float, config: ControlConfig,
                 noise: float, speed_noise: float, seed: int, front: Any = None) -> None:
        self.offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
        k = len(self.offsets)
        per = np.broadcast_to(np.asarray(periods, dtype=float), (k,)).copy()
        if np.any(~np.isfinite(per)) or np.any(per <= 0):
            raise InvalidParameterError("control periods must be finite and > 0")
        self.k = k
        self.dt = check_positive("dt", dt)
        self.period_steps = [max(1, int(round(p / self.dt))) for p in per]
        self.periods = [n * self.dt for n in self.period_steps]
        self.config = config
        self.noise = check_nonnegative("noise", noise)
        self.speed_noise = check_nonnegative("speed_noise", speed_noise)
        root = np.random.SeedSequence(int(seed))
        self.rngs = [np.random.default_rng(c) for c in root.spawn(k)]
        self.phase_steps = [int(rng.integers(0, n))
                            for rng, n in zip(self.rngs, self.period_steps, strict=True)]
        self.next_tick = list(self.phase_steps)
        self.v_cmd = [[0.0, 0.0] for _ in range(k)]
        self.ticks = [0] * k
        self._off = [tuple(o) for o in self.offsets.tolist()]
        self._buf: list[list[float]] = [[] for _ in range(k)]
        self._pos = [0] * k
        self.mode = config.mode
        self.leader_index: int | None = None
        if self.mode == "leader":
            self.leader_index = self._pick_leader(config.leader, front)
            o_l = self.offsets[self.leader_index]
            rel = self.offsets - o_l
            self._rel = [tuple(o) for o in rel.tolist()]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            self._head_sigma = [self.noise / d if d > 0 else 0.0 for d in dist.tolist()]

    def _pick_leader(self, chosen: int | None, front: Any) -> int:
        if chosen is not None:
            if int(chosen) >= self.k:
                raise InvalidParameterError(f"leader index {chosen} out of range for {self.k} robots")
            return int(chosen)
        d = np.asarray(front if front is not None else (1.0, 0.0), dtype=float).reshape(2)
        n = float(np.hypot(*d))
        d = d / n if n > 0 else np.array([1.0, 0.0])
        return int(np.argmax(self.offsets @ d))

    def _normal_pair(self, i: int) -> tuple[float, float]:
        """Two standard normal draws of robot ``i`` (from a per-robot block buffer)."""
        buf = self._buf[i]
        j = self._pos[i]
        if j + 2 > len(buf):
            buf = self._buf[i] = self.rngs[i].standard_normal(512).tolist()
            j = 0
        self._pos[i] = j + 2
        return buf[j], buf[j + 1]

    def slot_offsets(self, heading: float) -> np.ndarray:
        """Return the formation slots (m) relative to the reference at ``heading`` (rad), ``(k, 2)``."""
        c, s = math.cos(heading), math.sin(heading)
        o = self.offsets
        return np.column_stack([c * o[:, 0] - s * o[:, 1], s * o[:, 0] + c * o[:, 1]])

    def tick(self, i: int, t: float, x: float, y: float, leader: LeaderPath,
             leader_xy: tuple[float, float] | None = None) -> list:
        """Update robot ``i`` at its tick time ``t`` (s) from its position ``(x, y)`` (m).

        ``leader_xy`` is the leader robot's true position (m) at ``t``, needed for the
        followers in ``leader`` mode. Returns the new velocity command ``[vx, vy]`` (m/s).
        """
        cfg = self.config
        T = self.periods[i]
        if self.leader_index is None or i == self.leader_index:
            tx, ty = self._path_target(i, t, leader)
        else:
            if leader_xy is None:
                raise InvalidParameterError("a follower tick needs the leader robot's position")
            tx, ty = self._follower_target(i, leader_xy, leader.heading)
        vx = (tx - x) / T
        vy = (ty - y) / T
        if self.speed_noise > 0:
            ex, ey = self._normal_pair(i)
            vx += self.speed_noise * ex
            vy += self.speed_noise * ey
        sp = math.hypot(vx, vy)
        if sp > cfg.max_speed:
            vx *= cfg.max_speed / sp
            vy *= cfg.max_speed / sp
        v = self.v_cmd[i]
        dvx, dvy = vx - v[0], vy - v[1]
        dv = math.hypot(dvx, dvy)
        lim = cfg.max_accel * T
        if dv > lim:
            vx = v[0] + dvx * lim / dv
            vy = v[1] + dvy * lim / dv
        v[0], v[1] = vx, vy
        self.next_tick[i] += self.period_steps[i]
        self.ticks[i] += 1
        return v

    def _path_target(self, i: int, t: float, leader: LeaderPath) -> tuple[float, float]:
        """Robot ``i``'s slot on the reference path plus its position error (m)."""
        lx, ly = leader.position_xy(t + self.periods[i] if self.config.lookahead else t)
        c, s = math.cos(leader.heading), math.sin(leader.heading)
        ox, oy = self._off[i]
        tx = lx + c * ox - s * oy
        ty = ly + s * ox + c * oy
        if self.noise > 0:
            ex, ey = self._normal_pair(i)
            tx += self.noise * ex
            ty += self.noise * ey
        return tx, ty

    def _follower_target(self, i: int, leader_xy: tuple[float, float],
                         heading: float) -> tuple[float, float]:
        """Follower ``i``'s slot relative to the leader's measured pose (m), no feed-forward."""
        lx, ly = leader_xy
        th = heading
        if self.noise > 0:
            ex, ey = self._normal_pair(i)
            lx += self.noise * ex
            ly += self.noise * ey
            eh, _ = self._normal_pair(i)
            th += self._head_sigma[i] * eh
        c, s = math.cos(th), math.sin(th)
        ox, oy = self._rel[i]
        return lx + c * ox - s * oy, ly + s * ox + c * oy
