"""A seeded corpus of awkward meshes, through ``from_mesh`` and ``plan``: never an internal error.

Generated (seeded) the way real files come: open shells, tables on legs, slivers, convex
decompositions with micrometre gaps, faces split at seams. Each object either plans a
certified cage whose robots stand clear of the object, or is refused with a typed one-line
error (:class:`robocage.errors.RobocageError`); nothing else may escape.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import robocage
from robocage.errors import NotCageableError, RobocageError
from robocage.shapes import from_mesh


def _shell(rng):
    m = trimesh.creation.icosphere(subdivisions=2, radius=rng.uniform(0.3, 0.5))
    keep = rng.random(len(m.faces)) > 0.05  # a few faces missing
    m.update_faces(keep)
    return m


def _table(rng):
    leg, span, top = rng.uniform(0.15, 0.3), rng.uniform(0.5, 0.9), rng.uniform(0.45, 0.8)
    parts = [trimesh.creation.box((span + leg, span * 0.8 + leg, 0.04)).apply_translation([0, 0, top])]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(trimesh.creation.box((leg, leg, top)).apply_translation(
                [sx * span / 2, sy * span * 0.4, top / 2]))
    return trimesh.util.concatenate(parts)


def _sliver(rng):
    return trimesh.creation.box((rng.uniform(0.8, 1.2), rng.uniform(0.05, 0.1), 0.3))


def _blob(rng):
    """Convex hulls of a random walk, a few micrometres apart (a decomposition's gaps)."""
    parts, x = [], 0.0
    for _ in range(int(rng.integers(3, 6))):
        w = rng.uniform(0.15, 0.3)
        pts = np.column_stack([rng.uniform(x, x + w, 12), rng.uniform(-0.2, 0.2, 12),
                               rng.uniform(0.0, 0.4, 12)])
        pts[:4, 0] = x  # a flat face at x (shared with the previous hull, minus a gap)
        pts[4:8, 0] = x + w
        parts.append(trimesh.convex.convex_hull(pts))
        x += w + rng.uniform(1e-6, 5e-5)
    return trimesh.util.concatenate(parts)


def _seams(rng):
    """A box whose faces do not share vertices (as OBJ files split at texture seams)."""
    b = trimesh.creation.box((rng.uniform(0.4, 0.8), rng.uniform(0.3, 0.6), 0.4))
    tri = b.vertices[b.faces].reshape(-1, 3)
    return trimesh.Trimesh(tri, np.arange(len(tri)).reshape(-1, 3), process=False)


@pytest.mark.slow
@pytest.mark.parametrize("kind", [_shell, _table, _sliver, _blob, _seams])
def test_generated_meshes_plan_or_are_refused_cleanly(kind):
    rng = np.random.default_rng(sum(map(ord, kind.__name__)))
    mesh = kind(rng)
    try:
        shape = from_mesh(mesh)
        plan = robocage.plan(shape, max_robots=6)
    except NotCageableError as exc:
        assert "\n" not in str(exc) and "robots" in str(exc)
        return
    except RobocageError as exc:  # a typed refusal must say what is wrong in one line
        assert "\n" not in str(exc) and len(str(exc)) < 600
        return
    assert plan.verdict == "caged" and plan.eps_star >= 0.01
    assert np.min(shape.signed_distance(plan.robot_positions)) >= 0.15 - 1e-9
