"""Certified plans of ordinary shapes: the first table of the speed issue.

For each shape (robot radius 0.15 m, default 1 cm sampling, ``require`` 1 cm) it prints the
full certified :func:`robocage.planner.plan` time in process after a warm-up (the best of
``REPEAT`` runs), its search
and certification seconds, the samples used (and whether the search fell back to a coarser
sampling), k, eps* and the number of certification calls. Beside each row stands the
brute-force reference of the search: exhaustive enumeration of every feasible formation
(:func:`robocage.planner.brute_force_search`) against the fast search on the same samples,
at the plan's k on ``REF_SAMPLES`` samples (exhaustive enumeration of the default sampling is
out of reach beyond k = 3), and at the default sampling for k = 3 where it takes seconds.
Three large polygons follow (2,048 and 20,000 vertices, and a dented 2,000-vertex one): the
planner searches a certified outer approximation of them and certifies on the polygon
itself. Last, the exact search alone at the default sampling for every k from 3 to 8
(``SEARCH_KS``; the best of ``SEARCH_REPEAT`` runs), the part of a plan that grows with k.

Absolute times depend on the machine's load; compare the ratios within one run.
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["SHAPES", "main"]

#: Samples of the brute-force reference at the plan's k (fewer from k = 6 on: C(60, 6) is
#: 50 million formations).
REF_SAMPLES = 60
REF_SAMPLES_LARGE_K = 40
#: Plans per shape; the plan time printed is the least (search and certify columns are
#: those of the last run).
REPEAT = 2
#: Robot counts and runs of the per-k search table.
SEARCH_KS = (3, 4, 5, 6, 7, 8)
SEARCH_REPEAT = 3
#: Shapes of the per-k search table (the larger ones sample more than ~400 points).
SEARCH_SHAPES = ("paper:a", "paper:b", "paper:c", "rect:0.8,0.3", "regular:6,0.5",
                 "5-point star", "1 m L", "rect:2.0,0.1")


def _star(points: int = 5, outer: float = 0.5, inner: float = 0.2) -> str:
    pts = []
    for i in range(2 * points):
        rad = outer if i % 2 == 0 else inner
        a = math.pi / 2 + i * math.pi / points
        pts.append(f"{rad * math.cos(a):.6f},{rad * math.sin(a):.6f}")
    return "polygon:" + ";".join(pts)


SHAPES = {
    "paper:a": "paper:a", "paper:b": "paper:b", "paper:c": "paper:c", "paper:d": "paper:d",
    "rect:0.8,0.3": "rect:0.8,0.3", "regular:6,0.5": "regular:6,0.5",
    "5-point star": _star(), "1 m L": "polygon:0,0;1,0;1,0.4;0.4,0.4;0.4,1;0,1",
    "2 m L": "polygon:0,0;2,0;2,1;1,1;1,2;0,2",
    "1.5 m U": "polygon:0,0;1.5,0;1.5,1;1,1;1,0.4;0.5,0.4;0.5,1;0,1",
    "rect:2.0,0.1": "rect:2.0,0.1",
}


def _big_shapes() -> dict:
    """Large polygons (the speed issue's second table): planned on a certified outer
    approximation and certified on the polygon itself."""
    from robocage.shapes import Polygon

    from .bench_cspace import wavy

    a = np.linspace(0.0, 2.0 * math.pi, 2000, endpoint=False)
    rad = 0.5 + 0.05 * np.sin(7 * a)  # clearly non-convex: 7 dents of 5 cm
    dented = Polygon(np.column_stack([rad * np.cos(a), rad * np.sin(a)]), name="dented")
    return {"wavy 2,048": wavy(2048), "wavy 20,000": wavy(20000), "dented 2,000": dented}


def _planning_shape(shape):
    """The shape the planner searches on (an outer approximation of a large polygon)."""
    from robocage.planner.planning import (
        MAX_NONCONVEX_VERTICES,
        MAX_VERTICES,
        _planning_shape,
        canonical_frame,
    )

    return _planning_shape(canonical_frame(shape).shape, MAX_VERTICES,
                           MAX_NONCONVEX_VERTICES, True).shape


def _reference(shape, k: int, samples: int | None) -> dict:
    from robocage.planner import brute_force_search, build_tables, fast_search

    t = build_tables(shape, 0.15, samples=samples)
    t0 = time.perf_counter()
    fast = fast_search(t, k)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    brute = brute_force_search(t, k)
    t_brute = time.perf_counter() - t0
    same = (fast.tau_max == brute.tau_max and fast.tau_max_indices == brute.tau_max_indices
            and fast.candidates == brute.candidates[:len(fast.candidates)]
            and (not fast.count_exact or fast.count == brute.count))
    return {"samples": t.n, "k": k, "fast_seconds": t_fast, "brute_force_seconds": t_brute,
            "ratio": t_brute / max(t_fast, 1e-9), "same_answer": bool(same)}


def main() -> dict:
    from robocage.planner import plan
    from robocage.shapes import parse_shape

    t0 = time.perf_counter()
    plan("paper:b", samples=60)  # compiles the convex kernels ...
    plan("paper:c", samples=60)  # ... and the non-convex ones
    out: dict = {"warm_up_seconds_incl_compile": time.perf_counter() - t0, "rows": {}}
    head = (f"{'shape':14s} {'k':>2s} {'plan s':>7s} {'search':>7s} {'certify':>7s} "
            f"{'N':>4s} {'eps* m':>7s} {'certs':>5s} | reference: N k fast/brute (ratio) same")
    print(head)
    shapes = {name: parse_shape(spec) for name, spec in SHAPES.items()}
    shapes.update(_big_shapes())
    for name, shape in shapes.items():
        t_plan = math.inf
        for _ in range(REPEAT):  # the best of REPEAT in-process runs: load noise only adds
            t0 = time.perf_counter()
            p = plan(shape)
            t_plan = min(t_plan, time.perf_counter() - t0)
        certs = sum(len(t.candidates) for t in p.tried)
        fell_back = any(t.sampling != "default" for t in p.tried)
        planned = shape if p.params["planning_shape"] == "the object itself" else \
            _planning_shape(shape)
        ref = _reference(planned, p.robot_count,
                         REF_SAMPLES if p.robot_count <= 5 else REF_SAMPLES_LARGE_K)
        row = {"robot_count": p.robot_count, "plan_seconds": t_plan,
               "search_seconds": p.search_seconds, "certify_seconds": p.certify_seconds,
               "samples": p.params["samples"], "fell_back": fell_back,
               "eps_star": p.eps_star, "certified_candidates": certs,
               "search_seconds_per_k": {str(t.robot_count): t.search_seconds
                                        for t in p.tried},
               "planning_shape": p.params["planning_shape"], "reference": ref}
        if p.params["samples"] <= 450 and planned is shape:
            row["reference_k3_default"] = _reference(shape, 3, None)
        out["rows"][name] = row
        eps = "n/a" if p.eps_star is None else f"{p.eps_star:.4f}"
        print(f"{name:14s} {p.robot_count:2d} {t_plan:7.2f} {p.search_seconds:7.3f} "
              f"{p.certify_seconds:7.2f} {p.params['samples']:4d}{'*' if fell_back else ' '}"
              f"{eps:>7s} {certs:5d} | {ref['samples']} {ref['k']} "
              f"{ref['fast_seconds'] * 1e3:.1f} ms/{ref['brute_force_seconds']:.2f} s "
              f"({ref['ratio']:.0f}x) {ref['same_answer']}", flush=True)
        if "reference_k3_default" in row:
            r3 = row["reference_k3_default"]
            print(f"{'':14s} k=3 at N={r3['samples']}: fast {r3['fast_seconds'] * 1e3:.1f} ms, "
                  f"brute force {r3['brute_force_seconds']:.2f} s ({r3['ratio']:.0f}x), "
                  f"same {r3['same_answer']}", flush=True)
    print("* = the search fell back to a coarser sampling; the wavy and dented polygons are "
          "planned on a certified outer approximation (the reference searches it too) and "
          "certified on the polygon itself")
    out["search_per_k"] = _search_table(shapes)
    return out


def _search_table(shapes: dict) -> dict:
    """Exact search time (ms, best of SEARCH_REPEAT) per k at the default sampling."""
    from robocage.planner import build_tables, fast_search
    from robocage.planner.planning import canonical_frame

    print(f"exact search, ms (best of {SEARCH_REPEAT}), default sampling: "
          + " ".join(f"{'k=' + str(k):>7s}" for k in SEARCH_KS))
    table: dict = {}
    for name in SEARCH_SHAPES:
        t = build_tables(canonical_frame(shapes[name]).shape, 0.15)
        row: dict = {"samples": t.n, "convex": bool(t.monotone), "seconds": {}}
        for k in SEARCH_KS:
            best = math.inf
            for _ in range(SEARCH_REPEAT):
                t0 = time.perf_counter()
                fast_search(t, k)
                best = min(best, time.perf_counter() - t0)
            row["seconds"][str(k)] = best
        table[name] = row
        print(f"  {name:14s} N={t.n:4d} {'convex' if t.monotone else 'non-convex':10s} "
              + " ".join(f"{row['seconds'][str(k)] * 1e3:7.1f}" for k in SEARCH_KS),
              flush=True)
    return table


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2, default=float))
