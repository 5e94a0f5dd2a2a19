"""Time to gather, one robot at a time against in parallel (``python -m benchmarks gather``).

Issue 23, point 2: robots move at the same time on their approach paths, each after its
delay (`robocage.world.gather`, ``schedule="parallel"``), instead of one after another.
For each packaged world and the paper's box (4 robots) and triangle (3 robots), with the
same starts and slots:

* ``plan_gather_time`` - the plan's gather time (s): last arrival at a standoff point plus
  the close-in, for ``sequential`` and ``parallel`` (and the schedule the parallel request
  used: it falls back to sequential when it finds no paths);
* ``plan_s`` - wall time (s) of `plan_gather` without its certificate, best of ``REPEATS``;
* ``sim_gather_time`` - the simulated time (s) at which the close-in ended
  (`run_task_episode`, virtual, 64 ms, 1 cm control error): the robots' references follow
  the plan's timing, so it is the plan's; what the simulation adds is that the robots
  executed it: the simulated ``gather_displacement`` (m, how far the object moved before
  the cage closed) and the episode's outcome.
"""

from __future__ import annotations

import time
from dataclasses import replace

REPEATS = 2
OBJECTS = ("paper:a", "paper:b")


def main() -> dict:
    from robocage.sim.task_episode import TaskEpisodeConfig, run_task_episode
    from robocage.world import load_world, world_names
    from robocage.world.gather import plan_gather
    from robocage.world.task import plan_task

    rows = []
    for name in world_names():
        w = load_world(name)
        for obj in OBJECTS:
            task = plan_task(w, obj, robot_count=4 if obj == "paper:a" else 3)
            if task.status != "planned":
                print(f"{name:14s} {obj}: {task.status} ({task.reason})", flush=True)
                continue
            pl = task.plan
            starts = task.robot_starts
            row: dict = {"world": name, "shape_spec": obj, "robot_count": pl.robot_count}
            for sched in ("sequential", "parallel"):
                best = float("inf")
                for _ in range(REPEATS):
                    t0 = time.perf_counter()
                    plan_gather(w, pl.shape, pl.robot_positions, pl.normals, pl.robot_radius, starts,
                                certify=False, schedule=sched)
                    best = min(best, time.perf_counter() - t0)
                g = plan_gather(w, pl.shape, pl.robot_positions, pl.normals, pl.robot_radius, starts,
                                schedule=sched)
                res = run_task_episode(replace(task, gather=g), TaskEpisodeConfig(seed=0))
                row[sched] = {"schedule_used": g.schedule, "schedule_note": g.schedule_note,
                              "plan_gather_time": g.gather_time, "plan_s": best,
                              "sim_gather_time": res.gather_time,
                              "sim_gather_displacement": res.gather_displacement,
                              "outcome": res.outcome}
            s, p = row["sequential"], row["parallel"]
            row["speedup_plan"] = s["plan_gather_time"] / p["plan_gather_time"]
            rows.append(row)
            print(f"{name:14s} {obj} k={pl.robot_count}: gather {s['plan_gather_time']:5.1f} s -> "
                  f"{p['plan_gather_time']:5.1f} s planned ({p['schedule_used']}), simulated "
                  f"{s['sim_gather_time']} -> {p['sim_gather_time']} s, displacement "
                  f"{s['sim_gather_displacement'] * 1000:.2f} / "
                  f"{p['sim_gather_displacement'] * 1000:.2f} mm, "
                  f"{s['outcome']} / {p['outcome']}, plan {s['plan_s']:.2f} / {p['plan_s']:.2f} s",
                  flush=True)
    return {"rows": rows}
