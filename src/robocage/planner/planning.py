"""The planner: the least robot count whose certified formation meets the requirement.

Every position that comes out is in the user's object frame. Internally the shape is
planned in a canonical frame (centroid at the origin, first longest edge along +x,
coordinates rounded to `PlannerTolerances.canonical_grid`), so that a rigidly moved
polygon gets the rigidly moved plan: the samples, the tables, every tie and the
certification are then the same numbers in both frames.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .._deprecation import deprecated
from ..config import GEOMETRY_TOL, PAPER, PLANNER_TOL
from ..errors import (
    CollisionError,
    InvalidParameterError,
    InvalidShapeError,
    LimitExceededError,
    NotCageableError,
    SearchBudgetError,
)
from ..immobilization import ANGLE_TOL
from ..limits import check_limit
from ..shapes import Disk, MultiPiece, Polygon, Shape, check_nonnegative
from .certify import CertResult, certify_positions
from .inside import InsideFormation, make_inside_plan, try_inside
from .options import MAX_INPUT_VERTICES, MAX_NONCONVEX_VERTICES, MAX_VERTICES, PlanOptions
from .records import CandidateTrial, CertState, KTrial, Plan
from .runs import MAX_SCANS, TIE_RULE, FormationSearch
from .search import fast_search
from .span_search import SPAN_MAX_SCANS
from .symmetry import congruent, symmetries
from .tables import SearchTables, build_tables

__all__ = ["MAX_INPUT_VERTICES", "MAX_NONCONVEX_VERTICES", "MAX_VERTICES", "PlanOptions", "plan"]

#: First error (m, per metre of object radius, at least 1 m) asked of a certified outer
#: approximation of a polygon over the vertex limits (``PlanOptions.simplify``):
#: the reported Hausdorff bound is 2.5x this, about 1 mm; it doubles (up to 8x) while
#: the approximation has more vertices than the exact limit.
_SIMPLIFY_ERROR = 4e-4


class _Frame(NamedTuple):
    """The canonical frame: ``user = canonical @ rot + offset`` (points (M, 2))."""

    shape: Shape
    rot: np.ndarray
    offset: np.ndarray

    def points(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float) @ self.rot + self.offset

    def vectors(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float) @ self.rot


def canonical_frame(shape: Shape) -> _Frame:
    """Return the shape in its canonical frame and the map back to the user's frame.

    A polygon is translated so that its centroid is the origin and rotated so that its
    first longest edge (in vertex order, lengths equal within a relative
    ``PLANNER_TOL.edge_tie``) points along +x; the coordinates are then rounded to
    ``PLANNER_TOL.canonical_grid`` (m) so that the same polygon given in two frames has
    bit-identical canonical vertices. A disk is moved to the origin.
    """
    c = np.array(shape.centroid, dtype=float)
    if isinstance(shape, Disk):
        return _Frame(shape.centred(), np.eye(2), c)
    if isinstance(shape, MultiPiece):  # the first longest edge over the pieces, in order
        rings = [np.asarray(p.vertices, dtype=float) - c for p in shape.pieces]
        e = np.vstack([np.roll(v, -1, axis=0) - v for v in rings])
    else:
        assert isinstance(shape, Polygon)
        rings = [np.asarray(shape.vertices, dtype=float) - c]
        e = np.roll(rings[0], -1, axis=0) - rings[0]
    ln = np.hypot(e[:, 0], e[:, 1])
    i = int(np.flatnonzero(ln >= ln.max() * (1.0 - PLANNER_TOL.edge_tie))[0])
    phi = math.atan2(e[i, 1], e[i, 0])
    co, si = math.cos(phi), math.sin(phi)
    rot = np.array([[co, si], [-si, co]])  # row vectors: user = canonical @ rot
    g = PLANNER_TOL.canonical_grid
    meta: dict[str, Any] = {"name": shape.name, "height": shape.height, "solid": shape.solid,
                            "planar_mode": shape.planar_mode}
    make = MultiPiece if isinstance(shape, MultiPiece) else (lambda r, **m: Polygon(r[0], **m))
    for grid in (g, 0.0):
        try:  # rounding (or rotating) a polygon with a near-touching slit can break it
            q = [np.round((v @ rot.T) / grid) * grid if grid else v @ rot.T for v in rings]
            return _Frame(make(q, **meta), rot, c)
        except InvalidShapeError:
            continue
    # the shape itself (valid by construction), in the user's frame: no canonical frame for
    # this one (no symmetry is then found about the origin, which only costs time)
    return _Frame(shape, np.eye(2), np.zeros(2))


def _closest_pair(pos: np.ndarray) -> tuple[int, int, float]:
    """(i, j, distance) of the closest two rows of ``pos`` (k, 2)."""
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return int(min(i, j)), int(max(i, j)), float(d[i, j])


@dataclass(frozen=True, kw_only=True)
class _Choice:
    """A k's formation kept for the plan: the accepted one or the fallback."""

    trial: KTrial
    indices: tuple
    e_t: float
    scatter: float
    search: FormationSearch
    positions: np.ndarray
    cert: CandidateTrial
    tables: SearchTables


@dataclass(frozen=True, kw_only=True)
class _Options(PlanOptions):
    """A plan's `PlanOptions` (``beta`` resolved) with the robot radius ``r`` (m).

    ``certify_on``: the user's shape (canonical frame) when the plan is made on an
    approximation of it; the candidates are then certified on it.
    """

    beta: float  # resolved: never None here
    r: float
    certify_on: Shape | None = None


def plan(shape: Shape | str, robot_radius: float = PAPER.robot_radius, *,
         options: PlanOptions | None = None, **overrides: Any) -> Plan:
    """Plan a certified robust cage with the least number of robots.

    Parameters
    ----------
    shape : Polygon, Disk or str
        The planar caging shape (a string is parsed by `robocage.shapes.parse_shape`),
        in the user's object frame.
    robot_radius : float
        r (m), default 0.15.
    options : PlanOptions, optional
        The planner's tuning knobs (default ``PlanOptions()``: the paper's parameters).
    **overrides
        Fields of `PlanOptions` given as keywords (``plan(shape, r, robot_count=4)``);
        each overrides the same field of ``options``. ``robots=`` is a deprecated alias
        of ``robot_count=``.

    Returns
    -------
    Plan
        Robot positions pairwise at least 2 r apart, in the user's frame.
        ``params["options"]`` records the options used (``beta`` resolved), and
        ``params["planning_shape"]`` whether the search ran on the polygon itself or on
        a certified outer approximation (``simplify``).

    Raises
    ------
    InvalidParameterError
        A bad option value, or a keyword that is not an option (the message names it).
    NotCageableError
        No k up to ``max_robots`` qualifies (the message names the best found).
    LimitExceededError
        The shape needs more samples or has more vertices than the limits.
    """
    t_start = time.perf_counter()
    from ..shapes import parse_shape

    if "robots" in overrides:
        deprecated("plan(robots=)", "robot_count=")
        robots = overrides.pop("robots")
        if overrides.get("robot_count", robots) != robots:
            raise InvalidParameterError("give robot_count or robots, not both")
        overrides["robot_count"] = robots
    given = PlanOptions.merged(options, overrides)
    user = parse_shape(shape)
    r = check_nonnegative("robot radius", robot_radius)
    if r > 0.0:  # the limit of --robot-radius (0 = point robots)
        check_limit("robot_radius", r, "robot radius")
    b = given.beta
    if b is None:
        b = PAPER.beta_ball if getattr(user, "solid", "") == "ball" else PAPER.beta
    opt = _Options(**given.replace(beta=b).to_json(), r=r)
    a, robots, kmax = opt.alpha, opt.robot_count, opt.max_robots
    ks = [robots] if robots is not None else list(range(3, kmax + 1))
    vin = opt.max_input_vertices
    if isinstance(user, Polygon) and len(user.vertices) > vin:
        raise LimitExceededError(
            f"polygon has {len(user.vertices)} vertices, over the planner's input limit of "
            f"{vin} (max_input_vertices): simplify it first")
    frame = canonical_frame(user)
    # an approximation is made in the canonical frame, so that it moves with the polygon
    planned = _planning_shape(frame.shape, opt.max_vertices, opt.max_nonconvex_vertices,
                              opt.simplify)
    shp = planned.shape
    if planned.kind != "exact":
        opt = dataclasses.replace(opt, certify_on=frame.shape)
    tables = build_tables(shp, r, samples=opt.samples, max_samples=opt.max_samples)
    n_full = tables.n
    cache = {n_full: tables}
    # the pieces' own symmetries (candidates are certified on them), not the envelope's
    syms = symmetries(opt.certify_on if isinstance(opt.certify_on, MultiPiece) else shp)
    state = CertState.CERTIFIED if opt.certify else CertState.NOT_REQUESTED
    top_m = max(64, 16 * opt.candidates)
    tried: list[KTrial] = []
    chosen: _Choice | None = None
    fallback: _Choice | None = None
    n_start = n_full
    escapes: list[np.ndarray] = []  # certified escape paths of the candidates so far
    inside: tuple[KTrial, InsideFormation] | None = None
    pieces = opt.certify_on if isinstance(opt.certify_on, MultiPiece) else None
    fallback_box: list = [None]  # the first k's best candidate, kept if no k qualifies
    state_box = [state]
    for k in ks:
        chosen = _search_and_certify(k, shp, r, a, top_m, cache, n_start, syms, opt, escapes,
                                     tried, n_full, b, fallback_box, state_box)
        fallback, state = fallback_box[0], state_box[0]
        if tried[-1].samples is not None:
            n_start = min(n_start, tried[-1].samples)  # larger k only get harder
        if chosen is not None:
            break
        if pieces is not None and k == len(pieces.pieces) and state is CertState.CERTIFIED:
            got = try_inside(pieces, opt.r, opt.beta, opt.band, opt.resolution, opt.require,
                             ks, escapes)
            if got is not None:
                tried.append(got[0])
                if got[0].accepted:
                    inside = got
                    break
    final = chosen or fallback
    params = _params(opt, tried, tables, final.tables if final else tables, robots, kmax,
                     state, shp)
    params["planning_shape"] = ("the object itself" if planned.kind == "exact" else
                                planned.describe() + "; every candidate certified on the "
                                "object itself")
    if inside is not None:
        params["planning_shape"] = ("the pieces themselves: one robot inside each piece's "
                                    "side facing the centroid (beyond the paper's method, "
                                    "which found no certified formation of this count "
                                    "around the envelope)")
        params["formation"] = "inside"
        return make_inside_plan(user, frame, inside[0], inside[1], tried, params, t_start)
    if chosen is None:
        if robots is not None and fallback is not None:
            return _make_plan(user, frame, fallback, False, tried, params, t_start)
        raise NotCageableError(_not_cageable_message(shp, tried, opt.require, n_full))
    return _make_plan(user, frame, chosen, True, tried, params, t_start)


def _search_and_certify(k: int, shp: Shape, r: float, a: float, top_m: int,  # noqa: PLR0913
                        cache: dict, n_start: int, syms: list, opt: _Options, escapes: list,
                        tried: list, n_full: int, b: float, fallback_box: list,
                        state_box: list) -> _Choice | None:
    """Run the paper's search for ``k`` robots and certify its candidates.

    Appends the k's trial to ``tried``; updates the fallback (``fallback_box[0]``) and the
    certification state (``state_box[0]``); returns the accepted choice or None.
    """
    t_k = time.perf_counter()
    fs, tb, note = _search_k(shp, r, k, a, top_m, cache, n_start)
    if fs is None or tb is None:
        tried.append(_empty_trial(k, f"not searched: {note}", time.perf_counter() - t_k,
                                  None, note))
        return None
    if fs.tau_max is None:
        tried.append(_empty_trial(
            k, f"no feasible immobilizing formation of {k} samples (robots >= 2r apart)",
            time.perf_counter() - t_k, tb.n, note))
        return None
    trials, accepted, state_box[0] = _try_candidates(shp, syms, fs, tb, opt, state_box[0], escapes)
    kt = _k_trial(fs, tb, trials, accepted is not None, state_box[0], opt, note, n_full)
    tried.append(kt)
    if fallback_box[0] is None and trials:
        first = trials[0]
        ii = np.array(first.indices)
        fallback_box[0] = _Choice(trial=kt, indices=first.indices, e_t=first.e_t,
                                  scatter=first.scatter, search=fs, tables=tb, cert=first,
                                  positions=tb.samples.points[ii]
                                  + b * fs.tau_max * tb.samples.normals[ii])
    if accepted is None:
        return None
    ct, pos = accepted
    return _Choice(trial=kt, indices=ct.indices, e_t=ct.e_t, scatter=ct.scatter,
                   search=fs, tables=tb, cert=ct, positions=pos)


def _planning_shape(user: Shape, vmax: int, vnc: int, simplify: bool):
    """Choose the shape the search runs on: ``user``, or a certified outer approximation.

    Returns an `robocage.cspace._approx.Approximation` (``kind`` "exact" for
    ``user`` itself). Raises LimitExceededError naming the limit when the polygon is over
    it and cannot (or may not) be simplified under it.
    """
    from ..cspace._approx import Approximation, outer_polygon

    if isinstance(user, MultiPiece):
        # formations are searched around an envelope of the pieces (the paper's method
        # needs one boundary) and certified on the pieces themselves
        env, rad = user.envelope()
        inner = _planning_shape(env, vmax, vnc, simplify)
        return Approximation(inner.shape, "envelope", rad)
    if not isinstance(user, Polygon):
        return Approximation(user, "exact", 0.0)
    nv = len(user.vertices)
    convex = user.is_convex
    lim, name = (vmax, "max_vertices") if convex else (min(vmax, vnc),
                                                         "max_nonconvex_vertices")
    if nv <= lim:
        return Approximation(user, "exact", 0.0)
    what = "polygon" if convex else "non-convex polygon"
    if not simplify:
        raise LimitExceededError(
            f"{what} has {nv} vertices, over the planner's limit of {lim} ({name}): "
            "simplify it first, or plan with simplify=True")
    err = _SIMPLIFY_ERROR * max(1.0, float(user.rho))
    # at most the non-convex limit: the approximation of a convex polygon need not be
    # convex (the buffer is simplified)
    got = outer_polygon(user, err, max(1, min(vmax, vnc) // 4))
    out = got.shape if got is not None else None
    if not isinstance(out, Polygon) or len(out.vertices) > lim or (
            not out.is_convex and len(out.vertices) > min(vmax, vnc)):
        raise LimitExceededError(
            f"{what} has {nv} vertices, over the planner's limit of {lim} ({name}), and "
            f"no certified outer approximation within {8 * 2.5 * err:.3g} m has fewer: "
            "simplify it first")
    keep = Polygon(out.vertices, name=user.name, height=user.height, solid=user.solid,
                   planar_mode=user.planar_mode)
    assert got is not None
    return dataclasses.replace(got, shape=keep)


def _empty_trial(k: int, reason: str, secs: float, samples: int | None,
                 note: str) -> KTrial:
    return KTrial(robot_count=k, immobilizing=False, tau_max=None, tau=None, t_tau_size=0,
                  candidates=(), accepted=False, paper_rule=False, reason=reason,
                  search_seconds=secs, certify_seconds=0.0, samples=samples, sampling=note)


def _rejected(idx: tuple, et: float, sc: float, state: CertState, note: str) -> CandidateTrial:
    """Record a candidate set aside before (or by) its certification, with the reason."""
    return CandidateTrial(indices=idx, e_t=et, scatter=sc, verdict="uncertain", eps_star=None,
                          accepted=False, certify_seconds=0.0, state=state, note=note)


def _try_candidates(shp: Shape, syms: list, fs: FormationSearch, tb: SearchTables,  # noqa: PLR0913
                    opt: _Options, state: CertState, escapes: list):
    """Certify the candidates of T_tau best first; stop at the first that qualifies.

    ``escapes`` collects the certified escape paths of the plan's candidates (all k),
    re-checked first on each new one (`certify_positions`).

    Returns (trials, (accepted trial, positions) or None, certification state).
    """
    bs = tb.samples
    spacing = bs.length / len(bs)
    assert fs.tau_max is not None
    paper_ok = fs.tau_max >= opt.require
    trials: list[CandidateTrial] = []
    done: list[np.ndarray] = []
    for idx, et, sc in fs.candidates:
        if len(trials) >= opt.candidates:
            break
        ii = np.array(idx)
        c = bs.points[ii]
        if any(congruent(shp, syms, d, c, 1.01 * spacing) for d in done):
            continue
        done.append(c)
        pos = c + opt.beta * fs.tau_max * bs.normals[ii]
        i, j, dmin = _closest_pair(pos)
        if dmin < tb.min_sep:
            trials.append(_rejected(idx, et, sc, state,
                                    f"infeasible after fine tuning: robots {i} and {j} are "
                                    f"{dmin:.4f} m apart < 2r = {tb.min_sep:.4f} m"))
            continue
        target = shp if opt.certify_on is None else opt.certify_on
        gap = float(np.min(target.signed_distance(pos))) - opt.r
        if gap < -GEOMETRY_TOL.length * max(1.0, target.rho):
            # this candidate is wrong, not the user's input: a sample off the grown
            # outline, or fine tuning that pushes a robot across a notch of the object
            why = ("a boundary sample off the grown outline"
                   if float(np.min(target.signed_distance(c))) - opt.r
                   < -GEOMETRY_TOL.length * max(1.0, target.rho) else
                   f"fine tuning by beta * tau_max = {opt.beta * fs.tau_max:.3g} m moves it "
                   "into another part of the object")
            trials.append(_rejected(idx, et, sc, state,
                                    f"rejected: a robot of this candidate overlaps the object "
                                    f"by {-gap:.3g} m ({why})"))
            continue
        if state is CertState.CERTIFIED:
            try:
                # the verdict of a formation that misses the requirement is only reported:
                # resolved (escape search, full budget) for the first candidate of each k
                # certified, whose escape path the others then re-check first
                first = all(t.certify_seconds == 0.0 for t in trials)
                cert = certify_positions(target, pos, opt.r, opt.band, opt.resolution, opt.require,
                                escapes, resolve=first)
            except CollisionError as exc:
                trials.append(_rejected(idx, et, sc, state, f"rejected by the certifier: {exc}"))
                continue
            state = cert.state
        else:
            why = ("robocage.cspace is not available" if state is CertState.UNAVAILABLE
                   else "certify=False")
            cert = CertResult("uncertain", None, False, f"not certified ({why})", 0.0, state)
        if state is CertState.CERTIFIED:
            ok = cert.verdict == "caged" and cert.eps_star is not None \
                and cert.eps_star >= opt.require
        else:
            ok = paper_ok
        ct = CandidateTrial(indices=idx, e_t=et, scatter=sc, verdict=cert.verdict,
                            eps_star=cert.eps_star, eps_star_capped=cert.capped,
                            accepted=ok, certify_seconds=cert.seconds, state=cert.state,
                            note=cert.note)
        trials.append(ct)
        if ok:
            return trials, (ct, pos), state
    return trials, None, state


def _k_trial(fs: FormationSearch, tb: SearchTables, trials: list, accepted: bool,
             state: CertState, opt: _Options, note: str, n_full: int) -> KTrial:
    assert fs.tau_max is not None
    k = fs.k
    where = "" if tb.n == n_full else f" on {tb.n} samples ({note})"
    if accepted and state is CertState.CERTIFIED:
        reason = (f"accepted: candidate {len(trials)} certified caged with eps* "
                  f"{trials[-1].eps_star:.4f} m >= require {opt.require:g} m{where}")
    elif accepted:
        reason = (f"accepted by the paper rule (not certified): tau_max {fs.tau_max:.4f} m "
                  f">= require {opt.require:g} m{where}")
    elif state is CertState.CERTIFIED:
        reason = (f"rejected: {len(trials)} candidate(s) not certified with eps* >= "
                  f"{opt.require:g} m ({_verdicts(trials)}){where}")
    else:
        reason = (f"rejected by the paper rule: tau_max {fs.tau_max:.4f} m < "
                  f"{opt.require:g} m{where}")
    return KTrial(robot_count=k, immobilizing=True, tau_max=fs.tau_max, tau=fs.tau,
                  t_tau_size=fs.count, candidates=tuple(trials), accepted=accepted,
                  paper_rule=bool(fs.tau_max >= opt.require), reason=reason,
                  search_seconds=fs.seconds,
                  certify_seconds=float(sum(t.certify_seconds for t in trials)),
                  t_tau_exact=fs.count_exact, samples=tb.n, sampling=note)


def _params(opt: _Options, tried: list, tables: SearchTables, final: SearchTables,
            robots: int | None, kmax: int, state: CertState, shp: Shape) -> dict:
    n_full = tables.n
    fbs = final.samples
    return {
        "robot_radius": opt.r, "require": opt.require, "alpha": opt.alpha, "beta": opt.beta,
        "samples": len(fbs), "spacing": fbs.length / len(fbs), "samples_default": n_full,
        "sampling": [f"k={t.robot_count}: " + (f"searched on {t.samples} samples"
                                               if t.samples is not None else "not searched")
                     + ("" if t.sampling == "default" else f" ({t.sampling})")
                     for t in tried],
        "robot_count": robots, "max_robots": kmax, "candidates": opt.candidates,
        "options": opt.to_json(),
        "band": opt.band, "resolution": opt.resolution,
        "certified": state is CertState.CERTIFIED, "certification": str(state),
        "angle_tol": ANGLE_TOL, "monotone_normals": tables.monotone,
        "feasibility": f"robot centres pairwise >= 2r = {tables.min_sep:g} m apart, after "
                       "fine tuning too",
        "search": "pair-decomposed DP + DFS" if tables.monotone
        else "DFS with span pruning of prefixes and positive-span test at the leaves "
             "(non-convex)",
        "search_budget": MAX_SCANS if tables.monotone else SPAN_MAX_SCANS,
        "depth": tables.body.approximation, "depth_error": tables.body.error,
        "samples_exact": fbs.exact, "tie_rule": TIE_RULE,
        "planar_mode": getattr(shp, "planar_mode", ""),
        "frame": "user (planned in the canonical frame: centroid at the origin, first "
                 "longest edge along +x)",
        "fine_tuning": f"positions = contacts + beta * tau_max * normals (beta {opt.beta:g})",
    }


def _make_plan(user: Shape, frame: _Frame, ch: _Choice, accepted: bool, tried: list,
               params: dict, t_start: float) -> Plan:
    ii = np.array(ch.indices)
    bs = ch.tables.samples
    fs = ch.search
    assert fs.tau_max is not None and fs.tau is not None

    def ro(x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        x.setflags(write=False)
        return x

    return Plan(shape=user, robot_radius=float(params["robot_radius"]),
                robot_count=len(ch.indices), indices=tuple(int(i) for i in ch.indices),
                contact_points=ro(frame.points(bs.points[ii])),
                robot_positions=ro(frame.points(ch.positions)),
                normals=ro(frame.vectors(bs.normals[ii])),
                e_t=float(ch.e_t), tau_max=float(fs.tau_max), tau=float(fs.tau),
                scatter=float(ch.scatter), verdict=ch.cert.verdict,
                eps_star=ch.cert.eps_star, eps_star_capped=ch.cert.eps_star_capped,
                accepted=bool(accepted), t_tau_size=int(fs.count), tried=tuple(tried),
                params=params, plan_seconds=time.perf_counter() - t_start,
                search_seconds=float(sum(t.search_seconds for t in tried)),
                certify_seconds=float(sum(t.certify_seconds for t in tried)))




#: Coarsest sampling the budget fallback goes down to.
_MIN_FALLBACK_SAMPLES = 64


def _search_k(shp: Shape, r: float, k: int, a: float, top_m: int, cache: dict,
              n_start: int):
    """fast_search for one k, halving the samples while the search exceeds its budget.

    The search starts at ``n_start`` samples (the default sampling, or the coarser one a
    smaller k fell back to: the work grows with k). Returns ``(FormationSearch or None,
    SearchTables or None, note)``; ``note`` is ``"default"`` or says which samplings
    exceeded the budget.
    """
    n = n_start
    failed: list[int] = []
    n_full = max(cache)
    start = ("" if n_start == n_full else
             f"started at {n_start} samples as a smaller k exceeded the budget on more")
    while True:
        tb = cache.get(n)
        if tb is None:
            tb = cache[n] = build_tables(shp, r, samples=n, max_samples=max(n, 3))
        try:
            fs = fast_search(tb, k, a, top_m=top_m)
        except SearchBudgetError:
            failed.append(n)
            nxt = n // 2
            if nxt < max(_MIN_FALLBACK_SAMPLES, 3 * k):
                return None, None, "; ".join(
                    x for x in (start, "budget exceeded on "
                                + ", ".join(map(str, failed)) + " samples") if x)
            n = nxt
            continue
        notes = [x for x in (start, "budget exceeded on " + ", ".join(map(str, failed))
                             + " samples" if failed else "") if x]
        return fs, tb, "; ".join(notes) if notes else "default"


def _verdicts(trials) -> str:
    """'escapes x3, uncertain x1' (best eps* when one is caged)."""
    if not trials:
        return "no candidate"
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.verdict] = counts.get(t.verdict, 0) + 1
    out = ", ".join(f"{v} x{c}" for v, c in counts.items())
    tols = [t.eps_star for t in trials if t.eps_star is not None]
    if tols:
        out += f", best eps* {max(tols):.4f} m"
    return out


def _not_cageable_message(shp: Shape, tried: list, req: float, n_full: int) -> str:
    """One line: the k tried and why each failed, then the best found."""
    name = shp.name or type(shp).__name__.lower()
    ks = sorted({t.robot_count for t in tried})
    krange = f"{ks[0]}" if len(ks) == 1 else f"{ks[0]}..{ks[-1]}"
    parts = []
    for t in tried:
        if t.sampling == "inside":
            parts.append(f"k={t.robot_count} inside the pieces: {_verdicts(t.candidates)}")
            continue
        if t.samples is None:
            parts.append(f"k={t.robot_count} not searched ({t.sampling})")
            continue
        on = "" if t.samples == n_full else f" on {t.samples} samples"
        if not t.immobilizing:
            parts.append(f"k={t.robot_count} no feasible immobilizing formation (robots >= 2r apart){on}")
        else:
            parts.append(f"k={t.robot_count} tau_max {_fmt_m(t.tau_max)}{on}: "
                         f"{_verdicts(t.candidates)}")
    searched = [t for t in tried if t.immobilizing and t.candidates]
    if not searched:
        best = "none (no k has a certified candidate)"
    else:
        bt = max(searched, key=lambda t: ((t.best_eps_star if t.best_eps_star is not None
                                           else -1.0),
                                          t.tau_max if t.tau_max is not None else -1.0))
        best = (f"k={bt.robot_count}, tau_max {_fmt_m(bt.tau_max)}, verdict {bt.candidates[0].verdict}, "
                f"eps* {_fmt_m(bt.best_eps_star)}")
    return (f"no formation of {krange} robots is certified caged with eps* >= {req:g} m for "
            f"{name} ({n_full} samples): {'; '.join(parts)}; best found: {best}")


def _fmt_m(x) -> str:
    return "n/a" if x is None else f"{x:.4f} m"


