"""Speed of the task plan in the packaged worlds (``python -m benchmarks world``).

Goals (issue 23): a route and gather plan in a packaged world in <= 1 s; the certificate
along a route in <= 1 s. For each packaged world and the paper's objects a-d (their
least certified plans, made once and not timed), best of ``REPEATS`` wall-clock runs of:

* ``route_s`` - :func:`robocage.world.route.plan_route` (keep the heading, else turn with 36
  headings), including the narrowest passage when no route fits;
* ``gather_s`` - :func:`robocage.world.gather.plan_gather` without its certificate (paths
  and the close-in checks);
* ``gather_certify_s`` - the gather's certified closing (11 caging tests and eps* at the slots);
* ``certificate_s`` - :func:`robocage.world.certificate.certify_route` at 0.1 m / 0.05 rad;
* ``route_ompl_s`` - the same route by OMPL (``planner="ompl"``, seed 0), when installed.

``plan_s`` = route_s + gather_s is the first goal's measure, ``certificate_s`` the second's.
The first run in a process also compiles the numba A* (cached in ``__pycache__``); it is not
counted (best of the repeats).
"""

from __future__ import annotations

import time

REPEATS = 3
OBJECTS = ("paper:a", "paper:b", "paper:c", "paper:d")


def _best(fn, *args, **kw) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        out = fn(*args, **kw)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> dict:
    import robocage
    from robocage.world import load_world, world_names
    from robocage.world.certificate import certify_route
    from robocage.world.gather import plan_gather
    from robocage.world.route import formation_footprint, plan_route

    plans = {o: robocage.plan(o) for o in OBJECTS}
    rows = []
    for name in world_names():
        w = load_world(name)
        for obj, pl in plans.items():
            fp = formation_footprint(pl.shape, pl.robot_positions, pl.robot_radius, 0.02)
            route_s, route = _best(plan_route, w, fp)
            try:
                ompl_s, oroute = _best(plan_route, w, fp, planner="ompl")
                ompl_found = oroute.found
            except ImportError:
                ompl_s, ompl_found = None, None
            starts = w.robot_starts(pl.robot_count, pl.shape, pl.robot_radius)
            gather_s, g = _best(plan_gather, w, pl.shape, pl.robot_positions, pl.normals,
                                pl.robot_radius, starts, certify=False)
            gc = plan_gather(w, pl.shape, pl.robot_positions, pl.normals, pl.robot_radius, starts)
            gather_cert = gc.certify_seconds
            cert_s = None
            eps_min = None
            if route.found:
                cert_s, cert = _best(certify_route, w, pl.shape, pl.robot_positions,
                                     pl.robot_radius, route.poses, fp)
                eps_min = cert.eps_star_min
            row = {"world": name, "shape_spec": obj, "robot_count": pl.robot_count,
                   "route_found": route.found, "heading": route.heading, "gather_found": g.found,
                   "route_s": route_s, "gather_s": gather_s, "plan_s": route_s + gather_s,
                   "gather_certify_s": gather_cert, "certificate_s": cert_s,
                   "eps_star_min": eps_min,
                   "passage_width": None if route.passage is None else route.passage.width,
                   "route_ompl_s": ompl_s, "route_ompl_found": ompl_found}
            rows.append(row)
            print(f"{name:14s} {obj:8s} k={pl.robot_count} route {'found' if route.found else 'none':5s} "
                  f"({route.heading:7s}) {route_s:.3f} s  gather {'ok' if g.found else 'no':2s} "
                  f"{gather_s:.3f} s  plan {route_s + gather_s:.3f} s  closing cert {gather_cert:.3f} s  "
                  f"route cert {'-' if cert_s is None else f'{cert_s:.3f} s'}  "
                  f"ompl {'-' if ompl_s is None else f'{ompl_s:.3f} s'} ({ompl_found})", flush=True)
    worst_plan = max(r["plan_s"] for r in rows)
    certs = [r["certificate_s"] for r in rows if r["certificate_s"] is not None]
    summary = {"rows": rows, "worst_plan_s": worst_plan, "worst_certificate_s": max(certs),
               "plan_goal_s": 1.0, "certificate_goal_s": 1.0}
    print(f"worst route + gather plan {worst_plan:.3f} s (goal 1 s); worst certificate along a route "
          f"{max(certs):.3f} s (goal 1 s)")
    return summary
