"""Figures and animations of transport episodes (`robocage.sim.EpisodeResult`).

* `plot_distances` - inter-robot distances over time with their initial values as
  horizontal lines (the paper's Figs. 10-13), and each robot's formation error against
  the plan's tolerance eps*.
* `plot_paths` - top view: course (slopes, goal region), leader path, object path,
  robot paths, start and final formations.
* `animate_topview` - the top view as an animation (GIF with Pillow, MP4 with
  imageio-ffmpeg).
* `write_frames`, `check_video_path` - write RGB frames (e.g. MuJoCo offscreen renders)
  as GIF or MP4 (from `robocage._video`, which the simulation uses too).

matplotlib is imported lazily through `robocage.viz.pyplot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._video import check_video_path, write_frames
from ..errors import InvalidParameterError
from . import pyplot, save_figure

__all__ = ["plot_distances", "plot_paths", "plot_episode", "animate_topview", "write_frames",
           "check_video_path"]

_COLOURS = ["#2671d9", "#33b34d", "#e6b31a", "#994dcc", "#1ab3b3", "#cc3380", "#777777",
            "#d9662b"]


def _course_patches(ax, course: dict) -> None:
    import matplotlib.patches as mp

    gx0, gx1, gy0, gy1 = course["goal_box"]
    ax.add_patch(mp.Rectangle((gx0, gy0), gx1 - gx0, gy1 - gy0, color="#33cc4d", alpha=0.2,
                              lw=0, label="goal region"))
    hw = min(course.get("half_width", 3.0), 0.5 * (gy1 - gy0) + 1.5)
    ax.add_patch(mp.Rectangle((course["x0"], -hw), course["x1"] - course["x0"], 2 * hw,
                              color="#a08c73", alpha=0.25, lw=0, label="slopes (0.2 rad)"))
    ax.add_patch(mp.Rectangle((course["x2"], -hw), course["x3"] - course["x2"], 2 * hw,
                              color="#a08c73", alpha=0.25, lw=0))
    ax.add_patch(mp.Rectangle((course["x1"], -hw), course["x2"] - course["x1"], 2 * hw,
                              color="#a08c73", alpha=0.12, lw=0, label="ridge top"))


def _obstacle_patches(ax, result) -> None:
    import matplotlib.patches as mp

    obs = (result.config or {}).get("scene", {}).get("obstacles", [])
    for j, (x, y, r) in enumerate(obs):
        ax.add_patch(mp.Circle((x, y), r, color="#555555", alpha=0.8, lw=0,
                               label="obstacle" if j == 0 else None))


def _outline(shape, pose) -> np.ndarray:
    from ..shapes import transform_points

    if hasattr(shape, "pieces"):  # several pieces: closed rings separated by NaN rows
        out = []
        for p in shape.pieces:
            w = transform_points(np.asarray(p.vertices), pose)
            out.append(np.vstack([w, w[:1], [[np.nan, np.nan]]]))
        return np.vstack(out)[:-1]
    if hasattr(shape, "vertices"):
        v = np.asarray(shape.vertices)
    else:
        a = np.linspace(0, 2 * np.pi, 64)
        v = np.column_stack([shape.radius * np.cos(a), shape.radius * np.sin(a)])
    w = transform_points(v, pose)
    return np.vstack([w, w[:1]])


def _field(obj, *names):
    """Return the first of ``names`` set on ``obj`` (new vocabulary first, then old names)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for n in names:
            v = getattr(obj, n, None)
            if v is not None:
                return v
    return None


def _spec_name(result) -> str:
    return _short_name(str(_field(result.spec, "shape_spec", "object")))


def _eps_star(result):
    return _field(result, "eps_star", "tolerance")


def _episode_title(result) -> str:
    s = result.spec
    k = len(_field(result, "robot_positions", "plan_positions"))
    return (f"{_spec_name(result)}, k = {k}, period {s.period * 1000:g} ms, noise "
            f"{s.noise * 100:g} cm, seed {s.seed}: {result.outcome}")


def plot_distances(result, path=None, ax=None):
    """Inter-robot distances and formation errors over time.

    Parameters
    ----------
    result : EpisodeResult
    path : str or path-like, optional
        Save the figure there (PNG/SVG/PDF) and return the path; else return the figure.
    ax : matplotlib Axes, optional
        Draw only the distance panel into ``ax`` and return it.
    """
    plt = pyplot()
    t = np.asarray(result.t)
    dist = np.asarray(result.distances)
    pairs = np.asarray(result.pairs)
    if ax is not None:
        _distance_panel(ax, t, dist, pairs)
        return ax
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 2]})
    _distance_panel(a1, t, dist, pairs)
    a1.set_title(_episode_title(result), fontsize=10)
    dev = np.asarray(result.deviation)
    for i in range(dev.shape[1] if dev.ndim == 2 else 0):
        a2.plot(t, dev[:, i] * 100, lw=1, color=_COLOURS[i % len(_COLOURS)], label=f"robot {i}")
    eps = _eps_star(result)
    if eps is not None:
        a2.axhline(eps * 100, color="k", ls="--", lw=1,
                   label=f"plan tolerance eps* = {eps * 100:.1f} cm")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("formation error (cm)")
    a2.legend(fontsize=7, ncol=3, loc="upper right")
    a2.grid(alpha=0.3)
    if path is None:
        return fig
    return save_figure(fig, path)


def _distance_panel(ax, t, dist, pairs) -> None:
    for p in range(dist.shape[1] if dist.ndim == 2 else 0):
        c = _COLOURS[p % len(_COLOURS)]
        i, j = pairs[p]
        ax.plot(t, dist[:, p], color=c, lw=1, label=f"d({i},{j})")
        if len(dist):
            ax.axhline(dist[0, p], color=c, lw=0.8, ls=":", alpha=0.9)
    ax.set_ylabel("inter-robot distance (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc="upper right", title="dotted: initial", title_fontsize=7)


def plot_paths(result, path=None, ax=None):
    """Top view of the episode: course, leader, object and robot paths, formations."""
    plt = pyplot()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(10, 4.2))
    _course_patches(ax, result.course)
    _obstacle_patches(ax, result)
    shape = result.spec.shape()
    lead = np.asarray(result.leader_xy)
    ax.plot(lead[:, 0], lead[:, 1], color="k", lw=0.8, ls="--", label="leader path")
    obj = np.asarray(result.object_pose)
    ax.plot(obj[:, 0], obj[:, 1], color="#d9402b", lw=1.5, label="object path")
    rob = np.asarray(result.robot_xy)
    r = result.spec.robot_radius
    for i in range(rob.shape[1] if rob.ndim == 3 else 0):
        c = _COLOURS[i % len(_COLOURS)]
        ax.plot(rob[:, i, 0], rob[:, i, 1], color=c, lw=0.8, alpha=0.8)
    for idx, alpha in ((0, 0.35), (len(obj) - 1, 0.9)):
        if len(obj) == 0:
            break
        o = _outline(shape, obj[idx])
        ax.fill(o[:, 0], o[:, 1], color="#d9402b", alpha=alpha * 0.5, lw=0)
        for i in range(rob.shape[1]):
            ax.add_patch(plt.Circle(tuple(rob[idx, i]), r, color=_COLOURS[i % len(_COLOURS)],
                                    alpha=alpha))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    if not own:
        return ax
    ax.set_title(_episode_title(result), fontsize=10)
    if path is None:
        return fig
    return save_figure(fig, path)


def plot_episode(result, path=None):
    """Top view and inter-robot distances in one figure."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 8))
    plot_paths(result, ax=a1)
    plot_distances(result, ax=a2)
    a2.set_xlabel("time (s)")
    a1.set_title(_episode_title(result), fontsize=10)
    if path is None:
        return fig
    return save_figure(fig, path)


def animate_topview(result, path, fps: float = 10, max_frames: int | None = 150,  # noqa: PLR0913
                    size: tuple[int, int] = (1152, 480), speed: float = 1.0,
                    t_from: float | None = None, t_to: float | None = None,
                    *, progress: Any = None) -> str:
    """Top-view animation of an episode (GIF or MP4, by the extension of ``path``).

    Parameters
    ----------
    result : EpisodeResult
    path : path
        ``.gif`` or ``.mp4``.
    fps : float
        Frame rate (frames/s) before the ``max_frames`` cap.
    max_frames : int or None
        At most this many frames; the frame rate drops so the playback speed stays.
    size : (int, int)
        ``(width, height)`` in pixels (width at least 960 by default).
    speed : float
        Playback speed: 1 = real time (the MuJoCo render uses the same frame times, see
        `robocage.sim.playback.playback_times`).
    t_from, t_to : float, optional
        Time window (s).
    progress : callable, optional
        Called as ``progress(done, total)`` after each frame (the CLI prints it).
    """
    from ..sim.playback import playback_times

    check_video_path(path)
    plt = pyplot()
    t = np.asarray(result.t)
    if len(t) == 0:
        raise InvalidParameterError("the episode has no recorded samples to animate")
    times, idx, rate = playback_times(t, fps, speed, t_from, t_to, max_frames)
    w_px, h_px = (int(v) for v in size)
    if not (16 <= w_px <= 4096 and 16 <= h_px <= 4096):
        raise InvalidParameterError(f"animation size must be within 16..4096 pixels, got {size}")
    shape = result.spec.shape()
    rob = np.asarray(result.robot_xy)
    obj = np.asarray(result.object_pose)
    r = result.spec.robot_radius
    dpi = 96
    fig, ax = plt.subplots(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
    _course_patches(ax, result.course)
    _obstacle_patches(ax, result)
    lead = np.asarray(result.leader_xy)
    ax.plot(lead[:, 0], lead[:, 1], color="k", lw=0.6, ls="--")
    xs = np.concatenate([rob[..., 0].ravel(), obj[:, 0], lead[:, 0]])
    ys = np.concatenate([rob[..., 1].ravel(), obj[:, 1], lead[:, 1]])
    ok = np.isfinite(xs) & np.isfinite(ys)
    pad = 0.5 + r
    ax.set_xlim(float(xs[ok].min()) - pad, float(max(xs[ok].max(), result.course["goal_box"][1])) + pad)
    ax.set_ylim(float(ys[ok].min()) - pad - 0.5, float(ys[ok].max()) + pad + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    (trail,) = ax.plot([], [], color="#d9402b", lw=1)
    (body,) = ax.fill([], [], color="#d9402b", alpha=0.6, lw=0)
    circles = [plt.Circle((0, 0), r, color=_COLOURS[i % len(_COLOURS)]) for i in range(rob.shape[1])]
    for c in circles:
        ax.add_patch(c)
    name = _spec_name(result)
    title = ax.set_title(f"{name}  t = {times[-1]:6.2f} s  ({result.outcome} at the end)",
                         fontsize=10)
    fig.tight_layout()  # once, with the longest title: later titles fit as well
    frames = []
    for tt, n in zip(times, idx, strict=True):
        o = _outline(shape, obj[n]) if np.all(np.isfinite(obj[n])) else np.zeros((0, 2))
        body.set_xy(o if len(o) else np.zeros((1, 2)))
        trail.set_data(obj[: n + 1, 0], obj[: n + 1, 1])
        for i, c in enumerate(circles):
            c.center = tuple(rob[n, i])
        title.set_text(f"{name}  t = {tt:6.2f} s  ({result.outcome} at the end)")
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        if progress is not None:
            progress(len(frames), len(times))
    plt.close(fig)
    return write_frames(frames, path, fps=rate)


def _short_name(spec: str, limit: int = 40) -> str:
    """Shorten a spec for a title (a polygon's vertex list becomes its vertex count)."""
    s = str(spec)
    if s.startswith("polygon:"):
        return f"polygon, {s.count(';') + 1} vertices"
    return s if len(s) <= limit else s[: limit - 3] + "..."
