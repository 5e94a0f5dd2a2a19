"""Experiments: sweeps of episodes (local pool or Dask), the paper's experiment, reports.

This package sits above :mod:`robocage.sim` and :mod:`robocage.planner`; the geometry core
never imports it. Figures are drawn by :mod:`robocage.viz.report` (imported lazily).

* :mod:`.sweep`: :class:`SweepConfig` (TOML), :func:`run_sweep` (resumable JSONL results,
  local process pool or Dask), :func:`load_results`.
* :mod:`.paper`: :func:`paper_config`, :func:`run_paper_experiment`.
* :mod:`.claims`: the paper's claims and their verdicts.
* :mod:`.report`: :func:`analyze`, :func:`build_report` (HTML + Markdown + raw results).
"""

from __future__ import annotations

from .claims import PAPER_CLAIMS, ClaimVerdict
from .paper import paper_config, run_paper_experiment
from .report import Analysis, Report, analyze, build_report
from .sweep import (Grid, ResultSet, SweepConfig, SweepSummary, Task, expand_tasks,
                    load_config, load_results, read_results, row_signature, run_sweep)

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
    "Analysis",
    "Report",
    "analyze",
    "build_report",
]
