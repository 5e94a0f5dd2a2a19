"""The records of a plan: certified candidates, the per-k log and the `Plan` itself.

Lengths are metres, times seconds; every position is in the user's object frame.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from .._deprecation import deprecated
from .._json import SCHEMA_VERSION, plain, readonly
from .._result import ResultMixin, as_axes, short_repr
from ..config import PAPER
from ..errors import InvalidInputError
from ..shapes import Shape, as_pose, shape_from_json, transform_points

__all__ = ["CertState", "CandidateTrial", "KTrial", "Plan"]


class CertState(enum.StrEnum):
    """Whether a candidate's verdict comes from the certifier."""

    CERTIFIED = "certified"
    NOT_REQUESTED = "not requested"
    UNAVAILABLE = "unavailable"


def _deprecated(old: str, new: str) -> None:
    deprecated(old, new, stacklevel=4)


def _opt(v: Any) -> float | None:
    return None if v is None else float(v)


def _get(d: dict, new: str, old: str, default: Any = KeyError) -> Any:
    """``d[new]``, else the 0.1.0 name ``d[old]``."""
    if new in d:
        return d[new]
    if old in d or default is KeyError:
        return d[old]
    return default


@dataclass(frozen=True, kw_only=True)
class CandidateTrial:
    """One certified candidate formation (a member of T_tau, after fine tuning).

    Attributes
    ----------
    indices : tuple of int
        Sample indices (boundary order).
    e_t, scatter : float
        e_t (m) and scatter (m^3) before fine tuning.
    verdict : str
        ``caged`` / ``escapes`` / ``uncertain`` of the fine-tuned formation.
    eps_star : float or None
        Proven tolerance eps* (m) when the verdict is caged.
    eps_star_capped : bool
        eps* reached the robot radius (the cap of the sufficient test).
    accepted : bool
        Verdict caged and eps* >= require (or the paper rule when not certified).
    certify_seconds : float
        Certification time (s).
    state : CertState
        Whether the verdict comes from the certifier.
    note : str
        What certified it (or why it was not certified).
    """

    indices: tuple
    e_t: float
    scatter: float
    verdict: str
    eps_star: float | None
    accepted: bool
    certify_seconds: float
    eps_star_capped: bool = False
    state: CertState = CertState.CERTIFIED
    note: str = ""

    @property
    def tolerance(self) -> float | None:
        """Deprecated alias of `eps_star`."""
        _deprecated("CandidateTrial.tolerance", "eps_star")
        return self.eps_star

    def to_json(self) -> dict:
        """Plain-JSON form."""
        return {"indices": list(self.indices), "e_t": self.e_t, "scatter": self.scatter,
                "verdict": str(self.verdict), "eps_star": self.eps_star,
                "eps_star_capped": self.eps_star_capped, "accepted": self.accepted,
                "certify_seconds": self.certify_seconds, "state": str(self.state),
                "note": self.note}

    @classmethod
    def from_json(cls, d: dict) -> CandidateTrial:
        """Inverse of `to_json` (also reads the 0.1.0 names)."""
        return cls(indices=tuple(int(i) for i in d["indices"]), e_t=float(d["e_t"]),
                   scatter=float(d["scatter"]), verdict=str(d["verdict"]),
                   eps_star=_opt(_get(d, "eps_star", "tolerance")),
                   eps_star_capped=bool(d.get("eps_star_capped", False)),
                   accepted=bool(d["accepted"]),
                   certify_seconds=float(_get(d, "certify_seconds", "seconds", 0.0)),
                   state=CertState(d.get("state", "certified")),
                   note=str(d.get("note", "")))


@dataclass(frozen=True, kw_only=True)
class KTrial:
    """The per-k log of the robot count (paper's external (a)).

    Attributes
    ----------
    robot_count : int
        k.
    immobilizing : bool
        Whether a feasible immobilizing formation of k samples exists.
    tau_max, tau : float or None
        (m).
    t_tau_size : int
        ``|T_tau|`` (an upper bound when ``t_tau_exact`` is False).
    candidates : tuple of CandidateTrial
        Candidates certified, in order.
    accepted : bool
        The certified decision.
    paper_rule : bool
        The paper's switch alone: an immobilizing formation exists and
        ``tau_max >= require``.
    reason : str
        Why k was accepted or rejected (one line).
    search_seconds, certify_seconds : float
        (s).
    t_tau_exact : bool
        False when ``t_tau_size`` is an upper bound.
    samples : int or None
        Boundary samples the search of this k ran on (None: not searched).
    sampling : str
        How the sampling was chosen (``"default"`` or why it differs).
    """

    robot_count: int
    immobilizing: bool
    tau_max: float | None
    tau: float | None
    t_tau_size: int
    candidates: tuple
    accepted: bool
    paper_rule: bool
    reason: str
    search_seconds: float
    certify_seconds: float
    t_tau_exact: bool = True
    samples: int | None = None
    sampling: str = ""

    def __repr__(self) -> str:
        return short_repr(self, "robot_count", "tau_max", "paper_rule", "accepted",
                          head=f"{len(self.candidates)} candidates")

    @property
    def k(self) -> int:
        """Deprecated alias of `robot_count`."""
        _deprecated("KTrial.k", "robot_count")
        return self.robot_count

    @property
    def best_eps_star(self) -> float | None:
        """The largest eps* (m) of the candidates certified caged, or None."""
        vals = [c.eps_star for c in self.candidates if c.eps_star is not None]
        return max(vals) if vals else None

    @property
    def best_tolerance(self) -> float | None:
        """Deprecated alias of `best_eps_star`."""
        _deprecated("KTrial.best_tolerance", "best_eps_star")
        return self.best_eps_star

    def to_json(self) -> dict:
        """Plain-JSON form."""
        return {"robot_count": self.robot_count, "immobilizing": self.immobilizing,
                "tau_max": self.tau_max, "tau": self.tau, "t_tau_size": self.t_tau_size,
                "t_tau_exact": self.t_tau_exact,
                "candidates": [c.to_json() for c in self.candidates],
                "accepted": self.accepted, "paper_rule": self.paper_rule,
                "paper_rule_text": "paper rule: tau_max >= require",
                "reason": self.reason, "search_seconds": self.search_seconds,
                "certify_seconds": self.certify_seconds,
                "verdict": str(self.candidates[0].verdict) if self.candidates else None,
                "eps_star": self.best_eps_star, "samples": self.samples,
                "sampling": self.sampling}

    @classmethod
    def from_json(cls, d: dict) -> KTrial:
        """Inverse of `to_json` (also reads the 0.1.0 names)."""
        return cls(robot_count=int(_get(d, "robot_count", "k")),
                   immobilizing=bool(d["immobilizing"]), tau_max=_opt(d["tau_max"]),
                   tau=_opt(d["tau"]), t_tau_size=int(d["t_tau_size"]),
                   candidates=tuple(CandidateTrial.from_json(c) for c in d["candidates"]),
                   accepted=bool(d["accepted"]), paper_rule=bool(d["paper_rule"]),
                   reason=str(d["reason"]), search_seconds=float(d["search_seconds"]),
                   certify_seconds=float(d["certify_seconds"]),
                   t_tau_exact=bool(d.get("t_tau_exact", True)),
                   samples=None if d.get("samples") is None else int(d["samples"]),
                   sampling=str(d.get("sampling", "")))


#: the field a missing 0.1 name stands for (messages name today's field)
_NEW_NAMES = {"robots": "robot_count", "positions": "robot_positions",
              "contacts": "contact_points", "tolerance": "eps_star", "k": "robot_count"}


def _freeze(v: Any) -> Any:
    if isinstance(v, dict):
        return MappingProxyType({k: _freeze(x) for k, x in v.items()})
    if isinstance(v, list | tuple):
        return tuple(_freeze(x) for x in v)
    return v


@dataclass(frozen=True, eq=False, kw_only=True)
class Plan(ResultMixin):
    """A robust caging plan: k robots around the object, certified.

    Every position is in the user's **object frame** (the coordinates the shape was given
    in); the plan is certified with the object at pose (0, 0, 0).

    Attributes
    ----------
    shape : Polygon or Disk
        The object, as given.
    robot_radius : float
        (m).
    robot_count : int
        k, the number of robots.
    indices : tuple of int
        Sample indices of the contacts (boundary order).
    contact_points : ndarray, shape (k, 2)
        Contacts on the boundary of O+ (m), before fine tuning.
    robot_positions : ndarray, shape (k, 2)
        Robot centres after fine tuning (m): ``contact_points + beta * tau_max * normals``;
        pairwise at least 2 r apart.
    normals : ndarray, shape (k, 2)
        Outward unit normals of O+ at the contacts.
    e_t, tau_max, tau : float
        (m), before fine tuning.
    scatter : float
        (m^3), before fine tuning.
    verdict : str
        Certified verdict of ``robot_positions``: caged / escapes / uncertain.
    eps_star : float or None
        Proven tolerance eps* (m) of ``robot_positions`` (None unless caged).
    eps_star_capped : bool
        eps* reached the robot radius, the cap of the sufficient test.
    accepted : bool
        Verdict caged and eps* >= require (False only with a fixed robot count).
    t_tau_size : int
        ``|T_tau|``.
    tried : tuple of KTrial
        Per-k log.
    params : mapping
        Every parameter, the sampling and the approximations used (read-only).
    plan_seconds, search_seconds, certify_seconds : float
        Wall time (s) of `robocage.planner.plan`, of its formation searches and of
        its certification.
    """

    shape: Shape
    robot_radius: float
    robot_count: int
    indices: tuple
    contact_points: np.ndarray
    robot_positions: np.ndarray
    normals: np.ndarray
    e_t: float
    tau_max: float
    tau: float
    scatter: float
    verdict: str
    eps_star: float | None
    accepted: bool
    t_tau_size: int
    tried: tuple
    eps_star_capped: bool = False
    params: Any = field(default_factory=dict)
    plan_seconds: float = 0.0
    search_seconds: float = 0.0
    certify_seconds: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", _freeze(dict(self.params)))

    # deprecated 0.1.0 names ------------------------------------------------------------
    @property
    def k(self) -> int:
        """Deprecated alias of `robot_count`."""
        _deprecated("Plan.k", "robot_count")
        return self.robot_count

    @property
    def positions(self) -> np.ndarray:
        """Deprecated alias of `robot_positions`."""
        _deprecated("Plan.positions", "robot_positions")
        return self.robot_positions

    @property
    def contacts(self) -> np.ndarray:
        """Deprecated alias of `contact_points`."""
        _deprecated("Plan.contacts", "contact_points")
        return self.contact_points

    @property
    def tolerance(self) -> float | None:
        """Deprecated alias of `eps_star`."""
        _deprecated("Plan.tolerance", "eps_star")
        return self.eps_star

    @property
    def seconds(self) -> float:
        """Deprecated alias of `plan_seconds`."""
        _deprecated("Plan.seconds", "plan_seconds")
        return self.plan_seconds

    # ----------------------------------------------------------------------------------
    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` (m) of the shape in the object frame (reported)."""
        return self.shape.centroid

    @cached_property
    def tipping(self) -> Any:
        """Quasi-static tipping prediction on the paper's slope (`robocage.tipping`).

        A `TippingPrediction` for the crossing along ``+x``, with
        the robots' height of the mesh source (the paper's otherwise); ``None`` when it does
        not apply (a mesh whose file can no longer be read).
        """
        from ..errors import RobocageError
        from ..tipping import predict_tipping

        h = getattr(self.shape.source, "robot_height", None) or PAPER.robot_height
        try:
            return predict_tipping(self.shape, robot_height=h)
        except RobocageError:
            return None

    def world_positions(self, pose: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Robot centres ``(k, 2)`` in the world for the object at ``pose`` (x, y, theta)."""
        return transform_points(self.robot_positions, as_pose(pose))

    def to_json(self) -> dict:
        """Plain-JSON form (lists, floats, strings); inverse of `from_json`."""
        return {
            "schema_version": SCHEMA_VERSION,
            "robot_count": self.robot_count,
            "robot_positions": self.robot_positions.tolist(),
            "contact_points": self.contact_points.tolist(),
            "normals": self.normals.tolist(),
            "indices": list(self.indices),
            "centroid": self.centroid.tolist(),
            "planar_mode": getattr(self.shape, "planar_mode", None),
            "e_t": self.e_t,
            "tau_max": self.tau_max,
            "tau": self.tau,
            "scatter": self.scatter,
            "verdict": str(self.verdict),
            "eps_star": self.eps_star,
            "eps_star_capped": self.eps_star_capped,
            "accepted": self.accepted,
            "t_tau_size": self.t_tau_size,
            "tried": [t.to_json() for t in self.tried],
            "plan_seconds": self.plan_seconds,
            "search_seconds": self.search_seconds,
            "certify_seconds": self.certify_seconds,
            "shape": self.shape.to_json(),
            "robot_radius": self.robot_radius,
            "params": plain(self.params),
            "tipping": None if self.tipping is None else self.tipping.to_json(),
        }

    @classmethod
    def from_json(cls, data: dict) -> Plan:
        """Rebuild a plan from `to_json` output; also reads 0.1.0 plan JSON."""
        if not isinstance(data, dict):
            raise InvalidInputError("plan JSON must be an object")
        try:
            k = int(_get(data, "robot_count", "robots"))
            return cls(
                shape=shape_from_json(data["shape"]),
                robot_radius=float(data["robot_radius"]),
                robot_count=k,
                indices=tuple(int(i) for i in data["indices"]),
                contact_points=readonly(_get(data, "contact_points", "contacts"), (k, 2)),
                robot_positions=readonly(_get(data, "robot_positions", "positions"), (k, 2)),
                normals=readonly(data["normals"], (k, 2)),
                e_t=float(data["e_t"]), tau_max=float(data["tau_max"]),
                tau=float(data["tau"]), scatter=float(data["scatter"]),
                verdict=str(data["verdict"]),
                eps_star=_opt(_get(data, "eps_star", "tolerance")),
                eps_star_capped=bool(data.get("eps_star_capped", False)),
                accepted=bool(data["accepted"]),
                t_tau_size=int(data["t_tau_size"]),
                tried=tuple(KTrial.from_json(t) for t in data["tried"]),
                params=dict(data.get("params", {})),
                plan_seconds=float(_get(data, "plan_seconds", "seconds", 0.0)),
                search_seconds=float(data.get("search_seconds", 0.0)),
                certify_seconds=float(data.get("certify_seconds", 0.0)),
            )
        except InvalidInputError as exc:  # the shape's own message (file, field)
            raise InvalidInputError(f"not a robocage plan: {exc}") from None
        except KeyError as exc:
            name = _NEW_NAMES.get(str(exc.args[0]), str(exc.args[0])) if exc.args else "?"
            raise InvalidInputError(f"not a robocage plan: it lacks the field {name!r}") \
                from None
        except (TypeError, ValueError, OverflowError):
            raise InvalidInputError("not a robocage plan: its fields do not have the types "
                                    "and shapes of a plan (docs/schema/plan.schema.json)") \
                from None

    def tau_profile(self, **kwargs: Any) -> dict:
        """Compute |T_tau| and the best scatter as functions of tau.

        See `robocage.planner.tau_profile`. For an object of several pieces, the
        profile of the envelope the formations were searched around.
        """
        from .profile import tau_profile

        shape = self.shape.envelope()[0] if hasattr(self.shape, "envelope") else self.shape
        return tau_profile(shape, self.robot_radius, self.robot_count, **kwargs)

    def __repr__(self) -> str:
        return short_repr(self, "robot_count", "verdict", "eps_star", "eps_star_capped",
                          "tau_max", "e_t", "accepted", head=repr(self.shape.name))

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw the plan; returns the matplotlib ``Axes`` of the plan panel.

        Shape, O+, robots, adjacent C-obstacle intersections (paper Fig. 5) and |T_tau| /
        best scatter versus tau (Fig. 6), drawn by `robocage.viz.plan.plot_plan`.
        """
        from ..viz.plan import plot_plan

        if isinstance(ax, str | os.PathLike):  # 0.1.0: plot(path) saved the figure
            _deprecated("Plan.plot(path)", "Plan.save(path) or plot(ax=...)")
            return plot_plan(self, path=ax, **kwargs)
        if ax is not None:
            plot_plan(self, ax=ax, **kwargs)
            return ax
        return as_axes(plot_plan(self, **kwargs))
