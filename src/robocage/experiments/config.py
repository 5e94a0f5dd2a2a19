"""Sweep configurations: TOML loading and validation of every grid entry.

A sweep is described by a :class:`SweepConfig` (read from TOML with :func:`load_config`):
one or more :class:`Grid` blocks, each the product objects x robot counts x controllers x
control periods x noise levels x seeds. The robot counts may be relative to the planner's
least certified count (``"least"``, ``"least+1"``), to the paper's count (``"paper"``,
``"paper+1"``) or explicit integers (at least 2).

Everything that can be checked without running an episode is checked here, before anything
runs: unknown fields, empty lists, non-finite numbers, controller names, and the size of
the grid (at most :data:`MAX_EPISODES` episodes, :class:`~robocage.errors.LimitExceededError`
otherwise). Shapes and plans are checked when the tasks are expanded
(:mod:`robocage.experiments.tasks`).

Examples
--------
>>> cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
...                              "noises": [0.01], "seeds": 2})
>>> [g.name for g in cfg.grids], cfg.grids[0].seeds, cfg.grids[0].controllers
(['main'], (0, 1), ('virtual',))
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._io import read_text
from ..errors import ConfigError, InvalidParameterError, LimitExceededError

__all__ = ["Grid", "SweepConfig", "load_config", "CONTROLLERS", "MAX_EPISODES",
           "DEFAULT_EPISODE", "DEFAULT_PLANNER"]

#: episode function of a configuration that names none (a built-in name, see ``registry``)
DEFAULT_EPISODE = "robocage.experiments.sweep:simulate"
#: planner function of a configuration that names none
DEFAULT_PLANNER = "robocage.experiments.sweep:plan_object"

#: controller modes of the ``controllers`` grid axis (``virtual`` is the default)
CONTROLLERS = ("virtual", "leader")

#: most episodes one configuration may describe (all grids together)
MAX_EPISODES = 200_000

#: spec fields set by the grid axes (a ``[defaults]`` table cannot set them)
GRID_FIELDS = frozenset({"object", "robots", "period", "noise", "seed", "controller"})

_ROBOTS_RE = re.compile(r"^(least|paper)(?:\s*\+\s*(\d+))?$")


def _number_list(name: str, value: Any, *, positive: bool = False,
                 integer: bool = False) -> tuple:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(f"{name} must be a non-empty list of numbers, got {value!r}")
    if len(value) > MAX_EPISODES:
        raise LimitExceededError(f"{name} holds {len(value)} entries, more than the limit of "
                                 f"{MAX_EPISODES} episodes per sweep (MAX_EPISODES)")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{name} must hold finite numbers, got {v!r}")
        if integer and int(v) != v:
            raise ConfigError(f"{name} must hold integers, got {v!r}")
        if positive and v <= 0:
            raise ConfigError(f"{name} must hold positive numbers, got {v!r}")
        if not positive and v < 0:
            raise ConfigError(f"{name} must hold non-negative numbers, got {v!r}")
        out.append(int(v) if integer else float(v))
    return tuple(dict.fromkeys(out))  # keep order, drop duplicates


def _check_defaults(defaults: Any, where: str) -> tuple[tuple[str, Any], ...]:
    if not isinstance(defaults, Mapping):
        raise ConfigError(f"{where} must be a table")
    reserved = GRID_FIELDS & set(defaults)
    if reserved:
        raise ConfigError(f"{where} cannot set grid field(s) {sorted(reserved)}")
    for k, v in defaults.items():
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise ConfigError(f"{where}: {k} must be a number or a string, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"{where}: {k} must be finite, got {v!r}")
    return tuple(sorted((str(k), v) for k, v in defaults.items()))


def _robot_labels(robots: Any) -> tuple[str | int, ...]:
    if isinstance(robots, (str, int)):
        robots = [robots]
    if not isinstance(robots, (list, tuple)) or not robots:
        raise ConfigError(f"robots must be a non-empty list, got {robots!r}")
    rob: list[str | int] = []
    for r in robots:
        if isinstance(r, bool):
            raise ConfigError(f"robots entry {r!r} is not a count")
        if isinstance(r, int):
            if r < 2:
                raise ConfigError(f"robots entry must be >= 2, got {r}")
            rob.append(r)
            continue
        m = _ROBOTS_RE.match(r.strip().lower()) if isinstance(r, str) else None
        if m is None:
            raise ConfigError(f"robots entry {r!r}: use an integer, 'least', 'least+N', "
                              "'paper' or 'paper+N'")
        rob.append(m.group(1) if not m.group(2) or int(m.group(2)) == 0
                   else f"{m.group(1)}+{int(m.group(2))}")
    return tuple(dict.fromkeys(rob))


def _controllers(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(f"controllers must be a non-empty list of {CONTROLLERS}, got {value!r}")
    for c in value:
        if c not in CONTROLLERS:
            raise ConfigError(f"controllers entry {c!r}: use one of {', '.join(CONTROLLERS)}")
    return tuple(dict.fromkeys(value))


def _seeds(value: Any, count_others: int) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ConfigError(f"seeds must be >= 1, got {value}")
        if value * count_others > MAX_EPISODES:
            raise LimitExceededError(
                f"seeds = {value} gives {value * count_others} episodes, more than the limit "
                f"of {MAX_EPISODES} episodes per sweep (MAX_EPISODES)")
        return tuple(range(value))
    return _number_list("seeds", value, integer=True)


@dataclass(frozen=True)
class Grid:
    """One product of episode parameters.

    Attributes
    ----------
    name : str
        Label used by reports (e.g. ``"main"``, ``"heatmap"``).
    objects : tuple of str
        Shape specifications (CLI syntax, e.g. ``"paper:a"``).
    robots : tuple of (str or int)
        ``"least"``, ``"least+N"``, ``"paper"``, ``"paper+N"`` or explicit counts (>= 2).
    periods : tuple of float
        Control periods (s).
    noises : tuple of float
        Control noise levels (m, 1 sigma).
    seeds : tuple of int
        Episode seeds.
    series_seeds : int
        Store the time series of the episodes whose seed is among the first
        ``series_seeds`` seeds of :attr:`seeds` (for figures).
    defaults : tuple of (str, value)
        Episode-spec fields of this grid only, over the configuration's ``[defaults]``
        (e.g. ``planar_mode = "projection"``).
    controllers : tuple of str
        Controller modes (``"virtual"``, ``"leader"``), passed to each episode as
        ``controller``.
    """

    name: str
    objects: tuple[str, ...]
    robots: tuple[str | int, ...]
    periods: tuple[float, ...]
    noises: tuple[float, ...]
    seeds: tuple[int, ...]
    series_seeds: int = 1
    defaults: tuple[tuple[str, Any], ...] = ()
    controllers: tuple[str, ...] = ("virtual",)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], default_name: str = "main") -> Grid:
        """Build from one ``[[grid]]`` table (or the top-level grid fields)."""
        if not isinstance(data, Mapping):
            raise ConfigError("a [[grid]] entry must be a table")
        known = {"name", "objects", "robots", "periods", "noises", "seeds", "series_seeds",
                 "defaults", "controllers"}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"unknown grid field(s): {', '.join(sorted(map(str, unknown)))}")
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name:
            raise ConfigError(f"grid name must be a non-empty string, got {name!r}")
        for req in ("objects", "periods", "noises", "seeds"):
            if req not in data:
                raise ConfigError(f"grid {name!r} lacks {req!r}")
        objects = data["objects"]
        if isinstance(objects, str):
            objects = [objects]
        if not isinstance(objects, (list, tuple)) or not objects or not all(
                isinstance(o, str) and o.strip() for o in objects):
            raise ConfigError(f"objects must be a non-empty list of shape strings, got {objects!r}")
        objs = tuple(dict.fromkeys(o.strip() for o in objects))
        robots = _robot_labels(data.get("robots", ["least"]))
        controllers = _controllers(data.get("controllers", ["virtual"]))
        periods = _number_list("periods", data["periods"], positive=True)
        noises = _number_list("noises", data["noises"])
        others = len(objs) * len(robots) * len(controllers) * len(periods) * len(noises)
        seeds = _seeds(data["seeds"], others)
        series = data.get("series_seeds", 1)
        if isinstance(series, bool) or not isinstance(series, int) or series < 0:
            raise ConfigError(f"series_seeds must be an integer >= 0, got {series!r}")
        grid = cls(name=name, objects=objs, robots=robots, periods=periods, noises=noises,
                   seeds=seeds, series_seeds=series, controllers=controllers,
                   defaults=_check_defaults(data.get("defaults", {}), f"grid {name!r} defaults"))
        grid.check_size()
        return grid

    @property
    def size(self) -> int:
        """Number of grid points (before robot labels that coincide are merged)."""
        return (len(self.objects) * len(self.robots) * len(self.controllers)
                * len(self.periods) * len(self.noises) * len(self.seeds))

    def check_size(self) -> None:
        """Raise :class:`~robocage.errors.LimitExceededError` above :data:`MAX_EPISODES`."""
        if self.size > MAX_EPISODES:
            raise LimitExceededError(f"grid {self.name!r} has {self.size} episodes, more than "
                                     f"the limit of {MAX_EPISODES} per sweep (MAX_EPISODES)")

    def to_json(self) -> dict[str, Any]:
        """Return the grid as a ``[[grid]]`` table (plain JSON)."""
        d: dict[str, Any] = {
            "name": self.name, "objects": list(self.objects), "robots": list(self.robots),
            "controllers": list(self.controllers), "periods": list(self.periods),
            "noises": list(self.noises), "seeds": list(self.seeds),
            "series_seeds": self.series_seeds}
        if self.defaults:
            d["defaults"] = dict(self.defaults)
        return d


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: grids, shared episode parameters, the episode and planner functions.

    Attributes
    ----------
    name : str
    grids : tuple of Grid
    defaults : tuple of (str, value)
        Episode-spec fields shared by every episode (e.g. ``robot_radius``, ``max_time``);
        see :attr:`defaults_dict`.
    episode : str
        A built-in name (``"simulate"``), a registered ``robocage.episodes`` entry point, or
        (only with ``allow_code``) ``"module:function"``; called as
        ``fn(spec: dict, plan: dict | None, series: bool)``, returning the result as a dict.
    planner : str
        The same for the planner (built-in ``"plan"``), called as ``fn(shape_spec,
        robot_count, robot_radius=.., planar_mode=.., robot_height=..)`` and returning the
        plan as a dict with an int ``robot_count``; ``""`` runs episodes without plans.
    results : str
        Results file (JSON Lines); relative paths are relative to :attr:`base_dir`.
    base_dir : str
        Folder of the configuration file (``"."`` for in-memory configurations).
    allow_code : bool
        The configuration is trusted as code (:func:`load_config` ``allow_code=True``, CLI
        ``--allow-code``): its ``episode`` / ``planner`` may name any ``module:function``.
        Never written to results files.
    """

    name: str
    grids: tuple[Grid, ...]
    defaults: tuple[tuple[str, Any], ...] = ()
    episode: str = DEFAULT_EPISODE
    planner: str = DEFAULT_PLANNER
    results: str = "results.jsonl"
    base_dir: str = "."
    allow_code: bool = False

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | os.PathLike = ".", *,
                  allow_code: bool = False) -> SweepConfig:
        """Build from the TOML structure (see the module docstring and ``data/paper.toml``).

        ``allow_code=True`` trusts the configuration as code (see :attr:`allow_code`).
        """
        if not isinstance(data, Mapping):
            raise ConfigError("sweep configuration must be a table")
        data = dict(data)
        grid_fields = {"objects", "robots", "periods", "noises", "seeds", "series_seeds",
                       "controllers"}
        top = {"name", "grid", "defaults", "episode", "planner", "results", *grid_fields}
        unknown = set(data) - top
        if unknown:
            raise ConfigError(f"unknown configuration field(s): "
                              f"{', '.join(sorted(map(str, unknown)))}")
        grids_raw = data.get("grid", [])
        if isinstance(grids_raw, Mapping):
            grids_raw = [grids_raw]
        if not isinstance(grids_raw, list):
            raise ConfigError("[[grid]] must be an array of tables")
        grids = [Grid.from_dict(g, default_name=f"grid{i}") for i, g in enumerate(grids_raw)]
        inline = {k: data[k] for k in grid_fields if k in data}
        if inline:
            grids.insert(0, Grid.from_dict(inline, default_name="main"))
        if not grids:
            raise ConfigError("configuration has no grid: give objects/periods/noises/seeds "
                              "or [[grid]] tables")
        names = [g.name for g in grids]
        if len(set(names)) != len(names):
            raise ConfigError(f"grid names must be unique, got {names}")
        total = sum(g.size for g in grids)
        if total > MAX_EPISODES:
            raise LimitExceededError(f"the grids hold {total} episodes, more than the limit of "
                                     f"{MAX_EPISODES} per sweep (MAX_EPISODES)")
        defaults = dict(_check_defaults(data.get("defaults", {}), "[defaults]"))
        episode = data.get("episode", DEFAULT_EPISODE)
        planner = data.get("planner", DEFAULT_PLANNER)
        if not isinstance(episode, str) or not episode.strip():
            raise ConfigError("episode must be a non-empty string (a built-in name or an entry "
                              "point)")
        if not isinstance(planner, str):
            raise ConfigError("planner must be a string (a built-in name, an entry point, or "
                              "'' for none)")
        name = data.get("name", "sweep")
        results = data.get("results", "results.jsonl")
        if not isinstance(name, str) or not isinstance(results, str) or not results:
            raise ConfigError("name and results must be strings")
        return cls(name=name, grids=tuple(grids),
                   defaults=tuple(sorted((str(k), v) for k, v in defaults.items())),
                   episode=episode.strip(), planner=planner.strip(), results=results,
                   base_dir=os.fspath(base_dir), allow_code=bool(allow_code))

    @property
    def defaults_dict(self) -> dict[str, Any]:
        """The shared episode-spec fields as a dict."""
        return dict(self.defaults)

    @property
    def results_path(self) -> Path:
        """The results file, resolved against :attr:`base_dir`."""
        p = Path(self.results)
        return p if p.is_absolute() else Path(self.base_dir) / p

    @property
    def size(self) -> int:
        """Episodes of all grids (before coinciding robot labels are merged)."""
        return sum(g.size for g in self.grids)

    def grid(self, name: str) -> Grid:
        """Return the grid called ``name`` (:class:`~robocage.errors.ConfigError` if none)."""
        for g in self.grids:
            if g.name == name:
                return g
        raise ConfigError(f"no grid named {name!r} (have {[g.name for g in self.grids]})")

    def replace(self, **changes: Any) -> SweepConfig:
        """Return a copy with fields changed."""
        return dataclasses.replace(self, **changes)

    def replace_grid(self, name: str, **changes: Any) -> SweepConfig:
        """Return a copy with grid ``name`` changed (``seeds`` may be an int count)."""
        self.grid(name)
        if "seeds" in changes and isinstance(changes["seeds"], int):
            if changes["seeds"] < 1:
                raise InvalidParameterError(f"seeds must be >= 1, got {changes['seeds']}")
            g = self.grid(name)
            changes["seeds"] = _seeds(changes["seeds"], g.size // max(len(g.seeds), 1))
        if "controllers" in changes:
            changes["controllers"] = _controllers(changes["controllers"])
        grids = tuple(dataclasses.replace(g, **changes) if g.name == name else g
                      for g in self.grids)
        for g in grids:
            g.check_size()
        return dataclasses.replace(self, grids=grids)

    def with_controllers(self, controllers: Any) -> SweepConfig:
        """Return a copy whose every grid has the controller axis ``controllers``."""
        modes = _controllers(controllers)
        grids = tuple(dataclasses.replace(g, controllers=modes) for g in self.grids)
        for g in grids:
            g.check_size()
        return dataclasses.replace(self, grids=grids)

    def to_json(self) -> dict[str, Any]:
        """Return the configuration as plain JSON (the ``meta`` row of a results file)."""
        return {"name": self.name, "grids": [g.to_json() for g in self.grids],
                "defaults": self.defaults_dict, "episode": self.episode,
                "planner": self.planner, "results": self.results}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SweepConfig:
        """Inverse of :meth:`to_json`."""
        d = dict(data)
        d["grid"] = d.pop("grids", [])
        return cls.from_dict(d)


def load_config(path: str | os.PathLike, *, allow_code: bool = False) -> SweepConfig:
    """Read a sweep configuration from a TOML file.

    ``allow_code=True`` (CLI ``--allow-code``) trusts the file as code: its ``episode`` and
    ``planner`` may then name any ``module:function``. Without it they may only name
    built-ins and ``robocage.episodes`` entry points.

    Raises
    ------
    ConfigError
        If the file is missing, is not TOML, or describes an invalid sweep.
    LimitExceededError
        If the grids hold more than :data:`MAX_EPISODES` episodes.
    """
    p = Path(path)
    text = read_text(p, "configuration file", ConfigError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"configuration {p} is not valid TOML: {exc}") from None
    return SweepConfig.from_dict(data, base_dir=p.resolve().parent, allow_code=allow_code)
