"""``robocage plan``: least-robot certified robust caging formation for a shape.

Example::

    robocage plan --shape paper:a --robot-radius 0.15 --require 0.01 --json
    robocage plan --shape paper:c --robots 3 --plot out/plan_ball.png
    robocage plan --shape part.stl --units mm --plot out/part.png
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import PAPER
from ._types import float_in, limited
from .common import (
    add_shape_argument,
    check_figure_path,
    check_json_path,
    format_eps,
    print_json,
    shape_from_args,
    shape_label,
    source_line,
    write_or_fallback,
)
from .compile_notice import compile_notice
from .outputs import plan_document

__all__ = ["register", "run", "format_plan"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a certified robust cage with the least number of robots",
        description="Robust caging planner: from the least k with an immobilizing feasible "
                    "formation up to --max-robots, accept k when the fine-tuned formation is "
                    "certified caged with tolerance eps* >= --require. Positions are in the "
                    "shape's own frame (m).")
    add_shape_argument(p)
    p.add_argument("--robot-radius", type=limited("robot_radius"), default=PAPER.robot_radius, metavar="R",
                   help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--robot-height", type=limited("robot_height"), default=None, metavar="M",
                   help=f"robot height in m: the band of a 3-D object (default "
                        f"{PAPER.robot_height})")
    p.add_argument("--require", type=float, default=PAPER.require, metavar="EPS",
                   help=f"required tolerance eps* in m (default {PAPER.require})")
    p.add_argument("--alpha", type=float, default=PAPER.alpha, metavar="A",
                   help=f"tau = alpha * tau_max (default {PAPER.alpha})")
    p.add_argument("--beta", type=float, default=None, metavar="B",
                   help=f"fine tuning beta * tau_max (default {PAPER.beta}; "
                        f"{PAPER.beta_ball} for the ball)")
    p.add_argument("--samples", type=limited("samples"), default=None, metavar="N",
                   help="boundary samples of O+ (default: spacing <= 1 cm, at least 360)")
    p.add_argument("--robots", type=limited("robot_count"), default=None, metavar="K",
                   help="fix the number of robots (the plan is shown even if it fails "
                        "--require)")
    p.add_argument("--max-robots", type=limited("max_robots"), default=PAPER.max_robots, metavar="K",
                   help=f"largest number of robots tried (default {PAPER.max_robots})")
    p.add_argument("--candidates", type=limited("candidates"), default=4, metavar="M",
                   help="candidates of T_tau certified per k before k + 1 (default 4)")
    p.add_argument("--band", type=float_in(0, 1, open_lo=True), default=0.01, metavar="M",
                   help="resolution of the caging proofs in m (default 0.01)")
    p.add_argument("--terrain", choices=("flat", "ridge"), default="flat",
                   help="flat (default) or ridge: also require eps* on the ridge's 0.2 rad "
                        "slopes")
    p.add_argument("--no-certify", action="store_true",
                   help="skip certification (paper rule tau_max >= require; verdict "
                        "'uncertain')")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON to this file")
    p.add_argument("--plot", metavar="FILE", help="write a figure (PNG, PDF, SVG)")
    p.set_defaults(func=run)


def _f(x: Any, nd: int = 4) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def format_plan(plan: Any, doc: dict | None = None) -> str:
    """Human-readable table of the k tried and the chosen formation (lengths in m)."""
    doc = doc if doc is not None else plan_document(plan)
    params = dict(plan.params)
    n = params.get("samples")
    n0 = params.get("samples_default", n)
    source = doc.get("source") or (doc.get("shape") or {}).get("source") or {}
    units = source.get("units", "m") if isinstance(source, dict) else "m"
    head = (f"shape {shape_label(plan.shape)}, planar mode {doc['planar_mode']}, units {units} "
            f"(lengths below in m), robot radius {plan.robot_radius:g} m, {n} samples"
            + ("" if n == n0 else f" (default {n0}; see sampling below)")
            + f", require {params.get('require', PAPER.require):g} m")
    mesh = source_line(doc)
    planned = params.get("planning_shape", "the object itself")
    approx = [] if planned == "the object itself" else [f"planned on an {planned}"]
    lines = [head, *([mesh] if mesh else []), *approx, "",
             f"{'k':>2}  {'tau_max':>8}  {'|T_tau|':>10}  {'paper rule':>10}  "
             f"{'verdict':>9}  {'eps*':>7}  decision"]
    for t in plan.tried:
        verdict = t.candidates[0].verdict if t.candidates else "-"
        paper = "accept" if t.paper_rule else "reject"
        lines.append(f"{t.robot_count:>2}  {_f(t.tau_max):>8}  {t.t_tau_size:>10}  {paper:>10}  "
                     f"{verdict:>9}  {_f(t.best_eps_star):>7}  "
                     f"{t.reason.replace('accepted:', 'ACCEPTED:', 1) if t.accepted else t.reason}")
    coarse = [t for t in plan.tried if t.sampling not in ("default", "")]
    if coarse:
        lines.append("")
        lines.append("sampling (search budget): " + "; ".join(
            f"k={t.robot_count} " + (f"on {t.samples} samples" if t.samples is not None
                                     else "not searched")
            + f" ({t.sampling})" for t in coarse))
    lines.append("")
    status = "accepted" if plan.accepted else "NOT meeting the requirement"
    eps = format_eps(doc.get("eps_star"), bool(doc.get("eps_star_capped")))
    lines.append(f"chosen: k = {doc['robot_count']} ({status}), verdict {plan.verdict}, eps* "
                 f"{eps}, e_t {plan.e_t:.4f} m, tau_max {plan.tau_max:.4f} m, "
                 f"tau {plan.tau:.4f} m, scatter {plan.scatter:.3g} m^3, "
                 f"{doc.get('plan_seconds', 0.0):.2f} s")
    if doc.get("eps_star_terrain"):
        lines.append("terrain ridge: eps* " + ", ".join(
            f"{name} {format_eps(value)}" for name, value in doc["eps_star_terrain"].items())
            + f"; the plan's eps* on the ridge is {format_eps(doc['eps_star_ridge'])}"
            + ("" if doc["accepted"] else " (NOT meeting --require)"))
    tip = plan.tipping
    if tip is not None:
        lines.append(tip.describe())
    lines.append(f"{'robot':>5}  {'x':>8}  {'y':>8}   (m, object frame, after fine tuning "
                 f"beta {params.get('beta', PAPER.beta):g})")
    for i, (x, y) in enumerate(doc["robot_positions"]):
        lines.append(f"{i:>5}  {x:>8.4f}  {y:>8.4f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    plot = check_figure_path(args.plot)
    out = check_json_path(args.out, "--out")
    shape = shape_from_args(args)
    with compile_notice():  # one line when the kernels must compile (cold cache)
        p = _make_plan(shape, args, args.robots)
        doc = plan_document(p)
        if args.terrain == "ridge":
            p, doc = _require_on_ridge(shape, args, p, doc)
    written = []
    if out is not None:
        from .._json import dumps

        written.append(("json", write_or_fallback(
            lambda path: path.write_text(dumps(doc, indent=2) + "\n"), out, "the plan JSON")))
    if plot is not None:
        written.append(("figure", write_or_fallback(lambda path: _save_plot(p, path), plot,
                                                    "the plan figure")))
    if args.json:
        print_json(doc)
    else:
        print(format_plan(p, doc))
        for name, path in written:
            print(f"{name}: {path}")
    return 0


def _make_plan(shape: Any, args: argparse.Namespace, robot_count: int | None) -> Any:
    from ..planner import PlanOptions
    from ..planner import plan as make_plan

    options = PlanOptions(require=args.require, alpha=args.alpha, beta=args.beta,
                          samples=args.samples, robot_count=robot_count,
                          max_robots=args.max_robots, candidates=args.candidates,
                          band=args.band, certify=not args.no_certify)
    return make_plan(shape, args.robot_radius, options=options)


def _require_on_ridge(shape: Any, args: argparse.Namespace, p: Any,
                      doc: dict) -> tuple[Any, dict]:
    """Certify the plan on the flat and both slopes of the ridge; add robots until the least
    eps* of the three meets ``--require`` (unless ``--robots`` fixes the count)."""
    from ..terrain import ridge_tolerance

    height = args.robot_height if args.robot_height is not None else PAPER.robot_height
    while True:
        ridge = ridge_tolerance(shape, doc["robot_positions"], args.robot_radius,
                                robot_height=height)
        meets = ridge.eps_star >= args.require
        if meets or args.robots is not None or doc["robot_count"] >= args.max_robots:
            break
        p = _make_plan(shape, args, doc["robot_count"] + 1)
        doc = plan_document(p)
    rj = ridge.to_json()
    doc["terrain"] = "ridge"
    doc["eps_star_terrain"] = {name: rj[name]["eps_star"] for name in ("flat", "up", "down")}
    doc["eps_star_ridge"] = ridge.eps_star
    doc["accepted"] = bool(doc.get("accepted")) and meets
    return p, doc


def _save_plot(plan: Any, path: Any) -> None:
    from ..viz import save_figure

    fig = plan.plot()
    save_figure(getattr(fig, "figure", fig), path)
