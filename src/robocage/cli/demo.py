"""``robocage demo``: the main job on the embedded default (what ``make demo`` runs).

For each of the paper's four objects (the sizes of ``docs/design.md``, robot radius 0.15 m) it

1. plans the least number of robots and the robust formation (``robocage plan``),
2. certifies the formation in the full configuration space and computes its tolerance eps*,
   and shows what happens when the same robots stand farther out than eps* allows
   (an escape path, or ``uncertain``),
3. writes the figures and JSON under ``OUT/plans`` and ``OUT/cage``,

then runs a reduced paper experiment (MuJoCo transport over the ridge, few seeds, both
controllers) and writes its report under ``OUT/report`` (``report.html``, ``report.md``, raw
results), and a reduced "what breaks a cage" analysis under ``OUT/breaking``.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from .._json import SCHEMA_VERSION, dumps
from ..config import PAPER
from ._types import int_in
from .common import check_output_dir, format_eps
from .outputs import check_document, plan_document

__all__ = ["register", "run", "plan_paper_objects"]

PAPER_LEAST = {"a": 4, "b": 3, "c": 3, "d": 3}


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo", help="plan, certify and simulate the paper's objects; write figures and a report",
        description="The main job: plans the four paper objects, certifies each formation, "
                    "runs a reduced paper experiment and writes everything under --out.")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument("--seeds", type=int_in(1, 10_000), default=2, metavar="N",
                   help="seeds per experiment cell (default 2; the full experiment uses 10)")
    p.add_argument("--workers", type=int_in(1, 1024), default=None, metavar="N",
                   help="local worker processes for the experiment (default: all cores)")
    p.add_argument("--no-experiment", action="store_true",
                   help="only plan and certify (no physics simulation)")
    p.set_defaults(func=run)


def _write_json(path: str, data: Any) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(dumps(data, indent=2) + "\n")


def plan_paper_objects(out_dir: str, robot_radius: float = PAPER.robot_radius,
                       verbose: bool = True) -> list[dict]:
    """Plan and certify the four paper objects; write figures and JSON; return summary rows.

    ``plans/summary.json`` holds ``{"schema_version": ..., "rows": [...]}``, one row per
    object; ``cage/paper-X.json`` the check of the plan and of the spread formation.
    """
    from ..cspace import check_cage
    from ..planner import plan
    from ..shapes import paper_object
    from ..viz import save_figure

    rows = []
    for letter in "abcd":
        shape = paper_object(letter)
        t0 = time.perf_counter()
        p = plan(shape, robot_radius)
        name = f"paper-{letter}"
        doc = plan_document(p)
        _write_json(os.path.join(out_dir, "plans", f"{name}.json"), doc)
        fig = p.plot()
        save_figure(getattr(fig, "figure", fig), os.path.join(out_dir, "plans", f"{name}.png"))
        # the certified formation, and the same robots pushed out radially beyond eps*
        world = p.world_positions()  # the shape as given: pose (0, 0, 0)
        caged = check_cage(shape, world, robot_radius)
        ax = caged.plot()
        save_figure(ax.figure, os.path.join(out_dir, "cage", f"{name}-plan.png"))
        push = 2.0 * (doc["eps_star"] or 0.0) + 0.05
        spread = world + push * np.asarray(doc["normals"])
        loose = check_cage(shape, spread, robot_radius)
        ax = loose.plot()
        save_figure(ax.figure, os.path.join(out_dir, "cage", f"{name}-spread.png"))
        _write_json(os.path.join(out_dir, "cage", f"{name}.json"),
                    {"schema_version": SCHEMA_VERSION, "plan": check_document(caged),
                     "spread_by": push,
                     "spread": check_document(loose)})
        paper_rule_k = next((t["robot_count"] for t in doc["tried"] if t.get("paper_rule")),
                            None)
        row = {
            "shape_spec": f"paper:{letter}", "paper_robot_count": PAPER_LEAST[letter],
            "robot_count": doc["robot_count"], "paper_rule_robot_count": paper_rule_k,
            "tau_max": p.tau_max, "e_t": p.e_t, "eps_star": doc["eps_star"],
            "eps_star_capped": bool(doc.get("eps_star_capped")),
            "verdict": caged.verdict, "spread_by": push, "spread_verdict": loose.verdict,
            "planar_mode": doc["planar_mode"], "wall_seconds": time.perf_counter() - t0,
        }
        rows.append(row)
        if verbose:
            eps = format_eps(row["eps_star"], row["eps_star_capped"])
            print(f"  {shape.name} (planar mode {row['planar_mode']}): {row['robot_count']} "
                  f"robots (paper {PAPER_LEAST[letter]}, tau_max rule {paper_rule_k}), tau_max "
                  f"{p.tau_max:.3f} m, verdict {caged.verdict}, eps* {eps}; pushed out "
                  f"{push:.3f} m -> {loose.verdict} [{row['wall_seconds']:.1f} s]", flush=True)
    _write_json(os.path.join(out_dir, "plans", "summary.json"),
                {"schema_version": SCHEMA_VERSION, "rows": rows})
    return rows


def run(args: argparse.Namespace) -> int:
    from ..shapes import check_positive

    out = args.out
    seeds = int(check_positive("--seeds", args.seeds))
    check_output_dir(out)
    os.makedirs(out, exist_ok=True)
    t0 = time.perf_counter()
    print(f"robocage demo -> {os.path.abspath(out)}")
    print("1) plan and certify the paper objects (robot radius 0.15 m)")
    plan_paper_objects(out)
    if not args.no_experiment:
        from ..experiments import run_paper_experiment

        print(f"2) reduced paper experiment: {seeds} seed(s) per cell, MuJoCo transport")
        report = run_paper_experiment(seeds=seeds, out_dir=os.path.join(out, "report"),
                                      workers=args.workers, reduced=True)
        print(f"   report: {report}")
        import importlib.util

        if importlib.util.find_spec("robocage.experiments.breaking") is not None:
            from ..experiments.breaking import run_breaking_experiment

            print("3) what breaks a cage (reduced): raise the control error until the prism's "
                  "cage breaks, against eps*")
            res = run_breaking_experiment(out_dir=os.path.join(out, "breaking"), reduced=True,
                                          workers=args.workers)
            for obj, verdict in dict(getattr(res, "objects", {}) or {}).items():
                print(f"   {obj}: {verdict}")
            print(f"   table: {os.path.join(out, 'breaking', 'breaking.md')}")
    print(f"done in {time.perf_counter() - t0:.0f} s; figures in {out}/plans and {out}/cage")
    return 0
