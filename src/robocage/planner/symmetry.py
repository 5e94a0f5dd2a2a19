"""Symmetries of a shape and congruent formations (the planner certifies one of each kind)."""

from __future__ import annotations

import math

import numpy as np

from ..config import PLANNER_TOL
from ..immobilization import angular_gaps
from ..shapes import Disk, MultiPiece, Polygon, Shape

__all__: list[str] = []


def symmetries(shape: Shape) -> list[np.ndarray]:
    """Orthogonal 2x2 maps (about the centroid) that map a polygon (or pieces) onto itself."""
    if isinstance(shape, MultiPiece):
        v = np.vstack([p.vertices for p in shape.pieces])
    elif not isinstance(shape, Polygon):
        return [np.eye(2)]
    else:
        v = shape.vertices
    scale = max(1.0, float(np.abs(v).max()))
    tol = PLANNER_TOL.symmetry * scale
    out: list[np.ndarray] = []
    r0 = math.hypot(*v[0])
    th0 = math.atan2(v[0, 1], v[0, 0])
    for j in range(len(v)):
        if abs(math.hypot(*v[j]) - r0) > tol:
            continue
        thj = math.atan2(v[j, 1], v[j, 0])
        phi = thj - th0
        c, s = math.cos(phi), math.sin(phi)
        rot = np.array([[c, -s], [s, c]])
        psi = th0 + thj  # reflection across the line at angle psi / 2
        c2, s2 = math.cos(psi), math.sin(psi)
        ref = np.array([[c2, s2], [s2, -c2]])
        for g in (rot, ref):
            img = v @ g.T
            dmin = np.hypot(*(img[:, None, :] - v[None, :, :]).transpose(2, 0, 1)).min(axis=1)
            if np.all(dmin <= tol) and not any(np.allclose(g, h) for h in out):
                out.append(g)
    return out or [np.eye(2)]


def congruent(shape: Shape, syms: list[np.ndarray], a: np.ndarray, b: np.ndarray,
               tol: float) -> bool:
    """Tell whether some symmetry of the shape maps contact set a (k, 2) onto b within tol."""
    if len(a) != len(b):
        return False
    if isinstance(shape, Disk):
        # a disk's symmetries are all rotations and reflections: compare the cyclic
        # sequences of angular gaps up to shift and reversal
        ga = angular_gaps(np.arctan2(a[:, 1], a[:, 0]))
        gb = angular_gaps(np.arctan2(b[:, 1], b[:, 0]))
        rad = float(np.hypot(*a[0]))
        atol = tol / max(rad, PLANNER_TOL.symmetry)
        k = len(ga)
        for seq in (gb, gb[::-1]):
            for sft in range(k):
                if np.all(np.abs(np.roll(seq, sft) - ga) <= atol):
                    return True
        return False
    for g in syms:
        img = a @ g.T
        dmin = np.hypot(*(img[:, None, :] - b[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        if np.all(dmin <= tol):
            return True
    return False
