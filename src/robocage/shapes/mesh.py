"""3-D meshes as caging objects: `from_mesh` and the `MeshSource` record.

A mesh file (``.stl .obj .ply .glb .gltf .off``, read with trimesh) or a ``trimesh.Trimesh``
becomes a `Polygon`, the planar caging shape, that carries a
`MeshSource`: where it came from and the 3-D mesh for the simulation.

Frame and units
    Lengths are converted to metres (``units``: ``m``, ``cm`` or ``mm``; CAD files are
    usually millimetres). With ``up="y"`` (glTF and many CAD exports) the file's ``(x, y, z)``
    becomes ``(x, -z, y)``: a rotation about x, so the ground plane is the file's x-z plane.
    The solid is lifted so that its lowest point is at ``z = 0`` (it rests on the ground);
    x and y are kept, so the planar shape is in the user's x-y frame.
Planar mode
    ``band`` (default): the exact ground projection of the part of the solid inside
    ``0 <= z <= robot_height``, what a robot of that height can touch; ``projection``: the
    whole ground projection.
Holes
    A hole of the section is never reachable by robots standing outside the object, so the
    caging shape is the outer boundary; the filled holes are recorded in
    `MeshSource.holes_filled` (area, inscribed radius, whether a robot fits).

Examples
--------
>>> import trimesh
>>> from robocage.shapes import from_mesh
>>> box = from_mesh(trimesh.creation.box((1.0, 0.6, 0.4)))
>>> round(box.area, 9), box.planar_mode, box.source.faces
(0.6, 'band', 12)
"""

from __future__ import annotations

import hashlib
import io
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from .._io import read_bytes
from ..config import GEOMETRY_TOL, PAPER
from ..errors import InvalidParameterError, LimitExceededError, MeshError
from ._bodies import BodyReport, one_solid
from ._common import check_positive
from ._section import down_pieces, project_union
from .core import Polygon
from .multi import MAX_PIECES, MultiPiece

__all__ = ["MeshSource", "BodyReport", "from_mesh", "UNITS", "UP_AXES"]

#: Length units of mesh files and their size in metres.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: Up axes of mesh files.
UP_AXES = ("z", "y")
_MODES = ("band", "projection")


@dataclass(frozen=True, eq=False)
class MeshSource:
    """Where a mesh shape came from, and its 3-D mesh for the simulation.

    Attributes
    ----------
    file : str or None
        Path of the mesh file as given (``None`` for an in-memory trimesh).
    path : str or None
        The same file as an absolute path (used to read the mesh again).
    sha256 : str
        SHA-256 of the file's bytes (of the vertex and face arrays for an in-memory mesh).
    units : {"m", "cm", "mm"}
        Length unit the file was read in.
    up : {"z", "y"}
        Up axis of the file.
    faces : int
        Number of triangles of the (repaired) mesh.
    section_area : float
        Area (m^2) of the planar caging shape (holes filled).
    planar_mode : {"band", "projection"}
        How the planar shape was taken from the solid.
    robot_height, robot_radius : float
        Robot size (m) used for the band and for the hole test.
    height : float
        Height (m) of the solid resting on the ground.
    volume : float
        Volume (m^3) of the solid.
    holes_filled : tuple of dict
        Each filled hole: ``area`` (m^2), ``inscribed_radius`` (m), ``robot_fits`` (bool).
    repairs : tuple of str
        What was repaired (e.g. ``"filled holes"``, ``"hulled open bodies"``).
    bodies : BodyReport or None
        How many bodies the file held and what was done to make them one rigid solid
        (closed, hulled, fused; separate objects and their distance).
    weld : float
        Gaps (m) welded in the section: pieces closer than ``2 * weld`` were joined by a
        closing of radius ``weld`` (0: none). The planar shape is then within ``weld`` of
        the mesh's section; a tolerance eps* certified for it holds for the mesh itself
        down to ``eps* - weld``.
    """

    file: str | None
    path: str | None
    sha256: str
    units: str
    up: str
    faces: int
    section_area: float
    planar_mode: str
    robot_height: float
    robot_radius: float
    height: float
    volume: float
    holes_filled: tuple = ()
    repairs: tuple = ()
    bodies: BodyReport | None = None
    weld: float = 0.0
    _mesh: list = field(default_factory=list, repr=False)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the solid as vertices ``(V, 3)`` and triangles ``(F, 3)``.

        Vertices are in metres, z up, resting on z = 0, in the user's x-y frame; triangles
        (int) are counter-clockwise seen from outside.
        After a JSON round trip the mesh is read again from `file`; a file that
        changed since (another SHA-256) is a `MeshError`.
        """
        if not self._mesh:
            if self.file is None:
                raise MeshError("the mesh of this shape was in memory only; it cannot be reloaded")
            where = self.file
            if self.path and not os.path.exists(where) and os.path.exists(self.path):
                where = self.path
            data = read_bytes(where, "mesh file", MeshError, GEOMETRY_TOL.max_mesh_bytes)
            digest = hashlib.sha256(data).hexdigest()
            if digest != self.sha256:
                raise MeshError(f"mesh file {self.file} changed since the shape was made "
                                f"(sha256 {digest[:12]}..., expected {self.sha256[:12]}...)")
            tm = _load_bytes(data, where)
            tm, _, _ = _prepare(tm, self.units, self.up, where)
            self._mesh.append((_frozen(tm.vertices, float), _frozen(tm.faces, np.int64)))
        return self._mesh[0]

    def trimesh(self) -> Any:
        """Return the solid as a new ``trimesh.Trimesh`` (see `mesh`)."""
        import trimesh

        v, f = self.mesh()
        return trimesh.Trimesh(vertices=v.copy(), faces=f.copy(), process=False)

    def to_json(self) -> dict:
        """Return the JSON form (the mesh itself is not included; it reloads from ``file``)."""
        return {"file": self.file, "path": self.path, "sha256": self.sha256,
                "units": self.units, "up": self.up,
                "faces": self.faces, "section_area": self.section_area,
                "planar_mode": self.planar_mode, "robot_height": self.robot_height,
                "robot_radius": self.robot_radius, "height": self.height,
                "volume": self.volume, "holes_filled": [dict(h) for h in self.holes_filled],
                "repairs": list(self.repairs),
                "bodies": None if self.bodies is None else self.bodies.to_json(),
                "weld": self.weld}

    @classmethod
    def from_json(cls, data: Any) -> MeshSource:
        """Read the JSON form back (the mesh reloads lazily from ``file``)."""
        if not isinstance(data, dict):
            raise MeshError('shape "source" must be an object')
        try:
            return cls(file=None if data.get("file") is None else str(data["file"]),
                       path=None if data.get("path") is None else str(data["path"]),
                       sha256=str(data["sha256"]), units=str(data["units"]),
                       up=str(data["up"]), faces=int(data["faces"]),
                       section_area=float(data["section_area"]),
                       planar_mode=str(data["planar_mode"]),
                       robot_height=float(data.get("robot_height", PAPER.robot_height)),
                       robot_radius=float(data.get("robot_radius", PAPER.robot_radius)),
                       height=float(data.get("height", 0.0)),
                       volume=float(data.get("volume", 0.0)),
                       holes_filled=tuple(dict(h) for h in data.get("holes_filled", ())),
                       repairs=tuple(str(r) for r in data.get("repairs", ())),
                       bodies=None if data.get("bodies") is None
                       else BodyReport.from_json(data["bodies"]),
                       weld=float(data.get("weld", 0.0)))
        except KeyError as exc:
            raise MeshError(f'shape "source" lacks the key {exc.args[0]!r}') from None
        except (TypeError, ValueError, OverflowError, AttributeError) as exc:
            raise MeshError(f'shape "source" is malformed: {exc}'[:200]) from None


def _frozen(a: Any, dtype: Any) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


def _load_bytes(data: bytes, name: str) -> Any:
    import trimesh

    suffix = os.path.splitext(name)[1].lower().lstrip(".")
    if not data or data.isspace():
        raise MeshError(f"mesh file {name} is empty")
    try:
        if suffix == "gltf":  # may reference buffers next to it
            loaded = trimesh.load(name, force="mesh")
        else:
            loaded = trimesh.load(io.BytesIO(data), file_type=suffix, force="mesh")
    except MeshError:
        raise
    except Exception:  # noqa: BLE001 - trimesh raises anything on garbage input
        # the parser's own words ("list index out of range") say nothing to a user
        size = len(data)
        raise MeshError(f"mesh file {name} is not a readable {suffix.upper()} mesh: its "
                        f"{size:,} bytes do not parse as {suffix.upper()} (truncated, "
                        "malformed, or another format under this name)") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"mesh file {name} holds no triangles (not a {suffix.upper()} mesh?)")
    return loaded


def _prepare(tm: Any, units: str, up: str, name: str,
             touch: float = 0.0) -> tuple[Any, tuple[str, ...], BodyReport]:
    """Validate ``tm`` and make its bodies one solid (`one_solid`).

    Returns the solid in metres, z up, resting on z = 0, the repairs made and the
    `BodyReport`.
    """
    import trimesh

    v = np.asarray(tm.vertices, dtype=float)
    if len(tm.faces) == 0 or len(v) == 0:
        raise MeshError(f"mesh {name} is empty (no triangles)")
    if len(tm.faces) > GEOMETRY_TOL.max_mesh_faces:
        raise LimitExceededError(f"mesh {name} has {len(tm.faces):,} triangles, more than the "
                                 f"limit of {GEOMETRY_TOL.max_mesh_faces:,} (decimate it)")
    if not np.all(np.isfinite(v)):
        raise MeshError(f"mesh {name} has NaN or infinite vertex coordinates")
    v = v * UNITS[units]
    if up == "y":
        v = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
    lim = GEOMETRY_TOL.max_coordinate
    if float(np.abs(v).max()) > lim:
        raise MeshError(f"mesh {name} extends to {float(np.abs(v).max()):.3g} m, beyond the "
                        f"limit of {lim:.0e} m (wrong units?)")
    v[:, 2] -= v[:, 2].min()
    extent = float(np.ptp(v, axis=0).max())
    if extent <= 0.0:
        raise MeshError(f"mesh {name} is a single point")
    raw = trimesh.Trimesh(vertices=v, faces=np.asarray(tm.faces), process=False)
    try:
        m, bodies = one_solid(raw, touch)
    except ValueError:
        raise MeshError(f"mesh {name} has zero volume (flat or degenerate)") from None
    vol = _signed_volume(m.vertices, m.faces)
    if abs(vol) <= GEOMETRY_TOL.zero_volume_rel * extent**3:
        raise MeshError(f"mesh {name} has zero volume (flat or degenerate)")
    if vol < 0:  # pragma: no cover - one_solid winds every body outward
        m.invert()
    m.vertices[:, 2] -= m.vertices[:, 2].min()  # a hull or union keeps z = 0 up to rounding
    repairs: list[str] = []
    if bodies.closed:
        repairs.append("filled holes")
    if bodies.hulled:
        repairs.append("hulled open bodies")
    if bodies.dropped:
        repairs.append("dropped flat bodies")
    return m, tuple(repairs), bodies


def _signed_volume(vertices: Any, faces: Any) -> float:
    """Volume (m^3) enclosed by a closed triangle mesh (positive for outward winding)."""
    p = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    p = p - p.reshape(-1, 3).mean(axis=0)  # better conditioned far from the origin
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def _source_of(source: Any) -> tuple[Any, str | None, str]:
    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source).strip()
        data = read_bytes(path, "mesh file", MeshError, GEOMETRY_TOL.max_mesh_bytes)
        return _load_bytes(data, path), path, hashlib.sha256(data).hexdigest()
    if type(source).__module__.split(".")[0] == "trimesh":
        import trimesh

        if not isinstance(source, trimesh.Trimesh):
            raise MeshError(f"need a trimesh.Trimesh, got {type(source).__name__}")
        v = np.ascontiguousarray(source.vertices, dtype=float)
        f = np.ascontiguousarray(source.faces, dtype=np.int64)
        digest = hashlib.sha256(v.tobytes() + f.tobytes()).hexdigest()
        return source, None, digest
    raise MeshError(f"from_mesh needs a file path or a trimesh.Trimesh, got {type(source).__name__}")


def _holes(geom: shapely.Polygon, robot_radius: float) -> tuple[shapely.Polygon, tuple]:
    filled = []
    for ring in geom.interiors:
        hole = shapely.Polygon(ring)
        if hole.area <= 0.0:
            continue
        circ = shapely.maximum_inscribed_circle(hole, tolerance=max(robot_radius, 1e-6) * 1e-3)
        rad = float(circ.length)
        filled.append({"area": float(hole.area), "inscribed_radius": rad,
                       "robot_fits": bool(rad >= robot_radius)})
    return shapely.Polygon(geom.exterior), tuple(filled)


def _clean_ring(coords: Any, tiny: float) -> np.ndarray | None:
    """Ring ``(N, 2)`` without repeated points (open), or None if it encloses no area."""
    c = np.asarray(coords, dtype=float)[:, :2]
    if len(c) > 1 and np.allclose(c[0], c[-1]):
        c = c[:-1]
    if len(c) > 1:
        keep = np.concatenate([[True], np.hypot(*(c[1:] - c[:-1]).T) > GEOMETRY_TOL.length])
        c = c[keep]
    if len(c) > 2 and np.hypot(*(c[0] - c[-1])) <= GEOMETRY_TOL.length:
        c = c[:-1]
    if len(c) < 3:
        return None
    x, y = c[:, 0], c[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))
    return c if area > tiny else None


def _clean_parts(geom: Any) -> list:
    """Return the polygons of a section, rings without repeated points, slivers dropped.

    The union of projected triangles can leave rings of area 1e-19 to 1e-34 m^2 (rounding
    leftovers); removing their repeated points leaves 2 points, which GEOS refuses. Such a
    ring is dropped here, ring by ring, before any polygon is rebuilt.
    """
    if not geom.is_valid:
        geom = shapely.make_valid(geom)
    parts = [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon"]
    for g in shapely.get_parts(geom):  # make_valid may nest polygons in a collection
        if g.geom_type in ("MultiPolygon", "GeometryCollection"):
            parts.extend(p for p in shapely.get_parts(g) if p.geom_type == "Polygon")
    if not parts:
        return []
    b = np.array(shapely.total_bounds(geom), dtype=float)
    tiny = max(GEOMETRY_TOL.area * float(np.ptp(b.reshape(2, 2), axis=0).max()) ** 2, 1e-300)
    out: list = []
    for g in parts:
        shell = _clean_ring(g.exterior.coords, tiny)
        if shell is None:
            continue
        holes = [h for h in (_clean_ring(r.coords, tiny) for r in g.interiors) if h is not None]
        poly = shapely.Polygon(shell, holes)
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
            cand = [p for p in shapely.get_parts(poly) if p.geom_type == "Polygon"]
            out.extend(p for p in cand if p.area > tiny)
        elif poly.area > tiny:
            out.append(poly)
    return out


def _unnested(polys: list) -> list:
    """Drop the pieces that lie in a hole of another piece (holes are filled anyway)."""
    if len(polys) <= 1:
        return polys
    filled = [shapely.Polygon(p.exterior) for p in polys]
    order = np.argsort([-f.area for f in filled], kind="stable")
    keep: list[int] = []
    for i in order.tolist():
        if not any(filled[j].covers(polys[i]) for j in keep):
            keep.append(i)
    return [polys[i] for i in sorted(keep)]


def _welded(polys: list, weld_max: float) -> tuple[list, float]:
    """Weld the pieces closer than ``2 weld_max`` by the least closing radius that joins them.

    Convex decompositions leave hulls a few micrometres apart (the section of one object
    then falls into pieces). A closing by ``w`` (grow by ``w``, shrink by ``w``, union with
    the pieces) fills such gaps and changes nothing else by more than ``w`` (every added
    point lies within ``w`` of the pieces). Pieces farther apart stay separate pieces.
    Returns the pieces unchanged and 0 when no pair is that close.
    """
    g = [shapely.Polygon(p.exterior) for p in polys]
    n = len(g)
    near = [(float(g[i].distance(g[j])), i, j) for i in range(n) for j in range(i + 1, n)]
    near = [t for t in near if t[0] < 2.0 * weld_max]
    if not near:
        return polys, 0.0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a = np.array([t[1] for t in near])
    b = np.array([t[2] for t in near])
    groups, _ = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)),
                                     directed=False)
    u = shapely.union_all(polys)
    w = min(weld_max, max(0.51 * max(t[0] for t in near), 1e-9))
    while True:
        closed = shapely.union(u, u.buffer(w, quad_segs=8, join_style="round")
                               .buffer(-w, quad_segs=8, join_style="round"))
        parts = _unnested(_clean_parts(closed))
        if len(parts) <= groups or w >= weld_max:
            break
        w = min(2.0 * w, weld_max)
    if len(parts) >= n:
        return polys, 0.0
    return parts, w


def _sturdy(poly: Any, weld_max: float) -> tuple[Any, float]:
    """``poly``, or it closed by the least radius that keeps it simple when it is moved.

    A section can be valid as computed but hold a slit whose sides touch within rounding:
    moved to its centroid or turned (as the planner and the certifier do), it is no
    longer simple. Such a slit is closed (the weld; the radius is returned, 0 if none).
    """
    def fragile(g: Any) -> bool:
        c = np.asarray(g.centroid.coords[0])
        xy = np.asarray(g.exterior.coords) - c
        turned = xy @ np.array([[np.cos(0.7), np.sin(0.7)], [-np.sin(0.7), np.cos(0.7)]])
        return not (shapely.Polygon(xy).is_valid and shapely.Polygon(turned).is_valid)

    if not fragile(poly):
        return poly, 0.0
    b = np.asarray(poly.bounds, dtype=float)
    w = max(1e-9 * float(max(b[2] - b[0], b[3] - b[1])), 1e-12)
    while w <= weld_max:
        g = _polygon_of_parts(shapely.union(poly, poly.buffer(w, quad_segs=8)
                                            .buffer(-w, quad_segs=8)))
        if g is not None and not fragile(g):
            return g, w
        w *= 4.0
    return poly, 0.0


def _polygon_of_parts(geom: Any) -> Any:
    """Return the largest polygon of ``geom`` without holes, or None."""
    parts = [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and g.area > 0]
    return shapely.Polygon(max(parts, key=lambda g: g.area).exterior) if parts else None


def _pieces_error(name: str, geom: Any, vertices: np.ndarray,
                  zmax: float | None, weld_max: float) -> MeshError:
    parts = sorted((g for g in shapely.get_parts(geom) if g.area > 0), key=lambda g: -g.area)
    desc = []
    for g in parts[:4]:
        on = shapely.intersects_xy(g.buffer(GEOMETRY_TOL.length), vertices[:, 0], vertices[:, 1])
        zs = vertices[on, 2] if on.any() else np.zeros(1)
        lo = float(zs.min())
        top = float(zs.max()) if zmax is None else min(float(zs.max()), zmax)
        desc.append(f"z {lo:.3g}..{top:.3g} m, {g.area:.3g} m^2")
    gap = min(float(a.distance(b)) for i, a in enumerate(parts) for b in parts[i + 1:])
    band = "whole ground projection" if zmax is None else f"section z = 0..{zmax:g} m"
    more = "" if len(parts) <= 4 else f" and {len(parts) - 4} more"
    return MeshError(f"mesh {name}: the {band} has {len(parts)} separate pieces "
                     f"({'; '.join(desc)}{more}), {gap:.3g} m apart at the closest (over the "
                     f"{weld_max:.2g} m that is welded); more than the {MAX_PIECES} pieces a "
                     "multi-piece object may have")


def from_mesh(source: Any, *, units: str = "m", up: str = "z", planar_mode: str = "band",
              robot_height: float = PAPER.robot_height, robot_radius: float = PAPER.robot_radius,
              name: str | None = None, mass: float | None = None) -> Polygon:
    """Return the planar caging shape of a 3-D mesh, carrying its `MeshSource`.

    Parameters
    ----------
    source : str, PathLike or trimesh.Trimesh
        A mesh file (``.stl .obj .ply .glb .gltf .off``) or an in-memory mesh.
    units : {"m", "cm", "mm"}
        Length unit of the file.
    up : {"z", "y"}
        Up axis of the file.
    planar_mode : {"band", "projection"}
        ``band``: projection of the solid's part inside ``0 <= z <= robot_height``;
        ``projection``: the whole ground projection.
    robot_height, robot_radius : float
        Robot cylinder size (m).
    name : str, optional
        Label (default: the file name, or ``"mesh"``).
    mass : float, optional
        Mass of the solid (kg); ``None`` = the simulation's default (5 kg).

    Returns
    -------
    Polygon or MultiPiece
        With ``solid="mesh"``, ``height`` the solid's height (m) and ``source`` set. A
        section of several pieces (a table's legs in the band) is a `MultiPiece`:
        the pieces move as one rigid body, joined above the band.

    Raises
    ------
    MeshError
        Not a mesh, empty, zero volume (every body flat), or a section of more than 64
        pieces (the message names their heights). One line.
    """
    if not isinstance(units, str) or units not in UNITS:
        raise InvalidParameterError(f"units must be m, cm or mm, got {units!r}"[:120])
    if not isinstance(up, str) or up not in UP_AXES:
        raise InvalidParameterError(f"up must be z or y, got {up!r}"[:120])
    if not isinstance(planar_mode, str) or planar_mode not in _MODES:
        raise InvalidParameterError(f"planar_mode must be band or projection, got {planar_mode!r}"[:120])
    h = check_positive("robot height", robot_height)
    r = check_positive("robot radius", robot_radius)
    tm, path, digest = _source_of(source)
    label = name or (os.path.basename(path) if path else "mesh")
    m, repairs, bodies = _prepare(tm, units, up, label, touch=2.0 * GEOMETRY_TOL.weld_rel * r)
    verts = np.asarray(m.vertices, dtype=float)
    faces = np.asarray(m.faces, dtype=np.int64)
    zmax = h if planar_mode == "band" else None
    geom, _ = project_union(down_pieces(verts, faces, zmax))
    if geom.is_empty or geom.area <= 0.0:
        raise MeshError(f"mesh {label}: empty section in the band z = 0..{h:g} m")
    polys = _unnested(_clean_parts(geom))
    weld = 0.0
    if len(polys) > 1:
        polys, weld = _welded(polys, GEOMETRY_TOL.weld_rel * r)
    if len(polys) > MAX_PIECES:
        raise _pieces_error(label, shapely.MultiPolygon(polys), verts, zmax,
                            weld_max=GEOMETRY_TOL.weld_rel * r)
    rings: list = []
    holes: list = []
    for poly in polys:
        outer, filled = _holes(poly, r)
        holes.extend(filled)
        outer, closed_by = _sturdy(shapely.simplify(outer, 0.0), GEOMETRY_TOL.weld_rel * r)
        weld = max(weld, closed_by)
        ring = np.asarray(shapely.orient_polygons(outer).exterior.coords)[:-1]
        start = int(np.lexsort((ring[:, 1], ring[:, 0]))[0])  # canonical first vertex: min x, y
        rings.append(np.roll(ring, -start, axis=0))
    rings.sort(key=lambda g: (float(g[0, 0]), float(g[0, 1])))  # pieces in a canonical order
    area = float(sum(shapely.Polygon(g).area for g in rings))
    src = MeshSource(file=path, path=None if path is None else os.path.abspath(path),
                     sha256=digest, units=units, up=up, faces=int(len(faces)),
                     section_area=area, planar_mode=planar_mode,
                     robot_height=h, robot_radius=r, height=float(verts[:, 2].max()),
                     volume=abs(_signed_volume(verts, faces)), holes_filled=tuple(holes),
                     repairs=repairs, bodies=bodies, weld=weld,
                     _mesh=[(_frozen(verts, float), _frozen(faces, np.int64))])
    if len(rings) > 1:
        return MultiPiece(rings, name=label, height=src.height, mass=mass,  # type: ignore[return-value]
                          solid="mesh", planar_mode=planar_mode, source=src)
    outer = shapely.Polygon(rings[0])
    return Polygon(outer, name=label, height=src.height, mass=mass, solid="mesh",
                   planar_mode=planar_mode, source=src)
