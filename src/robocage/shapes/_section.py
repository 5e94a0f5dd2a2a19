"""Exact planar sections of a closed triangle mesh (vectorised numpy + shapely).

The set a robot of height ``h`` can touch is the ground projection of the part of the solid
inside the slab ``0 <= z <= h`` (the solid rests on ``z = 0``). For a closed surface, every
vertical line through that part first meets it (from below) on a face whose outward normal
points down, or on the ground plane, which is a down-facing face too. So the projection is the
union of the projections of the **down-facing** triangles clipped to the slab: about half the
faces, each clipped to a triangle or a quadrilateral, projected, and united.

The union is first tried as a coverage union (fast; valid when the projected pieces do not
overlap, as for every convex solid); it is accepted only if its area equals the sum of the
pieces' areas and it is valid. Otherwise the faces are grouped in connected patches (a patch
of down-facing faces has no fold, so its projection is usually a coverage, again verified),
and the patches are united with the exact overlay union; small patches already covered by
the big ones are skipped (exact ``covers`` test).
"""

from __future__ import annotations

import numpy as np
import shapely

from ..config import GEOMETRY_TOL

__all__ = ["down_pieces", "project_union"]


def _crossings(v: np.ndarray, ia: np.ndarray, ib: np.ndarray, h: float) -> np.ndarray:
    """Points ``(N, 2)`` where edges ``(ia, ib)`` cross ``z = h``; each edge is evaluated
    from its lower vertex index, so faces sharing an edge get bitwise-equal points."""
    lo = np.minimum(ia, ib)
    hi = np.maximum(ia, ib)
    a, b = v[lo], v[hi]
    t = (h - a[:, 2]) / (b[:, 2] - a[:, 2])
    return a[:, :2] + t[:, None] * (b[:, :2] - a[:, :2])


def down_pieces(vertices: np.ndarray, faces: np.ndarray,
                zmax: float | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Projected pieces of the down-facing faces clipped to ``z <= zmax``.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Mesh vertices (m), z up, lowest point at z = 0.
    faces : ndarray, shape (F, 3)
        Triangles, wound counter-clockwise seen from outside.
    zmax : float or None
        Top of the slab (m); ``None`` = no clipping (the whole ground projection).

    Returns
    -------
    list of (ndarray, ndarray)
        Rings ``(M, 3, 2)`` (triangles) and ``(M, 4, 2)`` (quadrilaterals), x-y in metres,
        each with the ``(M, 3)`` vertex indices of the face it came from.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    p = v[f]  # (F, 3, 3)
    nz = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
          - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    ext = np.ptp(v[:, :2], axis=0) if len(v) else np.ones(2)
    tiny = GEOMETRY_TOL.degenerate_area_rel * float(max(ext[0] * ext[1], ext.max() ** 2, 1e-300))
    keep = nz < -2.0 * tiny  # twice the signed projected area, clockwise seen from above
    f, p = f[keep], p[keep]
    if zmax is None:
        return [(p[:, :, :2], f)]
    above = p[:, :, 2] > zmax
    na = above.sum(axis=1)
    out = [(p[na == 0][:, :, :2], f[na == 0])]
    # one vertex above: roll so that it is the third; ring a, b, x(b, c), x(c, a)
    sel = na == 1
    if sel.any():
        fs, ab = f[sel], above[sel]
        shift = np.argmax(ab, axis=1) - 2  # roll left so the above vertex lands at index 2
        idx = (np.arange(3)[None, :] + shift[:, None] + 3) % 3
        fr = np.take_along_axis(fs, idx, axis=1)
        q = np.empty((len(fr), 4, 2))
        q[:, 0] = v[fr[:, 0], :2]
        q[:, 1] = v[fr[:, 1], :2]
        q[:, 2] = _crossings(v, fr[:, 1], fr[:, 2], zmax)
        q[:, 3] = _crossings(v, fr[:, 2], fr[:, 0], zmax)
        out.append((q, fs))
    # two vertices above: roll so the one below is first; ring a, x(a, b), x(c, a)
    sel = na == 2
    if sel.any():
        fs, ab = f[sel], above[sel]
        shift = np.argmin(ab, axis=1)
        idx = (np.arange(3)[None, :] + shift[:, None]) % 3
        fr = np.take_along_axis(fs, idx, axis=1)
        q = np.empty((len(fr), 3, 2))
        q[:, 0] = v[fr[:, 0], :2]
        q[:, 1] = _crossings(v, fr[:, 0], fr[:, 1], zmax)
        q[:, 2] = _crossings(v, fr[:, 2], fr[:, 0], zmax)
        out.append((q, fs))
    return [o for o in out if len(o[0])]


def _ring_areas(rings: np.ndarray) -> np.ndarray:
    x, y = rings[:, :, 0], rings[:, :, 1]
    return 0.5 * np.abs((x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1))


def _components(faces: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of faces ``(M, 3)`` sharing an edge: ``(count, labels (M,))``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = len(faces)
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(m), 3)
    _, inv = np.unique(e, axis=0, return_inverse=True)
    order = np.argsort(inv, kind="stable")
    inv_s, own_s = inv.ravel()[order], owner[order]
    same = inv_s[1:] == inv_s[:-1]
    a, b = own_s[:-1][same], own_s[1:][same]
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    return connected_components(g, directed=False)


def _checked_coverage(polys: np.ndarray, areas: np.ndarray) -> shapely.Geometry | None:
    """Coverage union of ``polys`` if it is exact (valid, area = sum of areas), else None."""
    total = float(areas.sum())
    try:
        cov = shapely.coverage_union_all(polys)
    except shapely.errors.GEOSException:
        return None
    if cov.is_valid and abs(cov.area - total) <= GEOMETRY_TOL.section_area_rel * max(total, 1e-300):
        return cov
    return None


def project_union(pieces: list[tuple[np.ndarray, np.ndarray]]) -> tuple[shapely.Geometry, str]:
    """Union of the projected pieces; returns ``(geometry, method)``.

    ``method`` is ``"coverage"`` (all pieces tile the plane without overlap: one verified
    coverage union), ``"patches"`` (per connected patch of faces a verified coverage union,
    overlay union of the patches, pieces inside the big patches skipped after an exact
    containment test) or ``"overlay"`` (some patch overlaps itself: general union).
    """
    rings, faces, areas = [], [], []
    for rg, fc in pieces:
        a = _ring_areas(rg)
        ok = a > 0.0
        rings.append(shapely.polygons(rg[ok]))
        faces.append(fc[ok])
        areas.append(a[ok])
    if not rings or sum(len(r) for r in rings) == 0:
        return shapely.Polygon(), "coverage"
    polys = np.concatenate(rings)
    fids = np.concatenate(faces)
    area = np.concatenate(areas)
    cov = _checked_coverage(polys, area)
    if cov is not None:
        return cov, "coverage"
    n, labels = _components(fids)
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(n + 1))
    patch_area = np.bincount(labels, weights=area, minlength=n)
    # big patches first: small ones are often inside them and then need no union at all
    method = "patches"
    parts, small = [], []
    big_cut = 1e-3 * float(area.sum())
    for c in np.argsort(-patch_area, kind="stable"):
        idx = order[bounds[c]:bounds[c + 1]]
        if patch_area[c] < big_cut:
            small.append(idx)
            continue
        part = _checked_coverage(polys[idx], area[idx])
        if part is None:
            part, method = shapely.union_all(polys[idx]), "overlay"
        parts.append(part)
    merged = shapely.union_all(parts) if parts else None
    if small:
        rest = polys[np.concatenate(small)]
        if merged is not None:
            shapely.prepare(merged)
            rest = rest[~shapely.covers(merged, rest)]
        if len(rest):
            extra = shapely.union_all(rest)
            merged = extra if merged is None else shapely.union(merged, extra)
            method = "overlay"
    return (merged if merged is not None else shapely.Polygon()), method
