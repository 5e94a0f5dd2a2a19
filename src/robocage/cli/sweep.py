"""``robocage sweep CONFIG.toml``: run or resume a grid of episodes."""

from __future__ import annotations

import argparse
import sys

from .common import print_json

__all__ = ["register", "run", "add_execution_arguments"]


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--no-progress`` (shared with ``experiment``)."""
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local worker processes (default: number of CPUs)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on an existing Dask distributed cluster instead")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a grid of episodes (resumable)",
        description="Run the episodes of a TOML sweep configuration, appending each finished "
                    "episode to the results file (JSON Lines). Rerunning skips finished "
                    "episodes, so an interrupted sweep resumes where it stopped.")
    p.add_argument("config", metavar="CONFIG.toml", help="sweep configuration")
    p.add_argument("--results", default=None, metavar="PATH",
                   help="results file (default: the configuration's 'results', relative to it)")
    p.add_argument("--retry-errors", action="store_true",
                   help="rerun episodes whose previous row is an error")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(p)
    p.set_defaults(func=run)


def summary_line(summary) -> str:
    s = summary
    state = "interrupted" if s.interrupted else ("complete" if s.complete else "incomplete")
    return (f"sweep {state}: {s.ran} episode(s) run ({s.ok} ok, {s.errors} error), "
            f"{s.skipped} already done, {s.total} in total; {s.plans_computed} plan(s) computed; "
            f"{s.wall_seconds:.1f} s, {s.episodes_per_second:.2f} episodes/s -> {s.results_path}")


def run(args: argparse.Namespace) -> int:
    from ..experiments.sweep import load_config, run_sweep

    cfg = load_config(args.config)
    summary = run_sweep(cfg, args.results, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress and sys.stderr.isatty(),
                        retry_errors=args.retry_errors)
    if args.json:
        print_json(summary.to_json())
    else:
        print(summary_line(summary))
    if summary.interrupted:
        print("robocage: interrupted; the rows written are kept, rerun to resume",
              file=sys.stderr)
        return 130
    return 0
