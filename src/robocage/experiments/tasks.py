"""Sweep tasks: the built-in episode and planner functions, planning, grid expansion, keys.

`expand_tasks` turns a `SweepConfig` into the list
of `Task` s to run. Every grid entry is checked on the way, before any episode runs:
the functions must be allowed (`robocage.experiments.registry`), every shape must parse,
every episode spec must be valid, and every (object, robot count) must plan. A plan that
fails is deterministic and needs no infrastructure, so it is a
`ConfigError` naming the grid entries, not a row of errors.

Plans are computed once per (object, robot count, robot size, planar mode) and reused from
the results file's ``"plan"`` rows.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

from .._json import dumps, plain
from ..config import EPISODE_DEFAULTS
from ..errors import ConfigError, RobocageError, StoredPlanError
from ..limits import check_limit
from ..versions import versions
from ._worker import one_line
from .config import SweepConfig
from .registry import BUILTIN_EPISODES, BUILTIN_PLANNERS, load_target, resolve_target

__all__ = ["Task", "simulate", "plan_object", "canonical_key", "expand_tasks",
           "SERIES_FIELDS"]

#: time series kept in the results file by `simulate` (the report's figures use them)
SERIES_FIELDS = ("t", "pairs", "distances", "deviation", "tracking", "object_pose")


def _spec_for_key(spec: Mapping[str, Any]) -> dict[str, Any]:
    # controller = "virtual" (the default) is left out of keys, so episodes of files
    # written before the controller axis keep their keys
    d = dict(spec)
    if d.get("controller") == "virtual":
        del d["controller"]
    return d


def canonical_key(spec: Mapping[str, Any]) -> str:
    """Return a stable key for an episode spec of an episode function without ``episode_key``.

    A readable prefix (object, robots, period, noise, seed) and a hash of the whole spec.

    Examples
    --------
    >>> a = {"object": "paper:a", "robots": 4, "period": 0.064, "noise": 0.01, "seed": 0}
    >>> canonical_key(a) == canonical_key({**a, "controller": "virtual"})
    True
    """
    d = _spec_for_key(spec)
    digest = hashlib.sha256(dumps(d, sort_keys=True).encode()).hexdigest()[:10]
    parts = [str(d.get(n)) for n in ("object", "robots", "period", "noise", "seed")]
    if "controller" in d:
        parts.append(str(d["controller"]))
    return "|".join(parts + [digest])


# --------------------------------------------------------------------------- built-ins


class _EpisodeInputs(NamedTuple):
    spec: Any  # robocage.sim.EpisodeSpec
    config: Any  # robocage.sim.episode.EpisodeConfig or None (the default)
    controller: str


class _Resolved(NamedTuple):
    robot_count: int
    plan_key: str | None


def _episode_inputs(spec: Mapping[str, Any]) -> _EpisodeInputs:
    """Return the simulation's inputs for a sweep spec (``controller`` mapped to the sim's mode)."""
    from dataclasses import fields

    from ..sim import EpisodeSpec
    from ..sim.control import ControlConfig

    d = dict(spec)
    controller = d.get("controller", "virtual")
    spec_fields = {f.name for f in fields(EpisodeSpec)}
    if "controller" not in spec_fields:
        d.pop("controller", None)
    try:
        es = EpisodeSpec.from_json(d)
    except RobocageError as exc:
        raise ConfigError(f"invalid episode spec: {exc}") from None
    config = None
    if "controller" not in spec_fields:
        if "mode" in {f.name for f in fields(ControlConfig)}:
            from ..sim.episode import EpisodeConfig

            config = EpisodeConfig(control=ControlConfig(**{"mode": controller}))
        elif controller != "virtual":
            raise ConfigError(f"controller {controller!r} is not available in this build of "
                              "the simulation (only 'virtual')")
    return _EpisodeInputs(spec=es, config=config, controller=controller)


def _sim_key(spec: Mapping[str, Any]) -> str:
    inputs = _episode_inputs(spec)
    key = inputs.spec.key()
    return key if inputs.controller == "virtual" else f"{key}-{inputs.controller}"


def simulate(spec: Mapping[str, Any], plan: Mapping[str, Any] | None = None,
             series: bool = False) -> dict[str, Any]:
    """Episode function of the default sweeps: one MuJoCo transport episode.

    Parameters
    ----------
    spec : dict
        `robocage.sim.EpisodeSpec` fields (JSON form) and ``controller``.
    plan : dict or None
        `robocage.planner.Plan.to_json` output; ``None`` lets the episode plan itself.
    series : bool
        Include the downsampled time series (`SERIES_FIELDS`) in the result.
    """
    from ..sim import run_episode

    inputs = _episode_inputs(spec)
    p = None
    if plan is not None:
        from ..planner import Plan

        p = Plan.from_json(dict(plan))
    kwargs = {"config": inputs.config} if inputs.config is not None else {}
    out = run_episode(inputs.spec, plan=p, **kwargs).to_json(series=series)
    out.setdefault("controller", inputs.controller)
    if isinstance(out.get("series"), dict):
        out["series"] = {k: v for k, v in out["series"].items() if k in SERIES_FIELDS}
    return out


simulate.episode_key = _sim_key  # type: ignore[attr-defined]


def plan_object(shape_spec: str, robot_count: int | None, *,
                robot_radius: float = EPISODE_DEFAULTS.robot_radius,
                planar_mode: str = EPISODE_DEFAULTS.planar_mode,
                robot_height: float = EPISODE_DEFAULTS.robot_height) -> dict[str, Any]:
    """Planner function of the default sweeps: `robocage.planner.plan` as JSON.

    Parameters
    ----------
    shape_spec : str
        Shape specification.
    robot_count : int or None
        Robot count, or ``None`` for the planner's least certified count.
    robot_radius, robot_height : float
        Robot size (m).
    planar_mode : {"band", "projection"}
    """
    from ..planner import plan
    from ..shapes import parse_shape

    shape = parse_shape(shape_spec, mode=planar_mode, robot_height=robot_height)
    return plan(shape, robot_radius, robot_count=robot_count).to_json()


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class Task:
    """One episode to run.

    Attributes
    ----------
    key : str
        Episode key (the row key in the results file).
    spec : tuple of (str, value)
        Episode-spec fields (see `spec_dict`).
    label : str
        Robot-count label of the grid (``"least"``, ``"least+1"``, ``"4"``, ...).
    plan_key : str or None
        Key of the plan row the episode uses.
    series : bool
        Whether the episode stores its time series.
    grid : str
        Name of the grid the episode came from (the first one, if several).
    """

    key: str
    spec: tuple[tuple[str, Any], ...]
    label: str
    plan_key: str | None = None
    series: bool = False
    grid: str = "main"

    @property
    def spec_dict(self) -> dict[str, Any]:
        """The episode spec as a dict."""
        return dict(self.spec)


def plan_count(plan: Any) -> int | None:
    """Return the robot count of a planner's JSON (``robot_count``; older ``k`` / ``robots``)."""
    if not isinstance(plan, Mapping):
        return None
    for name in ("robot_count", "k", "robots"):
        v = plan.get(name)
        if isinstance(v, int) and not isinstance(v, bool):
            return v
    return None


class _Planner:
    """Computes each (object, request) plan once, reusing plan rows already on disk."""

    def __init__(self, cfg: SweepConfig, target: str, known: Mapping[str, dict],
                 write: Callable[[dict], None], source: str = "results file"):
        self.cfg = cfg
        self.target = target
        self.known = dict(known)
        self.write = write
        self.fn = load_target(target)
        self.computed = 0
        self.source = source
        self.verified: set[str] = set()

    def reuse(self, row: dict, obj: str, count: int | None,
              defaults: Mapping[str, Any]) -> dict:
        """Return a stored plan row after re-certifying it (built-in planner only).

        Raises `StoredPlanError` naming the file, line and key.
        """
        key = row.get("key")
        if self.target not in BUILTIN_PLANNERS.values() or key in self.verified:
            return row
        from ..planner import Plan
        from ..planner.verify import verify_plan
        from ..shapes import parse_shape

        line = getattr(row, "line", None)
        where = (f"{self.source}{f' line {line}' if line else ''} (plan row {key!r})")
        hint = "delete that row, or use a new results file"
        try:
            plan = Plan.from_json(dict(row.get("plan") or {}))
        except RobocageError as exc:
            raise StoredPlanError(f"{where}: {exc}; {hint}") from None
        shape = parse_shape(obj, mode=EPISODE_DEFAULTS.get(defaults, "planar_mode"),
                            robot_height=EPISODE_DEFAULTS.get(defaults, "robot_height"))
        verify_plan(plan, where, shape=shape, robot_radius=EPISODE_DEFAULTS.get(defaults, "robot_radius"),
                    robot_count=count if count is not None else row.get("robot_count"),
                    hint=hint)
        if plan_count(row.get("plan")) != row.get("robot_count"):
            raise StoredPlanError(f"{where}: the row says {row.get('robot_count')} robots, "
                                  f"its plan {plan.robot_count}; {hint}")
        self.verified.add(str(key))
        return row

    def key(self, obj: str, request: str | int, defaults: Mapping[str, Any]) -> str:
        ident = {"planner": self.target, "object": obj, "request": request,
                 "robot_radius": EPISODE_DEFAULTS.get(defaults, "robot_radius"),
                 "planar_mode": EPISODE_DEFAULTS.get(defaults, "planar_mode"),
                 "robot_height": EPISODE_DEFAULTS.get(defaults, "robot_height"),
                 "planner_version": versions()["planner"]}
        digest = hashlib.sha256(dumps(ident, sort_keys=True).encode()).hexdigest()[:10]
        return f"plan|{obj}|{request}|{digest}"

    def get(self, obj: str, request: str | int, defaults: Mapping[str, Any]) -> dict:
        """Return the plan row (``status`` ok), or raise `ConfigError` with the reason."""
        key = self.key(obj, request, defaults)
        row = self.known.get(key)
        if row is not None and row.get("status") == "ok":
            return self.reuse(row, obj, None if request == "least" else int(request), defaults)
        if request != "least":  # the least plan already has this count: reuse it
            least = self.known.get(self.key(obj, "least", defaults))
            if least is not None and least.get("status") == "ok" \
                    and least.get("robot_count") == request:
                return self.reuse(least, obj, int(request), defaults)
        t0 = time.perf_counter()
        count = None if request == "least" else int(request)
        kwargs = {k: defaults[k] for k in ("robot_radius", "planar_mode", "robot_height")
                  if k in defaults}
        try:
            plan = plain(self.fn(obj, count, **kwargs))
        except Exception as exc:  # noqa: BLE001 - any planner failure is reported as config
            what = "the least robot count" if count is None else f"{count} robots"
            raise ConfigError(f"{obj} with {what}: {one_line(exc)}") from None
        k = plan_count(plan)
        if k is None:
            raise ConfigError(f"planner {self.cfg.planner!r} returned no integer 'robot_count'")
        row = {"type": "plan", "key": key, "status": "ok", "shape_spec": obj,
               "request": request, "robot_count": k, "plan": plan, "error": None,
               "planar_mode": EPISODE_DEFAULTS.get(defaults, "planar_mode"),
               "plan_seconds": round(time.perf_counter() - t0, 4), "versions": versions()}
        self.computed += 1
        self.known[key] = row
        self.write(row)
        return row


def _paper_least(obj: str) -> int:
    from .claims import PAPER_LEAST_ROBOTS

    if obj not in PAPER_LEAST_ROBOTS:
        raise ConfigError(f"robots 'paper' needs a paper object (paper:a..d), got {obj!r}")
    return PAPER_LEAST_ROBOTS[obj]


def _resolve_robots(planner: _Planner | None, obj: str, label: str | int,
                    defaults: Mapping[str, Any]) -> _Resolved:
    """Return the robot count and plan key of one robot-count label of one object."""
    if planner is None:
        if not isinstance(label, int):
            raise ConfigError(f"robots {label!r} needs a planner (planner is empty)")
        return _Resolved(robot_count=label, plan_key=None)
    if isinstance(label, int):
        k = label
    else:
        base, _, plus = label.partition("+")
        extra = int(plus) if plus else 0
        if base == "least":
            row = planner.get(obj, "least", defaults)
            if extra == 0:
                return _Resolved(robot_count=row["robot_count"], plan_key=row["key"])
            k = row["robot_count"] + extra
        else:
            k = _paper_least(obj) + extra
    try:
        check_limit("robot_count", k)
    except RobocageError as exc:
        raise ConfigError(f"{obj} with {k} robots: {exc}") from None
    row = planner.get(obj, k, defaults)
    return _Resolved(robot_count=k, plan_key=row["key"])


def _check_shapes(cfg: SweepConfig) -> None:
    from ..shapes import parse_shape

    for grid in cfg.grids:
        d = {**cfg.defaults_dict, **dict(grid.defaults)}
        for obj in grid.objects:
            try:
                parse_shape(obj, mode=EPISODE_DEFAULTS.get(d, "planar_mode"),
                            robot_height=EPISODE_DEFAULTS.get(d, "robot_height"))
            except RobocageError as exc:
                raise ConfigError(f"grid {grid.name!r}: object {obj!r}: {exc}") from None


def expand_tasks(cfg: SweepConfig, known_plans: Mapping[str, dict] | None = None,
                 write_plan: Callable[[dict], None] | None = None, *,
                 allow_code: bool = False, plans_source: str = "results file") -> list[Task]:
    """List the episodes of ``cfg``, checking every grid entry and planning each once.

    Parameters
    ----------
    cfg : SweepConfig
    known_plans : dict, optional
        Plan rows by key (e.g. read from the results file); they are not recomputed.
    write_plan : callable, optional
        Called with each newly computed plan row.
    allow_code : bool
        Let the configuration name any ``module:function`` (it is trusted as code; also
        when ``cfg.allow_code``).
    plans_source : str
        Where ``known_plans`` were read (``"results file r.jsonl"``), for messages. Each
        stored plan of the built-in planner is re-certified before it is used
        (`robocage.planner.verify.verify_plan`).

    Returns
    -------
    list of Task
        Unique by key, in grid order. Labels that resolve to the same robot count share
        one episode (the first label is kept).

    Raises
    ------
    ConfigError
        If a function is not allowed, a shape does not parse, a spec is invalid, or a plan
        fails (all failing entries are named).
    StoredPlanError
        If a stored plan does not re-certify (its file, line and key are named).
    """
    allow_code = bool(allow_code or cfg.allow_code)
    episode = resolve_target(cfg.episode, "episode", allow_code=allow_code)
    planner_target = (resolve_target(cfg.planner, "planner", allow_code=allow_code)
                      if cfg.planner else "")
    if episode in BUILTIN_EPISODES.values() or planner_target in BUILTIN_PLANNERS.values():
        _check_shapes(cfg)
    planner = (_Planner(cfg, planner_target, known_plans or {}, write_plan or (lambda _: None),
                        plans_source) if planner_target else None)
    key_fn = getattr(load_target(episode), "episode_key", None) or canonical_key
    tasks: dict[str, Task] = {}
    failures: list[str] = []
    for grid in cfg.grids:
        defaults = {**cfg.defaults_dict, **dict(grid.defaults)}
        series_seeds = set(grid.seeds[: grid.series_seeds])
        for obj in grid.objects:
            resolved: dict[int, tuple[str, str | None]] = {}
            for label in grid.robots:
                try:
                    k, plan_key = _resolve_robots(planner, obj, label, defaults)
                except ConfigError as exc:
                    failures.append(f"grid {grid.name!r}, robots {label!r}: {exc}")
                    continue
                resolved.setdefault(k, (str(label), plan_key))
            for k, (label, plan_key) in resolved.items():
                for spec in _specs(grid, defaults, obj, k):
                    try:
                        key = key_fn(spec)
                    except RobocageError as exc:
                        raise ConfigError(f"grid {grid.name!r}: invalid episode {spec}: "
                                          f"{exc}") from None
                    series = spec["seed"] in series_seeds
                    if key in tasks:
                        if series and not tasks[key].series:
                            tasks[key] = dataclasses.replace(tasks[key], series=True)
                        continue
                    tasks[key] = Task(key=key, spec=tuple(sorted(spec.items())), label=label,
                                      plan_key=plan_key, series=series, grid=grid.name)
    if failures:
        more = f" (and {len(failures) - 3} more)" if len(failures) > 3 else ""
        raise ConfigError(f"{len(failures)} grid entr{'y' if len(failures) == 1 else 'ies'} "
                          f"cannot be planned: {'; '.join(failures[:3])}{more}")
    return list(tasks.values())


def _specs(grid: Any, defaults: Mapping[str, Any], obj: str, k: int):
    # the default controller ("virtual") is left out of the spec: specs, and so keys, of
    # virtual episodes are those of files written before the controller axis
    for controller in grid.controllers:
        extra = {} if controller == "virtual" else {"controller": controller}
        for period in grid.periods:
            for noise in grid.noises:
                for seed in grid.seeds:
                    yield {**defaults, "object": obj, "robots": k, **extra,
                           "period": period, "noise": noise, "seed": seed}
