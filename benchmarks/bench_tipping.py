"""Tipping: the quasi-static prediction against the simulation (``python -m benchmarks tipping``).

For square prisms of growing height (side 0.4 m, heights 0.4-2.0 m), a tall box on its narrow
side, and the paper's box, :func:`robocage.tipping.predict_tipping` gives the critical slope
angles; the same object is then planned and carried over the paper's ridge (0.2 rad slopes,
virtual controller, 64 ms) in MuJoCo, and the episode's outcome says whether it ``tipped``.
Reported: a row per object (prediction, critical slopes, simulated outcome and largest tilt)
and the agreement counts. The prediction is quasi-static: a ``may tip`` means it tips only
with the push at the worst end of the contact band, which the simulation may or may not
reach.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["main"]

CASES = [("paper:a", None), ("rect:0.4,0.4", 0.4), ("rect:0.4,0.4", 0.8), ("rect:0.4,0.4", 1.2),
         ("rect:0.4,0.4", 1.6), ("rect:0.4,0.4", 2.0), ("rect:1.0,0.25", 1.0)]


def main() -> dict:
    import robocage
    from robocage.shapes import parse_shape
    from robocage.sim import EpisodeSpec, run_episode
    from robocage.tipping import predict_tipping

    rows = []
    for spec, height in CASES:
        shape = parse_shape(spec)
        if height is not None:
            shape = shape.with_height(height)
        pred = predict_tipping(shape)
        t0 = time.perf_counter()
        plan = robocage.plan(shape)
        ep = EpisodeSpec(spec, robot_count=plan.robot_count, period=0.064, seed=0,
                         height=height)
        res = run_episode(ep, plan)
        z = np.asarray(res.object_z)
        rows.append({"shape": spec, "height": shape.height, "predicted": pred.verdict,
                     "critical_slope": pred.critical_slope,
                     "critical_slope_worst": pred.critical_slope_worst,
                     "outcome": str(res.outcome), "tipped": "tipped over" in str(res.reason),
                     "reason": res.reason, "seconds": time.perf_counter() - t0,
                     "object_z_range": float(np.ptp(z)) if len(z) else None})
        r = rows[-1]
        print(f"{spec:>14} h {shape.height:>4.2f}: predicted {r['predicted']:8s} (critical "
              f"{r['critical_slope']:.3f} / worst {r['critical_slope_worst']:.3f} rad), simulated "
              f"{r['outcome']}", flush=True)
    agree = sum((r["predicted"] == "tips") == r["tipped"] for r in rows if r["predicted"] != "may tip")
    decided = sum(r["predicted"] != "may tip" for r in rows)
    summary = {"rows": rows, "agree": agree, "decided": decided,
               "may_tip": [(r["shape"], r["height"], r["outcome"]) for r in rows
                           if r["predicted"] == "may tip"]}
    print(f"agreement on the decided predictions: {agree}/{decided}; 'may tip': "
          f"{summary['may_tip']}")
    return summary


if __name__ == "__main__":
    main()
