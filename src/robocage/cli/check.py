"""``robocage check``: certified caging verdict (and tolerance eps*) of a given formation.

Example::

    robocage check --shape paper:a --robots '[[0.68,0],[-0.68,0],[0,0.48],[0,-0.48]]' \\
        --robot-radius 0.15 --tolerance --json

Exit status: 0 ``caged``, 3 ``escapes``, 4 ``uncertain``, 2 bad input, 1 internal error;
``--exit-zero`` exits 0 for every verdict.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import PAPER
from ..shapes import check_nonnegative, check_positive
from ._types import float_in, int_in
from .common import (
    add_shape_argument,
    check_figure_path,
    format_eps,
    parse_floats,
    parse_points,
    print_json,
    shape_from_args,
    shape_label,
    source_line,
    write_or_fallback,
)
from .outputs import check_document

__all__ = ["register", "run", "EXIT_CODES"]

#: exit status of ``robocage check`` by verdict (2: bad input, 1: internal error)
EXIT_CODES = {"caged": 0, "escapes": 3, "uncertain": 4}

_EPILOG = ("exit status: 0 caged, 3 escapes, 4 uncertain (the verdict of the check at the "
           "given positions), 2 bad input, 1 internal error; --exit-zero exits 0 for every "
           "verdict (the behaviour before 1.0)")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "check", help="certified caging test of a robot formation (caged/escapes/uncertain)",
        description="Certified caging test: 'caged' is proven, 'escapes' comes with a "
                    "re-checked escape path, otherwise 'uncertain' with the unresolved band. "
                    "Robots that overlap each other are invalid input.",
        epilog=_EPILOG)
    add_shape_argument(p)
    p.add_argument("--robots", required=True, metavar="JSON",
                   help="robot centres as a JSON list '[[x, y], ...]' (m, the shape's frame)")
    p.add_argument("--robot-radius", type=float, default=PAPER.robot_radius, metavar="R",
                   help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--robot-height", type=float_in(0, 10, open_lo=True), default=None, metavar="M",
                   help=f"robot height in m: the band of a 3-D object (default "
                        f"{PAPER.robot_height})")
    p.add_argument("--pose", default="0,0,0", metavar="X,Y,THETA",
                   help="object pose x,y (m), theta (rad): rotation about the frame origin, "
                        "then translation (default 0,0,0 = the shape as given)")
    p.add_argument("--band", type=float_in(0, 1, open_lo=True), default=0.01, metavar="M",
                   help="target resolution of the proof in m (default 0.01)")
    p.add_argument("--max-slabs", type=int_in(1, 1_000_000), default=2048, metavar="N",
                   help="budget of theta slabs (default 2048)")
    p.add_argument("--tolerance", action="store_true",
                   help="also compute the tolerance eps* (largest robot displacement kept caged)")
    p.add_argument("--resolution", type=float_in(0, 1, open_lo=True), default=1e-3, metavar="M",
                   help="resolution of eps* in m (default 0.001)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a figure (PNG, PDF, SVG)")
    p.add_argument("--exit-zero", action="store_true",
                   help="exit 0 whatever the verdict (default: 0 caged, 3 escapes, 4 uncertain)")
    p.set_defaults(func=run)


def _save_plot(result: Any, path: Any) -> None:
    from ..viz import save_figure

    fig = result.plot()
    save_figure(getattr(fig, "figure", fig), path)


def format_check(result: Any, doc: dict, band: float) -> list[str]:
    """Text lines of a check (every length in metres)."""
    source = doc.get("source") or (doc.get("shape") or {}).get("source") or {}
    units = source.get("units", "m") if isinstance(source, dict) else "m"
    lines = [
        f"shape:         {shape_label(result.shape)} (planar mode {doc['planar_mode']}, "
        f"units {units})",
        *([f"source:        {m}"] if (m := source_line(doc)) else []),
        f"verdict:       {result.verdict}",
        f"band:          {result.band:.3g} m (requested {band:.3g} m)",
        f"start clear.:  {result.start_clearance:.4f} m",
    ]
    if result.escape_path is not None:
        pc = result.path_check
        lines.append(f"escape path:   {len(result.escape_path)} poses, re-checked on "
                     f"{pc.samples} samples, min clearance {pc.min_clearance:.3g} m")
    detail = doc.get("eps_star_detail")
    if detail is not None:
        if detail.get("verdict_at_zero") != "caged":
            lines.append(f"eps*:          none (formation is {detail.get('verdict_at_zero')})")
        elif doc.get("eps_star_capped"):
            lines.append(f"eps*:          {format_eps(doc['eps_star'], True)}")
        else:
            res = detail.get("eps_star_resolution", detail.get("resolution", 0.0))
            lines.append(f"eps*:          {format_eps(doc['eps_star'])} proven (resolution "
                         f"{res:.2g} m; {detail['upper']:.4f} m "
                         f"is {detail.get('upper_verdict') or 'not checked'}), {detail['checks']} checks in "
                         f"{detail.get('certify_seconds', 0.0):.2f} s")
    lines.append(f"approximation: {result.approximation}")
    lines.append(f"time:          {doc.get('certify_seconds', 0.0) * 1000:.1f} ms")
    return lines


def run(args: argparse.Namespace) -> int:
    from ..cspace import cage_tolerance, check_cage

    plot = check_figure_path(args.plot)
    shape = shape_from_args(args)
    robots = parse_points(args.robots, "--robots")
    r = check_nonnegative("--robot-radius", args.robot_radius)
    pose = parse_floats(args.pose, 3, "--pose")
    band = check_positive("--band", args.band)
    res = check_positive("--resolution", args.resolution) if args.tolerance else None
    result = check_cage(shape, robots, r, pose, band=band, max_slabs=args.max_slabs)
    tol = None
    if res is not None:
        tol = cage_tolerance(shape, robots, r, pose, resolution=res, band=band,
                             max_slabs=args.max_slabs)
    doc = check_document(result, tol)
    written = None
    if plot is not None:
        written = write_or_fallback(lambda path: _save_plot(result, path), plot,
                                    "the check figure")
        doc["plot"] = str(written)
    status = 0 if args.exit_zero else EXIT_CODES.get(str(result.verdict), 4)
    if args.json:
        print_json(doc)
        return status
    lines = format_check(result, doc, band)
    if written is not None:
        lines.append(f"figure:        {written}")
    print("\n".join(lines))
    return status
