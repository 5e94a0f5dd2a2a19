"""The first plans with an empty numba cache against warm ones (issue 25: no wait on first use).

Each row runs ``python -m robocage plan --shape SHAPE`` in a fresh process, with
``NUMBA_CACHE_DIR`` a fresh temporary folder (the source tree's caches are not touched):

1. cold: ``paper:b`` first, then the L (non-convex, planned up to k = 5) in the same
   cache: what a newcomer without the warm-up waits for, each the first of its kind;
2. warm: the same two again (everything cached);
3. after ``python -m robocage.warmup`` (as ``make venv`` runs it) into another fresh
   folder: the warm-up itself, then the two plans (the first plans after an install).

Wall and CPU seconds (user + system of the process and its children) per run, and the
ratio cold / warm. CPU seconds depend less on the machine's load than wall seconds.
``REPEAT`` rounds (each with fresh folders).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time

__all__ = ["main"]

#: The convex and the non-convex plan timed.
SHAPES = {"paper:b": "paper:b", "L": "polygon:0,0;1,0;1,0.3;0.3,0.3;0.3,1;0,1"}
REPEAT = 1


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(args: list[str], cache: str) -> tuple[float, float, str]:
    """(wall s, CPU s, stderr) of ``python -m ARGS`` with numba's cache in ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    c0, t0 = _cpu(), time.perf_counter()
    res = subprocess.run([sys.executable, "-m", *args], env=env, capture_output=True,
                         text=True, check=False)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {res.returncode}: {res.stderr[-300:]}")
    return wall, cpu, res.stderr


def _plan(name: str, cache: str) -> dict:
    wall, cpu, err = _run(["robocage", "plan", "--shape", SHAPES[name]], cache)
    return {"wall": wall, "cpu": cpu, "notice": "compiling" in err}


def _round() -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="robocage-cold-") as cold:
        for name in SHAPES:
            out[f"cold {name}"] = _plan(name, cold)
        for name in SHAPES:
            out[f"warm {name}"] = _plan(name, cold)
    with tempfile.TemporaryDirectory(prefix="robocage-warmup-") as cache:
        wall, cpu, _ = _run(["robocage.warmup"], cache)
        out["warm-up"] = {"wall": wall, "cpu": cpu, "notice": False}
        for name in SHAPES:
            out[f"after warm-up {name}"] = _plan(name, cache)
    return out


def main() -> dict:
    rounds = []
    for r in range(REPEAT):
        got = _round()
        rounds.append(got)
        print(f"round {r + 1}:")
        for row, v in got.items():
            note = "  (compile notice shown)" if v["notice"] else ""
            print(f"  {row:<22} {v['wall']:7.1f} s wall {v['cpu']:7.1f} s CPU{note}")
        for name in SHAPES:
            c, w = got[f"cold {name}"], got[f"warm {name}"]
            print(f"  cold / warm {name:<10} {c['wall'] / w['wall']:6.1f}x wall "
                  f"{c['cpu'] / w['cpu']:6.1f}x CPU")
    return {"rounds": rounds}


if __name__ == "__main__":
    main()
