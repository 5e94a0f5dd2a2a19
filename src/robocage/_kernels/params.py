"""Parameter and result objects of the search kernels (NamedTuples: numba passes them in
and returns them in nopython mode, so every kernel result is read by field name).

Lengths are metres, angles radians; ``(N, N)`` tables are over ordered pairs of the N
boundary samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Pairs", "Search", "Bound", "TopInit", "Cell", "EdgeLists", "SpanTabs", "Scratch",
           "SpanTest", "SplitWork", "AngleClasses", "Cycles", "SpanCycles", "Triangles"]


class Pairs(NamedTuple):
    """The pair tables: edge weights ``W1`` (forward) / ``Wc`` (closing) ``(N, N)``,
    ``-inf`` = forbidden; distances ``dist`` ``(N, N)``; normal angles ``angles`` ``(N,)``."""

    W1: np.ndarray
    Wc: np.ndarray
    dist: np.ndarray
    angles: np.ndarray


class Search(NamedTuple):
    """What one depth-first search looks for (see `enumerate_cycles`)."""

    k: int
    tau: float
    top_m: int
    cap: int
    prune: bool
    stop_after: int
    max_scans: int
    maximize: bool
    et_floor: float
    min_sep: float
    span_limit: float
    check_span: bool


class Bound(NamedTuple):
    """Inputs of the scatter bound: edge length range ``[lmin, lmax]``, absolute margin
    (m^3), arc-length parameter ``arc`` ``(N,)`` and perimeter ``length`` (m), optional
    completion tables ``ranges`` ``(3, k-1, N, N)`` of `completion_ranges`: least
    and largest sum of the distances to come, and least sum of their squares; or, with
    ``use_slot``, the window tables of `window_tables`: ``slot``
    ``(k-1, N, N)`` (row + 1 of an entry in ``vals``) and ``vals`` ``(E, 3 + G)`` (the same
    three values, then the least sum of squared deviations of the distances to come from
    each length of ``cgrid`` ``(G,)``, increasing, m), valid for the formations whose mean
    distance is in ``[mu_lo, mu_hi]``."""

    lmin: float
    lmax: float
    abs_margin: float
    arc: np.ndarray
    length: float
    use_ranges: bool
    ranges: np.ndarray
    use_slot: bool
    cgrid: np.ndarray
    slot: np.ndarray
    vals: np.ndarray
    mu_lo: float
    mu_hi: float


class TopInit(NamedTuple):
    """A top list to start from: ``fill`` entries of ``sc``/``et`` ``(top_m,)``, ``idx``
    ``(top_m, k)``."""

    sc: np.ndarray
    et: np.ndarray
    idx: np.ndarray
    fill: int


class Cell(NamedTuple):
    """Restriction of a search: first index ``only_start`` (-1: any), mean adjacent
    distance in ``[mu_lo, mu_hi)``, every adjacent distance in ``[win_lo, win_hi]`` (m),
    first index among ``starts`` (bool ``(N,)``; empty: any)."""

    only_start: int
    mu_lo: float
    mu_hi: float
    win_lo: float
    win_hi: float
    starts: np.ndarray


class EdgeLists(NamedTuple):
    """The edges of weight >= tau by distance (`edge_lists`): forward
    edges by head (``pptr``, tails ``pj``, lengths ``pd``), closing edges by start
    (``cptr``, ``cj``, ``cd``)."""

    pptr: np.ndarray
    pj: np.ndarray
    pd: np.ndarray
    cptr: np.ndarray
    cj: np.ndarray
    cd: np.ndarray


class SpanTabs(NamedTuple):
    """Tables of the span-aware (non-convex) search: angle classes
    (`angle_classes`), path masks ``M``, distance-sorted rows ``dord``/``dsort`` and
    the joint table of the last two samples (``use_pairs``, ``J``, ``g16c``, ``ext``).
    ``masks`` False: ``M`` and ``J`` were not built (placeholders); the search then
    prunes a prefix by its own gaps only, without the masks of the completions."""

    cls: np.ndarray
    C: int
    ptr: np.ndarray
    items: np.ndarray
    sparse: np.ndarray
    lg: np.ndarray
    up: np.ndarray
    dn: np.ndarray
    group: np.ndarray
    M: np.ndarray
    dord: np.ndarray
    dsort: np.ndarray
    use_pairs: bool
    J: np.ndarray
    g16c: np.ndarray
    ext: np.ndarray
    masks: bool


class Scratch(NamedTuple):
    """Scratch buffers of the span-aware search (k robots, N samples): sorted prefix
    angles ``sv`` / classes ``sc`` ``(k, k+1)``, candidates ``cand`` ``(k, N)``, ``mark``
    ``(N,)`` and ``stamp`` ``(1,)`` to drop duplicates, gap ``gaps``/``needs`` ``(k,)``,
    windows ``wins`` ``(k, 3, 2)`` and ``tmp`` ``(3, 2)``, pair-table work ``gw``, ``gc``,
    ``gn``."""

    sv: np.ndarray
    sc: np.ndarray
    cand: np.ndarray
    mark: np.ndarray
    stamp: np.ndarray
    gaps: np.ndarray
    needs: np.ndarray
    wins: np.ndarray
    tmp: np.ndarray
    gw: np.ndarray
    gc: np.ndarray
    gn: np.ndarray


class SpanTest(NamedTuple):
    """What the per-candidate span test reads of the span tables: span limit ``L`` (rad)
    and the `SpanTabs` fields ``C, up, dn, sparse, lg, group, use_pairs, g16c,
    ext`` (a small bundle: numba flattens tuple arguments into every call)."""

    L: float
    C: int
    up: np.ndarray
    dn: np.ndarray
    sparse: np.ndarray
    lg: np.ndarray
    group: np.ndarray
    use_pairs: bool
    g16c: np.ndarray
    ext: np.ndarray


class SplitWork(NamedTuple):
    """The prefix of one search level as the span test reads it: sorted angles ``sv`` /
    classes ``sc`` (rows of `Scratch`), gap needs ``needs`` and windows ``wins``
    (`prefix_gaps`), and the `Scratch` buffers ``tmp``,
    ``gw``, ``gc``, ``gn``."""

    sv: np.ndarray
    sc: np.ndarray
    needs: np.ndarray
    wins: np.ndarray
    tmp: np.ndarray
    gw: np.ndarray
    gc: np.ndarray
    gn: np.ndarray


class AngleClasses(NamedTuple):
    """The classes of equal normal angle and the span pruning's tables
    (`angle_classes`): distinct angles ``val`` ``(C,)`` increasing,
    the class ``cls`` ``(N,)`` of each sample, the samples of class c
    ``items[ptr[c]:ptr[c + 1]]``, the sparse table ``sparse`` ``(Lv, 2 C)`` of the largest
    sample index over runs of classes with its ``lg`` ``(2 C + 1,)`` (floor log2), the
    classes within the span limit after / before each class ``up`` / ``dn`` ``(C,)``, the
    mask bit ``group`` ``(C,)`` of each class and ``bits`` ``(N,)`` of each sample."""

    val: np.ndarray
    cls: np.ndarray
    ptr: np.ndarray
    items: np.ndarray
    sparse: np.ndarray
    lg: np.ndarray
    up: np.ndarray
    dn: np.ndarray
    group: np.ndarray
    bits: np.ndarray


class Cycles(NamedTuple):
    """What a depth-first formation search found (`enumerate_cycles`).

    ``members``: the members of T_tau visited (leaves; with pruning only those the
    search reached), the top list ``top_sc`` (m^3) / ``top_et`` (m) ``(top_m,)``, ``top_idx``
    ``(top_m, k)`` with ``fill`` entries held, the largest e_t ``best_et`` (m) and its
    formation ``best_idx`` ``(k,)`` (-1s: none), the profile ``out_et`` / ``out_sc``
    ``(cap,)`` of the first ``cap`` members, and ``complete`` (False: the budget of
    candidate checks ran out)."""

    members: int
    top_sc: np.ndarray
    top_et: np.ndarray
    top_idx: np.ndarray
    fill: int
    best_et: float
    best_idx: np.ndarray
    out_et: np.ndarray
    out_sc: np.ndarray
    complete: bool

    def top(self) -> TopInit:
        """The top list held, to start another search from."""
        return TopInit(self.top_sc, self.top_et, self.top_idx, int(self.fill))


class SpanCycles(NamedTuple):
    """What the span-aware search found (`span_cycles`): the fields of
    `Cycles`, then the candidate checks made ``scans``, the diagnostics
    ``level_nodes`` / ``level_scans`` ``(k,)`` (nodes entered, candidates checked per
    level) and ``stop``: the start being searched when the budget ran out (the starts
    before it are done), else the end of the starts."""

    members: int
    top_sc: np.ndarray
    top_et: np.ndarray
    top_idx: np.ndarray
    fill: int
    best_et: float
    best_idx: np.ndarray
    out_et: np.ndarray
    out_sc: np.ndarray
    complete: bool
    scans: int
    level_nodes: np.ndarray
    level_scans: np.ndarray
    stop: int

    def top(self) -> TopInit:
        """The top list held, to start another search from."""
        return TopInit(self.top_sc, self.top_et, self.top_idx, int(self.fill))


class Triangles(NamedTuple):
    """What the three-robot search by bit rows found (`triangles`):
    ``members`` counted (mode BEST: of the pairs that could still beat the best e_t), the
    top list ``top_sc`` / ``top_et`` ``(top_m,)``, ``top_idx`` ``(top_m, 3)`` with ``fill``
    entries (mode RANK), the largest e_t ``best_et`` (m; mode BEST, else -inf) and its
    lexicographically first member ``best_idx`` ``(3,)`` (-1s: none)."""

    members: int
    top_sc: np.ndarray
    top_et: np.ndarray
    top_idx: np.ndarray
    fill: int
    best_et: float
    best_idx: np.ndarray

    def top(self) -> TopInit:
        """The top list held, to start another search from."""
        return TopInit(self.top_sc, self.top_et, self.top_idx, int(self.fill))
