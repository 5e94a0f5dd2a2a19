"""Regenerate the sample meshes shipped in ``robocage/data`` (run from the repository root).

``python -m robocage.data._make_samples`` rewrites ``bracket.stl``: an L-shaped bracket in
millimetres, 800 x 600 mm, arms 250 mm wide, 300 mm tall, with a 40 mm bolt hole through
each arm. It is extruded from a shapely outline with trimesh (a few hundred triangles),
so the file is small, watertight and the same on every run.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def bracket():
    """The bracket as a ``trimesh.Trimesh`` (millimetres, z up, resting on z = 0)."""
    import shapely
    import trimesh

    outline = shapely.Polygon([(0, 0), (800, 0), (800, 250), (250, 250), (250, 600), (0, 600)])
    holes = [shapely.Point(525, 125).buffer(40, quad_segs=12),
             shapely.Point(125, 425).buffer(40, quad_segs=12)]
    section = outline.difference(shapely.union_all(holes))
    mesh = trimesh.creation.extrude_polygon(section, height=300.0)
    # centre the footprint's bounding box on the origin, so the plan reads naturally
    mesh.apply_translation([-400.0, -300.0, 0.0])
    return mesh


def main(argv: list[str] | None = None) -> int:
    out = Path((argv or sys.argv[1:] or [str(HERE / "bracket.stl")])[0])
    mesh = bracket()
    assert mesh.is_watertight
    mesh.export(out)
    print(f"{out}: {len(mesh.faces)} triangles, volume {mesh.volume / 1e9:.4f} m^3")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
