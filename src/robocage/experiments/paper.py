"""The paper's experiment (Section VI), under both formation controllers.

Objects a-d, least k and k + 1, three control periods, 1 cm noise, N seeds, under both
formation controllers (``virtual`` and the paper's ``leader``); the ball again planned on
its ground projection (what the paper did); plus a period x noise heatmap for the ball
(virtual controller only, to keep the run short).

The default configuration ships as package data (``robocage/data/paper.toml``);
`paper_config` loads and adjusts it: every grid but the heatmap is run once per
controller (a copy named ``"<grid>@leader"`` sets ``controller = "leader"`` in its episode
defaults; the virtual grids keep their episode keys, so older results files resume).
`run_paper_experiment` runs the sweep (resumable) and writes the report.

Examples
--------
>>> cfg = paper_config(seeds=2, reduced=True, controllers=["virtual"])
>>> cfg.grid("main").seeds, len(cfg.grid("heatmap").periods)
((0, 1), 3)
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from .._json import dumps
from ..errors import InvalidParameterError
from .claims import CONTROLLERS
from .controlled import EPISODE as CONTROLLED_EPISODE
from .controlled import controller_supported, has_controller_axis
from .sweep import DEFAULT_EPISODE, SweepConfig, SweepSummary, load_config, run_sweep

__all__ = ["paper_config", "run_paper_experiment", "default_controllers", "PAPER_CONFIG",
           "REDUCED_HEATMAP"]

#: resource name of the default configuration
PAPER_CONFIG = "data/paper.toml"

#: the coarse heatmap grid of the reduced experiment (periods in s, noises in m, seeds)
REDUCED_HEATMAP = {"periods": (0.064, 0.256, 1.024), "noises": (0.0, 0.02, 0.08),
                   "seeds": (0,)}


def _default_config() -> SweepConfig:
    ref = resources.files("robocage").joinpath(PAPER_CONFIG)
    with resources.as_file(ref) as path:
        return load_config(path)


def default_controllers() -> tuple[str, ...]:
    """Both controller modes, or ``("virtual",)`` if the simulation has no leader mode."""
    return tuple(c for c in CONTROLLERS if controller_supported(c))


def _check_controllers(controllers: Sequence[str] | None) -> tuple[str, ...]:
    if controllers is None:
        return default_controllers()
    if isinstance(controllers, str):
        controllers = [controllers]
    ctl = tuple(dict.fromkeys(controllers))
    if not ctl or any(c not in CONTROLLERS for c in ctl):
        raise InvalidParameterError(f"controllers must be among {', '.join(CONTROLLERS)}, "
                                    f"got {list(controllers)!r}")
    missing = [c for c in ctl if not controller_supported(c)]
    if missing:
        raise InvalidParameterError(f"controller {missing[0]!r} is not available in this "
                                    "version of the simulation")
    return ctl


def _with_controllers(cfg: SweepConfig, controllers: Sequence[str]) -> SweepConfig:
    """Every grid but the heatmap once per controller (see the module docstring).

    With a sweep engine whose grids have a ``controllers`` axis, that axis is set; otherwise
    each grid gets a copy per non-virtual controller with the mode in its defaults.
    """
    if has_controller_axis():
        for g in cfg.grids:
            if g.name != "heatmap":
                cfg = cfg.replace_grid(g.name, controllers=tuple(controllers))
        return cfg
    grids = []
    for g in cfg.grids:
        d = dict(g.defaults)
        if g.name == "heatmap" or "controller" in d:
            grids.append(g)
            continue
        if "virtual" in controllers:
            grids.append(g)
        for c in controllers:
            if c != "virtual":
                grids.append(dataclasses.replace(
                    g, name=f"{g.name}@{c}",
                    defaults=tuple(sorted({**d, "controller": c}.items()))))
    episode = cfg.episode
    if any(c != "virtual" for c in controllers) and episode == DEFAULT_EPISODE:
        episode = CONTROLLED_EPISODE
    return cfg.replace(grids=tuple(grids), episode=episode)


def paper_config(seeds: int | None = None, periods: Sequence[float] | None = None,
                 reduced: bool = False, planar_mode: str | None = None,
                 config: str | os.PathLike | None = None,
                 controllers: Sequence[str] | None = None) -> SweepConfig:
    """Build the paper experiment's `SweepConfig`.

    Parameters
    ----------
    seeds : int, optional
        Seeds per cell of every grid but the heatmap (default 10, or 2 when ``reduced``).
    periods : sequence of float, optional
        Control periods (s) of every grid but the heatmap (default 0.064, 0.128, 0.256).
    reduced : bool
        Cheap version for demos: 2 seeds and a 3 x 3 heatmap with 1 seed.
    planar_mode : {"band", "projection"}, optional
        Planar shape of the ball (default ``band``; the paper used ``projection``).
    config : path, optional
        Another TOML configuration to start from.
    controllers : sequence of {"virtual", "leader"}, optional
        Controller modes every cell runs under (default: both, when the simulation has
        the leader mode).
    """
    ctl = _check_controllers(controllers)
    cfg = load_config(config) if config is not None else _default_config()
    if seeds is None:
        seeds = 2 if reduced else None
    paper_grids = [g.name for g in cfg.grids if g.name != "heatmap"]
    if seeds is not None:
        if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
            raise InvalidParameterError(f"seeds must be an integer >= 1, got {seeds!r}")
        for name in paper_grids:
            cfg = cfg.replace_grid(name, seeds=seeds)
    if periods is not None:
        ps = tuple(float(p) for p in periods)
        if not ps or any(not p > 0 for p in ps):
            raise InvalidParameterError(f"periods must be positive seconds, got {periods!r}")
        for name in paper_grids:
            cfg = cfg.replace_grid(name, periods=ps)
    if reduced and any(g.name == "heatmap" for g in cfg.grids):
        cfg = cfg.replace_grid("heatmap", **REDUCED_HEATMAP)
    if planar_mode is not None:
        if planar_mode not in ("band", "projection"):
            raise InvalidParameterError(f"planar_mode must be 'band' or 'projection', "
                                        f"got {planar_mode!r}")
        d = cfg.defaults_dict
        d["planar_mode"] = planar_mode
        cfg = cfg.replace(defaults=tuple(sorted(d.items())))
    return _with_controllers(cfg, ctl)


def run_paper_experiment(seeds: int | None = None, out_dir: str | os.PathLike = "out/paper",
                         workers: int | None = None, scheduler: Any = None, *,
                         progress: bool = True, figures: bool = True,
                         sweep_config: SweepConfig | None = None, verbose: bool = False,
                         **config_options: Any) -> Path:
    """Run (or resume) the paper experiment and write its report.

    Parameters
    ----------
    seeds : int, optional
        Seeds per cell (default 10; 2 when ``reduced``).
    out_dir : path
        Results (``results.jsonl``) and report (``report.html``, ``report.md``,
        ``figures/``) go here. Rerunning with the same folder resumes.
    workers : int, optional
        Local worker processes (default: all CPUs).
    scheduler : str, optional
        ``tcp://host:port`` of a Dask scheduler to run on instead.
    progress, figures : bool
        Progress bar; figures in the report.
    verbose : bool
        Let Dask's own log lines through to stderr (see `run_sweep`).
    sweep_config : SweepConfig, optional
        Run this configuration instead of `paper_config`'s.
    **config_options
        `paper_config` options: ``periods``, ``reduced``, ``planar_mode``,
        ``config``, ``controllers``.

    Returns
    -------
    Path
        The HTML report. The sweep summary is in ``out_dir/summary.json``.
    """
    from .report import build_report

    unknown = set(config_options) - {"periods", "reduced", "planar_mode", "config",
                                     "controllers"}
    if unknown:
        raise InvalidParameterError(f"unknown paper experiment option(s): "
                                    f"{', '.join(sorted(unknown))}")
    cfg = sweep_config or paper_config(seeds=seeds, **config_options)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = run_sweep(cfg, out / "results.jsonl", workers=workers, scheduler=scheduler,
                        progress=progress, verbose=verbose)
    _write_summary(out, summary)
    if summary.interrupted:
        raise KeyboardInterrupt
    rep = build_report(out / "results.jsonl", out, figures=figures)
    return Path(rep.html_path)


def _write_summary(out: Path, summary: SweepSummary) -> None:
    (out / "summary.json").write_text(dumps(summary.to_json(), indent=1) + "\n")
