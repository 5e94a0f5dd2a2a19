"""The robust caging planner (paper Sections IV-V, Fig. 7) with certified robot count.

Modules: `tables` (samples and pair tables),
`search` (the exact search; its runs in
`runs`, mean-distance cells in `cells`, the
non-convex search in `span_search`),
`brute_force` (the exhaustive reference),
`records` (`Plan` and the per-k log),
`planning` (`plan`), `profile`.

**Feasible formations.** Robots are solid: a formation is feasible only if its robot
centres are pairwise at least 2 r apart (after fine tuning too). Immobilization, e_t,
tau_max, T_tau and the scatter are taken over feasible formations only; the brute-force
reference applies the same constraint. Adjacent pairs closer than 2 r are forbidden edges
of the pair tables; the searches check the other pairs as they extend a prefix.

**Frame.** Every position in and out is in the user's object frame (see
`robocage.planner.planning.canonical_frame`).

Pipeline, for each robot count k from the least k with an immobilizing formation up to
``max_robots`` (the paper's external (a)):

1. Sample the boundary of ``O+`` (`robocage.minkowski.boundary_samples`).
2. Over formations ``i_1 < ... < i_k`` of samples (boundary order), immobilizing ones
   (`robocage.immobilization`): ``tau_max`` = max of ``e_t``
   (`robocage.robustness`), ``tau = alpha * tau_max``, ``T_tau`` = immobilizing
   formations with ``e_t >= tau``, the formation of ``T_tau`` with the smallest scatter.
3. Fine tuning (external (c)): every robot moves out along its normal by
   ``beta * tau_max``.
4. Certification by `robocage.cspace`: verdict and tolerance eps*. k is accepted when
   the verdict is ``caged`` and ``eps* >= require``; otherwise the next candidates of
   ``T_tau`` (at most ``candidates``, skipping symmetric copies) are tried, then k + 1.

**Exact over the samples.** The formation chosen is the one exhaustive enumeration over the
same samples chooses (`brute_force_search`). Tie rule, applied in this order: smaller
scatter, then larger ``e_t``, then the lexicographically smaller index tuple
``(i_1, ..., i_k)`` with ``i_1`` the smallest index. Values are compared as computed
(floating point, same operations in both searches).

**Fast search (monotone normals: convex O+).** The immobilization test and ``e_t`` both
decompose into adjacent pairs, so ``tau_max`` is a bottleneck k-cycle problem solved by a
dynamic programme over the first index with incumbent pruning (numba). ``|T_tau|`` is
counted exactly by a counting programme over the same pair tables. The smallest scatter in
``T_tau`` is found by a depth-first search that only follows edges from which the cycle
can still be closed (reachability tables), with branch and bound on the scatter: the top
list is seeded by polished equally spaced / greedy formations, the search is split into
cells of the mean adjacent distance mu (a formation with scatter <= sigma has all its
distances within ``delta = sqrt(k sigma / mu)`` of mu), first under an aspiration cut just
above the best seed's scatter. Each cell builds sparse tables of its own edge window
(`robocage._kernels.window_tables`: reachability, the range of the length still to
come, and the least squared deviation of the distances still to come from three lengths
spanning the cell, whose concavity in the length bounds how evenly the rest of the
formation can be spread). Pruning never drops a formation of the top list
(floating-point margins included), so the choice equals brute force.

**Non-convex O+** (normal angle not monotone): the immobilization test does not
decompose into pairs, but it only depends on the *set* of normal angles. The search
(`robocage._kernels.span_cycles`) runs over boundary-ordered formations and cuts a
prefix as soon as its angular gaps cannot be closed by the robots still to come: a
gap >= pi needs a sample inside it (and, when every remaining robot is needed, within pi of
both ends), and that sample must be one that can still follow (later in boundary order,
reachable through edges >= tau that close the cycle: path masks, and a joint table for the
last two samples). Angles are handled as classes of equal value, so these tests are exact
class ranges up to a 1e-10 rad margin; the exact positive-span test decides at the leaves.
``tau_max`` is a branch and bound on e_t from a lower bound: polished equally spaced
formations, raised by polished greedy formations above a threshold halfway between it and the
pair tables' bottleneck bound. ``T_tau`` is counted exactly when its superset
(boundary-order cycles with e_t >= tau) is small, otherwise the top list is found by
branch and bound on the scatter (candidates gathered from the narrow window of adjacent
distances the worst kept scatter allows; the mu-cells above while their windows are narrow,
with the span tables of all the edges as a sound relaxation of a window's) and ``|T_tau|``
is reported as that upper bound (``count_exact``). Depth there is a sound lower bound (see
`robocage.robustness`). At 1 cm sampling, k = 3 to 8 take 0.08-0.2 s on a 1 m L or a
5-point star, and 0.3-0.7 s for k = 3 and 4 on a 2 m L.

**Budget.** Every depth-first search has a budget of candidate checks (``MAX_SCANS``
convex, ``SPAN_MAX_SCANS`` non-convex). When the search for a k exceeds it,
`plan` halves the number of samples for that k until it fits (not below
``_MIN_FALLBACK_SAMPLES``), records it in the per-k log (``KTrial.samples`` /
``KTrial.sampling``) and in ``params["sampling"]``, and continues; larger k start at the
sampling that worked. The result is then exact over those coarser samples.

Examples
--------
>>> from robocage.shapes import paper_object
>>> p = plan(paper_object("b"), certify=False)   # doctest: +SKIP
>>> p.robot_count                                 # doctest: +SKIP
3
"""

from __future__ import annotations

from ..errors import SearchBudgetError
from .brute_force import brute_force_search
from .options import MAX_INPUT_VERTICES, PlanOptions
from .planning import MAX_NONCONVEX_VERTICES, MAX_VERTICES, canonical_frame, plan
from .profile import tau_profile
from .records import CandidateTrial, CertState, KTrial, Plan
from .search import TIE_RULE, FormationSearch, fast_search
from .tables import MAX_SAMPLES, SearchTables, build_tables

__all__ = [
    "TIE_RULE",
    "MAX_SAMPLES",
    "MAX_VERTICES",
    "MAX_NONCONVEX_VERTICES",
    "MAX_INPUT_VERTICES",
    "SearchBudgetError",
    "SearchTables",
    "FormationSearch",
    "CandidateTrial",
    "CertState",
    "KTrial",
    "Plan",
    "build_tables",
    "canonical_frame",
    "fast_search",
    "brute_force_search",
    "tau_profile",
    "PlanOptions",
    "plan",
]
