"""Sweeps: grids of episodes, run on a local process pool or a Dask cluster, resumable.

A sweep is described by a :class:`SweepConfig` (read from TOML with :func:`load_config`):
one or more :class:`Grid` blocks, each the product objects x robot counts x control periods
x noise levels x seeds. The robot counts may be relative to the planner's least certified
count (``"least"``, ``"least+1"``), to the paper's count (``"paper"``, ``"paper+1"``) or
explicit integers.

Execution (:func:`run_sweep`):

* Plans are computed once per (object, robot count) in the parent process and written to the
  results file as ``"plan"`` rows; episodes receive the plan as JSON.
* Every finished episode is appended at once to the results file (JSON Lines, one row per
  line, flushed and fsync'ed by the parent only). Rerunning the same configuration skips the
  episodes already there, so an interrupted sweep resumes with nothing lost and nothing
  repeated. A truncated last line left by a killed run is dropped and that episode rerun.
* An episode that raises, or a worker process that dies while running it, becomes an
  ``"error"`` row with the message; the sweep goes on.
* Workers: a local process pool by default (``workers`` processes, started with ``spawn``)
  or an existing Dask distributed cluster (``scheduler="tcp://host:port"``, or a
  ``distributed.Client``).

Rows are keyed by the episode key (:meth:`robocage.sim.EpisodeSpec.key` for the simulation);
results do not depend on the number of workers or their order (:func:`row_signature`).

Row layout (all plain JSON)::

    {"type": "episode", "key": str, "status": "ok" | "error", "spec": {...},
     "label": "least" | "least+1" | ..., "plan_key": str | None,
     "result": {...} | None, "error": str | None, "wall_seconds": float}
    {"type": "plan", "key": str, "status": "ok" | "error", "object": str,
     "request": "least" | int, "k": int | None, "plan": {...} | None, "error": str | None}
    {"type": "meta", "config": {...}, "started": ISO time, "version": str}

Examples
--------
>>> cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
...                              "noises": [0.01], "seeds": 2})
>>> [g.name for g in cfg.grids], cfg.grids[0].seeds
(['main'], (0, 1))
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import hashlib
import importlib
import json
import math
import os
import re
import signal
import threading
import time
import tomllib
import traceback
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .._io import read_text
from ..errors import ConfigError, InvalidParameterError, MissingDependencyError, RobocageError

__all__ = [
    "Grid",
    "SweepConfig",
    "Task",
    "SweepSummary",
    "ResultSet",
    "load_config",
    "expand_tasks",
    "run_sweep",
    "read_results",
    "load_results",
    "canonical_key",
    "row_signature",
    "VOLATILE_FIELDS",
    "resolve_callable",
    "simulate",
    "plan_object",
    "DEFAULT_EPISODE",
    "DEFAULT_PLANNER",
]

DEFAULT_EPISODE = "robocage.experiments.sweep:simulate"
DEFAULT_PLANNER = "robocage.experiments.sweep:plan_object"

#: result fields that depend on the machine and load, not on the episode (excluded by
#: :func:`row_signature` when comparing runs)
VOLATILE_FIELDS = frozenset({"wall_seconds", "realtime_factor", "plan_seconds", "worker"})

#: seconds to wait for an existing Dask scheduler to answer
DASK_CONNECT_TIMEOUT = 10.0

_ROBOTS_RE = re.compile(r"^(least|paper)(?:\s*\+\s*(\d+))?$")


# --------------------------------------------------------------------------- helpers


def resolve_callable(path: str) -> Callable[..., Any]:
    """Import ``"package.module:function"`` and return the function.

    Raises
    ------
    ConfigError
        If the module or the attribute cannot be found.
    """
    if not isinstance(path, str) or ":" not in path:
        raise ConfigError(f"callable must be given as 'module:function', got {path!r}")
    mod_name, _, attr = path.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ConfigError(f"cannot import module {mod_name!r} of {path!r}: {exc}") from None
    obj: Any = mod
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(f"module {mod_name!r} has no attribute {attr!r}") from None
    if not callable(obj):
        raise ConfigError(f"{path!r} is not callable")
    return obj


def _plain(value: Any) -> Any:
    """Return ``value`` as plain JSON types; non-finite floats become ``None``."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _plain(value.tolist())
    if hasattr(value, "to_json"):
        return _plain(value.to_json())
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _dumps(row: Mapping[str, Any]) -> str:
    return json.dumps(row, sort_keys=True, separators=(",", ":"), allow_nan=False)


def canonical_key(spec: Mapping[str, Any]) -> str:
    """A stable key for an episode spec without a ``key()`` of its own.

    A readable prefix (object, robots, period, noise, seed) and a hash of the whole spec.
    """
    digest = hashlib.sha256(_dumps(_plain(dict(spec))).encode()).hexdigest()[:10]
    parts = [str(spec.get(n)) for n in ("object", "robots", "period", "noise", "seed")]
    return "|".join(parts + [digest])


def _one_line(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".strip()
    text = " ".join(text.split())
    return text[:500]


def _number_list(name: str, value: Any, *, positive: bool = False,
                 integer: bool = False) -> tuple:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(f"{name} must be a non-empty list of numbers, got {value!r}")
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


# --------------------------------------------------------------------------- configuration


def _check_defaults(defaults: Any, where: str) -> tuple[tuple[str, Any], ...]:
    if not isinstance(defaults, Mapping):
        raise ConfigError(f"{where} must be a table")
    reserved = {"object", "robots", "period", "noise", "seed"} & set(defaults)
    if reserved:
        raise ConfigError(f"{where} cannot set grid field(s) {sorted(reserved)}")
    for k, v in defaults.items():
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise ConfigError(f"{where}: {k} must be a number or a string, got {v!r}")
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
        ``"least"``, ``"least+N"``, ``"paper"``, ``"paper+N"`` or explicit counts.
    periods : tuple of float
        Control periods (s).
    noises : tuple of float
        Control noise levels (m).
    seeds : tuple of int
        Episode seeds.
    series_seeds : int
        Store the time series of the episodes whose seed is among the first
        ``series_seeds`` seeds of :attr:`seeds` (for figures).
    defaults : tuple of (str, value)
        Episode-spec fields of this grid only, over the configuration's ``[defaults]``
        (e.g. ``planar_mode = "projection"``).
    """

    name: str
    objects: tuple[str, ...]
    robots: tuple[str | int, ...]
    periods: tuple[float, ...]
    noises: tuple[float, ...]
    seeds: tuple[int, ...]
    series_seeds: int = 1
    defaults: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], default_name: str = "main") -> "Grid":
        known = {"name", "objects", "robots", "periods", "noises", "seeds", "series_seeds",
                 "defaults"}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"unknown grid field(s): {', '.join(sorted(unknown))}")
        for req in ("objects", "periods", "noises", "seeds"):
            if req not in data:
                raise ConfigError(f"grid {data.get('name', default_name)!r} lacks {req!r}")
        objects = data["objects"]
        if isinstance(objects, str):
            objects = [objects]
        if not isinstance(objects, (list, tuple)) or not objects or not all(
                isinstance(o, str) and o.strip() for o in objects):
            raise ConfigError(f"objects must be a non-empty list of shape strings, got {objects!r}")
        robots = data.get("robots", ["least"])
        if isinstance(robots, (str, int)):
            robots = [robots]
        if not isinstance(robots, (list, tuple)) or not robots:
            raise ConfigError(f"robots must be a non-empty list, got {robots!r}")
        rob: list[str | int] = []
        for r in robots:
            if isinstance(r, bool):
                raise ConfigError(f"robots entry {r!r} is not a count")
            if isinstance(r, int):
                if r < 1:
                    raise ConfigError(f"robots entry must be >= 1, got {r}")
                rob.append(r)
            elif isinstance(r, str) and _ROBOTS_RE.match(r.strip().lower()):
                m = _ROBOTS_RE.match(r.strip().lower())
                assert m is not None
                rob.append(m.group(1) if not m.group(2) or int(m.group(2)) == 0
                           else f"{m.group(1)}+{int(m.group(2))}")
            else:
                raise ConfigError(f"robots entry {r!r}: use an integer, 'least', 'least+N', "
                                  "'paper' or 'paper+N'")
        seeds = data["seeds"]
        if isinstance(seeds, int) and not isinstance(seeds, bool):
            if seeds < 1:
                raise ConfigError(f"seeds must be >= 1, got {seeds}")
            seed_t = tuple(range(seeds))
        else:
            seed_t = _number_list("seeds", seeds, integer=True)
        series = data.get("series_seeds", 1)
        if isinstance(series, bool) or not isinstance(series, int) or series < 0:
            raise ConfigError(f"series_seeds must be an integer >= 0, got {series!r}")
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name:
            raise ConfigError(f"grid name must be a non-empty string, got {name!r}")
        return cls(name=name, objects=tuple(dict.fromkeys(o.strip() for o in objects)),
                   robots=tuple(dict.fromkeys(rob)),
                   periods=_number_list("periods", data["periods"], positive=True),
                   noises=_number_list("noises", data["noises"]),
                   seeds=seed_t, series_seeds=series,
                   defaults=_check_defaults(data.get("defaults", {}), f"grid {name!r} defaults"))

    @property
    def size(self) -> int:
        """Number of grid points (before robot labels that coincide are merged)."""
        return (len(self.objects) * len(self.robots) * len(self.periods) * len(self.noises)
                * len(self.seeds))

    def to_json(self) -> dict[str, Any]:
        d = {"name": self.name, "objects": list(self.objects), "robots": list(self.robots),
             "periods": list(self.periods), "noises": list(self.noises),
             "seeds": list(self.seeds), "series_seeds": self.series_seeds}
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
        ``"module:function"`` called as ``fn(spec: dict, plan: dict | None, series: bool)``
        and returning the result as a dict (default: the MuJoCo simulation).
    planner : str
        ``"module:function"`` called as ``fn(object, robots, robot_radius=..,
        planar_mode=.., robot_height=..)`` returning the plan as a dict with an int ``"k"``,
        or ``""`` to run episodes without plans.
    results : str
        Results file (JSON Lines); relative paths are relative to :attr:`base_dir`.
    base_dir : str
        Folder of the configuration file (``"."`` for in-memory configurations).
    """

    name: str
    grids: tuple[Grid, ...]
    defaults: tuple[tuple[str, Any], ...] = ()
    episode: str = DEFAULT_EPISODE
    planner: str = DEFAULT_PLANNER
    results: str = "results.jsonl"
    base_dir: str = "."

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | os.PathLike = ".") -> "SweepConfig":
        """Build from the TOML structure (see the module docstring and ``data/paper.toml``)."""
        if not isinstance(data, Mapping):
            raise ConfigError("sweep configuration must be a table")
        data = dict(data)
        grid_fields = {"objects", "robots", "periods", "noises", "seeds", "series_seeds"}
        top = {"name", "grid", "defaults", "episode", "planner", "results", *grid_fields}
        unknown = set(data) - top
        if unknown:
            raise ConfigError(f"unknown configuration field(s): {', '.join(sorted(unknown))}")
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
        defaults = dict(_check_defaults(data.get("defaults", {}), "[defaults]"))
        for attr in ("episode", "planner"):
            if attr in data and not isinstance(data[attr], str):
                raise ConfigError(f"{attr} must be a 'module:function' string")
        name = data.get("name", "sweep")
        results = data.get("results", "results.jsonl")
        if not isinstance(name, str) or not isinstance(results, str) or not results:
            raise ConfigError("name and results must be strings")
        return cls(name=name, grids=tuple(grids),
                   defaults=tuple(sorted((str(k), v) for k, v in defaults.items())),
                   episode=data.get("episode", DEFAULT_EPISODE),
                   planner=data.get("planner", DEFAULT_PLANNER), results=results,
                   base_dir=os.fspath(base_dir))

    @property
    def defaults_dict(self) -> dict[str, Any]:
        return dict(self.defaults)

    @property
    def results_path(self) -> Path:
        p = Path(self.results)
        return p if p.is_absolute() else Path(self.base_dir) / p

    def grid(self, name: str) -> Grid:
        for g in self.grids:
            if g.name == name:
                return g
        raise ConfigError(f"no grid named {name!r} (have {[g.name for g in self.grids]})")

    def replace(self, **changes: Any) -> "SweepConfig":
        return dataclasses.replace(self, **changes)

    def replace_grid(self, name: str, **changes: Any) -> "SweepConfig":
        """A copy with grid ``name`` changed (``seeds`` may be an int count)."""
        if "seeds" in changes and isinstance(changes["seeds"], int):
            if changes["seeds"] < 1:
                raise InvalidParameterError(f"seeds must be >= 1, got {changes['seeds']}")
            changes["seeds"] = tuple(range(changes["seeds"]))
        grids = tuple(dataclasses.replace(g, **changes) if g.name == name else g
                      for g in self.grids)
        self.grid(name)
        return dataclasses.replace(self, grids=grids)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "grids": [g.to_json() for g in self.grids],
                "defaults": self.defaults_dict, "episode": self.episode,
                "planner": self.planner, "results": self.results}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "SweepConfig":
        d = dict(data)
        d["grid"] = d.pop("grids", [])
        return cls.from_dict(d)


def load_config(path: str | os.PathLike) -> SweepConfig:
    """Read a sweep configuration from a TOML file.

    Raises
    ------
    ConfigError
        If the file is missing, is not TOML, or describes an invalid sweep.
    """
    p = Path(path)
    text = read_text(p, "configuration file", ConfigError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"configuration {p} is not valid TOML: {exc}") from None
    return SweepConfig.from_dict(data, base_dir=p.resolve().parent)


# --------------------------------------------------------------------------- default adapters


def _sim_key(spec: Mapping[str, Any]) -> str:
    from ..sim import EpisodeSpec

    return EpisodeSpec.from_json(dict(spec)).key()


def simulate(spec: Mapping[str, Any], plan: Mapping[str, Any] | None = None,
             series: bool = False) -> dict[str, Any]:
    """Episode function of the default sweeps: one MuJoCo transport episode.

    Parameters
    ----------
    spec : dict
        :class:`robocage.sim.EpisodeSpec` fields (JSON form).
    plan : dict or None
        :meth:`robocage.planner.Plan.to_json` output; ``None`` lets the episode plan itself.
    series : bool
        Include the downsampled time series in the result.
    """
    from ..sim import EpisodeSpec, run_episode

    es = EpisodeSpec.from_json(dict(spec))
    p = None
    if plan is not None:
        from ..planner import Plan

        p = Plan.from_json(dict(plan))
    out = run_episode(es, plan=p).to_json(series=series)
    if isinstance(out.get("series"), dict):
        out["series"] = {k: v for k, v in out["series"].items() if k in SERIES_FIELDS}
    return out


#: time series kept in the results file by :func:`simulate` (the report's figures use them)
SERIES_FIELDS = ("t", "pairs", "distances", "deviation", "tracking", "object_pose")

simulate.episode_key = _sim_key  # type: ignore[attr-defined]


def plan_object(obj: str, robots: int | None, *, robot_radius: float = 0.15,
                planar_mode: str = "band", robot_height: float = 0.28) -> dict[str, Any]:
    """Planner function of the default sweeps: :func:`robocage.planner.plan` as JSON.

    Parameters
    ----------
    obj : str
        Shape specification.
    robots : int or None
        Robot count, or ``None`` for the planner's least certified count.
    robot_radius, robot_height : float
        Robot size (m).
    planar_mode : {"band", "projection"}
    """
    from ..planner import plan
    from ..shapes import parse_shape

    shape = parse_shape(obj, mode=planar_mode, robot_height=robot_height)
    return plan(shape, robot_radius, robots=robots).to_json()


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class Task:
    """One episode to run.

    Attributes
    ----------
    key : str
        Episode key (the row key in the results file).
    spec : tuple of (str, value)
        Episode-spec fields (see :attr:`spec_dict`).
    label : str
        Robot-count label of the grid (``"least"``, ``"least+1"``, ``"4"``, ...).
    plan_key : str or None
        Key of the plan row the episode uses.
    series : bool
        Whether the episode stores its time series.
    error : str or None
        Set when the episode cannot run (its plan failed): it becomes an error row.
    """

    key: str
    spec: tuple[tuple[str, Any], ...]
    label: str
    plan_key: str | None = None
    series: bool = False
    error: str | None = None

    @property
    def spec_dict(self) -> dict[str, Any]:
        return dict(self.spec)


def _plan_key(cfg: SweepConfig, obj: str, request: str | int,
              defaults: Mapping[str, Any] | None = None) -> str:
    d = cfg.defaults_dict if defaults is None else defaults
    ident = {"planner": cfg.planner, "object": obj, "request": request,
             "robot_radius": d.get("robot_radius", 0.15),
             "planar_mode": d.get("planar_mode", "band"),
             "robot_height": d.get("robot_height", 0.28)}
    digest = hashlib.sha256(_dumps(ident).encode()).hexdigest()[:10]
    return f"plan|{obj}|{request}|{digest}"


def _planner_kwargs(d: Mapping[str, Any]) -> dict[str, Any]:
    kw = {k: d[k] for k in ("robot_radius", "planar_mode", "robot_height") if k in d}
    return kw


class _Planner:
    """Computes each (object, request) plan once, reusing plan rows already on disk."""

    def __init__(self, cfg: SweepConfig, known: Mapping[str, dict], write: Callable[[dict], None]):
        self.cfg = cfg
        self.known = dict(known)
        self.write = write
        self.fn = resolve_callable(cfg.planner) if cfg.planner else None
        self.computed = 0

    def get(self, obj: str, request: str | int, defaults: Mapping[str, Any]) -> dict:
        key = _plan_key(self.cfg, obj, request, defaults)
        row = self.known.get(key)
        if row is not None:
            return row
        if request != "least":  # the least plan already has this k: reuse it
            least = self.known.get(_plan_key(self.cfg, obj, "least", defaults))
            if least is not None and least.get("status") == "ok" and least["k"] == request:
                return least
        assert self.fn is not None
        t0 = time.perf_counter()
        robots = None if request == "least" else int(request)
        try:
            kwargs = _planner_kwargs(defaults)
            plan = _plain(self.fn(obj, robots, **kwargs))
            k = plan.get("k", plan.get("robots")) if isinstance(plan, dict) else None
            if isinstance(k, bool) or not isinstance(k, int):
                raise ConfigError(f"planner {self.cfg.planner!r} returned no integer 'k' "
                                  "or 'robots'")
            row = {"type": "plan", "key": key, "status": "ok", "object": obj,
                   "request": request, "k": k, "plan": plan, "error": None}
        except Exception as exc:  # noqa: BLE001 - a failed plan becomes an error row
            row = {"type": "plan", "key": key, "status": "error", "object": obj,
                   "request": request, "k": None, "plan": None, "error": _one_line(exc)}
        row["planar_mode"] = defaults.get("planar_mode", "band")
        row["plan_seconds"] = round(time.perf_counter() - t0, 4)
        self.computed += 1
        self.known[key] = row
        self.write(row)
        return row


def _paper_least(obj: str) -> int:
    from .claims import PAPER_LEAST_ROBOTS

    if obj not in PAPER_LEAST_ROBOTS:
        raise ConfigError(f"robots 'paper' needs a paper object (paper:a..d), got {obj!r}")
    return PAPER_LEAST_ROBOTS[obj]


def expand_tasks(cfg: SweepConfig, known_plans: Mapping[str, dict] | None = None,
                 write_plan: Callable[[dict], None] | None = None) -> list[Task]:
    """List the episodes of ``cfg`` (planning each (object, robot count) once).

    Parameters
    ----------
    cfg : SweepConfig
    known_plans : dict, optional
        Plan rows by key (e.g. read from the results file); they are not recomputed.
    write_plan : callable, optional
        Called with each newly computed plan row.

    Returns
    -------
    list of Task
        Unique by key, in grid order. Labels that resolve to the same robot count share
        one episode (the first label is kept).
    """
    planner = _Planner(cfg, known_plans or {}, write_plan or (lambda row: None))
    episode_fn = resolve_callable(cfg.episode)
    key_fn = getattr(episode_fn, "episode_key", None) or canonical_key
    tasks: dict[str, Task] = {}
    for grid in cfg.grids:
        defaults = {**cfg.defaults_dict, **dict(grid.defaults)}
        series_seeds = set(grid.seeds[: grid.series_seeds])
        for obj in grid.objects:
            resolved: list[tuple[str, int | None, str | None, str | None]] = []
            seen_k: set[Any] = set()
            for label in grid.robots:
                k, plan_key, error = _resolve_robots(cfg, planner, obj, label, defaults)
                mark = k if k is not None else f"?{label}"
                if mark in seen_k:
                    continue
                seen_k.add(mark)
                resolved.append((str(label), k, plan_key, error))
            for label, k, plan_key, error in resolved:
                for period in grid.periods:
                    for noise in grid.noises:
                        for seed in grid.seeds:
                            spec = {**defaults, "object": obj,
                                    "robots": k if k is not None else label,
                                    "period": period, "noise": noise, "seed": seed}
                            if error is None:
                                try:
                                    key = key_fn(spec)
                                except RobocageError as exc:
                                    raise ConfigError(f"invalid episode {spec}: {exc}") from None
                            else:
                                key = canonical_key(spec)
                            if key in tasks:
                                if seed in series_seeds and not tasks[key].series:
                                    tasks[key] = dataclasses.replace(tasks[key], series=True)
                                continue
                            tasks[key] = Task(key=key, spec=tuple(sorted(spec.items())),
                                              label=label, plan_key=plan_key,
                                              series=seed in series_seeds, error=error)
    return list(tasks.values())


def _resolve_robots(cfg: SweepConfig, planner: _Planner, obj: str, label: str | int,
                    defaults: Mapping[str, Any]) -> tuple[int | None, str | None, str | None]:
    """(k, plan key, error) for one robot-count label of one object."""
    if not cfg.planner:
        if not isinstance(label, int):
            raise ConfigError(f"robots {label!r} needs a planner (planner is empty)")
        return label, None, None
    if isinstance(label, int):
        k = label
    else:
        base, _, plus = label.partition("+")
        extra = int(plus) if plus else 0
        if base == "least":
            row = planner.get(obj, "least", defaults)
            if row["status"] != "ok":
                return None, row["key"], f"planning least robots for {obj} failed: {row['error']}"
            if extra == 0:
                return row["k"], row["key"], None
            k = row["k"] + extra
        else:
            k = _paper_least(obj) + extra
    row = planner.get(obj, k, defaults)
    if row["status"] != "ok":
        return k, row["key"], f"planning {k} robots for {obj} failed: {row['error']}"
    return k, row["key"], None


# --------------------------------------------------------------------------- results file


def read_results(path: str | os.PathLike, repair: bool = False) -> tuple[list[dict], int]:
    """Read the rows of a results file.

    Parameters
    ----------
    path : path
        JSON Lines file; a missing file has no rows.
    repair : bool
        Truncate the file after its last complete line (a killed run can leave half a line).

    Returns
    -------
    rows : list of dict
        In file order.
    dropped : int
        Number of lines that were not complete JSON objects (ignored).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        return [], 0
    except OSError as exc:
        raise ConfigError(f"cannot read results file {p}: {exc}") from None
    good_end = data.rfind(b"\n") + 1
    dropped = 0
    if good_end < len(data):
        dropped += 1  # truncated last line
        if repair:
            with open(p, "r+b") as fh:
                fh.truncate(good_end)
                fh.flush()
                os.fsync(fh.fileno())
    rows = []
    for line in data[:good_end].splitlines():
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            dropped += 1
            continue
        if isinstance(row, dict) and "type" in row:
            rows.append(row)
        else:
            dropped += 1
    return rows, dropped


class _Writer:
    """Appends rows to the results file: one line each, flushed and fsync'ed."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(path, "a", encoding="utf-8")
        try:
            import fcntl

            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        except OSError:
            self.fh.close()
            raise ConfigError(f"results file {path} is in use by another sweep") from None

    def write(self, row: Mapping[str, Any]) -> None:
        self.fh.write(_dumps(_plain(dict(row))) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()


def row_signature(row: Mapping[str, Any]) -> str:
    """The row as canonical JSON without machine-dependent fields (:data:`VOLATILE_FIELDS`)."""

    def strip(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {k: strip(x) for k, x in v.items() if k not in VOLATILE_FIELDS}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return _dumps(strip(dict(row)))


@dataclass(frozen=True)
class ResultSet:
    """The rows of a results file (last row per key wins).

    Attributes
    ----------
    path : str
    episodes : tuple of dict
        Episode rows sorted by key.
    plans : tuple of dict
        Plan rows sorted by key.
    config : dict or None
        The configuration of the latest run (its ``meta`` row), if any.
    dropped : int
        Lines that could not be read (a truncated last line, for instance).
    """

    path: str
    episodes: tuple[dict, ...]
    plans: tuple[dict, ...]
    config: dict | None = None
    dropped: int = 0

    @property
    def plan_by_key(self) -> dict[str, dict]:
        return {p["key"]: p for p in self.plans}

    def sweep_config(self) -> SweepConfig | None:
        """The :class:`SweepConfig` of the latest run, or ``None``."""
        return SweepConfig.from_json(self.config) if self.config else None

    def counts(self) -> dict[str, int]:
        ok = sum(1 for r in self.episodes if r.get("status") == "ok")
        return {"episodes": len(self.episodes), "ok": ok, "errors": len(self.episodes) - ok,
                "plans": len(self.plans), "dropped": self.dropped}

    def to_json(self) -> dict[str, Any]:
        return {"path": self.path, "counts": self.counts(), "config": self.config,
                "episodes": list(self.episodes), "plans": list(self.plans)}

    def plot(self, ax=None, **kwargs: Any):
        """Success rate per (object, robots, period); see :func:`robocage.viz.report.plot_success`."""
        from ..viz.report import plot_success

        return plot_success(self, ax=ax, **kwargs)


def load_results(path: str | os.PathLike) -> ResultSet:
    """Read a results file into a :class:`ResultSet`.

    Raises
    ------
    ConfigError
        If the file does not exist or holds no row.
    """
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"results file not found: {p}")
    rows, dropped = read_results(p)
    episodes: dict[str, dict] = {}
    plans: dict[str, dict] = {}
    config = None
    for row in rows:
        kind = row.get("type")
        if kind == "episode" and "key" in row:
            episodes[row["key"]] = row
        elif kind == "plan" and "key" in row:
            plans[row["key"]] = row
        elif kind == "meta":
            config = row.get("config", config)
    if not episodes and not plans:
        raise ConfigError(f"results file {p} holds no episode or plan row")
    return ResultSet(path=os.fspath(p), episodes=tuple(episodes[k] for k in sorted(episodes)),
                     plans=tuple(plans[k] for k in sorted(plans)), config=config,
                     dropped=dropped)


# --------------------------------------------------------------------------- execution


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group; only the parent handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _execute(episode: str, key: str, spec: dict, plan: dict | None, series: bool,
             label: str, plan_key: str | None) -> dict:
    """Run one episode in a worker; never raises for an episode error."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"type": "episode", "key": key, "spec": spec, "label": label,
                           "plan_key": plan_key, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    try:
        fn = resolve_callable(episode)
        result = fn(spec, plan, series=series)
        if not isinstance(result, Mapping):
            raise TypeError(f"episode function returned {type(result).__name__}, not a dict")
        row.update(status="ok", result=_plain(result), error=None)
        _dumps(row)  # fail here (in the worker) rather than in the writer
    except Exception as exc:  # noqa: BLE001 - an episode error becomes an error row
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        row.update(status="error", result=None, error=_one_line(exc) + where)
    row["wall_seconds"] = round(time.perf_counter() - t0, 4)
    return row


def _error_row(task: Task, message: str) -> dict:
    return {"type": "episode", "key": task.key, "spec": task.spec_dict, "label": task.label,
            "plan_key": task.plan_key, "status": "error", "result": None, "error": message,
            "wall_seconds": 0.0}


@dataclass(frozen=True)
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    results_path : str
    total : int
        Episodes in the configuration.
    skipped : int
        Episodes already in the results file (not rerun).
    ran : int
        Episodes finished in this call (ok + errors).
    ok, errors : int
    plans_computed : int
    interrupted : bool
        The sweep was stopped (Ctrl-C / SIGTERM); rerun to resume.
    wall_seconds : float
        Time spent running episodes (s), excluding planning.
    plan_seconds : float
        Time spent planning in the parent (s).
    workers : int
        Local worker processes (0 for a Dask cluster).
    scheduler : str or None
    """

    results_path: str
    total: int
    skipped: int
    ran: int
    ok: int
    errors: int
    plans_computed: int
    interrupted: bool
    wall_seconds: float
    plan_seconds: float
    workers: int
    scheduler: str | None

    @property
    def episodes_per_second(self) -> float:
        return self.ran / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def complete(self) -> bool:
        return not self.interrupted and self.skipped + self.ran == self.total

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["episodes_per_second"] = round(self.episodes_per_second, 4)
        d["complete"] = self.complete
        return d

    def plot(self, ax=None):
        """Bar chart of ok / error / skipped episodes (:func:`robocage.viz.report.plot_summary`)."""
        from ..viz.report import plot_summary

        return plot_summary(self, ax=ax)


class _Progress:
    def __init__(self, enabled: bool, total: int, skipped: int, name: str):
        self.bar = None
        self.ok = self.err = 0
        if not enabled or total == 0:
            return
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)

        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("{task.fields[status]}"),
                            TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
                            console=Console(stderr=True), transient=False)
        self.task = self.bar.add_task(f"{name} ({skipped} done before)", total=total,
                                      status="")
        self.bar.start()

    def advance(self, row: Mapping[str, Any]) -> None:
        if row.get("status") == "ok":
            self.ok += 1
        else:
            self.err += 1
        if self.bar is not None:
            self.bar.update(self.task, advance=1, status=f"ok {self.ok} err {self.err}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _task_args(cfg: SweepConfig, task: Task, plans: Mapping[str, dict]) -> tuple:
    plan_row = plans.get(task.plan_key) if task.plan_key else None
    plan = plan_row.get("plan") if plan_row else None
    return (cfg.episode, task.key, task.spec_dict, plan, task.series, task.label, task.plan_key)


def _run_local(cfg: SweepConfig, tasks: Sequence[Task], plans: Mapping[str, dict],
               workers: int, emit: Callable[[dict], None]) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("spawn")

    def new_pool(n: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init)

    def exit_codes(pool: ProcessPoolExecutor) -> list:
        procs = getattr(pool, "_processes", None) or {}
        return [p.exitcode for p in list(procs.values()) if p.exitcode not in (None, 0)]

    def kill(pool: ProcessPoolExecutor) -> None:
        procs = getattr(pool, "_processes", None) or {}
        for p in list(procs.values()):
            with contextlib.suppress(Exception):
                p.terminate()
        pool.shutdown(wait=False, cancel_futures=True)

    queue = deque(tasks)
    suspects: list[Task] = []
    window = max(2 * workers, 2)
    pool = new_pool(workers)
    inflight: dict = {}
    try:
        while queue or inflight or suspects:
            if suspects:
                # A worker died: rerun each episode that was in flight alone, so the one
                # that kills its worker is found and recorded, and the others still run.
                pool.shutdown(wait=True, cancel_futures=True)
                for task in suspects:
                    solo = new_pool(1)
                    try:
                        fut = solo.submit(_execute, *_task_args(cfg, task, plans))
                        procs = list((getattr(solo, "_processes", None) or {}).values())
                        try:
                            emit(fut.result())
                        except BrokenProcessPool:
                            for proc in procs:
                                proc.join(timeout=5)
                            codes = [proc.exitcode for proc in procs
                                     if proc.exitcode not in (None, 0)] or exit_codes(solo)
                            code = f" (exit code {codes[0]})" if codes else ""
                            emit(_error_row(task, f"worker process died while running this "
                                                  f"episode{code}"))
                        except Exception as exc:  # noqa: BLE001
                            emit(_error_row(task, _one_line(exc)))
                    finally:
                        kill(solo)
                suspects = []
                pool = new_pool(workers)
                continue
            broken = False
            while queue and len(inflight) < window and not broken:
                task = queue.popleft()
                try:
                    inflight[pool.submit(_execute, *_task_args(cfg, task, plans))] = task
                except BrokenProcessPool:  # a worker died since the last wait
                    broken = True
                    suspects.append(task)
            done = []
            if inflight and not broken:
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            for fut in done:
                task = inflight.pop(fut)
                try:
                    emit(fut.result())
                except BrokenProcessPool:
                    broken = True
                    suspects.append(task)
                except Exception as exc:  # noqa: BLE001 - e.g. unpicklable arguments
                    emit(_error_row(task, _one_line(exc)))
            if broken:
                for fut, task in inflight.items():
                    if fut.done() and not fut.cancelled() and fut.exception() is None:
                        emit(fut.result())  # finished before the pool broke
                    else:
                        suspects.append(task)
                inflight.clear()
    finally:
        kill(pool)


def _run_dask(cfg: SweepConfig, tasks: Sequence[Task], plans: Mapping[str, dict],
              scheduler: Any, emit: Callable[[dict], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise MissingDependencyError("--scheduler needs dask.distributed: "
                                     "pip install 'dask[distributed]'") from exc
    own = False
    if isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot connect to Dask scheduler {scheduler}: {exc}") from None
        own = True
    elif hasattr(scheduler, "submit"):
        client = scheduler
    elif hasattr(scheduler, "scheduler_address"):
        client = Client(scheduler, set_as_default=False)
        own = True
    else:
        raise ConfigError(f"scheduler must be an address or a distributed Client, got {scheduler!r}")
    futures = {}
    try:
        for task in tasks:
            fut = client.submit(_execute, *_task_args(cfg, task, plans), pure=False)
            futures[fut] = task
        suspects = []
        for fut in as_completed(list(futures), loop=client.loop):
            task = futures[fut]
            try:
                emit(fut.result())
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                if type(exc).__name__ == "KilledWorker":
                    suspects.append(task)  # it, or a task beside it, killed the worker
                else:
                    emit(_error_row(task, _one_line(exc)))
        # rerun each suspect alone: the one that kills its worker again is the culprit
        for task in suspects:
            fut = client.submit(_execute, *_task_args(cfg, task, plans), pure=False)
            futures[fut] = task
            try:
                emit(fut.result())
            except Exception as exc:  # noqa: BLE001
                if type(exc).__name__ == "KilledWorker":
                    emit(_error_row(task, "worker process died while running this episode "
                                          f"({_one_line(exc)})"))
                else:
                    emit(_error_row(task, _one_line(exc)))
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(pending)
        if own:
            with contextlib.suppress(Exception):
                client.close()


def run_sweep(config: SweepConfig, results: str | os.PathLike | None = None, *,
              workers: int | None = None, scheduler: Any = None, progress: bool = True,
              retry_errors: bool = False,
              on_row: Callable[[dict], None] | None = None) -> SweepSummary:
    """Run (or resume) a sweep, appending each finished episode to the results file.

    Parameters
    ----------
    config : SweepConfig
    results : path, optional
        Results file (JSON Lines); default :attr:`SweepConfig.results_path`.
    workers : int, optional
        Local worker processes (default: the number of CPUs, at most the number of episodes).
    scheduler : str or distributed.Client, optional
        ``"tcp://host:port"`` of an existing Dask scheduler (or a client/cluster object):
        episodes run there instead of the local pool.
    progress : bool
        Show a rich progress bar with the estimated time left.
    retry_errors : bool
        Rerun episodes whose row is an error (the new row supersedes the old one).
    on_row : callable, optional
        Called in the parent with every row written.

    Returns
    -------
    SweepSummary
        ``interrupted`` is true after Ctrl-C or SIGTERM; the rows written are kept.
    """
    path = Path(results) if results is not None else config.results_path
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
    writer = _Writer(path)  # lock first: no other sweep may append while we repair
    try:
        rows, _ = read_results(path, repair=True)
        done = {}
        plans: dict[str, dict] = {}
        for row in rows:
            if row.get("type") == "episode" and "key" in row:
                done[row["key"]] = row.get("status")
            elif row.get("type") == "plan" and row.get("status") == "ok":
                plans[row["key"]] = row
        writer.write({"type": "meta", "config": config.to_json(),
                      "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                      "version": _version()})
        t_plan = time.perf_counter()
        new_plans: list[dict] = []

        def write_plan(row: dict) -> None:
            writer.write(row)
            new_plans.append(row)

        tasks = expand_tasks(config, plans, write_plan)
        plan_seconds = time.perf_counter() - t_plan
        for row in new_plans:
            plans[row["key"]] = row
        todo = [t for t in tasks if t.key not in done
                or (retry_errors and done[t.key] != "ok")]
        skipped = len(tasks) - len(todo)
        counts = {"ok": 0, "error": 0}
        bar = _Progress(progress, len(todo), skipped, config.name)

        def emit(row: dict) -> None:
            writer.write(row)
            counts["ok" if row.get("status") == "ok" else "error"] += 1
            bar.advance(row)
            if on_row is not None:
                on_row(row)

        runnable = []
        for task in todo:
            if task.error is not None:
                emit(_error_row(task, task.error))
            else:
                runnable.append(task)
        n_workers = 0
        if scheduler is None:
            n_workers = workers or min(os.cpu_count() or 1, max(len(runnable), 1))
        interrupted = False
        t0 = time.perf_counter()
        try:
            with _sigterm_as_interrupt():
                if runnable:
                    if scheduler is None:
                        _run_local(config, runnable, plans, n_workers, emit)
                    else:
                        _run_dask(config, runnable, plans, scheduler, emit)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
        wall = time.perf_counter() - t0
    finally:
        writer.close()
    sched = scheduler if isinstance(scheduler, str) or scheduler is None else repr(scheduler)
    return SweepSummary(results_path=os.fspath(path), total=len(tasks), skipped=skipped,
                        ran=counts["ok"] + counts["error"], ok=counts["ok"],
                        errors=counts["error"], plans_computed=len(new_plans),
                        interrupted=interrupted, wall_seconds=round(wall, 4),
                        plan_seconds=round(plan_seconds, 4), workers=n_workers,
                        scheduler=sched)


def _version() -> str:
    from .. import __version__

    return __version__
