"""Speed of the simulated task against raw physics (``python -m benchmarks world_sim``).

Goal (issue 23): the simulation of the whole task runs at >= 50x real time with walls, and
within 10% of raw physics. For the paper's triangle (paper:b) in each packaged world, best
of ``REPEATS`` (process CPU time):

* ``episode_cpu_s`` - :func:`robocage.sim.task_episode.run_task_episode` (virtual, 64 ms),
  gather and carry, scene build included;
* ``physics_cpu_s`` - bare ``mj_step`` for the same number of physics steps on the same model
  (robots holding still: fewer contacts than the task, so a low baseline);
* ``physics_share`` - the share of the episode's wall time spent inside ``mj_step`` itself
  (``physics_seconds / wall_seconds`` of the best run);
* ``real_time_factor`` - simulated seconds per CPU second of the episode;
* ``overhead`` - (episode - physics) / physics.
"""

from __future__ import annotations

import time

REPEATS = 2


def main() -> dict:
    import mujoco

    from robocage.sim.task_episode import TaskEpisodeConfig, run_task_episode
    from robocage.sim.world_scene import build_world_scene
    from robocage.world import load_world, world_names
    from robocage.world.task import plan_task

    rows = []
    for name in world_names():
        task = plan_task(load_world(name), "paper:b")
        best = float("inf")
        res = None
        share = 0.0
        for _ in range(REPEATS):
            c0 = time.process_time()
            r = run_task_episode(task, TaskEpisodeConfig())
            c = time.process_time() - c0
            if c < best:
                best, res, share = c, r, r.physics_seconds / r.wall_seconds
        scene = build_world_scene(task.world, task.plan.shape, task.gather.starts)
        steps = int(round(res.sim_seconds / scene.model.opt.timestep))
        phys = float("inf")
        for _ in range(REPEATS):
            data = scene.make_data()
            c0 = time.process_time()
            mujoco.mj_step(scene.model, data, nstep=steps)
            phys = min(phys, time.process_time() - c0)
        row = {"world": name, "outcome": res.outcome, "sim_seconds": res.sim_seconds,
               "episode_cpu_s": best, "physics_cpu_s": phys,
               "real_time_factor": res.sim_seconds / best, "overhead": (best - phys) / phys,
               "physics_share": share}
        rows.append(row)
        print(f"{name:14s} {res.outcome:10s} {res.sim_seconds:6.1f} s simulated: episode {best:.2f} s CPU "
              f"({row['real_time_factor']:.0f}x real time), raw physics {phys:.2f} s "
              f"({res.sim_seconds / phys:.0f}x), overhead {row['overhead']:.0%}, in mj_step {share:.0%}",
              flush=True)
    return {"rows": rows}
