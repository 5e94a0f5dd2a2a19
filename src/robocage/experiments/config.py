"""Sweep configurations: TOML loading and validation of every grid entry.

A sweep is described by a `SweepConfig` (read from TOML with `load_config`):
one or more `Grid` blocks, each the product objects x robot counts x controllers x
control periods x noise levels x seeds. The robot counts may be relative to the planner's
least certified count (``"least"``, ``"least+1"``), to the paper's count (``"paper"``,
``"paper+1"``) or explicit integers (3..64, as ``--robots``).

Everything that can be checked without running an episode is checked here, before anything
runs, in this order: the nesting depth (at most `MAX_NESTING`), the
size of every grid counted from the lengths of its axes before anything is built (at most
`MAX_EPISODES` episodes, `LimitExceededError` otherwise), the
JSON Schema ``sweep-config`` (`robocage.schema`; unknown fields, empty lists, types,
controller names, and every value within the limit of the CLI flag it mirrors,
`robocage.limits.LIMITS`), then the rules a schema cannot say (unique grid names,
mass or density). Shapes and plans are checked when the tasks are expanded
(`robocage.experiments.tasks`).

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
from functools import cache
from pathlib import Path
from typing import Any

from .._io import read_text
from ..errors import ConfigError, InvalidParameterError, LimitExceededError
from ..limits import LIMITS, MAX_EPISODES, MAX_NESTING

__all__ = ["Grid", "SweepConfig", "load_config", "CONTROLLERS", "MAX_EPISODES",
           "DEFAULT_EPISODE", "DEFAULT_PLANNER"]

#: episode function of a configuration that names none (a built-in name, see ``registry``)
DEFAULT_EPISODE = "robocage.experiments.sweep:simulate"
#: planner function of a configuration that names none
DEFAULT_PLANNER = "robocage.experiments.sweep:plan_object"

#: controller modes of the ``controllers`` grid axis (``virtual`` is the default)
CONTROLLERS = ("virtual", "leader")

#: spec fields set by the grid axes (a ``[defaults]`` table cannot set them)
GRID_FIELDS = frozenset({"object", "robots", "period", "noise", "seed", "controller"})

#: the grid axes (and ``series_seeds``), in a ``[[grid]]`` table or at the top level
_AXES = ("objects", "robots", "periods", "noises", "seeds", "series_seeds", "controllers")

_ROBOTS_RE = re.compile(r"^(least|paper)(?:\s*\+\s*(\d+))?$")


#: plain values (no nesting below them): skipped fast by the walks over a configuration
_LEAVES = frozenset({int, float, str, bool, type(None)})


def _depth_problem(data: Any) -> str | None:
    """Where ``data`` nests lists and tables deeper than `MAX_NESTING` (iteratively)."""
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, Mapping):
            children: Any = value.values()
        elif isinstance(value, (list, tuple)):
            children = value
        else:
            continue
        if depth > MAX_NESTING:
            return f"lists and tables nest more than {MAX_NESTING} deep"
        stack.extend((c, depth + 1) for c in children if type(c) not in _LEAVES)
    return None


def _axis_len(value: Any) -> int:
    return max(len(value), 1) if isinstance(value, (list, tuple)) else 1


def _grid_count(data: Mapping[str, Any]) -> tuple[int, str]:
    """Episodes of one raw grid table, from the lengths of its axes (nothing is built)."""
    seeds = data.get("seeds", 1)
    n_seeds = (int(seeds) if isinstance(seeds, int) and not isinstance(seeds, bool)
               and seeds > 0 else _axis_len(seeds))
    parts = [(_axis_len(data.get("objects")), "object"),
             (_axis_len(data.get("robots", 1)), "robot count"),
             (_axis_len(data.get("controllers", 1)), "controller"),
             (_axis_len(data.get("periods")), "period"), (_axis_len(data.get("noises")), "noise"),
             (n_seeds, "seed")]
    total = math.prod(n for n, _ in parts)
    return total, " x ".join(f"{n} {w}{'' if n == 1 else 's'}" for n, w in parts)


def _check_counts(grids: list[tuple[str, Mapping[str, Any]]]) -> None:
    """Bound every grid, and all together, by `MAX_EPISODES` before building any."""
    total = 0
    for name, raw in grids:
        n, how = _grid_count(raw)
        if n > MAX_EPISODES:
            raise LimitExceededError(f"grid {name!r} has {n} episodes ({how}), more than the "
                                     f"limit of {MAX_EPISODES} per sweep (MAX_EPISODES)")
        total += n
    if total > MAX_EPISODES:
        raise LimitExceededError(f"the grids hold {total} episodes, more than the limit of "
                                 f"{MAX_EPISODES} per sweep (MAX_EPISODES)")


@cache
def _validator(ref: str) -> Any:
    from jsonschema import Draft202012Validator

    from .. import schema

    full = schema.load("sweep-config")
    return Draft202012Validator(full if ref == "" else {"$defs": full["$defs"],
                                                          "$ref": f"#/$defs/{ref}"})


def _where(path: list[Any], data: Any, grid_name: str | None) -> str:
    """Name the place of a violation in the user's terms: ``grid 'main' periods[0]``."""
    words: list[str] = []
    rest = list(path)
    if grid_name is not None:
        words.append(f"grid {grid_name!r}")
    elif rest and rest[0] == "grid":
        rest.pop(0)
        grids = data.get("grid") if isinstance(data, Mapping) else None
        if rest and isinstance(rest[0], int) and isinstance(grids, list):
            i = rest.pop(0)
            g = grids[i] if i < len(grids) else {}
            name = g.get("name") if isinstance(g, Mapping) else None
            words.append(f"grid {name if isinstance(name, str) else f'grid{i}'!r}")
        else:
            words.append("[[grid]]")
    elif rest and rest[0] in _AXES:
        words.append("grid 'main'")
    field_text = ""
    for p in rest:
        if isinstance(p, int):
            field_text += f"[{p}]"
        elif p == "defaults" and not field_text:
            field_text = "[defaults]" if not words else "defaults"
        else:
            field_text += f" {p}" if field_text else str(p)
    if field_text:
        words.append(field_text)
    return " ".join(words) or "configuration"


def _explain(error: Any) -> str:
    """One line for one schema violation (a limit in the words of its CLI flag)."""
    sch = error.schema if isinstance(error.schema, Mapping) else {}
    title, inst, kind = sch.get("title"), error.instance, error.validator
    lim = LIMITS.get(title) if isinstance(title, str) else None
    if lim is not None:
        found = lim.problem(inst)
        if found is not None:
            same = f" (the limit of {lim.flag})" if lim.flag and found[0] is LimitExceededError \
                else ""
            return found[1] + same
    if kind == "additionalProperties":
        known = set(sch.get("properties", {}))
        extra = sorted(str(k) for k in inst if k not in known)
        return f"unknown field(s): {', '.join(extra)}"
    if kind == "required":
        missing = [r for r in error.validator_value if r not in inst]
        return f"lacks {missing[0]!r}" if missing else "lacks a field"
    if kind in ("propertyNames", "not"):
        return f"cannot set grid field {inst!r} (a grid axis sets it)"
    if kind == "minItems":
        return "must be a non-empty list"
    show = repr(inst)
    show = show if len(show) <= 60 else show[:57] + "..."
    if kind == "enum":
        return f"{show}: use one of {', '.join(map(str, error.validator_value))}"
    err, what = error, None
    while err is not None and what is None:  # the nearest description: the field's words
        what = err.schema.get("description") if isinstance(err.schema, Mapping) else None
        err = err.parent
    return f"must be {what or 'a valid value'}, got {show}"


def _validate(data: Any, ref: str = "", grid_name: str | None = None) -> None:
    """Check ``data`` against the sweep-config schema (``ref``: one of its ``$defs``)."""
    problem = _depth_problem(data)
    if problem is not None:
        raise ConfigError(f"configuration: {problem}")
    from jsonschema.exceptions import best_match

    data = _lists(data)  # tuples from Python callers are JSON arrays
    if isinstance(data, dict):
        if ref == "grid":
            data = _shorten_axes(data, grid_name or "main")
        elif ref == "":
            data = _shorten_axes(data, "main")
            if isinstance(data.get("grid"), list):
                data["grid"] = [_shorten_axes(g, g.get("name", f"grid{i}"))
                                if isinstance(g, dict) else g
                                for i, g in enumerate(data["grid"])]
    error = best_match(_validator(ref).iter_errors(data))
    if error is not None:
        where = _where(list(error.absolute_path), data, grid_name)
        raise ConfigError(f"{where}: {_explain(error)}")


#: the limit of each entry of a numeric grid axis
_AXIS_ITEMS = {"periods": "period", "noises": "noise", "seeds": "seed"}
#: longer numeric axes are checked entry by entry here, not by the schema (200,000 seeds:
#: 0.2 s instead of 16 s)
_LONG_AXIS = 64


def _shorten_axes(table: dict, grid_name: Any) -> dict:
    """Check the entries of long numeric axes against their limits; keep one for the schema."""
    out = dict(table)
    for axis, name in _AXIS_ITEMS.items():
        values = table.get(axis)
        if not isinstance(values, list) or len(values) <= _LONG_AXIS:
            continue
        lim = LIMITS[name]
        for i, v in enumerate(values):
            found = lim.problem(v)
            if found is not None:
                raise ConfigError(f"grid {str(grid_name)!r} {axis}[{i}]: {found[1]}")
        out[axis] = values[:1]
    return out


def _lists(value: Any) -> Any:
    """``value`` with every tuple a list (the depth is already bounded)."""
    if isinstance(value, Mapping):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [v if type(v) in _LEAVES else _lists(v) for v in value]
    return value


def _as_list(value: Any) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _robot_labels(robots: Any) -> tuple[str | int, ...]:
    rob: list[str | int] = []
    for r in _as_list(robots):
        if isinstance(r, int):
            rob.append(r)
            continue
        m = _ROBOTS_RE.match(r.strip().lower())
        if m is None:  # pragma: no cover - the schema refused it
            raise ConfigError(f"robots entry {r!r}: use an integer, 'least', 'least+N', "
                              "'paper' or 'paper+N'")
        rob.append(m.group(1) if not m.group(2) or int(m.group(2)) == 0
                   else f"{m.group(1)}+{int(m.group(2))}")
    return tuple(dict.fromkeys(rob))


def _controllers(value: Any) -> tuple[str, ...]:
    _validate(value, "controllers", None)
    return tuple(dict.fromkeys(_as_list(value)))


def _seeds(value: Any, count_others: int) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ConfigError(f"seeds must be >= 1, got {value}")
        if value * count_others > MAX_EPISODES:
            raise LimitExceededError(
                f"seeds = {value} gives {value * count_others} episodes, more than the limit "
                f"of {MAX_EPISODES} episodes per sweep (MAX_EPISODES)")
        return tuple(range(value))
    return tuple(dict.fromkeys(int(v) for v in _as_list(value)))


def _check_defaults(defaults: Mapping[str, Any], where: str) -> tuple[tuple[str, Any], ...]:
    if "mass" in defaults and "density" in defaults:
        raise ConfigError(f"{where}: give the object's mass or its density, not both")
    return tuple(sorted((str(k), v) for k, v in defaults.items()))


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
        ``"least"``, ``"least+N"``, ``"paper"``, ``"paper+N"`` or explicit counts (3..64).
    periods : tuple of float
        Control periods (s).
    noises : tuple of float
        Control noise levels (m, 1 sigma).
    seeds : tuple of int
        Episode seeds.
    series_seeds : int
        Store the time series of the episodes whose seed is among the first
        ``series_seeds`` seeds of `seeds` (for figures).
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
        """Build from one ``[[grid]]`` table (or the top-level grid fields).

        The table is checked against the ``grid`` part of the sweep-config schema, after
        its size is bounded from the lengths of its axes.
        """
        if not isinstance(data, Mapping):
            raise ConfigError("a [[grid]] entry must be a table")
        name = data.get("name", default_name)
        label = name if isinstance(name, str) and name else default_name
        if _depth_problem(data) is None:
            _check_counts([(label, data)])
        _validate(data, "grid", label)
        objs = tuple(dict.fromkeys(o.strip() for o in _as_list(data["objects"])))
        robots = _robot_labels(data.get("robots", ["least"]))
        controllers = tuple(dict.fromkeys(_as_list(data.get("controllers", ["virtual"]))))
        periods = tuple(dict.fromkeys(float(v) for v in _as_list(data["periods"])))
        noises = tuple(dict.fromkeys(float(v) for v in _as_list(data["noises"])))
        others = len(objs) * len(robots) * len(controllers) * len(periods) * len(noises)
        seeds = _seeds(data["seeds"], others)
        grid = cls(name=name, objects=objs, robots=robots, periods=periods, noises=noises,
                   seeds=seeds, series_seeds=int(data.get("series_seeds", 1)),
                   controllers=controllers,
                   defaults=_check_defaults(data.get("defaults", {}), f"grid {name!r} defaults"))
        grid.check_size()
        return grid

    @property
    def size(self) -> int:
        """Number of grid points (before robot labels that coincide are merged)."""
        return (len(self.objects) * len(self.robots) * len(self.controllers)
                * len(self.periods) * len(self.noises) * len(self.seeds))

    def check_size(self) -> None:
        """Raise `LimitExceededError` above `MAX_EPISODES`."""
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
        see `defaults_dict`.
    episode : str
        A built-in name (``"simulate"``), a registered ``robocage.episodes`` entry point, or
        (only with ``allow_code``) ``"module:function"``; called as
        ``fn(spec: dict, plan: dict | None, series: bool)``, returning the result as a dict.
    planner : str
        The same for the planner (built-in ``"plan"``), called as ``fn(shape_spec,
        robot_count, robot_radius=.., planar_mode=.., robot_height=..)`` and returning the
        plan as a dict with an int ``robot_count``; ``""`` runs episodes without plans.
    results : str
        Results file (JSON Lines); relative paths are relative to `base_dir`.
    base_dir : str
        Folder of the configuration file (``"."`` for in-memory configurations).
    allow_code : bool
        The configuration is trusted as code (`load_config` ``allow_code=True``, CLI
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

        ``allow_code=True`` trusts the configuration as code (see `allow_code`).
        """
        if not isinstance(data, Mapping):
            raise ConfigError("sweep configuration must be a table")
        data = dict(data)
        problem = _depth_problem(data)
        if problem is not None:
            raise ConfigError(f"configuration: {problem}")
        grids_raw = data.get("grid", [])
        if isinstance(grids_raw, Mapping):
            grids_raw = [grids_raw]
        inline = {k: data[k] for k in _AXES if k in data}
        raw = [(g.get("name", f"grid{i}") if isinstance(g, Mapping) else f"grid{i}", g)
               for i, g in enumerate(grids_raw if isinstance(grids_raw, list) else [])]
        _check_counts([(str(n), g) for n, g in ([("main", inline)] if inline else []) + raw
                       if isinstance(g, Mapping)])
        _validate(data)
        grids = [Grid.from_dict(g, default_name=f"grid{i}") for i, g in enumerate(grids_raw)]
        if inline:
            grids.insert(0, Grid.from_dict(inline, default_name="main"))
        if not grids:
            raise ConfigError("configuration has no grid: give objects/periods/noises/seeds "
                              "or [[grid]] tables")
        names = [g.name for g in grids]
        if len(set(names)) != len(names):
            raise ConfigError(f"grid names must be unique, got {names}")
        defaults = dict(_check_defaults(data.get("defaults", {}), "[defaults]"))
        episode = data.get("episode", DEFAULT_EPISODE)
        planner = data.get("planner", DEFAULT_PLANNER)
        name = data.get("name", "sweep")
        results = data.get("results", "results.jsonl")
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
        """The results file, resolved against `base_dir`."""
        p = Path(self.results)
        return p if p.is_absolute() else Path(self.base_dir) / p

    @property
    def size(self) -> int:
        """Episodes of all grids (before coinciding robot labels are merged)."""
        return sum(g.size for g in self.grids)

    def grid(self, name: str) -> Grid:
        """Return the grid called ``name`` (`ConfigError` if none)."""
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
        """Inverse of `to_json`."""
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
        If the grids hold more than `MAX_EPISODES` episodes.
    """
    p = Path(path)
    text = read_text(p, "configuration file", ConfigError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"configuration {p} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"configuration {p}: lists and tables nest more than "
                          f"{MAX_NESTING} deep") from None
    try:
        return SweepConfig.from_dict(data, base_dir=p.resolve().parent, allow_code=allow_code)
    except (ConfigError, LimitExceededError) as exc:
        raise type(exc)(f"configuration {p}: {exc}") from None
