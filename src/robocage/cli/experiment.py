"""``robocage experiment paper|breaking|worlds``: the paper's experiment, what breaks a cage,
the whole task across worlds."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import InvalidParameterError
from ..limits import LIMITS
from ._types import int_in
from .common import check_output_dir
from .sweep import add_execution_arguments

__all__ = ["register", "run", "parse_periods"]

#: the experiments
EXPERIMENTS = ("breaking", "paper", "worlds")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "experiment", help="run the paper's experiment (or 'breaking') and write its report",
        description="paper: objects a-d, the planner's least robot count and one more, control "
                    "periods 64/128/256 ms, 1 cm noise, N seeds, under both controllers, plus a "
                    "period x noise heatmap for the ball. breaking: raise the control error "
                    "(and the leader speed) until cages break, against eps*. worlds: the whole "
                    "task (gather, carry) in the packaged worlds x objects x controllers x "
                    "periods x seeds. Resumable: rerun with the same --out.")
    p.add_argument("name", choices=EXPERIMENTS, help="experiment")
    p.add_argument("--seeds", type=int_in(1, 10_000), default=None, metavar="N",
                   help="seeds per cell (default 10; 2 with --reduced)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default out/NAME)")
    p.add_argument("--periods", default=None, metavar="T1,T2,...",
                   help="control periods in seconds (default 0.064,0.128,0.256)")
    p.add_argument("--controller", choices=("virtual", "leader"), action="append", default=None,
                   help="controller mode(s) to run (repeatable; default both)")
    p.add_argument("--reduced", action="store_true",
                   help="cheap version: 2 seeds, coarse heatmap with one seed")
    p.add_argument("--planar-mode", choices=("band", "projection"), default=None,
                   help="planar shape of the ball (default band; the paper used projection)")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="start from another configuration than the packaged one")
    p.add_argument("--no-figures", action="store_true", help="report without figures")
    p.add_argument("--worlds", default=None, metavar="W1,W2,...",
                   help="worlds experiment: worlds (names or files; default every packaged world)")
    p.add_argument("--objects", default=None, metavar="S1,S2,...",
                   help="worlds experiment: objects (default paper:a,paper:b,paper:c,paper:d)")
    add_execution_arguments(p)
    p.set_defaults(func=run)


def parse_periods(text: str | None) -> tuple[float, ...] | None:
    """``'0.064,0.128'`` -> periods in s; None keeps the default; '' is an error.

    Examples
    --------
    >>> parse_periods("0.064, 0.128")
    (0.064, 0.128)
    """
    if text is None:
        return None
    try:
        periods = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InvalidParameterError(f"--periods must be comma-separated seconds, "
                                    f"got {text[:60]!r}") from None
    lim = LIMITS["period"]  # the limit of simulate --period and of a config's periods
    if not periods or any(lim.problem(v) is not None for v in periods):
        raise InvalidParameterError(f"--periods must be seconds in {lim.range_text}, "
                                    f"got {text[:60]!r}")
    return periods


def _run_experiment(args: argparse.Namespace, out: str,
                    periods: tuple[float, ...] | None) -> Any:
    """Call the experiment's entry point with the command's options."""
    from ..config import PAPER

    modes = tuple(dict.fromkeys(args.controller or ()))
    progress = not args.no_progress and sys.stderr.isatty()
    if args.name == "paper":
        from ..experiments.paper import run_paper_experiment

        return run_paper_experiment(
            seeds=args.seeds, out_dir=out, workers=args.workers, scheduler=args.scheduler,
            progress=progress, figures=not args.no_figures, reduced=args.reduced,
            verbose=args.verbose,
            periods=periods or PAPER.periods, planar_mode=args.planar_mode,
            config=args.config, controllers=modes or None)
    for flag, value in (("--periods", periods), ("--planar-mode", args.planar_mode),
                        ("--config", args.config)):
        if value is not None:
            raise InvalidParameterError(f"{flag} is not an option of the {args.name} experiment")
    if len(modes) > 1:
        raise InvalidParameterError(f"the {args.name} experiment runs one --controller at a time")
    from ..experiments.breaking import run_breaking_experiment

    seeds: dict[str, int] = {} if args.seeds is None else {"seeds": args.seeds}
    return run_breaking_experiment(
        out_dir=out, reduced=args.reduced, workers=args.workers, scheduler=args.scheduler,
        progress=progress, figures=not args.no_figures, verbose=args.verbose,
        controller=modes[0] if modes else None, **seeds)


def run(args: argparse.Namespace) -> int:
    from ..experiments.report import analyze
    from .report import print_verdicts

    periods = parse_periods(args.periods)
    if args.seeds is not None and not 1 <= args.seeds <= 10_000:
        raise InvalidParameterError(f"--seeds must be in 1..10000, got {args.seeds}")
    out = args.out or f"out/{args.name}"
    check_output_dir(out)  # missing folders (out/ too) are created, from any working folder
    if args.name == "worlds":
        return _run_worlds(args, out, periods)
    for flag, value in (("--worlds", args.worlds), ("--objects", args.objects)):
        if value is not None:
            raise InvalidParameterError(f"{flag} is an option of the worlds experiment only")
    try:
        result = _run_experiment(args, out, periods)
    except KeyboardInterrupt:
        print(f"robocage: interrupted; rows so far are kept in {out}, rerun the same command "
              "to resume", file=sys.stderr)
        return 130
    if args.name == "breaking":
        print(f"breaking analysis: {out}/breaking.md (+ breaking.json, breaking.png)")
        for obj, verdict in result.objects.items():
            print(f"  {obj}: {verdict}")
        return 0
    print(f"report: {result}")
    results = result.parent
    if (results / "results.jsonl").exists():
        print_verdicts(analyze(results / "results.jsonl"))
    return 0


def _run_worlds(args: argparse.Namespace, out: str, periods: tuple[float, ...] | None) -> int:
    from ..experiments.worlds import run_worlds_experiment

    for flag, value in (("--planar-mode", args.planar_mode), ("--config", args.config)):
        if value is not None:
            raise InvalidParameterError(f"{flag} is not an option of the worlds experiment")
    split = lambda text: tuple(v.strip() for v in text.split(",") if v.strip()) if text else None  # noqa: E731
    seeds = args.seeds if args.seeds is not None else (2 if args.reduced else 10)
    try:
        report = run_worlds_experiment(
            out, worlds=split(args.worlds), objects=split(args.objects),
            controllers=tuple(dict.fromkeys(args.controller or ("virtual", "leader"))),
            periods=periods or ((0.064,) if args.reduced else (0.064, 0.128, 0.256)), seeds=seeds,
            workers=args.workers, scheduler=args.scheduler, figures=not args.no_figures)
    except KeyboardInterrupt:
        print(f"robocage: interrupted; rows so far are kept in {out}, rerun the same command "
              "to resume", file=sys.stderr)
        return 130
    print(f"report: {report}")
    return 0
