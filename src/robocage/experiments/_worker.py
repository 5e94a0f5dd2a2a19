"""What runs inside a worker process: one episode, and the guard against orphaned workers."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .._json import dumps, plain
from .registry import load_target

#: seconds between two checks of a worker that its parent is alive
PARENT_POLL_SECONDS = 0.25


def one_line(exc: BaseException, limit: int = 500) -> str:
    """``Type: message`` of an exception on one line, at most ``limit`` characters."""
    return " ".join(f"{type(exc).__name__}: {exc}".split())[:limit]


def _die_with_parent(parent_pid: int) -> None:
    """Make this process exit when ``parent_pid`` dies (Linux: the kernel; else a thread)."""
    with contextlib.suppress(Exception):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent_pid:  # the parent died before the line above
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_SECONDS)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="robocage-parent-watch", daemon=True).start()


def worker_init(parent_pid: int) -> None:
    """Initializer of the local pool's workers."""
    # Ctrl-C goes to the whole process group; only the parent handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent_pid)


def execute(target: str, base: Mapping[str, Any], plan: dict | None, series: bool) -> dict:
    """Run one episode in a worker and return its row; never raises for an episode error.

    ``target`` is a ``module:function`` already allowed by the parent
    (`robocage.experiments.registry.resolve_target`).
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {**base, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    try:
        fn = load_target(target)
        result = fn(dict(base["spec"]), plan, series=series)
        if not isinstance(result, Mapping):
            raise TypeError(f"episode function returned {type(result).__name__}, not a dict")
        row.update(status="ok", result=plain(result), error=None)
        dumps(row)  # fail here (in the worker) rather than in the writer
    except Exception as exc:  # noqa: BLE001 - an episode error becomes an error row
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        row.update(status="error", result=None, error=one_line(exc) + where)
    row["wall_seconds"] = round(time.perf_counter() - t0, 4)
    return row
