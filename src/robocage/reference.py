"""Brute-force reference for the caging test: a grid flood fill in ``(x, y, theta)``.

Slow and simple on purpose; used by tests and benchmarks to check
`robocage.cspace.check_cage`. It shares no geometry code with it: the clearance is
computed here with numpy only (segment distances and a crossing-number inside test), and
no polygon offsetting or set operations are used.

Method
------
Cells of size ``h x h x dth`` are centred at the start pose plus integer multiples of
``(h, h, dth)`` (``dth = 2 pi / n_theta``; theta wraps). They cover a square containing the
disk of radius ``R_c + rho + r`` around the mean robot position, plus a margin. At each cell
centre the exact clearance ``g = min_i dist(c_i, object) - r`` is computed. Within a cell
no object point moves more than ``L = h sqrt(2) / 2 + rho dth / 2`` from its position at
the centre (half the cell diagonal plus an arc of half the angular width), and the clearance
is 1-Lipschitz in that motion, so

* ``g > L``: every configuration in the (closed) cell is free;
* ``g < -L``: every configuration in the cell collides;
* otherwise unknown.

``caged`` if the 26-connected flood fill (theta wrapping) from the start cell through cells
that are not certainly blocked never reaches the border of the grid: a continuous free path
visits only such cells, and consecutive cells along it share at least a corner. ``escapes``
if the 6-connected flood fill through certainly free cells reaches the border: the straight
segment between the centres of two face-adjacent cells lies in their union, and from a
border cell the object translates out of the square, beyond which every pose is free and
moving outward stays free. Otherwise ``uncertain``. ``band`` is ``L``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import InvalidInputError, InvalidParameterError, InvalidShapeError, LimitExceededError
from .shapes import Disk, MultiPiece, Polygon, Shape, as_pose, check_nonnegative, check_positive

__all__ = ["ReferenceResult", "clearance", "reference_cage", "grid_for_band"]


def _robots(robots: Any) -> np.ndarray:
    try:
        c = np.array(robots, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError("robots must be a list of [x, y] pairs, shape (N, 2)") from None
    if c.ndim != 2 or c.shape[1] != 2 or len(c) == 0:
        raise InvalidInputError(f"robots must have shape (N, 2) with N >= 1, got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InvalidInputError("robots contain NaN or infinite coordinates")
    return c


def _check_shape(shape: Any) -> Shape:
    if not isinstance(shape, (Polygon, Disk, MultiPiece)):
        raise InvalidShapeError(f"shape must be a Polygon, Disk or MultiPiece, got "
                                f"{type(shape).__name__}")
    return shape


def _polygon_signed_distance(vertices: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Signed distance of points ``q`` (N, 2) to the polygon ``vertices`` (n, 2); < 0 inside."""
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    best = np.full(len(q), np.inf)
    inside = np.zeros(len(q), dtype=bool)
    for (ax, ay), (bx, by) in zip(a, b, strict=False):
        ex, ey = bx - ax, by - ay
        px, py = q[:, 0] - ax, q[:, 1] - ay
        t = np.clip((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        d = np.hypot(px - t * ex, py - t * ey)
        np.minimum(best, d, out=best)
        # crossing number with the ray from q towards +x
        up = (ay > q[:, 1]) != (by > q[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (q[:, 1] - ay) * ex / ey
        inside ^= up & (q[:, 0] < xint)
    return np.where(inside, -best, best)


def clearance(shape: Shape, robots: Any, robot_radius: float, poses: Any) -> np.ndarray:
    """Exact clearance ``min_i dist(c_i, object at pose) - r`` (m), numpy only.

    Parameters
    ----------
    shape : Polygon or Disk
    robots : array_like, shape (k, 2)
        Robot centres (m).
    robot_radius : float
        r >= 0 (m).
    poses : array_like, shape (M, 3)
        Object poses ``(x, y, theta)``.

    Returns
    -------
    ndarray, shape (M,)
        Non-negative iff the pose is free (negative: penetration).
    """
    shape = _check_shape(shape)
    c = _robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    try:
        q = np.asarray(poses, dtype=float).reshape(-1, 3)
    except (TypeError, ValueError):
        raise InvalidInputError("poses must be an array of (x, y, theta), shape (M, 3)") from None
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("poses contain NaN or infinite values")
    return _clearance(shape, c, r, q)


def _clearance(shape: Shape, c: np.ndarray, r: float, q: np.ndarray) -> np.ndarray:
    out = np.full(len(q), np.inf)
    cs, sn = np.cos(q[:, 2]), np.sin(q[:, 2])
    for cx, cy in c:
        dx, dy = cx - q[:, 0], cy - q[:, 1]
        if isinstance(shape, Disk):
            ox, oy = shape.center  # disk centre at the pose: Rot(theta) center
            g = np.hypot(dx - (cs * ox - sn * oy), dy - (sn * ox + cs * oy)) - shape.radius
        elif isinstance(shape, MultiPiece):  # disjoint pieces: the least over the pieces
            loc = np.column_stack([cs * dx + sn * dy, -sn * dx + cs * dy])
            g = np.min([_polygon_signed_distance(p.vertices, loc) for p in shape.pieces], axis=0)
        else:
            loc = np.column_stack([cs * dx + sn * dy, -sn * dx + cs * dy])
            g = _polygon_signed_distance(shape.vertices, loc)  # type: ignore[attr-defined]
        np.minimum(out, g, out=out)
    return out - r


@dataclass(frozen=True)
class ReferenceResult:
    """Verdict of the grid flood fill `reference_cage`.

    Attributes
    ----------
    verdict : {"caged", "escapes", "uncertain"}
    band : float
        The Lipschitz cell margin ``L`` (m).
    h : float
        Cell size in x and y (m).
    dth : float
        Cell size in theta (rad).
    grid : tuple of int
        ``(nx, ny, n_theta)``.
    free_cells, blocked_cells, unknown_cells : int
        Cell counts by class.
    seconds : float
        Wall time (s).
    """

    verdict: str
    band: float
    h: float
    dth: float
    grid: tuple
    free_cells: int
    blocked_cells: int
    unknown_cells: int
    seconds: float

    def to_json(self) -> dict:
        """Plain-JSON form of the reference verdict."""
        return {
            "verdict": self.verdict,
            "band": float(self.band),
            "h": float(self.h),
            "dth": float(self.dth),
            "grid": [int(v) for v in self.grid],
            "free_cells": int(self.free_cells),
            "blocked_cells": int(self.blocked_cells),
            "unknown_cells": int(self.unknown_cells),
            "seconds": float(self.seconds),
        }


def _motion_radius(shape: Shape) -> float:
    """Largest speed (m/rad) of an object point under rotation about the frame origin.

    A disk moves only with its centre.
    """
    if isinstance(shape, Disk):
        return math.hypot(*shape.center)
    return float(shape.rho)


def grid_for_band(shape: Shape, band: float) -> tuple[float, int]:
    """Cell size ``h`` (m) and ``n_theta`` whose margin ``L`` is at most ``band`` (m).

    Splits ``band`` as 2/3 translation, 1/3 rotation (this minimises the cell count
    ``~ 1 / (h^2 dth)`` under ``h sqrt(2)/2 + rho dth/2 <= band``). A disk needs no theta cells.
    """
    shape = _check_shape(shape)
    b = check_positive("band", band) * (1.0 - 1e-9)  # keep L <= band despite rounding
    rho = _motion_radius(shape)
    if rho == 0.0:
        return b * math.sqrt(2.0), 1
    h = (2.0 * b / 3.0) * math.sqrt(2.0)
    dth = 2.0 * (b / 3.0) / rho
    return h, max(3, int(math.ceil(2.0 * math.pi / dth)))


def _union_find_components(n_labels: int, pairs: list[np.ndarray]) -> np.ndarray:
    if pairs:
        e = np.concatenate(pairs)
    else:
        e = np.zeros((0, 2), dtype=np.int64)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_labels + 1, n_labels + 1))
    _, comp = connected_components(g, directed=False)
    return comp


def _pairs(la: np.ndarray, lb: np.ndarray, offsets: list[tuple[int, int]]) -> np.ndarray:
    """Label pairs (la at (x, y), lb at (x + dx, y + dy)) for cells both labelled."""
    nx, ny = la.shape
    base = np.int64(max(int(la.max()), int(lb.max())) + 1)
    out = []
    for dx, dy in offsets:
        xa = slice(max(0, -dx), nx - max(0, dx))
        ya = slice(max(0, -dy), ny - max(0, dy))
        xb = slice(max(0, dx), nx - max(0, -dx))
        yb = slice(max(0, dy), ny - max(0, -dy))
        a, b = la[xa, ya], lb[xb, yb]
        m = (a > 0) & (b > 0)
        if m.any():
            out.append(a[m].astype(np.int64) * base + b[m])
    if not out:
        return np.zeros((0, 2), dtype=np.int64)
    key = np.unique(np.concatenate(out))
    return np.column_stack([key // base, key % base])


def reference_cage(shape: Shape, robots: Any, robot_radius: float,  # noqa: PLR0913
                   pose: Any = (0.0, 0.0, 0.0), *, h: float | None = None,
                   n_theta: int | None = None, band: float | None = None,
                   max_cells: int = 200_000_000,
                   max_slice_cells: int = 4_000_000) -> ReferenceResult:
    """Grid flood-fill caging verdict (see the module docstring for the method).

    Parameters
    ----------
    shape : Polygon or Disk
    robots : array_like, shape (k, 2)
    robot_radius : float
        r >= 0 (m).
    pose : (x, y, theta)
        Start pose; it is the centre of the start cell.
    h, n_theta : float, int, optional
        Cell size (m) and number of theta cells. Give both, or give ``band`` instead.
    band : float, optional
        Largest allowed cell margin ``L`` (m); chooses ``h`` and ``n_theta`` by
        `grid_for_band`.
    max_cells : int
        Refuse grids with more cells than this (LimitExceededError, before any allocation).
    max_slice_cells : int
        Refuse grids whose x-y slice (allocated at once) has more cells than this.

    Returns
    -------
    ReferenceResult
    """
    t0 = time.perf_counter()
    shape = _check_shape(shape)
    c = _robots(robots)
    r = check_nonnegative("robot radius", robot_radius)
    x0, y0, th0 = as_pose(pose)
    if band is not None:
        h, n_theta = grid_for_band(shape, band)
    if h is None or n_theta is None:
        raise InvalidParameterError("give either band or both h and n_theta")
    h = check_positive("cell size h", h)
    nt = int(n_theta)
    if nt < 1:
        raise InvalidParameterError(f"n_theta must be >= 1, got {n_theta!r}")
    rho = _motion_radius(shape)
    if rho > 0 and nt < 3:
        raise InvalidParameterError("a polygon needs n_theta >= 3")
    dth = 2.0 * math.pi / nt
    L = h * math.sqrt(2.0) / 2.0 + rho * dth / 2.0
    cbar = c.mean(axis=0)
    W = float(np.hypot(*(c - cbar).T).max()) + float(shape.rho) + r + h
    sx = (abs(cbar[0] - x0) + 2 * W) / h + 4  # cells along x, an upper bound
    sy = (abs(cbar[1] - y0) + 2 * W) / h + 4
    if not (math.isfinite(sx) and math.isfinite(sy)) or sx * sy * nt > 1.01 * max_cells + 64:
        raise LimitExceededError(f"reference grid too large (about {sx:.3g}x{sy:.3g}x{nt} "
                                 f"cells, limit max_cells={max_cells})")
    ix = np.arange(min(0, math.floor((cbar[0] - W - x0) / h) - 1),
                   max(0, math.ceil((cbar[0] + W - x0) / h) + 1) + 1)
    iy = np.arange(min(0, math.floor((cbar[1] - W - y0) / h) - 1),
                   max(0, math.ceil((cbar[1] + W - y0) / h) + 1) + 1)
    nx, ny = len(ix), len(iy)
    if nx * ny * nt > max_cells:
        raise LimitExceededError(f"reference grid too large ({nx}x{ny}x{nt} cells, limit "
                                 f"max_cells={max_cells})")
    if nx * ny > max_slice_cells:
        raise LimitExceededError(f"reference grid slice too large ({nx}x{ny} cells, limit "
                                 f"max_slice_cells={max_slice_cells})")
    sx, sy = int(np.flatnonzero(ix == 0)[0]), int(np.flatnonzero(iy == 0)[0])
    X, Y = np.meshgrid(x0 + ix * h, y0 + iy * h, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel()])
    border = np.zeros((nx, ny), dtype=bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True

    s8 = np.ones((3, 3), dtype=bool)
    s4 = ndimage.generate_binary_structure(2, 1)
    off9 = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    counts = [0, 0, 0]
    state: dict[str, dict[str, Any]] = {}
    for kind in ("nb", "free"):
        state[kind] = {"n": 0, "pairs": [], "border": [], "first": None, "prev": None, "start": 0}
    for k in range(nt):
        th = th0 + k * dth
        q = np.column_stack([P, np.full(len(P), th)])
        g = _clearance(shape, c, r, q).reshape(nx, ny)
        free = g > L
        blocked = g < -L
        counts[0] += int(free.sum())
        counts[1] += int(blocked.sum())
        counts[2] += int(free.size - free.sum() - blocked.sum())
        for kind, mask, struct, offs in (("nb", ~blocked, s8, off9), ("free", free, s4, [(0, 0)])):
            st = state[kind]
            lab, n = ndimage.label(mask, structure=struct)
            lab = np.where(lab > 0, lab + st["n"], 0)
            st["n"] += n
            st["border"].append(np.unique(lab[border & (lab > 0)]))
            if k == 0:
                st["first"] = lab
                st["start"] = int(lab[sx, sy])
            else:
                st["pairs"].append(_pairs(st["prev"], lab, offs))
            st["prev"] = lab
    if nt >= 3:
        for kind, offs in (("nb", off9), ("free", [(0, 0)])):
            st = state[kind]
            st["pairs"].append(_pairs(st["prev"], st["first"], offs))
    reached: dict[str, bool | None] = {}
    for kind in ("nb", "free"):
        st = state[kind]
        if st["start"] == 0:
            reached[kind] = None
            continue
        comp = _union_find_components(st["n"], st["pairs"])
        b = np.concatenate(st["border"]) if st["border"] else np.zeros(0, dtype=int)
        reached[kind] = bool(np.any(comp[b] == comp[st["start"]])) if len(b) else False
    if reached["nb"] is False:
        verdict = "caged"
    elif reached["free"]:
        verdict = "escapes"
    else:
        verdict = "uncertain"
    return ReferenceResult(verdict, L, h, dth, (nx, ny, nt), counts[0], counts[1], counts[2],
                           time.perf_counter() - t0)
