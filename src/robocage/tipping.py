"""Will a tall object tip over on a slope while the robots push it? A quasi-static check.

Planar caging keeps the object from escaping in the plane; it does not keep a tall object
upright. On a slope of angle ``phi`` a frictionless object is held by the robots with a force
``F = m g sin(phi)`` along the slope (uphill: the robots behind it push; downhill: the robots
in front of it hold it back), applied at the height ``z_p`` where they touch it. With the
centre of mass at height ``z_c`` over the slope and ``d`` the distance (along the direction
of travel) from the centre of mass to the edge of the support polygon it would tip over,
the moment balance about that edge gives

* uphill, tipping forward:    ``(z_p - z_c) sin(phi) > d cos(phi)``
* downhill, tipping forward:  ``(z_c - z_p) sin(phi) > d cos(phi)``

so the object tips at slopes steeper than ``phi* = atan(d / |z_p - z_c|)`` (never, if the push
is at the height of the centre of mass). The push height is a range: a vertical side touches
the robot over the whole band ``0..min(h, H)`` (resultant at its middle), a rounded side at
one point; `predict_tipping` reports the critical slope for the band's middle (the
``typical`` case) and for its worst end (the top going uphill, the ground going downhill).

Quasi-static only: accelerations, the robots' lag and the crest of a ridge push harder;
the prediction is compared with the simulation's ``tipped`` outcomes in the experiments.

Examples
--------
>>> from robocage.shapes import rectangle
>>> p = predict_tipping(rectangle(0.4, 0.4).with_height(2.0), slope=0.2)
>>> p.verdict, round(p.critical_slope, 3), round(p.critical_slope_worst, 3)
('may tip', 0.228, 0.197)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from ._result import ResultMixin
from .config import PAPER
from .errors import InvalidParameterError
from .shapes import Disk, Shape, check_nonnegative, check_positive

__all__ = ["TippingPrediction", "predict_tipping", "DYNAMIC_MARGIN"]


@dataclass(frozen=True, eq=False)
class TippingPrediction(ResultMixin):
    """Quasi-static tipping prediction of an object pushed on a slope.

    Attributes
    ----------
    verdict : {"stable", "may tip", "tips", "rolls"}
        ``tips``: it tips at ``slope`` with the push at the band's middle; ``may tip``: it
        tips with the push at the band's worst end, or its critical slope is below
        ``dynamic_margin`` times the slope (the ridge's crest and the robots' lag push harder
        than the quasi-static balance); ``stable``: neither; ``rolls``: a ball (no support
        polygon; it rolls instead, which the cage holds).
    slope : float
        Slope angle (rad) checked.
    critical_slope : float
        Least slope angle (rad) at which it tips with the push at the band's middle
        (``pi / 2``: never).
    critical_slope_worst : float
        The same with the push at the band's worst end.
    direction : tuple of float
        Direction of travel (unit, object frame) checked; every direction when ``None`` was
        given (the least ``d`` over directions).
    center_of_mass : tuple of float
        ``(x, y, z)`` (m), object frame, resting on z = 0.
    support_distance : float
        ``d`` (m): from the centre of mass to the support polygon's edge, along the travel.
    push_height : tuple of float
        ``(low, middle, high)`` heights (m) of the robots' contact band on the object.
    method : str
        Where the centre of mass and the support polygon came from.
    """

    verdict: str
    slope: float
    critical_slope: float
    critical_slope_worst: float
    direction: tuple | None
    center_of_mass: tuple
    support_distance: float
    push_height: tuple
    method: str

    def to_json(self) -> dict:
        """Return the JSON form (angles in rad, lengths in m)."""
        return {"verdict": self.verdict, "slope": self.slope,
                "critical_slope": self.critical_slope,
                "critical_slope_worst": self.critical_slope_worst,
                "direction": None if self.direction is None else list(self.direction),
                "center_of_mass": list(self.center_of_mass),
                "support_distance": self.support_distance,
                "push_height": list(self.push_height), "method": self.method}

    def describe(self) -> str:
        """One line for text output."""
        if self.verdict == "rolls":
            return "tipping: a ball rolls, it cannot tip"

        def deg(a: float) -> str:
            return "never" if a >= 0.5 * math.pi - 1e-12 else f"{a:.3f} rad"

        if self.support_distance <= 0.0:
            return (f"tipping ({self.method}, quasi-static): tips even on flat ground as placed: "
                    f"the centre of mass is {-self.support_distance:.3g} m outside the support "
                    "polygon (rest it on another face, or check the up axis)")
        return (f"tipping ({self.method}, quasi-static): {self.verdict} on a {self.slope:g} rad "
                f"slope; tips above {deg(self.critical_slope)} (push at the band's middle, "
                f"{self.push_height[1]:.3g} m), {deg(self.critical_slope_worst)} at worst; centre "
                f"of mass {self.center_of_mass[2]:.3g} m high, {self.support_distance:.3g} m "
                "from the support's edge")


def _support_and_com(shape: Shape) -> tuple[Any, np.ndarray, float, str]:
    """Support polygon (shapely, object frame), centre of mass (3,), height H, method."""
    src = getattr(shape, "source", None)
    if src is not None and shape.solid == "mesh":
        v, f = src.mesh()
        import trimesh

        tm = trimesh.Trimesh(vertices=v, faces=f, process=False)
        com = np.asarray(tm.center_mass, dtype=float)
        height = float(v[:, 2].max())
        tol = max(1e-6, 5e-3 * height)  # settling: what is within 0.5 % of the height rests
        base = v[v[:, 2] <= tol, :2]
        support = shapely.MultiPoint(base).convex_hull if len(base) else shapely.Point(com[:2])
        return support, com, height, "mesh: uniform density, support = hull of the resting vertices"
    if shape.height is None:
        raise InvalidParameterError("the shape has no height (a ball): tipping does not apply")
    poly = shape.to_shapely()
    c = np.asarray(shape.centroid, dtype=float)
    return (poly.convex_hull, np.array([c[0], c[1], 0.5 * float(shape.height)]),
            float(shape.height), f"{shape.solid}: uniform density, support = footprint hull")


def _critical(d: float, lever: float) -> float:
    """Slope angle (rad) above which ``lever sin(phi) > d cos(phi)`` (pi/2 if never)."""
    if d <= 0.0:
        return 0.0
    if lever <= 0.0:
        return 0.5 * math.pi
    return math.atan2(d, lever)


#: critical slopes below this multiple of the slope read ``may tip``: in the simulation
#: (``benchmarks/bench_tipping.py``) a 0.4 x 0.4 x 1.6 m box, critical 0.29 rad (1.47x the
#: 0.2 rad ridge), tipped; the 1.2 m one, 0.41 rad (2.05x), was delivered
DYNAMIC_MARGIN = 1.5


def predict_tipping(shape: Shape, *, robot_height: float = PAPER.robot_height,
                    slope: float = PAPER.slope, direction: Any = (1.0, 0.0),
                    dynamic_margin: float = DYNAMIC_MARGIN) -> TippingPrediction:
    """Predict whether ``shape`` tips over when pushed on a slope of angle ``slope`` (rad).

    Parameters
    ----------
    shape : Shape
        A prism, cylinder or mesh shape (with a height); a ball gives ``rolls``.
    robot_height : float
        Height (m) of the robots: they touch the object in ``0..min(robot_height, H)``.
    slope : float
        Slope angle (rad), >= 0.
    direction : array_like, shape (2,), or None
        Direction of travel in the object frame (the ridge is crossed along ``+x`` with the
        object at heading 0); ``None``: the worst direction.
    dynamic_margin : float
        A critical slope below this multiple of ``slope`` reads ``may tip`` (>= 1).

    Returns
    -------
    TippingPrediction
    """
    h = check_positive("robot height", robot_height)
    phi = check_nonnegative("slope", slope)
    dyn = check_positive("dynamic margin", dynamic_margin)
    if dyn < 1.0:
        raise InvalidParameterError(f"dynamic_margin must be >= 1, got {dynamic_margin!r}")
    if phi >= 0.5 * math.pi:
        raise InvalidParameterError(f"slope must be below pi/2 rad, got {slope!r}")
    com0 = tuple(float(x) for x in (*np.asarray(shape.centroid, float), 0.0))
    if isinstance(shape, Disk) and shape.solid == "ball":
        return TippingPrediction("rolls", phi, 0.5 * math.pi, 0.5 * math.pi, None, com0, 0.0,
                                 (0.0, 0.0, 0.0), "ball")
    support, com, height, method = _support_and_com(shape)
    top = min(h, height)
    push = (0.0, 0.5 * top, top)
    if direction is None:
        dirs = [np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, 2 * math.pi, 72,
                                                                            endpoint=False)]
        udir = None
    else:
        u = np.asarray(direction, dtype=float).reshape(2)
        n = float(np.hypot(*u))
        if not (math.isfinite(n) and n > 0):
            raise InvalidParameterError("direction must be a non-zero finite 2-vector")
        dirs = [u / n]
        udir = (float(u[0] / n), float(u[1] / n))
    ring = np.asarray(support.exterior.coords) if support.geom_type == "Polygon" \
        else np.asarray(shapely.get_coordinates(support))
    typical, worst, d = 0.5 * math.pi, 0.5 * math.pi, math.inf
    for u in dirs:
        for sign in (1.0, -1.0):  # forward edge going uphill (+u) and downhill (-u)
            du = float(np.max(ring @ (sign * u)) - com[:2] @ (sign * u))
            t = _critical(du, abs(push[1] - com[2]))
            if t < typical or (t == typical and du < d):
                typical, d = t, du
            worst = min(worst, _critical(du, push[2] - com[2]), _critical(du, com[2] - push[0]))
    verdict = ("tips" if typical <= phi else
               "may tip" if worst <= phi or typical < dyn * phi else "stable")
    return TippingPrediction(verdict, phi, typical, worst, udir,
                             tuple(float(x) for x in com), d, push, method)
