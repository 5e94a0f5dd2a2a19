"""Speed of loading and sectioning meshes (``python -m benchmarks mesh``).

For each mesh file, the time of :func:`robocage.shapes.from_mesh` (read, validate, repair
check, section, hole test) is compared with ``trimesh.load`` of the same file alone, in the
same process: the ratio is the number to compare across machines. Target: a 100k-face mesh
loads and sections in under 1 s. Timings are wall-clock medians (the machine may be loaded).

Meshes: icospheres (convex: one coverage union), an L with an overhang above the band
(non-convex, still one coverage), a block with a slot inside the band (two overlapping
layers: per-patch coverage and an overlay union of the patches), and a stress case, the L
with noisy vertices (thousands of wall slivers to unite).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely
import trimesh

from robocage.shapes import from_mesh

__all__ = ["main"]


def _timed(fn, repeat: int = 5):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def _subdivided(m: trimesh.Trimesh, faces: int) -> trimesh.Trimesh:
    while len(m.faces) < faces:
        m = m.subdivide()
    return m


def _meshes(tmp: Path) -> dict[str, Path]:
    out = {}
    out["icosphere"] = trimesh.creation.icosphere(subdivisions=6, radius=0.5)  # 81,920 faces
    out["icosphere (large)"] = trimesh.creation.icosphere(subdivisions=7, radius=0.5)
    # non-convex: an x-z profile with an overhang above the band, extruded along y
    prof = shapely.Polygon([(0, 0), (1, 0), (1, 0.35), (1.6, 0.35), (1.6, 0.5), (0, 0.5)])
    lm = trimesh.creation.extrude_polygon(prof, 0.6)
    lm.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    out["overhang L"] = _subdivided(lm, 80_000)
    # non-convex with two overlapping down-facing layers in the band: a block with a
    # horizontal slot at z 0.1..0.2 (its roof projects onto the bottom face)
    block = trimesh.creation.box((1.0, 0.6, 0.4), transform=trimesh.transformations
                                 .translation_matrix([0, 0, 0.2]))
    slot = trimesh.creation.box((0.8, 1.0, 0.1), transform=trimesh.transformations
                                .translation_matrix([0.2, 0, 0.15]))
    out["slotted block"] = _subdivided(block.difference(slot), 80_000)
    # stress: the same L with noisy vertices (walls no longer vertical: every wall face
    # projects to a sliver that must be united)
    noisy = out["overhang L"].copy()
    noisy.vertices += np.random.default_rng(0).normal(0, 1e-4, noisy.vertices.shape) * [1, 1, 0]
    out["noisy overhang L"] = noisy
    paths = {}
    for i, (name, m) in enumerate(out.items()):
        p = tmp / f"mesh{i}.stl"
        m.export(p)
        paths[f"{name} {len(m.faces) // 1000}k faces"] = p
    return paths


def main() -> dict:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        paths = _meshes(Path(d))
        from_mesh(next(iter(paths.values())))  # warm-up (imports)
        for name, p in paths.items():
            _, t_load = _timed(lambda p=p: trimesh.load(p, force="mesh"))
            shape, t_ours = _timed(lambda p=p: from_mesh(p))
            rows.append({"mesh": name, "faces": shape.source.faces,
                         "trimesh_load_seconds": t_load, "from_mesh_seconds": t_ours,
                         "ratio": t_ours / t_load, "section_vertices": len(shape.vertices),
                         "under_1s": t_ours < 1.0})
            print(f"{name:30s} faces {shape.source.faces:7d}  trimesh.load {t_load:6.3f} s  "
                  f"from_mesh {t_ours:6.3f} s  ratio {t_ours / t_load:5.2f}  "
                  f"section {len(shape.vertices)} vertices", flush=True)
    return {"rows": rows}


if __name__ == "__main__":
    main()
