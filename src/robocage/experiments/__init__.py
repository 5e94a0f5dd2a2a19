"""Experiments: sweeps of episodes (local pool or Dask), the paper's experiment, reports.

This package sits above :mod:`robocage.sim` and :mod:`robocage.planner`; the geometry core
never imports it. Figures are drawn by :mod:`robocage.viz.report` (imported lazily).
"""

from __future__ import annotations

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
]
