"""Worlds and the whole task in them: gather the robots, close the cage, carry it along a route.

A `World` (`model`) holds the floor, walls and obstacles, terrain,
the object's start pose, the goal region and the robots' starts. Task planning is geometry
only (no simulation, no plotting):

* `route`: a route in SE(2) for the caged formation's footprint, and the
  narrowest passage when none fits;
* `gather`: collision-free paths from the starts to the caging slots,
  with a standoff so that no robot touches the object before the cage closes, and the
  certificate of the cage as it closes;
* `certificate`: eps* at poses sampled along the route;
* `task`: all of it for one world, object and robot count.

This package imports the geometry core (shapes, cspace, planner, terrain) and never the
simulation or plotting.
"""

from __future__ import annotations

from .model import (
    Solid,
    TerrainFeature,
    TerrainPatch,
    World,
    load_world,
    parse_world,
    placed_geometry,
    world_from_json,
    world_names,
)

__all__ = ["Solid", "TerrainFeature", "TerrainPatch", "World", "load_world", "parse_world",
           "placed_geometry", "world_from_json", "world_names"]
