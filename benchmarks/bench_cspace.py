"""Speed of the certified caging test against the brute-force grid reference.

``python -m benchmarks cspace`` (writes ``out/bench/bench_cspace.json``). Timings are
wall-clock medians in one process; the ratio to the reference is the number to compare
across machines. The reference runs once per case (it takes tens of seconds at 1 cm).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from robocage.cspace import cage_tolerance, check_cage
from robocage.reference import reference_cage
from robocage.shapes import circle, paper_object

__all__ = ["main"]


def _cross(d: float) -> np.ndarray:
    """4 robots near the middle of each side of the 1 x 0.6 box, centres d from the side."""
    return np.array([[0.5 + d, 0.0], [-0.5 - d, 0.0], [0.0, 0.3 + d], [0.0, -0.3 - d]])


def _timed(fn, repeat: int = 5):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def main(reference: bool = True) -> dict:
    box = paper_object("a")
    r = 0.15
    rows = []
    check_cage(box, _cross(0.18), r)  # warm-up (imports, caches of numpy/shapely)
    for d in (0.16, 0.18, 0.2, 0.25, 0.35, 0.5):
        robots = _cross(d)
        res, t = _timed(lambda: check_cage(box, robots, r, band=0.01))
        tight, tt = _timed(lambda: check_cage(box, robots, r, band=0.01, tight=True))
        row = {"d": d, "verdict": res.verdict, "band": res.band, "slabs": res.slabs,
               "seconds": t, "tight_verdict": tight.verdict, "tight_band": tight.band,
               "tight_slabs": tight.slabs, "tight_seconds": tt}
        print(f"paper:a d={d:.2f}: {res.verdict:9s} band {res.band * 100:5.2f} cm "
              f"{res.slabs:4d} slabs {t * 1000:7.1f} ms | tight: band {tight.band * 100:5.2f} cm "
              f"{tight.slabs:4d} slabs {tt * 1000:7.1f} ms", flush=True)
        rows.append(row)
    result: dict = {"paper_a_cross": rows}

    tol, t_tol = _timed(lambda: cage_tolerance(box, _cross(0.18), r, resolution=1e-3), repeat=1)
    result["tolerance_d0.18"] = tol.to_json() | {"seconds": t_tol}
    print(f"cage_tolerance d=0.18: eps {tol.eps * 100:.2f} cm (resolution "
          f"{tol.resolution * 1000:.2f} mm, {tol.checks} checks) in {t_tol:.2f} s", flush=True)

    ring = np.array([[0.6 * np.cos(a), 0.6 * np.sin(a)] for a in np.arange(4) * np.pi / 2])
    disk, t_disk = _timed(lambda: check_cage(circle(0.4), ring, r))
    result["disk_ring"] = {"verdict": disk.verdict, "band": disk.band, "seconds": t_disk}
    print(f"disk in 4-ring: {disk.verdict} in {t_disk * 1000:.2f} ms", flush=True)

    import robocage.cspace as cspace_mod

    adaptive = []
    for d in (0.2, 0.25, 0.3):
        robots = _cross(d)
        try:
            cspace_mod._WITNESS = False
            uni, tu = _timed(lambda: check_cage(box, robots, r))
        finally:
            cspace_mod._WITNESS = True
        wit, tw = _timed(lambda: check_cage(box, robots, r))
        adaptive.append({"d": d, "reachable_refinement": {"verdict": uni.verdict, "slabs": uni.slabs,
                                                          "seconds": tu},
                         "witness_refinement": {"verdict": wit.verdict, "slabs": wit.slabs,
                                                "seconds": tw}})
        print(f"refinement d={d:.2f}: all reachable slabs {uni.slabs} slabs {tu * 1000:.1f} ms, "
              f"witness path first {wit.slabs} slabs {tw * 1000:.1f} ms", flush=True)
    result["adaptive_refinement"] = adaptive

    if reference:
        cmp = []
        # the benchmark case at the same band (<= 1 cm), then coarser bands for more cases
        cases = [(0.18, None)] + [(d, 0.03) for d in (0.16, 0.2, 0.25, 0.35, 0.5)]
        for d, band in cases:
            robots = _cross(d)
            if band is None:
                fast, tf = _timed(lambda: check_cage(box, robots, r, band=0.01, tight=True))
            else:
                fast, tf = _timed(lambda: check_cage(box, robots, r, band=band, tight=True))
            ref = reference_cage(box, robots, r, band=fast.band)
            cmp.append({"d": d, "band": fast.band, "fast_verdict": fast.verdict,
                        "fast_seconds": tf, "reference_verdict": ref.verdict,
                        "reference_band": ref.band, "reference_grid": list(ref.grid),
                        "reference_seconds": ref.seconds, "ratio": ref.seconds / tf})
            print(f"reference d={d:.2f} at band {ref.band * 100:.2f} cm: {ref.verdict} "
                  f"grid {ref.grid} in {ref.seconds:.1f} s; fast {fast.verdict} "
                  f"{tf * 1000:.1f} ms; ratio {ref.seconds / tf:.0f}x", flush=True)
        result["reference"] = cmp
    return result


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2))
