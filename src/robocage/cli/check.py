"""``robocage check``: certified caging verdict (and tolerance) of a given formation.

Example::

    robocage check --shape paper:a --robots '[[0.68,0],[-0.68,0],[0,0.48],[0,-0.48]]' \\
        --robot-radius 0.15 --tolerance --json
"""

from __future__ import annotations

import argparse

from ..config import PAPER
from ..shapes import check_nonnegative, check_positive
from .common import add_shape_argument, parse_floats, parse_points, print_json, shape_from_args

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check", help="certified caging test of a robot formation (caged/escapes/uncertain)",
        description="Certified caging test: 'caged' is proven, 'escapes' comes with a "
                    "re-checked escape path, otherwise 'uncertain' with the unresolved band.")
    add_shape_argument(p)
    p.add_argument("--robots", required=True, metavar="JSON",
                   help="robot centres as a JSON list '[[x, y], ...]' (m, world frame)")
    p.add_argument("--robot-radius", type=float, default=PAPER.robot_radius, metavar="R",
                   help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--pose", default="0,0,0", metavar="X,Y,THETA",
                   help="object pose x,y (m), theta (rad) (default 0,0,0)")
    p.add_argument("--band", type=float, default=0.01, metavar="M",
                   help="target resolution of the proof in m (default 0.01)")
    p.add_argument("--max-slabs", type=int, default=2048, metavar="N",
                   help="budget of theta slabs (default 2048)")
    p.add_argument("--tolerance", action="store_true",
                   help="also compute the tolerance eps* (largest robot displacement kept caged)")
    p.add_argument("--resolution", type=float, default=1e-3, metavar="M",
                   help="resolution of eps* in m (default 0.001)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a figure (PNG, PDF, SVG)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..cspace import cage_tolerance, check_cage

    shape = shape_from_args(args)
    robots = parse_points(args.robots, "--robots")
    r = check_nonnegative("--robot-radius", args.robot_radius)
    pose = parse_floats(args.pose, 3, "--pose")
    band = check_positive("--band", args.band)
    result = check_cage(shape, robots, r, pose, band=band, max_slabs=args.max_slabs)
    tol = None
    if args.tolerance:
        res = check_positive("--resolution", args.resolution)
        tol = cage_tolerance(shape, robots, r, pose, resolution=res, band=band,
                             max_slabs=args.max_slabs)
    if args.plot:
        from ..viz import save_figure

        ax = result.plot()
        save_figure(ax.figure, args.plot)
    if args.json:
        out = result.to_json()
        out["tolerance"] = None if tol is None or tol.verdict_at_zero != "caged" else tol.eps
        out["tolerance_detail"] = None if tol is None else tol.to_json()
        if args.plot:
            out["plot"] = args.plot
        print_json(out)
        return 0
    lines = [
        f"verdict:       {result.verdict}",
        f"band:          {result.band * 100:.3g} cm (requested {band * 100:.3g} cm)",
        f"start clear.:  {result.start_clearance * 100:.3g} cm",
    ]
    if result.escape_path is not None:
        pc = result.path_check
        lines.append(f"escape path:   {len(result.escape_path)} poses, re-checked on "
                     f"{pc.samples} samples, min clearance {pc.min_clearance * 100:.3g} cm")
    if tol is not None:
        if tol.verdict_at_zero != "caged":
            lines.append(f"tolerance:     none (formation is {tol.verdict_at_zero})")
        elif tol.capped:
            lines.append(f"tolerance:     >= {tol.eps * 100:.3g} cm (capped at the robot radius)")
        else:
            lines.append(f"tolerance:     {tol.eps * 100:.3g} cm proven (resolution "
                         f"{tol.resolution * 100:.2g} cm; {tol.upper * 100:.3g} cm is "
                         f"{tol.upper_verdict}), {tol.checks} checks in {tol.seconds:.2f} s")
    lines.append(f"approximation: {result.approximation}")
    lines.append(f"time:          {result.seconds * 1000:.1f} ms")
    if args.plot:
        lines.append(f"figure:        {args.plot}")
    print("\n".join(lines))
    return 0
