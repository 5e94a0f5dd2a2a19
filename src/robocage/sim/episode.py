"""One transport episode: plan -> scene -> formation control -> outcome and metrics.

`Episode` is the steppable form (``reset()``, ``step(commands)`` one control
period at a time, ``observe()``, ``result()``), for environments and custom controllers;
`run_episode` is the loop over it with the built-in controller. The outcomes and
their tests are in `robocage.sim.monitor`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from .._json import readonly
from ..config import SIM_TOL
from ..errors import InvalidInputError, InvalidParameterError
from ..shapes import Shape, transform_points
from ._mj import mujoco
from .control import LeaderPath, RobotControllers, potential_field_path
from .monitor import CageChecker, Monitor, Outcome, Sample, Stop
from .result import EpisodeResult, rigid_fit_residuals
from .scene import build_scene
from .spec import EpisodeConfig, EpisodeSpec

__all__ = ["Episode", "run_episode"]

_BAD_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                 mujoco.mjtWarning.mjWARN_BADQPOS)
_SERIES = ("T_t", "T_rob", "T_obj", "T_z", "T_lead", "T_force", "T_depth", "T_qpos")


def _plan_for(spec: EpisodeSpec, shape: Shape, plan: Any) -> tuple[Any, float]:
    if plan is None:
        from ..planner import plan as make_plan

        t0 = time.perf_counter()
        pl = make_plan(shape, robot_radius=spec.robot_radius, robot_count=spec.robot_count)
        return pl, time.perf_counter() - t0
    pos_attr = "robot_positions" if hasattr(plan, "robot_positions") else "positions"
    for attr in (pos_attr, "robot_radius"):
        if not hasattr(plan, attr):
            raise InvalidInputError(f"plan has no {attr!r}: pass a robocage.planner.Plan")
    pos = np.asarray(getattr(plan, pos_attr), dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 2 or not np.all(np.isfinite(pos)):
        raise InvalidInputError(f"plan positions must be a finite (k, 2) array, got shape {pos.shape}")
    if spec.robot_count is not None and len(pos) != spec.robot_count:
        raise InvalidInputError(f"plan has {len(pos)} robots but the spec asks for {spec.robot_count}")
    if abs(float(plan.robot_radius) - spec.robot_radius) > SIM_TOL.plan_radius_match:
        raise InvalidInputError(f"plan robot radius {plan.robot_radius} differs from the spec's "
                                f"{spec.robot_radius}")
    ps = getattr(plan, "shape", None)
    if ps is not None and (abs(ps.area - shape.area) > 1e-6 * max(1.0, shape.area)
                           or abs(ps.rho - shape.rho) > 1e-6 * max(1.0, shape.rho)):
        raise InvalidInputError(f"plan is for shape {getattr(ps, 'name', '?')!r}, "
                                f"not {spec.shape_spec!r}")
    return plan, 0.0


def _plan_positions(pl: Any) -> np.ndarray:
    if hasattr(pl, "robot_positions"):
        return np.asarray(pl.robot_positions, dtype=float)
    return np.asarray(pl.positions, dtype=float)


def _plan_eps(pl: Any) -> float | None:
    for name in ("eps_star", "tolerance"):
        v = getattr(pl, name, None)
        if v is not None and not callable(v):
            return float(v)
    return None


class Episode:
    """A transport episode that advances one control period at a time.

    Parameters
    ----------
    spec : EpisodeSpec
    plan : robocage.planner.Plan, optional
        Reused if given (its robot count and radius must match ``spec``); computed with
        `robocage.planner.plan` otherwise.
    config : EpisodeConfig, optional
        Scene, controller and monitor parameters (default scenario ``ridge-v1``). The
        spec's ``controller`` sets ``config.control.mode``.
    disturbance : callable ``(t, model, data)``, optional
        Called at every recording tick before the checks; may change ``data`` (used to
        inject faults in tests).
    shape : Shape, optional
        The object itself, instead of parsing ``spec.shape_spec`` (which then only names it).

    Notes
    -----
    `step` with ``commands=None`` runs the built-in controller (every robot at its
    own ticks); with ``commands`` of shape ``(k, 2)`` (m/s) those planar velocities are
    held for the whole period (clipped to ``ControlConfig.max_speed``). One step is
    ``spec.period`` rounded to the physics step. The episode ends at the first outcome
    (`done`); `result` is available at any time.

    Examples
    --------
    >>> ep = Episode(EpisodeSpec("paper:b", robot_count=3))        # doctest: +SKIP
    >>> while not ep.done:                                         # doctest: +SKIP
    ...     ep.step()
    >>> ep.result().outcome                                        # doctest: +SKIP
    'delivered'
    """

    def __init__(self, spec: EpisodeSpec, plan: Any = None, config: EpisodeConfig | None = None,
                 *, disturbance: Callable[[float, Any, Any], None] | None = None,
                 shape: Shape | None = None) -> None:
        if not isinstance(spec, EpisodeSpec):
            raise InvalidInputError(f"spec must be an EpisodeSpec, got {type(spec).__name__}")
        cfg = config or EpisodeConfig()
        if not isinstance(cfg, EpisodeConfig):
            raise InvalidInputError(f"config must be an EpisodeConfig, got {type(cfg).__name__}")
        if cfg.control.mode != spec.controller:
            cfg = replace(cfg, control=replace(cfg.control, mode=spec.controller))
        if shape is not None and not isinstance(shape, Shape):
            raise InvalidInputError(f"shape must be a robocage Shape, got {type(shape).__name__}")
        self.shape = spec.shape() if shape is None else shape
        scfg = cfg.scene
        over: dict[str, Any] = {"robot_radius": spec.robot_radius,
                                "robot_height": spec.robot_height}
        shape_mass = getattr(self.shape, "mass", None)
        if spec.mass is not None:
            over["object_mass"] = spec.mass
            over["object_density"] = None
        elif spec.density is None and shape_mass is not None:
            over["object_mass"] = float(shape_mass)  # the shape's own mass (e.g. a mesh's)
        if spec.density is not None:
            over["object_density"] = spec.density
        if any(getattr(scfg, k) != v for k, v in over.items()):
            scfg = replace(scfg, **over)
        cfg = replace(cfg, scene=scfg)
        self.spec, self.config, self.disturbance = spec, cfg, disturbance
        t0 = time.perf_counter()
        pl, self.plan_seconds = _plan_for(spec, self.shape, plan)
        self.plan = pl
        offsets = _plan_positions(pl)
        self.offsets = offsets
        self.k = len(offsets)
        self.eps_star = _plan_eps(pl)
        t1 = time.perf_counter()
        start_pose = (0.0, 0.0, 0.0)
        scene = build_scene(self.shape, transform_points(offsets, start_pose), scfg,
                            start_pose=start_pose)
        self.scene = scene
        course = scene.course
        ctl = cfg.control
        self.waypoints = potential_field_path(course.start, course.goal, scfg.obstacles,
                                              clearance=course.formation_radius,
                                              step=ctl.path_step)
        self.path = LeaderPath(self.waypoints, ctl.leader_speed, ctl.leader_accel,
                               heading=start_pose[2], t_start=ctl.start_delay)
        if ctl.periods is not None and len(ctl.periods) != self.k:
            raise InvalidParameterError(f"control periods list {len(ctl.periods)} values for "
                                        f"{self.k} robots")
        m = scene.model
        self.m = m
        self.dt = float(m.opt.timestep)
        self.period_steps = max(1, int(round(spec.period / self.dt)))
        self.rec_steps = max(1, int(round(cfg.record_dt / self.dt)))
        self.max_steps = int(math.ceil(spec.max_time / self.dt))
        k = self.k
        self.act_x = [m.actuator(f"robot{i}_vx").id for i in range(k)]
        self.act_y = [m.actuator(f"robot{i}_vy").id for i in range(k)]
        self.obj_geoms = frozenset(int(g) for g in scene.object_geoms)
        self.rob_geoms = frozenset(int(g) for g in scene.robot_geoms)
        self.qx = [int(a) for a in scene.robot_qadr[:, 0]]
        self.qy = [int(a) for a in scene.robot_qadr[:, 1]]
        self.qz = [int(a) for a in scene.robot_qadr[:, 2]]
        self.ox = [float(v) for v in scene.robot_origin[:, 0]]
        self.oy = [float(v) for v in scene.robot_origin[:, 1]]
        self.oq = scene.object_qadr
        pc = offsets - offsets.mean(axis=0)
        self.pcx = [float(v) for v in pc[:, 0]]
        self.pcy = [float(v) for v in pc[:, 1]]
        P = offsets
        area2 = float(np.dot(P[:, 0], np.roll(P[:, 1], -1)) - np.dot(np.roll(P[:, 0], -1), P[:, 1]))
        self.orient = 1.0 if area2 >= 0 else -1.0
        self._setup_seconds = time.perf_counter() - t1
        self._t_created = t0
        self.reset()

    # lifecycle ---------------------------------------------------------------------
    def reset(self) -> dict:
        """Back to the start (same seed: the same episode); returns `observe`."""
        spec, cfg = self.spec, self.config
        ctl = cfg.control
        self.d = self.scene.make_data()
        periods: Any = spec.period if ctl.periods is None else np.asarray(ctl.periods)
        w = self.waypoints
        self.ctl = RobotControllers(self.offsets, periods, self.dt, ctl, spec.noise,
                                    spec.speed_noise, spec.seed, front=w[min(1, len(w) - 1)] - w[0])
        mon = cfg.monitor
        self.checker = CageChecker(self.shape, spec.robot_radius, cfg.certify,
                                   mon.cage_check_interval, mon.max_cage_checks)
        self.monitor = Monitor(self.scene, mon, self.checker, self.eps_star, self.orient,
                               spec.robot_radius, self.path.s, np.asarray(self.path.waypoints))
        self.monitor.history = self._history
        k, m = self.k, self.m
        n_rec = min(self.max_steps // self.rec_steps + 2, 4096)
        self.T_t = np.full(n_rec, np.nan)
        self.T_rob = np.full((n_rec, k, 2), np.nan)
        self.T_obj = np.full((n_rec, 3), np.nan)
        self.T_z = np.full(n_rec, np.nan)
        self.T_lead = np.full((n_rec, 2), np.nan)
        self.T_force = np.full(n_rec, np.nan)
        self.T_depth = np.full(n_rec, np.nan)
        self.T_qpos = np.full((n_rec, m.nq), np.nan)
        self.n = 0
        self.step_index = 0
        self.next_rec = 0
        self.stop: Stop | None = None
        self.last_error = 0.0
        self._wall = self._setup_seconds
        return self.observe()

    def _history(self, t0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Robots (n, k, 2), object poses (n, 3) and penetrations (n,) recorded since ``t0``."""
        n = self.n
        i0 = int(np.searchsorted(self.T_t[:n], t0))
        return self.T_rob[i0:n], self.T_obj[i0:n], self.T_depth[i0:n]

    @property
    def done(self) -> bool:
        """Whether the episode has ended (an outcome is known)."""
        return self.stop is not None

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self.step_index * self.dt

    @property
    def leader_index(self) -> int | None:
        """The leader robot in ``leader`` mode, else None."""
        return self.ctl.leader_index

    def _end(self, stop: Stop) -> bool:
        self.stop = stop
        return True

    # stepping ----------------------------------------------------------------------
    def step(self, commands: Any = None) -> dict:
        """Advance one control period; returns `observe`.

        Parameters
        ----------
        commands : array_like, shape (k, 2), optional
            Planar velocity (m/s) of every robot for this period; ``None`` = the built-in
            formation controller.
        """
        if self.done:
            return self.observe()
        w0 = time.perf_counter()
        ctrl = self.d.ctrl
        manual = commands is not None
        if manual:
            v = np.asarray(commands, dtype=float)
            if v.shape != (self.k, 2) or not np.all(np.isfinite(v)):
                raise InvalidParameterError(f"commands must be a finite ({self.k}, 2) array of "
                                            f"velocities, got shape {v.shape}")
            vmax = self.config.control.max_speed
            sp = np.hypot(v[:, 0], v[:, 1])
            v = v * np.minimum(1.0, vmax / np.maximum(sp, 1e-300))[:, None]
            for i in range(self.k):
                ctrl[self.act_x[i]] = v[i, 0]
                ctrl[self.act_y[i]] = v[i, 1]
        else:
            self._catch_up_ticks()
        self._run_until(self.step_index + self.period_steps, manual)
        self._wall += time.perf_counter() - w0
        return self.observe()

    def run(self) -> EpisodeResult:
        """Run the built-in controller to the end of the episode; return `result`.

        The same as calling ``step()`` until `done` (without building observations).
        """
        while not self.done:
            w0 = time.perf_counter()
            self._catch_up_ticks()
            self._run_until(self.max_steps + self.rec_steps + 1, False)
            self._wall += time.perf_counter() - w0
        return self.result()

    def _catch_up_ticks(self) -> None:
        """After manual periods: every robot's next tick from now on."""
        nt, ps = self.ctl.next_tick, self.ctl.period_steps
        for i in range(self.k):
            while nt[i] < self.step_index:
                nt[i] += ps[i]

    def _run_until(self, end: int, manual: bool) -> None:
        """Process every tick and record event before step ``end``; physics to ``end``."""
        m, d, ctl = self.m, self.d, self.ctl
        next_tick = ctl.next_tick
        ctrl = d.ctrl
        step = self.step_index
        k = self.k
        qx, qy, ox, oy = self.qx, self.qy, self.ox, self.oy
        dt = self.dt
        li = ctl.leader_index
        while True:
            nxt = self.next_rec if manual else min(min(next_tick), self.next_rec)
            target = min(nxt, end)
            if target > step:
                try:
                    mujoco.mj_step(m, d, target - step)
                except Exception as exc:  # noqa: BLE001 - physics trouble is an outcome
                    self.step_index = target
                    self._end(Stop(Outcome.UNSTABLE, f"MuJoCo error: {type(exc).__name__}: {exc}"))
                    return
                step = target
            self.step_index = step
            if step >= end:
                return
            t = step * dt
            q = d.qpos
            if not manual:
                lead_xy = None if li is None else (ox[li] + q[qx[li]], oy[li] + q[qy[li]])
                for i in range(k):
                    if next_tick[i] == step:
                        x, y = ox[i] + q[qx[i]], oy[i] + q[qy[i]]
                        if not (math.isfinite(x) and math.isfinite(y)):
                            self._end(Stop(Outcome.UNSTABLE, f"NaN or inf in robot {i}'s "
                                           f"position at t = {t:.3f} s"))
                            return
                        v = ctl.tick(i, t, x, y, self.path, lead_xy)
                        ctrl[self.act_x[i]] = v[0]
                        ctrl[self.act_y[i]] = v[1]
            if step == self.next_rec:
                self.next_rec += self.rec_steps
                stop = self._record_and_check(t)
                if stop is None:
                    stop = self.monitor.timeout(step, self.max_steps, self.spec.max_time)
                if stop is not None:
                    self._end(stop)
                    return

    def _grow(self) -> None:
        for name in _SERIES:
            a = getattr(self, name)
            b = np.full((2 * len(a),) + a.shape[1:], np.nan)
            b[:len(a)] = a
            setattr(self, name, b)

    def _record_and_check(self, t: float) -> Stop | None:
        """Record one sample and run the monitor; the stop when the episode ends."""
        m, d, mon = self.m, self.d, self.monitor
        if self.disturbance is not None:
            self.disturbance(t, m, d)
        q = d.qpos
        ql = q.tolist()
        vl = d.qvel.tolist()
        bad = False
        if self.n % 16 == 0:  # NaN persists (no auto-reset), so a sparse check suffices
            warn = d.warning
            bad = any(warn[w].number for w in _BAD_WARNINGS)
        stop = mon.unstable(t, ql, vl, bad)
        if stop is not None:
            return stop
        k = self.k
        rx = [self.ox[i] + ql[self.qx[i]] for i in range(k)]
        ry = [self.oy[i] + ql[self.qy[i]] for i in range(k)]
        oq = self.oq
        px, py = ql[oq], ql[oq + 1]
        quat = (ql[oq + 3], ql[oq + 4], ql[oq + 5], ql[oq + 6])
        qw, qi, qj, qk = quat
        pose = (px, py, math.atan2(2 * (qi * qj + qw * qk), 1 - 2 * (qj * qj + qk * qk)))
        lx, ly = self.path.position_xy(t)
        n = self.n
        if n >= len(self.T_t):
            self._grow()
        self.T_t[n] = t
        self.T_rob[n, :, 0] = rx
        self.T_rob[n, :, 1] = ry
        self.T_obj[n] = pose
        self.T_z[n] = ql[oq + 2]
        self.T_lead[n] = (lx, ly)
        self.T_qpos[n] = q
        # robot-object contacts: largest normal force and penetration
        fmax, depth = 0.0, 0.0
        if d.ncon:
            con = d.contact
            og, rg = self.obj_geoms, self.rob_geoms
            for j, (g1, g2) in enumerate(con.geom.tolist()):
                if (g1 in og and g2 in rg) or (g2 in og and g1 in rg):
                    fmax = max(fmax, float(d.efc_force[con.efc_address[j]]))
                    depth = max(depth, -float(con.dist[j]))
        self.T_force[n] = fmax
        self.T_depth[n] = depth
        self.n = n + 1
        # formation error (rigid-fit residual, as rigid_fit_residuals)
        mx, my = sum(rx) / k, sum(ry) / k
        a_ = b_ = 0.0
        for i in range(k):
            qcx, qcy = rx[i] - mx, ry[i] - my
            a_ += self.pcx[i] * qcx + self.pcy[i] * qcy
            b_ += self.pcx[i] * qcy - self.pcy[i] * qcx
        nrm = math.hypot(a_, b_)
        c, s = (a_ / nrm, b_ / nrm) if nrm > 0 else (1.0, 0.0)
        dmax = 0.0
        for i in range(k):
            fx = c * self.pcx[i] - s * self.pcy[i]
            fy = s * self.pcx[i] + c * self.pcy[i]
            dmax = max(dmax, math.hypot(rx[i] - mx - fx, ry[i] - my - fy))
        self.last_error = dmax
        rtop = max(ql[a] for a in self.qz) + self.spec.robot_height
        smp = Sample(time=t, rx=rx, ry=ry, pose=pose, z=ql[oq + 2], quat=quat, rtop=rtop,
                     force=fmax, depth=depth, dmax=dmax, n=n)
        return (mon.escaped(smp, d) or mon.jammed(smp, self.path.t_start)
                or mon.delivered(smp, self.path.t_end))

    # observation and result -------------------------------------------------------
    def observe(self) -> dict:
        """Return the current state (SI units; world frame = object frame at the start pose).

        Returns
        -------
        dict
            ``t`` (s); ``object_pose`` (3,) ``(x, y, theta)``; ``object_z`` (m);
            ``object_velocity`` (6,) linear (m/s) and angular (rad/s); ``robot_xy`` (k, 2);
            ``robot_velocity`` (k, 2); ``slots`` (k, 2) the formation slots on the
            reference path; ``reference_xy`` (2,); ``goal`` (2,); ``formation_error`` (m,
            at the last record tick); ``outcome`` (str or None).
        """
        sc, d = self.scene, self.d
        t = self.time
        lead = np.array(self.path.position_xy(t))
        ov = d.qvel[sc.object_vadr:sc.object_vadr + 6].copy()
        return {
            "t": t,
            "object_pose": np.array(sc.object_pose(d)),
            "object_z": float(d.qpos[self.oq + 2]),
            "object_velocity": ov,
            "robot_xy": sc.robot_xy(d),
            "robot_velocity": sc.robot_velocity(d),
            "slots": lead[None, :] + self.ctl.slot_offsets(self.path.heading),
            "reference_xy": lead,
            "goal": np.array(sc.course.goal, dtype=float),
            "formation_error": self.last_error,
            "outcome": None if self.stop is None else str(self.stop.outcome),
        }

    def result(self) -> EpisodeResult:
        """Return the `EpisodeResult` so far (``timeout`` if the episode has not ended)."""
        spec, k, n = self.spec, self.k, self.n
        sl = slice(0, n)
        ii, jj = np.triu_indices(k, 1)
        rob_s = self.T_rob[sl]
        dist = np.hypot(rob_s[:, ii, 0] - rob_s[:, jj, 0], rob_s[:, ii, 1] - rob_s[:, jj, 1])
        with np.errstate(invalid="ignore"):
            dev_s = rigid_fit_residuals(self.offsets, rob_s) if n else np.zeros((0, k))
            slots = self.T_lead[sl][:, None, :] + self.ctl.slot_offsets(self.path.heading)[None]
            trk_s = np.hypot(*(rob_s - slots).transpose(2, 0, 1)) if n else np.zeros((0, k))
        fin = np.isfinite(dev_s)
        max_dev = float(np.nanmax(dev_s)) if fin.any() else math.nan
        mean_dev = float(np.nanmean(np.nanmax(dev_s, axis=1))) if fin.any() else math.nan
        max_trk = float(np.nanmax(trk_s)) if np.isfinite(trk_s).any() else math.nan
        sc, ck = self.scene, self.checker
        approx = {
            "planar_test": "horizontal projection of the object pose (tilt on slopes ignored)",
            "escape_test": "exact: convex hulls of object projection and robot centres farther "
                           "apart than the robot radius",
            "certified_test": ck.note,
            "certified_radius_shrink": (f"robot radius reduced by up to {ck.max_shrink * 1000:.2f} mm "
                                        "in the certified test (soft-contact overlap)"
                                        if ck.max_shrink > 0 else "none"),
            "formation_error": "rigid-fit (Kabsch) residual of robots vs the planned formation; "
                               "mean_formation_error is the time mean of the largest residual",
            "ball_radius_3d": sc.object_radius3d,
            "planar_shape": f"{self.shape.name} ({getattr(self.shape, 'planar_mode', '')})",
            "solid": sc.solid,
            "tick_grid": f"ticks and phases rounded to the {self.dt * 1000:g} ms physics step",
            "servo": "velocity servo, gain robot_kv and force limit robot_force (contacts can "
                     "push a robot off its command)",
        }
        stop = self.stop or Stop(Outcome.TIMEOUT, "episode not finished")
        sim_t = self.step_index * self.dt
        wall = max(0.0, self._wall - self._setup_seconds)  # physics and control only
        return EpisodeResult(
            spec=spec, outcome=stop.outcome, success=stop.outcome == Outcome.DELIVERED,
            reason=stop.reason, escape_kind=stop.escape_kind,
            controller=self.config.control.mode, leader_index=self.ctl.leader_index,
            max_formation_error=max_dev, mean_formation_error=mean_dev,
            max_tracking_error=max_trk, eps_star=self.eps_star, sim_seconds=sim_t,
            wall_seconds=wall, realtime_factor=sim_t / wall if wall > 0 else math.inf,
            time_to_goal=self.monitor.time_to_goal, cage_verdict=ck.verdict,
            cage_checks=ck.count, cage_open_times=tuple(ck.open_times),
            robot_positions=readonly(self.offsets), plan_seconds=self.plan_seconds,
            course=sc.course.to_json(), t=readonly(self.T_t[sl]), robot_xy=readonly(rob_s),
            object_pose=readonly(self.T_obj[sl]), object_z=readonly(self.T_z[sl]),
            leader_xy=readonly(self.T_lead[sl]),
            pairs=readonly(np.column_stack([ii, jj]), dtype=int), distances=readonly(dist),
            deviation=readonly(dev_s), tracking=readonly(trk_s),
            contact_force=readonly(self.T_force[sl]), qpos=readonly(self.T_qpos[sl]),
            mjcf=sc.xml, approximations=approx, config=self.config.to_json(),
            object_height=sc.object_height, object_mass=sc.object_mass, shape=self.shape,
            setup_seconds=self._setup_seconds,
        )


def run_episode(spec: EpisodeSpec, plan: Any = None, *, config: EpisodeConfig | None = None,
                disturbance: Callable[[float, Any, Any], None] | None = None) -> EpisodeResult:
    """Simulate one transport episode with the built-in controller.

    Parameters
    ----------
    spec : EpisodeSpec
    plan : robocage.planner.Plan, optional
        Reused if given (its robot count and radius must match ``spec``); computed with
        `robocage.planner.plan` otherwise.
    config : EpisodeConfig, optional
        Scene, controller and monitor parameters (default scenario ``ridge-v1``).
    disturbance : callable ``(t, model, data)``, optional
        Called at every recording tick before the checks; may change ``data``.

    Returns
    -------
    EpisodeResult
        Physics trouble is the outcome ``unstable``, never an exception.

    Raises
    ------
    InvalidInputError
        Bad spec, shape or plan (typed errors from `robocage.errors`).
    """
    return Episode(spec, plan, config, disturbance=disturbance).run()
