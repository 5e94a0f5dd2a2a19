"""``robocage experiment paper``: the paper's experiment and its report."""

from __future__ import annotations

import argparse
import sys

from .sweep import add_execution_arguments

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "experiment", help="run the paper's experiment and write its report",
        description="Objects a-d, the planner's least robot count and one more, control "
                    "periods 64/128/256 ms, 1 cm noise, N seeds, plus a period x noise "
                    "heatmap for the ball. Resumable: rerun with the same --out.")
    p.add_argument("name", choices=["paper"], help="experiment")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="seeds per cell (default 10; 2 with --reduced)")
    p.add_argument("--out", default="out/paper", metavar="DIR", help="output folder")
    p.add_argument("--periods", default=None, metavar="T1,T2,...",
                   help="control periods in seconds (default 0.064,0.128,0.256)")
    p.add_argument("--reduced", action="store_true",
                   help="cheap version: 2 seeds, coarse heatmap with one seed")
    p.add_argument("--planar-mode", choices=("band", "projection"), default=None,
                   help="planar shape of the ball (default band; the paper used projection)")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="start from another configuration than the packaged one")
    p.add_argument("--no-figures", action="store_true", help="report without figures")
    add_execution_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..config import PAPER
    from ..errors import InvalidParameterError
    from ..experiments.paper import run_paper_experiment
    from ..experiments.report import analyze
    from .report import print_verdicts

    periods = PAPER.periods
    if args.periods:
        try:
            periods = tuple(float(v) for v in args.periods.split(","))
        except ValueError:
            raise InvalidParameterError(f"--periods must be comma-separated seconds, "
                                        f"got {args.periods!r}") from None
    try:
        path = run_paper_experiment(args.seeds, args.out, workers=args.workers,
                                    scheduler=args.scheduler, periods=periods,
                                    reduced=args.reduced, planar_mode=args.planar_mode,
                                    progress=not args.no_progress and sys.stderr.isatty(),
                                    figures=not args.no_figures, config=args.config)
    except KeyboardInterrupt:
        print(f"robocage: interrupted; rows so far are kept in {args.out}/results.jsonl, "
              "rerun the same command to resume", file=sys.stderr)
        return 130
    print(f"report: {path}")
    print_verdicts(analyze(path.parent / "results.jsonl"))
    return 0
