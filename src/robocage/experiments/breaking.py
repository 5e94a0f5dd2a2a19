"""What breaks a cage: push the control error (or the leader's speed) until transport fails.

For each paper object at its least robot count ``k`` and at ``k + 1``, the control error
sigma (``noise``, m; at the paper's shortest period, 64 ms) is increased, and separately the
leader speed (``leader_speed``, m/s; at 256 ms and 1 cm noise), until the success rate falls
below 50 %. Each search evaluates a coarse
geometric grid, then bisects (geometric midpoints) the bracket between the last value that
still succeeds and the first that fails, every point with >= 10 seeds.

Every round of every search runs through the sweep machinery
(`robocage.experiments.run_sweep`) into one results file, ``breaking/results.jsonl``:
episodes already there are skipped, so an interrupted run resumes where it stopped and
gives the same answer.

At the breaking point (the smallest value whose success rate is below 50 %) the result
records the measured max formation error (median over its finished episodes) and its ratio
to the plan's certified eps*. eps* is a sufficient tolerance: an escape through a gap
between the robots (``escape_kind = "planar"``) whose formation error stayed below eps*
would contradict the certificate and is reported as a finding. Only planar escapes enter
that comparison; vertical escapes, tunnelling, jams and timeouts are listed by kind.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._json import SCHEMA_VERSION, dumps, plain
from .._result import ResultMixin, as_axes
from ..config import PAPER
from ..errors import InvalidParameterError
from .controlled import (
    EPISODE,
    controller_supported,
    has_controller_axis,
    run_trusted_sweep,
    simulate_controlled,
)
from .rows import episode_fields, eps_text, first_of, fmt, is_capped, round6

__all__ = [
    "AXES",
    "REDUCED_AXES",
    "BREAK_RATE",
    "PointStats",
    "BreakingRow",
    "BreakingResult",
    "BreakingOptions",
    "next_values",
    "breaking_point",
    "breaking_search",
    "run_breaking_experiment",
    "simulate_controlled",
    "controller_supported",
]

#: success rate below which a point counts as broken
BREAK_RATE = 0.5
#: coarse grids of the two searched quantities: sigma (m) and the leader speed (m/s)
AXES = {"noise": (0.01, 0.03, 0.09, 0.27, 0.81), "leader_speed": (0.25, 0.5, 1.0, 2.0, 4.0)}
#: the grid of the reduced (demo) run
REDUCED_AXES = {"noise": (0.05, 0.2, 0.8), "leader_speed": (0.25, 1.0, 4.0)}


# --------------------------------------------------------------------------- the search


@dataclass(frozen=True)
class PointStats:
    """Finished episodes at one value of the searched quantity.

    Attributes
    ----------
    value : float
        sigma (m) or leader speed (m/s).
    n, successes : int
    outcomes, escape_kinds : dict
        Counts by outcome and by escape kind.
    max_errors : tuple of float
        Max formation error (m) of every finished episode.
    planar_errors : tuple of float
        Max formation error (m) of the planar escapes.
    """

    value: float
    n: int
    successes: int
    outcomes: Mapping[str, int] = dataclasses.field(default_factory=dict)
    escape_kinds: Mapping[str, int] = dataclasses.field(default_factory=dict)
    max_errors: tuple[float, ...] = ()
    planar_errors: tuple[float, ...] = ()

    @property
    def rate(self) -> float | None:
        """Success rate, ``None`` without finished episodes."""
        return self.successes / self.n if self.n else None

    def broken(self, threshold: float = BREAK_RATE) -> bool:
        """Success rate below ``threshold`` (no data is not broken)."""
        return self.n > 0 and self.successes < threshold * self.n

    def to_json(self) -> dict[str, Any]:
        """Plain JSON."""
        return plain(dataclasses.asdict(self) | {"rate": self.rate})


def breaking_point(points: Mapping[float, PointStats],
                   threshold: float = BREAK_RATE) -> tuple[float | None, float | None]:
    """``(last value that holds, first value that breaks)`` below the first break.

    The first is ``None`` when the smallest value already breaks, the second when nothing
    breaks.
    """
    vals = sorted(v for v, p in points.items() if p.n > 0)
    fail = next((v for v in vals if points[v].broken(threshold)), None)
    below = [v for v in vals if fail is None or v < fail]
    return (below[-1] if below else None), fail


def next_values(points: Mapping[float, PointStats], grid: Sequence[float], steps: int,
                threshold: float = BREAK_RATE) -> list[float]:
    """List the values a search evaluates next: the grid first, then bisection midpoints.

    ``steps`` bisections at most (geometric midpoints); ``[]`` when the search is done.
    """
    missing = [float(v) for v in grid if float(v) not in points]
    if missing:
        return missing
    lo, hi = breaking_point(points, threshold)
    done = len(points) - len(set(map(float, grid)))
    if lo is None or hi is None or done >= steps:
        return []
    mid = math.sqrt(lo * hi) if lo > 0 else (lo + hi) / 2
    return [] if mid in points else [round(mid, 9)]


def breaking_search(evaluate: Callable[[list[tuple[Any, float]]], Mapping[tuple[Any, float], PointStats]],
                    searches: Mapping[Any, Sequence[float]], steps: int = 3,
                    threshold: float = BREAK_RATE) -> dict[Any, dict[float, PointStats]]:
    """Run several breaking searches in rounds, each round evaluated as one batch.

    Parameters
    ----------
    evaluate : callable
        Called with the round's ``[(search id, value), ...]``; returns a
        `PointStats` for each.
    searches : dict
        Search id -> its coarse grid of values (ascending).
    steps : int
        Bisection steps after the grid.

    Returns
    -------
    dict
        Search id -> value -> `PointStats`.
    """
    points: dict[Any, dict[float, PointStats]] = {s: {} for s in searches}
    while True:
        batch = [(s, v) for s, grid in searches.items()
                 for v in next_values(points[s], grid, steps, threshold)]
        if not batch:
            return points
        got = evaluate(batch)
        for s, v in batch:
            points[s][v] = got.get((s, v)) or PointStats(v, 0, 0)


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class BreakingRow:
    """One search: where the cage of one (object, robot count, axis) broke.

    Attributes
    ----------
    label, shape_spec, controller, axis : str
    robot_label : str
        ``"least"`` or ``"least+1"``.
    robot_count : int or None
    period : float
        Control period (s) of the search.
    eps_star : float or None
        Certified eps* (m) of the plan; ``eps_star_capped`` when it is the cap of the test.
    holds_at, breaking_value : float or None
        Last value that held and first that broke (m for sigma, m/s for speed).
    error_at_breaking : float or None
        Median max formation error (m) of the episodes at the breaking value.
    ratio : float or None
        ``error_at_breaking / eps_star``.
    planar_below_eps : int
        Planar escapes whose max formation error stayed below eps* (a finding).
    failures : dict
        Failures over the whole search by kind (planar, vertical, tunnelling, jammed, ...).
    verdict : str
    points : tuple of PointStats
    """

    label: str
    shape_spec: str
    controller: str
    axis: str
    robot_label: str
    robot_count: int | None
    period: float
    eps_star: float | None
    eps_star_capped: bool
    holds_at: float | None
    breaking_value: float | None
    error_at_breaking: float | None
    ratio: float | None
    planar_below_eps: int
    failures: Mapping[str, int]
    verdict: str
    points: tuple[PointStats, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (vocabulary names)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["points"] = [p.to_json() for p in self.points]
        return plain(d)


def _verdict(eps: float | None, broke: float | None, planar: Sequence[float],
             failures: Mapping[str, int], axis: str, hi: float) -> tuple[str, int]:
    if eps is None:
        return "no certified eps*: not compared", 0
    below = sum(1 for e in planar if e < eps)
    if below:
        return (f"finding: {below} planar escape(s) with formation error below eps* "
                "(eps* should be sufficient; investigate)"), below
    if broke is None:
        return f"did not break up to {axis} = {hi:g}", 0
    if planar:
        return (f"eps* held: every planar escape had formation error >= eps* "
                f"(smallest {min(planar) / eps:.2g} x eps*)"), 0
    other = ", ".join(f"{n} {k}" for k, n in sorted(failures.items())) or "none"
    return f"no planar escape (failures: {other}): eps* not compared", 0


def _row(search: Mapping[str, Any], pts: Mapping[float, PointStats], plan: Mapping[str, Any],
         radius: float) -> BreakingRow:
    lo, hi = breaking_point(pts)
    eps = plan.get("eps_star", plan.get("tolerance"))
    eps = float(eps) if isinstance(eps, (int, float)) and not isinstance(eps, bool) else None
    at = pts.get(hi) if hi is not None else None
    err = float(np.median(at.max_errors)) if at is not None and at.max_errors else None
    planar = [e for p in pts.values() for e in p.planar_errors]
    failures: Counter = Counter()
    for p in pts.values():
        for k, n in p.outcomes.items():
            if k not in ("delivered", "escaped"):
                failures[k] += n
        for k, n in p.escape_kinds.items():
            failures[k] += n
    verdict, below = _verdict(eps, hi, planar, failures, search["axis"], max(pts) if pts else 0)
    k = first_of(plan, "robot_count", "k", "robots")
    return BreakingRow(
        label=f"{search['shape_spec']} {search['robots']} {search['axis']}",
        shape_spec=search["shape_spec"], controller=search["controller"], axis=search["axis"],
        robot_label=search["robots"], robot_count=k if isinstance(k, int) else None,
        period=search["period"], eps_star=eps,
        eps_star_capped=is_capped(eps, radius, plan.get("eps_star_capped")), holds_at=lo,
        breaking_value=hi, error_at_breaking=err,
        ratio=None if err is None or not eps else err / eps, planar_below_eps=below,
        failures=dict(sorted(failures.items())), verdict=verdict,
        points=tuple(pts[v] for v in sorted(pts)))


@dataclass(frozen=True)
class BreakingResult(ResultMixin):
    """The breaking analysis: one `BreakingRow` per search, a verdict per object.

    Attributes
    ----------
    rows : tuple of BreakingRow
    objects : dict
        Object -> verdict on whether eps* predicts where its cage breaks.
    seeds : int
        Seeds per evaluated point.
    results_path : str
        The sweep results file (resumable).
    robot_radius : float
        Robot radius (m).
    """

    rows: tuple[BreakingRow, ...]
    objects: Mapping[str, str]
    seeds: int
    results_path: str
    robot_radius: float = PAPER.robot_radius

    def __repr__(self) -> str:
        return (f"BreakingResult({len(self.rows)} rows, objects={dict(self.objects)!r}, "
                f"seeds={self.seeds})")

    def to_json(self) -> dict[str, Any]:
        """Plain JSON with ``schema_version``."""
        return plain({"schema_version": SCHEMA_VERSION, "seeds": self.seeds,
                      "break_rate": BREAK_RATE, "results_path": self.results_path,
                      "robot_radius": self.robot_radius, "objects": dict(self.objects),
                      "rows": [r.to_json() for r in self.rows]})

    def plot(self, ax: Any = None, **kw: Any) -> Any:
        """eps*, breaking sigma and the error at breaking (`robocage.viz.report.plot_breaking`)."""
        from ..viz.report import plot_breaking

        out = plot_breaking([r.to_json() for r in self.rows], ax=ax, **kw)
        return ax if ax is not None else as_axes(out)

    def table(self) -> str:
        """Format the result as a Markdown table plus the per-object verdicts."""
        head = ("object", "k", "axis", "controller", "eps* (m)", "holds at", "breaks at",
                "max formation error at breaking (m)", "error / eps*", "failures", "verdict")
        lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for r in self.rows:
            fails = ", ".join(f"{n} {k}" for k, n in r.failures.items()) or "-"
            lines.append("| " + " | ".join([
                r.shape_spec, f"{fmt(r.robot_count)} ({r.robot_label})", r.axis, r.controller,
                eps_text(r.eps_star, r.eps_star_capped, self.robot_radius), fmt(r.holds_at),
                fmt(r.breaking_value), fmt(r.error_at_breaking), fmt(r.ratio, 3), fails,
                r.verdict]) + " |")
        lines += [""] + [f"- {o}: {v}" for o, v in self.objects.items()]
        return "\n".join(lines) + "\n"


def _object_verdict(rows: Sequence[BreakingRow]) -> str:
    if any(r.planar_below_eps for r in rows):
        return "eps* did NOT predict breaking: planar escape(s) below eps* (a finding)"
    held = [r for r in rows if r.verdict.startswith("eps* held")]
    if held:
        ratios = [r.ratio for r in held if r.ratio is not None]
        lo, hi = (f"{min(ratios):.2g}", f"{max(ratios):.2g}") if ratios else ("", "")
        span = (f" (broke at {lo} x eps*)" if lo == hi else f" (broke at {lo}-{hi} x eps*)"
                ) if ratios else ""
        return "eps* is a safe, sufficient predictor: no planar escape below it" + span
    return "not compared: no planar escape in the searched range"


# --------------------------------------------------------------------------- the experiment


def _stats(value: float, fields: Sequence[Mapping[str, Any]]) -> PointStats:
    ok = [f for f in fields if f["status"] == "ok"]
    return PointStats(
        value=value, n=len(ok), successes=sum(bool(f["success"]) for f in ok),
        outcomes=dict(Counter(f["outcome"] for f in ok)),
        escape_kinds=dict(Counter(f["escape_kind"] for f in ok if f["outcome"] == "escaped")),
        max_errors=tuple(f["max_formation_error"] for f in ok
                         if f["max_formation_error"] is not None),
        planar_errors=tuple(f["max_formation_error"] for f in ok
                            if f["escape_kind"] == "planar"
                            and f["max_formation_error"] is not None))


@dataclass(frozen=True)
class BreakingOptions:
    """What the breaking analysis searches (see `run_breaking_experiment`).

    Attributes
    ----------
    objects, robots, axes : tuple of str or None
        Paper objects, robot-count labels (``"least"``, ``"least+1"``) and searched
        quantities (``"noise"``, ``"leader_speed"``); ``None``: the defaults.
    controller : str or None
        ``"leader"`` (default when the simulation has it) or ``"virtual"``.
    steps : int or None
        Bisection steps after the grid (default 3; 1 when reduced).
    episode, planner : str or None
        ``"module:function"`` of the sweep (tests pass cheap synthetic functions).
    grids : dict or None
        Coarse grid per axis (default `AXES`).
    """

    objects: Sequence[str] | None = None
    robots: Sequence[str] = ("least", "least+1")
    axes: Sequence[str] | None = None
    controller: str | None = None
    steps: int | None = None
    episode: str = EPISODE
    planner: str | None = None
    grids: Mapping[str, Sequence[float]] | None = None


def run_breaking_experiment(out_dir: str | os.PathLike = "out/breaking", seeds: int = 10,
                            reduced: bool = False, *, workers: int | None = None,
                            scheduler: Any = None, progress: bool = True,
                            figures: bool = True, verbose: bool = False,
                            **options: Any) -> BreakingResult:
    """Run (or resume) the breaking analysis.

    Writes ``breaking.json``, ``breaking.md`` and ``breaking.png`` to ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Results (``results.jsonl``, resumable) and the outputs go here.
    seeds : int
        Seeds per evaluated point (>= 10).
    reduced : bool
        Demo version: the prism only, its least k, sigma only, a 3-point grid
        (`REDUCED_AXES`) and one bisection step.
    workers, scheduler, progress, verbose :
        As for `robocage.experiments.run_sweep`.
    figures : bool
        Write ``breaking.png``.
    **options
        `BreakingOptions` fields.
    """
    try:
        opt = BreakingOptions(**options)
    except TypeError:
        raise InvalidParameterError(f"unknown breaking option(s): {', '.join(sorted(options))}"
                                    ) from None
    objects, robots, axes, controller = opt.objects, opt.robots, opt.axes, opt.controller
    steps, episode, planner, grids = opt.steps, opt.episode, opt.planner, opt.grids
    from .sweep import SweepConfig, load_results

    axis_ok = has_controller_axis()

    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 10:
        raise InvalidParameterError(f"seeds must be an integer >= 10 (a point needs 10 "
                                    f"seeds), got {seeds!r}")
    objs = tuple(objects or (("paper:b",) if reduced else ("paper:a", "paper:b", "paper:c",
                                                           "paper:d")))
    rob = tuple(robots) if not reduced else ("least",)
    ax_names = tuple(axes or (("noise",) if reduced else ("noise", "leader_speed")))
    if any(a not in AXES for a in ax_names):
        raise InvalidParameterError(f"axes must be among {', '.join(AXES)}, got {ax_names!r}")
    grid_of = {a: tuple((grids or {}).get(a, (REDUCED_AXES if reduced else AXES)[a]))
               for a in ax_names}
    if controller is None:
        controller = "leader" if episode != EPISODE or controller_supported("leader") \
            else "virtual"
    n_steps = (1 if reduced else 3) if steps is None else int(steps)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    searches: dict[tuple[str, str, str], dict[str, Any]] = {
        (o, r, a): {"shape_spec": o, "robots": r, "axis": a, "controller": controller,
                    "period": PAPER.periods[0] if a == "noise" else PAPER.periods[2]}
        for o in objs for r in rob for a in ax_names}
    radius = PAPER.robot_radius

    def evaluate(batch: list[tuple[Any, float]]) -> dict[tuple[Any, float], PointStats]:
        grids_cfg = []
        for i, (sid, v) in enumerate(batch):
            s = searches[sid]
            noise = v if s["axis"] == "noise" else PAPER.control_noise
            d: dict[str, Any] = {}
            if s["axis"] == "leader_speed":
                d["leader_speed"] = v
            g: dict[str, Any] = {"name": f"b{i}", "objects": [s["shape_spec"]],
                                 "robots": [s["robots"]], "periods": [s["period"]],
                                 "noises": [noise], "seeds": seeds, "series_seeds": 0}
            if axis_ok:
                g["controllers"] = [controller]
            elif controller != "virtual":
                d["controller"] = controller
            if d:
                g["defaults"] = d
            grids_cfg.append(g)
        cfg_d: dict[str, Any] = {"name": "breaking", "episode": episode, "grid": grids_cfg,
                                 "defaults": {"robot_radius": radius,
                                              "robot_height": PAPER.robot_height}}
        if planner is not None:
            cfg_d["planner"] = planner
        summary = run_trusted_sweep(SweepConfig.from_dict(cfg_d), results, workers=workers,
                             scheduler=scheduler, progress=progress, verbose=verbose)
        if getattr(summary, "interrupted", False):
            raise KeyboardInterrupt
        rs = load_results(results)
        speeds = {r.get("key"): _speed(r) for r in rs.episodes}
        got = {}
        for sid, v in batch:
            s = searches[sid]
            noise = v if s["axis"] == "noise" else PAPER.control_noise
            speed = v if s["axis"] == "leader_speed" else None
            fs = [f for f in map(episode_fields, rs.episodes) if f is not None
                  and f["label"] == s["robots"] and f["object"] == s["shape_spec"]
                  and round6(f["period"]) == round6(s["period"]) and round6(f["noise"]) == round6(noise)
                  and f["controller"] == controller]
            fs = [f for f in fs if speeds.get(f["key"]) == (None if speed is None
                                                            else round6(speed))]
            got[(sid, v)] = _stats(v, fs)
        plans.update(_plans_for(rs, searches))
        return got

    plans: dict[Any, Mapping[str, Any]] = {}
    pts = breaking_search(evaluate, {sid: grid_of[s["axis"]] for sid, s in searches.items()},
                          n_steps)
    rows = tuple(_row(searches[sid], pts[sid], plans.get(sid, {}), radius) for sid in searches)
    verdicts = {o: _object_verdict([r for r in rows if r.shape_spec == o]) for o in objs}
    res = BreakingResult(rows=rows, objects=verdicts, seeds=seeds,
                         results_path=os.fspath(results), robot_radius=radius)
    (out / "breaking.json").write_text(dumps(res.to_json(), indent=1) + "\n", encoding="utf-8")
    (out / "breaking.md").write_text("# What breaks a cage\n\n" + res.table(), encoding="utf-8")
    if figures:
        res.save(out / "breaking.png")
    return res


def _speed(row: Mapping[str, Any]) -> float | None:
    spec = row.get("spec")
    v = spec.get("leader_speed") if isinstance(spec, Mapping) else None
    return round6(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _plans_for(rs: Any, searches: Mapping[Any, Mapping[str, Any]]) -> dict[Any, Mapping[str, Any]]:
    """Find the plan JSON each search's episodes used (from their ``plan_key``)."""
    by_key = rs.plan_by_key
    out: dict[Any, Mapping[str, Any]] = {}
    for sid, s in searches.items():
        for r in rs.episodes:
            f = episode_fields(r)
            if f is None or f["label"] != s["robots"] or f["object"] != s["shape_spec"]:
                continue
            p = by_key.get(r.get("plan_key"))
            if p and isinstance(p.get("plan"), Mapping):
                out[sid] = {**p["plan"], "robot_count": first_of(p, "robot_count", "k")}
                break
    return out
