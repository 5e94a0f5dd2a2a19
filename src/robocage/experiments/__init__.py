"""Experiments: sweeps of episodes (local pool or Dask), the paper's experiment, reports.

This package sits above `robocage.sim` and `robocage.planner`; the geometry core
never imports it. Figures are drawn by `robocage.viz.report` (imported lazily).

* `.config`: `SweepConfig` (TOML, every grid entry validated);
  `.tasks`: grid expansion and planning; `.results`: the results file and
  `ResultSet`; `.runner`: `run_sweep` (resumable, local process pool or
  Dask); `.registry`: which functions a configuration may name; `.sweep` gathers
  their public names.
* `.paper`: `paper_config`, `run_paper_experiment`.
* `.claims`: the paper's claims and their verdicts (Wilson intervals, per controller).
* `.analysis`: `analyze` (the report's numbers, an `Analysis`).
* `.report`: `build_report` (HTML + Markdown + CSV + raw results).
* `.breaking`: `run_breaking_experiment` (what breaks a cage).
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
