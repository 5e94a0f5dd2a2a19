"""A recorded episode and its playback clock: `Run`, `load_run`, `Clip`, `playback_times`.

`Run` is an episode ready to replay: made from an in-memory `robocage.sim.EpisodeResult`
(`Run.from_result`) or read and checked from a run directory written by ``robocage
simulate --out DIR`` (`load_run`): ``trajectory.npz`` (the MuJoCo ``qpos`` of every
recording tick and the planar series), ``scene.xml`` (the MJCF scene) and ``metrics.json``
(spec, plan positions, eps*, course).

Playback speed is one rule everywhere (`playback_times`): frame ``i`` shows simulated
time ``t_from + i * speed / fps``, so a clip plays in real time at ``speed = 1`` whatever
its frame rate; the MuJoCo renders (`robocage.sim.render`), the viewer
(`robocage.sim.replay`) and the top-view animation (`robocage.viz.sim`) use the same
times. `robocage.sim.replay` re-exports these names.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, LimitExceededError, ResultsFileError
from ._mj import mujoco

__all__ = ["Run", "Clip", "MAX_FRAMES", "load_run", "check_matches", "playback_times"]

_NEEDED = ("t", "qpos")

#: most frames one clip may have (20 minutes at 20 frames/s)
MAX_FRAMES = 24_000


@dataclass(frozen=True, eq=False)
class Run:
    """A recorded episode ready to replay (world frame, SI units).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Recording times (s), increasing.
    qpos : ndarray, shape (T, nq)
        MuJoCo states at those times.
    mjcf : str
        The scene's MJCF text.
    robot_positions : ndarray, shape (k, 2)
        The certified plan's robot positions (object frame).
    eps_star : float or None
        The plan's tolerance (m).
    leader_xy : ndarray, shape (T, 2) or None
        The virtual leader (formation centre); slots are ``leader + robot_positions``.
    course : dict
        Course geometry (``goal_box``, ``x0`` .. ``x3``, ``ridge_height``).
    label : str
        What the run shows (object, robots, period, outcome).
    notes : tuple of str
        Remarks for the user (e.g. how a sweep row was reproduced).
    scene_path : str or None
        The ``scene.xml`` file it was read from (mesh assets resolve next to it).
    """

    t: np.ndarray
    qpos: np.ndarray
    mjcf: str
    robot_positions: np.ndarray
    eps_star: float | None = None
    leader_xy: np.ndarray | None = None
    course: dict = field(default_factory=dict)
    label: str = ""
    notes: tuple[str, ...] = ()
    scene_path: str | None = None

    @classmethod
    def from_result(cls, result: Any) -> Run:
        """Make the run of an in-memory `EpisodeResult`."""
        pos = _first(result, ("robot_positions", "plan_positions"))
        tol = _first(result, ("eps_star", "tolerance"))
        spec = result.spec
        name = _first(spec, ("shape_spec", "object"))
        label = (f"{name}, {len(np.asarray(pos))} robots, period {spec.period * 1000:g} ms: "
                 f"{result.outcome}")
        return cls(t=np.asarray(result.t, dtype=float), qpos=np.asarray(result.qpos, dtype=float),
                   mjcf=result.mjcf, robot_positions=np.asarray(pos, dtype=float),
                   eps_star=None if tol is None else float(tol),
                   leader_xy=np.asarray(result.leader_xy, dtype=float),
                   course=dict(result.course or {}), label=label)

    def model(self) -> Any:
        """Compile the scene into a MuJoCo model."""
        try:
            if self.scene_path is not None:  # relative mesh files resolve next to it
                return mujoco.MjModel.from_xml_path(self.scene_path)
            return mujoco.MjModel.from_xml_string(self.mjcf)
        except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError on bad MJCF
            raise ResultsFileError(f"scene.xml does not load in MuJoCo: {one_line(exc)}") from None

    def slots(self, n: int) -> np.ndarray | None:
        """Return the formation slots (m), shape (k, 2), at recording tick ``n``."""
        if self.leader_xy is None or len(self.leader_xy) <= n:
            return None
        return self.leader_xy[n][None, :] + self.robot_positions

    def ground(self, x: float) -> float:
        """Ground height (m) of the ridge at abscissa ``x``."""
        c = self.course
        try:
            x0, x1, x2, x3, h = (float(c[k]) for k in ("x0", "x1", "x2", "x3", "ridge_height"))
        except (KeyError, TypeError, ValueError):
            return 0.0
        up = min(max((x - x0) / max(x1 - x0, 1e-9), 0.0), 1.0)
        down = min(max((x3 - x) / max(x3 - x2, 1e-9), 0.0), 1.0)
        return h * min(up, down)


def _first(obj: Any, names: tuple[str, ...]) -> Any:
    import warnings

    with warnings.catch_warnings():  # deprecated aliases warn; try the new names first
        warnings.simplefilter("ignore", DeprecationWarning)
        for n in names:
            v = obj.get(n) if isinstance(obj, dict) else getattr(obj, n, None)
            if v is not None:
                return v
    return None


def one_line(exc: BaseException) -> str:
    """Return an exception's message on one line (at most 200 characters), else its type's name."""
    return " ".join(str(exc).split())[:200] or type(exc).__name__


# ------------------------------------------------------------------------------- loading


def load_run(run_dir: Any) -> Run:
    """Read and check a run directory written by ``robocage simulate --out``.

    Raises
    ------
    ResultsFileError
        Missing directory or files, a corrupted ``trajectory.npz``, a scene that does not
        load, or a trajectory that does not match the scene.
    """
    d = os.fspath(run_dir)
    if not os.path.isdir(d):
        raise ResultsFileError(f"run directory {d} does not exist (write one with "
                               "'robocage simulate --out DIR')")
    paths = {name: os.path.join(d, name) for name in ("trajectory.npz", "scene.xml", "metrics.json")}
    for name, p in paths.items():
        if not os.path.isfile(p):
            raise ResultsFileError(f"run directory {d} has no {name}")
    try:
        with np.load(paths["trajectory.npz"], allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise ResultsFileError(f"{paths['trajectory.npz']} is corrupted: {one_line(exc)}") from None
    for k in _NEEDED:
        if k not in arrays:
            raise ResultsFileError(f"{paths['trajectory.npz']} has no {k!r} array")
    try:
        with open(paths["metrics.json"], encoding="utf-8") as fh:
            metrics = json.load(fh)
        with open(paths["scene.xml"], encoding="utf-8") as fh:
            mjcf = fh.read()
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsFileError(f"cannot read run directory {d}: {one_line(exc)}") from None
    if not isinstance(metrics, dict):
        raise ResultsFileError(f"{paths['metrics.json']} is not a JSON object")
    t = arrays["t"].astype(float)
    qpos = arrays["qpos"].astype(float)
    if t.ndim != 1 or qpos.ndim != 2 or len(t) != len(qpos) or len(t) == 0:
        raise ResultsFileError(f"{paths['trajectory.npz']}: t {t.shape} and qpos {qpos.shape} "
                               "do not form a trajectory")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ResultsFileError(f"{paths['trajectory.npz']}: times are not increasing")
    pos = arrays.get("robot_positions", arrays.get("plan_positions"))
    if pos is None:
        pos = _first(metrics, ("robot_positions", "plan_positions"))
    try:
        pos = np.asarray(pos, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        raise ResultsFileError(f"run directory {d} has no plan positions") from None
    spec = metrics.get("spec") or {}
    run = Run(t=t, qpos=qpos, mjcf=mjcf, robot_positions=pos,
              eps_star=_float_or_none(_first(metrics, ("eps_star", "tolerance"))),
              leader_xy=arrays.get("leader_xy"), course=dict(metrics.get("course") or {}),
              label=(f"{_first(spec, ('shape_spec', 'object')) or '?'}, {len(pos)} robots, "
                     f"period {float(spec.get('period', 0)) * 1000:g} ms: "
                     f"{metrics.get('outcome', '?')}"),
              scene_path=os.path.abspath(paths["scene.xml"]))
    check_matches(run, run.model(), where=d)
    return run


def _float_or_none(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def check_matches(run: Run, model: Any, where: str = "the run") -> None:
    """Raise `ResultsFileError` unless the trajectory belongs to ``model``."""
    if run.qpos.shape[1] != model.nq:
        raise ResultsFileError(f"{where}: trajectory has {run.qpos.shape[1]} state values per "
                               f"sample but the scene has {model.nq}")
    k = sum(1 for b in range(model.nbody) if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
            and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b).startswith("robot"))
    if k and k != len(run.robot_positions):
        raise ResultsFileError(f"{where}: the plan has {len(run.robot_positions)} robots but the "
                               f"scene has {k}")


# ------------------------------------------------------------------------------- playback


def playback_times(t: Any, fps: float = 20.0, speed: float = 1.0, t_from: float | None = None,
                   t_to: float | None = None, max_frames: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray, float]:
    """Frame times of a clip and the recorded sample shown in each.

    Frame ``i`` shows simulated time ``t_from + i * speed / fps`` (``n = floor((t_to -
    t_from) * fps / speed) + 1`` frames). With ``max_frames`` fewer frames are taken evenly
    and the frame rate is lowered so the clip keeps the same playback speed.

    Returns
    -------
    times : ndarray, shape (n,)
        Simulated time (s) of each frame.
    index : ndarray of int, shape (n,)
        The last recorded sample at or before each time.
    fps : float
        Frame rate (frames/s) of the clip.

    Examples
    --------
    >>> times, idx, rate = playback_times(np.arange(0, 2.001, 0.016), fps=10, speed=2)
    >>> len(times), rate, float(times[-1])
    (11, 10.0, 2.0)
    """
    ts = np.asarray(t, dtype=float)
    if ts.ndim != 1 or len(ts) == 0:
        raise InvalidParameterError("no recorded samples to play")
    fps = float(fps)
    speed = float(speed)
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidParameterError(f"fps must be > 0, got {fps!r}")
    if not (math.isfinite(speed) and speed > 0):
        raise InvalidParameterError(f"speed must be > 0, got {speed!r}")
    a = float(ts[0]) if t_from is None else float(t_from)
    b = float(ts[-1]) if t_to is None else float(t_to)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InvalidParameterError("--from/--to must be finite")
    a, b = max(a, float(ts[0])), min(b, float(ts[-1]))
    if b < a:
        raise InvalidParameterError(f"empty time window: from {a:g} s to {b:g} s (the run lasts "
                                    f"{float(ts[0]):g} .. {float(ts[-1]):g} s)")
    dt = speed / fps
    n_float = (b - a) / dt
    if n_float > MAX_FRAMES:
        raise LimitExceededError(f"the clip would have {n_float:.3g} frames (limit {MAX_FRAMES}): "
                                 "lower --fps, raise --speed or narrow --from/--to")
    n = int(math.floor(n_float + 1e-9)) + 1
    times = a + dt * np.arange(n)
    if max_frames is not None and n > int(max_frames) >= 1:
        m = int(max_frames)
        pick = np.unique(np.linspace(0, n - 1, m).round().astype(int))
        times = times[pick]
        fps = fps * (len(pick) - 1) / (n - 1) if len(pick) > 1 else fps
    idx = np.clip(np.searchsorted(ts, times + 1e-9, side="right") - 1, 0, len(ts) - 1)
    return times, idx, fps


@dataclass(frozen=True)
class Clip:
    """Which part of a run to play and how fast (see `playback_times`).

    Attributes
    ----------
    fps : float
        Frame rate (frames/s) before the ``max_frames`` cap.
    speed : float
        Playback speed (1 = real time).
    t_from, t_to : float or None
        Time window (s); ``None`` = the whole run.
    max_frames : int or None
        Frame cap (the frame rate drops so the speed stays).
    """

    fps: float = 20.0
    speed: float = 1.0
    t_from: float | None = None
    t_to: float | None = None
    max_frames: int | None = None

    def times(self, t: Any) -> tuple[np.ndarray, np.ndarray, float]:
        """Apply `playback_times` to the recording times ``t`` (s)."""
        return playback_times(t, self.fps, self.speed, self.t_from, self.t_to, self.max_frames)
