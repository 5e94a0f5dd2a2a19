"""MuJoCo offscreen rendering of a recorded episode (replay of the stored ``qpos``).

Needs an OpenGL context: set ``MUJOCO_GL=egl`` (or ``osmesa``) on a headless machine
before importing mujoco. About 12-15 frames/s at 320x240 on a CPU-only machine. The
renderer is always closed, also on error.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, SimulationError
from ._mj import mujoco

__all__ = ["render_frames", "render_video"]


def render_frames(result: Any, width: int = 320, height: int = 240, camera: str = "follow",
                  max_frames: int = 150) -> list[np.ndarray]:
    """Render frames of an :class:`~robocage.sim.EpisodeResult` from its stored states.

    Parameters
    ----------
    result : EpisodeResult
    width, height : int
        Image size (pixels), at most 640 x 480 (the scene's offscreen buffer).
    camera : str
        ``"follow"`` (tracks the object) or ``"overview"`` (fixed, whole course).
    max_frames : int
        Frames evenly spaced in simulated time.

    Returns
    -------
    list of ndarray, each (height, width, 3) uint8

    Raises
    ------
    SimulationError
        No OpenGL context (e.g. ``MUJOCO_GL`` unset on a headless machine).
    """
    if not (0 < int(width) <= 640 and 0 < int(height) <= 480):
        raise InvalidParameterError(f"render size must be within 640x480, got {width}x{height}")
    qpos = np.asarray(result.qpos)
    if len(qpos) == 0:
        raise InvalidParameterError("the episode has no recorded states to render")
    model = mujoco.MjModel.from_xml_string(result.mjcf)
    if model.nq != qpos.shape[1]:
        raise InvalidParameterError("recorded states do not match the episode's scene")
    try:
        cam = model.camera(camera).id
    except KeyError:
        raise InvalidParameterError(f"unknown camera {camera!r} (use follow or overview)") from None
    data = mujoco.MjData(model)
    idx = np.unique(np.linspace(0, len(qpos) - 1, min(int(max_frames), len(qpos))).round().astype(int))
    try:
        with warnings.catch_warnings():  # GLFW warns before failing without a display
            warnings.simplefilter("ignore")
            renderer = mujoco.Renderer(model, int(height), int(width))
    except Exception as exc:  # noqa: BLE001 - any GL failure
        raise SimulationError(f"MuJoCo offscreen rendering unavailable ({type(exc).__name__}: "
                              f"{exc}); set MUJOCO_GL=egl or osmesa") from None
    frames = []
    try:
        for n in idx:
            q = qpos[n]
            if not np.all(np.isfinite(q)):
                break
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return frames


def render_video(result: Any, path, fps: int = 10, **kwargs: Any) -> str:
    """Render with :func:`render_frames` and write a GIF or MP4 to ``path``."""
    from ..viz.sim import write_frames

    return write_frames(render_frames(result, **kwargs), path, fps=fps)
