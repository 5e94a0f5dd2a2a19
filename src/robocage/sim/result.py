"""The result of one episode: `EpisodeResult` and `rigid_fit_residuals`."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._deprecation import deprecated
from .._json import SCHEMA_VERSION, dumps, plain
from .._result import FIGURE_SUFFIXES, JSON_SUFFIXES, ResultMixin, as_axes, short_repr
from ..errors import OutputError
from .monitor import EscapeKind, Outcome
from .spec import EpisodeSpec

__all__ = ["EpisodeResult", "rigid_fit_residuals"]


def rigid_fit_residuals(planned: Any, actual: Any) -> np.ndarray:
    """Distance of each robot from the least-squares rigid placement of the plan.

    Parameters
    ----------
    planned : array_like, shape (k, 2)
        Planned positions (m) in the object frame.
    actual : array_like, shape (k, 2) or (T, k, 2)
        Robot positions (m) in the world.

    Returns
    -------
    ndarray, shape (k,) or (T, k)
        The residual (m) of each robot after the best rotation + translation of the
        planned formation (2-D Kabsch). Because the cage is invariant under rigid motions,
        ``max(residual) <= eps*`` means every robot is within the plan's tolerance of a
        rigidly placed planned formation, so the cage still holds.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> Q = P @ np.array([[c, s], [-s, c]]) + [5.0, 2.0]
    >>> bool(np.all(rigid_fit_residuals(P, Q) < 1e-12))
    True
    """
    P = np.asarray(planned, dtype=float)
    Q = np.asarray(actual, dtype=float)
    single = Q.ndim == 2
    if single:
        Q = Q[None]
    Pc = P - P.mean(axis=0)
    Qm = Q.mean(axis=1, keepdims=True)
    Qc = Q - Qm
    a = np.einsum("ki,tki->t", Pc, Qc)  # sum p.q
    b = np.einsum("k,tk->t", Pc[:, 0], Qc[:, :, 1]) - np.einsum("k,tk->t", Pc[:, 1], Qc[:, :, 0])
    th = np.arctan2(b, a)
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    fx = c * Pc[None, :, 0] - s * Pc[None, :, 1]
    fy = s * Pc[None, :, 0] + c * Pc[None, :, 1]
    res = np.hypot(Qc[:, :, 0] - fx, Qc[:, :, 1] - fy)
    return res[0] if single else res


def _downsample(n: int, limit: int) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def _deprecated(old: str, new: str) -> None:
    deprecated(f"EpisodeResult.{old}", new, stacklevel=4)


@dataclass(frozen=True, eq=False)
class EpisodeResult(ResultMixin):
    """The outcome, metrics and recorded time series of one episode.

    Series are sampled every ``record_dt`` seconds (T samples); arrays are read-only.
    Every position is in the world frame of the scene, whose origin is the object frame's
    origin at the start pose (the object body origin is the user's frame origin).

    Attributes
    ----------
    spec : EpisodeSpec
    outcome : Outcome
        ``delivered``, ``escaped``, ``jammed``, ``timeout`` or ``unstable``.
    success : bool
        ``outcome == "delivered"``.
    reason : str
        One line: why the episode ended.
    escape_kind : EscapeKind or None
        ``planar``, ``vertical`` or ``tunnelling`` for an escape, else None.
    controller : str
        ``virtual`` or ``leader``.
    leader_index : int or None
        The leader robot in ``leader`` mode.
    max_formation_error, mean_formation_error : float
        Largest and mean rigid-fit residual (m) of the robots over the episode (see
        `rigid_fit_residuals`), to compare with ``eps_star``.
    max_tracking_error : float
        Largest distance (m) of a robot from its formation slot on the reference path.
    eps_star : float or None
        The plan's tolerance eps* (m).
    sim_seconds, wall_seconds, realtime_factor : float
        Simulated time (s), wall time of the episode's physics and control (s, without
        planning and without the one-time set-up), their ratio.
    setup_seconds : float
        One-time preprocessing (s): building the scene, the convex decomposition of a mesh
        (cached on disk after the first run). Not counted in ``realtime_factor``.
    time_to_goal : float or None
        First time (s) the object reference point entered the goal region.
    cage_verdict : str or None
        Last verdict of the certified caging test on an escape suspicion or at delivery.
    cage_checks : int
        Number of certified tests run.
    cage_open_times : tuple of float
        Times (s) at which the formation error exceeded eps* and the certified test found
        the cage open (``escapes``) although the object had not left.
    robot_positions : ndarray, shape (k, 2)
        The planned robot positions (m, object frame).
    plan_seconds : float
        Time (s) spent planning (0 when a plan was given).
    course : dict
        The course layout (`robocage.sim.Course` as JSON).
    t : ndarray, shape (T,)
    robot_xy : ndarray, shape (T, k, 2)
    object_pose : ndarray, shape (T, 3)
        ``(x, y, theta)`` of the object frame origin (m, m, rad).
    object_z : ndarray, shape (T,)
    leader_xy : ndarray, shape (T, 2)
        The reference point on the path.
    pairs : ndarray, shape (P, 2)
        Robot index pairs of `distances` (all pairs).
    distances : ndarray, shape (T, P)
        Inter-robot centre distances (m); row 0 is the initial formation.
    deviation : ndarray, shape (T, k)
        Rigid-fit residual (m) of each robot.
    tracking : ndarray, shape (T, k)
        Distance (m) of each robot from its formation slot.
    contact_force : ndarray, shape (T,)
        Largest robot-object normal contact force (N).
    qpos : ndarray, shape (T, nq)
        MuJoCo ``qpos`` (for replay and rendering).
    mjcf : str
        The scene's MJCF text.
    object_height, object_mass : float
        Height (m) and mass (kg) of the simulated solid.
    shape : Shape
        The object's planar caging shape (JSON: ``shape``).
    """

    spec: EpisodeSpec
    outcome: Outcome
    success: bool
    reason: str
    escape_kind: EscapeKind | None
    controller: str
    leader_index: int | None
    max_formation_error: float
    mean_formation_error: float
    max_tracking_error: float
    eps_star: float | None
    sim_seconds: float
    wall_seconds: float
    realtime_factor: float
    time_to_goal: float | None
    cage_verdict: str | None
    cage_checks: int
    cage_open_times: tuple
    robot_positions: np.ndarray
    plan_seconds: float
    course: dict
    t: np.ndarray = field(repr=False)
    robot_xy: np.ndarray = field(repr=False)
    object_pose: np.ndarray = field(repr=False)
    object_z: np.ndarray = field(repr=False)
    leader_xy: np.ndarray = field(repr=False)
    pairs: np.ndarray = field(repr=False)
    distances: np.ndarray = field(repr=False)
    deviation: np.ndarray = field(repr=False)
    tracking: np.ndarray = field(repr=False)
    contact_force: np.ndarray = field(repr=False)
    qpos: np.ndarray = field(repr=False)
    mjcf: str = field(repr=False)
    approximations: dict = field(repr=False, default_factory=dict)
    config: dict = field(repr=False, default_factory=dict)
    object_height: float | None = None
    object_mass: float | None = None
    shape: Any = field(repr=False, default=None)
    setup_seconds: float = 0.0

    def __repr__(self) -> str:
        return short_repr(self, "outcome", "robot_count", "controller", "max_formation_error",
                          "eps_star", "sim_seconds", head=repr(self.spec.shape_spec))

    @property
    def robot_count(self) -> int:
        """Number of robots."""
        return int(self.robot_positions.shape[0])

    # deprecated 0.1 names ------------------------------------------------------------
    @property
    def robots(self) -> int:
        """Deprecated alias of `robot_count`."""
        _deprecated("robots", "robot_count")
        return self.robot_count

    @property
    def tolerance(self) -> float | None:
        """Deprecated alias of `eps_star`."""
        _deprecated("tolerance", "eps_star")
        return self.eps_star

    @property
    def plan_positions(self) -> np.ndarray:
        """Deprecated alias of `robot_positions`."""
        _deprecated("plan_positions", "robot_positions")
        return self.robot_positions

    # JSON ------------------------------------------------------------------------------
    def to_json(self, series: bool = False, max_samples: int = 400) -> dict:
        """Return the summary fields as plain JSON (``docs/vocabulary.md`` names).

        With ``series`` also the series, downsampled to at most ``max_samples`` samples.
        """
        s = self.spec
        eps = self.eps_star
        force = self.contact_force
        out: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "outcome": self.outcome,
            "success": bool(self.success),
            "reason": self.reason,
            "escape_kind": self.escape_kind,
            "shape_spec": s.shape_spec,
            "shape": self.shape,
            "robot_count": self.robot_count,
            "period": s.period,
            "noise": s.noise,
            "speed_noise": s.speed_noise,
            "seed": s.seed,
            "robot_radius": s.robot_radius,
            "robot_height": s.robot_height,
            "planar_mode": s.planar_mode,
            "max_time": s.max_time,
            "controller": self.controller,
            "leader_index": self.leader_index,
            "object_height": self.object_height,
            "object_mass": self.object_mass,
            "key": s.key(),
            "max_formation_error": self.max_formation_error,
            "mean_formation_error": self.mean_formation_error,
            "max_tracking_error": self.max_tracking_error,
            "eps_star": eps,
            "eps_star_capped": bool(eps is not None and eps >= s.robot_radius - 1e-12),
            "within_tolerance": (None if eps is None or not math.isfinite(self.max_formation_error)
                                 else bool(self.max_formation_error <= eps)),
            "sim_seconds": float(self.sim_seconds),
            "wall_seconds": float(self.wall_seconds),
            "realtime_factor": self.realtime_factor,
            "setup_seconds": float(self.setup_seconds),
            "plan_seconds": float(self.plan_seconds),
            "time_to_goal": self.time_to_goal,
            "cage_verdict": self.cage_verdict,
            "cage_checks": int(self.cage_checks),
            "cage_open_times": list(self.cage_open_times),
            "robot_positions": self.robot_positions,
            "max_contact_force": (float(np.nanmax(force)) if force.size and
                                  np.isfinite(force).any() else 0.0),
            "course": self.course,
            "approximations": dict(self.approximations),
            "scenario": self.config.get("scenario"),
        }
        if series:
            idx = _downsample(len(self.t), max_samples)
            out["series"] = {
                "t": self.t[idx], "robot_xy": self.robot_xy[idx],
                "object_pose": self.object_pose[idx], "leader_xy": self.leader_xy[idx],
                "pairs": self.pairs, "distances": self.distances[idx],
                "deviation": self.deviation[idx], "tracking": self.tracking[idx],
            }
        return plain(out)

    # plots -----------------------------------------------------------------------------
    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the top view and the inter-robot distances; return the top view's ``Axes``.

        With ``ax``, only the top view is drawn into it (`robocage.viz.sim`).
        """
        from ..viz.sim import plot_episode, plot_paths

        if ax is not None:
            plot_paths(self, ax=ax, **kwargs)
            return ax
        return as_axes(plot_episode(self, **kwargs))

    def plot_distances(self, path: Any = None, ax: Any = None) -> Any:
        """Inter-robot distances over time against their initial values (paper Figs. 10-13)."""
        from ..viz.sim import plot_distances

        return plot_distances(self, path=path, ax=ax)

    def plot_paths(self, path: Any = None, ax: Any = None) -> Any:
        """Top view: course, object path, robot paths, start and end formations."""
        from ..viz.sim import plot_paths

        return plot_paths(self, path=path, ax=ax)

    def animate(self, path: Any, fps: int = 10, max_frames: int = 150) -> str:
        """Top-view animation (``.gif`` with Pillow, ``.mp4`` with imageio-ffmpeg)."""
        from ..viz.sim import animate_topview

        return animate_topview(self, path, fps=fps, max_frames=max_frames)

    # files -----------------------------------------------------------------------------
    def save(self, path: Any, **kwargs: Any) -> Any:
        """Write a figure (``.png``, ``.pdf``, ``.svg``) or the JSON summary (``.json``).

        A path without a suffix is a run directory: deprecated, use `save_run`.
        """
        suffix = Path(os.fspath(path)).suffix.lower()
        if not suffix:
            deprecated("EpisodeResult.save(directory)", "save_run(directory)")
            return self.save_run(path, **kwargs)
        if suffix not in FIGURE_SUFFIXES + JSON_SUFFIXES:
            raise OutputError(f"EpisodeResult output {path}: unsupported extension {suffix!r} "
                              f"(use {', '.join(FIGURE_SUFFIXES + JSON_SUFFIXES)}, or save_run)")
        return super().save(path, **kwargs)

    def save_run(self, out_dir: Any, figures: bool = True) -> dict:
        """Write the run directory ``out_dir``; return the paths written.

        Files: ``trajectory.npz``, ``metrics.json``, ``scene.xml`` and (with ``figures``)
        ``distances.png`` and ``paths.png``.
        """
        d = os.fspath(out_dir)
        if os.path.exists(d) and not os.path.isdir(d):
            raise OutputError(f"run directory {d} is a file")
        os.makedirs(d, exist_ok=True)
        paths = {}
        p = os.path.join(d, "trajectory.npz")
        np.savez_compressed(p, t=self.t, robot_xy=self.robot_xy, object_pose=self.object_pose,
                            object_z=self.object_z, leader_xy=self.leader_xy, pairs=self.pairs,
                            distances=self.distances, deviation=self.deviation,
                            tracking=self.tracking, contact_force=self.contact_force,
                            qpos=self.qpos, robot_positions=self.robot_positions)
        paths["trajectory"] = p
        p = os.path.join(d, "metrics.json")
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(dumps({**self.to_json(), "spec": self.spec.to_json(), "config": self.config},
                           indent=2) + "\n")
        paths["metrics"] = p
        p = os.path.join(d, "scene.xml")
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(self.mjcf)
        paths["scene"] = p
        if figures:
            paths["distances_figure"] = self.plot_distances(os.path.join(d, "distances.png"))
            paths["paths_figure"] = self.plot_paths(os.path.join(d, "paths.png"))
        return paths
