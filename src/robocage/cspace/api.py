"""The certified caging test `check_cage` and the tolerance `cage_tolerance`.

Every position in and out is in the user's object frame; the work is done in the internal
frame of `robocage.cspace._validate`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._json import readonly
from ..config import CERTIFIER_TOL
from ..shapes import Polygon, Shape
from ._approx import Approximation, convex_inner, inner_polygon, outer_polygon
from ._blocked import BlockedProof, blocked_proof
from ._cycle import CycleProof, winding_cycle
from ._engine import N_SLABS0, Engine, EngineOutcome, Stop
from ._validate import (
    Frame,
    check_start,
    internal_frame,
    validated,
)
from .clearance import PathCheck, clearance_of, verify_path
from .options import ToleranceOptions
from .results import CageResult, CageTolerance, Verdict

__all__ = ["check_cage", "cage_tolerance"]

#: Slab budget of the verdict at the full radius of a formation that misses the
#: requirement of `cage_tolerance` (only reported, never used for a proof).
_QUICK_SLABS = 4 * N_SLABS0


@dataclass(frozen=True)
class _Certified:
    """One certification of a scene at one robot radius (user frame)."""

    verdict: Verdict
    band: float
    slabs: int
    approximation: str
    path: np.ndarray | None = None
    check: PathCheck | None = None
    partition: list | None = None  # final slab partition of the exact engine, for reuse
    witness: frozenset = frozenset()  # EngineOutcome.witness: a hint for the next check
    budget: bool = False  # an engine run of this check stopped at the slab budget
    near: bool = False  # its caging run stopped on a path to infinity at the band


@dataclass
class _Scene:
    """A validated scene (shape, robots, start pose) certified at several robot radii."""

    shape: Shape
    robots: np.ndarray
    pose: tuple
    band: float
    max_slabs: int
    combinatorial: bool = True
    approximate: bool = True
    _piece: Any = field(default=False, repr=False)
    _cycle: dict = field(default_factory=dict, repr=False)
    _approx: dict = field(default_factory=dict, repr=False)
    _blocked: dict = field(default_factory=dict, repr=False)
    _dil_cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        scale = max(1.0, float(np.hypot(*(self.robots - self.robots.mean(axis=0)).T).max())
                    + float(self.shape.rho))
        mag = max(scale, float(np.abs(self.robots).max()), float(np.abs(self.pose[:2]).max()),
                  float(np.abs(self.shape.centroid).max()))
        # proofs run in the internal frame (size ``scale``); moving there rounds by ~1e-16 mag
        self.margin = CERTIFIER_TOL.numeric_margin * scale + 64.0 * np.finfo(float).eps * mag

    # combinatorial proof -------------------------------------------------------------
    def cycle(self, r: float) -> tuple[CycleProof, float] | None:
        """Winding-cycle proof of the convex piece (cached per radius bracket)."""
        if not self.combinatorial:
            return None
        if self._piece is False:
            self._piece = convex_inner(self.shape, CERTIFIER_TOL.simplify_vertices)
        if self._piece is None:
            return None
        piece, ck, err = self._piece
        if r not in self._cycle:
            frame = Frame(c=ck, m=self.robots.mean(axis=0))
            p = frame.pose_in(self.pose)
            self._cycle[r] = winding_cycle(piece, frame.robots_in(self.robots), r,
                                           np.array(p[:2]), p[2], self.margin)
        return self._cycle[r], err

    def blocked(self, r: float) -> BlockedProof | None:
        """Rotation-limited ring-walk proof at radius ``r`` (cached), or None."""
        if self.cycle(r) is None:
            return None
        if r not in self._blocked:
            piece, ck, _ = self._piece
            frame = Frame(c=ck, m=self.robots.mean(axis=0))
            p = frame.pose_in(self.pose)
            hint = next((b for b in reversed(list(self._blocked.values())) if b), None)
            self._blocked[r] = blocked_proof(piece, frame.robots_in(self.robots), r,
                                             np.array(p[:2]), p[2], self.margin,
                                             cache=self._dil_cache, hint=hint)
        return self._blocked[r]

    def fast_proves(self, r: float) -> bool:
        """Tell whether a combinatorial proof (all orientations or rotation-limited) holds."""
        got = self.cycle(r)
        if got is None:
            return False
        return got[0].proves(r, self.margin) or self.blocked(r) is not None

    def _cycle_result(self, r: float) -> _Certified | None:
        got = self.cycle(r)
        if got is None:
            return None
        proof, err = got
        what = ("the object" if err == 0.0 else
                f"a convex piece inside the object (Hausdorff error {err:.2g} m)")
        if not proof.proves(r, self.margin):
            blk = self.blocked(r)
            if blk is None:
                return None
            return _Certified(
                verdict=Verdict.CAGED, band=2.0 * self.margin, slabs=0,
                approximation=(f"rotation-limited combinatorial proof on {what}: the robots' "
                               f"ring encloses the start while consecutive C-obstacles "
                               f"overlap for every orientation in [{blk.alpha:.4g}, "
                               f"{blk.beta:.4g}] rad (certified on a 0.5 degree grid with the "
                               f"Lipschitz bound), and at both ends inscribed C-obstacles "
                               f"cover the ring's interior, so rotation is blocked; numeric "
                               f"margin {self.margin:.1e} m"))
        return _Certified(
            verdict=Verdict.CAGED, band=2.0 * self.margin, slabs=0,
            approximation=(f"combinatorial proof on {what}: a closed walk of robots, each "
                           f"consecutive pair closer than the piece's least width "
                           f"{proof.min_width:.4g} m + 2r, winds around the start (bottleneck "
                           f"{proof.gap:.4g} m); no discretisation, numeric margin "
                           f"{self.margin:.1e} m"))

    # slab engine ------------------------------------------------------------------
    def approximation(self, kind: str) -> Approximation | None:
        """Inner or outer simplified polygon for large polygons (cached).

        ``kind`` is ``"inner"`` / ``"outer"`` (errors ``band / 4`` / ``band / 2``), or
        ``"inner-fine"`` / ``"outer-fine"``: errors of ``fine_error`` times the object's
        size, for the many nearly collinear vertices of a tessellated mesh's section.
        """
        if kind not in self._approx:
            lim = CERTIFIER_TOL.simplify_vertices
            make = inner_polygon if kind.startswith("inner") else outer_polygon
            if kind.endswith("fine"):
                err = min(self.band / 4.0, CERTIFIER_TOL.fine_error * max(1.0, self.shape.rho))
            else:
                err = self.band / (4.0 if kind == "inner" else 2.0)
            self._approx[kind] = make(self.shape, err, lim)  # type: ignore[arg-type]
        return self._approx[kind]

    def _kinds(self) -> tuple[str, str] | None:
        """Return the approximations that certify this scene, or None for the polygon itself.

        ``("outer", "inner")`` above ``exact_vertices``, the fine pair where it pays.
        """
        if not (isinstance(self.shape, Polygon) and self.approximate):
            return None
        n = len(self.shape.vertices)
        if n > CERTIFIER_TOL.exact_vertices:
            return "outer", "inner"
        if n <= CERTIFIER_TOL.fine_vertices:
            return None
        # a fine pair only where it at least halves the vertices of both sides
        for kind in ("inner-fine", "outer-fine"):
            got = self.approximation(kind)
            if got is None or 2 * len(got.shape.vertices) > n:  # type: ignore[attr-defined]
                return None
        return "outer-fine", "inner-fine"

    def _engine(self, shape: Shape, r: float, g_user: float, find_escape: bool, tight: bool,
                partition: list | None, max_slabs: int | None = None,
                hint: frozenset | None = None) -> tuple[EngineOutcome, Frame, Engine]:
        centred, frame = internal_frame(shape, self.robots)
        c_int = frame.robots_in(self.robots)
        p_int = frame.pose_in(self.pose)
        g_int = float(clearance_of(centred, c_int, r, np.array([p_int]))[0])
        eng = Engine(centred, c_int, r, p_int, self.band, max_slabs or self.max_slabs,
                      g0=min(g_user, g_int), extra_reach=2.0 * float(np.hypot(*frame.c)))
        return eng.run(find_escape, tight=tight, slabs=partition, hint=hint), frame, eng

    def _escape_path(self, shape: Shape, r: float, out: EngineOutcome, frame: Frame,
                     eng: Engine) -> tuple[np.ndarray, PathCheck, str] | None:
        """Convert the engine's path to the user frame and re-check it there.

        Falls back to the internal-frame check of the same motion if that re-check fails.
        """
        assert out.path is not None and out.check is not None
        user = _to_user_path(out.path, frame, eng.kappa)
        user[0] = self.pose
        check = verify_path(shape, self.robots, r, user)
        if check.ok:
            return user, check, ""
        return user, out.check, ("; the user-frame linear re-check failed, the path is "
                                 "certified as interpolated about the centroid")

    def certify(self, r: float, *, find_escape: bool = True, tight: bool = False,
                partition: list | None = None, use_cycle: bool = True,
                g_user: float | None = None, max_slabs: int | None = None,
                hint: frozenset | None = None) -> _Certified:
        """Certify the scene with robot radius ``r`` (m); ``g_user``: start clearance (m).

        ``max_slabs`` overrides the scene's slab budget for this certification; ``hint``
        (the ``witness`` of an earlier result) says which slabs to build first.
        """
        if g_user is None:
            g_user = float(clearance_of(self.shape, self.robots, r, np.array([self.pose]))[0])
        check_start(g_user, self.margin)
        if use_cycle:
            fast = self._cycle_result(r)
            if fast is not None:
                return fast
        kinds = self._kinds()
        if kinds is None:
            out, frame, eng = self._engine(self.shape, r, g_user, find_escape, tight, partition,
                                           max_slabs, hint)
            return self._from_engine(self.shape, None, r, out, frame, eng, find_escape)
        notes = []
        budget = False
        if find_escape:
            outer = self.approximation(kinds[0])
            if outer is not None:
                g_o = float(clearance_of(outer.shape, self.robots, r, np.array([self.pose]))[0])
                if g_o > 0:
                    out, frame, eng = self._engine(outer.shape, r, g_o, True, False, None,
                                                   max_slabs)
                    res = self._from_engine(outer.shape, outer, r, out, frame, eng, True)
                    if res.verdict == Verdict.ESCAPES:
                        return res
                    notes.append(f"outer: {res.verdict.value}")
                    budget = res.budget
        inner = self.approximation(kinds[1])
        if inner is None:
            return _Certified(Verdict.UNCERTAIN, math.inf, 0,
                              "polygon too large for the exact engine and no certified inner "
                              "approximation was found; " + "; ".join(notes))
        out, frame, eng = self._engine(inner.shape, r, g_user, False, tight, partition,
                                       max_slabs, hint)
        res = self._from_engine(inner.shape, inner, r, out, frame, eng, False)
        if notes and res.verdict != Verdict.CAGED:
            return _Certified(res.verdict, res.band, res.slabs,
                              res.approximation + "; " + "; ".join(notes),
                              budget=budget or res.budget, near=res.near)
        return res

    def _from_engine(self, shape: Shape, approx: Approximation | None, r: float,
                     out: EngineOutcome, frame: Frame, eng: Engine,
                     find_escape: bool) -> _Certified:
        n = len(out.slabs)
        what = "" if approx is None else approx.describe() + "; "
        if eng.rotation_free:
            text = (f"{what}disk object: rotation-free, C-obstacles are disks of radius R + r; "
                    f"arcs polygonised with error <= {eng.arc_error(0):.1e} m (inscribed for the "
                    f"caging proof, circumscribed for the escape certificate)")
        else:
            levels = sorted({k[0] for k in out.slabs})
            deltas = [eng.delta(lv) for lv in levels]
            errs = [eng.arc_error(lv) for lv in levels]
            text = (f"{what}theta slabs: {n} (delta {min(deltas):.3g}-{max(deltas):.3g} m, "
                    f"widths {eng.width(levels[-1]):.3g}-{eng.width(levels[0]):.3g} rad); "
                    f"obstacle arcs polygonised with error {min(errs):.2g}-{max(errs):.2g} m "
                    f"(inscribed for the caging proof, circumscribed for the escape "
                    f"certificate)")
        band = out.band + (0.0 if approx is None else approx.error)
        if out.verdict == Verdict.ESCAPES:
            got = self._escape_path(shape, r, out, frame, eng)
            assert got is not None
            path, check, note = got
            text += (f"; escape path kept clearance >= {out.kappa_start:.2g} m at the start and "
                     f"{eng.kappa:.2g} m in the slabs, re-checked on {check.samples} exact "
                     f"samples (min clearance {check.min_clearance:.3g} m){note}")
            return _Certified(Verdict.ESCAPES, band, n, text, path, check, out.slabs,
                              out.witness)
        if out.verdict == Verdict.UNCERTAIN:
            text += f"; stopped: {out.stopped.value if out.stopped else 'unknown'}"
            if find_escape and eng.g0 <= 8 * eng.margin:
                text += "; the start pose touches a robot, so no escape path can be certified"
        return _Certified(out.verdict, band, n, text, None, None, out.slabs, out.witness,
                          budget=out.stopped == Stop.BUDGET, near=out.stopped == Stop.PATH)


def check_cage(shape: Any, robots: Any, robot_radius: float,  # noqa: PLR0913
               pose: Any = (0.0, 0.0, 0.0), *, band: float = 0.01,
               max_slabs: int = 2048, find_escape: bool = True,
               tight: bool = False, combinatorial: bool = True,
               approximate: bool = True) -> CageResult:
    """Certified caging test of an object among fixed disk robots in ``R^2 x S^1``.

    Parameters
    ----------
    shape : Polygon or Disk or str
        The object in the user's object frame (a string is parsed with
        `parse_shape`). Any simple polygon, convex or not, or a disk
        (possibly off-centre).
    robots : array_like, shape (k, 2)
        Robot centres (m, user frame), k >= 1, pairwise at least ``2 r`` apart.
    robot_radius : float
        Robot radius r >= 0 (m); r = 0 means point robots.
    pose : (x, y, theta)
        Start pose of the object (m, m, rad): rotation about the object-frame origin, then
        translation.
    band : float
        Target resolution (m): theta slabs are refined until a verdict is proven or the
        margin ``delta + arc error`` of every reachable slab is <= ``band``. Also sets the
        clearance ``band / 4`` kept by escape paths; arcs are polygonised with error
        ``min(max(delta / 8, 1e-4), band / 4)``.
    max_slabs : int
        Budget of theta slabs; beyond it the verdict stays ``uncertain``.
    find_escape : bool
        Also search for a certified escape path (otherwise the verdict is ``caged`` or
        ``uncertain``).
    tight : bool
        After proving ``caged``, keep refining the slabs the proof uses until its ``band``
        is <= ``band`` (or ``max_slabs``). By default a proof found with coarse slabs is
        returned as is: it holds with the larger margin it reports.
    combinatorial : bool
        Try the combinatorial winding-cycle proof first (exact, no discretisation; see
        Notes). Off: only the slab engine.
    approximate : bool
        Certify polygons with more than ``CERTIFIER_TOL.exact_vertices`` vertices on
        certified simplifications (inner for ``caged``, outer for ``escapes``). Off: the
        slab engine runs on the full polygon.

    Returns
    -------
    CageResult

    Raises
    ------
    InvalidShapeError, InvalidInputError, InvalidParameterError
        Bad shape, robots not (N, 2) or non-finite, negative radius, bad band.
    CollisionError
        The start pose overlaps a robot (clearance < -1e-9 m, scaled), or two robots
        overlap each other (centres closer than ``2 r``, or identical).
    LimitExceededError
        Too many vertices or robots, a scene larger than ``max_scene_size`` or a band too
        small for it (the limits of `CertifierTolerances`).

    Notes
    -----
    **Order of the methods.** (1) The combinatorial proof of `robocage.cspace._cycle`
    on a convex piece ``K`` inside the object (the object itself if convex; otherwise an
    eroded convex hull whose containment GEOS confirmed): robots whose distance is below
    ``w_min(K) + 2r`` block ``K`` at every orientation, and a closed walk of such pairs that
    winds around the start proves ``caged`` (full proof in that module). (2) Otherwise the
    slab engine below, on the object itself, or for a polygon with more than
    ``exact_vertices`` vertices on a simplified outer approximation (an escape of a superset
    is an escape of the object; the path is re-checked on the superset, whose clearance is a
    lower bound) and then a simplified inner one (a cage of a subset is a cage of the
    object). The ``approximation`` field names what was used and its error, which is added
    to ``band``.

    **C-obstacles.** ``CO_i(theta) = {p : dist(c_i, p + Rot(theta) O) < r}``. Cut ``S^1`` into
    closed slabs ``I_j`` of width ``D_j`` and midpoint ``m_j``. For theta in ``I_j`` every
    object point ``o`` satisfies ``|Rot(theta) o - Rot(m_j) o| <= 2 rho sin(D_j / 4) =
    delta_j`` (chord of an arc of at most ``D_j / 2``; ``rho`` = ``shape.rho``). Hence, with
    ``X (+) B_s`` meaning erosion by ``-s`` when ``s < 0``:

    * ``A_ij = c_i - Rot(m_j) (O (+) B_{r - delta_j - mu})`` lies in ``CO_i(theta)`` for every
      theta in ``I_j`` (if ``s = r - delta - mu >= 0``: a point ``o`` at distance ``<= s`` gives
      ``|p + Rot(theta) o - c_i| <= s + delta < r``; if ``s < 0``: the ball of radius ``-s``
      around the point ``o'`` lies in ``O`` and ``Rot(m_j - theta) o'`` is within ``delta`` of
      ``o'``, so ``O`` has a point within ``r - mu`` of it). Polygons are inscribed
      (`dilate` with ``inscribed=True``); ``mu`` = numeric margin.
    * ``B_ij = c_i - Rot(m_j) (O (+) B_{r + delta_j + kappa + mu})`` (circumscribed) contains
      every ``CO_i(theta)``, theta in ``I_j``, with room ``kappa``.

    ``G_j = box - union_i A_ij`` contains the free slice at every theta in ``I_j``;
    ``H_j = box - union_i B_ij`` is free, with clearance >= ``kappa``, at every theta in
    ``I_j``. The box contains all obstacles; its component touching the box corner is the
    unbounded one. A disk object needs no slabs (``delta = 0``).

    **Proof of ``caged``.** Nodes are ``(j, component of G_j)``; ``(j, a)`` and ``(j+1, b)``
    (cyclically) are joined when the closed components intersect (touching counts). The
    start nodes are the components containing ``p0`` in every slab containing ``theta0``.
    ``caged`` is returned iff no node reachable from a start node is the unbounded
    component. Let ``W`` be the union of ``a x I_j`` over reachable nodes. For a continuous
    free path ``gamma: [0, 1] -> R^2 x S^1`` from the start pose, the set ``T`` of ``t``
    with ``gamma([0, t])`` in ``W`` is open (components of ``G_j`` are open sets, the slabs
    containing ``theta(t)`` cover a neighbourhood of it, and at a slab boundary the
    position lies in a component of both slabs, which are then joined, hence both
    reachable) and closed (a limit of positions in a reachable component of a slab lies in
    a component of that closed slab's ``G_j`` which, being open, contains the tail of the
    sequence). So ``T = [0, 1]``: the free component of the start is inside ``W``, which is
    bounded. Slabs not reachable need no refinement; the reported ``band`` is the largest
    ``delta + arc error`` of the slabs the proof used (reachable ones and their neighbours).
    The argument holds for any partition of ``S^1`` into closed slabs, so slabs of different
    widths may be mixed (adaptive refinement).

    **Certificate of ``escapes``.** The same graph on the certainly-free ``H_j`` (joined
    when the intersection has positive area), starting from the component of ``p0`` in a
    certainly-free slice at ``theta0`` exactly (clearance ``min(kappa, g0 / 2)``), reaching
    the unbounded component. The path translates inside a component at fixed theta (a
    polyline through a constrained Delaunay triangulation), crosses to the next slab at a
    point of both components by rotating in place to the common slab boundary, and ends at
    a pose beyond ``R_c + rho + r`` from the mean robot position, from which translating
    radially outward is free. The whole path is then re-checked by `verify_path`
    (exact clearance, Lipschitz-dense samples); only if that passes is the verdict
    ``escapes``.

    **Otherwise** slabs reachable in the ``G`` graph are halved (those on one witness path
    to the unbounded component first) until a verdict is proven, their margin is <=
    ``band``, or ``max_slabs`` is hit: ``uncertain``.

    All sets are computed in an internal frame: the object rotates about its area
    centroid (the smallest ``rho``) and positions are relative to the mean robot position
    (GEOS rounding then scales with the size of the scene rather than its offset). This is
    a rigid change of coordinates, so verdicts carry over exactly; the escape path is
    converted back to the user's frame (rotations subdivided) and re-checked there by
    `verify_path` before it is returned.

    A start pose that touches a robot (clearance below a few ``1e-9`` m) can be proven
    ``caged`` but not certified to escape (the Lipschitz re-check needs positive clearance),
    so such a scene is at best ``uncertain``; the approximation string says so.
    """
    t_start = time.perf_counter()
    shp, c, r, p, b, ms = validated(shape, robots, robot_radius, pose, band, max_slabs, N_SLABS0)
    scene = _Scene(shp, c, p, b, ms, combinatorial=bool(combinatorial),
                   approximate=bool(approximate))
    g0 = float(clearance_of(shp, c, r, np.array([p]))[0])
    got = scene.certify(r, find_escape=bool(find_escape), tight=bool(tight), g_user=g0)
    return CageResult(
        verdict=got.verdict,
        band=float(got.band),
        escape_path=None if got.path is None else readonly(got.path),
        certify_seconds=time.perf_counter() - t_start,
        slabs=got.slabs,
        approximation=got.approximation,
        pose=p,
        robot_positions=c,
        robot_radius=r,
        shape=shp,
        requested_band=b,
        start_clearance=g0,
        path_check=got.check,
    )


def cage_tolerance(shape: Any, robots: Any, robot_radius: float,
                   pose: Any = (0.0, 0.0, 0.0), *, options: ToleranceOptions | None = None,
                   **overrides: Any) -> CageTolerance:
    """Tolerance ``eps*`` (m): largest robot displacement under which the cage holds.

    Sound test: the cage is certified by `check_cage` with every robot
    radius reduced by ``eps`` (a robot displaced by at most ``eps`` covers the shrunk disk
    around its planned position, so it blocks at least as much). Smaller robots only enlarge
    the free space, so the shrunk-radius cage is monotone in ``eps``; the function bisects
    ``eps`` and returns the largest ``eps`` whose check was *proven* ``caged``. The result is
    therefore never larger than the truth (of the shrunk-radius test).

    The search starts from the closed-form lower bound of the combinatorial proof
    (``(w_min + 2r - g*) / 2``, see `robocage.cspace._cycle`), which needs no slabs.
    Above it the slab engine first brackets ``eps*`` by doubling steps (from 8
    resolutions), as tolerances are usually a small fraction of the robot radius and the
    checks that are not proven, refined down to the band, are the expensive ones; the
    bracket is then bisected. Each slab check starts from the final slab partition of the
    last proven one (any partition is valid for the proof). When ``eps`` reaches ``r`` it
    is the cap of the sufficient test and reads ``>= r (cap of the test)``.

    Parameters
    ----------
    shape, robots, robot_radius, pose
        As for `check_cage`.
    options : ToleranceOptions, optional
        How the search runs (``resolution``, ``band``, ``max_slabs``, ``combinatorial``,
        ``slabs``, ``upper_escape``, ``require``, ``resolve``); default ``ToleranceOptions()``.
        With ``require``, the radii reduced by it are checked first (their proof also
        proves ``caged``); when not proven, the formation's own verdict is reported from
        a 128-slab check (see `ToleranceOptions`).
    **overrides
        Fields of `ToleranceOptions` as keywords (``resolution=2e-3``); each overrides
        the same field of ``options``. Any other keyword is an InvalidParameterError.

    Returns
    -------
    CageTolerance
        ``eps_star = 0`` (and ``verdict_at_zero`` != ``"caged"``) if the formation itself is
        not proven caged. ``eps_star`` is capped at ``robot_radius``
        (``eps_star_capped = True``) if even point robots cage the object.
    """
    t0 = time.perf_counter()
    opt = ToleranceOptions.merged(options, overrides)
    shp, c, r, p, b, ms = validated(shape, robots, robot_radius, pose, opt.band,
                                    opt.max_slabs, N_SLABS0)
    res = opt.resolution
    scene = _Scene(shp, c, p, b, ms, combinatorial=opt.combinatorial)
    need = opt.require if opt.require < r else 0.0
    checks = 1

    def result(eps: float, upper: float, upper_verdict: Verdict | None, *,
               capped: bool = False, path: np.ndarray | None = None) -> CageTolerance:
        """Return the result with ``v0`` and ``checks`` as they are now (late-bound)."""
        return CageTolerance(eps_star=eps, eps_star_resolution=upper - eps, upper=upper,
                             upper_verdict=upper_verdict, verdict_at_zero=v0,
                             eps_star_capped=capped, checks=checks,
                             certify_seconds=time.perf_counter() - t0, band=b,
                             robot_radius=r, escape_path=path)

    pre: _Certified | None = None
    if need > 0.0:
        # the requirement first: its proof also proves the cage at r (larger robots only
        # shrink the free space), so a formation that qualifies needs no other check
        pre = scene.certify(r - need, find_escape=False)
    if pre is not None and pre.verdict == Verdict.CAGED:
        first, v0 = pre, Verdict.CAGED
    else:
        # the formation's own verdict (for a formation that misses the requirement, only
        # reported, so first on a small budget)
        checks += 0 if pre is None else 1
        first = scene.certify(r, find_escape=opt.resolve or need == 0.0,
                              max_slabs=min(ms, _QUICK_SLABS) if need > 0.0 else None)
        v0 = first.verdict
        if (v0 == Verdict.UNCERTAIN and need > 0.0 and opt.resolve and ms > _QUICK_SLABS
                and first.budget and not first.near):
            # the small budget stopped it: resolve it with the full budget (a thin L's
            # escape needs ~370 slabs), so the caller learns why. Not when the check
            # stopped at the band (it would only repeat itself), nor when the caging run
            # already holds a path to infinity through slabs at the band: then the
            # formation is within the band of an escape, which more slabs rarely certify
            checks += 1
            full = scene.certify(r, find_escape=True, partition=first.partition,
                                 hint=first.witness or None)
            if full.verdict != Verdict.UNCERTAIN:
                first, v0 = full, full.verdict
    if v0 != Verdict.CAGED:
        return result(0.0, 0.0, v0, path=None if first.path is None else readonly(first.path))
    lo = 0.0
    cyc = scene.cycle(r)
    if cyc is not None and cyc[0].proves(r, scene.margin):
        lo = cyc[0].max_shrink(r, scene.margin)
        if lo >= r:  # even point robots: the cap of the sufficient test
            checks += 1
            return result(r, r, None, capped=True)
    if pre is not None and pre.verdict != Verdict.CAGED and lo < need:
        # caged, but not proven with the radii reduced by require: stop there
        return result(lo, need, pre.verdict)
    partition = first.partition
    hi = r
    upper_verdict: Verdict | None = None

    # where to look for an escape route first: the path of the last check that failed,
    # else the last one a refinement closed (see Engine.reach; it only orders the work)
    witness, failed = (pre.witness if pre is not None and pre.witness else first.witness), False

    def attempt(eps: float, escape: bool = False) -> _Certified:
        nonlocal checks, witness, failed
        checks += 1
        got = scene.certify(max(0.0, r - eps), find_escape=escape, partition=partition,
                            use_cycle=False, hint=witness)
        lost = got.verdict != Verdict.CAGED
        if got.witness and (lost or not failed):
            witness, failed = got.witness, failed or lost
        return got

    # phase 1: the combinatorial proofs alone (cheap), bisected to the resolution
    if cyc is not None and scene.fast_proves(r):
        fhi = r
        while fhi - lo > res:
            mid = 0.5 * (lo + fhi)
            checks += 1
            if scene.fast_proves(r - mid):
                lo = mid
            else:
                fhi = mid
        hi = fhi if fhi < r else r
    # phase 2: the slab engine above the combinatorial bound, where it can prove more
    use_slabs = opt.slabs or lo == 0.0 or (pre is not None and pre.slabs > 0)
    if not use_slabs:
        upper_verdict = Verdict.UNCERTAIN
    if pre is not None and pre.verdict == Verdict.CAGED and lo < need:  # proven above
        lo = need
        if hi <= need:  # the combinatorial proofs' failure is no limit of the slabs
            hi = r
    if use_slabs and hi < r:
        got = attempt(hi)
        if got.verdict == Verdict.CAGED:
            lo, partition, hi = hi, got.partition or partition, r
        else:
            upper_verdict = got.verdict
    step = max(lo, 8.0 * res)
    while use_slabs and hi == r and lo + step < r:
        # bracket by doubling steps from the proven bound
        got = attempt(lo + step)
        if got.verdict == Verdict.CAGED:
            lo, partition = lo + step, got.partition or partition
            step *= 2.0
        else:
            hi, upper_verdict = lo + step, got.verdict
    while use_slabs and hi - lo > res:
        mid = 0.5 * (lo + hi)
        got = attempt(mid)
        if got.verdict == Verdict.CAGED:
            lo, partition = mid, got.partition or partition
        else:
            hi, upper_verdict = mid, got.verdict
    if hi == r and lo < r:
        got = attempt(r) if use_slabs or not scene.fast_proves(0.0) else _Certified(
            Verdict.CAGED, 0.0, 0, "")
        if got.verdict == Verdict.CAGED:
            lo = r
        else:
            upper_verdict = got.verdict
    if lo >= r:
        return result(r, r, None, capped=True)
    if opt.upper_escape and upper_verdict != Verdict.ESCAPES:
        # a proven escape at the upper end says the shrunk-radius cage really fails there
        got = attempt(hi, escape=True)
        upper_verdict = Verdict.UNCERTAIN if got.verdict == Verdict.CAGED else got.verdict
    return result(lo, hi, upper_verdict)


def _to_user_path(path: np.ndarray, frame: Frame, kappa: float) -> np.ndarray:
    """Convert internal poses to user poses, subdividing rotations.

    The user's linear interpolation then stays within about ``kappa / 8`` of the certified
    motion.
    """
    cn = float(np.hypot(*frame.c))
    pts = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=False):
        dth = abs(float(b[2] - a[2]))
        m = 1 if cn == 0 or dth == 0 else int(math.ceil(dth * math.sqrt(cn / max(kappa, 1e-12))))
        m = min(m, 4096)
        t = np.linspace(0.0, 1.0, m + 1)[1:, None]
        pts.extend(a + t * (b - a))
    return frame.poses_out(np.array(pts))
