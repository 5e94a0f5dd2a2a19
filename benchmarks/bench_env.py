"""Speed of the Gymnasium environment against the batch episode (``python -m benchmarks env``).

Goal (issue 13): the environment's overhead per control period is under 20% of the physics
it runs. On the same scene (same plan, 64 ms period), measured in process CPU time, best
of ``REPEATS``:

* ``episode_cpu_per_period`` - :func:`robocage.sim.run_episode` CPU seconds per control
  period (physics, built-in controllers, recording and outcome monitor);
* ``env_cpu_per_period`` - one ``env.step`` with the scripted :class:`FormationPolicy`
  (policy excluded) over a whole episode: physics, the same monitor, command bounds,
  observation, reward and info;
* ``physics_cpu_per_period`` - bare ``mj_step`` for one period on the same model;
* ``env_vs_episode`` - env steps/s over run_episode periods/s (1 = same rate);
* ``overhead_vs_physics`` - (env - physics) / physics per period: everything the
  environment adds on top of bare MuJoCo, monitor included;
* ``env_only_overhead`` - (env - adapter step) / adapter step: what the Gymnasium layer
  adds on top of the simulator step it wraps (the goal's measure).
"""

from __future__ import annotations

import time

REPEATS = 3
PERIOD = 0.064


def _episode_cpu(spec, pl) -> tuple[float, float]:
    from robocage.sim import run_episode

    best, sim_s = float("inf"), 0.0
    for _ in range(REPEATS):
        c0 = time.process_time()
        res = run_episode(spec, pl)
        best = min(best, time.process_time() - c0)
        sim_s = res.sim_seconds
    return best, sim_s


def _env_cpu(obj: str, k: int, pl) -> dict:
    from robocage.envs import FormationPolicy
    from robocage.envs.env import EnvOptions, RidgeTransportEnv

    env = RidgeTransportEnv(obj, robot_count=k, period=PERIOD, max_time=120.0,
                            options=EnvOptions(plan=pl))
    pol = FormationPolicy.from_env(env)
    inner = env.sim.step
    inner_t = [0.0]

    def timed(v):  # CPU time of the adapter step (physics + monitor) inside env.step
        c0 = time.process_time()
        inner(v)
        inner_t[0] += time.process_time() - c0

    env.sim.step = timed  # type: ignore[method-assign]
    best = None
    for _ in range(REPEATS):
        obs, _ = env.reset(seed=0)
        pol.reset()
        inner_t[0] = 0.0
        step_cpu, n = 0.0, 0
        while True:
            a = pol(obs)
            c0 = time.process_time()
            obs, _, term, trunc, info = env.step(a)
            step_cpu += time.process_time() - c0
            n += 1
            if term or trunc:
                break
        if best is None or step_cpu < best["step_cpu"]:
            best = {"step_cpu": step_cpu, "inner_cpu": inner_t[0], "steps": n,
                    "outcome": info["outcome"], "sim_seconds": info["time"]}
    env.close()
    assert best is not None
    return best


def _physics_cpu(pl, steps: int) -> float:
    import mujoco

    from robocage.envs._episode import plan_attr
    from robocage.shapes import transform_points
    from robocage.sim import build_scene

    scene = build_scene(pl.shape, transform_points(plan_attr(pl, "robot_positions", "positions"),
                                                   (0, 0, 0)))
    m, d = scene.model, scene.make_data()
    for i in range(scene.k):
        d.ctrl[m.actuator(f"robot{i}_vx").id] = 0.25
    c0 = time.process_time()
    mujoco.mj_step(m, d, steps)
    return time.process_time() - c0


def main() -> dict:
    from robocage.envs._episode import make_spec
    from robocage.planner import plan

    out: dict = {"goal_env_only_overhead": 0.2, "cases": {}, "note": "CPU times on a loaded "
                 "machine; ratios are the result"}
    for obj, k in (("paper:b", 3), ("paper:a", 4)):
        spec = make_spec(obj, k, period=PERIOD, noise=0.0)
        pl = plan(spec.shape(), robot_radius=spec.robot_radius, robot_count=k)
        ep_cpu, ep_sim = _episode_cpu(spec, pl)
        env = _env_cpu(obj, k, pl)
        ep_periods = ep_sim / PERIOD
        per_ep = ep_cpu / ep_periods
        per_env = env["step_cpu"] / env["steps"]
        per_inner = env["inner_cpu"] / env["steps"]
        phys = _physics_cpu(pl, int(round(env["sim_seconds"] / 0.002))) / env["steps"]
        case = {
            "outcome_env": env["outcome"],
            "env_steps": env["steps"],
            "episode_cpu_per_period_us": round(per_ep * 1e6, 1),
            "env_cpu_per_period_us": round(per_env * 1e6, 1),
            "adapter_cpu_per_period_us": round(per_inner * 1e6, 1),
            "physics_cpu_per_period_us": round(phys * 1e6, 1),
            "env_steps_per_second": round(1.0 / per_env, 1),
            "env_vs_episode": round(per_ep / per_env, 3),
            "overhead_vs_physics": round((per_env - phys) / phys, 3),
            "env_only_overhead": round((per_env - per_inner) / per_inner, 3),
        }
        out["cases"][obj] = case
        print(f"{obj} k={k}: env {case['env_steps_per_second']} steps/s "
              f"({case['env_cpu_per_period_us']} us/period) vs run_episode "
              f"{case['episode_cpu_per_period_us']} us/period: ratio {case['env_vs_episode']}; "
              f"gym layer +{case['env_only_overhead'] * 100:.0f}% over the simulator step, "
              f"+{case['overhead_vs_physics'] * 100:.0f}% over bare mj_step", flush=True)
    return out


if __name__ == "__main__":
    main()
