"""The local process pool of a sweep: spawn workers that die with their parent.

A worker that dies while running an episode (a crash, ``os._exit``) breaks the pool; the
episodes that were in flight are then rerun one at a time, so the one that kills its worker
is found and recorded as an error row, and the others still run.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, NamedTuple

from ._worker import execute, worker_init


class Job(NamedTuple):
    """One episode to send to a worker."""

    base: dict[str, Any]
    plan: dict | None
    series: bool


def error_row(base: Mapping[str, Any], message: str) -> dict:
    """The error row of an episode that could not produce a row of its own."""
    return {**base, "status": "error", "result": None, "error": message, "wall_seconds": 0.0}


def _new_pool(n: int) -> ProcessPoolExecutor:
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=worker_init,
                               initargs=(os.getpid(),))


def _procs(pool: ProcessPoolExecutor) -> list:
    return list((getattr(pool, "_processes", None) or {}).values())


def _kill(pool: ProcessPoolExecutor) -> None:
    for p in _procs(pool):
        with contextlib.suppress(Exception):
            p.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in _procs(pool):
        with contextlib.suppress(Exception):
            p.join(timeout=2)


def _run_alone(target: str, job: Job, emit: Callable[[dict], None]) -> None:
    solo = _new_pool(1)
    try:
        fut = solo.submit(execute, target, *job)
        procs = _procs(solo)
        try:
            emit(fut.result())
        except BrokenProcessPool:
            for proc in procs:
                proc.join(timeout=10)  # it is dead: this only collects its exit code
            codes = [proc.exitcode for proc in procs if proc.exitcode not in (None, 0)]
            code = f" (exit code {codes[0]})" if codes else ""
            emit(error_row(job.base, f"worker process died while running this episode{code}"))
    finally:
        _kill(solo)


def run_local(target: str, jobs: Sequence[Job], workers: int,
              emit: Callable[[dict], None]) -> None:
    """Run ``jobs`` on ``workers`` spawned processes, calling ``emit`` with each row."""
    queue = deque(jobs)
    suspects: list[Job] = []
    window = max(2 * workers, 2)
    pool = _new_pool(workers)
    inflight: dict[Future, Job] = {}
    try:
        while queue or inflight or suspects:
            if suspects:
                pool.shutdown(wait=True, cancel_futures=True)
                for job in suspects:
                    _run_alone(target, job, emit)
                suspects = []
                pool = _new_pool(workers)
                continue
            broken = False
            while queue and len(inflight) < window and not broken:
                job = queue.popleft()
                try:
                    inflight[pool.submit(execute, target, *job)] = job
                except BrokenProcessPool:  # a worker died since the last wait
                    broken = True
                    suspects.append(job)
            done: set[Future] = set()
            if inflight and not broken:
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            for fut in done:
                job = inflight.pop(fut)
                try:
                    emit(fut.result())
                except BrokenProcessPool:
                    broken = True
                    suspects.append(job)
            if broken:
                for fut, job in inflight.items():
                    if fut.done() and not fut.cancelled() and fut.exception() is None:
                        emit(fut.result())  # finished before the pool broke
                    else:
                        suspects.append(job)
                inflight.clear()
    finally:
        _kill(pool)

