"""``robocage sweep CONFIG.toml``: run or resume a grid of episodes."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from .._json import SCHEMA_VERSION, plain
from ..errors import OutputError
from ._types import int_in
from .common import print_json, supported_kwargs
from .outputs import vocabulary

__all__ = ["register", "run", "add_execution_arguments", "summary_line", "check_results_path"]


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--no-progress`` (shared with ``experiment``)."""
    parser.add_argument("--workers", type=int_in(1, 1024), default=None, metavar="N",
                        help="local worker processes (default: number of CPUs)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on an existing Dask distributed cluster instead")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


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
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(p)
    p.set_defaults(func=run)


def check_results_path(path: str | os.PathLike | None, flag: str = "--results") -> None:
    """A results file must be a writable file in an existing, writable directory."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{flag} {p} is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{flag} {p}: directory {parent} does not exist")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{flag} {p}: file is not writable")
    if not p.exists() and not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{flag} {p}: directory {parent} is not writable")


def summary_line(summary: Any) -> str:
    """One line: state, counts, throughput and the results path."""
    s = summary
    state = "interrupted" if s.interrupted else ("complete" if s.complete else "incomplete")
    return (f"sweep {state}: {s.ran} episode(s) run ({s.ok} ok, {s.errors} error), "
            f"{s.skipped} already done, {s.total} in total; {s.plans_computed} plan(s) computed; "
            f"{s.wall_seconds:.1f} s, {s.episodes_per_second:.2f} episodes/s -> {s.results_path}")


def _flags(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, str]]:
    wanted: dict[str, Any] = {}
    explicit: dict[str, str] = {}
    for key, flag in (("allow_mixed", "--allow-mixed"), ("allow_code", "--allow-code")):
        if getattr(args, key, False):
            wanted[key], explicit[key] = True, flag
    return wanted, explicit


def run(args: argparse.Namespace) -> int:
    from ..experiments.sweep import load_config, run_sweep

    check_results_path(args.results)
    wanted, explicit = _flags(args)
    load_kw = {k: v for k, v in wanted.items() if k == "allow_code"}
    cfg = load_config(args.config, **supported_kwargs(
        load_config, load_kw, {k: f for k, f in explicit.items() if k == "allow_code"}))
    if args.controller:
        cfg = _with_controllers(cfg, tuple(dict.fromkeys(args.controller)))
    run_kw = dict(workers=args.workers, scheduler=args.scheduler,
                  progress=not args.no_progress and sys.stderr.isatty(),
                  retry_errors=args.retry_errors)
    run_kw.update(wanted)  # allow_mixed (and allow_code where run_sweep takes it too)
    summary = run_sweep(cfg, args.results, **supported_kwargs(
        run_sweep, run_kw, {k: f for k, f in explicit.items() if k == "allow_mixed"}))
    if args.json:
        doc = vocabulary(plain(summary.to_json()), "wall_seconds")
        doc["schema_version"] = SCHEMA_VERSION
        print_json(doc)
    else:
        print(summary_line(summary))
    if summary.interrupted:
        print("robocage: interrupted; the rows written are kept, rerun to resume",
              file=sys.stderr)
        return 130
    return 0


def _with_controllers(cfg: Any, modes: tuple[str, ...]) -> Any:
    """The configuration with its controller axis replaced by ``modes``."""
    from ..errors import InvalidParameterError

    method = getattr(cfg, "with_controllers", None)
    if method is None:
        raise InvalidParameterError("--controller is not supported by this version of "
                                    "robocage's sweep (set the controller axis in the TOML)")
    return method(modes)
