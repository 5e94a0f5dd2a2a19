"""Running a sweep: resumable, on a local process pool or a Dask cluster.

`run_sweep` works in this order, so that nothing runs before everything is known to
be right:

1. the results file is checked (writable regular file or new file in a writable folder)
   and locked (one writer);
2. its end is made whole, losing nothing (`repair_results`:
   size and format first; a complete last row gets its newline, a half row is moved to
   ``RESULTS.corrupt``), its rows are read (unreadable lines counted); rows written by
   other `versions` stop the sweep unless ``allow_mixed``;
3. every grid entry is checked and planned (`expand_tasks`);
   every stored plan row of the built-in planner is re-certified before it is reused;
4. the episodes not yet in the file run, each finished row appended at once (flushed and
   fsync'ed by the parent only).

Ctrl-C and SIGTERM stop cleanly (``interrupted``); a SIGKILL loses at most the rows in
flight, and the pool's workers exit with their parent. A lost Dask cluster raises
`ClusterError` and writes no row for the episodes that did not run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._result import ResultMixin, as_axes
from ..errors import InvalidParameterError, ResultsFileError
from ..versions import versions
from ._dask import DASK_TIMEOUT, check_address, probe_scheduler, run_dask
from ._pool import Job, run_local
from .config import SweepConfig
from .registry import resolve_target
from .results import ResultsWriter, final_rows, read_results, repair_results, version_key
from .tasks import Task, expand_tasks

__all__ = ["SweepSummary", "run_sweep"]


@dataclass(frozen=True)
class SweepSummary(ResultMixin):
    """What a call of `run_sweep` did.

    Attributes
    ----------
    results_path : str
    total : int
        Episodes in the configuration.
    skipped : int
        Episodes already in the results file (not rerun).
    ran : int
        Episodes finished in this call (ok + errors).
    ok, errors : int
    plans_computed : int
    interrupted : bool
        The sweep was stopped (Ctrl-C / SIGTERM); rerun to resume.
    wall_seconds : float
        Time spent running episodes (s), excluding planning.
    plan_seconds : float
        Time spent checking and planning in the parent (s).
    workers : int
        Local worker processes (0 for a Dask cluster).
    scheduler : str or None
    skipped_lines : int
        Unreadable lines of the results file (ignored).
    duplicate_rows : int
        Rows of the results file ignored because their key already had a final row.
    """

    results_path: str
    total: int
    skipped: int
    ran: int
    ok: int
    errors: int
    plans_computed: int
    interrupted: bool
    wall_seconds: float
    plan_seconds: float
    workers: int
    scheduler: str | None
    skipped_lines: int = 0
    duplicate_rows: int = 0

    @property
    def episodes_per_second(self) -> float:
        """Episodes finished per second of `wall_seconds`."""
        return self.ran / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def complete(self) -> bool:
        """Every episode of the configuration is in the results file."""
        return not self.interrupted and self.skipped + self.ran == self.total

    def to_json(self) -> dict[str, Any]:
        """Plain JSON with ``episodes_per_second`` and ``complete``."""
        from .._json import SCHEMA_VERSION

        d = dataclasses.asdict(self)
        d["episodes_per_second"] = round(self.episodes_per_second, 4)
        d["complete"] = self.complete
        d["schema_version"] = SCHEMA_VERSION
        return d

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Bar chart of ok / error / skipped episodes (`robocage.viz.report.plot_summary`)."""
        from ..viz.report import plot_summary

        out = plot_summary(self, ax=ax, **kwargs)
        return ax if ax is not None else as_axes(out)


class _Progress:
    def __init__(self, enabled: bool, total: int, skipped: int, name: str):
        self.bar: Any = None
        self.ok = self.err = 0
        self.note = ""
        if not enabled or total == 0:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("{task.fields[status]}"),
                            TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
                            console=Console(stderr=True), transient=False)
        self.task = self.bar.add_task(f"{name} ({skipped} done before)", total=total,
                                      status="")
        self.bar.start()

    def status(self, note: str) -> None:
        self.note = note
        if self.bar is not None:
            self.bar.update(self.task, status=note or f"ok {self.ok} err {self.err}")
        elif note:
            import sys

            print(f"robocage: {note}", file=sys.stderr, flush=True)

    def advance(self, row: Mapping[str, Any]) -> None:
        if row.get("status") == "ok":
            self.ok += 1
        else:
            self.err += 1
        if self.bar is not None:
            self.bar.update(self.task, advance=1, status=f"ok {self.ok} err {self.err}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:  # noqa: ARG001
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _base_row(task: Task, vers: Mapping[str, str]) -> dict[str, Any]:
    spec = task.spec_dict
    return {"type": "episode", "key": task.key, "spec": spec, "label": task.label,
            "grid": task.grid, "plan_key": task.plan_key, "shape_spec": spec.get("object"),
            "robot_count": spec.get("robots"), "controller": spec.get("controller", "virtual"),
            "period": spec.get("period"), "noise": spec.get("noise"), "seed": spec.get("seed"),
            "versions": dict(vers)}


def _check_versions(path: Path, rows: list[dict], allow_mixed: bool) -> None:
    here = version_key(versions())
    other = {version_key(r.get("versions")) for r in rows if r.get("type") in ("episode", "plan")}
    other.discard(here)
    if other and not allow_mixed:
        found = ", ".join(sorted("unversioned (older rows)" if v is None
                                 else "/".join(x for _, x in v) for v in other))
        raise ResultsFileError(
            f"results file {path} holds rows of other versions ({found}; this is "
            f"{'/'.join(x for _, x in here or ())}): use a new results file, or "
            "allow_mixed=True (--allow-mixed) to add to it")


def _check_args(workers: Any, timeout: Any) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
        raise InvalidParameterError(f"timeout must be a positive number of seconds, got {timeout!r}")


def run_sweep(config: SweepConfig, results: str | os.PathLike | None = None, *,  # noqa: PLR0913
              workers: int | None = None, scheduler: Any = None, progress: bool = True,
              retry_errors: bool = False, on_row: Callable[[dict], None] | None = None,
              allow_code: bool = False, allow_mixed: bool = False,
              timeout: float = DASK_TIMEOUT, verbose: bool = False) -> SweepSummary:
    """Run (or resume) a sweep, appending each finished episode to the results file.

    Parameters
    ----------
    config : SweepConfig
    results : path, optional
        Results file (JSON Lines); default `SweepConfig.results_path`.
    workers : int, optional
        Local worker processes (default: the number of CPUs, at most the number of episodes).
    scheduler : str or distributed.Client, optional
        ``"tcp://host:port"`` of an existing Dask scheduler (or a client/cluster object):
        episodes run there instead of the local pool.
    progress : bool
        Show a rich progress bar with the estimated time left.
    retry_errors : bool
        Rerun episodes whose row is an error (the new row supersedes the old one).
    on_row : callable, optional
        Called in the parent with every row written.
    allow_code : bool
        Trust the configuration as code: its ``episode`` / ``planner`` may name any
        ``module:function`` (otherwise only built-ins and ``robocage.episodes`` entry points).
        A configuration loaded with ``load_config(..., allow_code=True)`` is trusted too.
    allow_mixed : bool
        Add rows to a results file written by other versions.
    timeout : float
        Seconds to wait for a Dask scheduler to answer, and for its first worker.
    verbose : bool
        Let Dask's own log lines through to stderr (off by default: a lost cluster is one
        `ClusterError` line).

    Returns
    -------
    SweepSummary
        ``interrupted`` is true after Ctrl-C or SIGTERM; the rows written are kept.

    Raises
    ------
    ConfigError, LimitExceededError
        A grid entry is invalid, a function is not allowed, or a plan fails (nothing runs).
    ResultsFileError
        The results file is unusable, of other versions, or a write failed (rows so far kept).
    ClusterError
        The Dask cluster is unreachable, has no worker, or was lost (unrun episodes are
        not recorded; rerun to run them).
    """
    _check_args(workers, timeout)
    allow_code = bool(allow_code or config.allow_code)
    path = Path(results) if results is not None else config.results_path
    target = resolve_target(config.episode, "episode", allow_code=allow_code)
    sched = scheduler if isinstance(scheduler, str) or scheduler is None else repr(scheduler)
    if isinstance(scheduler, str):  # before any planning: a wrong address fails fast
        check_address(scheduler)  # at once, without the network (port 99999)
        try:
            with _sigterm_as_interrupt():
                probe_scheduler(scheduler, timeout)
        except KeyboardInterrupt:
            return SweepSummary(results_path=os.fspath(path), total=0, skipped=0, ran=0, ok=0,
                                errors=0, plans_computed=0, interrupted=True, wall_seconds=0.0,
                                plan_seconds=0.0, workers=0, scheduler=sched)
    writer = ResultsWriter(path)  # check and lock first: no other sweep may append
    vers = versions()
    bar = None
    try:
        note = repair_results(path).message(path)
        if note is not None:
            print(f"robocage: warning: {note}", file=sys.stderr, flush=True)
        rows, skipped_lines = read_results(path)
        _check_versions(path, rows, allow_mixed)
        done, dup_e = final_rows(rows, "episode")
        plans, dup_p = final_rows(rows, "plan")
        t_plan = time.perf_counter()
        new_plans: list[dict] = []

        def write_plan(row: dict) -> None:
            writer.write(row)
            new_plans.append(row)

        tasks = expand_tasks(config, plans, write_plan, allow_code=allow_code,
                             plans_source=f"results file {path}")
        plan_seconds = time.perf_counter() - t_plan
        for row in new_plans:
            plans[row["key"]] = row
        writer.write({"type": "meta", "config": config.to_json(), "versions": vers,
                      "started": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")})
        todo = [t for t in tasks if t.key not in done
                or (retry_errors and done[t.key].get("status") != "ok")]
        skipped = len(tasks) - len(todo)
        counts = {"ok": 0, "error": 0}
        bar = _Progress(progress, len(todo), skipped, config.name)

        def emit(row: dict) -> None:
            writer.write(row)
            counts["ok" if row.get("status") == "ok" else "error"] += 1
            assert bar is not None
            bar.advance(row)
            if on_row is not None:
                on_row(row)

        jobs = [Job(base=_base_row(t, vers),
                    plan=(plans[t.plan_key].get("plan") if t.plan_key in plans else None),
                    series=t.series) for t in todo]
        n_workers = 0
        if scheduler is None:
            n_workers = workers or min(os.cpu_count() or 1, max(len(jobs), 1))
        interrupted = False
        t0 = time.perf_counter()
        try:
            with _sigterm_as_interrupt():
                if jobs and scheduler is None:
                    run_local(target, jobs, n_workers, emit)
                elif jobs:
                    run_dask(target, jobs, scheduler, emit, timeout=timeout, status=bar.status,
                             verbose=verbose)
        except KeyboardInterrupt:
            interrupted = True
        wall = time.perf_counter() - t0
    finally:
        if bar is not None:
            bar.close()
        writer.close()
    return SweepSummary(results_path=os.fspath(path), total=len(tasks), skipped=skipped,
                        ran=counts["ok"] + counts["error"], ok=counts["ok"],
                        errors=counts["error"], plans_computed=len(new_plans),
                        interrupted=interrupted, wall_seconds=round(wall, 4),
                        plan_seconds=round(plan_seconds, 4), workers=n_workers,
                        scheduler=sched, skipped_lines=skipped_lines,
                        duplicate_rows=dup_e + dup_p)
