"""|T_tau| and the smallest scatter in T_tau as functions of tau (the paper's Fig. 6)."""

from __future__ import annotations

import numpy as np

from ..minkowski import boundary_samples
from ..shapes import Shape
from .runs import reach_tables
from .search import enumerate_formations
from .tables import build_tables, int_param

__all__ = ["tau_profile"]

def tau_profile(shape: Shape, robot_radius: float, k: int, *, samples: int | None = None,
                max_formations: int = 3_000_000, points: int = 60) -> dict:
    """Size of T_tau and the smallest scatter in T_tau as functions of tau (paper Fig. 6).

    Every immobilizing formation is enumerated once (e_t, scatter), so the curves are exact
    over the samples used. To bound the work the boundary is re-sampled with the largest
    number of samples (at most the plan's default) for which the immobilizing formations
    number at most ``max_formations``; the number used is reported.

    Returns
    -------
    dict
        ``tau`` (points,), ``size`` (points,), ``best_scatter`` (points,) (NaN where T_tau is
        empty), ``tau_max``, ``samples``, ``formations``.
    """
    k = int_param("k", k, 3)
    n = samples if samples is not None else len(boundary_samples(shape, robot_radius))
    n = int(n)
    while True:
        t = build_tables(shape, robot_radius, samples=n)
        _, count = reach_tables(t, k, -np.inf)
        if count <= max_formations or n <= 3 * k:
            break
        n = max(3 * k, int(n * (max_formations / count) ** (1.0 / k) * 0.95))
    cap = int(count) + 1
    res, _ = enumerate_formations(t, k, -np.inf, 1, cap=cap, max_formations=max(max_formations, cap))
    cnt = int(res.members)
    et = res.out_et[:cnt]
    sc = res.out_sc[:cnt]
    if cnt == 0:
        return {"tau": [], "size": [], "best_scatter": [], "tau_max": None,
                "samples": n, "formations": 0}
    order = np.argsort(-et, kind="stable")
    et_s = et[order]
    best = np.minimum.accumulate(sc[order])
    tmax = float(et_s[0])
    taus = np.linspace(0.0, tmax, points)
    # |T_tau| = number with e_t >= tau
    pos = np.searchsorted(-et_s, -taus, side="right")
    size = pos.astype(int)
    bsc = np.where(pos > 0, best[np.maximum(pos - 1, 0)], np.nan)
    return {"tau": taus.tolist(), "size": size.tolist(),
            "best_scatter": [None if not np.isfinite(x) else float(x) for x in bsc],
            "tau_max": tmax, "samples": n, "formations": cnt}

