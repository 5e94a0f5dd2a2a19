"""Compile the planner's numba kernels into numba's cache before the first plan.

The formation search runs numba kernels, compiled on their first call and cached on disk
(beside the kernels' sources, or in ``NUMBA_CACHE_DIR``): without a cache the first plan
of a convex shape waits about half a minute, the first of a non-convex shape about as
long again. ``make venv`` (and so ``make test`` and ``make demo``) runs this once after
installing; after a plain ``pip install`` run it yourself::

    python -m robocage.warmup

It plans convex and non-convex shapes (`SHAPES`, the default settings of
``robocage plan``), the two kinds in two processes at once, and prints what was compiled
and how long it took. With a warm cache it compiles nothing and takes a few
seconds. A kernel source that changed invalidates its cache (the next plan, or this,
compiles again).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NamedTuple

__all__ = ["SHAPES", "ShapeWarmUp", "main", "on_kernel_compile", "warm_up"]

#: The plans that compile the kernels, one process per group: convex shapes (the convex
#: search and its mu-cells; paper:a needs k = 4, its separation test) and a non-convex
#: one planned up to k = 5 (three robots by bit rows, the span-aware search with and
#: without its tables, the climb of its tau_max search). Planning the benchmarks' shapes
#: (benchmarks/bench_shapes.py) after them compiles nothing more.
SHAPES = (("paper:a", "paper:b"), ("polygon:0,0;1,0;1,0.3;0.3,0.3;0.3,1;0,1",))


class ShapeWarmUp(NamedTuple):
    """One warm-up process.

    The ``shapes`` planned, its wall time ``seconds`` (compiling and planning) and the
    number of kernel specialisations it ``compiled`` (0: all cached).
    """

    shapes: list[str]
    seconds: float
    compiled: int


@contextlib.contextmanager
def on_kernel_compile(callback: Callable[[str], Any]) -> Iterator[None]:
    """Call ``callback(name)`` each time numba starts compiling a robocage kernel.

    Within the ``with`` block, in this process (numba's compile events; a kernel loaded
    from the cache is not compiled, so nothing is called when the cache is warm).
    """
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            fn = getattr(ev.data.get("dispatcher"), "py_func", None)
            module = str(getattr(fn, "__module__", ""))
            if module.startswith("robocage."):
                callback(f"{module}.{getattr(fn, '__qualname__', '?')}")

        def on_end(self, ev: Any) -> None:
            pass

    listener = _Listener()
    event.register("numba:compile", listener)
    try:
        yield
    finally:
        event.unregister("numba:compile", listener)


def _one(shapes: list[str]) -> ShapeWarmUp:
    """Plan ``shapes`` in this process, counting the kernels compiled."""
    from .planner import plan

    names: list[str] = []
    t0 = time.perf_counter()
    with on_kernel_compile(names.append):
        for shape in shapes:
            plan(shape)
    return ShapeWarmUp(list(shapes), time.perf_counter() - t0, len(names))


def warm_up(shapes: Sequence[Sequence[str]] = SHAPES, jobs: int = 2) -> list[ShapeWarmUp]:
    """Plan each group of ``shapes`` in a fresh process, ``jobs`` processes at a time.

    numba caches the kernels they compile. Returns one `ShapeWarmUp` per group.

    Raises
    ------
    RuntimeError
        A warm-up process failed (its last line of output in the message).
    """
    jobs = max(1, int(jobs))
    cmd = [sys.executable, "-m", "robocage.warmup", "--child"]
    env = dict(os.environ)
    out: list[ShapeWarmUp] = []
    pending = list(shapes)
    running: list[subprocess.Popen] = []
    while pending or running:
        while pending and len(running) < jobs:
            running.append(subprocess.Popen([*cmd, *pending.pop(0)], env=env,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                            text=True))
        proc = running.pop(0)
        stdout, stderr = proc.communicate()
        if proc.returncode != 0:
            last = (stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"warm-up plan failed (exit {proc.returncode}): {last}")
        out.append(ShapeWarmUp(**json.loads(stdout.strip().splitlines()[-1])))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m robocage.warmup [--jobs J]``: compile the kernels; exit 0, or 1 on failure."""
    ap = argparse.ArgumentParser(prog="python -m robocage.warmup",
                                 description="Compile robocage's numba kernels into numba's "
                                             "cache, so that the first plan starts at once.")
    ap.add_argument("--jobs", type=int, default=2, help="plans at once (default 2)")
    ap.add_argument("--child", metavar="SHAPE", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_one(args.child)._asdict()))
        return 0
    print("robocage: compiling the planner's kernels into numba's cache (about a minute "
          "once; a few seconds when cached) ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        done = warm_up(jobs=args.jobs)
    except RuntimeError as exc:
        print(f"robocage: warm-up failed: {exc}", file=sys.stderr)
        return 1
    parts = ", ".join(f"{' + '.join(s.split(':')[0] for s in d.shapes)} {d.compiled} in "
                      f"{d.seconds:.0f} s" for d in done)
    print(f"robocage: warm-up done in {time.perf_counter() - t0:.0f} s (kernels compiled: "
          f"{parts})", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
