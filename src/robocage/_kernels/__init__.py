"""Numba kernels of the formation search (private; see `robocage.planner`).

Conventions shared by every kernel. Samples are indexed ``0 .. N-1`` in boundary order; a
formation is ``i_1 < i_2 < ... < i_k``. Edge tables:

* ``W1[a, b]`` (a < b): weight of the forward edge a -> b (depth of ``c_b - c_a``), or
  ``-inf`` if the edge is forbidden (immobilization gap >= pi for convex shapes, or the
  two robots closer than 2 r).
* ``Wc[j, s]`` (j > s): weight of the closing edge j -> s, or ``-inf``.
* ``dist[a, b]``: Euclidean distance between samples (symmetric).

``e_t`` of a formation is the minimum weight over its k edges. Only entries above (W1) or
below (Wc) the diagonal are read. Modules: `.params` (the NamedTuple parameter
and result objects), `.toplist` (the one top list, leaf and seed code of both searches),
`.tables` (pair-table programmes), `.edge_runs` (the rows of allowed edges
summed or OR-ed by runs), `.convex` (the pair-decomposed search),
`.span_tables` and `.span` (the span-aware non-convex search), `.window`
(the tables of one edge window, for the mu-cells) and `.triangles` (three robots
by bit rows, non-convex).
"""

from __future__ import annotations

from pathlib import Path

from .cache import drop_stale_caches
from .convex import enumerate_cycles
from .distance import boundary_distance
from .params import (
    AngleClasses,
    Bound,
    Cell,
    Cycles,
    EdgeLists,
    Pairs,
    Scratch,
    Search,
    SpanCycles,
    SpanTabs,
    TopInit,
    Triangles,
)
from .span import span_cycles
from .span_tables import PAIR_BLOCK, angle_classes, span_masks, span_pairs
from .tables import (
                     bottleneck_cycle,
                     completion_ranges,
                     edge_range,
                     equal_spacing_bound,
                     guided_seeds,
                     perimeter_bounds,
                     perimeter_range,
                     polish_et,
                     reach_tables,
                     reachability,
                     separation_conflict,
)
from .toplist import scatter_of
from .triangles import BEST, COUNT, RANK, triangles
from .window import clear_window, edge_lists, window_closes, window_tables

# numba reads its cache at a kernel's first call, so this may follow the imports (the
# folder is numba's for these modules: __pycache__, or under NUMBA_CACHE_DIR)
drop_stale_caches(cache=Path(enumerate_cycles.stats.cache_path)
                  if hasattr(enumerate_cycles, "stats") else None)

__all__ = ["BEST", "COUNT", "PAIR_BLOCK", "RANK", "AngleClasses", "Bound", "Cell", "Cycles",
           "EdgeLists", "Pairs", "Scratch", "Search", "SpanCycles", "SpanTabs", "TopInit", "Triangles",
           "angle_classes", "bottleneck_cycle", "boundary_distance", "clear_window",
           "completion_ranges", "edge_lists", "edge_range", "enumerate_cycles", "equal_spacing_bound",
           "guided_seeds", "perimeter_bounds", "perimeter_range",
           "polish_et",
           "reach_tables", "reachability", "scatter_of",
           "separation_conflict", "span_cycles", "span_masks", "span_pairs", "triangles",
           "window_closes", "window_tables"]
