"""The theta-slab engine of the caging test (see `robocage.cspace.check_cage` Notes).

Works in the internal frame of `robocage.cspace._validate` (centred shape, robots
relative to their mean); the caller converts poses and paths.
"""

from __future__ import annotations

import enum
import math
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from ..config import CERTIFIER_TOL, GEOMETRY_TOL
from ..errors import CollisionError
from ..minkowski import dilate, quad_segs_for
from ..shapes import Disk, Shape
from ._geom import largest_polygon, lean_dilation, mirror_place, path_in_polygon
from .clearance import PathCheck, verify_path
from .results import Verdict

__all__: list[str] = []

N_SLABS0 = 32  # initial number of theta slabs for polygons
_LAZY_CHUNK = 4  # slabs added on each open side of the reached set, doubling per round
#: ... up to this many: a larger last chunk builds slabs past the end of the reach (the
#: 1.5 m U's proofs reach 140 of 328 slabs; uncapped chunks built 250, capped 154)
_LAZY_MAX = 16


#: dilations of the object shared by every engine of the process (the checks of one plan
#: or one eps* search use the same few radii): key -> polygon, least recently used last
_DILATIONS: OrderedDict = OrderedDict()
_DILATIONS_MAX = 256


def _shape_key(shape: Shape) -> tuple:
    """A key equal for equal shapes: kind and exact coordinates."""
    if isinstance(shape, Disk):
        return ("disk", float(shape.radius), tuple(shape.center))
    pieces = getattr(shape, "pieces", None)
    if pieces is not None:
        return ("pieces",) + tuple(np.asarray(p.vertices).tobytes() for p in pieces)
    return ("polygon", np.asarray(shape.vertices).tobytes())  # type: ignore[attr-defined]


def _quantized(m: float) -> float:
    """``m`` rounded up to a power of two (a larger margin is only more conservative), so
    that scenes of one object share their dilation radii."""
    return float(2.0 ** math.ceil(math.log2(m))) if m > 0 else m


class Stop(enum.StrEnum):
    """Why the refinement stopped without a verdict."""

    BUDGET = "slab budget max_slabs reached"
    BAND = "requested band reached"
    PATH = ("requested band reached on a path to the unbounded component (no escape "
            "searched)")


@dataclass(frozen=True)
class EngineOutcome:
    """What `Engine.run` found (internal frame)."""

    verdict: Verdict
    slabs: list
    band: float
    iterations: int
    path: np.ndarray | None = None
    check: PathCheck | None = None
    kappa_start: float = 0.0
    stopped: Stop | None = None
    #: slab keys of a path from the start to the unbounded component: of the final
    #: partition when not caged, else the last one a refinement closed (empty if none)
    witness: frozenset = frozenset()


@dataclass(frozen=True)
class _Escape:
    path: np.ndarray
    check: PathCheck
    band: float
    kappa_start: float


@dataclass
class _Slabs:
    """Free components of one kind (inner = over-approximated free, outer = certainly free)."""

    parts: dict = field(default_factory=dict)  # slab key -> array of polygons
    outer: dict = field(default_factory=dict)  # slab key -> index of the unbounded part
    edges: dict = field(default_factory=dict)  # (key_a, key_b) -> list of (ia, ib)


def _path_slabs(parent: dict, node: tuple | None) -> set[int]:
    """Slab positions of the BFS path from a start to ``node``."""
    out = set()
    while node is not None:
        out.add(node[0])
        node = parent[node]
    return out


def _hinted(slabs: list, hint: frozenset) -> set[int]:
    """Positions of the slabs that overlap a hinted slab (keys ``(level, index)``)."""
    cover = set(hint)
    for lvl, i in hint:  # the ancestors of a hinted slab overlap it
        for d in range(1, lvl + 1):
            cover.add((lvl - d, i >> d))
    out = set()
    for s, (lvl, i) in enumerate(slabs):
        if (lvl, i) in cover or any((lvl - d, i >> d) in hint for d in range(1, lvl + 1)):
            out.add(s)
    return out


class Engine:
    """State of one `check_cage` run (validated scene, caches)."""

    def __init__(self, shape: Shape, robots: np.ndarray, r: float, pose: tuple,
                 band: float, max_slabs: int, *, g0: float = math.inf,
                 extra_reach: float = 0.0) -> None:
        self.shape = shape
        self.robots = robots
        self.r = r
        self.pose = pose
        self.p0 = np.array(pose[:2])
        self.theta0 = pose[2]
        self.band = band
        self.max_slabs = max_slabs
        self.rotation_free = isinstance(shape, Disk)
        self.rho = float(shape.rho)
        self.cbar = robots.mean(axis=0)
        self.rc = float(np.hypot(*(robots - self.cbar).T).max())
        scale = max(1.0, self.rc + self.rho + r)
        self.scale = scale
        # rounding in GEOS grows with the magnitude of the coordinates
        self.margin = _quantized(CERTIFIER_TOL.numeric_margin * max(
            scale, float(np.abs(self.cbar).max()) + scale, float(np.abs(self.p0).max())))
        self.kappa = band / 4.0
        self.far = self.rc + self.rho + r  # beyond: every pose is free
        self.d0 = 2 * math.pi / N_SLABS0
        # every obstacle set lies within this distance of the mean robot position
        reach = self.far + self.delta(0) + self.kappa + self.band + self.margin
        # escape paths end this far out; extra_reach keeps them beyond the robots' reach
        # after the conversion to the user frame (which moves positions by up to |c|)
        self.target = reach + 0.1 * scale + extra_reach
        half = 1.25 * max(self.target, float(np.hypot(*(self.p0 - self.cbar))) + 0.1 * scale)
        self.box = shapely.box(self.cbar[0] - half, self.cbar[1] - half,
                               self.cbar[0] + half, self.cbar[1] + half)
        self.corner = (self.cbar[0] - half, self.cbar[1] - half)
        self.base = self.theta0 - self.d0 / 2
        self.u0 = self.d0 / 2
        self.inner = _Slabs()
        self.outer = _Slabs()
        self._key = _shape_key(shape)
        self.g0 = float(g0)  # exact clearance of the start pose (m)
        self._start_comp: tuple[Any, float] | None | bool = False  # False: not computed yet
        self.failed_check: PathCheck | None = None

    # slabs ------------------------------------------------------------------
    def width(self, level: int) -> float:
        return 2 * math.pi if self.rotation_free else self.d0 / 2**level

    def delta(self, level: int) -> float:
        """Largest displacement (m) of an object point within a slab of this level."""
        if self.rotation_free:
            return 0.0
        return 2.0 * self.rho * math.sin(self.width(level) / 4.0)

    def lohi(self, key: tuple) -> tuple[float, float]:
        lvl, i = key
        w = self.width(lvl)
        return i * w, (i + 1) * w

    def mid_angle(self, key: tuple) -> float:
        lo, hi = self.lohi(key)
        return self.base + 0.5 * (lo + hi)

    def _dilation(self, radius: float, inscribed: bool, max_error: float) -> Any:
        k = (self._key, round(radius, 15), inscribed, max_error)
        got = _DILATIONS.get(k)
        if got is None:
            got = lean_dilation(self.shape, radius, inscribed, max_error)
            _DILATIONS[k] = got
            if len(_DILATIONS) > _DILATIONS_MAX:
                _DILATIONS.popitem(last=False)
        else:
            _DILATIONS.move_to_end(k)
        return got

    def arc_error(self, level: int) -> float:
        """Arc polygonisation error (m) used at a slab level: a fraction of its delta."""
        return min(max(self.delta(level) / 8.0, GEOMETRY_TOL.arc_error), self.band / 4.0)

    def margin_of(self, level: int) -> float:
        """Conservative margin (m) of the inner (caging) sets of a level: delta + arc error."""
        return self.delta(level) + self.arc_error(level) + self.margin

    def radius(self, kind: str, level: int) -> float:
        if kind == "inner":
            return self.r - self.delta(level) - self.margin
        return self.r + self.delta(level) + self.kappa + self.margin

    def ensure(self, kind: str, keys: list) -> None:
        """Compute the free components of the given slabs (cached)."""
        store = self.inner if kind == "inner" else self.outer
        todo = [k for k in keys if k not in store.parts]
        by_level: dict[int, list] = {}
        for k in todo:
            by_level.setdefault(k[0], []).append(k)
        for lvl, ks in by_level.items():
            geom = self._dilation(self.radius(kind, lvl), kind == "inner", self.arc_error(lvl))
            mids = np.array([self.mid_angle(k) for k in ks])
            self._store(store, ks, self._free(geom, mids))

    def _free(self, geom: Any, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obst = mirror_place(geom, self.robots, angles)
        unions = shapely.union_all(obst, axis=1)
        free = shapely.difference(self.box, unions)
        parts, idx = shapely.get_parts(free, return_index=True)
        keep = shapely.area(parts) > 0
        return parts[keep], idx[keep]

    def _store(self, store: _Slabs, keys: list, res: tuple[np.ndarray, np.ndarray]) -> None:
        parts, idx = res
        outer_flag = shapely.intersects_xy(parts, *self.corner)
        for j, key in enumerate(keys):
            sel = np.flatnonzero(idx == j)
            store.parts[key] = parts[sel]
            o = np.flatnonzero(outer_flag[sel])
            store.outer[key] = int(o[0]) if len(o) else -1

    def ensure_edges(self, kind: str, pairs: list) -> None:
        """Adjacency between components of consecutive slabs (cached)."""
        store = self.inner if kind == "inner" else self.outer
        todo = [pr for pr in pairs if pr not in store.edges]
        if not todo:
            return
        ga, gb, owner = [], [], []
        for pr in todo:
            store.edges[pr] = []
        for n, (ka, kb) in enumerate(todo):
            pa, pb = store.parts[ka], store.parts[kb]
            oa, ob = store.outer[ka], store.outer[kb]
            if oa >= 0 and ob >= 0:
                # both unbounded components contain the ring between the obstacles and the
                # box, so they always overlap with positive area
                store.edges[todo[n]].append((oa, ob))
            for ia in range(len(pa)):
                for ib in range(len(pb)):
                    if ia == oa and ib == ob:
                        continue
                    ga.append(pa[ia])
                    gb.append(pb[ib])
                    owner.append((n, ia, ib))
        if not ga:
            return
        A, B = np.array(ga, dtype=object), np.array(gb, dtype=object)
        if kind == "inner":
            # closed sets: touching counts as connected (conservative for the proof)
            hit = shapely.intersects(A, B)
        else:
            hit = shapely.intersects(A, B)
            sel = np.flatnonzero(hit)
            if len(sel):
                area = shapely.area(shapely.intersection(A[sel], B[sel]))
                hit[sel] = area > CERTIFIER_TOL.area_fraction * self.scale**2
        for (n, ia, ib), h in zip(owner, hit, strict=False):
            if h:
                store.edges[todo[n]].append((ia, ib))

    # main ---------------------------------------------------------------------
    def start_slabs(self, slabs: list) -> list[int]:
        out = []
        for s, key in enumerate(slabs):
            lo, hi = self.lohi(key)
            if lo <= self.u0 <= hi:
                out.append(s)
        return out

    def bfs(self, kind: str, slabs: list, starts: list[tuple[int, int]],
            have: set[int] | None = None):
        """Breadth-first search over (slab position, component).

        Only the slab positions in ``have`` (all when None) are known: returns the parents,
        the first node in an unbounded component (or None) and the *frontier*, the
        reached positions with a neighbour outside ``have``. With an empty frontier the
        result is the one of the search over all slabs (same order, same parents).
        """
        store = self.inner if kind == "inner" else self.outer
        n = len(slabs)
        parent: dict = {s: None for s in starts}
        queue = deque(starts)
        hit = None
        frontier: set[int] = set()
        while queue:
            node = queue.popleft()
            s, a = node
            if a == store.outer[slabs[s]] and hit is None:
                hit = node  # keep going: the whole reachable set is needed for refinement
            if n < 2:
                continue
            nxt, prv = (s + 1) % n, (s - 1) % n
            # edges (component here, component there) of the pair with the next slab, then
            # (component there, component here) of the pair with the previous one
            for nb, pair, here in ((nxt, (slabs[s], slabs[nxt]), 0),
                                   (prv, (slabs[prv], slabs[s]), 1)):
                if have is not None and nb not in have:
                    frontier.add(s)
                    continue
                for edge in store.edges[pair]:
                    there = (nb, edge[1 - here])
                    if edge[here] == a and there not in parent:
                        parent[there] = node
                        queue.append(there)
        return parent, hit, frontier

    def reach(self, slabs: list, settle: bool = False,
              hint: frozenset | None = None) -> tuple[dict, Any, bool]:
        """Inner free components reachable from the start: (parents, hit) of `bfs`.

        Slabs are computed lazily, outward from the start slabs in growing chunks (4, 8,
        16, 16, ... per side: `_LAZY_CHUNK`, `_LAZY_MAX`), until
        no reached component borders a slab not yet computed: the slabs the object cannot
        reach are never built (a cage that limits rotation needs only part of the circle).

        With ``settle``, the search also stops (third value True) as soon as the slabs
        computed so far hold a path to the unbounded component whose slabs are all at the
        band: such slabs are never split, so that path stays in every later partition and
        no refinement can prove the cage (the verdict is ``uncertain`` whatever the rest of
        the reachable set is).

        ``hint`` (slab keys, e.g. the witness of a failed check at another radius) steers a
        ``settle`` search: while a reached slab borders a hinted slab not built yet, only
        the hinted runs are extended (in growing chunks), so an escape route that is still
        open is found without building the rest of the circle, and one that is now blocked
        costs at most the last chunk beyond the block. Only the order of the building
        changes: without a settled stop the result is the same.
        """
        n = len(slabs)
        have = set(self.start_slabs(slabs)) if n >= 2 else set(range(n))
        hinted = _hinted(slabs, hint) if settle and hint and n >= 2 else set()
        self.ensure("inner", [slabs[q] for q in sorted(have)])
        starts = []
        for s in sorted(have):
            parts = self.inner.parts[slabs[s]]
            for a in np.flatnonzero(shapely.intersects_xy(parts, *self.p0)):
                starts.append((s, int(a)))
        if not starts:
            raise CollisionError("the start pose overlaps a robot (start position is inside "
                                 "a certain C-obstacle)")
        chunk = hchunk = _LAZY_CHUNK
        while True:
            self.ensure_edges("inner", self.pairs(slabs, have))
            parent, hit, frontier = self.bfs("inner", slabs, starts, have)
            if not frontier:
                return parent, hit, False
            if settle and hit is not None and all(
                    self.margin_of(slabs[q][0]) <= self.band for q in _path_slabs(parent, hit)):
                return parent, hit, True
            new = self._along(frontier, have, hinted, hchunk, n) if hinted else set()
            if new:
                hchunk = min(2 * hchunk, _LAZY_MAX)
            else:
                for s in frontier:
                    for step in (1, -1):
                        if (s + step) % n not in have:
                            new.update((s + step * d) % n for d in range(1, chunk + 1))
                new -= have
                chunk = min(2 * chunk, _LAZY_MAX)
            self.ensure("inner", [slabs[q] for q in sorted(new)])
            have |= new

    @staticmethod
    def _along(frontier: set[int], have: set[int], hinted: set[int], chunk: int,
               n: int) -> set[int]:
        """Up to ``chunk`` hinted positions beyond each frontier slab, along their runs."""
        new: set[int] = set()
        for s in frontier:
            for step in (1, -1):
                q = (s + step) % n
                d = 0
                while d < chunk and q in hinted and q not in have:
                    new.add(q)
                    q = (q + step) % n
                    d += 1
        return new

    def pairs(self, slabs: list, positions: set[int] | None = None) -> list:
        n = len(slabs)
        if n < 2:
            return []
        if positions is None:
            return [(slabs[s], slabs[(s + 1) % n]) for s in range(n)]
        return [(slabs[s], slabs[(s + 1) % n]) for s in sorted(positions)
                if (s + 1) % n in positions]

    def initial_slabs(self) -> list:
        """The uniform starting partition (one slab for a disk)."""
        return [(0, 0)] if self.rotation_free else [(0, i) for i in range(N_SLABS0)]

    def run(self, find_escape: bool, tight: bool = False,
            slabs: list | None = None, hint: frozenset | None = None) -> EngineOutcome:
        """Refine theta slabs until a verdict is proven or the band/budget is reached.

        ``slabs`` may give a starting partition (e.g. the final one of a previous run on
        the same scene): any partition of ``S^1`` into closed slabs is valid for the proof.
        ``hint``: slab keys to build first (see `reach`); the verdict does not depend
        on it. The outcome carries the slab keys of a path to the unbounded component
        (``witness``), a hint for the next run: the path of the final partition when the
        cage is not proven, else the last one a refinement closed (empty if none).
        """
        if slabs is None or self.rotation_free:
            slabs = self.initial_slabs()
        iterations = 0
        proven: EngineOutcome | None = None
        witness: frozenset = frozenset()
        while True:
            iterations += 1
            parent, hit, settled = self.reach(slabs, settle=not find_escape and not tight,
                                              hint=hint)
            if hit is not None:
                witness = frozenset(slabs[q] for q in _path_slabs(parent, hit))
            if settled:
                # a path to the unbounded component through slabs at the band: as below
                # (no escape searched), but found before the whole reachable set is built
                lv = min(slabs[q][0] for q in _path_slabs(parent, hit))
                return EngineOutcome(verdict=Verdict.UNCERTAIN, slabs=slabs,
                                     band=self.margin_of(lv), iterations=iterations,
                                     stopped=Stop.PATH, witness=witness)
            reach = {s for s, _ in parent}
            if hit is None:
                used = set(reach)
                if len(slabs) > 1:
                    for s in reach:
                        used.update({(s - 1) % len(slabs), (s + 1) % len(slabs)})
                lv = min(slabs[s][0] for s in used)  # the coarsest slab the proof relies on
                proven = EngineOutcome(verdict=Verdict.CAGED, slabs=slabs,
                                       band=self.margin_of(lv), iterations=iterations,
                                       witness=witness)
                coarse = [s for s in used if self.margin_of(slabs[s][0]) > self.band]
                if not tight or not coarse or len(slabs) + len(coarse) > self.max_slabs:
                    return proven
                slabs = self.split(slabs, set(coarse))
                continue
            if proven is not None:
                # a finer partition lost the proof (possible in principle, as the polygonal
                # sets are not nested): the coarser proof stands
                return proven
            if find_escape:
                esc = self.escape(slabs, reach)
                if esc is not None:
                    return EngineOutcome(verdict=Verdict.ESCAPES, slabs=slabs, band=esc.band,
                                         iterations=iterations, path=esc.path, check=esc.check,
                                         kappa_start=esc.kappa_start, witness=witness)
            refine = [s for s in reach if self.margin_of(slabs[s][0]) > self.band]
            if refine:
                # counterexample-guided: refine the slabs of one path to the unbounded
                # component first (and their neighbours); all reachable ones only when the
                # path is already at the requested band
                wit = set()
                node = hit
                while node is not None:
                    wit.update({(node[0] + o) % len(slabs) for o in (-1, 0, 1)})
                    node = parent[node]
                wref = [s for s in refine if s in wit]
                if wref:
                    refine = wref
                elif not find_escape:
                    # the path to the unbounded component only uses slabs at the band,
                    # which are never split again, so no refinement can prove the cage;
                    # no escape is searched: stop
                    lv = min(slabs[q][0] for q in _path_slabs(parent, hit))
                    return EngineOutcome(verdict=Verdict.UNCERTAIN, slabs=slabs,
                                         band=self.margin_of(lv), iterations=iterations,
                                         stopped=Stop.PATH, witness=witness)
            lv = min(slabs[s][0] for s in reach)
            if not refine or len(slabs) + len(refine) > self.max_slabs or self.rotation_free:
                stop = Stop.BUDGET if refine and not self.rotation_free else Stop.BAND
                return EngineOutcome(verdict=Verdict.UNCERTAIN, slabs=slabs,
                                     band=self.margin_of(lv), iterations=iterations,
                                     stopped=stop, witness=witness)
            slabs = self.split(slabs, set(refine))

    @staticmethod
    def split(slabs: list, positions: set[int]) -> list:
        """Halve the slabs at the given positions (the list stays sorted by angle)."""
        new = []
        for s, (lvl, i) in enumerate(slabs):
            if s in positions:
                new.extend([(lvl + 1, 2 * i), (lvl + 1, 2 * i + 1)])
            else:
                new.append((lvl, i))
        return new

    # escape certificate ---------------------------------------------------------
    def start_component(self, g0: float) -> tuple[Any, float] | None:
        """Certainly-free component of the start slice (theta = theta0 exactly)."""
        ks = min(self.kappa, g0 / 2.0)
        if ks <= 4 * self.margin:
            return None
        arc = self.r + ks + (self.shape.radius if isinstance(self.shape, Disk) else 0.0)
        q = quad_segs_for(arc, ks / 4.0)
        geom = dilate(self.shape, self.r + ks + self.margin, inscribed=False, quad_segs=q).polygon
        parts, _ = self._free(geom, np.array([self.theta0]))
        inside = np.flatnonzero(shapely.contains_xy(parts, *self.p0))
        if len(inside) == 0:
            return None
        return parts[inside[0]], ks

    def escape(self, slabs: list, reach: set[int]) -> _Escape | None:
        """A certified escape path through certainly-free components, or None."""
        if self._start_comp is False:
            self._start_comp = self.start_component(self.g0)
        if not isinstance(self._start_comp, tuple):
            return None
        start, ks = self._start_comp
        start_outer = bool(shapely.intersects_xy(start, *self.corner))
        nodes: list = ["start"]
        if not start_outer:
            if self.rotation_free:
                return None
            first = [s for s in self.start_slabs(slabs) if s in reach]
            self.ensure("outer", [slabs[s] for s in first])
            starts = []
            for s in first:
                parts = self.outer.parts[slabs[s]]
                area = shapely.area(shapely.intersection(parts, start))
                for a in np.flatnonzero(area > CERTIFIER_TOL.area_fraction * self.scale**2):
                    starts.append((s, int(a)))
            if not starts:
                return None
            # restrict the search to G-reachable slabs: the outer sets are subsets there
            parent, hit = self._bfs_restricted(slabs, starts, reach)
            if hit is None:
                return None
            chain = []
            node = hit
            while node is not None:
                chain.append(node)
                node = parent[node]
            nodes += chain[::-1]
        path = self.build_path(slabs, nodes, start)
        check = verify_path(self.shape, self.robots, self.r, path)
        if not check.ok:
            self.failed_check = check
            return None
        used = [slabs[s][0] for s, _ in nodes[1:]]
        if used:
            lv = min(used)
            margin = self.delta(lv) + self.kappa + self.arc_error(lv)
        else:
            margin = ks + ks / 4.0
        return _Escape(path=path, check=check, band=margin + self.margin, kappa_start=ks)

    def _bfs_restricted(self, slabs: list, starts: list, reach: set[int]):
        """Breadth-first search of the certainly-free graph over the slabs in ``reach``.

        The certainly-free sets of a slab (and the edges of a pair) are built when the
        search first needs them, so slabs it never gets next to are never built; the
        order, parents and result are those of the search over all of them built first.
        """
        store = self.outer
        n = len(slabs)
        parent: dict = {s: None for s in starts}
        queue = deque(starts)
        while queue:
            node = queue.popleft()
            s, a = node
            if a == store.outer[slabs[s]]:
                return parent, node
            nxt, prv = (s + 1) % n, (s - 1) % n
            pairs = ([(slabs[s], slabs[nxt])] if nxt in reach else []) + (
                [(slabs[prv], slabs[s])] if prv in reach else [])
            self.ensure("outer", [key for pr in pairs for key in pr])
            self.ensure_edges("outer", pairs)
            if nxt in reach:
                for ia, ib in store.edges[(slabs[s], slabs[nxt])]:
                    if ia == a and (nxt, ib) not in parent:
                        parent[(nxt, ib)] = node
                        queue.append((nxt, ib))
            if prv in reach:
                for ia, ib in store.edges[(slabs[prv], slabs[s])]:
                    if ib == a and (prv, ia) not in parent:
                        parent[(prv, ia)] = node
                        queue.append((prv, ia))
        return parent, None

    def build_path(self, slabs: list, nodes: list, start: Any) -> np.ndarray:
        """Explicit poses along a chain of certainly-free components (see check_cage)."""
        n = len(slabs)
        cur = self.p0.copy()
        th = self.theta0
        u = self.u0
        poses = [np.array([cur[0], cur[1], th])]
        prev_geom, prev_s = start, None

        def translate(geom: Any, to: np.ndarray) -> None:
            nonlocal cur
            for w in path_in_polygon(geom, cur, to)[1:]:
                poses.append(np.array([w[0], w[1], th]))
            cur = np.asarray(to, dtype=float)

        for s, a in nodes[1:]:
            geom = self.outer.parts[slabs[s]][a]
            inter = largest_polygon(shapely.intersection(prev_geom, geom))
            x = np.array(shapely.point_on_surface(inter).coords[0])
            translate(prev_geom, x)
            if prev_s is not None:
                lo, hi = self.lohi(slabs[prev_s])
                if s == (prev_s + 1) % n:
                    th += hi - u
                    u = hi if s != 0 else 0.0
                else:
                    th -= u - lo
                    u = lo if prev_s != 0 else 2 * math.pi
                poses.append(np.array([cur[0], cur[1], th]))
            prev_geom, prev_s = geom, s
        # leave through the unbounded component to a pose beyond the robots' reach
        d = cur - self.cbar
        nd = float(np.hypot(*d))
        direction = d / nd if nd > 0 else np.array([1.0, 0.0])
        far_pt = self.cbar + self.target * direction
        translate(prev_geom, far_pt)
        arr = np.array(poses)
        keep = np.ones(len(arr), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(arr, axis=0)) > CERTIFIER_TOL.path_rounding * self.scale, axis=1)
        return arr[keep]
