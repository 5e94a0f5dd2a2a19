"""Sweeps on a Dask distributed cluster: failures of the cluster are never episode results.

* The address is checked, then probed with a bounded handshake (an HTTP server or a silent
  port gives a `ClusterError` within the timeout, and SIGTERM still
  interrupts the wait).
* With no worker (at the start, or when all have left mid-sweep), the sweep reports
  "waiting for workers" and gives up after the timeout.
* A worker that dies makes its episodes suspects; each is rerun alone, and the one that
  kills a worker again is recorded as an error row (the local pool does the same).
* Any other failure (the scheduler lost, the connection closed) stops the sweep with
  ``ClusterError("cluster lost ...")``: no row is written for the episodes that did not
  run, so a rerun runs them.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import re
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..errors import ClusterError, MissingDependencyError
from ._pool import Job, error_row
from ._worker import execute, one_line

#: seconds to wait for a scheduler to answer, and for a first worker
DASK_TIMEOUT = 10.0

#: loggers that write to stderr when a cluster goes away (silenced unless ``verbose``)
_NOISY_LOGGERS = ("distributed", "tornado", "asyncio", "bokeh")

_ADDRESS_RE = re.compile(r"^(tcp|tls|inproc|ws|wss|ucx)://[^\s/:]+(:\d{1,5})?$|^inproc://.+$")


def _one_line(exc: BaseException) -> str:
    return one_line(exc, 300)


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
        return await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def check_address(address: Any) -> str:
    """Return ``address`` stripped, or raise `ClusterError` at once (no network).

    The form must be ``tcp://HOST:PORT`` (or another Dask protocol) with a port in 1..65535.
    """
    if not isinstance(address, str) or not _ADDRESS_RE.match(address.strip()):
        raise ClusterError(f"scheduler {address!r} is not an address like tcp://HOST:PORT")
    address = address.strip()
    port = address.rpartition(":")[2]
    if not address.startswith("inproc://") and port.isdigit() \
            and not 1 <= int(port) <= 65535:
        raise ClusterError(f"scheduler {address}: port {int(port)} is not a TCP port "
                           "(1..65535)")
    return address


@contextlib.contextmanager
def quiet_dask_logging(verbose: bool = False) -> Iterator[None]:
    """Keep Dask's (and its network stack's) log lines off stderr unless ``verbose``.

    A lost scheduler makes ``distributed`` log tracebacks of 30+ lines; the sweep says the
    same in one `ClusterError` line. Each of their loggers (``distributed.client``
    has its own stderr handler) gets a ``NullHandler`` and stops propagating for the
    duration (so Python's last-resort handler prints nothing either).
    """
    if verbose:
        yield
        return
    with contextlib.suppress(ImportError):
        import distributed  # noqa: F401 - it configures its loggers on import
    names = [n for n in list(logging.root.manager.loggerDict)
             if any(n == p or n.startswith(p + ".") for p in _NOISY_LOGGERS)]
    saved = []
    for name in dict.fromkeys([*_NOISY_LOGGERS, *names]):
        lg = logging.getLogger(name)
        saved.append((lg, list(lg.handlers), lg.propagate))
        lg.handlers = [logging.NullHandler()]
        lg.propagate = False
    try:
        yield
    finally:
        for lg, handlers, propagate in saved:
            lg.handlers = handlers
            lg.propagate = propagate


def probe_scheduler(address: str, timeout: float = DASK_TIMEOUT) -> None:
    """Raise `ClusterError` unless a Dask scheduler answers at ``address`` in time."""
    address = check_address(address)
    try:
        reply = asyncio.run(_identity(address, timeout))
    except TimeoutError:
        raise ClusterError(f"no Dask scheduler answered at {address} within {timeout:g} s") \
            from None
    except OSError as exc:
        if "timed out" in str(exc).lower():
            raise ClusterError(f"no Dask scheduler answered at {address} within {timeout:g} s") \
                from None
        raise ClusterError(f"cannot connect to Dask scheduler {address}: {_one_line(exc)}") \
            from None
    except (ValueError, TypeError) as exc:
        raise ClusterError(f"cannot connect to Dask scheduler {address}: {_one_line(exc)}") \
            from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ClusterError(f"{address} answered, but not as a Dask scheduler")


def _client(scheduler: Any, timeout: float) -> tuple[Any, bool]:
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - the dask extra
        raise MissingDependencyError("a Dask scheduler needs dask.distributed: "
                                     "pip install 'robocage[dask]'") from exc
    if isinstance(scheduler, str):
        probe_scheduler(scheduler, timeout)
        try:
            return Client(scheduler.strip(), timeout=timeout, set_as_default=False), True
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"cannot connect to Dask scheduler {scheduler}: "
                               f"{_one_line(exc)}") from None
    if hasattr(scheduler, "submit"):
        return scheduler, False
    if hasattr(scheduler, "scheduler_address"):
        return _client(scheduler.scheduler_address, timeout)
    raise ClusterError(f"scheduler must be an address or a distributed Client, got {scheduler!r}")


def _wait_for_workers(client: Any, timeout: float, status: Callable[[str], None]) -> None:
    deadline = time.monotonic() + timeout
    told = False
    while True:
        try:
            n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        except TypeError:  # older distributed: no n_workers argument
            n = len(client.scheduler_info().get("workers", {}))
        except Exception as exc:  # noqa: BLE001 - the scheduler went away
            raise ClusterError(f"cluster lost while waiting for workers: {_one_line(exc)}") \
                from None
        if n:
            if told:
                status("")
            return
        if not told:
            status("waiting for workers")
            told = True
        if time.monotonic() > deadline:
            raise ClusterError(f"no Dask worker joined the scheduler within {timeout:g} s")
        time.sleep(0.2)


def run_dask(target: str, jobs: Sequence[Job], scheduler: Any, emit: Callable[[dict], None],
             *, timeout: float = DASK_TIMEOUT, status: Callable[[str], None] = lambda _: None,
             verbose: bool = False) -> None:
    """Run ``jobs`` on a Dask cluster, calling ``emit`` with each row.

    Dask's own log lines stay off stderr unless ``verbose`` (`quiet_dask_logging`).

    Raises
    ------
    ClusterError
        If the scheduler cannot be reached, has no worker within ``timeout``, or is lost
        during the sweep (no row is written for the episodes that did not run).
    """
    with quiet_dask_logging(verbose):
        _run_dask(target, jobs, scheduler, emit, timeout, status)


def _run_dask(target: str, jobs: Sequence[Job], scheduler: Any, emit: Callable[[dict], None],
              timeout: float, status: Callable[[str], None]) -> None:
    client, own = _client(scheduler, timeout)
    futures: dict[Any, Job] = {}
    try:
        _wait_for_workers(client, timeout, status)
        for job in jobs:
            futures[client.submit(execute, target, *job, pure=False)] = job
        suspects: list[Job] = []
        finished = 0
        for fut in _completed(client, list(futures), timeout, status):
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - classified below
                if type(exc).__name__ != "KilledWorker":
                    raise _lost(exc, len(futures) - finished) from None
                suspects.append(futures[fut])  # it, or a task beside it, killed the worker
                continue
            finished += 1
            emit(row)
        # rerun each suspect alone: the one that kills its worker again is the culprit
        for job in suspects:
            fut = client.submit(execute, target, *job, pure=False)
            futures[fut] = job
            try:
                emit(fut.result())
            except Exception as exc:  # noqa: BLE001
                if type(exc).__name__ != "KilledWorker":
                    raise _lost(exc, len(suspects)) from None
                emit(error_row(job.base, "worker process died while running this episode "
                                         f"({_one_line(exc)})"))
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(pending)
        if own:
            with contextlib.suppress(Exception):
                client.close(timeout=2)


def _worker_count(client: Any) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - the scheduler went away: the futures will say so
        return 1


def _completed(client: Any, futures: list, timeout: float, status: Callable[[str], None]):
    """Yield ``futures`` as they finish; stop with ClusterError when no worker is left.

    With no worker for ``timeout`` s (all of them gone mid-sweep), the remaining episodes
    would wait forever: that is a lost cluster, reported as such.
    """
    from distributed import as_completed

    ac = as_completed(futures, loop=client.loop)
    alone_since: float | None = None
    next_check = 0.0
    left = len(futures)
    while not ac.is_empty():
        if ac.has_ready():
            for fut in ac.next_batch(block=False):
                left -= 1
                yield fut
            continue
        now = time.monotonic()
        if now >= next_check:
            next_check = now + 0.5
            if _worker_count(client) == 0:
                if alone_since is None:
                    alone_since = now
                    status("waiting for workers")
                elif now - alone_since > timeout:
                    raise ClusterError(f"cluster lost: no Dask worker for {timeout:g} s; "
                                       f"{left} episode(s) not run and not recorded, rerun "
                                       "to run them")
            elif alone_since is not None:
                alone_since = None
                status("")
        time.sleep(0.02)


#: exceptions of a connection to the scheduler that went away
_CONNECTION_LOST = ("FutureCancelledError", "CancelledError", "CommClosedError",
                    "ConnectionRefusedError", "ConnectionResetError", "StreamClosedError")


def _lost(exc: BaseException, unrun: int) -> ClusterError:
    name = type(exc).__name__
    text = str(exc).lower()
    why = ("the connection to the scheduler was lost"
           if name in _CONNECTION_LOST or "connection" in text or isinstance(exc, OSError)
           else f"{name} from the cluster")
    return ClusterError(f"cluster lost: {why}; {unrun} episode(s) not run and not "
                        "recorded, rerun to run them (--verbose shows Dask's log)")
