"""Replay of recorded transport episodes: load, check, render to video, view.

A run directory written by ``robocage simulate --out DIR`` (or
`robocage.sim.EpisodeResult.save_run`) holds ``trajectory.npz`` (the MuJoCo ``qpos`` of
every recording tick and the planar series), ``scene.xml`` (the MJCF scene) and
``metrics.json`` (spec, plan positions, eps*, course). `load_run` reads and checks
it (`robocage.cli.replay.run_from_results` re-runs one episode row of a sweep
results file deterministically instead). `render_run` writes a video,
`view_run` plays it in MuJoCo's passive viewer.

Playback speed is one rule everywhere (`playback_times`): frame ``i`` shows simulated
time ``t_from + i * speed / fps``, so a clip plays in real time at ``speed = 1`` whatever
its frame rate; the top-view animation uses the same times.
"""

from __future__ import annotations

import json
import math
import os
import time
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, LimitExceededError, ResultsFileError, SimulationError
from ._mj import mujoco

__all__ = ["Run", "Clip", "load_run", "playback_times", "render_run_frames",
           "render_run", "view_run", "open_viewer", "parse_size"]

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
            raise ResultsFileError(f"scene.xml does not load in MuJoCo: {_line(exc)}") from None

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


def _line(exc: BaseException) -> str:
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
        raise ResultsFileError(f"{paths['trajectory.npz']} is corrupted: {_line(exc)}") from None
    for k in _NEEDED:
        if k not in arrays:
            raise ResultsFileError(f"{paths['trajectory.npz']} has no {k!r} array")
    try:
        with open(paths["metrics.json"], encoding="utf-8") as fh:
            metrics = json.load(fh)
        with open(paths["scene.xml"], encoding="utf-8") as fh:
            mjcf = fh.read()
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsFileError(f"cannot read run directory {d}: {_line(exc)}") from None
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


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(W, H)`` pixels (16 .. 4096 each).

    >>> parse_size("960x540")
    (960, 540)
    """
    try:
        w_s, h_s = str(text).lower().split("x")
        w, h = int(w_s), int(h_s)
    except ValueError:
        raise InvalidParameterError(f"size must be WxH in pixels (e.g. 960x540), got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InvalidParameterError(f"size must be within 16..4096 pixels, got {text!r}")
    return w, h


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


def render_run_frames(run: Run, width: int = 960, height: int = 540, camera: str = "follow",
                      clip: Clip | None = None, overlays: bool = True, progress: Any = None
                      ) -> tuple[list[np.ndarray], float]:
    """Render the frames of a clip of ``run``.

    Returns the frames, each ``(height, width, 3)`` uint8, and the clip's frame rate.
    ``progress``, if given, is called as ``progress(done, total)`` after each frame.
    """
    from .render import FrameRenderer, Overlays

    times, idx, rate = (clip or Clip()).times(run.t)
    model = run.model()
    check_matches(run, model)
    data = mujoco.MjData(model)
    nrob = len(run.robot_positions)
    qadr = _robot_qadr(model, nrob)
    origin = np.array([model.body(f"robot{i}").pos[:2] for i in range(nrob)]) if qadr is not None else None
    frame_on = None
    if camera == "top":
        frame_on = _all_positions(run, model, qadr, origin)
    goal = run.course.get("goal_box")
    frames: list[np.ndarray] = []
    with FrameRenderer(model, width, height) as fr:
        for n in idx:
            q = run.qpos[n]
            if not np.all(np.isfinite(q)):
                break
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            rob = None if qadr is None else origin + q[qadr]
            ov = (Overlays(slots=run.slots(int(n)), eps_star=run.eps_star,
                           goal_box=None if goal is None else tuple(goal), ground=run.ground)
                  if overlays else None)
            frames.append(fr.render(data, camera=camera, robots_xy=rob, frame_on=frame_on,
                                    overlays=ov))
            if progress is not None:
                progress(len(frames), len(idx))
    if not frames:
        raise SimulationError("the run has no finite state to render")
    return frames, rate


def _robot_qadr(model: Any, k: int) -> np.ndarray | None:
    try:
        return np.array([[model.jnt_qposadr[model.joint(f"robot{i}_{a}").id] for a in "xy"]
                         for i in range(k)])
    except KeyError:
        return None


def _all_positions(run: Run, model: Any, qadr: Any, origin: Any) -> np.ndarray:
    pts = [run.qpos[:, :2]]
    try:
        oq = int(model.jnt_qposadr[model.joint("object").id])
        pts = [run.qpos[:, oq:oq + 2]]
    except KeyError:
        pass
    if qadr is not None:
        pts.append((origin[None] + run.qpos[:, qadr]).reshape(-1, 2))
    return np.vstack(pts)


def render_run(run: Run, path: Any, **kwargs: Any) -> dict:
    """Write a video (``.mp4`` or ``.gif``) of ``run``; return ``path``, frame count, size, fps.

    Keyword arguments are those of `render_run_frames`.
    """
    from ..viz.sim import check_video_path, write_frames

    check_video_path(path)
    frames, rate = render_run_frames(run, **kwargs)
    out = write_frames(frames, path, fps=rate)
    h, w = frames[0].shape[:2]
    return {"path": out, "frames": len(frames), "width": int(w), "height": int(h), "fps": rate}


# ------------------------------------------------------------------------------- viewer


def _has_display() -> bool:
    import sys

    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_viewer(model: Any, data: Any, key_callback: Any = None) -> Any:
    """MuJoCo's passive viewer on ``model``/``data``.

    Raises
    ------
    SimulationError
        No display (one line naming the offscreen alternative).
    """
    if not _has_display():
        raise SimulationError("no display for the MuJoCo viewer (DISPLAY is unset): render "
                              "offscreen with --video out.mp4 instead")
    try:
        import mujoco.viewer as mjv

        return mjv.launch_passive(model, data, key_callback=key_callback)
    except Exception as exc:  # noqa: BLE001 - any GLFW/display failure
        raise SimulationError(f"cannot open the MuJoCo viewer ({_line(exc)}): render offscreen "
                              "with --video out.mp4 instead") from None


def view_run(run: Run, speed: float = 1.0, t_from: float | None = None,
             t_to: float | None = None) -> None:
    """Play ``run`` in the passive viewer in real time times ``speed``.

    Keys: space pauses, ``+``/``-`` double or halve the speed; closing the window ends.
    """
    times, _, _ = playback_times(run.t, 1.0, 1.0, t_from, t_to)  # checks the window
    if not (math.isfinite(float(speed)) and speed > 0):
        raise InvalidParameterError(f"speed must be > 0, got {speed!r}")
    model = run.model()
    check_matches(run, model)
    data = mujoco.MjData(model)
    state = {"paused": False, "speed": float(speed)}

    def keys(code: int) -> None:
        if code == 32:
            state["paused"] = not state["paused"]
        elif code in (61, 334):  # '=' / '+' and keypad +
            state["speed"] *= 2.0
        elif code in (45, 333):
            state["speed"] /= 2.0

    viewer = open_viewer(model, data, key_callback=keys)
    try:
        sim_t, wall = float(times[0]), time.perf_counter()
        t_end = float(run.t[-1]) if t_to is None else min(float(t_to), float(run.t[-1]))
        while viewer.is_running():
            n = int(np.clip(np.searchsorted(run.t, sim_t, side="right") - 1, 0, len(run.t) - 1))
            with viewer.lock():
                data.qpos[:] = run.qpos[n]
                mujoco.mj_forward(model, data)
            viewer.sync()
            if sim_t >= t_end:
                break  # the last state has been shown
            time.sleep(1 / 60)
            now = time.perf_counter()
            if not state["paused"]:
                sim_t = min(t_end, sim_t + (now - wall) * state["speed"])
            wall = now
    finally:
        viewer.close()
