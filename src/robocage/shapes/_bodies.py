"""The bodies of one mesh file made into one rigid solid (see `one_solid`).

Real files are rarely one clean shell: convex decompositions whose hulls overlap, blocks
that touch face to face, a cup and its handle, CAD assemblies exported as several shells,
faces split at texture seams. Every body of a file is part of one rigid object:

1. vertices are merged by position (texture and normal seams do not split a surface);
2. each connected body that is closed is kept; an open one is closed where trimesh's
   hole filling closes it (simple holes);
3. what is still open is replaced by its convex hull (reported as ``hulled``); a flat body
   (no volume even as a hull) is dropped when others have volume, else the whole set of
   open bodies is hulled at once;
4. the closed bodies are fused by a robust boolean union (manifold3d); if the union is
   refused the bodies are kept side by side (the planar section is the same either way:
   the union of their projections).

Bodies that neither overlap nor touch still make one rigid object; `BodyReport`
says how many separate objects the file holds and the least distance between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__: list[str] = []

#: Vertices closer than this fraction of the mesh's extent are one vertex (seams).
_MERGE_REL = 1e-9
#: Bodies closer than this fraction of the extent touch (one object).
_TOUCH_REL = 1e-6


@dataclass(frozen=True)
class BodyReport:
    """What was done to the bodies of a mesh file.

    Attributes
    ----------
    found : int
        Connected bodies in the file (after merging vertices at seams).
    closed : int
        Open bodies closed by filling simple holes.
    hulled : int
        Open bodies replaced by their convex hull (an approximation: larger than the body).
    dropped : int
        Flat bodies (no volume) dropped.
    fused : str
        ``"single"`` (one body), ``"union"`` (manifold3d boolean union) or ``"concatenated"``
        (the union was refused; the bodies are kept side by side).
    objects : int
        Groups of bodies that touch or overlap: more than 1 means the file holds several
        separate objects, moved as one rigid object.
    gap : float or None
        Least distance (m) between two such groups (vertex to surface), ``None`` for one.
    """

    found: int
    closed: int
    hulled: int
    dropped: int
    fused: str
    objects: int
    gap: float | None

    def to_json(self) -> dict:
        """Return the JSON form."""
        return {"found": self.found, "closed": self.closed, "hulled": self.hulled,
                "dropped": self.dropped, "fused": self.fused, "objects": self.objects,
                "gap": self.gap}

    @classmethod
    def from_json(cls, data: Any) -> BodyReport:
        """Read the JSON form back (raises ``KeyError``/``TypeError``/``ValueError``)."""
        gap = data.get("gap")
        return cls(found=int(data["found"]), closed=int(data["closed"]),
                   hulled=int(data["hulled"]), dropped=int(data["dropped"]),
                   fused=str(data["fused"]), objects=int(data["objects"]),
                   gap=None if gap is None else float(gap))

    def describe(self) -> str:
        """One phrase for text output, e.g. ``"15 bodies fused into one solid"``."""
        if self.found <= 1 and not (self.closed or self.hulled or self.dropped):
            return "one body"
        parts = [f"{self.found} bodies"]
        if self.closed:
            parts.append(f"{self.closed} closed")
        if self.hulled:
            parts.append(f"{self.hulled} hulled (open, replaced by their convex hull)")
        if self.dropped:
            parts.append(f"{self.dropped} flat dropped")
        how = {"union": "fused into one solid", "concatenated": "kept side by side (union "
               "refused)", "single": "one solid"}[self.fused]
        text = ", ".join(parts) + f", {how}"
        if self.objects > 1:
            text += (f"; {self.objects} separate objects that do not touch "
                     f"({self.gap:.3g} m apart at the closest), moved as one rigid object")
        return text


def _volume(v: np.ndarray, f: np.ndarray) -> float:
    p = v[f]
    p = p - v.mean(axis=0)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def _hull(tm: Any) -> Any | None:
    """Convex hull of ``tm`` (a trimesh) or None if it is flat (no volume)."""
    try:
        h = tm.convex_hull
    except Exception:  # noqa: BLE001 - qhull raises on flat or too few points
        return None
    ext = float(np.ptp(tm.vertices, axis=0).max())
    if len(h.faces) < 4 or abs(h.volume) <= 1e-9 * ext**3:
        return None
    return h


def _closed(tm: Any) -> Any | None:
    """``tm`` closed and consistently wound (holes filled), or None if it stays open."""
    import trimesh

    m = tm.copy()
    if not m.is_watertight:
        trimesh.repair.fill_holes(m)
        if not m.is_watertight:
            return None
    if not m.is_winding_consistent:
        trimesh.repair.fix_winding(m)
        if not m.is_winding_consistent:
            return None
    if _volume(np.asarray(m.vertices), np.asarray(m.faces)) < 0:
        m.invert()
    return m


def _union(bodies: list) -> Any | None:
    """manifold3d union of closed trimeshes, as a trimesh; None if manifold3d refuses."""
    import trimesh

    try:
        import manifold3d as m3
    except ImportError:
        return None
    mans = []
    for b in bodies:
        mesh = m3.Mesh64(vert_properties=np.asarray(b.vertices, dtype=np.float64),
                         tri_verts=np.asarray(b.faces, dtype=np.uint32))
        try:
            man = m3.Manifold(mesh)
        except Exception:  # noqa: BLE001 - ManifoldError: not an oriented 2-manifold
            return None
        if man.status() != m3.Error.NoError or man.is_empty():
            return None
        mans.append(man)
    out = m3.Manifold.batch_boolean(mans, m3.OpType.Add)
    if out.status() != m3.Error.NoError or out.is_empty():
        return None
    mg = out.to_mesh64()
    res = trimesh.Trimesh(vertices=np.asarray(mg.vert_properties[:, :3], dtype=float),
                          faces=np.asarray(mg.tri_verts, dtype=np.int64), process=True)
    if len(res.faces) == 0 or not res.is_watertight:
        return None
    return res


def _groups(bodies: list, tol: float, may_overlap: bool = False) -> tuple[int, float | None]:
    """Groups of bodies that touch (closer than ``tol``, m) and their least gap (m).

    ``bodies`` do not overlap each other (the shells of a union) unless ``may_overlap``
    (then a vertex of one inside the other counts as distance 0). Exact distances are
    computed only for pairs whose bounding boxes are that close, and for the closest pairs
    of different groups (by box distance, a lower bound) until no box can beat the best.
    """
    n = len(bodies)
    if n <= 1:
        return n, None
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    lo = np.array([b.bounds[0] for b in bodies])
    hi = np.array([b.bounds[1] for b in bodies])
    box = np.linalg.norm(np.maximum(0.0, np.maximum(lo[:, None] - hi[None], lo[None] - hi[:, None])),
                         axis=2)
    exact: dict = {}
    ii, jj = np.nonzero(np.triu(box <= tol, 1))
    for i, j in zip(ii.tolist(), jj.tolist()):
        exact[i, j] = _body_distance(bodies[i], bodies[j], may_overlap)
    near = [(i, j) for (i, j), d in exact.items() if d <= tol]
    a = np.array([p[0] for p in near], dtype=np.int64)
    b = np.array([p[1] for p in near], dtype=np.int64)
    count, labels = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)),
                                         directed=False)
    if count <= 1:
        return 1, None
    iu, ju = np.triu_indices(n, 1)
    apart = labels[iu] != labels[ju]
    iu, ju = iu[apart], ju[apart]
    order = np.argsort(box[iu, ju], kind="stable")
    best = np.inf
    for t in order.tolist():
        i, j = int(iu[t]), int(ju[t])
        if box[i, j] >= best:
            break
        d = exact.get((i, j))
        if d is None:
            d = _body_distance(bodies[i], bodies[j], may_overlap)
        best = min(best, d)
    return int(count), float(best)


def _body_distance(a: Any, b: Any, may_overlap: bool = False) -> float:
    """Distance (m) between two bodies, vertex to surface (an upper bound); 0 if overlapping."""
    from trimesh.proximity import closest_point

    if may_overlap and (a.contains(b.vertices).any() or b.contains(a.vertices).any()):
        return 0.0

    _, da, _ = closest_point(b, a.vertices)
    _, db, _ = closest_point(a, b.vertices)
    return float(min(da.min(), db.min()))


def _unpaired(faces: np.ndarray) -> np.ndarray:
    """Mask of the faces kept: a triangle that appears twice (two solids touching face to
    face, both copies on the shared face) is inside the object, so both copies go."""
    if len(faces) == 0:
        return np.zeros(0, dtype=bool)
    f = np.sort(faces, axis=1).astype(np.int64)
    n = int(f.max()) + 1
    if n < 2_000_000:  # one int64 per triangle: a 1-D unique (fast)
        key = (f[:, 0] * n + f[:, 1]) * n + f[:, 2]
        _, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    else:
        _, inv, counts = np.unique(f, axis=0, return_inverse=True, return_counts=True)
    return counts[inv.ravel()] == 1


def _tri_keys(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """A key per triangle (F,), the same for the same three corners in any order.

    The corners, rounded to 1e-12 m and sorted, as one 72-byte record each.
    """
    corners = np.round(v[f], 12)  # (F, 3, 3)
    order = np.lexsort((corners[..., 2], corners[..., 1], corners[..., 0]), axis=-1)
    rows = np.ascontiguousarray(np.take_along_axis(corners, order[..., None], axis=1)
                                .reshape(-1, 9)) + 0.0  # -0.0 and 0.0 alike
    return rows.view(np.dtype((np.void, rows.dtype.itemsize * 9))).ravel()


def _without_copies(parts: list, ext: float) -> list:
    """Drop the open parts that lie on the surface of closed parts (the copies that a split
    returns of a face shared by two closed bodies touching face to face)."""
    closed = [p for p in parts if p.is_watertight]
    if not closed or len(closed) == len(parts):
        return parts
    from trimesh.proximity import closest_point

    out = []
    for p in parts:
        if p.is_watertight:
            out.append(p)
            continue
        pts = np.vstack([p.vertices, p.triangles_center])
        on = np.zeros(len(pts), dtype=bool)
        for c in closed:
            _, d, _ = closest_point(c, pts)
            on |= d <= _TOUCH_REL * ext
        if not on.all():
            out.append(p)
    return out


def one_solid(tm: Any, touch: float = 0.0) -> tuple[Any, BodyReport]:
    """Make the bodies of ``tm`` (a trimesh, metres, z up) one closed rigid solid.

    Bodies closer than ``touch`` (m; at least ``1e-6`` of the mesh's extent) count as
    touching in the report (a decomposition's gap, welded in the section).

    Returns
    -------
    (trimesh.Trimesh, BodyReport)
        The solid (closed, outward winding; possibly several disjoint shells when the
        union was refused or the bodies do not touch) and what was done.

    Raises
    ------
    ValueError
        Nothing with volume is left (every body is flat).
    """
    import trimesh

    ext = float(np.ptp(tm.vertices, axis=0).max())
    m = trimesh.Trimesh(vertices=np.asarray(tm.vertices, float), faces=np.asarray(tm.faces),
                        process=False)
    m.merge_vertices(merge_tex=True, merge_norm=True,
                     digits_vertex=max(0, int(-np.floor(np.log10(max(_MERGE_REL * ext, 1e-300))))))
    m.update_faces(m.nondegenerate_faces())
    m.update_faces(_unpaired(np.asarray(m.faces)))
    m.remove_unreferenced_vertices()
    clean = len(m.faces) > 0 and m.is_watertight and m.is_winding_consistent
    if clean:  # every body closed (the usual file): no repair, no copies
        one = int(trimesh.graph.connected_components(m.edges, min_len=1).__len__()) == 1
        parts = [m] if one else list(m.split(only_watertight=False, repair=False))
        given = None
    else:
        # trimesh's split fills simple holes of each part (repair=True); a part with a
        # face the file did not have was closed so
        parts = _without_copies(list(m.split(only_watertight=False, repair=True)), ext) \
            if len(m.faces) else []
        given = _tri_keys(np.asarray(m.vertices), np.asarray(m.faces))
    found = len(parts)
    closed_n = hulled = dropped = 0
    solids: list = []
    open_parts: list = []
    for p in parts:
        if clean:  # closed and consistently wound: only its orientation may need a flip
            if _volume(np.asarray(p.vertices), np.asarray(p.faces)) < 0:
                p.invert()
            solids.append(p)
            continue
        if p.is_watertight and p.is_winding_consistent:
            solids.append(_closed(p))
            if given is not None:
                keys = _tri_keys(np.asarray(p.vertices), np.asarray(p.faces))
                closed_n += int(not np.isin(keys, given).all())
            continue
        c = _closed(p)
        if c is not None and abs(c.volume) > 1e-12 * ext**3:
            solids.append(c)
            closed_n += 1
        else:
            open_parts.append(p)
    for p in open_parts:
        h = _hull(p)
        if h is None:
            dropped += 1
        else:
            solids.append(h)
            hulled += 1
    solids = [s for s in solids if s is not None
              and abs(_volume(np.asarray(s.vertices), np.asarray(s.faces))) > 1e-12 * ext**3]
    if not solids and open_parts:  # only flat sheets (a box of zero-thickness walls)
        h = _hull(trimesh.util.concatenate(open_parts))
        if h is not None:
            solids, hulled, dropped = [h], len(open_parts), 0
    if not solids:
        raise ValueError("no body of the mesh has a volume (all flat or degenerate)")
    if len(solids) == 1:
        return solids[0], BodyReport(found, closed_n, hulled, dropped, "single", 1, None)
    fused = _union(solids)
    if fused is None:
        fused = trimesh.util.concatenate(solids)
        objects, gap = _groups(solids, max(touch, _TOUCH_REL * ext), may_overlap=True)
        return fused, BodyReport(found, closed_n, hulled, dropped, "concatenated", objects, gap)
    shells = fused.split(only_watertight=False)
    objects, gap = _groups(list(shells), max(touch, _TOUCH_REL * ext))
    return fused, BodyReport(found, closed_n, hulled, dropped, "union", objects, gap)
