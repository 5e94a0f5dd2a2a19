"""Sweeps: grids of episodes, run on a local process pool or a Dask cluster, resumable.

This module gathers the public names of the sweep engine, which lives in

* `.config`: `Grid`, `SweepConfig`, `load_config` (TOML, validation);
* `.registry`: which episode and planner functions a configuration may name;
* `.tasks`: the built-in `simulate` and `plan_object`, `expand_tasks`;
* `.results`: the results file (JSON Lines), `ResultSet`, `load_results`;
* `.runner`: `run_sweep` and its `SweepSummary`.

Examples
--------
>>> cfg = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
...                              "noises": [0.01], "seeds": 2})
>>> cfg.size
2
"""

from __future__ import annotations

from .config import DEFAULT_EPISODE, DEFAULT_PLANNER, Grid, SweepConfig, load_config
from .registry import resolve_target
from .results import VOLATILE_FIELDS, ResultSet, load_results, read_results, row_signature
from .runner import SweepSummary, run_sweep
from .tasks import SERIES_FIELDS, Task, canonical_key, expand_tasks, plan_object, simulate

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
    "resolve_target",
    "VOLATILE_FIELDS",
    "SERIES_FIELDS",
    "simulate",
    "plan_object",
    "DEFAULT_EPISODE",
    "DEFAULT_PLANNER",
]
