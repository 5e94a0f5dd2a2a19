"""Formations inside a multi-piece object: robots between the legs (beyond the paper).

The paper's method places robots on the one boundary of ``O+``. Around a table's legs that
boundary is an envelope whose bridges span the gaps, and robots spaced along it let a leg
slip between them unless there are many. A table is held from *inside* with one robot per
leg: each robot stands under the top against the inner side of its leg, so no leg can move
towards the centre without hitting its robot, and the legs cannot all move away from it
together. `inside_formation` proposes that formation; the planner certifies it on the
pieces like any other candidate (the proposal itself proves nothing).
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np

from ..errors import CollisionError
from ..robustness import difference_body, scatter, translational_robustness
from ..shapes import MultiPiece, Shape
from .certify import certify_positions
from .records import CandidateTrial, KTrial, Plan

__all__: list[str] = []


class InsideFormation(NamedTuple):
    """One robot inside each piece's side that faces the object's centroid (object frame)."""

    contacts: np.ndarray  # (k, 2) points of O+'s boundary (m), in angular order
    normals: np.ndarray  # (k, 2) outward normals of O+ at the contacts (towards the centre)
    positions: np.ndarray  # (k, 2) robot centres after fine tuning (m)
    e_t: float  # translational breaking robustness of the contacts (m)
    scatter: float  # mean * variance of the adjacent distances (m^3)


def inside_formation(shape: MultiPiece, robot_radius: float, push: float) -> InsideFormation | None:
    """Propose one robot per piece at the piece's point nearest the centroid, or None.

    Parameters
    ----------
    shape : MultiPiece
        The pieces, centroid at the origin (the planner's canonical frame).
    robot_radius : float
        r (m).
    push : float
        Fine tuning (m): each robot moves this far along its normal, off its piece.

    Returns
    -------
    InsideFormation or None
        None when fewer than 3 pieces, the centroid lies in a piece, or the robots would
        overlap each other or another piece.
    """
    r = float(robot_radius)
    if len(shape.pieces) < 3:
        return None
    o = np.zeros((1, 2))
    contacts, normals = [], []
    for p in shape.pieces:
        if bool(p.contains(o)[0]):
            return None
        q = p.nearest_boundary_point(o)[0]
        d = -q
        n = float(math.hypot(*d))
        if n <= 0.0:
            return None
        u = d / n
        contacts.append(q + r * u)
        normals.append(u)
    c = np.array(contacts)
    nrm = np.array(normals)
    order = np.argsort(np.arctan2(c[:, 1], c[:, 0]), kind="stable")
    c, nrm = c[order], nrm[order]
    pos = c + push * nrm
    if np.min(shape.signed_distance(pos)) < r:
        return None
    gap = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    gap[np.arange(len(pos)), np.arange(len(pos))] = np.inf
    if float(gap.min()) < 2.0 * r:
        return None
    body = difference_body(shape, r)
    return InsideFormation(c, nrm, pos, translational_robustness(shape, r, c, body), scatter(c))


def try_inside(target: MultiPiece, r: float, beta: float, band: float,  # noqa: PLR0913
               resolution: float, require: float, ks: list,
               escapes: list) -> tuple[KTrial, InsideFormation] | None:
    """Certify one robot inside each piece (a table from under its top); None if n/a.

    ``beta * r`` (m) is the fine tuning off each piece; ``band``, ``resolution`` and
    ``require`` (m) those of the plan; ``escapes`` the plan's certified escape paths.
    """
    k = len(target.pieces)
    if k not in ks:
        return None
    t0 = time.perf_counter()
    form = inside_formation(target, r, beta * r)
    if form is None:
        return None
    try:
        cert = certify_positions(target, form.positions, r, band, resolution, require,
                        escapes)
    except CollisionError:  # pragma: no cover - inside_formation keeps the robots clear
        return None
    ok = cert.verdict == "caged" and cert.eps_star is not None and cert.eps_star >= require
    ct = CandidateTrial(indices=tuple(range(k)), e_t=form.e_t, scatter=form.scatter,
                        verdict=cert.verdict, eps_star=cert.eps_star,
                        eps_star_capped=cert.capped, accepted=ok,
                        certify_seconds=cert.seconds, state=cert.state, note=cert.note)
    how = (f"one robot inside each of the {k} pieces, on its side facing the centroid "
           "(beyond the paper's method)")
    reason = (f"accepted: {how}, certified caged with eps* {cert.eps_star:.4f} m >= require "
              f"{require:g} m" if ok else
              f"rejected: {how}, {cert.verdict}" + (f" with eps* {cert.eps_star:.4f} m"
                                                     if cert.eps_star is not None else ""))
    kt = KTrial(robot_count=k, immobilizing=False, tau_max=None, tau=None, t_tau_size=0,
                candidates=(ct,), accepted=ok, paper_rule=False, reason=reason,
                search_seconds=time.perf_counter() - t0 - cert.seconds,
                certify_seconds=cert.seconds, samples=None, sampling="inside")
    return kt, form


def make_inside_plan(user: Shape, frame: Any, kt: KTrial, form: InsideFormation,  # noqa: PLR0913
                     tried: list, params: dict, t_start: float) -> Plan:
    """Build the plan of an accepted inside formation (``frame`` maps canonical to user points)."""
    ct = kt.candidates[0]

    def ro(x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        x.setflags(write=False)
        return x

    return Plan(shape=user, robot_radius=float(params["robot_radius"]),
                robot_count=kt.robot_count, indices=tuple(range(kt.robot_count)),
                contact_points=ro(frame.points(form.contacts)),
                robot_positions=ro(frame.points(form.positions)),
                normals=ro(frame.vectors(form.normals)),
                e_t=float(form.e_t), tau_max=float(form.e_t), tau=float(form.e_t),
                scatter=float(form.scatter), verdict=ct.verdict, eps_star=ct.eps_star,
                eps_star_capped=ct.eps_star_capped, accepted=True, t_tau_size=1,
                tried=tuple(tried), params=params, plan_seconds=time.perf_counter() - t_start,
                search_seconds=float(sum(t.search_seconds for t in tried)),
                certify_seconds=float(sum(t.certify_seconds for t in tried)))
