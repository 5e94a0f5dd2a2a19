"""The whole task across worlds: worlds x objects x controllers x periods x seeds.

For each world and object the task is planned once (`robocage.world.task.plan_task`,
the least certified k); a task that cannot be planned (no route, no gather) is reported with
its reason and runs no episode. Every planned task is simulated
(`robocage.sim.task_episode.run_task_episode`) under each controller, period and seed,
on the local process pool or a Dask cluster (the sweep machinery's workers); each episode is
one line of ``results.jsonl``, keyed by ``world|object|controller|period|noise|seed``, so a
rerun with the same folder skips the episodes already there (resumable) and gives the same
report. The report (``report.json``, ``report.md``, ``worlds.png``) gives, per world, object,
controller and period, the delivered fraction with its 95 % Wilson interval, the outcomes,
the median formation error against the least eps* along the route, the least robot-wall gap,
and the median times to gather and to deliver; per object, the plan's tipping prediction
against the ``tipped`` episodes (a finding when they disagree), and the cells with episodes
that were not delivered. Each controller's route is planned for the
formation error it is expected to have (`FORMATION_ERROR`: 2 cm virtual, 4 cm leader).
"""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .._json import SCHEMA_VERSION, dumps
from ..errors import InvalidParameterError

__all__ = ["simulate_world_task", "run_worlds_experiment", "summarize_worlds", "TARGET"]

#: the episode function the workers run
TARGET = "robocage.experiments.worlds:simulate_world_task"
_OBJECTS = ("paper:a", "paper:b", "paper:c", "paper:d")
#: the formation error (m) each controller's route is planned for (as ``robocage task``)
FORMATION_ERROR = {"virtual": 0.02, "leader": 0.04}


@cache
def _task(world: str, obj: str, robots: int | None, formation_error: float) -> Any:
    from ..world import load_world
    from ..world.task import plan_task

    return plan_task(load_world(world), obj, robot_count=robots, formation_error=formation_error)


def simulate_world_task(spec: dict, plan: Any = None, *, series: bool = False) -> dict:  # noqa: ARG001
    """Run one episode of the experiment (the workers' entry point); return its metrics.

    ``spec``: ``world``, ``object``, ``robots`` (or None), ``formation_error``, ``controller``,
    ``period``, ``noise``, ``seed``. The task is planned once per process (deterministic).
    """
    from ..sim.task_episode import TaskEpisodeConfig, run_task_episode

    task = _task(spec["world"], spec["object"], spec.get("robots"), float(spec["formation_error"]))
    res = run_task_episode(task, TaskEpisodeConfig(
        controller=spec["controller"], period=float(spec["period"]), noise=float(spec["noise"]),
        seed=int(spec["seed"])))
    out = res.to_json()
    out["robot_count"] = task.plan.robot_count
    return out


def _key(spec: dict) -> str:
    return "|".join(str(spec[n]) for n in ("world", "object", "controller", "formation_error", "period",
                                           "noise", "seed"))


def _read(path: Path) -> dict[str, dict]:
    rows: dict[str, dict] = {}
    if not path.exists():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by an interruption: its episode runs again
        if isinstance(row, dict) and row.get("status") == "ok" and "key" in row:
            rows[row["key"]] = row
    return rows


def run_worlds_experiment(out_dir: str | os.PathLike = "out/worlds", *,  # noqa: PLR0913
                          worlds: Sequence[str] | None = None, objects: Sequence[str] | None = None,
                          controllers: Sequence[str] = ("virtual", "leader"),
                          periods: Sequence[float] = (0.064, 0.128, 0.256), seeds: int = 10,
                          noise: float = 0.01, workers: int | None = None, scheduler: Any = None,
                          figures: bool = True) -> Path:
    """Run (or resume) the experiment and write its report; return the report's path.

    Parameters
    ----------
    out_dir : path
        Folder of ``results.jsonl`` and the report.
    worlds, objects : sequence of str, optional
        Default: every packaged world; the paper's objects a-d.
    controllers, periods, seeds, noise :
        The grid (``seeds`` per cell: 0 .. seeds - 1).
    workers : int, optional
        Local processes (default: the CPU count; 1 runs in this process).
    scheduler : str or dask Client, optional
        A Dask scheduler address: run there instead of locally.
    figures : bool
        Also draw ``worlds.png``.
    """
    from ..world import world_names

    worlds = tuple(worlds or world_names())
    objects = tuple(objects or _OBJECTS)
    if seeds < 1:
        raise InvalidParameterError(f"seeds must be >= 1, got {seeds}")
    for c in controllers:
        if c not in ("virtual", "leader"):
            raise InvalidParameterError(f"controller must be virtual or leader, got {c!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    done = _read(results)
    tasks = []
    jobs = []
    from ._pool import Job

    for w in worlds:
        for o in objects:
            for c in controllers:
                fe = FORMATION_ERROR[c]
                task = _task(w, o, None, fe)
                cert = task.certificate
                tasks.append({"world": w, "object": o, "controller": c, "formation_error": fe,
                              "status": task.status, "reason": task.reason,
                              "robot_count": task.plan.robot_count,
                              "eps_star_route": None if cert is None else cert.eps_star_min,
                              "route_length": task.route.length if task.route.found else None,
                              "tipping": None if task.plan.tipping is None else task.plan.tipping.to_json()})
                if task.status != "planned":
                    continue
                for p in periods:
                    for s in range(seeds):
                        spec = {"world": w, "object": o, "robots": None, "formation_error": fe,
                                "controller": c, "period": float(p), "noise": float(noise), "seed": s}
                        key = _key(spec)
                        if key not in done:
                            jobs.append(Job({"key": key, "spec": spec}, None, False))
    with results.open("a", encoding="utf-8") as fh:
        def emit(row: dict) -> None:
            fh.write(dumps(row) + "\n")
            fh.flush()
            if row.get("status") == "ok":
                done[row["key"]] = row

        if scheduler is not None:
            from ._dask import run_dask

            run_dask(TARGET, jobs, scheduler, emit)
        elif (workers or os.cpu_count() or 1) <= 1:
            from ._worker import execute

            for job in jobs:
                emit(execute(TARGET, *job))
        else:
            from ._pool import run_local

            run_local(TARGET, jobs, int(workers or os.cpu_count() or 1), emit)
    wanted = {_key({"world": t["world"], "object": t["object"], "controller": t["controller"],
                    "formation_error": t["formation_error"], "period": float(p),
                    "noise": float(noise), "seed": s})
              for t in tasks if t["status"] == "planned" for p in periods for s in range(seeds)}
    summary = summarize_worlds([r for k, r in done.items() if k in wanted], tasks)
    (out / "report.json").write_text(dumps(summary, indent=2) + "\n", encoding="utf-8")
    (out / "report.md").write_text(_markdown(summary), encoding="utf-8")
    if figures:
        from ..viz import save_figure
        from ..viz.world import plot_worlds_report

        save_figure(plot_worlds_report(summary), out / "worlds.png")
    return out / "report.md"


def summarize_worlds(rows: Sequence[dict], tasks: Sequence[dict]) -> dict:
    """Success per world, object, controller and period (95 % Wilson intervals)."""
    from .claims import wilson_interval

    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        sp = r["spec"]
        cells.setdefault((sp["world"], sp["object"], sp["controller"], sp["period"]), []).append(r["result"])
    route_eps = {(t["world"], t["object"], t["controller"]): t.get("eps_star_route") for t in tasks}
    out = []
    for (w, o, c, p), res in sorted(cells.items()):
        n = len(res)
        ok = sum(1 for x in res if x["outcome"] == "delivered")
        lo, hi = wilson_interval(ok, n)

        def med(name: str, values: list[dict] = res) -> float | None:
            v = [x[name] for x in values if x.get(name) is not None]
            return float(np.median(v)) if v else None

        out.append({"world": w, "object": o, "controller": c, "period": p, "episodes": n,
                    "delivered": ok, "success_rate": ok / n, "wilson_low": lo, "wilson_high": hi,
                    "outcomes": dict(Counter(x["outcome"] for x in res)),
                    "robot_count": res[0].get("robot_count"),
                    "median_formation_error": med("max_formation_error"),
                    # the task's certificate as planned now (rows keep the one of their run)
                    "eps_star_route": route_eps.get((w, o, c), res[0].get("eps_star_route")),
                    "median_gather_time": med("gather_time"),
                    "min_wall_clearance": min(x["min_wall_clearance"] for x in res),
                    "median_deliver_time": med("deliver_time")})
    return {"schema_version": SCHEMA_VERSION, "tasks": list(tasks), "cells": out,
            "tipping": _tipping(rows, tasks), "findings": _findings(out)}


def _tipping(rows: Sequence[dict], tasks: Sequence[dict]) -> list[dict]:
    """Per object: the plan's tipping prediction against the ``tipped`` episodes (all worlds)."""
    from .analysis import tipping_check

    pred: dict[str, Any] = {}
    for t in tasks:
        if t.get("tipping") is not None:
            pred.setdefault(t["object"], t["tipping"])
    n: Counter = Counter()
    tipped: Counter = Counter()
    for r in rows:
        o = r["spec"]["object"]
        n[o] += 1
        tipped[o] += r["result"]["outcome"] == "tipped"
    out = []
    for o in sorted(set(n) | set(pred)):
        p = pred.get(o) or {}
        agreement, finding = tipping_check(p or None, tipped[o], n[o])
        out.append({"object": o, "prediction": p.get("verdict"), "critical_slope": p.get("critical_slope"),
                    "critical_slope_worst": p.get("critical_slope_worst"), "episodes": n[o],
                    "tipped": tipped[o], "agreement": agreement, "finding": finding})
    return out


def _findings(cells: Sequence[dict]) -> list[str]:
    """One line per cell with episodes that were not delivered (the outcomes and their counts)."""
    out = []
    for c in cells:
        bad = {k: v for k, v in c["outcomes"].items() if k != "delivered"}
        if bad:
            out.append(f"{c['world']}, {c['object']}, {c['controller']}, {c['period'] * 1000:.0f} ms: "
                       + ", ".join(f"{k} {v}/{c['episodes']}" for k, v in sorted(bad.items())))
    return out


def _markdown(summary: dict) -> str:
    def f(v: Any, nd: int = 3) -> str:
        return "-" if v is None else f"{v:.{nd}f}"

    lines = ["# The whole task across worlds", "",
             "Delivered fraction with its 95 % Wilson interval; formation error (median of the "
             "episodes' largest rigid-fit residual, m) against the least eps* along the route (m).",
             "", "## Tasks", "",
             "| world | object | controller (formation error, m) | robot_count | status | "
             "least eps* along the route | reason |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in summary["tasks"]:
        lines.append(f"| {t['world']} | {t['object']} | {t['controller']} ({t['formation_error']:g}) | "
                     f"{t['robot_count']} | {t['status']} | {f(t['eps_star_route'], 4)} | "
                     f"{t['reason'][:160]} |")
    lines += ["", "## Episodes", "",
              "| world | object | controller | period (s) | delivered | rate [95 % Wilson] | outcomes | "
              "formation error | eps* | least robot-wall gap | gather (s) | deliver (s) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c in summary["cells"]:
        oc = ", ".join(f"{k} {v}" for k, v in sorted(c["outcomes"].items()))
        lines.append(f"| {c['world']} | {c['object']} | {c['controller']} | {c['period']:g} | "
                     f"{c['delivered']}/{c['episodes']} | {c['success_rate']:.2f} "
                     f"[{c['wilson_low']:.2f}, {c['wilson_high']:.2f}] | {oc} | "
                     f"{f(c['median_formation_error'], 4)} | {f(c['eps_star_route'], 4)} | "
                     f"{f(c['min_wall_clearance'], 4)} | "
                     f"{f(c['median_gather_time'], 1)} | {f(c['median_deliver_time'], 1)} |")
    tip = summary.get("tipping") or []
    if tip:
        lines += ["", "## Tipping: prediction against the simulation", "",
                  "| object | prediction (quasi-static) | critical slope, middle push (rad) | "
                  "critical slope, worst push (rad) | tipped | agreement |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for t in tip:
            lines.append(f"| {t['object']} | {t['prediction'] or '-'} | {f(t['critical_slope'])} | "
                         f"{f(t['critical_slope_worst'])} | {t['tipped']}/{t['episodes']} | "
                         f"{t['agreement']} |")
        lines += [""] + [f"Finding: {t['object']}: {t['finding']}." for t in tip if t["finding"]]
    found = summary.get("findings") or []
    lines += ["", "## Episodes not delivered", ""]
    lines += [f"- {x}" for x in found] or ["Every episode was delivered."]
    return "\n".join(lines) + "\n"
