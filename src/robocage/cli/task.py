"""``robocage task``: plan the whole task in a world (gather, route, certificate along it).

Example::

    robocage task --world doorway --shape paper:a --out out/doorway
    robocage task --world my-world.toml --shape paper:b --robots 4 --json
    robocage task --world corridor-turn --shape paper:b --controller leader --video out/c.gif

Writes ``task.json`` (schema ``task``) and ``task.png`` (top view) into ``--out``; with
``--simulate`` (or ``--video``) both phases run in MuJoCo and the episode's metrics join the
JSON (``episode``). The exit code is 0 when the task is planned (and, when simulated,
delivered), 1 when no route fits, the robots cannot gather or the simulation ends otherwise
(the JSON and the text say where and why), 2 on bad input.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import PAPER
from ._types import float_in, int_in
from .common import (
    add_shape_argument,
    check_output_dir,
    format_eps,
    print_json,
    shape_from_args,
    shape_label,
    warn,
    write_or_fallback,
)

__all__ = ["register", "run", "format_task"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "task", help="plan the whole task in a world: gather, route, certificate along it",
        description="Plan the cage (least certified k unless --robots), gather the robots from "
                    "their starts to the caging slots without touching the object, route the "
                    "caged formation's footprint to the goal, and certify the cage at poses "
                    "along the route (walls never count). Lengths in m, angles in rad.")
    p.add_argument("--world", default="paper-ridge", metavar="NAME|FILE",
                   help="a packaged world (robocage world list) or a world file (default "
                        "paper-ridge)")
    add_shape_argument(p)
    p.add_argument("--robot-radius", type=float_in(0, 10, open_lo=True), default=PAPER.robot_radius,
                   metavar="R", help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--robot-height", type=float_in(0, 10, open_lo=True), default=None, metavar="M",
                   help=f"robot height in m (default {PAPER.robot_height})")
    p.add_argument("--robots", type=int_in(3, 64), default=None, metavar="K",
                   help="number of robots (default: the planner's least certified k)")
    p.add_argument("--controller", choices=("virtual", "leader"), default="virtual",
                   help="formation controller of the carry (sets the default --formation-error)")
    p.add_argument("--formation-error", type=float_in(0, 1), default=None, metavar="M",
                   help="expected formation error in m: the footprint is inflated by it "
                        "(default 0.02 virtual, 0.04 leader)")
    p.add_argument("--standoff", type=float_in(0, 5, open_lo=True), default=0.3, metavar="M",
                   help="gather standoff outside the slots in m (default 0.3)")
    p.add_argument("--step", type=float_in(0.005, 1), default=0.05, metavar="M",
                   help="grid step of the route and gather searches in m (default 0.05)")
    p.add_argument("--headings", type=int_in(4, 720), default=36, metavar="N",
                   help="headings of the route search when the formation turns (default 36)")
    p.add_argument("--rotate", choices=("auto", "never", "always"), default="auto",
                   help="auto: keep the heading when a route exists, else turn (default)")
    p.add_argument("--route-planner", choices=("grid", "ompl"), default="grid",
                   help="grid: sound configuration-space A* (default; says where no route fits); "
                        "ompl: OMPL's RRTConnect in SE(2), its segments checked exactly")
    p.add_argument("--no-alternatives", action="store_true",
                   help="do not try other formations or more robots when no route fits")
    p.add_argument("--simulate", action="store_true",
                   help="simulate both phases in MuJoCo (gather, then carry along the route)")
    p.add_argument("--period", type=float_in(0.002, 2.0), default=0.064, metavar="S",
                   help="control period of every robot in s (default 0.064)")
    p.add_argument("--noise", type=float_in(0, 0.5), default=0.01, metavar="M",
                   help="control error in m, 1 sigma (default 0.01)")
    p.add_argument("--speed", type=float_in(0.01, 2.0), default=0.2, metavar="M/S",
                   help="carry speed in m/s (default 0.2)")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0, metavar="N",
                   help="seed of the controllers' clocks and noise (default 0)")
    p.add_argument("--video", metavar="FILE", help="simulate and write a top-view animation "
                   "(.gif, or .mp4 with imageio-ffmpeg)")
    p.add_argument("--out", metavar="DIR", help="write task.json and task.png into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def format_task(task: Any) -> str:
    """Human-readable summary of a task plan (lengths in m, angles in rad)."""
    pl = task.plan
    lines = [f"task in world {task.world.name}: object {shape_label(pl.shape)} "
             f"(planar mode {pl.shape.planar_mode}), {pl.robot_count} robots of radius "
             f"{pl.robot_radius:g} m, formation error {task.formation_error:g} m",
             f"status: {task.status}" + (f" ({task.reason})" if task.reason else ""),
             f"formation: verdict {pl.verdict}, eps* {format_eps(pl.eps_star, pl.eps_star_capped)}"]
    g = task.gather
    if g is not None:
        if g.found:
            how = "in parallel" if g.schedule == "parallel" else "one at a time"
            if g.schedule_note:
                how += f" ({g.schedule_note})"
            lines.append(f"gather: {len(g.paths)} robots, {how}, to standoff points "
                         f"{g.standoff:g} m out, then close in together; {g.gather_time:.1f} s; "
                         f"least robot-object gap {g.displacement_margin:.4f} m (object untouched), "
                         f"least robot gap in the close-in {g.min_separation:.4f} m")
            closed = "never proven" if g.closed_at is None else f"from {g.closed_at:.0%} of the close-in"
            lines.append(f"cage closes: {closed}; at the slots verdict {g.verdict}, eps* "
                         f"{format_eps(g.eps_star, g.eps_star_capped)}")
        else:
            lines.append(f"gather: not possible: {g.reason}")
    r = task.route
    if r.found:
        lines.append(f"route: {len(r.poses)} waypoints, {r.length:.2f} m, turning {r.rotation:.3f} rad "
                     f"(heading {r.heading}), least wall clearance {r.min_wall_clearance:.4f} m, "
                     f"footprint {r.footprint.min_width:.3f} .. {r.footprint.max_width:.3f} m wide, "
                     f"{r.plan_seconds:.2f} s")
    for a in task.alternatives:
        lines.append(f"  tried {a['alternative']}: {'fits' if a['found'] else 'does not fit'}"
                     + (f" (formation {a['formation_min_width']:.3f} m wide)"
                        if "formation_min_width" in a else f" ({a.get('reason', '')})"))
    c = task.certificate
    if c is not None:
        q = c.eps_star_min_pose
        qi = int(c.eps_star.argmin()) if len(c.eps_star) else 0
        how = f" ({c.method[qi]})" if c.method else ""
        lines.append(f"certificate along the route: {len(c.poses)} poses, least eps* "
                     f"{format_eps(c.eps_star_min, c.eps_star_capped)} at ({q[0]:.2f}, {q[1]:.2f}, "
                     f"{q[2]:.3f}){how}; {'covers' if c.covered else 'does NOT cover'} the formation "
                     f"error {c.formation_error:g} m; walls never count; least wall clearance "
                     f"{c.wall_clearance_min:.4f} m; {c.certify_seconds:.2f} s")
    lines.append(f"planned in {task.plan_seconds:.2f} s")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from .._json import dumps
    from ..world import load_world
    from ..world.task import plan_task

    out = check_output_dir(args.out)
    if args.video:
        from .._video import check_video_path

        check_video_path(args.video)
    world = load_world(args.world)
    shape = shape_from_args(args)
    err = args.formation_error
    if err is None:
        err = 0.02 if args.controller == "virtual" else 0.04
    height = args.robot_height if args.robot_height is not None else PAPER.robot_height
    task = plan_task(world, shape, robot_count=args.robots, robot_radius=args.robot_radius,
                     robot_height=height, formation_error=err, standoff=args.standoff,
                     step=args.step, headings=args.headings, rotate=args.rotate,
                     alternatives=not args.no_alternatives, route_planner=args.route_planner)
    doc = task.to_json()
    doc["controller"] = args.controller
    written: list = []
    episode = None
    if (args.simulate or args.video) and task.status != "planned":
        warn(f"nothing to simulate: the task is not planned ({task.status})")
    elif args.simulate or args.video:
        from ..sim.task_episode import TaskEpisodeConfig, run_task_episode

        episode = run_task_episode(task, TaskEpisodeConfig(
            controller=args.controller, period=args.period, noise=args.noise, seed=args.seed,
            speed=args.speed))
        doc["episode"] = episode.to_json()
        if args.video:
            from ..viz.world import animate_task

            written.append(("video", animate_task(task, episode, args.video)))
    if out is not None:
        from ..viz import save_figure

        out.mkdir(exist_ok=True)
        written.insert(0, ("json", write_or_fallback(
            lambda path: path.write_text(dumps(doc, indent=2) + "\n"), out / "task.json",
            "the task JSON")))
        written.insert(1, ("figure", write_or_fallback(lambda path: save_figure(task.plot(), path),
                                                       out / "task.png", "the task figure")))
    if args.json:
        print_json(doc)
    else:
        print(format_task(task))
        if episode is not None:
            e = episode
            lines = [f"simulation ({e.controller}, period {e.period * 1000:.0f} ms, noise {e.noise:g} m, "
                     f"seed {e.seed}): {e.outcome}" + (f" ({e.reason})" if e.reason else "")]
            lines.append(f"  gather {_s(e.gather_time)}, deliver {_s(e.deliver_time)} after the "
                         f"gather, object path {e.path_length:.2f} m, object moved "
                         f"{e.gather_displacement:.4f} m before the cage closed")
            err = "-" if e.max_formation_error is None else f"{e.max_formation_error:.4f} m"
            lines.append(f"  formation error {err} (eps* along the route "
                         f"{format_eps(e.eps_star_route)}), least robot-wall gap "
                         f"{e.min_wall_clearance:.4f} m, {e.sim_seconds:.1f} s simulated in "
                         f"{e.wall_seconds:.1f} s ({e.real_time_factor:.0f}x real time)")
            print("\n".join(lines))
        for name, path in written:
            print(f"{name}: {path}")
    ok = task.status == "planned" and (episode is None or episode.outcome == "delivered")
    return 0 if ok else 1


def _s(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} s"
