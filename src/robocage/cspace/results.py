"""Result values of the caging test: `Verdict`, `CageResult`, `CageTolerance`.

Both results are frozen values with the result protocol of robocage: ``to_json()`` (with
``schema_version``), ``plot(ax=None, **kw)`` returning a matplotlib Figure (drawn by
`robocage.viz`), and ``save(path)`` by suffix. Lengths are metres, times seconds, and
every position is in the user's object frame.
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._deprecation import deprecated
from .._json import SCHEMA_VERSION, plain
from .._result import ResultMixin, as_axes, short_repr
from ..shapes import Shape
from .clearance import PathCheck

__all__ = ["Verdict", "VERDICTS", "CageResult", "CageTolerance"]


class Verdict(enum.StrEnum):
    """Certified verdict: ``caged`` (proof), ``escapes`` (checked path) or ``uncertain``."""

    CAGED = "caged"
    ESCAPES = "escapes"
    UNCERTAIN = "uncertain"


#: the three verdicts of `check_cage`, as strings
VERDICTS = tuple(v.value for v in Verdict)


def _deprecated(old: str, new: str) -> None:
    deprecated(old, new, stacklevel=4)


@dataclass(frozen=True)
class CageResult(ResultMixin):
    """Certified caging verdict of `check_cage`.

    Attributes
    ----------
    verdict : Verdict
        ``caged``, ``escapes`` or ``uncertain`` (compares equal to the strings).
    band : float
        Width (m) of what the proof could not resolve: for ``caged`` the largest conservative
        margin of the proof (rotation bound plus arc polygonisation error of the coarsest
        theta slab it used, or the numeric margin of the combinatorial proof); for
        ``escapes`` the margin the certified-free sets were shrunk by; for ``uncertain`` the
        margin of the finest reachable slabs.
    escape_path : ndarray, shape (M, 3), or None
        For ``escapes``: user-frame poses ``(x, y, theta)`` (theta unwrapped) from the start
        pose to a pose from which the object translates to infinity; the path is the linear
        interpolation of these poses and was re-checked by
        `verify_path` in the user frame.
    certify_seconds : float
        Wall time of the check (s).
    slabs : int
        Number of theta slabs of the final partition (0 for the combinatorial proof, 1 for a
        disk).
    approximation : str
        What approximation produced the verdict, with its error bounds.
    pose : tuple of float
        Start pose ``(x, y, theta)`` (m, m, rad), user frame.
    robot_positions : ndarray, shape (k, 2)
        Robot centres (m), user frame.
    robot_radius : float
        Robot radius (m).
    shape : Polygon or Disk
        The object as given (user frame).
    requested_band : float
        The ``band`` argument (m).
    start_clearance : float
        Exact clearance (m) of the start pose.
    path_check : PathCheck or None
        The re-check of ``escape_path``.
    """

    verdict: Verdict
    band: float
    escape_path: np.ndarray | None
    certify_seconds: float
    slabs: int
    approximation: str
    pose: tuple
    robot_positions: np.ndarray
    robot_radius: float
    shape: Shape
    requested_band: float = 0.01
    start_clearance: float = float("nan")
    path_check: PathCheck | None = None

    def __repr__(self) -> str:
        return short_repr(self, "verdict", "band", "robot_radius", "slabs", "certify_seconds",
                          head=f"{len(self.robot_positions)} robots")

    @property
    def caged(self) -> bool:
        """True iff the verdict is a proven ``caged``."""
        return self.verdict == Verdict.CAGED

    @property
    def certain(self) -> bool:
        """True iff the verdict is ``caged`` or ``escapes``."""
        return self.verdict != Verdict.UNCERTAIN

    @property
    def robots(self) -> np.ndarray:
        """Deprecated alias of `robot_positions`."""
        _deprecated("CageResult.robots", "robot_positions")
        return self.robot_positions

    @property
    def seconds(self) -> float:
        """Deprecated alias of `certify_seconds`."""
        _deprecated("CageResult.seconds", "certify_seconds")
        return self.certify_seconds

    def to_json(self) -> dict:
        """Plain-JSON form (lists, floats, strings), with ``schema_version``."""
        return {
            "schema_version": SCHEMA_VERSION,
            "verdict": self.verdict.value,
            "band": float(self.band),
            "requested_band": float(self.requested_band),
            "escape_path": None if self.escape_path is None else self.escape_path.tolist(),
            "certify_seconds": float(self.certify_seconds),
            "slabs": int(self.slabs),
            "approximation": self.approximation,
            "pose": [float(v) for v in self.pose],
            "robot_count": len(self.robot_positions),
            "robot_positions": self.robot_positions.tolist(),
            "robot_radius": float(self.robot_radius),
            "shape": self.shape.to_json(),
            "centroid": plain(self.shape.centroid),
            "start_clearance": plain(float(self.start_clearance)),
            "path_check": None if self.path_check is None else self.path_check.to_json(),
        }

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw the scene, the C-obstacle slice at the start angle and any escape path.

        Delegates to `robocage.viz.cage.plot_cage`; returns the matplotlib Axes.
        """
        from ..viz.cage import plot_cage

        with warnings.catch_warnings():  # the plot may still read the deprecated names
            warnings.simplefilter("ignore", DeprecationWarning)
            out = plot_cage(self, ax=ax, **kwargs)
        return ax if ax is not None else as_axes(out)


@dataclass(frozen=True, kw_only=True)
class CageTolerance(ResultMixin):
    """Tolerance ``eps*`` of a formation, from `cage_tolerance`.

    Attributes
    ----------
    eps_star : float
        Proven lower bound (m) of ``eps*``: the cage is certified with every robot radius
        reduced by ``eps_star``, so it holds whenever every robot is within ``eps_star`` of
        its planned position. Never larger than the truth of that sufficient test. 0 if the
        formation is not proven caged (``null`` in JSON then).
    eps_star_resolution : float
        ``upper - eps_star`` (m): ``eps*`` of the shrunk-radius test is left unresolved in
        ``[eps_star, upper]``. 0 when capped.
    upper : float
        Smallest tested eps (m) that was not proven caged (``robot_radius`` if capped).
    upper_verdict : Verdict or None
        Verdict at ``upper``: ``escapes`` (proven) or ``uncertain``; None when capped.
    verdict_at_zero : Verdict
        Verdict with the full robot radius.
    eps_star_capped : bool
        True if the cage holds even with point robots: ``eps*`` reached the robot radius,
        the cap of the sufficient test, and reads ``>= r (cap of the test)``.
    checks : int
        Number of caging tests run (combinatorial proofs and slab checks).
    certify_seconds : float
        Wall time (s).
    band : float
        ``band`` passed to each check (m).
    robot_radius : float
        The full robot radius (m).
    escape_path : ndarray (M, 3) or None
        When ``verdict_at_zero`` is ``escapes``: its certified escape path (object poses
        ``x, y, theta`` in m and rad, user frame, re-checked by
        `verify_path`), as `CageResult.escape_path`; else
        None. Not in `to_json` (a check's own output carries the path).
    """

    eps_star: float
    eps_star_resolution: float
    upper: float
    upper_verdict: Verdict | None
    verdict_at_zero: Verdict
    eps_star_capped: bool
    checks: int
    certify_seconds: float
    band: float
    robot_radius: float
    escape_path: np.ndarray | None = field(default=None, compare=False, repr=False)

    # deprecated names -------------------------------------------------------------
    def __repr__(self) -> str:
        return short_repr(self, "eps_star", "eps_star_resolution", "eps_star_capped",
                          "verdict_at_zero", "checks")

    @property
    def eps(self) -> float:
        """Deprecated alias of `eps_star`."""
        _deprecated("CageTolerance.eps", "eps_star")
        return self.eps_star

    @property
    def resolution(self) -> float:
        """Deprecated alias of `eps_star_resolution`."""
        _deprecated("CageTolerance.resolution", "eps_star_resolution")
        return self.eps_star_resolution

    @property
    def capped(self) -> bool:
        """Deprecated alias of `eps_star_capped`."""
        _deprecated("CageTolerance.capped", "eps_star_capped")
        return self.eps_star_capped

    @property
    def seconds(self) -> float:
        """Deprecated alias of `certify_seconds`."""
        _deprecated("CageTolerance.seconds", "certify_seconds")
        return self.certify_seconds

    def describe(self) -> str:
        """One line: the proven ``eps*``, with ``>= r (cap of the test)`` when capped.

        Examples
        --------
        >>> CageTolerance(eps_star=0.15, eps_star_resolution=0.0, upper=0.15,
        ...               upper_verdict=None, verdict_at_zero=Verdict.CAGED,
        ...               eps_star_capped=True, checks=2, certify_seconds=0.0, band=0.01,
        ...               robot_radius=0.15).describe()
        'eps* >= 15 cm = r (cap of the test)'
        """
        if self.verdict_at_zero != Verdict.CAGED:
            return f"eps*: none (the formation is {self.verdict_at_zero.value})"
        if self.eps_star_capped:
            return f"eps* >= {self.eps_star * 100:.3g} cm = r (cap of the test)"
        uv = "" if self.upper_verdict is None else f" ({self.upper_verdict.value} there)"
        return (f"eps* >= {self.eps_star * 100:.3g} cm proven, not proven at "
                f"{self.upper * 100:.3g} cm{uv}")

    def __str__(self) -> str:
        """Return `describe`."""
        return self.describe()

    def to_json(self) -> dict:
        """Plain-JSON form, with ``schema_version``; ``eps_star`` is null if not caged."""
        caged = self.verdict_at_zero == Verdict.CAGED
        return {
            "schema_version": SCHEMA_VERSION,
            "eps_star": float(self.eps_star) if caged else None,
            "eps_star_resolution": float(self.eps_star_resolution),
            "eps_star_capped": bool(self.eps_star_capped),
            "upper": float(self.upper),
            "upper_verdict": None if self.upper_verdict is None else self.upper_verdict.value,
            "verdict_at_zero": self.verdict_at_zero.value,
            "checks": int(self.checks),
            "certify_seconds": float(self.certify_seconds),
            "band": float(self.band),
            "robot_radius": float(self.robot_radius),
            "summary": self.describe(),
        }

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Bar of the proven and unresolved ``eps*`` against the robot radius; returns the Axes.

        Delegates to `robocage.viz.tolerance.plot_tolerance`.
        """
        from ..viz.tolerance import plot_tolerance

        out = plot_tolerance(self, ax=ax, **kwargs)
        return ax if ax is not None else as_axes(out)
