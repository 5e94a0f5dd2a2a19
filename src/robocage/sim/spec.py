"""What an episode simulates: `EpisodeSpec`, `MonitorConfig`, `EpisodeConfig`.

Every field of `EpisodeSpec` is a plain JSON value, so a spec is a row of a sweep
and reproduces its episode exactly (same spec and seed -> same outcome and metrics).
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import KW_ONLY, dataclass, field, fields, replace
from typing import Any

from .._deprecation import deprecated
from ..config import EPISODE_DEFAULTS as D
from ..errors import InvalidParameterError
from ..limits import check_limit
from ..shapes import Shape, check_positive, parse_shape
from .control import CONTROLLERS, ControlConfig
from .scene import SceneConfig

__all__ = ["EpisodeSpec", "MonitorConfig", "EpisodeConfig"]

#: Spec fields of 0.1 (their JSON names); the episode key hashes these names so keys of
#: old result files stay valid.
_LEGACY_NAMES = {"shape_spec": "object", "robot_count": "robots"}
#: Fields added in 0.2; they enter the key only when they differ from their defaults.
_NEW_FIELDS = ("controller", "height", "mass", "density", "units", "up")


def _deprecated(old: str, new: str) -> None:
    deprecated(f"EpisodeSpec {old!r}", repr(new), stacklevel=4)


def _check_count(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, float):  # 3.0 from JSON is not a count
        raise InvalidParameterError(f"robot_count must be an integer or None, got {value!r}")
    return int(check_limit("robot_count", value))


def _opt_positive(name: str, value: Any) -> float | None:
    return None if value is None else float(check_limit(name, value))


@dataclass(frozen=True)
class EpisodeSpec:
    """What to simulate; every field is a plain JSON value.

    Attributes
    ----------
    shape_spec : str
        Shape specification (``paper:a``, ``rect:1,0.6``, a file, ...; see
        `robocage.shapes.parse_shape`).
    robot_count : int or None
        Number of robots (3..64, as ``--robots``); ``None`` = the planner's least number.
    period : float
        Control period (s) of every robot (each with its own random phase).
    noise : float
        Standard deviation (m) of each robot's Gaussian position error per tick.
    seed : int
        Seeds phases and noise; same spec -> same outcome and metrics.
    robot_radius, robot_height : float
        Robot cylinder size (m).
    planar_mode : {"band", "projection"}
        Planar shape of a 3-D object (see `robocage.shapes.parse_shape`).
    speed_noise : float
        Standard deviation (m/s) of additive noise on each velocity command.
    max_time : float
        Simulated time limit (s).
    controller : {"virtual", "leader"}
        Formation controller (see `robocage.sim.control`); overrides
        ``ControlConfig.mode`` of the episode's configuration.
    height : float or None
        Object height (m) of a prism or cylinder; ``None`` = the shape's own (0.4 m default).
        A ball's size comes from its radius and a mesh keeps its own height.
    mass, density : float or None
        Object mass (kg) or density (kg/m^3); at most one; ``None`` = the scene's 5 kg.
    units, up : str or None
        Length units (``"m"``, ``"cm"``, ``"mm"``) and up axis (``"z"``, ``"y"``) of a mesh
        file named by ``shape_spec``; ``None`` = metres, z up. Ignored for other shapes.

    Notes
    -----
    The defaults are `robocage.config.EPISODE_DEFAULTS` (one table, also read by the
    ``simulate`` command and the sweeps). The fields from ``controller`` on are keyword-only.
    The 0.1 keywords ``object=`` and ``robots=`` are still accepted (DeprecationWarning).
    """

    shape_spec: str
    robot_count: int | None = None
    period: float = D.period
    noise: float = D.noise
    seed: int = D.seed
    robot_radius: float = D.robot_radius
    robot_height: float = D.robot_height
    planar_mode: str = D.planar_mode
    speed_noise: float = D.speed_noise
    max_time: float = D.max_time
    _: KW_ONLY
    controller: str = D.controller
    height: float | None = None
    mass: float | None = None
    density: float | None = None
    units: str | None = None
    up: str | None = None

    def __post_init__(self) -> None:
        shape_spec, seed = self.shape_spec, self.seed
        if not isinstance(shape_spec, str) or not shape_spec.strip():
            raise InvalidParameterError("shape_spec must be a non-empty shape specification string")
        p = float(check_limit("period", self.period))  # at least one physics step (2 ms)
        if isinstance(seed, float):
            raise InvalidParameterError(f"seed must be a non-negative integer, got {seed!r}")
        seed = check_limit("seed", seed)
        planar_mode, controller = self.planar_mode, self.controller
        if planar_mode not in ("band", "projection"):
            raise InvalidParameterError(f"planar_mode must be 'band' or 'projection', got {planar_mode!r}")
        if controller not in CONTROLLERS:
            raise InvalidParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, "
                                        f"got {controller!r}")
        if self.mass is not None and self.density is not None:
            raise InvalidParameterError("give the object's mass or its density, not both")
        if self.units not in (None, "m", "cm", "mm"):
            raise InvalidParameterError(f"units must be m, cm or mm, got {self.units!r}")
        if self.up not in (None, "z", "y"):
            raise InvalidParameterError(f"up must be z or y, got {self.up!r}")
        values = dict(
            robot_count=_check_count(self.robot_count), period=p,
            noise=float(check_limit("noise", self.noise)), seed=int(seed),
            robot_radius=float(check_limit("robot_radius", self.robot_radius)),
            robot_height=float(check_limit("robot_height", self.robot_height)),
            speed_noise=float(check_limit("speed_noise", self.speed_noise)),
            max_time=float(check_limit("max_time", self.max_time)), controller=str(controller),
            height=_opt_positive("height", self.height), mass=_opt_positive("mass", self.mass),
            density=_opt_positive("density", self.density))
        for name, value in values.items():
            object.__setattr__(self, name, value)

    # deprecated 0.1 names ------------------------------------------------------------
    @property
    def object(self) -> str:
        """Deprecated alias of `shape_spec`."""
        _deprecated("object", "shape_spec")
        return self.shape_spec

    @property
    def robots(self) -> int | None:
        """Deprecated alias of `robot_count`."""
        _deprecated("robots", "robot_count")
        return self.robot_count

    # JSON ---------------------------------------------------------------------------
    def to_json(self) -> dict:
        """Return the spec as plain JSON (vocabulary names)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_json(cls, data: dict) -> EpisodeSpec:
        """Inverse of `to_json`; rows of 0.1 (``object``, ``robots``) load too."""
        if not isinstance(data, dict):
            raise InvalidParameterError("episode spec JSON must be an object")
        d = dict(data)
        for new, old in _LEGACY_NAMES.items():
            if old in d:
                if new in d:
                    raise InvalidParameterError(f"episode spec has both {new!r} and {old!r}")
                d[new] = d.pop(old)
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise InvalidParameterError(f"unknown episode spec field(s): {', '.join(sorted(unknown))}")
        return cls(**d)

    def _key_blob(self) -> dict:
        blob = {_LEGACY_NAMES.get(f.name, f.name): getattr(self, f.name) for f in fields(self)
                if f.name not in _NEW_FIELDS}
        for f in fields(self):
            if f.name in _NEW_FIELDS and getattr(self, f.name) != f.default:
                blob[f.name] = getattr(self, f.name)
        return blob

    def key(self) -> str:
        """Return a stable, file-name-safe string identifying this episode.

        Specs of 0.1 keep their keys (the hash uses the 0.1 field names, and the fields
        added since enter it only when they differ from their defaults).
        """
        blob = json.dumps(self._key_blob(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha1(blob.encode()).hexdigest()[:10]
        name = "".join(ch if ch.isalnum() else "_" for ch in self.shape_spec)[:24]
        k = "auto" if self.robot_count is None else str(self.robot_count)
        return f"{name}-k{k}-T{self.period:g}-n{self.noise:g}-s{self.seed}-{digest}"

    def shape(self) -> Shape:
        """Return the planar caging shape of `shape_spec` (with ``height`` applied)."""
        shp = parse_shape(self.shape_spec, mode=self.planar_mode, robot_height=self.robot_height,
                          units=self.units, up=self.up, robot_radius=self.robot_radius)
        if (self.height is not None and getattr(shp, "solid", None) != "ball"
                and getattr(shp, "source", None) is None):  # a mesh keeps its own height
            shp = replace(shp, height=self.height)
        return shp


def _with_legacy_keywords(init: Callable[..., None]) -> Callable[..., None]:
    """Wrap the generated ``__init__``: the 0.1 keywords, and one-line errors for the rest."""
    names = {f.name for f in fields(EpisodeSpec)}

    @functools.wraps(init)
    def __init__(self: EpisodeSpec, *args: Any, **kwargs: Any) -> None:
        for position, (new, old) in enumerate(_LEGACY_NAMES.items()):
            if old in kwargs:
                _deprecated(old, new)
                if new in kwargs or len(args) > position:
                    raise InvalidParameterError(f"give {new} or {old}, not both")
                kwargs[new] = kwargs.pop(old)
        unknown = set(kwargs) - names
        if unknown:
            raise InvalidParameterError(f"unknown episode spec field(s): {', '.join(sorted(unknown))}")
        if not args and "shape_spec" not in kwargs:
            raise InvalidParameterError("shape_spec must be a non-empty shape specification string")
        init(self, *args, **kwargs)

    return __init__


EpisodeSpec.__init__ = _with_legacy_keywords(EpisodeSpec.__init__)  # type: ignore[method-assign]


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the outcome monitor (SI units: N, m, s, m/s, rad).

    Attributes
    ----------
    jam_force, jam_depth, jam_time : float
        A robot-object contact force (N) or penetration (m) above these for ``jam_time``
        (s) is a jam.
    stall_time, progress : float
        No advance of ``progress`` metres along the path within ``stall_time`` seconds
        is a jam.
    settle_time : float
        Time (s) in the goal region after the leader finished before ``delivered``.
    max_velocity : float
        Any generalised velocity above this is ``unstable``.
    max_tilt : float
        Tilt (rad) above which a prism or cylinder has tipped over (escaped).
    cage_check_interval, max_cage_checks : float, int
        Rate limit and budget of certified tests on an escape suspicion.
    open_check_interval, max_open_checks : float, int
        Rate limit and budget of certified tests while the formation error exceeds eps*.
    tunnel_depth : float
        Robot-object penetration (m) beyond which an escape is classified ``tunnelling``.
    rim_window : float
        How far back (s) before an escape the evidence for its kind is taken.
    overlap_depth : float
        A robot centre deeper (m) than this inside the object's ground projection, with
        little 3-D penetration, means the object is above the robot (``vertical``).
    """

    jam_force: float = 150.0
    jam_depth: float = 0.02
    jam_time: float = 0.5
    stall_time: float = 10.0
    progress: float = 0.02
    settle_time: float = 0.5
    max_velocity: float = 50.0
    max_tilt: float = 0.8
    cage_check_interval: float = 0.25
    max_cage_checks: int = 40
    open_check_interval: float = 1.0
    max_open_checks: int = 10
    tunnel_depth: float = 0.05
    rim_window: float = 2.0
    overlap_depth: float = 0.03

    def __post_init__(self) -> None:
        for f in fields(self):
            check_positive(f.name, getattr(self, f.name))

    def to_json(self) -> dict:
        """Return the thresholds as plain JSON."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything about an episode that is not in `EpisodeSpec`.

    The defaults are the standard scenario ``ridge-v1``.
    """

    scene: SceneConfig = field(default_factory=SceneConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    record_dt: float = 0.016
    certify: bool = True
    scenario: str = "ridge-v1"

    def __post_init__(self) -> None:
        check_positive("record_dt", self.record_dt)
        for name, cls in (("scene", SceneConfig), ("control", ControlConfig),
                          ("monitor", MonitorConfig)):
            if not isinstance(getattr(self, name), cls):
                raise InvalidParameterError(f"EpisodeConfig.{name} must be a {cls.__name__}")

    def to_json(self) -> dict:
        """Return the configuration as plain JSON."""
        return {"scene": self.scene.to_json(), "control": self.control.to_json(),
                "monitor": self.monitor.to_json(), "record_dt": self.record_dt,
                "certify": self.certify, "scenario": self.scenario}
