"""Speed of the simulated task against raw physics (``python -m benchmarks world_sim``).

Goal (issue 23): the simulation of the whole task runs at >= 50x real time with walls, and
within 10% of raw physics: the episode loop (controllers, per-robot clocks, monitor,
recording) costs at most ~10% on top of ``mj_step``, i.e. >= ~90% of its time is inside
``mj_step``. For the paper's triangle (paper:b) in each packaged world:

* ``rows`` - both controllers (virtual, leader) at 64, 128 and 256 ms, control error 1 cm,
  best of ``REPEATS``: ``physics_share`` (wall time inside ``mj_step`` over the episode
  loop's wall time, scene build excluded; both clocks in the same process and the same
  run, so a busy machine slows both alike), ``real_time_factor`` (simulated seconds per
  CPU second of the whole episode, scene build included), ``setup_seconds``;
* ``raw`` (64 ms virtual only) - bare ``mj_step`` for the same number of physics steps on
  the same model (robots holding still: fewer contacts than the task, so a low
  baseline) and ``overhead`` = (episode CPU - raw CPU) / raw CPU.
"""

from __future__ import annotations

import time

REPEATS = 2
PERIODS = (0.064, 0.128, 0.256)


def main() -> dict:
    import mujoco

    from robocage.sim.task_episode import TaskEpisodeConfig, run_task_episode
    from robocage.sim.world_scene import build_world_scene
    from robocage.world import load_world, world_names
    from robocage.world.task import plan_task

    rows, raw = [], []
    for name in world_names():
        task = plan_task(load_world(name), "paper:b")
        for controller in ("virtual", "leader"):
            for period in PERIODS:
                best: dict = {}
                for _ in range(REPEATS):
                    c0 = time.process_time()
                    r = run_task_episode(task, TaskEpisodeConfig(controller=controller, period=period,
                                                                 noise=0.01, seed=0))
                    cpu = time.process_time() - c0
                    if not best or r.physics_share > best["physics_share"]:
                        best = {"world": name, "controller": controller, "period": period,
                                "outcome": r.outcome, "sim_seconds": r.sim_seconds,
                                "episode_cpu_s": cpu, "physics_share": r.physics_share,
                                "setup_seconds": r.setup_seconds,
                                "real_time_factor": r.sim_seconds / cpu}
                rows.append(best)
                print(f"{name:14s} {controller:7s} {period * 1000:3.0f} ms {best['outcome']:10s} "
                      f"{best['sim_seconds']:6.1f} s simulated, {best['real_time_factor']:4.0f}x real "
                      f"time, in mj_step {best['physics_share']:.1%} of the loop", flush=True)
        first = next(r for r in rows if r["world"] == name)
        scene = build_world_scene(task.world, task.plan.shape, task.gather.starts)
        steps = int(round(first["sim_seconds"] / scene.model.opt.timestep))
        phys = float("inf")
        for _ in range(REPEATS):
            data = scene.make_data()
            c0 = time.process_time()
            mujoco.mj_step(scene.model, data, nstep=steps)
            phys = min(phys, time.process_time() - c0)
        raw.append({"world": name, "physics_cpu_s": phys, "episode_cpu_s": first["episode_cpu_s"],
                    "overhead": (first["episode_cpu_s"] - phys) / phys})
    shares = [r["physics_share"] for r in rows]
    out = {"rows": rows, "raw": raw, "min_physics_share": min(shares),
           "mean_physics_share": sum(shares) / len(shares),
           "min_real_time_factor": min(r["real_time_factor"] for r in rows)}
    print(f"in mj_step: min {out['min_physics_share']:.1%}, mean {out['mean_physics_share']:.1%}; "
          f"real time factor >= {out['min_real_time_factor']:.0f}x", flush=True)
    return out
