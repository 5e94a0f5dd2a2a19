"""Speed of the certified caging test: new method against the slab-only baseline and the grid.

``python -m benchmarks cspace`` (writes ``out/bench/bench_cspace.json``). Every timing is a
wall-clock median in one process; the numbers to compare across machines are the ratios:

* ``check``: :func:`check_cage` (combinatorial proofs first) against the same call with
  ``combinatorial=False`` (the 0.1 slab engine) on the paper box with 4 robots, band 1 cm;
* ``tolerance``: :func:`cage_tolerance` against ``combinatorial=False, slabs=True``;
* ``vertices``: a wavy 0.5 m polygon with 8 ... 20,000 vertices and 4/8/16 robots just
  outside, against the slab engine on the full polygon where it is affordable;
* ``reference``: the brute-force grid :func:`~robocage.reference.reference_cage` beside the
  check (a coarser band than 1 cm: at 1 cm the grid needs minutes per case).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from robocage.cspace import cage_tolerance, check_cage
from robocage.reference import reference_cage
from robocage.shapes import Polygon, paper_object

__all__ = ["main", "wavy", "ring"]


def _cross(d: float) -> np.ndarray:
    """4 robots near the middle of each side of the 1 x 0.6 box, centres d from the side."""
    return np.array([[0.5 + d, 0.0], [-0.5 - d, 0.0], [0.0, 0.3 + d], [0.0, -0.3 - d]])


def wavy(n: int, waves: int = 8, amp: float = 0.05) -> Polygon:
    """A 0.5 m polygon with ``waves`` bumps of relative amplitude ``amp``, ``n`` vertices."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    rr = 0.5 * (1.0 + amp * np.sin(waves * a))
    return Polygon(np.column_stack([rr * np.cos(a), rr * np.sin(a)]))


def ring(k: int, rad: float, phase: float = 0.1) -> np.ndarray:
    """``k`` robots evenly on a circle of radius ``rad`` (m)."""
    a = np.arange(k) * 2.0 * math.pi / k + phase
    return rad * np.column_stack([np.cos(a), np.sin(a)])


def _timed(fn, repeat: int = 5):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def _checks(box, r: float) -> list[dict]:
    rows = []
    for d in (0.16, 0.18, 0.2, 0.25, 0.35, 0.5):
        robots = _cross(d)
        new, tn = _timed(lambda robots=robots: check_cage(box, robots, r, band=0.01, tight=True))
        old, to = _timed(lambda robots=robots: check_cage(box, robots, r, band=0.01, tight=True,
                                                          combinatorial=False), repeat=3)
        rows.append({"d": d, "verdict": new.verdict.value, "band": new.band,
                     "seconds": tn, "baseline_verdict": old.verdict.value,
                     "baseline_seconds": to, "speedup": to / tn})
        print(f"check paper:a d={d:.2f}: {new.verdict:9s} {tn * 1000:7.2f} ms | slab-only "
              f"{old.verdict:9s} {to * 1000:7.1f} ms | speed-up {to / tn:6.1f}x", flush=True)
    return rows


def _tolerance(box, r: float) -> list[dict]:
    rows = []
    for d in (0.16, 0.18, 0.2):
        robots = _cross(d)
        new, tn = _timed(lambda robots=robots: cage_tolerance(box, robots, r, resolution=1e-3),
                         repeat=3)
        old, to = _timed(lambda robots=robots: cage_tolerance(
            box, robots, r, resolution=1e-3, combinatorial=False, slabs=True), repeat=1)
        rows.append({"d": d, "eps_star": new.eps_star, "checks": new.checks, "seconds": tn,
                     "baseline_eps_star": old.eps_star, "baseline_checks": old.checks,
                     "baseline_seconds": to, "speedup": to / tn})
        print(f"tolerance paper:a d={d:.2f}: eps* {new.eps_star * 100:.2f} cm "
              f"({new.checks} tests) {tn * 1000:7.1f} ms | slab-only eps* "
              f"{old.eps_star * 100:.2f} cm ({old.checks} checks) {to * 1000:7.0f} ms | "
              f"speed-up {to / tn:5.1f}x", flush=True)
    return rows


def _vertices() -> list[dict]:
    rows = []
    for n in (8, 128, 512, 2048, 20000):
        for k in (4, 8, 16):
            r = 0.15 if k < 16 else 0.08  # 16 robots of 0.15 m would overlap each other
            robots = ring(k, 0.5 * 1.05 + r + 0.01)

            shapes = [wavy(n) for _ in range(4)]  # a fresh shape per call: no per-shape cache

            def fresh(robots=robots, r=r, shapes=shapes, **kw):
                return check_cage(shapes.pop(), robots, r, **kw)

            new, tn = _timed(fresh, repeat=3)
            row = {"vertices": n, "robots": k, "verdict": new.verdict.value, "seconds": tn}
            text = ""
            if n <= 512 or (n == 2048 and k == 4):
                old, to = _timed(lambda: fresh(combinatorial=False, approximate=False),
                                 repeat=1)
                row |= {"baseline_verdict": old.verdict.value, "baseline_seconds": to,
                        "speedup": to / tn}
                text = f" | slab-only {old.verdict} {to * 1000:8.1f} ms ({to / tn:6.1f}x)"
            rows.append(row)
            print(f"wavy n={n:5d} k={k:2d}: {new.verdict:9s} {tn * 1000:7.1f} ms{text}",
                  flush=True)
    return rows


def _reference(box, r: float) -> list[dict]:
    rows = []
    for d, band in ((0.18, 0.02), (0.25, 0.03), (0.35, 0.03), (0.5, 0.03)):
        robots = _cross(d)
        fast, tf = _timed(lambda robots=robots: check_cage(box, robots, r, band=0.01))
        ref = reference_cage(box, robots, r, band=band)
        rows.append({"d": d, "verdict": fast.verdict.value, "seconds": tf,
                     "reference_verdict": ref.verdict, "reference_band": ref.band,
                     "reference_grid": list(ref.grid), "reference_seconds": ref.seconds,
                     "ratio": ref.seconds / tf})
        print(f"reference d={d:.2f} band {band * 100:.0f} cm: {ref.verdict:9s} grid "
              f"{ref.grid} {ref.seconds:6.1f} s | check {fast.verdict:9s} {tf * 1000:6.1f} ms"
              f" | ratio {ref.seconds / tf:8.0f}x", flush=True)
    return rows


def main(reference: bool = True) -> dict:
    box = paper_object("a")
    r = 0.15
    check_cage(box, _cross(0.18), r)  # warm-up (imports, caches of numpy/shapely)
    result: dict = {"check": _checks(box, r), "tolerance": _tolerance(box, r),
                    "vertices": _vertices()}
    if reference:
        result["reference"] = _reference(box, r)
    return result


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(main(), indent=2))
