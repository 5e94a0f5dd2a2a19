"""Sweep throughput: episodes per second with 1 and 2 local workers (target ratio >= 1.8).

Two workloads, each run in this one process so the numbers are ratios on the same load:

* ``toy``: a CPU-bound pure-Python episode (about 0.1 s), isolating the engine's overhead;
* ``sim``: real MuJoCo transports (``paper:b``, least k, 64 ms, 1 cm noise), plans computed
  once in the parent.

Rates are steady-state: (rows - 1) / (time of the last row - time of the first row), so the
one-off start of the worker processes (imports) is reported apart. ``concurrency`` is the
episodes' own wall time summed over workers divided by the sweep's wall time (about the
worker count when the engine keeps every worker busy); the 1-minute load average is
recorded because the 2 cores are shared and other jobs lower the speed-up. The two sim runs must
give the same rows (determinism across worker counts). ``raw`` is the speed-up of a bare
``multiprocessing`` pool on the same loop (no robocage): the ceiling this machine allows;
``engine_efficiency`` = the sweep's speed-up / that ceiling. If ``out/paper_full/summary.json``
exists (a full ``robocage experiment paper --out out/paper_full``), its timing is reported.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

from robocage.experiments.sweep import SweepConfig, expand_tasks, read_results, row_signature, run_sweep

__all__ = ["main", "cpu_episode"]

LOOP = 600_000
# importable name of this module for the worker processes (also when run as a script)
_MODULE = "bench_sweep" if __name__ == "__main__" else __name__


def cpu_episode(spec, plan=None, series=False):
    """Pure-Python arithmetic loop; returns a deterministic dict."""
    acc = 0
    for i in range(LOOP):
        acc = (acc * 31 + i + spec["seed"]) % 1_000_003
    return {"outcome": "delivered", "success": True, "acc": acc}


def _timed(cfg: SweepConfig, path: Path, workers: int) -> dict:
    stamps: list[float] = []
    t0 = time.perf_counter()
    # the toy configuration names this module's own function: trusted code (allow_code)
    s = run_sweep(cfg, path, workers=workers, progress=False, allow_code=True,
                  on_row=lambda row: stamps.append(time.perf_counter()))
    n = len(stamps)
    steady = (n - 1) / (stamps[-1] - stamps[0]) if n > 1 and stamps[-1] > stamps[0] else 0.0
    busy = sum(r.get("wall_seconds", 0.0) for r in read_results(path)[0]
               if r["type"] == "episode")
    return {"workers": workers, "episodes": s.ran, "errors": s.errors,
            "load_average_1min": round(os.getloadavg()[0], 2),
            "worker_busy_seconds": round(busy, 3),
            "concurrency": round(busy / max(s.wall_seconds, 1e-9), 3),
            "wall_seconds": round(time.perf_counter() - t0, 3),
            "first_row_seconds": round(stamps[0] - t0, 3) if stamps else None,
            "episodes_per_second": round(s.ran / s.wall_seconds, 3),
            "steady_episodes_per_second": round(steady, 3)}


def _raw_loop(n: int) -> float:
    t = time.perf_counter()
    acc = 0
    for i in range(n):
        acc = (acc * 31 + i) % 1_000_003
    return time.perf_counter() - t


def raw_process_speedup(n: int = 4_000_000, tasks: int = 4) -> dict:
    """Baseline without robocage: the same loop in a bare spawn Pool of 1 and 2 processes."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    out = {}
    for w in (1, 2):
        with ctx.Pool(w) as pool:
            pool.map(_raw_loop, [1000] * w)  # start the processes first
            t = time.perf_counter()
            pool.map(_raw_loop, [n] * tasks)
            out[w] = time.perf_counter() - t
    return {"one_seconds": round(out[1], 3), "two_seconds": round(out[2], 3),
            "speedup": round(out[1] / out[2], 3)}


def _pair(cfg: SweepConfig, tag: str, tmp: Path) -> dict:
    one = _timed(cfg, tmp / f"{tag}1.jsonl", 1)
    two = _timed(cfg, tmp / f"{tag}2.jsonl", 2)
    sig = [{r["key"]: row_signature(r) for r in read_results(tmp / f"{tag}{w}.jsonl")[0]
            if r["type"] == "episode"} for w in (1, 2)]
    return {"one_worker": one, "two_workers": two,
            "speedup_steady": round(two["steady_episodes_per_second"]
                                    / max(one["steady_episodes_per_second"], 1e-9), 3),
            "speedup_wall": round(one["wall_seconds"] / max(two["wall_seconds"], 1e-9), 3),
            "same_rows": sig[0] == sig[1]}


def main() -> dict:
    out: dict = {"cpus": os.cpu_count(), "raw": raw_process_speedup()}
    print("raw", json.dumps(out["raw"]), flush=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        toy = SweepConfig.from_dict({"name": "toy", "objects": ["toy"], "robots": [3],
                                     "periods": [0.1], "noises": [0.0], "seeds": 40,
                                     "episode": f"{_MODULE}:cpu_episode",
                                     "planner": ""})
        out["toy"] = _pair(toy, "toy", tmp)
        print("toy", json.dumps(out["toy"]), flush=True)
        sim = SweepConfig.from_dict({"name": "sim", "objects": ["paper:b"],
                                     "robots": ["least"], "periods": [0.064],
                                     "noises": [0.01], "seeds": 12, "series_seeds": 0})
        t0 = time.perf_counter()
        expand_tasks(sim)  # plan once (timed apart)
        out["sim_plan_seconds"] = round(time.perf_counter() - t0, 3)
        out["sim"] = _pair(sim, "sim", tmp)
        print("sim", json.dumps(out["sim"]), flush=True)
    raw = out["raw"]["speedup"]
    out["engine_efficiency"] = {k: round(out[k]["speedup_steady"] / raw, 3) for k in ("toy", "sim")}
    full = Path("out/paper_full/summary.json")
    if full.exists():
        out["paper_full"] = json.loads(full.read_text())
    return out


if __name__ == "__main__":
    result = main()
    print(json.dumps(result, indent=1))
    Path("out/bench").mkdir(parents=True, exist_ok=True)
    Path("out/bench/bench_sweep.json").write_text(json.dumps(result, indent=2))
