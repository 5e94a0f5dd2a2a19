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

The run record, its loading and the playback clock live in `robocage.sim.playback`, the
frames of a clip are rendered by `robocage.sim.render.render_run_frames`; this module
re-exports them (it imports both, neither imports it).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from .._video import check_video_path, write_frames
from ..errors import InvalidParameterError, SimulationError
from ._mj import mujoco
from .playback import Clip, Run, check_matches, load_run, one_line, playback_times
from .render import render_run_frames

__all__ = ["Run", "Clip", "load_run", "playback_times", "render_run_frames",
           "render_run", "view_run", "open_viewer", "parse_size"]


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


def render_run(run: Run, path: Any, **kwargs: Any) -> dict:
    """Write a video (``.mp4`` or ``.gif``) of ``run``; return ``path``, frame count, size, fps.

    Keyword arguments are those of `render_run_frames`.
    """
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
        raise SimulationError(f"cannot open the MuJoCo viewer ({one_line(exc)}): render offscreen "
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
