"""MuJoCo offscreen rendering: recorded episodes, replays and environment frames.

Needs an OpenGL context: set ``MUJOCO_GL=egl`` (or ``osmesa``) on a headless machine
before importing mujoco. About 10-15 frames/s at 960 x 540 on a CPU-only machine. Every
renderer is closed, also on error.

Cameras (`FrameRenderer`):

``follow``
    From above at an angle (55 degrees down, from the -y side, the goal to the right),
    centred on the formation and distanced so that every robot and the object are in the
    picture.
``top``
    The same view angle, fixed for the whole clip, framed on a given region (the whole
    run for a replay).
any other name
    A camera of the model (the scenes carry ``overview`` and ``follow``).

Overlays (`Overlays`): the planned slots, the certified eps* disk around each slot
and the goal region, drawn as flat translucent markers.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._video import check_video_path, write_frames
from ..errors import InvalidParameterError, SimulationError
from ._mj import mujoco
from .playback import Clip, Run, check_matches

__all__ = ["Overlays", "FrameRenderer", "render_run_frames", "render_frames", "render_video",
           "frame_camera"]

_ELEVATION = -55.0  # degrees: camera looks down at this angle
_AZIMUTH = 90.0  # degrees: looking along +y, so +x (towards the goal) is to the right
_FOVY = 45.0  # degrees: MuJoCo's default vertical field of view


@dataclass(frozen=True)
class Overlays:
    """Markers drawn over a frame (world frame, metres).

    Attributes
    ----------
    slots : ndarray, shape (k, 2) or None
        Planned robot positions at this instant.
    eps_star : float or None
        Radius of the certified tolerance disk around each slot.
    goal_box : (xmin, xmax, ymin, ymax) or None
        The goal region.
    ground : callable or None
        Ground height (m) at abscissae x (the ridge), for placing the markers.
    """

    slots: np.ndarray | None = None
    eps_star: float | None = None
    goal_box: tuple[float, float, float, float] | None = None
    ground: Any = None


def frame_camera(points_xy: np.ndarray, aspect: float, z: float = 0.2,
                 margin: float = 0.7) -> dict:
    """Free-camera parameters framing ``points_xy`` (m, shape (N, 2)) from above at an angle.

    Returns ``lookat`` (3,), ``distance`` (m), ``azimuth`` and ``elevation`` (degrees).
    The distance keeps every point, padded by ``margin`` metres, inside the vertical and
    horizontal field of view (``aspect`` = width / height).

    Examples
    --------
    >>> cam = frame_camera(np.array([[-1.0, 0.0], [1.0, 0.0]]), aspect=16 / 9)
    >>> cam["lookat"].tolist(), cam["elevation"]
    ([0.0, 0.0, 0.2], -55.0)
    """
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) == 0:
        p = np.zeros((1, 2))
    lo, hi = p.min(axis=0), p.max(axis=0)
    c = 0.5 * (lo + hi)
    half_x = 0.5 * float(hi[0] - lo[0]) + margin
    half_y = 0.5 * float(hi[1] - lo[1]) + margin
    tv = math.tan(math.radians(_FOVY) / 2)
    th = tv * max(aspect, 1e-3)
    # the ground depth (y) is foreshortened by sin(elevation)
    se = math.sin(math.radians(-_ELEVATION))
    dist = max(half_x / th, half_y * se / tv, 1.0) * 1.15
    return {"lookat": np.array([c[0], c[1], z]), "distance": dist, "azimuth": _AZIMUTH,
            "elevation": _ELEVATION}


def _gl_error(exc: BaseException) -> SimulationError:
    return SimulationError(f"MuJoCo offscreen rendering unavailable ({type(exc).__name__}: "
                           f"{exc}); set MUJOCO_GL=egl or osmesa")


class FrameRenderer:
    """An offscreen MuJoCo renderer with the cameras and overlays above.

    Parameters
    ----------
    model : mujoco.MjModel
        Its offscreen buffer is enlarged to ``width x height`` if needed.
    width, height : int
        Frame size (pixels), 16 .. 4096.

    Raises
    ------
    SimulationError
        No OpenGL context.
    """

    def __init__(self, model: Any, width: int, height: int) -> None:
        w, h = int(width), int(height)
        if not (16 <= w <= 4096 and 16 <= h <= 4096):
            raise InvalidParameterError(f"frame size must be within 16..4096 pixels, got {w}x{h}")
        self.model, self.width, self.height = model, w, h
        g = model.vis.global_
        g.offwidth = max(int(g.offwidth), w)
        g.offheight = max(int(g.offheight), h)
        try:
            with warnings.catch_warnings():  # GLFW warns before failing without a display
                warnings.simplefilter("ignore")
                self._r = mujoco.Renderer(model, h, w)
        except Exception as exc:  # noqa: BLE001 - any GL failure
            raise _gl_error(exc) from None
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE

    def render(self, data: Any, camera: str = "follow", robots_xy: Any = None,
               frame_on: Any = None, overlays: Overlays | None = None,
               segmentation: bool = False) -> np.ndarray:
        """One RGB frame, shape ``(height, width, 3)`` uint8.

        ``robots_xy`` (k, 2) frames the ``follow`` camera (with the object position);
        ``frame_on`` (N, 2) frames the ``top`` camera. With ``segmentation`` the result is
        instead the id of the model geom seen at each pixel, shape ``(height, width)``
        (-1: background or an overlay).
        """
        if camera in ("follow", "top"):
            if camera == "top" and frame_on is not None:
                pts = np.asarray(frame_on, dtype=float).reshape(-1, 2)
            else:
                obj = np.asarray(data.xpos[self._object_body()][:2]).reshape(1, 2)
                rob = np.zeros((0, 2)) if robots_xy is None else np.asarray(robots_xy).reshape(-1, 2)
                pts = np.vstack([rob, obj])
            p = frame_camera(pts, self.width / self.height)
            cam = self._cam
            cam.lookat[:] = p["lookat"]
            cam.distance, cam.azimuth, cam.elevation = p["distance"], p["azimuth"], p["elevation"]
            self._r.update_scene(data, camera=cam)
        else:
            try:
                cid = self.model.camera(camera).id
            except KeyError:
                raise InvalidParameterError(f"unknown camera {camera!r} (use top, follow or a "
                                            "camera of the scene)") from None
            self._r.update_scene(data, camera=cid)
        if overlays is not None:
            _draw_overlays(self._r.scene, overlays)
        if not segmentation:
            return self._r.render().copy()
        self._r.enable_segmentation_rendering()
        try:
            seg = self._r.render().copy()
        finally:
            self._r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return ids

    def _object_body(self) -> int:
        try:
            return int(self.model.body("object").id)
        except KeyError:
            return 0

    def close(self) -> None:
        """Release the GL context."""
        r = getattr(self, "_r", None)
        if r is not None:
            r.close()
            self._r = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _add_geom(scn: Any, gtype: Any, size: list, pos: list, rgba: list) -> None:
    if scn.ngeom >= scn.maxgeom:
        return
    mujoco.mjv_initGeom(scn.geoms[scn.ngeom], gtype, np.asarray(size, dtype=float),
                        np.asarray(pos, dtype=float), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    scn.ngeom += 1


def _draw_overlays(scn: Any, ov: Overlays) -> None:
    ground = ov.ground or (lambda _x: 0.0)
    if ov.goal_box is not None:
        x0, x1, y0, y1 = ov.goal_box
        _add_geom(scn, mujoco.mjtGeom.mjGEOM_BOX, [(x1 - x0) / 2, (y1 - y0) / 2, 0.003],
                  [(x0 + x1) / 2, (y0 + y1) / 2, 0.004], [0.1, 0.8, 0.2, 0.35])
    if ov.slots is not None:
        for x, y in np.asarray(ov.slots, dtype=float).reshape(-1, 2):
            if not (math.isfinite(x) and math.isfinite(y)):
                continue
            z = float(ground(x)) + 0.01
            if ov.eps_star:
                _add_geom(scn, mujoco.mjtGeom.mjGEOM_CYLINDER, [float(ov.eps_star), 0.004, 0],
                          [x, y, z + 0.3], [1.0, 0.9, 0.1, 0.45])
            _add_geom(scn, mujoco.mjtGeom.mjGEOM_SPHERE, [0.02, 0, 0], [x, y, z + 0.3],
                      [0.1, 0.1, 0.1, 0.9])


def render_run_frames(run: Run, width: int = 960, height: int = 540, camera: str = "follow",
                      clip: Clip | None = None, overlays: bool = True, progress: Any = None
                      ) -> tuple[list[np.ndarray], float]:
    """Render the frames of a clip of ``run``.

    Returns the frames, each ``(height, width, 3)`` uint8, and the clip's frame rate.
    ``progress``, if given, is called as ``progress(done, total)`` after each frame.
    """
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


def render_frames(result: Any, width: int = 960, height: int = 540, camera: str = "follow",
                  max_frames: int | None = 150, fps: float = 10.0, speed: float = 1.0,
                  overlays: bool = False) -> list[np.ndarray]:
    """Render frames of an `EpisodeResult` from its stored states.

    Frames are at the playback times of `robocage.sim.playback.playback_times` (real
    time at ``fps`` divided by ``speed``, at most ``max_frames``), the same times the
    top-view animation uses.

    Returns
    -------
    list of ndarray, each (height, width, 3) uint8

    Raises
    ------
    SimulationError
        No OpenGL context (e.g. ``MUJOCO_GL`` unset on a headless machine).
    """
    run = Run.from_result(result)
    frames, _ = render_run_frames(run, width=width, height=height, camera=camera,
                                  clip=Clip(fps=fps, speed=speed, max_frames=max_frames),
                                  overlays=overlays)
    return frames


def render_video(result: Any, path: Any, fps: float = 10.0, max_frames: int | None = 150,
                 speed: float = 1.0, **kwargs: Any) -> str:
    """Render like `render_frames` and write a GIF or MP4 to ``path``.

    The clip plays at the same speed as `robocage.viz.sim.animate_topview` with the
    same ``fps``, ``max_frames`` and ``speed``.
    """
    check_video_path(path)
    run = Run.from_result(result)
    frames, rate = render_run_frames(run, clip=Clip(fps=fps, speed=speed, max_frames=max_frames),
                                     **kwargs)
    return write_frames(frames, path, fps=rate)
