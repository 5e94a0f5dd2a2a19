"""The world value: floor, walls, obstacles, terrain, start and goal of the whole task.

A world is read from a TOML file (or the JSON of `World.to_json`), checked against the
shipped JSON Schema ``world`` (`robocage.schema`) and then geometrically (valid polygons,
inside the floor, start and goal free), and becomes an immutable `World`.

Frames: the world frame has x, y on the floor and z up. The object frame is placed at
``object_pose = (x, y, theta)``: a point ``q`` of the object frame is at
``(x, y) + Rot(theta) q`` in the world.

Terrain features are ridges and ramps (`TerrainFeature`): along their ascent direction
``u`` from the foot line, an up slope, a flat top and a down slope, each a rectangular
*patch* (`TerrainPatch`) of the floor. A ridge has the same slope up and down (the
paper's), a ramp may differ. Walls and obstacles never count as part of a cage.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from typing import Any

import numpy as np

from .._json import readonly
from ..errors import WorldError

__all__ = ["Solid", "TerrainFeature", "TerrainPatch", "World", "load_world", "parse_world",
           "world_names", "world_from_json", "placed_geometry"]

#: Largest world file read (bytes).
_MAX_WORLD_BYTES = 4 * 1024**2
#: Default least distance (m) from a scattered robot's edge to the object, and between robots.
_SCATTER_DISTANCE = 0.5
_SCATTER_SEPARATION = 0.3
#: Clearance (m) kept between a scattered robot's edge and the walls.
_SCATTER_WALL_GAP = 0.05
#: Rejection-sampling attempts when scattering starts.
_SCATTER_TRIES = 20000


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, eq=False)
class Solid:
    """A wall or an obstacle: a vertical prism standing on the floor.

    Attributes
    ----------
    name : str
    polygon : ndarray, shape (N, 2)
        Vertices (m, world frame), not closed.
    height : float
        Height (m) above the floor.
    """

    name: str
    polygon: np.ndarray
    height: float

    def geometry(self) -> Any:
        """Return the footprint as a shapely Polygon."""
        import shapely

        return shapely.Polygon(self.polygon)

    def to_json(self) -> dict:
        """Plain JSON (the world file's layout)."""
        return {"name": self.name, "polygon": self.polygon.tolist(), "height": self.height}


@dataclass(frozen=True, eq=False)
class TerrainPatch:
    """One planar piece of a terrain feature.

    Attributes
    ----------
    polygon : ndarray, shape (4, 2)
        The patch's rectangle on the floor (m).
    slope : float
        Inclination (rad) rising along ``direction``; negative falls along it; 0 = a flat top.
    direction : float
        The feature's ascent direction (rad).
    feature : str
        Name of the feature it belongs to.
    part : str
        ``up``, ``top`` or ``down``.
    """

    polygon: np.ndarray
    slope: float
    direction: float
    feature: str
    part: str

    def geometry(self) -> Any:
        """Return the patch as a shapely Polygon."""
        import shapely

        return shapely.Polygon(self.polygon)


@dataclass(frozen=True, eq=False)
class TerrainFeature:
    """A ridge or a ramp: up slope, flat top, down slope along ``direction`` from ``foot``.

    Attributes
    ----------
    kind : str
        ``ridge`` (``down_slope == slope``) or ``ramp``.
    name : str
    foot : ndarray, shape (2,)
        Centre of the foot line (m) where the up slope starts.
    direction : float
        Ascent direction (rad, 0 = +x).
    slope, down_slope : float
        Inclinations (rad) of the up and the down slope.
    height : float
        Height (m) of the top.
    top : float
        Length (m) of the flat top.
    width : float
        Extent (m) across ``direction``.
    """

    kind: str
    name: str
    foot: np.ndarray
    direction: float
    slope: float
    down_slope: float
    height: float
    top: float
    width: float

    @property
    def runs(self) -> tuple[float, float, float]:
        """Horizontal lengths (m) of the up slope, the top and the down slope."""
        return (self.height / math.tan(self.slope), self.top, self.height / math.tan(self.down_slope))

    @property
    def length(self) -> float:
        """Horizontal length (m) of the whole feature along ``direction``."""
        return float(sum(self.runs))

    def patches(self) -> tuple[TerrainPatch, ...]:
        """Return the up slope, the top (when ``top > 0``) and the down slope as patches."""
        u = np.array([math.cos(self.direction), math.sin(self.direction)])
        v = np.array([-u[1], u[0]])
        up, top, down = self.runs
        out = []
        s0 = 0.0
        for part, run, sl in (("up", up, self.slope), ("top", top, 0.0), ("down", down, -self.down_slope)):
            if run > 0:
                a, b = s0, s0 + run
                w = self.width / 2
                poly = np.array([self.foot + a * u - w * v, self.foot + b * u - w * v,
                                 self.foot + b * u + w * v, self.foot + a * u + w * v])
                out.append(TerrainPatch(readonly(poly), float(sl), self.direction, self.name, part))
            s0 += run
        return tuple(out)

    def height_at(self, xy: Any) -> np.ndarray:
        """Terrain height (m) of this feature at points ``xy`` (..., 2); 0 outside it."""
        p = np.asarray(xy, dtype=float) - self.foot
        u = np.array([math.cos(self.direction), math.sin(self.direction)])
        s = p @ u
        t = p @ np.array([-u[1], u[0]])
        up, top, down = self.runs
        rise = np.clip(s / up, 0.0, 1.0)
        fall = np.clip((up + top + down - s) / down, 0.0, 1.0)
        z = self.height * np.minimum(rise, fall)
        return np.where(np.abs(t) <= self.width / 2, z, 0.0)

    def to_json(self) -> dict:
        """Plain JSON (the world file's layout)."""
        return {"kind": self.kind, "name": self.name, "foot": self.foot.tolist(),
                "direction": self.direction, "slope": self.slope, "down_slope": self.down_slope,
                "height": self.height, "top": self.top, "width": self.width}


@dataclass(frozen=True, eq=False)
class World:
    """A world of the whole task (module docstring). Build with `load_world`.

    Attributes
    ----------
    name, description : str
    bounds : tuple of float
        Floor ``(xmin, ymin, xmax, ymax)`` (m); nothing leaves it.
    walls, obstacles : tuple of Solid
        Static prisms; never part of a cage.
    terrain : tuple of TerrainFeature
    object_pose : tuple of float
        Start pose ``(x, y, theta)`` of the object frame (m, m, rad).
    goal : ndarray, shape (N, 2)
        Goal region polygon (m): delivered means the object frame's origin is inside.
    given_starts : ndarray, shape (M, 2) or None
        Robot start positions (m) given by the file.
    scatter : dict or None
        ``seed``, ``min_distance``, ``min_separation``, ``region`` of scattered starts.
    source : str
        Where the world came from (a packaged name or a file path); not part of the JSON.
    """

    name: str
    description: str
    bounds: tuple[float, float, float, float]
    walls: tuple[Solid, ...]
    obstacles: tuple[Solid, ...]
    terrain: tuple[TerrainFeature, ...]
    object_pose: tuple[float, float, float]
    goal: np.ndarray
    given_starts: np.ndarray | None
    scatter: dict | None
    source: str = field(default="", compare=False)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, World) and self.to_json() == other.to_json()

    def __hash__(self) -> int:
        return hash((self.name, self.bounds, self.object_pose))

    # geometry ------------------------------------------------------------------------
    @property
    def solids(self) -> tuple[Solid, ...]:
        """Walls and obstacles together."""
        return self.walls + self.obstacles

    @cached_property
    def blocked(self) -> Any:
        """Union (shapely) of the walls, the obstacles and everything outside the floor."""
        import shapely

        xmin, ymin, xmax, ymax = self.bounds
        pad = max(xmax - xmin, ymax - ymin)
        outer = shapely.box(xmin - pad, ymin - pad, xmax + pad, ymax + pad)
        outside = outer.difference(shapely.box(xmin, ymin, xmax, ymax))
        geom = shapely.union_all([outside, *(s.geometry() for s in self.solids)])
        shapely.prepare(geom)
        return geom

    @cached_property
    def solid_geometry(self) -> Any:
        """Union (shapely) of the walls and obstacles only (the floor's edge excluded)."""
        import shapely

        geom = shapely.union_all([s.geometry() for s in self.solids])
        shapely.prepare(geom)
        return geom

    @cached_property
    def goal_geometry(self) -> Any:
        """The goal region as a prepared shapely Polygon."""
        import shapely

        g = shapely.Polygon(self.goal)
        shapely.prepare(g)
        return g

    def terrain_patches(self) -> tuple[TerrainPatch, ...]:
        """Every patch of every terrain feature."""
        return tuple(p for f in self.terrain for p in f.patches())

    def terrain_height(self, xy: Any) -> np.ndarray:
        """Floor height (m) at points ``xy`` (..., 2): the highest feature there, else 0."""
        p = np.asarray(xy, dtype=float)
        z = np.zeros(p.shape[:-1])
        for f in self.terrain:
            z = np.maximum(z, f.height_at(p))
        return z

    def in_goal(self, xy: Any) -> bool:
        """Whether the point ``xy`` (m) lies in the goal region (boundary included)."""
        import shapely

        return bool(shapely.intersects_xy(self.goal_geometry, float(xy[0]), float(xy[1])))

    # robots' starts --------------------------------------------------------------------
    def robot_starts(self, robot_count: int, shape: Any, robot_radius: float) -> np.ndarray:
        """Start positions (m) of ``robot_count`` robots, shape ``(robot_count, 2)``.

        Given starts: the first ``robot_count`` of them (each robot free of the walls, the
        object and the others is checked). Scattered starts: drawn uniformly in the scatter
        region from its seed (rejection sampling), each robot's edge at least
        ``min_distance`` from the object at its start pose, ``min_separation`` from the other
        robots and 5 cm from the walls and the floor's edge.

        Raises
        ------
        WorldError
            Too few given starts, a start in collision, or no room to scatter.
        """
        import shapely

        k = int(robot_count)
        r = float(robot_radius)
        obj = placed_geometry(shape, self.object_pose)
        if self.given_starts is not None:
            if len(self.given_starts) < k:
                raise WorldError(f"world {self.name}: {len(self.given_starts)} robot starts given, "
                                 f"the task needs {k}")
            pts = np.array(self.given_starts[:k], dtype=float)
            for i, p in enumerate(pts):
                pt = shapely.Point(p)
                if self.blocked.distance(pt) < r or pt.within(self.blocked):
                    raise WorldError(f"world {self.name}: robot start {i} {p.tolist()} overlaps a "
                                     f"wall or the floor's edge")
                if obj.distance(pt) < r:
                    raise WorldError(f"world {self.name}: robot start {i} {p.tolist()} overlaps the object")
            d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            if d.min() < 2 * r:
                i, j = (int(v) for v in np.unravel_index(int(np.argmin(d)), d.shape))
                raise WorldError(f"world {self.name}: robot starts {i} and {j} overlap "
                                 f"({d[i, j]:.3f} m apart, robots need {2 * r:.3f} m)")
            return readonly(pts)
        sc = self.scatter or {}
        rng = np.random.default_rng(int(sc.get("seed", 0)))
        dmin = float(sc.get("min_distance", _SCATTER_DISTANCE))
        sep = float(sc.get("min_separation", _SCATTER_SEPARATION))
        xmin, ymin, xmax, ymax = sc.get("region", self.bounds)
        out: list[np.ndarray] = []
        for _ in range(_SCATTER_TRIES):
            if len(out) == k:
                break
            p = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
            pt = shapely.Point(p)
            if pt.within(self.blocked) or self.blocked.distance(pt) < r + _SCATTER_WALL_GAP:
                continue
            if obj.distance(pt) - r < dmin or pt.within(obj):
                continue
            if out and np.min(np.hypot(*(np.array(out) - p).T)) < 2 * r + sep:
                continue
            out.append(p)
        if len(out) < k:
            raise WorldError(f"world {self.name}: no room to scatter {k} robots in region "
                             f"{[xmin, ymin, xmax, ymax]} (placed {len(out)}); enlarge the region "
                             f"or lower min_distance / min_separation")
        return readonly(np.array(out))

    # I/O -------------------------------------------------------------------------------
    def to_json(self) -> dict:
        """Plain JSON in the world file's layout, with ``schema_version``."""
        from .._json import SCHEMA_VERSION

        starts: dict[str, Any] = ({"given": self.given_starts.tolist()} if self.given_starts is not None
                                  else {"scatter": dict(self.scatter or {})})
        if "region" in starts.get("scatter", {}):
            starts["scatter"]["region"] = list(starts["scatter"]["region"])
        out = {"schema_version": SCHEMA_VERSION, "name": self.name, "description": self.description,
               "floor": {"bounds": list(self.bounds)},
               "walls": [w.to_json() for w in self.walls],
               "obstacles": [o.to_json() for o in self.obstacles],
               "terrain": [t.to_json() for t in self.terrain],
               "object_pose": list(self.object_pose),
               "goal": {"polygon": self.goal.tolist()},
               "robot_starts": starts}
        return out

    @classmethod
    def from_json(cls, data: dict, source: str = "") -> World:
        """Inverse of `to_json` (validated like a file)."""
        return world_from_json(data, source)

    def plot(self, ax: Any = None, **kw: Any) -> Any:
        """Top view of the world (delegates to `robocage.viz.world.plot_world`)."""
        from ..viz.world import plot_world

        return plot_world(self, ax=ax, **kw)

    def save(self, path: Any) -> str:
        """Write the world's JSON (``.json``) or its top view (``.png``, ``.pdf``, ``.svg``)."""
        from .._json import dumps
        from .._result import check_output_path
        from ..viz import save_figure

        p = check_output_path(path, what="world output")
        if p.suffix.lower() == ".json":
            p.write_text(dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")
            return str(p)
        return save_figure(self.plot(), p)


def placed_geometry(shape: Any, pose: Any) -> Any:
    """Return the shape (a robocage Shape) at ``pose`` ``(x, y, theta)`` as prepared shapely (m).

    A disk is its inscribed 256-gon (within 8e-5 m of the circle for a 1 m radius): callers
    that need the object's outside keep a margin of at least that.
    """
    import shapely

    g = shape.to_shapely(tuple(float(v) for v in pose))
    shapely.prepare(g)
    return g


# parsing ---------------------------------------------------------------------------------
def _schema_check(data: Any, where: str) -> None:
    try:
        import jsonschema
    except ImportError:  # pragma: no cover - jsonschema is installed with the test extra
        from ..errors import MissingDependencyError

        raise MissingDependencyError("reading worlds needs jsonschema (pip install jsonschema)") from None

    from ..schema import load

    validator = jsonschema.Draft202012Validator(load("world"))
    err = jsonschema.exceptions.best_match(validator.iter_errors(data))
    if err is not None:
        at = "/".join(str(p) for p in err.absolute_path) or "(top level)"
        raise WorldError(f"{where}: invalid world at {at}: {err.message[:200]}")


def _finite(name: str, values: Any, where: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise WorldError(f"{where}: {name} has NaN or infinite values")
    return a


def _polygon(name: str, pts: Any, where: str) -> np.ndarray:
    import shapely

    a = _finite(name, pts, where)
    g = shapely.Polygon(a)
    if not g.is_valid or g.area <= 1e-12:
        raise WorldError(f"{where}: {name} is not a simple polygon of positive area "
                         f"({shapely.is_valid_reason(g)})")
    if not g.exterior.is_ccw:
        a = a[::-1]
    return readonly(a)


def world_from_json(data: Any, source: str = "") -> World:
    """Validate a world document (schema, then geometry) and build the `World`.

    Raises
    ------
    WorldError
        One line naming the first problem and where it is.
    """
    import shapely

    where = source or "world"
    _schema_check(data, where)
    name = data["name"]
    where = f"world {source or name}"
    b = _finite("floor bounds", data["floor"]["bounds"], where)
    if not (b[0] < b[2] and b[1] < b[3]):
        raise WorldError(f"{where}: floor bounds must be [xmin, ymin, xmax, ymax] with xmin < xmax "
                         f"and ymin < ymax, got {b.tolist()}")
    floor = shapely.box(*b)
    solids: dict[str, list[Solid]] = {"walls": [], "obstacles": []}
    for kind in solids:
        for i, s in enumerate(data.get(kind, [])):
            label = s.get("name") or f"{kind[:-1]}{i}"
            poly = _polygon(f"{kind}[{i}] ({label}) polygon", s["polygon"], where)
            if not shapely.Polygon(poly).intersects(floor):
                raise WorldError(f"{where}: {kind}[{i}] ({label}) lies outside the floor")
            solids[kind].append(Solid(label, poly, float(s["height"])))
    terrain = []
    for i, t in enumerate(data.get("terrain", [])):
        label = t.get("name") or f"{t['kind']}{i}"
        slope = float(t["slope"])
        down = float(t.get("down_slope", slope))
        if t["kind"] == "ridge" and "down_slope" in t and abs(down - slope) > 1e-12:
            raise WorldError(f"{where}: terrain[{i}] ({label}) is a ridge with different slopes; "
                             f"use kind = \"ramp\"")
        foot = _finite(f"terrain[{i}] foot", t["foot"], where)
        width = float(t.get("width", max(b[2] - b[0], b[3] - b[1]) * 2))
        terrain.append(TerrainFeature(t["kind"], label, readonly(foot), float(t.get("direction", 0.0)),
                                      slope, down, float(t["height"]), float(t.get("top", 0.0)), width))
    blocked = shapely.union_all([s.geometry() for v in solids.values() for s in v])
    pose = tuple(float(v) for v in _finite("object_pose", data["object_pose"], where))
    op = shapely.Point(pose[:2])
    if not floor.contains(op):
        raise WorldError(f"{where}: object_pose {list(pose)} is outside the floor")
    if not blocked.is_empty and blocked.contains(op):
        raise WorldError(f"{where}: object_pose {list(pose)} is inside a wall or an obstacle")
    g = data["goal"]
    if "box" in g:
        gb = _finite("goal box", g["box"], where)
        if not (gb[0] < gb[2] and gb[1] < gb[3]):
            raise WorldError(f"{where}: goal box must be [xmin, ymin, xmax, ymax], got {gb.tolist()}")
        goal = readonly(np.array([[gb[0], gb[1]], [gb[2], gb[1]], [gb[2], gb[3]], [gb[0], gb[3]]]))
    else:
        goal = _polygon("goal polygon", g["polygon"], where)
    free_goal = shapely.Polygon(goal).intersection(floor)
    if not blocked.is_empty:
        free_goal = free_goal.difference(blocked)
    if free_goal.is_empty or free_goal.area <= 0:
        raise WorldError(f"{where}: the goal region has no free floor")
    rs = data["robot_starts"]
    given = None
    scatter = None
    if "given" in rs:
        given = readonly(_finite("robot_starts given", rs["given"], where))
        for i, p in enumerate(given):
            pt = shapely.Point(p)
            if not floor.contains(pt) or (not blocked.is_empty and blocked.contains(pt)):
                raise WorldError(f"{where}: robot start {i} {p.tolist()} is outside the floor or in a wall")
    else:
        scatter = dict(rs["scatter"])
        if "region" in scatter:
            r = _finite("scatter region", scatter["region"], where)
            if not (r[0] < r[2] and r[1] < r[3]):
                raise WorldError(f"{where}: scatter region must be [xmin, ymin, xmax, ymax], "
                                 f"got {r.tolist()}")
            scatter["region"] = tuple(float(v) for v in r)
    return World(name=name, description=str(data.get("description", "")),
                 bounds=(float(b[0]), float(b[1]), float(b[2]), float(b[3])),
                 walls=tuple(solids["walls"]), obstacles=tuple(solids["obstacles"]),
                 terrain=tuple(terrain), object_pose=(pose[0], pose[1], pose[2]), goal=goal,
                 given_starts=given, scatter=scatter, source=source or name)


def parse_world(text: str, source: str = "") -> World:
    """Parse the TOML text of a world file (see `world_from_json`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WorldError(f"{source or 'world'}: not valid TOML: {exc}") from None
    return world_from_json(data, source)


def world_names() -> tuple[str, ...]:
    """Names of the packaged worlds (``src/robocage/data/worlds/*.toml``), sorted."""
    folder = resources.files("robocage").joinpath("data", "worlds")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_world(name_or_path: Any) -> World:
    """Load a packaged world by name (see `world_names`) or a world file (TOML or JSON).

    Raises
    ------
    WorldError
        Unknown name, unreadable file, or an invalid world (one line).
    """
    import json

    from .._io import read_text

    spec = os.fspath(name_or_path)
    if spec in world_names():
        text = resources.files("robocage").joinpath("data", "worlds", f"{spec}.toml").read_text("utf-8")
        return parse_world(text, spec)
    if not os.path.exists(spec):
        raise WorldError(f"unknown world {spec!r}: not a packaged world ({', '.join(world_names())}) "
                         f"nor an existing file")
    text = read_text(spec, "world file", WorldError, _MAX_WORLD_BYTES)
    if spec.lower().endswith(".json"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise WorldError(f"{spec}: not valid JSON: {exc}") from None
        return world_from_json(data, spec)
    return parse_world(text, spec)
