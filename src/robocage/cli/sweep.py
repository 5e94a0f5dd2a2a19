"""``robocage sweep CONFIG.toml``: run or resume a grid of episodes."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from .._json import plain
from .._result import check_output_place
from ._types import float_in, int_in
from .common import print_json

__all__ = ["register", "run", "add_execution_arguments", "summary_line", "check_results_path"]


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--no-progress``, ``--verbose`` (shared with
    ``experiment``)."""
    parser.add_argument("--workers", type=int_in(1, 1024), default=None, metavar="N",
                        help="local worker processes (default: number of CPUs)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on an existing Dask distributed cluster instead")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--verbose", action="store_true",
                        help="with --scheduler: let Dask's own log lines through to stderr")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a grid of episodes (resumable)",
        description="Run the episodes of a TOML sweep configuration, appending each finished "
                    "episode to the results file (JSON Lines). Rerunning skips finished "
                    "episodes, so an interrupted sweep resumes where it stopped. A "
                    "configuration is data: it can only name registered episode functions.")
    p.add_argument("config", metavar="CONFIG.toml", help="sweep configuration")
    p.add_argument("--results", default=None, metavar="PATH",
                   help="results file (default: the configuration's 'results', relative to it)")
    p.add_argument("--retry-errors", action="store_true",
                   help="rerun episodes whose previous row is an error")
    p.add_argument("--controller", choices=("virtual", "leader"), action="append",
                   default=None, help="formation controller(s) of every episode, replacing the "
                                      "configuration's controller axis (repeatable)")
    p.add_argument("--allow-mixed", action="store_true",
                   help="resume a results file written by another robocage version")
    p.add_argument("--allow-code", action="store_true",
                   help="TRUST the configuration: let it name any importable Python callable")
    p.add_argument("--timeout", type=float_in(0, 86_400, open_lo=True), default=None,
                   metavar="SECONDS",
                   help="with --scheduler: seconds to wait for the Dask scheduler to answer "
                        "and for its first worker (default 10)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(p)
    p.set_defaults(func=run)


def check_results_path(path: str | os.PathLike | None, flag: str = "--results") -> None:
    """A results file: the one output policy (`robocage._result.check_output_place`)."""
    if path is None:
        return
    check_output_place(path, flag)


def summary_line(summary: Any) -> str:
    """One line: state, counts, throughput and the results path."""
    s = summary
    state = "interrupted" if s.interrupted else ("complete" if s.complete else "incomplete")
    return (f"sweep {state}: {s.ran} episode(s) run ({s.ok} ok, {s.errors} error), "
            f"{s.skipped} already done, {s.total} in total; {s.plans_computed} plan(s) computed; "
            f"{s.wall_seconds:.1f} s, {s.episodes_per_second:.2f} episodes/s -> {s.results_path}")


def run(args: argparse.Namespace) -> int:
    from ..experiments._dask import DASK_TIMEOUT
    from ..experiments.sweep import load_config, run_sweep

    check_results_path(args.results)
    cfg = load_config(args.config, allow_code=args.allow_code)
    if args.controller:
        cfg = cfg.with_controllers(tuple(dict.fromkeys(args.controller)))
    summary = run_sweep(cfg, args.results, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress and sys.stderr.isatty(),
                        retry_errors=args.retry_errors, allow_code=args.allow_code,
                        allow_mixed=args.allow_mixed,
                        timeout=DASK_TIMEOUT if args.timeout is None else args.timeout,
                        verbose=args.verbose)
    if args.json:
        print_json(plain(summary.to_json()))
    else:
        print(summary_line(summary))
    if summary.interrupted:
        print("robocage: interrupted; the rows written are kept, rerun to resume",
              file=sys.stderr)
        return 130
    return 0
