"""Planner speed: fast exact search vs brute force, and full certified plans.

1. ``paper:a``, k = 4, N = 120 samples: :func:`robocage.planner.fast_search` against
   :func:`robocage.planner.brute_force_search` over the same samples (same answer
   required); target ratio >= 100.
2. Full :func:`robocage.planner.plan` with certification for each paper object at the
   default sampling (spacing <= 1 cm); target < 5 s each.
3. Search time per k at the default sampling (the part of 2. that is the planner's own).
4. Non-convex plans at the default sampling: a 1 m L, a 2 m L, a U and a 1.2 m L (robot
   radius 0.15 m); target < 15 s each (issue 3: the 2 m L failed after ~22 s).

Timings are best-of-n in one process after a warm-up call (numba compilation excluded and
reported separately).
"""

from __future__ import annotations

import time

__all__ = ["main"]


def _best(fn, n):
    best = float("inf")
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> dict:
    from robocage.planner import brute_force_search, build_tables, fast_search, plan
    from robocage.shapes import paper_object

    t0 = time.perf_counter()
    warm = build_tables(paper_object("b"), 0.15, samples=30)
    fast_search(warm, 3)
    compile_s = time.perf_counter() - t0

    tables = build_tables(paper_object("a"), 0.15, samples=120)
    t_fast, fast = _best(lambda: fast_search(tables, 4), 5)
    t_brute, brute = _best(lambda: brute_force_search(tables, 4), 1)
    same = (fast.tau_max == brute.tau_max and fast.count == brute.count
            and fast.candidates[:5] == brute.candidates[:5])
    out = {
        "first_call_seconds_incl_compile": compile_s,
        "search_paper_a_k4_n120": {
            "fast_seconds": t_fast, "brute_force_seconds": t_brute,
            "ratio": t_brute / t_fast, "same_answer": bool(same),
            "tau_max": fast.tau_max, "t_tau_size": fast.count,
            "chosen": list(fast.candidates[0][0]), "target_ratio": 100,
        },
        "plans": {},
        "search_default_sampling": {},
    }
    print(f"paper:a k=4 N=120: fast {t_fast * 1e3:.2f} ms, brute force {t_brute:.2f} s, "
          f"ratio {t_brute / t_fast:.0f}x, same answer {same}")
    for letter in "abcd":
        shape = paper_object(letter)
        t_plan, p = _best(lambda shape=shape: plan(shape), 2)
        rec = {"plan_seconds": t_plan, "robot_count": p.robot_count, "verdict": p.verdict,
               "eps_star": p.eps_star,
               "samples": p.params["samples"],
               "tried": [{"robot_count": t.robot_count, "tau_max": t.tau_max, "paper_rule": t.paper_rule,
                          "accepted": t.accepted, "t_tau_size": t.t_tau_size,
                          "search_seconds": t.search_seconds,
                          "certify_seconds": t.certify_seconds,
                          "verdict": t.candidates[0].verdict if t.candidates else None,
                          "eps_star": t.best_eps_star} for t in p.tried]}
        out["plans"][f"paper:{letter}"] = rec
        print(f"plan paper:{letter}: {t_plan:.2f} s, k={p.robot_count}, {p.verdict}, eps* "
              f"{p.eps_star:.4f} m; per k: "
              + ", ".join(f"k={t['robot_count']} tau_max {t['tau_max']:.4f} paper "
                          f"{'acc' if t['paper_rule'] else 'rej'} cert "
                          f"{'acc' if t['accepted'] else 'rej'} ({t['verdict']}, eps* "
                          f"{t['eps_star'] if t['eps_star'] is None else round(t['eps_star'], 4)})"
                          for t in rec["tried"]))
        full = build_tables(shape, 0.15)
        per_k = {}
        for k in (3, 4, 5, 6, 8):
            ts, fs = _best(lambda full=full, k=k: fast_search(full, k), 1)
            per_k[str(k)] = {"seconds": ts, "tau_max": fs.tau_max, "t_tau_size": fs.count}
        out["search_default_sampling"][f"paper:{letter}"] = {"samples": full.n, **per_k}
        print(f"  search at N={full.n}: " + ", ".join(
            f"k={k} {v['seconds']:.3f} s" for k, v in per_k.items()))
    # non-convex shapes (pair decomposition does not apply), default sampling
    from robocage.shapes import parse_shape

    out["plans_nonconvex"] = {}
    for name, spec in (("L 1 m", "polygon:0,0;1,0;1,0.5;0.5,0.5;0.5,1;0,1"),
                       ("L 2 m", "polygon:0,0;2,0;2,1;1,1;1,2;0,2"),
                       ("U 1.5 m", "polygon:0,0;1.5,0;1.5,1;1,1;1,0.4;0.5,0.4;0.5,1;0,1"),
                       ("L 1.2 m", "polygon:0,0;1.2,0;1.2,0.6;0.6,0.6;0.6,1.2;0,1.2")):
        shape = parse_shape(spec)
        t_l, pl = _best(lambda shape=shape: plan(shape), 1)
        out["plans_nonconvex"][name] = {
            "plan_seconds": t_l, "robot_count": pl.robot_count, "verdict": pl.verdict,
            "eps_star": pl.eps_star,
            "samples": pl.params["samples"], "sampling": pl.params["sampling"],
            "search_seconds": [t.search_seconds for t in pl.tried],
            "certify_seconds": [t.certify_seconds for t in pl.tried], "target_seconds": 15}
        print(f"plan non-convex {name} (N={pl.params['samples']}): {t_l:.2f} s, "
              f"k={pl.robot_count}, {pl.verdict}, eps* {pl.eps_star:.4f} m; search per k "
              + ", ".join(f"{t.search_seconds:.2f}" for t in pl.tried) + " s")
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2, default=float))
