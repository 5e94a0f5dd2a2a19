"""Top views of a world and of a task plan in it (m, world frame).

`plot_world`: the floor, walls (dark) and obstacles (grey), terrain patches shaded by
slope (up warm, down cool, flat tops light), the object's start pose (an arrow for its
heading), the goal region (green) and the robots' given starts.
`plot_task`: the world, the object at its start with the slots and standoff points,
each robot's gather path, the route of the object (the footprint drawn at its waypoints and
at sampled poses) and, when certified, the route's poses coloured by eps*.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import fill_geometry, pyplot

__all__ = ["plot_world", "plot_task", "animate_task", "plot_worlds_report"]


def _draw_world(ax: Any, world: Any) -> None:
    import shapely

    xmin, ymin, xmax, ymax = world.bounds
    ax.add_patch(pyplot().Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False,
                                    edgecolor="black", linewidth=1.2))
    for patch in world.terrain_patches():
        colour = "#e8c79a" if patch.slope > 0 else "#9ac3e8" if patch.slope < 0 else "#efe6d2"
        fill_geometry(ax, shapely.Polygon(patch.polygon), facecolor=colour, edgecolor="#b09a7a",
                      linewidth=0.5, zorder=0)
        c = np.asarray(patch.polygon).mean(axis=0)
        if patch.slope != 0:
            ax.text(c[0], c[1], f"{patch.part} {abs(patch.slope):g} rad", ha="center", va="center",
                    fontsize=7, color="#5a4a3a", zorder=1)
    for s in world.walls:
        fill_geometry(ax, s.geometry(), facecolor="#444444", edgecolor="black", zorder=2)
    for s in world.obstacles:
        fill_geometry(ax, s.geometry(), facecolor="#999999", edgecolor="#555555", zorder=2)
        c = np.asarray(s.polygon).mean(axis=0)
        ax.text(c[0], c[1], s.name, ha="center", va="center", fontsize=6, color="white", zorder=3)
    fill_geometry(ax, shapely.Polygon(world.goal), facecolor="#5cb85c", alpha=0.35,
                  edgecolor="#2d7a2d", zorder=1)
    g = np.asarray(world.goal).mean(axis=0)
    ax.text(g[0], g[1], "goal", ha="center", va="center", fontsize=8, color="#1d5a1d", zorder=3)
    x, y, th = world.object_pose
    ax.annotate("", xy=(x + 0.4 * math.cos(th), y + 0.4 * math.sin(th)), xytext=(x, y),
                arrowprops=dict(arrowstyle="->", color="#c0392b", lw=1.5), zorder=6)
    ax.plot([x], [y], "o", color="#c0392b", ms=4, zorder=6)
    ax.set_xlim(xmin - 0.3, xmax + 0.3)
    ax.set_ylim(ymin - 0.3, ymax + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_world(world: Any, ax: Any = None, *, robot_starts: Any = None, shape: Any = None) -> Any:
    """Draw the top view of ``world`` (module docstring); return the Figure.

    ``robot_starts`` (k, 2) (m) are drawn as robot disks of radius 0.15 m; ``shape`` draws the
    object at its start pose.
    """
    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(8, 6))
    ax = ax if ax is not None else fig.add_subplot(111)
    _draw_world(ax, world)
    if shape is not None:
        fill_geometry(ax, shape.to_shapely(world.object_pose), facecolor="#e74c3c", alpha=0.6,
                      edgecolor="#922b21", zorder=4)
    starts = world.given_starts if robot_starts is None else np.asarray(robot_starts)
    if starts is not None:
        for i, p in enumerate(starts):
            ax.add_patch(plt.Circle(tuple(p), 0.15, facecolor="#3498db", edgecolor="#1f618d",
                                    zorder=5))
            ax.text(p[0], p[1], str(i), ha="center", va="center", fontsize=6, color="white", zorder=6)
    ax.set_title(f"world {world.name}", fontsize=10)
    return fig


def plot_task(task: Any, ax: Any = None) -> Any:
    """Draw the top view of a `robocage.world.TaskPlan` (module docstring); return the Figure."""
    import shapely

    from ..world.route import footprint_at, sample_route

    plt = pyplot()
    fig = ax.figure if ax is not None else plt.figure(figsize=(9, 7))
    ax = ax if ax is not None else fig.add_subplot(111)
    world = task.world
    pl = task.plan
    r = pl.robot_radius
    _draw_world(ax, world)
    route = task.route
    if route.found:
        for p in sample_route(route.poses, spacing=0.5, angle=0.3):
            fill_geometry(ax, shapely.Polygon(footprint_at(route.footprint, p)), facecolor="none",
                          edgecolor="#8e44ad", linewidth=0.4, alpha=0.5, zorder=3)
        ax.plot(route.poses[:, 0], route.poses[:, 1], "-", color="#8e44ad", lw=1.5, zorder=4,
                label=f"route ({route.length:.2f} m, heading {route.heading})")
        last = route.poses[-1]
        fill_geometry(ax, pl.shape.to_shapely(tuple(last)), facecolor="#e74c3c", alpha=0.3,
                      edgecolor="#922b21", zorder=4)
    elif route.passage is not None:
        ps = route.passage
        ax.plot([ps.where[0]], [ps.where[1]], "x", color="red", ms=12, mew=2.5, zorder=7,
                label=f"narrowest passage {ps.width:.2f} m (formation >= {ps.formation_min_width:.2f} m)")
    cert = task.certificate
    if cert is not None:
        sc = ax.scatter(cert.poses[:, 0], cert.poses[:, 1], c=cert.eps_star * 1000, s=8,
                        cmap="viridis", zorder=5)
        fig.colorbar(sc, ax=ax, shrink=0.6, label="eps* along the route (mm)")
        q = cert.eps_star_min_pose
        ax.plot([q[0]], [q[1]], "v", color="black", ms=7, zorder=7,
                label=f"least eps* {cert.eps_star_min * 1000:.1f} mm")
    fill_geometry(ax, pl.shape.to_shapely(world.object_pose), facecolor="#e74c3c", alpha=0.6,
                  edgecolor="#922b21", zorder=4)
    g = task.gather
    if g is not None and len(g.slots):
        for path in g.paths:
            ax.plot(path.waypoints[:, 0], path.waypoints[:, 1], "--", color="#2874a6", lw=1,
                    zorder=5)
        for i, (s, o) in enumerate(zip(g.slots, g.standoffs)):
            ax.add_patch(plt.Circle(tuple(s), r, facecolor="#3498db", edgecolor="#1f618d",
                                    alpha=0.9, zorder=6))
            ax.add_patch(plt.Circle(tuple(o), r, facecolor="none", edgecolor="#1f618d",
                                    linestyle=":", zorder=6))
            ax.text(s[0], s[1], str(i), ha="center", va="center", fontsize=6, color="white", zorder=7)
        for p in g.starts:
            ax.add_patch(plt.Circle(tuple(p), r, facecolor="#aed6f1", edgecolor="#1f618d", zorder=5))
    ax.set_title(f"task in {world.name}: {task.status} (robot_count {pl.robot_count}, "
                 f"planar_mode {pl.shape.planar_mode})", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, ncol=2)
    return fig


def animate_task(task: Any, episode: Any, path: Any, *, fps: float = 20.0, speedup: float = 20.0,
                 dpi: int = 80) -> str:
    """Write a top-view animation (GIF or MP4) of a simulated task; return the path.

    ``episode`` is a `robocage.sim.task_episode.TaskEpisodeResult` (its recorded
    series); one frame every ``speedup / fps`` simulated seconds.
    """
    from matplotlib.patches import Polygon as MplPolygon

    from .sim import check_video_path, write_frames

    p = check_video_path(path)
    plt = pyplot()
    fig = plt.figure(figsize=(8, 6), dpi=dpi)
    ax = fig.add_subplot(111)
    _draw_world(ax, task.world)
    if task.route.found:
        ax.plot(task.route.poses[:, 0], task.route.poses[:, 1], "-", color="#8e44ad", lw=1, zorder=3)
    r = task.plan.robot_radius
    t = np.asarray(episode.times)
    xy = np.asarray(episode.robot_xy)
    poses = np.asarray(episode.object_pose)
    outline = np.asarray(task.plan.shape.to_shapely().exterior.coords)
    obj = MplPolygon(outline, closed=True, facecolor="#e74c3c", alpha=0.7, edgecolor="#922b21", zorder=5,
                     animated=True)
    ax.add_patch(obj)
    disks = [plt.Circle((0, 0), r, facecolor="#3498db", edgecolor="#1f618d", zorder=6, animated=True)
             for _ in range(xy.shape[1])]
    for d in disks:
        ax.add_patch(d)
    title = ax.text(0.5, 1.02, "", transform=ax.transAxes, ha="center", va="bottom", fontsize=9,
                    animated=True)
    fig.canvas.draw()  # the background once; the moving artists are blitted over it
    background = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    step = max(1, int(round(speedup / fps / max(float(np.median(np.diff(t))) if len(t) > 1 else 1.0, 1e-9))))
    idx = list(range(0, len(t), step))
    if idx and idx[-1] != len(t) - 1:
        idx.append(len(t) - 1)
    for q in idx:
        x, y, th = poses[q]
        c, s = math.cos(th), math.sin(th)
        obj.set_xy(outline @ np.array([[c, s], [-s, c]]) + np.array([x, y]))
        for d, pxy in zip(disks, xy[q]):
            d.center = (float(pxy[0]), float(pxy[1]))
        title.set_text(f"{task.world.name}: t = {t[q]:5.1f} s  ({episode.controller}, "
                       f"period {episode.period * 1000:.0f} ms)  {episode.outcome if q == idx[-1] else ''}")
        fig.canvas.restore_region(background)
        for artist in (obj, *disks, title):
            ax.draw_artist(artist)
        frames.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    plt.close(fig)
    return write_frames(frames, p, fps=fps)


def plot_worlds_report(summary: dict) -> Any:
    """Draw the delivered fraction per world and object, one panel per controller.

    Bars per control period with their 95 % Wilson intervals; tasks that could not be
    planned are listed under the panels. Returns the Figure.
    """
    plt = pyplot()
    cells = summary["cells"]
    ctrls = sorted({c["controller"] for c in cells}) or ["virtual"]
    periods = sorted({c["period"] for c in cells})
    groups = sorted({(c["world"], c["object"]) for c in cells})
    fig, axes = plt.subplots(len(ctrls), 1, figsize=(max(6, 0.9 * len(groups) * max(len(periods), 1) + 2),
                                                     3.2 * len(ctrls)), squeeze=False)
    width = 0.8 / max(len(periods), 1)
    for ax, ctrl in zip(axes[:, 0], ctrls):
        for j, p in enumerate(periods):
            xs, ys, lo, hi = [], [], [], []
            for g, (w, o) in enumerate(groups):
                c = next((c for c in cells if (c["world"], c["object"], c["controller"], c["period"])
                          == (w, o, ctrl, p)), None)
                if c is None:
                    continue
                xs.append(g + (j - (len(periods) - 1) / 2) * width)
                ys.append(c["success_rate"])
                lo.append(c["success_rate"] - c["wilson_low"])
                hi.append(c["wilson_high"] - c["success_rate"])
            ax.bar(xs, ys, width=width, yerr=[lo, hi], capsize=2, label=f"{p * 1000:.0f} ms")
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels([f"{w}\n{o}" for w, o in groups], fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("delivered")
        ax.set_title(f"controller {ctrl} (95 % Wilson intervals)", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    failed = sorted({f"{t['world']} / {t['object']}: {t['status']}" for t in summary["tasks"]
                     if t["status"] != "planned"})
    if failed:
        fig.text(0.01, 0.0, "not planned: " + "; ".join(failed), fontsize=7, va="top")
    fig.tight_layout()
    return fig
