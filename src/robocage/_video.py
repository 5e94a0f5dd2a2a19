"""Writing videos: RGB frames as a GIF (Pillow) or an MP4 (imageio-ffmpeg) (private).

The one writer of the simulation's renders (`robocage.sim.render`,
`robocage.sim.replay`) and of the figures' animations (`robocage.viz`); it needs no
matplotlib and no MuJoCo. `robocage.viz.sim` re-exports both functions.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import InvalidParameterError, MissingDependencyError, OutputError

__all__ = ["check_video_path", "write_frames"]


def check_video_path(path: Any) -> str:
    """Check a video path: ``.gif`` or ``.mp4``, and the one output-path policy.

    Missing folders are created when the video is written; special and read-only places
    are refused.

    Raises `InvalidParameterError` for another extension and
    `OutputError` for a path that cannot be written.
    """
    from ._result import check_output_path

    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise InvalidParameterError(f"animation path must end in .gif or .mp4, got {p!r}")
    check_output_path(p, (".gif", ".mp4"), what="video")
    return p


def write_frames(frames: Sequence[np.ndarray], path: Any, fps: float = 15) -> str:
    """Write RGB frames ``(H, W, 3)`` uint8 as a GIF (Pillow) or MP4 (imageio-ffmpeg).

    ``fps`` (frames/s) may be fractional; a GIF stores whole milliseconds per frame.
    """
    p = check_video_path(path)
    if not frames:
        raise InvalidParameterError("no frames to write")
    from ._result import make_parents

    try:
        make_parents(p)
    except OSError as exc:
        raise OutputError(f"video {p}: cannot create its folder ({exc.strerror or exc})") \
            from None
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidParameterError(f"fps must be a finite number > 0, got {fps!r}")
    try:
        if p.lower().endswith(".gif"):
            _write_gif(frames, p, fps)
        else:
            _write_mp4(frames, p, fps)
    except OSError as exc:  # disk full, path vanished, ffmpeg could not open it
        why = " ".join(str(exc).strip().splitlines()[0].split())[:160] if str(exc).strip() else ""
        raise OutputError(f"cannot write video {p}: {why or type(exc).__name__}") from None
    return p


def _write_gif(frames: Sequence[np.ndarray], p: str, fps: float) -> None:
    from PIL import Image

    imgs = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    imgs[0].save(p, save_all=True, append_images=imgs[1:],
                 duration=max(1, int(round(1000 / fps))), loop=0, optimize=False)


def _write_mp4(frames: Sequence[np.ndarray], p: str, fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise MissingDependencyError("MP4 output needs imageio-ffmpeg: pip install "
                                     "'robocage[video]' (or write a .gif)") from exc
    h, w = np.asarray(frames[0]).shape[:2]
    h2, w2 = h - h % 2, w - w % 2
    writer = imageio_ffmpeg.write_frames(p, (w2, h2), fps=fps, macro_block_size=1,
                                         ffmpeg_log_level="quiet")
    writer.send(None)
    try:
        for f in frames:
            writer.send(np.ascontiguousarray(np.asarray(f, dtype=np.uint8)[:h2, :w2]))
    finally:
        writer.close()
