"""The cage certified at poses sampled along a route: flat floor, slopes, turns, next to walls.

At each sampled object pose the formation's footprint is laid on the terrain patches it
overlaps (`robocage.world.World.terrain_patches`); where it lies on the flat floor or
a flat top, the object's planar caging shape is certified; on a slope, the *slope section*
of the tilted object (`robocage.terrain.slope_section`) at the object's heading
relative to the slope's ascent direction, placed where the formation holds it
(as `robocage.terrain.ridge_tolerance` places it). Where the footprint straddles several patches
(the foot or the crest of a slope: some robots on the slope, some not) the sample is marked
``transition`` and certified with a conservative bound (`robocage.transition.transition_section`):
the part of the object every robot is sure to block wherever the object may stand while caged
(its origin within its own reach of the robots' hull: an object clear of that hull could
translate away, so a bounded cage never lets it there), resting on the terrain, pitched
between the slopes it straddles, with each robot covering the heights ``r tan a .. h - r tan a``
above the terrain under each point it holds; the cage is certified for that bound with the
robot radius reduced by the bound's margin. Consecutive transition samples of one feature at
one heading share one bound (the union of their windows). Each class says its
``approximation``; ``method`` names it per sample.

**Walls never count as part of the cage**: the certificate is the robots' alone. The wall
clearance at each sample (the footprint's distance to the walls, obstacles and floor edge)
is reported beside it.

The caging test is invariant under rigid motions of the object and the robots together, so
the certificate of one terrain class (flat, or a slope at one relative heading) is the same
at every pose of that class: each class is certified once, at its first sample, and the
result is shared by its other samples (a test checks the invariance). On the flat floor and
on a slope at a constant relative heading this covers every pose between the samples too.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .._json import readonly
from ..config import PAPER
from .model import World
from .route import Footprint, footprint_at, sample_route

__all__ = ["RouteCertificate", "certify_route"]


@dataclass(frozen=True, eq=False)
class RouteCertificate:
    """eps* along a route (module docstring).

    Attributes
    ----------
    poses : ndarray, shape (N, 3)
        Sampled object poses (m, m, rad).
    eps_star : ndarray, shape (N,)
        Proven eps* (m) at each sample; 0 where the cage is not proven.
    terrain : tuple of str
        Per sample: ``flat``, ``up``/``down`` (a slope, with its angle) or ``transition``.
    wall_clearance : ndarray, shape (N,)
        Distance (m) from the footprint to the walls, obstacles and floor edge.
    eps_star_min : float
        The least eps* (m) along the route.
    eps_star_min_pose : tuple of float
        Where it occurs (the first such sample).
    eps_star_capped : bool
        Every class's eps* reached the robot radius (cap of the test).
    wall_clearance_min : float
        The least wall clearance (m) and ``wall_clearance_min_pose`` where.
    formation_error : float
        The formation error (m) the route was planned for; ``covered`` = eps* >= it everywhere.
    classes : tuple of dict
        The distinct terrain classes certified (``terrain``, ``slope``, ``heading`` relative to
        the slope, ``eps_star``, ``verdict``, ``approximation``).
    certify_seconds : float
    method : tuple of str
        Per sample, the approximation its eps* came from: ``flat section``, ``slope
        section`` or ``transition bound``.
    """

    poses: np.ndarray
    eps_star: np.ndarray
    terrain: tuple
    wall_clearance: np.ndarray
    eps_star_min: float
    eps_star_min_pose: tuple
    eps_star_capped: bool
    wall_clearance_min: float
    wall_clearance_min_pose: tuple
    formation_error: float
    classes: tuple
    certify_seconds: float
    method: tuple = ()

    @property
    def covered(self) -> bool:
        """Whether eps* >= the formation error at every sample."""
        return bool(self.eps_star_min >= self.formation_error)

    def to_json(self) -> dict:
        """Plain JSON."""
        return {"poses": self.poses.tolist(), "eps_star": self.eps_star.tolist(),
                "terrain": list(self.terrain), "wall_clearance": self.wall_clearance.tolist(),
                "eps_star_min": self.eps_star_min, "eps_star_min_pose": list(self.eps_star_min_pose),
                "eps_star_capped": self.eps_star_capped,
                "wall_clearance_min": self.wall_clearance_min,
                "wall_clearance_min_pose": list(self.wall_clearance_min_pose),
                "formation_error": self.formation_error, "covered": self.covered,
                "classes": list(self.classes), "certify_seconds": self.certify_seconds,
                "method": list(self.method)}


def _rotate(points: np.ndarray, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return points @ np.array([[c, s], [-s, c]])


def _slope_tolerance(shape: Any, robots: np.ndarray, r: float, slope: float, heading: float,
                     robot_height: float, resolution: float) -> tuple[float, bool]:
    """eps* of the formation around the object resting on a slope (terrain's certificate).

    The slope section (`robocage.terrain.slope_section`) at the object's heading
    relative to the slope, placed at the translation of the pose ``(0, 0, heading)`` with the
    largest robot clearance: the same placement as `robocage.terrain.ridge_tolerance`
    (`robocage.terrain.best_pose`). ``robots`` (k, 2) are around the object at that pose.
    """
    from ..cspace import cage_tolerance
    from ..errors import CollisionError
    from ..terrain import best_pose, slope_section

    sec = slope_section(shape, slope, robot_radius=r, robot_height=robot_height, heading=heading)
    best, best_c = best_pose(sec, robots, r, (0.0, 0.0, heading))
    if best_c <= 0:
        return 0.0, False
    try:
        tol = cage_tolerance(sec, robots, r, pose=tuple(float(v) for v in best), resolution=resolution)
    except CollisionError:
        return 0.0, False
    return float(tol.eps_star), bool(tol.eps_star_capped)


def certify_route(world: World, shape: Any, robot_positions: Any, robot_radius: float,  # noqa: PLR0913
                  route_poses: Any, footprint: Footprint, *, robot_height: float = PAPER.robot_height,
                  spacing: float = 0.1, angle: float = 0.05, resolution: float = 1e-3) -> RouteCertificate:
    """Certify the cage at poses along a route (module docstring).

    Parameters
    ----------
    world : World
    shape : Shape
        The object with its 3-D metadata (for slope sections).
    robot_positions : array_like, shape (k, 2)
        The formation (m, object frame).
    robot_radius, robot_height : float
        Robot size (m).
    route_poses : array_like, shape (M, 3)
        The route's waypoints (`Route.poses`).
    footprint : Footprint
        The footprint the route was planned for (its ``formation_error`` is compared).
    spacing, angle : float
        Largest distance (m) and turn (rad) between two samples.
    resolution : float
        Bisection resolution (m) of each eps*.
    """
    import shapely

    from ..cspace import cage_tolerance

    t0 = time.perf_counter()
    pos = np.asarray(robot_positions, dtype=float).reshape(-1, 2)
    r = float(robot_radius)
    poses = sample_route(route_poses, spacing, angle)
    patches = world.terrain_patches()
    pgeoms = [p.geometry() for p in patches]
    cover = shapely.union_all(pgeoms) if pgeoms else None
    cache: dict[tuple, tuple[float, str, bool]] = {}
    classes = []

    def flat() -> tuple[float, str, bool]:
        key = ("flat",)
        if key not in cache:
            tol = cage_tolerance(shape, pos, r, (0.0, 0.0, 0.0), resolution=resolution)
            v = str(tol.verdict_at_zero)
            cache[key] = (float(tol.eps_star) if v == "caged" else 0.0, v, bool(tol.eps_star_capped))
            classes.append({"terrain": "flat", "slope": 0.0, "heading": None, "eps_star": cache[key][0],
                            "verdict": v, "approximation": "flat section: the band section on the floor"})
        return cache[key]

    def sloped(slope: float, rel: float) -> tuple[float, str, bool]:
        rel = math.remainder(rel, 2 * math.pi)
        key = ("slope", round(slope, 12), round(rel, 9))
        if key not in cache:
            eps, capped = _slope_tolerance(shape, _rotate(pos, rel), r, slope, rel, robot_height,
                                           resolution)
            cache[key] = (eps, "caged" if eps > 0 else "uncertain", capped)
            classes.append({"terrain": "up" if slope > 0 else "down", "slope": slope, "heading": rel,
                            "eps_star": eps, "verdict": cache[key][1],
                            "approximation": "slope section: the tilted object on the slope plane, "
                                             "rigid along it (terrain.slope_section)"})
        return cache[key]

    eps = np.zeros(len(poses))
    kinds = []
    method = []
    clear = np.zeros(len(poses))
    capped_all = True
    mixed: list[tuple[int, Any]] = []  # transition samples and the feature they straddle
    for q, p in enumerate(poses):
        fp = shapely.Polygon(footprint_at(footprint, p))
        clear[q] = -1.0 if fp.intersects(world.blocked) else float(fp.distance(world.blocked))
        results = []
        labels = []
        if cover is None or not cover.contains(fp):
            results.append(flat())
            labels.append("flat")
        for patch, g in zip(patches, pgeoms):
            if g.intersects(fp) and g.intersection(fp).area > 1e-9:
                if patch.slope == 0.0:
                    results.append(flat())
                    labels.append("flat")
                else:
                    results.append(sloped(patch.slope, float(p[2]) - patch.direction))
                    labels.append(f"{'up' if patch.slope > 0 else 'down'} {abs(patch.slope):g} rad")
        eps[q] = min(res[0] for res in results)
        capped_all = capped_all and all(res[2] for res in results)
        kinds.append(labels[0] if len(set(labels)) == 1 else "transition")
        method.append("flat section" if labels[0] == "flat" and len(set(labels)) == 1 else
                      "slope section" if len(set(labels)) == 1 else "transition bound")
        if kinds[-1] == "transition":
            feats = {patch.feature for patch, g in zip(patches, pgeoms)
                     if g.intersects(fp) and g.intersection(fp).area > 1e-9}
            mixed.append((q, feats))
    for group in _groups(mixed, poses):
        for q, (e, capped, cls) in zip(group, _transition(world, shape, pos, r, poses, group,
                                                          robot_height, resolution)):
            eps[q] = e
            capped_all = capped_all and capped
            if cls not in classes:
                classes.append(cls)
    qmin = int(np.argmin(eps))
    cmin = int(np.argmin(clear))
    return RouteCertificate(readonly(poses), readonly(eps), tuple(kinds), readonly(clear), float(eps[qmin]),
                            tuple(float(v) for v in poses[qmin]), capped_all, float(clear[cmin]),
                            tuple(float(v) for v in poses[cmin]), float(footprint.formation_error),
                            tuple(classes), time.perf_counter() - t0, tuple(method))


def _groups(mixed: list[tuple[int, Any]], poses: np.ndarray) -> list[list[int]]:
    """Consecutive transition samples of one feature at one heading."""
    out: list[list[int]] = []
    last: tuple | None = None
    for q, feats in mixed:
        key = (tuple(sorted(feats)), round(float(poses[q][2]), 9))
        if out and last == key and out[-1][-1] == q - 1:
            out[-1].append(q)
        else:
            out.append([q])
        last = key
    return out


def _transition(world: World, shape: Any, pos: np.ndarray, r: float, poses: np.ndarray,  # noqa: PLR0913
                group: list[int], robot_height: float, resolution: float) -> list[tuple[float, bool, dict]]:
    """eps* of each transition sample of a run, from `robocage.transition.transition_sections`.

    One grid of object positions serves the run; every ``TRANSITION_CHUNK`` consecutive
    samples share one window (the union of the object's reach from the robots' hull at each),
    one bound and one caging test: a larger window only shrinks the bound, so it stays sound
    for each of them.
    """
    from ..cspace import cage_tolerance
    from ..errors import CollisionError
    from ..terrain import best_pose
    from ..transition import transition_sections

    names = {f for q in group for f in _features_at(world, shape, pos, r, poses[q])}
    base: dict[str, Any] = {"terrain": "transition", "slope": None, "heading": None, "eps_star": 0.0,
                            "verdict": "uncertain"}
    feats = [f for f in world.terrain if f.name in names]
    if len(feats) != 1:
        base["approximation"] = ("transition bound: not modelled where the footprint reaches "
                                 f"{len(feats)} terrain features")
        return [(0.0, False, base)] * len(group)
    feat = feats[0]
    d = np.array([math.cos(feat.direction), math.sin(feat.direction)])
    n = np.array([-d[1], d[0]])
    up, top, down = feat.runs
    prof = [(0.0, 0.0), (up, feat.height)] + ([(up + top, feat.height)] if top > 0 else []) + \
        [(up + top + down, 0.0)]
    rho = _reach(shape, robot_height, max(feat.slope, feat.down_slope))
    wins, lat = [], 0.0
    for i in range(0, len(group), TRANSITION_CHUNK):
        lo, hi = math.inf, -math.inf
        for q in group[i:i + TRANSITION_CHUNK]:
            p = poses[q]
            world_pos = _rotate(pos, float(p[2])) + p[:2]
            along = (world_pos - feat.foot) @ d
            # a robot displaced by eps <= r reaches 2 r from its planned centre
            lo, hi = min(lo, float(along.min()) - 2 * r - rho), max(hi, float(along.max()) + 2 * r + rho)
            lat = max(lat, float(np.max(np.abs((world_pos - feat.foot) @ n))) + 2 * r + rho)
        wins.append((round(lo, 9), round(hi, 9)))
    heading = math.remainder(float(poses[group[0]][2]) - feat.direction, 2 * math.pi)
    base["heading"] = heading
    if lat > feat.width / 2:
        base["approximation"] = "transition bound: not modelled next to the side edge of a slope"
        return [(0.0, False, base)] * len(group)
    sections = transition_sections(shape, np.array(prof), heading, wins, robot_radius=r,
                                   robot_height=robot_height, du=TRANSITION_STEP,
                                   margin=TRANSITION_MARGIN)
    rel = _rotate(pos, heading)  # the robots around the object at its heading on the profile
    done: dict[int, tuple[float, bool, dict]] = {}
    out = []
    for j in range(len(group)):
        ts = sections[j // TRANSITION_CHUNK]
        key = ts.positions if ts.section is None else id(ts.section)
        cls = {**base, "approximation": ts.approximation, "margin_xy": ts.margin_xy,
               "margin_z": ts.margin_z}
        e, capped, verdict = 0.0, False, "uncertain"
        r_eff = r - ts.margin_xy
        if ts.section is not None:
            if key not in done:
                best, best_c = best_pose(ts.section, rel, r_eff, (0.0, 0.0, heading))
                if best_c > 0:
                    try:
                        tol = cage_tolerance(ts.section, rel, r_eff, pose=tuple(float(x) for x in best),
                                             resolution=resolution, max_slabs=TRANSITION_SLABS)
                        if str(tol.verdict_at_zero) == "caged" and tol.eps_star > 0:
                            e, capped, verdict = float(tol.eps_star), bool(tol.eps_star_capped), "caged"
                    except CollisionError:
                        pass
                done[key] = (e, capped, {"verdict": verdict})
            e, capped, verdict = done[key][0], done[key][1], done[key][2]["verdict"]
        cls.update(eps_star=e, verdict=verdict)
        out.append((e, capped, cls))
    return out


@lru_cache(maxsize=32)
def _reach(shape: Any, robot_height: float, slope: float) -> float:
    """Return the object's reach: the largest horizontal distance (m) of its points from its origin.

    Pitched by up to ``slope`` (41 pitches, plus what a point can move between two of them).
    """
    from ..terrain import solid_mesh

    v, _ = solid_mesh(shape, robot_height)
    ts = np.linspace(-slope, slope, 41)
    x = np.cos(ts)[:, None] * v[None, :, 0] - np.sin(ts)[:, None] * v[None, :, 2]
    h = np.sqrt(x ** 2 + v[None, :, 1] ** 2)
    return float(h.max() + np.max(np.linalg.norm(v, axis=1)) * (ts[1] - ts[0]) / 2)


def _features_at(world: World, shape: Any, pos: np.ndarray, r: float, pose: np.ndarray) -> set[str]:
    """Return the terrain features whose patches the formation at ``pose`` reaches."""
    import shapely

    slope = max((max(f.slope, f.down_slope) for f in world.terrain), default=0.0)
    rho = _reach(shape, PAPER.robot_height, slope)
    reach = shapely.MultiPoint(_rotate(pos, float(pose[2])) + pose[:2]).convex_hull.buffer(2 * r + rho)
    return {p.feature for p in world.terrain_patches() if p.geometry().intersects(reach)}


#: position step (m) and pitch margin (m) of the transition bound (`robocage.transition.transition_section`)
TRANSITION_STEP = 0.05
TRANSITION_MARGIN = 0.008
#: consecutive transition samples (0.1 m apart) certified with one bound
TRANSITION_CHUNK = 8
#: slab budget of each caging check of a transition bound (what the budget leaves unproven
#: reads uncertain: sound, only less tight)
TRANSITION_SLABS = 256
