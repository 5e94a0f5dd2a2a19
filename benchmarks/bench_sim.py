"""Speed of the transport simulation (``python -m benchmarks sim``).

Target (issue 4): real-time factor >= 100x for ``paper:a`` with 4 robots at 64 ms without
rendering. Reported:

* ``realtime_factor_wall`` - simulated / wall seconds of :func:`run_episode` (planning
  excluded), best of ``REPEATS``; depends on how busy the machine is;
* ``realtime_factor_cpu`` - simulated / process CPU seconds, best of ``REPEATS``: the
  same ratio without time spent waiting for a shared core;
* ``physics_share`` - CPU time of bare ``mj_step`` for the same number of steps (robots
  driven forward at the leader speed, pushing the object) over the episode's CPU time:
  the rest is control, recording and outcome checks in Python;
* ``leader_over_virtual`` - CPU time per episode of the leader controller over the
  virtual one (``paper:b``, 3 robots, 64 and 256 ms, same seeds, interleaved, best of
  ``REPEATS``); issue 10's target is at most 1.10. Simulated times are equal (both
  deliver), so the ratio is the cost per simulated second;
* ``step_over_run`` - CPU time of the same episode driven period by period through
  :meth:`robocage.sim.Episode.step` (an observation built every period, as an environment
  does) over :meth:`robocage.sim.Episode.run`, best of ``REPEATS``.
"""

from __future__ import annotations

import time

import numpy as np

REPEATS = 3


def _episode(obj: str, k: int | None, period: float = 0.064):
    from robocage.planner import plan
    from robocage.sim import EpisodeSpec, run_episode

    spec0 = EpisodeSpec(obj, robot_count=k, period=period)
    pl = plan(spec0.shape(), robot_radius=spec0.robot_radius, robot_count=k)
    spec = EpisodeSpec(obj, robot_count=pl.k, period=period)
    best_wall, best_cpu, res = np.inf, np.inf, None
    for _ in range(REPEATS):
        c0 = time.process_time()
        res = run_episode(spec, pl)
        cpu = time.process_time() - c0
        best_wall = min(best_wall, res.wall_seconds)
        best_cpu = min(best_cpu, cpu)
    return pl, res, best_wall, best_cpu


def _physics_only(pl, steps: int) -> float:
    import mujoco

    from robocage.shapes import transform_points
    from robocage.sim import build_scene

    scene = build_scene(pl.shape, transform_points(pl.positions, (0, 0, 0)))
    m, d = scene.model, scene.make_data()
    for i in range(scene.k):
        d.ctrl[m.actuator(f"robot{i}_vx").id] = 0.25
    c0 = time.process_time()
    mujoco.mj_step(m, d, steps)
    return time.process_time() - c0


def _leader_cost() -> dict:
    from robocage.planner import plan
    from robocage.sim import EpisodeSpec, run_episode

    pl = plan(EpisodeSpec("paper:b", robot_count=3).shape(), robot_radius=0.15, robot_count=3)
    out = {}
    for period in (0.064, 0.256):
        best = {"virtual": np.inf, "leader": np.inf}
        sim = {}
        for _ in range(REPEATS):
            for mode in ("virtual", "leader"):
                cpu = 0.0
                for seed in range(3):
                    spec = EpisodeSpec("paper:b", robot_count=3, period=period, seed=seed,
                                       controller=mode)
                    c0 = time.process_time()
                    res = run_episode(spec, pl)
                    cpu += time.process_time() - c0
                    sim[mode] = res.sim_seconds
                best[mode] = min(best[mode], cpu)
        out[f"{period * 1000:g}ms"] = {
            "virtual_cpu_seconds": round(best["virtual"], 4),
            "leader_cpu_seconds": round(best["leader"], 4),
            "leader_over_virtual": round(best["leader"] / best["virtual"], 3),
            "sim_seconds": sim,
        }
    return out


def _step_overhead() -> dict:
    from robocage.planner import plan
    from robocage.sim import Episode, EpisodeSpec

    spec = EpisodeSpec("paper:b", robot_count=3, max_time=20.0)
    ep = Episode(spec, plan(spec.shape(), robot_radius=0.15, robot_count=3))
    best = {"run": np.inf, "step": np.inf}
    for _ in range(REPEATS):
        for name in best:
            ep.reset()
            c0 = time.process_time()
            if name == "run":
                ep.run()
            else:
                while not ep.done:
                    ep.step()
            best[name] = min(best[name], time.process_time() - c0)
    return {"run_cpu_seconds": round(best["run"], 4), "step_cpu_seconds": round(best["step"], 4),
            "step_over_run": round(best["step"] / best["run"], 3)}


def main() -> dict:
    out: dict = {"target_realtime_factor": 100.0, "cases": {}}
    for obj, k in (("paper:a", 4), ("paper:b", 3), ("paper:c", 3), ("paper:d", 3)):
        pl, res, wall, cpu = _episode(obj, k)
        steps = int(round(res.sim_seconds / 0.002))
        phys = _physics_only(pl, steps)
        case = {
            "robot_count": res.robot_count,
            "period": res.spec.period,
            "outcome": res.outcome,
            "sim_seconds": round(res.sim_seconds, 3),
            "wall_seconds_best": round(wall, 4),
            "cpu_seconds_best": round(cpu, 4),
            "realtime_factor_wall": round(res.sim_seconds / wall, 1),
            "realtime_factor_cpu": round(res.sim_seconds / cpu, 1),
            "physics_only_cpu_seconds": round(phys, 4),
            "physics_share": round(phys / cpu, 3),
            "us_per_physics_step": round(phys / steps * 1e6, 2),
        }
        out["cases"][obj] = case
        print(f"{obj} k={res.robot_count}: {res.outcome}, {res.sim_seconds:.1f} s simulated, "
              f"RTF wall {case['realtime_factor_wall']}x, CPU {case['realtime_factor_cpu']}x, "
              f"physics {case['physics_share'] * 100:.0f}% of CPU "
              f"({case['us_per_physics_step']} us/step)", flush=True)
    out["leader_cost"] = lead = _leader_cost()
    for name, row in lead.items():
        print(f"leader / virtual CPU per episode at {name}: {row['leader_over_virtual']}", flush=True)
    out["step_api"] = st = _step_overhead()
    print(f"Episode.step loop / Episode.run CPU: {st['step_over_run']}", flush=True)
    out["leader_within_10_percent"] = all(r["leader_over_virtual"] <= 1.10 for r in lead.values())
    a = out["cases"]["paper:a"]
    out["meets_target_wall"] = a["realtime_factor_wall"] >= 100
    out["meets_target_cpu"] = a["realtime_factor_cpu"] >= 100
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2))
