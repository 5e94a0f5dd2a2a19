"""The planar caging bound where an object's footprint straddles slope changes.

At the foot or the crest of a slope (a ridge, a ramp) some robots stand on the slope and
some do not, so neither the flat band section nor the slope section of `robocage.terrain`
applies. `transition_sections` gives a conservative planar shape every robot is sure to
block there: the object anywhere within its reach of the robots' hull, resting on the
terrain profile (exact rest height from its vertices and edge crossings; a ball as a
sphere), pitched between the slopes it straddles, each robot covering heights
``r tan a .. h - r tan a`` above the terrain under each point; intersected over sampled
positions and pitches, with what a point can move between samples taken off the band and
the robot radius. Each result says what it assumes (``approximation``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import PAPER, SIM_TOL
from .shapes import Disk, Polygon, Shape, check_positive
from .terrain import ball_radius, is_convex_mesh, slab_projection, slope_band, solid_mesh

__all__ = ["TransitionSection", "transition_section", "transition_sections"]

#: Sides of an upright cylinder's inscribed polygon in the transition bound.
_TRANSITION_SECTIONS = 48

@dataclass(frozen=True)
class TransitionSection:
    """A planar caging shape of the object where its footprint straddles slope changes.

    Attributes
    ----------
    section : Polygon or None
        The bound (m, object frame); None when nothing of it is sure to be blocked.
    margin_xy : float
        Robot radius reduction (m) the cage must be certified with (tilt between samples).
    margin_z : float
        Band narrowing (m) applied on each side (position and tilt between samples, and the
        gap between the simulated solid and its inscribed mesh).
    band : tuple of float
        The heights (m) above the terrain under each point that every robot covers,
        after the margin: ``(r tan a + margin_z, h - r tan a - margin_z)``.
    positions : int
        Object positions sampled along the profile; ``tilts``: tilt samples at the
        straddling ones.
    approximation : str
        What the bound assumes and covers, for the output.
    """

    section: Polygon | None
    margin_xy: float
    margin_z: float
    band: tuple[float, float]
    positions: int
    tilts: int
    approximation: str


def _profile_z(profile: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Height (m) of the piecewise linear profile ``(P, 2)`` at ``u`` (constant beyond its ends)."""
    return np.interp(u, profile[:, 0], profile[:, 1])


def _pieces(profile: np.ndarray) -> list[tuple[float, float, float, float]]:
    """Return the profile's linear pieces ``(u_start, u_end, slope, z at u = 0)`` (infinite ends too)."""
    out = [(-math.inf, float(profile[0, 0]), 0.0, float(profile[0, 1]))]
    for (u0, z0), (u1, z1) in zip(profile[:-1], profile[1:]):
        s = (z1 - z0) / (u1 - u0)
        out.append((float(u0), float(u1), float(s), float(z0 - s * u0)))
    out.append((float(profile[-1, 0]), math.inf, 0.0, float(profile[-1, 1])))
    return out


def _rest_lift(v: np.ndarray, edges: np.ndarray, profile: np.ndarray) -> float:
    """Least lift (m) putting the solid ``v`` (V, 3) (u = x, any y) on or above the profile.

    ``max (z_profile(x) - z)`` over the solid: on each linear piece the function is linear,
    so its maximum over the solid's part above the piece is at a vertex of that part: a
    vertex of the solid or a crossing of an edge with a breakpoint's vertical plane (exact
    for any closed polyhedron).
    """
    best = float(np.max(_profile_z(profile, v[:, 0]) - v[:, 2]))
    a, b = v[edges[:, 0]], v[edges[:, 1]]
    for u in profile[:, 0]:
        cross = (np.minimum(a[:, 0], b[:, 0]) < u) & (np.maximum(a[:, 0], b[:, 0]) > u)
        if np.any(cross):
            pa, pb = a[cross], b[cross]
            t = (u - pa[:, 0]) / (pb[:, 0] - pa[:, 0])
            z = pa[:, 2] + t * (pb[:, 2] - pa[:, 2])
            best = max(best, float(np.max(_profile_z(profile, np.array([u]))[0] - z)))
    return best


def _sphere_center_height(profile: np.ndarray, u: float, R: float) -> float:
    """Height (m) of the centre of a sphere of radius ``R`` resting on the profile at ``u``."""
    zc = -math.inf
    for u0, u1, s, c in _pieces(profile):
        # the line z = s u + c: the centre is R from it along its normal ...
        foot = u - R * s / math.sqrt(1 + s * s)
        if u0 <= foot <= u1:
            zc = max(zc, s * u + c + R * math.sqrt(1 + s * s))
    for ue, ze in profile:  # ... or R from a breakpoint
        du = u - float(ue)
        if abs(du) <= R:
            zc = max(zc, float(ze) + math.sqrt(R * R - du * du))
    return zc


def transition_section(shape: Shape, profile: Any, heading: float, u_range: tuple[float, float],
                       **kw: Any) -> TransitionSection:
    """Return the bound of `transition_sections` for one window ``u_range``."""
    return transition_sections(shape, profile, heading, [u_range], **kw)[0]


def transition_sections(shape: Shape, profile: Any, heading: float,  # noqa: PLR0913, PLR0915
                        windows: Sequence[tuple[float, float]], *,
                        robot_radius: float = PAPER.robot_radius,
                        robot_height: float = PAPER.robot_height, du: float = 0.04,
                        margin: float = 0.004) -> list[TransitionSection]:
    """Return a planar shape every robot is sure to block wherever the object may stand.

    The terrain is a profile ``z(u)`` along its direction (piecewise linear, invariant
    across it; the ridge or ramp). The object may stand anywhere with its origin at
    ``u`` in ``u_range`` and its heading ``heading`` (rad, its x axis against the profile's
    direction), resting on the terrain: where its footprint lies on one piece, on its base
    on that plane; where it straddles a slope change, pitched anywhere between the
    slopes it overlaps. Robots stand upright with their base at the terrain height under
    their centre, so a robot whose disk holds a point ``p`` covers the heights ``zeta``
    above the terrain under ``p`` with ``r tan a <= zeta <= h - r tan a`` (``a`` the
    steepest slope; the terrain is ``tan a``-Lipschitz). The returned section is the
    intersection over the sampled positions (every ``du``) and pitches of the horizontal
    projections of the object's points in that band (exact per sample: the solid's rest
    height and its slabs over each linear piece); between samples a point moves at most
    the margins, which narrow the band (``margin_z``) and must be taken off the robot
    radius (``margin_xy``) by the caller.

    A ball is a sphere (its inscribed mesh placed at the sphere's exact rest, no pitch).

    Parameters
    ----------
    shape : Shape
        The object (see `solid_mesh`).
    profile : array_like, shape (P, 2)
        Breakpoints ``(u, z)`` (m) of the terrain, increasing ``u``; flat beyond the ends.
    heading : float
        The object's heading (rad) relative to the profile's direction.
    windows : sequence of (float, float)
        The object-origin positions (m, along the profile) to cover: one bound per window,
        from one grid of positions (multiples of ``du``) shared by all.
    robot_radius, robot_height : float
        Robot size (m).
    du : float
        Position sampling step (m).
    margin : float
        Largest robot radius reduction (m) the pitch sampling may cost (sets its step).

    Returns
    -------
    list of TransitionSection
    """
    import shapely

    prof = np.asarray(profile, dtype=float).reshape(-1, 2)
    r = check_positive("robot radius", robot_radius)
    h = check_positive("robot height", robot_height)
    pieces = _pieces(prof)
    slopes = [p[2] for p in pieces]
    a_max = max(abs(math.atan(s)) for s in slopes)
    lo0, hi0 = slope_band(a_max, r, h) if a_max > 0 else (0.0, h)
    # an upright cylinder as a 48-sided inscribed prism (the gap to the simulated cylinder, 2 mm
    # for 1 m, is a band margin): the pitch sampling costs 10x less than with 128 sides
    v, f = solid_mesh(shape, robot_height, cylinder_sections=_TRANSITION_SECTIONS)
    convex = is_convex_mesh(v, f)
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    c, s = math.cos(heading), math.sin(heading)
    vr = np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])
    rho = float(np.max(np.linalg.norm(vr, axis=1)))  # distance of any point from the pitch axis
    ball = isinstance(shape, Disk) and getattr(shape, "solid", None) == "ball"
    R = ball_radius(shape, robot_height) if ball else 0.0
    gap = 0.0
    if isinstance(shape, Disk) and not ball:  # the simulated cylinder around its inscribed mesh
        gap = shape.radius * (1 - math.cos(math.pi / _TRANSITION_SECTIONS))
    dt_max = 2 * margin / rho
    wins = [(float(min(w)), float(max(w))) for w in windows]
    lo_u, hi_u = min(w[0] for w in wins), max(w[1] for w in wins)
    grid = du * np.arange(math.floor(lo_u / du), math.ceil(hi_u / du) + 1)  # every u within du/2
    step_u = float(du)
    # the footprint's reach along the profile over every pitch |t| <= a_max: 41 pitches, and
    # between two of them a point moves at most rho * step / 2
    ts = np.linspace(-a_max, a_max, 41)
    xs = np.cos(ts)[:, None] * vr[None, :, 0] - np.sin(ts)[:, None] * vr[None, :, 2]
    slack = rho * (ts[1] - ts[0]) / 2 if a_max > 0 else 0.0
    x_lo, x_hi = float(xs.min()) - slack, float(xs.max()) + slack
    tilt_sets: list[list[float]] = []
    pure: list[int | None] = []  # the one piece under the whole footprint (its section is shared)
    worst_dt = 0.0
    for u in grid:
        over = [i for i, p in enumerate(pieces) if p[0] < u + x_hi and p[1] > u + x_lo]
        ss = sorted({math.atan(pieces[i][2]) for i in over})
        pure.append(over[0] if len(over) == 1 else None)
        if ball or len(ss) == 1:
            tilt_sets.append([0.0 if ball else ss[0]])
        else:
            n_t = int(math.ceil((ss[-1] - ss[0]) / dt_max)) + 1
            tilt_sets.append(list(np.linspace(ss[0], ss[-1], n_t)))
            worst_dt = max(worst_dt, (ss[-1] - ss[0]) / (n_t - 1))
    ta = math.tan(a_max)
    m_xy = rho * worst_dt / 2
    m_z = step_u * ta + 2 * m_xy * (1 + ta) + gap
    lo, hi = lo0 + m_z, hi0 - m_z
    def how(w: tuple[float, float]) -> str:
        return (f"transition bound: object origin anywhere in u {w[0]:+.3f}..{w[1]:+.3f} m along "
                f"the slope, {'a sphere' if ball else 'pitched between the slopes it overlaps'}; "
                f"band {lo:.4f}..{hi:.4f} m above the terrain under each point (Lipschitz "
                f"{ta:.3f}); margins {m_xy * 1000:.1f} mm off the robot radius, {m_z * 1000:.1f} "
                "mm off the band")

    if hi <= lo:
        return [TransitionSection(None, m_xy, m_z, (lo, hi), 0, 0, how(w)) for w in wins]
    here_at: list[Any] = []
    tilts_done = 0
    shared: dict[int, Any] = {}
    ball_u = c * float(shape.center[0]) - s * float(shape.center[1]) if ball else 0.0  # type: ignore[attr-defined]
    for u, tilts, only in zip(grid, tilt_sets, pure):
        if only is not None and only in shared:
            # on one plane the section is the same at every position (rigid on the plane)
            here_at.append(shared[only])
            continue
        acc = None
        for t in tilts:
            ct, st = math.cos(t), math.sin(t)
            w = np.column_stack([ct * vr[:, 0] - st * vr[:, 2] + u, vr[:, 1], st * vr[:, 0] + ct * vr[:, 2]])
            if ball:
                w[:, 2] += _sphere_center_height(prof, float(u) + ball_u, R) - R
            else:
                w[:, 2] += _rest_lift(w, edges, prof)
            parts = []
            for u0, u1, sl, z0 in pieces:
                if u0 >= float(w[:, 0].max()) or u1 <= float(w[:, 0].min()):
                    continue
                g = slab_projection(w, f, np.array([-sl, 0.0, 1.0]), lo + z0, hi + z0, convex=convex)
                if g is None or g.is_empty:
                    continue
                strip = shapely.box(max(u0, -1e6), -1e6, min(u1, 1e6), 1e6)
                parts.append(g.intersection(strip))
            tilts_done += 1
            here = shapely.union_all(parts) if parts else shapely.Polygon()
            here = shapely.affinity.translate(here, -float(u), 0.0)
            acc = here if acc is None else acc.intersection(here)
        here_at.append(acc)
        if only is not None:
            shared[only] = acc
    out = []
    for win in wins:
        idx = [i for i, g in enumerate(grid) if win[0] - du / 2 - 1e-12 <= g <= win[1] + du / 2 + 1e-12]
        acc = shapely.intersection_all([here_at[i] for i in idx])
        out.append(_finish(shape, acc, r, c, s, TransitionSection(
            None, m_xy, m_z, (lo, hi), len(idx), tilts_done, how(win))))
    return out


def _finish(shape: Shape, acc: Any, r: float, c: float, s: float, ts: TransitionSection) -> TransitionSection:
    """Clean the intersected bound like `slope_section` (one piece, holes, shrunk inward)."""
    import dataclasses

    import shapely

    tol = SIM_TOL.section_simplify
    parts = [g for g in shapely.get_parts(acc.buffer(0)) if g.area > tol * tol] if not acc.is_empty else []
    if len(parts) != 1:
        return dataclasses.replace(ts, approximation=ts.approximation + (
            f"; the bound has {len(parts)} pieces (not modelled)" if parts else "; the bound is empty"))
    if not all(shapely.Polygon(ring).buffer(-r).is_empty for ring in parts[0].interiors):
        return dataclasses.replace(ts, approximation=ts.approximation
                                   + "; the bound has a hole a robot fits into")
    poly = shapely.Polygon(parts[0].exterior).simplify(tol).buffer(-tol, join_style="mitre")
    if poly.is_empty or poly.geom_type != "Polygon":
        return ts
    xy = np.asarray(poly.exterior.coords)[:-1]
    back = np.column_stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]])
    return dataclasses.replace(ts, section=Polygon(back, name=f"{shape.name} across a slope change",
                                                   height=None))
