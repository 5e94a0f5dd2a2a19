"""Speed of the simulated task against raw physics (``python -m benchmarks world_sim``).

Goal (issue 23): the simulation of the whole task runs at >= 50x real time with walls, and
within 10% of raw physics: the episode loop (controllers, per-robot clocks, monitor,
recording) costs at most ~10% on top of ``mj_step``. For the paper's triangle (paper:b) in
each packaged world, both controllers (virtual, leader) at 64, 128 and 256 ms with 1 cm
control error (seed 0):

* ``episode_cpu_s`` - process CPU time of `run_task_episode` (scene build and result
  included), best of ``REPEATS``;
* ``raw_cpu_s`` - **raw physics of the same episode**: the episode's own sequence of
  ``mj_step`` calls (step counts and the controls set before each) recorded once, then
  replayed on a fresh ``MjData`` in a bare loop, best of ``REPEATS``; the replay ends in
  the episode's final state bit for bit (``replay_identical``), so it is the same physics
  (contacts included), without the controllers, clocks, monitor and recording;
* ``overhead`` = episode / raw - 1 and ``raw_share`` = raw / episode;
* ``setup_cpu_s`` - CPU time of building the scene (`TaskSim` alone), best of ``REPEATS``,
  and ``loop_overhead`` = (episode - setup) / raw - 1: the episode loop (controllers,
  clocks, monitor, recording, the metrics at the end) on top of raw physics (goal <= ~0.10);
* ``physics_share`` - the episode's own measure (wall time inside ``mj_step`` over the
  loop's wall time), which a busy machine makes noisy;
* ``real_time_factor`` - simulated seconds per CPU second of the episode.

CPU times, in the same process, so the ratio does not depend on how busy the machine is.
"""

from __future__ import annotations

import time

import numpy as np

REPEATS = 3
PERIODS = (0.064, 0.128, 0.256)


def _recorded(task, cfg):
    """The episode with its mj_step calls recorded: (result, [(nstep, ctrl)], final qpos)."""
    from robocage.sim import task_episode as te

    real = te.mujoco
    calls: list = []
    final: list = []

    class _Recorder:
        def __getattr__(self, name):
            return getattr(real, name)

        @staticmethod
        def mj_step(m, d, nstep=1):
            calls.append((nstep, d.ctrl.copy()))
            real.mj_step(m, d, nstep)
            final[:] = [d.qpos.copy()]

    te.mujoco = _Recorder()
    try:
        res = te.run_task_episode(task, cfg)
    finally:
        te.mujoco = real
    return res, calls, final[0]


def _replay(scene, calls) -> tuple[float, np.ndarray]:
    import mujoco

    d = scene.make_data()
    m = scene.model
    step = mujoco.mj_step
    ctrl = d.ctrl
    c0 = time.process_time()
    for n, c in calls:
        ctrl[:] = c
        step(m, d, n)
    return time.process_time() - c0, d.qpos.copy()


def main() -> dict:
    from robocage.sim.task_episode import TaskEpisodeConfig, TaskSim, run_task_episode
    from robocage.world import load_world, world_names
    from robocage.world.task import plan_task

    rows = []
    for name in world_names():
        task = plan_task(load_world(name), "paper:b")
        for controller in ("virtual", "leader"):
            for period in PERIODS:
                cfg = TaskEpisodeConfig(controller=controller, period=period, noise=0.01, seed=0)
                _, calls, q_rec = _recorded(task, cfg)
                scene = TaskSim(task, cfg).scene
                ep_cpu, raw_cpu, setup_cpu, share = np.inf, np.inf, np.inf, 0.0
                final = None
                for _ in range(REPEATS):
                    c0 = time.process_time()
                    r = run_task_episode(task, cfg)
                    ep_cpu = min(ep_cpu, time.process_time() - c0)
                    share = max(share, r.physics_share)
                    rc, final = _replay(scene, calls)
                    raw_cpu = min(raw_cpu, rc)
                    c0 = time.process_time()
                    TaskSim(task, cfg)
                    setup_cpu = min(setup_cpu, time.process_time() - c0)
                row = {"world": name, "controller": controller, "period": period,
                       "outcome": r.outcome, "sim_seconds": r.sim_seconds, "mj_step_calls": len(calls),
                       "episode_cpu_s": ep_cpu, "raw_cpu_s": raw_cpu,
                       "overhead": ep_cpu / raw_cpu - 1, "raw_share": raw_cpu / ep_cpu,
                       "setup_cpu_s": setup_cpu, "loop_overhead": (ep_cpu - setup_cpu) / raw_cpu - 1,
                       "physics_share": share, "real_time_factor": r.sim_seconds / ep_cpu,
                       "replay_identical": bool(np.array_equal(final, q_rec))}
                rows.append(row)
                print(f"{name:14s} {controller:7s} {period * 1000:3.0f} ms {row['outcome']:10s} "
                      f"{row['sim_seconds']:5.1f} s simulated, {row['real_time_factor']:4.0f}x real time, "
                      f"episode {ep_cpu:.3f} s CPU vs raw physics {raw_cpu:.3f} s: overhead "
                      f"{row['overhead']:+.1%}, loop only {row['loop_overhead']:+.1%} (in mj_step "
                      f"{share:.1%} of the loop's wall time)"
                      f"{'' if row['replay_identical'] else ' REPLAY DIFFERS'}", flush=True)
    over = [r["overhead"] for r in rows]
    loop = [r["loop_overhead"] for r in rows]
    shares = [r["physics_share"] for r in rows]
    out = {"rows": rows, "max_overhead": max(over), "mean_overhead": sum(over) / len(over),
           "max_loop_overhead": max(loop), "mean_loop_overhead": sum(loop) / len(loop),
           "min_physics_share": min(shares), "mean_physics_share": sum(shares) / len(shares),
           "min_real_time_factor": min(r["real_time_factor"] for r in rows),
           "all_replays_identical": all(r["replay_identical"] for r in rows)}
    print(f"overhead over raw physics: max {out['max_overhead']:+.1%}, mean {out['mean_overhead']:+.1%}; "
          f"loop only: max {out['max_loop_overhead']:+.1%}, mean {out['mean_loop_overhead']:+.1%}; in "
          f"mj_step {out['min_physics_share']:.1%}-{max(shares):.1%} of the loop's wall time; real time "
          f"factor >= {out['min_real_time_factor']:.0f}x", flush=True)
    return out
