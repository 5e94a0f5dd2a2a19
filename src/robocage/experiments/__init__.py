"""Experiments: sweeps of episodes (local pool or Dask), the paper's experiment, reports.

This package sits above :mod:`robocage.sim` and :mod:`robocage.planner`; the geometry core
never imports it. Figures are drawn by :mod:`robocage.viz.report` (imported lazily).

* :mod:`.config`: :class:`SweepConfig` (TOML, every grid entry validated);
  :mod:`.tasks`: grid expansion and planning; :mod:`.results`: the results file and
  :class:`ResultSet`; :mod:`.runner`: :func:`run_sweep` (resumable, local process pool or
  Dask); :mod:`.registry`: which functions a configuration may name; :mod:`.sweep` gathers
  their public names.
* :mod:`.paper`: :func:`paper_config`, :func:`run_paper_experiment`.
* :mod:`.claims`: the paper's claims and their verdicts (Wilson intervals, per controller).
* :mod:`.analysis`: :func:`analyze` (the report's numbers, an :class:`Analysis`).
* :mod:`.report`: :func:`build_report` (HTML + Markdown + CSV + raw results).
* :mod:`.breaking`: :func:`run_breaking_experiment` (what breaks a cage).
"""

from __future__ import annotations

from .analysis import Analysis, analyze
from .breaking import BreakingOptions, BreakingResult, run_breaking_experiment
from .claims import PAPER_CLAIMS, ClaimVerdict, Verdict
from .config import Grid, SweepConfig, load_config
from .paper import paper_config, run_paper_experiment
from .report import Report, build_report
from .results import ResultSet, load_results, read_results, row_signature
from .runner import SweepSummary, run_sweep
from .tasks import Task, expand_tasks

__all__ = [
    "Grid",
    "SweepConfig",
    "SweepSummary",
    "ResultSet",
    "Task",
    "load_config",
    "expand_tasks",
    "run_sweep",
    "read_results",
    "load_results",
    "row_signature",
    "paper_config",
    "run_paper_experiment",
    "PAPER_CLAIMS",
    "ClaimVerdict",
    "Verdict",
    "BreakingResult",
    "BreakingOptions",
    "run_breaking_experiment",
    "Analysis",
    "Report",
    "analyze",
    "build_report",
]
