"""``robocage plan``: least-robot certified robust caging formation for a shape.

Example::

    robocage plan --shape paper:a --robot-radius 0.15 --require 0.01 --json
    robocage plan --shape paper:c --robots 3 --plot out/plan_ball.png
"""

from __future__ import annotations

import argparse

from ..config import PAPER
from .common import add_shape_argument, print_json, shape_from_args

__all__ = ["register", "run", "format_plan"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a certified robust cage with the least number of robots",
        description="Robust caging planner (paper Sections IV-V): from the least k with an "
                    "immobilizing formation up to --max-robots, accept k when the fine-tuned "
                    "formation is certified caged with tolerance eps* >= --require.")
    add_shape_argument(p)
    p.add_argument("--robot-radius", type=float, default=PAPER.robot_radius, metavar="R",
                   help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--require", type=float, default=PAPER.require, metavar="EPS",
                   help=f"required tolerance eps* in m (default {PAPER.require})")
    p.add_argument("--alpha", type=float, default=PAPER.alpha, metavar="A",
                   help=f"tau = alpha * tau_max (default {PAPER.alpha})")
    p.add_argument("--beta", type=float, default=None, metavar="B",
                   help=f"fine tuning beta * tau_max (default {PAPER.beta}; "
                        f"{PAPER.beta_ball} for the ball)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="boundary samples of O+ (default: spacing <= 1 cm, at least 360)")
    p.add_argument("--robots", type=int, default=None, metavar="K",
                   help="fix the number of robots (the plan is shown even if it fails "
                        "--require)")
    p.add_argument("--max-robots", type=int, default=PAPER.max_robots, metavar="K",
                   help=f"largest number of robots tried (default {PAPER.max_robots})")
    p.add_argument("--candidates", type=int, default=4, metavar="M",
                   help="candidates of T_tau certified per k before k + 1 (default 4)")
    p.add_argument("--band", type=float, default=0.01, metavar="M",
                   help="resolution of the caging proofs in m (default 0.01)")
    p.add_argument("--no-certify", action="store_true",
                   help="skip certification (paper rule tau_max >= require; verdict "
                        "'uncertain')")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a figure (PNG, PDF, SVG)")
    p.set_defaults(func=run)


def _f(x, nd=4):
    return "-" if x is None else f"{x:.{nd}f}"


def format_plan(plan) -> str:
    """Short human-readable table of the k tried and the chosen formation."""
    n, n0 = plan.params["samples"], plan.params.get("samples_default", plan.params["samples"])
    lines = [f"shape {plan.shape.name or type(plan.shape).__name__}, robot radius "
             f"{plan.robot_radius:g} m, {n} samples"
             + ("" if n == n0 else f" (default {n0}; see sampling below)")
             + f", require {plan.params['require']:g} m",
             "",
             f"{'k':>2}  {'tau_max':>8}  {'|T_tau|':>10}  {'paper rule':>10}  "
             f"{'verdict':>9}  {'eps*':>7}  decision"]
    for t in plan.tried:
        verdict = t.candidates[0].verdict if t.candidates else "-"
        paper = "accept" if t.paper_rule else "reject"
        lines.append(f"{t.k:>2}  {_f(t.tau_max):>8}  {t.t_tau_size:>10}  {paper:>10}  "
                     f"{verdict:>9}  {_f(t.best_tolerance):>7}  "
                     f"{'ACCEPT' if t.accepted else 'reject'}: {t.reason}")
    coarse = [t for t in plan.tried if getattr(t, "sampling", "default") != "default"]
    if coarse:
        lines.append("")
        lines.append("sampling (search budget): " + "; ".join(
            f"k={t.k} " + (f"on {t.samples} samples" if t.samples is not None
                           else "not searched") + f" ({t.sampling})" for t in coarse))
    lines.append("")
    status = "accepted" if plan.accepted else "NOT meeting the requirement"
    lines.append(f"chosen: k = {plan.k} ({status}), verdict {plan.verdict}, eps* "
                 f"{_f(plan.tolerance)} m, e_t {plan.e_t:.4f} m, tau_max {plan.tau_max:.4f} m, "
                 f"tau {plan.tau:.4f} m, scatter {plan.scatter:.3g} m^3, "
                 f"{plan.seconds:.2f} s")
    lines.append(f"{'robot':>5}  {'x':>8}  {'y':>8}   (object frame, after fine tuning "
                 f"beta {plan.params['beta']:g})")
    for i, (x, y) in enumerate(plan.positions):
        lines.append(f"{i:>5}  {x:>8.4f}  {y:>8.4f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from ..planner import plan as make_plan

    shape = shape_from_args(args)
    p = make_plan(shape, args.robot_radius, require=args.require, alpha=args.alpha,
                  beta=args.beta, samples=args.samples, robots=args.robots,
                  max_robots=args.max_robots, candidates=args.candidates, band=args.band,
                  certify=not args.no_certify)
    if args.plot:
        p.plot(args.plot)
    if args.json:
        print_json(p.to_json())
    else:
        print(format_plan(p))
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
