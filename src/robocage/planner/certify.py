"""Certification of one candidate formation for the planner (the calls into cspace).

The certifier is imported lazily: without `robocage.cspace` the planner still runs,
and every candidate reads ``not certified``.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ..shapes import Shape
from .records import CertState

__all__: list[str] = []


class CertResult(NamedTuple):
    verdict: str
    eps_star: float | None
    capped: bool
    note: str
    seconds: float
    state: CertState


#: Escape paths of earlier candidates re-checked on a new one before its certification
#: (the most recent first).
_REUSED_PATHS = 4


def certify_positions(shape: Shape, positions: np.ndarray, r: float, band: float,  # noqa: PLR0913
                      resolution: float, require: float, escapes: list | None = None,
                      resolve: bool = True) -> CertResult:
    """Verdict and eps* of robots at ``positions`` (object at pose 0), cheapest test first.

    First the certified escape paths of earlier candidates (``escapes``, a list this
    appends the new ones to): candidates of one search are often near-copies of each
    other, and one such path that `robocage.cspace.verify_path` re-checks (exact
    clearance on Lipschitz-dense samples, ending beyond the robots' reach) is a proof of
    ``escapes`` for these robots too, at a few ms. Else one
    `robocage.cspace.cage_tolerance` run on one scene: the radii reduced by ``require``
    (proven -> the candidate qualifies, and eps* is searched above ``require``), else the
    formation's own verdict (caged -> eps* < require is not excluded, so the candidate
    does not qualify). ``resolve``: search an escape for that verdict, with the full slab
    budget when the small one stopped it (False: an inner-only verdict, see
    `robocage.cspace.ToleranceOptions`).
    """
    t0 = time.perf_counter()
    try:
        from .. import cspace
    except ModuleNotFoundError as exc:
        if exc.name == "robocage.cspace":
            return CertResult("uncertain", None, False, "not certified: robocage.cspace is not "
                         "available", time.perf_counter() - t0, CertState.UNAVAILABLE)
        raise
    known = escapes or []
    for n in range(len(known) - 1, max(len(known) - _REUSED_PATHS, 0) - 1, -1):
        chk = cspace.verify_path(shape, positions, r, known[n])
        if chk.ok:
            return CertResult("escapes", None, False,
                         f"robocage.cspace.verify_path: escapes along escape path {n + 1} of "
                         f"this plan (certified for an earlier candidate), re-checked here "
                         f"on {chk.samples} exact samples (min clearance "
                         f"{chk.min_clearance:.3g} m)", time.perf_counter() - t0,
                         CertState.CERTIFIED)
    need = require if 0.0 < require < r else 0.0
    tol = cspace.cage_tolerance(shape, positions, r, (0.0, 0.0, 0.0), resolution=resolution,
                                band=band, require=need, resolve=resolve)
    v0 = str(tol.verdict_at_zero)
    if v0 != "caged":
        if tol.escape_path is not None and escapes is not None:
            escapes.append(tol.escape_path)
        return CertResult(v0, None, False, f"robocage.cspace.check_cage: {v0}, band {band:g} m",
                     time.perf_counter() - t0, CertState.CERTIFIED)
    if need > 0.0 and tol.eps_star < need:
        return CertResult("caged", None, False,
                     f"robocage.cspace.check_cage: caged, but {tol.upper_verdict} with radii "
                     f"reduced by require {require:g} m (eps* < require not excluded), band "
                     f"{band:g} m", time.perf_counter() - t0, CertState.CERTIFIED)
    eps = float(tol.eps_star)
    capped = bool(tol.eps_star_capped)
    note = (f"robocage.cspace.cage_tolerance: {tol.checks} check(s), band {tol.band:g} m, "
            f"eps* in [{tol.eps_star:.4f}, {tol.upper:.4f}] m"
            + (" (capped at the robot radius)" if capped else ""))
    return CertResult("caged", eps, capped, note, time.perf_counter() - t0,
                 CertState.CERTIFIED)
