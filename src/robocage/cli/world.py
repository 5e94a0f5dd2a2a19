"""``robocage world``: list the packaged worlds, show one (or a world file).

Example::

    robocage world list
    robocage world show doorway --plot out/doorway.png
    robocage world show my-world.toml --json
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import check_figure_path, print_json, write_or_fallback

__all__ = ["register", "run_list", "run_show", "format_world"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "world", help="list the packaged worlds or show one",
        description="Worlds of the whole task: floor, walls, obstacles, terrain, the object's "
                    "start pose, the goal region and the robots' starts (m, rad).")
    sub = p.add_subparsers(dest="world_command", metavar="ACTION")
    ls = sub.add_parser("list", help="list the packaged worlds")
    ls.add_argument("--json", action="store_true", help="print one JSON object")
    ls.set_defaults(func=run_list)
    sh = sub.add_parser("show", help="describe a world (a packaged name or a TOML/JSON file)")
    sh.add_argument("world", metavar="NAME|FILE")
    sh.add_argument("--plot", metavar="FILE", help="write a top view (PNG, PDF, SVG)")
    sh.add_argument("--json", action="store_true", help="print the world's JSON")
    sh.set_defaults(func=run_show)
    def usage(_args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=usage)


def format_world(world: Any) -> str:
    """Human-readable summary of a world (lengths in m, angles in rad)."""
    xmin, ymin, xmax, ymax = world.bounds
    lines = [f"world {world.name}: {world.description}",
             f"floor x {xmin:g} .. {xmax:g} m, y {ymin:g} .. {ymax:g} m",
             f"walls {len(world.walls)}, obstacles {len(world.obstacles)}, terrain features "
             f"{len(world.terrain)}"]
    for f in world.terrain:
        lines.append(f"  {f.kind} {f.name}: foot ({f.foot[0]:g}, {f.foot[1]:g}), direction "
                     f"{f.direction:g} rad, up {f.slope:g} rad, top {f.top:g} m at {f.height:g} m, "
                     f"down {f.down_slope:g} rad, width {f.width:g} m")
    x, y, th = world.object_pose
    lines.append(f"object_pose ({x:g}, {y:g}, {th:g})")
    g = world.goal
    lines.append(f"goal region x {g[:, 0].min():g} .. {g[:, 0].max():g} m, "
                 f"y {g[:, 1].min():g} .. {g[:, 1].max():g} m")
    if world.given_starts is not None:
        lines.append(f"robot starts: {len(world.given_starts)} given")
    else:
        sc = world.scatter or {}
        lines.append(f"robot starts: scattered, seed {sc.get('seed', 0)}, region "
                     f"{list(sc.get('region', world.bounds))}")
    return "\n".join(lines)


def run_list(args: argparse.Namespace) -> int:
    from ..world import load_world, world_names

    worlds = [load_world(n) for n in world_names()]
    if args.json:
        from .._json import SCHEMA_VERSION

        print_json({"schema_version": SCHEMA_VERSION,
                    "worlds": [{"name": w.name, "description": w.description} for w in worlds]})
        return 0
    width = max(len(w.name) for w in worlds)
    for w in worlds:
        print(f"{w.name:<{width}}  {w.description}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    from ..world import load_world

    plot = check_figure_path(args.plot)
    world = load_world(args.world)
    written = None
    if plot is not None:
        from ..viz import save_figure

        written = write_or_fallback(lambda path: save_figure(world.plot(), path), plot,
                                    "the world figure")
    if args.json:
        print_json(world.to_json())
    else:
        print(format_world(world))
        if written is not None:
            print(f"figure: {written}")
    return 0
