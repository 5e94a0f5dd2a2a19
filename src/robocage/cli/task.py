"""``robocage task``: plan the whole task in a world (gather, route, certificate along it).

Example::

    robocage task --world doorway --shape paper:a --out out/doorway
    robocage task --world my-world.toml --shape paper:b --robots 4 --json

Writes ``task.json`` (schema ``task``) and ``task.png`` (top view) into ``--out``. The exit
code is 0 when the task is planned, 1 when no route fits or the robots cannot gather (the
JSON and the text say where and why), 2 on bad input.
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
    p.add_argument("--no-alternatives", action="store_true",
                   help="do not try other formations or more robots when no route fits")
    p.add_argument("--video", metavar="FILE", help="simulate both phases and write a video "
                   "(not available yet: the plan is written and a warning says so)")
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
            lines.append(f"gather: {len(g.paths)} robots, one at a time, to standoff points "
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
        lines.append(f"certificate along the route: {len(c.poses)} poses, least eps* "
                     f"{format_eps(c.eps_star_min, c.eps_star_capped)} at ({q[0]:.2f}, {q[1]:.2f}, "
                     f"{q[2]:.3f}); {'covers' if c.covered else 'does NOT cover'} the formation "
                     f"error {c.formation_error:g} m; walls never count; least wall clearance "
                     f"{c.wall_clearance_min:.4f} m; {c.certify_seconds:.2f} s")
    lines.append(f"planned in {task.plan_seconds:.2f} s")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from .._json import dumps
    from ..world import load_world
    from ..world.task import plan_task

    out = check_output_dir(args.out)
    world = load_world(args.world)
    shape = shape_from_args(args)
    err = args.formation_error
    if err is None:
        err = 0.02 if args.controller == "virtual" else 0.04
    height = args.robot_height if args.robot_height is not None else PAPER.robot_height
    task = plan_task(world, shape, robot_count=args.robots, robot_radius=args.robot_radius,
                     robot_height=height, formation_error=err, standoff=args.standoff,
                     step=args.step, headings=args.headings, rotate=args.rotate,
                     alternatives=not args.no_alternatives)
    doc = task.to_json()
    doc["controller"] = args.controller
    written = []
    if out is not None:
        from ..viz import save_figure

        out.mkdir(exist_ok=True)
        written.append(("json", write_or_fallback(
            lambda path: path.write_text(dumps(doc, indent=2) + "\n"), out / "task.json",
            "the task JSON")))
        written.append(("figure", write_or_fallback(lambda path: save_figure(task.plot(), path),
                                                    out / "task.png", "the task figure")))
    if args.video:
        warn("--video: the simulation of the whole task is not built yet; wrote the plan only")
    if args.json:
        print_json(doc)
    else:
        print(format_task(task))
        for name, path in written:
            print(f"{name}: {path}")
    return 0 if task.status == "planned" else 1
