"""Real meshes through ``plan``: the objects of ``pybullet_data`` (``python -m benchmarks corpus``).

The corpus is the data folder of the ``pybullet`` wheel (zlib licence): its 1000 generated
grasping objects (``random_urdfs/NNN/NNN.obj``, convex decompositions of random blobs) and
the named object meshes (a bunny, a duck and a teddy as convex hulls, a mug, lego, jenga, a
table, a tray, ...). It is fetched once with ``pip download pybullet==3.2.7 --no-deps`` into
``$ROBOCAGE_CACHE/pybullet`` (default ``~/.cache/robocage/pybullet``) and never committed.

Each object is scaled (seeded per object) so that its larger horizontal extent is 0.5-1.2 m,
as a user would export it, then :func:`robocage.shapes.from_mesh` and :func:`robocage.plan`
run on it with the defaults (band mode, paper robots, certified). Reported: the success rate,
the robot counts, the distribution of the time per object (mesh to certified plan, after a
warm-up plan so that numba's first compile is not counted; wall time, and the worker's CPU
time, which a loaded machine inflates far less), and the failures grouped by message
(numbers replaced by ``#``).

Environment: ``ROBOCAGE_CORPUS_LIMIT`` (objects, default all), ``ROBOCAGE_CORPUS_WORKERS``
(processes, default 2), ``ROBOCAGE_CORPUS_NAMED`` (``0``: random objects only).
"""

from __future__ import annotations

import collections
import os
import re
import statistics
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

__all__ = ["main", "corpus_dir", "objects"]

_VERSION = "3.2.7"
#: named meshes of pybullet_data that are objects (not robots, floors or scenes)
NAMED = ("bunny.obj", "duck_vhacd.obj", "teddy2_VHACD_CHs.obj", "objects/mug.obj", "lego/lego.obj",
         "jenga/jenga.obj", "table/table.obj", "table_square/table.obj", "toys/concave_box.obj",
         "toys/cylinder.obj", "toys/prism.obj", "toys/shape_sorter.obj", "tray/tray_textured.obj",
         "soccerball.obj", "sphere_smooth.obj", "domino/domino.obj", "stone.obj")


def corpus_dir() -> Path:
    """The extracted ``pybullet_data`` folder, fetched into the cache on first use."""
    root = Path(os.environ.get("ROBOCAGE_CACHE", Path.home() / ".cache" / "robocage")) / "pybullet"
    data = root / "pybullet_data"
    if (data / "random_urdfs").is_dir():
        return data
    root.mkdir(parents=True, exist_ok=True)
    wheels = sorted(root.glob(f"pybullet-{_VERSION}-*.whl"))
    if not wheels:
        subprocess.run([sys.executable, "-m", "pip", "download", f"pybullet=={_VERSION}", "--no-deps",
                        "--quiet", "-d", str(root)], check=True)
        wheels = sorted(root.glob(f"pybullet-{_VERSION}-*.whl"))
    with zipfile.ZipFile(wheels[0]) as z:
        z.extractall(root, members=[n for n in z.namelist() if n.startswith("pybullet_data/")])
    return data


def objects(data: Path, limit: int | None = None, named: bool = True) -> list[Path]:
    """The corpus files: the named meshes (those present), then the random objects."""
    out = [data / n for n in NAMED if (data / n).exists()] if named else []
    out += sorted(data.glob("random_urdfs/*/*.obj"))
    return out[:limit] if limit else out


def _one(job: tuple[int, str]) -> dict:
    import trimesh

    import robocage
    from robocage.errors import RobocageError
    from robocage.shapes import from_mesh

    idx, path = job
    name = str(Path(path).relative_to(Path(path).parents[1])) if "random_urdfs" in path \
        else Path(path).name
    rng = np.random.default_rng(idx)
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        tm = trimesh.load(path, force="mesh")
        if len(tm.vertices) == 0:  # nothing to scale: robocage's own reading says why
            from_mesh(path)
        ext = np.ptp(np.asarray(tm.vertices), axis=0)
        tm.apply_scale(rng.uniform(0.5, 1.2) / max(float(ext[0]), float(ext[1]), 1e-12))
        t1 = time.perf_counter()
        c1 = time.process_time()
        shape = from_mesh(tm, name=name)
        plan = robocage.plan(shape)
        out = {"object": name, "ok": True, "robot_count": int(plan.robot_count),
               "verdict": str(plan.verdict), "eps_star": plan.eps_star,
               "bodies": shape.source.bodies.to_json() if shape.source.bodies else None,
               "weld": shape.source.weld, "search_seconds": plan.search_seconds,
               "certify_seconds": plan.certify_seconds,
               "samples": [t.samples for t in plan.tried if t.samples is not None]}
    except RobocageError as exc:
        t1, c1 = (t1, c1) if "t1" in locals() else (t0, c0)
        out = {"object": name, "ok": False, "error": type(exc).__name__, "message": str(exc)}
    except Exception as exc:  # noqa: BLE001 - an internal error is a finding, recorded
        t1, c1 = (t1, c1) if "t1" in locals() else (t0, c0)
        out = {"object": name, "ok": False, "error": "internal " + type(exc).__name__,
               "message": str(exc)[:300]}
    out["seconds"] = time.perf_counter() - t1
    out["cpu_seconds"] = time.process_time() - c1  # this process's CPU: robust to a loaded machine
    return out


def _warm() -> None:
    import robocage

    robocage.plan("paper:b")
    robocage.plan("polygon:0,0;1,0;1,0.3;0.3,0.3;0.3,1;0,1")


def _kind(msg: str) -> str:
    msg = re.sub(r"mesh \S+", "mesh X", msg)
    return re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", msg)[:160]


def main() -> dict:
    limit = int(os.environ.get("ROBOCAGE_CORPUS_LIMIT", "0")) or None
    workers = int(os.environ.get("ROBOCAGE_CORPUS_WORKERS", "2"))
    named = os.environ.get("ROBOCAGE_CORPUS_NAMED", "1") != "0"
    files = objects(corpus_dir(), limit, named)
    _warm()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, initializer=_warm) as pool:
        rows = list(pool.map(_one, [(i, str(f)) for i, f in enumerate(files)]))
    wall = time.perf_counter() - t0
    ok = [r for r in rows if r["ok"]]
    secs = sorted(r["seconds"] for r in rows)
    cpu = sorted(r["cpu_seconds"] for r in rows)
    counts = collections.Counter(r["robot_count"] for r in ok)
    fails = collections.Counter(f"{r['error']}: {_kind(r['message'])}" for r in rows if not r["ok"])
    summary = {
        "objects": len(rows), "planned": len(ok), "success_rate": len(ok) / max(1, len(rows)),
        "robot_counts": dict(sorted(counts.items())),
        "verdicts": dict(collections.Counter(r["verdict"] for r in ok)),
        "seconds": {"median": statistics.median(secs) if secs else None,
                    "p90": secs[int(0.9 * (len(secs) - 1))] if secs else None,
                    "max": secs[-1] if secs else None},
        "cpu_seconds": {"median": statistics.median(cpu) if cpu else None,
                        "p90": cpu[int(0.9 * (len(cpu) - 1))] if cpu else None,
                        "max": cpu[-1] if cpu else None,
                        "within_1s": sum(c <= 1.0 for c in cpu) / max(1, len(cpu)),
                        "within_3s": sum(c <= 3.0 for c in cpu) / max(1, len(cpu))},
        "internal_errors": sum(r["error"].startswith("internal") for r in rows if not r["ok"]),
        "failures": dict(fails.most_common()), "workers": workers, "wall_seconds": wall,
        "rows": rows,
    }
    print(f"{len(ok)}/{len(rows)} planned ({summary['success_rate']:.1%}); robot counts "
          f"{summary['robot_counts']}; seconds per object median {summary['seconds']['median']:.2f}, "
          f"p90 {summary['seconds']['p90']:.2f}, max {summary['seconds']['max']:.2f} (CPU "
          f"{summary['cpu_seconds']['median']:.2f} / {summary['cpu_seconds']['p90']:.2f} / "
          f"{summary['cpu_seconds']['max']:.2f}; <= 1 s: "
          f"{summary['cpu_seconds']['within_1s']:.0%}, <= 3 s: "
          f"{summary['cpu_seconds']['within_3s']:.0%}); "
          f"internal errors {summary['internal_errors']}")
    for kind, n in fails.most_common(12):
        print(f"  {n:4d}  {kind}")
    return summary


if __name__ == "__main__":
    main()
