"""The MuJoCo side of a mesh object: collision geoms, convex decomposition, mass and inertia.

MuJoCo collides a mesh geom by its convex hull. A convex mesh is therefore one geom; a
non-convex mesh is split into convex parts with CoACD (approximate convex decomposition),
one mesh geom each. Decompositions are slow (seconds), so they are cached on disk, keyed by
the mesh's hash and the options, under ``$ROBOCAGE_CACHE/coacd`` (default
``~/.cache/robocage/coacd``).

Mass and inertia come from the real mesh (trimesh's exact mass properties of the closed
surface, uniform density), not from the parts: the body gets an explicit inertial
(``mass``, centre of mass, full inertia tensor), so the geoms' own masses do not matter.

Geoms are frictionless with ``condim=1`` like the scene's other objects; the caller passes the
collision bits (``contype``, ``conaffinity``), colour, ... in ``geom_kwargs``.

The meshes are written inline into the MJCF (``<mesh vertex=... face=...>``), so
``spec.to_xml()`` is self-contained and reloads anywhere; with ``asset_dir`` they are written
as STL files into that directory instead (next to ``scene.xml``), referenced by file name.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._optional import require
from ..errors import InvalidParameterError, MeshError, SimulationError
from ..shapes import check_positive
from ._mj import mujoco

__all__ = ["MeshBody", "Decomposition", "add_mesh_object", "convex_parts", "mass_properties", "cache_dir",
           "DEFAULT_MASS"]

#: Mass (kg) of the object when neither ``mass`` nor ``density`` is given.
DEFAULT_MASS = 5.0
_DECOMPOSITIONS = ("auto", "coacd", "hull")


@dataclass(frozen=True, eq=False)
class MeshBody:
    """What `add_mesh_object` added to the body.

    Attributes
    ----------
    points : ndarray, shape (M, 3)
        Vertices of the mesh's convex hull in the body frame (m): the object's extreme points
        (``np.asarray(info)`` gives them too).
    mass : float
        Mass of the body (kg).
    center_of_mass : ndarray, shape (3,)
        Centre of mass in the body frame (m).
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, body axes (kg m^2).
    volume : float
        Volume of the mesh (m^3).
    parts : int
        Number of convex collision geoms.
    decomposition : str
        ``"convex"`` (the mesh is convex: one geom), ``"coacd"`` or ``"hull"``.
    cached : bool
        Whether the decomposition came from the disk cache.
    geom_names, mesh_names : tuple of str
        Names of the added geoms and mesh assets.
    """

    points: np.ndarray
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    volume: float
    parts: int
    decomposition: str
    cached: bool
    geom_names: tuple[str, ...]
    mesh_names: tuple[str, ...]

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return np.asarray(self.points, dtype=dtype)


@dataclass(frozen=True)
class Decomposition:
    """How a mesh becomes convex collision geoms.

    Attributes
    ----------
    method : {"auto", "coacd", "hull"}
        ``auto``: one geom if the mesh is convex, else CoACD parts; ``coacd`` always;
        ``hull``: the convex hull only (fast, but fills notches: not the real object).
    threshold : float
        CoACD concavity threshold (0.01 fine ... 1 coarse); smaller = more, tighter parts.
    max_parts : int
        Largest number of parts (-1 = no limit).
    seed : int
        Seed of CoACD's random search.
    """

    method: str = "auto"
    threshold: float = 0.05
    max_parts: int = -1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in _DECOMPOSITIONS:
            raise InvalidParameterError(f"decomposition must be one of "
                                        f"{', '.join(_DECOMPOSITIONS)}, got {self.method!r}"[:160])
        check_positive("CoACD threshold", self.threshold)


def cache_dir() -> Path:
    """Return the directory of cached decompositions (``$ROBOCAGE_CACHE/coacd``)."""
    root = os.environ.get("ROBOCAGE_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "robocage"
    return base / "coacd"


def _mesh_of(obj: Any) -> tuple[np.ndarray, np.ndarray]:
    src = getattr(obj, "source", None)
    if src is not None and hasattr(src, "mesh"):
        v, f = src.mesh()
    elif hasattr(obj, "mesh") and callable(obj.mesh):
        v, f = obj.mesh()
    elif hasattr(obj, "vertices") and hasattr(obj, "faces"):
        v, f = obj.vertices, obj.faces
    else:
        raise InvalidParameterError("add_mesh_object needs a mesh shape (from_mesh), a "
                                    "MeshSource or a trimesh")
    v = np.asarray(v, dtype=float)
    f = np.asarray(f, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise MeshError(f"mesh arrays must be (V, 3) and (F, 3), got {v.shape} and {f.shape}")
    return v, f


def mass_properties(vertices: Any, faces: Any, mass: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Return volume, centre of mass and inertia of a closed mesh of uniform density.

    Volume in m^3, centre of mass ``(3,)`` in m, inertia ``(3, 3)`` in kg m^2 about the
    centre of mass, for a total ``mass`` (kg).
    """
    trimesh = require("trimesh", "simulating a mesh")

    tm = trimesh.Trimesh(vertices=np.asarray(vertices, float), faces=np.asarray(faces),
                         process=False)
    vol = float(tm.volume)
    if not vol > 0:
        raise MeshError("mesh has no positive volume; mass properties are undefined")
    tm.density = mass / vol
    return vol, np.asarray(tm.center_mass, float), np.asarray(tm.moment_inertia, float)


def convex_parts(vertices: Any, faces: Any, *, threshold: float = 0.05, max_parts: int = -1,
                 seed: int = 0, cache: bool = True) -> tuple[list[tuple[np.ndarray, np.ndarray]], bool]:
    """CoACD convex parts of a mesh, from the disk cache when possible.

    Parameters
    ----------
    vertices, faces : array_like, shapes (V, 3) and (F, 3)
        The closed mesh (m).
    threshold : float
        CoACD concavity threshold (0.01 fine ... 1 coarse); smaller = more, tighter parts.
    max_parts : int
        Largest number of parts (-1 = no limit).
    seed : int
        Seed of CoACD's random search.
    cache : bool
        Read and write the disk cache (`cache_dir`).

    Returns
    -------
    parts : list of (vertices (n, 3), faces (m, 3))
    cached : bool
    """
    t = check_positive("CoACD threshold", threshold)
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    coacd = require("coacd", "simulating a non-convex mesh (convex decomposition)")

    opts = {"threshold": t, "max_convex_hull": int(max_parts), "seed": int(seed),
            "coacd": str(getattr(coacd, "__version__", "1"))}
    key = hashlib.sha256(v.tobytes() + f.tobytes() + json.dumps(opts, sort_keys=True).encode())
    path = cache_dir() / f"{key.hexdigest()}.npz"
    if cache and path.is_file():
        try:
            with np.load(path) as z:
                n = int(z["n"])
                return [(z[f"v{i}"], z[f"f{i}"]) for i in range(n)], True
        except (OSError, KeyError, ValueError):
            pass  # a broken cache entry is recomputed
    coacd.set_log_level("error")
    try:
        res = coacd.run_coacd(coacd.Mesh(v, f), threshold=t, max_convex_hull=int(max_parts),
                              seed=int(seed))
    except Exception as exc:  # noqa: BLE001 - CoACD raises RuntimeError and others
        raise SimulationError(f"convex decomposition (CoACD) failed: {exc}"[:200]) from None
    parts = [(np.asarray(pv, float), np.asarray(pf, np.int64)) for pv, pf in res if len(pf)]
    if not parts:
        raise SimulationError("convex decomposition (CoACD) returned no parts")
    if cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            arrays = {f"v{i}": pv for i, (pv, _) in enumerate(parts)}
            arrays.update({f"f{i}": pf for i, (_, pf) in enumerate(parts)})
            arrays["n"] = np.array(len(parts))
            np.savez(tmp, **arrays)  # type: ignore[arg-type]
            os.replace(tmp, path)
        except OSError:
            pass  # the cache is an optimisation; a read-only home must not fail the run
    return parts, False


def _hull(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    trimesh = require("trimesh", "simulating a mesh")

    h = trimesh.Trimesh(vertices=v, process=False).convex_hull
    return np.asarray(h.vertices, float), np.asarray(h.faces, np.int64)


def add_mesh_object(spec: Any, body: Any, shape: Any, *, mass: float | None = None,
                    density: float | None = None, decomposition: str | Decomposition = "auto",
                    geom_kwargs: dict | None = None, asset_dir: Any = None) -> MeshBody:
    """Add a mesh object's collision geoms and inertia to an ``mujoco.MjSpec`` body.

    The mesh (from ``shape.source``) is in metres, z up, resting on z = 0, in the object
    frame; it is added in the body frame unchanged, so the body's origin is the object-frame
    origin on the ground (put the body at ``pos = [x, y, 0]`` to rest the object there).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The spec the mesh assets are added to.
    body : mujoco.MjsBody
        The object's body (with its free joint).
    shape : Shape, MeshSource or trimesh.Trimesh
        A shape made by `robocage.shapes.from_mesh` (its ``source`` holds the mesh).
    mass, density : float, optional
        Total mass (kg) or density (kg/m^3); at most one. Default: ``shape.mass`` if set,
        else 5 kg.
    decomposition : {"auto", "coacd", "hull"} or Decomposition
        The method, or a `Decomposition` with the CoACD options.
    geom_kwargs : dict, optional
        Extra geom attributes (``contype``, ``conaffinity``, ``rgba``, ``group``, ...).
        ``condim=1`` and zero friction are always set.
    asset_dir : str or PathLike, optional
        Write the parts as STL files there (next to ``scene.xml``) and reference them by
        file name relative to the MJCF; default: inline vertex data in the MJCF.

    The geoms and meshes are named after the body (``object0``, ``object1``, ...).

    Returns
    -------
    MeshBody
    """
    dec = decomposition if isinstance(decomposition, Decomposition) else \
        Decomposition(method=str(decomposition))
    name = str(getattr(body, "name", "") or "object")
    if mass is not None and density is not None:
        raise InvalidParameterError("give the object's mass or its density, not both")
    v, f = _mesh_of(shape)
    trimesh = require("trimesh", "simulating a mesh")

    tm = trimesh.Trimesh(vertices=v, faces=f, process=False)
    volume = float(tm.volume)
    if density is not None:
        m_total = check_positive("object density", density) * volume
    elif mass is not None:
        m_total = check_positive("object mass", mass)
    else:
        m_total = float(getattr(shape, "mass", None) or DEFAULT_MASS)
    vol, com, inertia = mass_properties(v, f, m_total)
    cached = False
    if dec.method == "hull" or (dec.method == "auto" and tm.is_convex):
        parts = [_hull(v)]
        kind = "convex" if tm.is_convex else "hull"
    else:
        parts, cached = convex_parts(v, f, threshold=dec.threshold, max_parts=dec.max_parts,
                                     seed=dec.seed)
        kind = "coacd"
    gk = dict(geom_kwargs or {})
    gk.update(condim=1, friction=[0.0, 0.0, 0.0])
    adir = None
    if asset_dir is not None:
        adir = Path(os.fspath(asset_dir))
        adir.mkdir(parents=True, exist_ok=True)
    geoms, meshes = [], []
    for j, (pv, pf) in enumerate(parts):
        mname = f"{name}{j}"
        if adir is not None:
            # the file next to scene.xml, and the same bytes in the spec's assets, so the
            # spec compiles from anywhere and the written MJCF names the file relatively
            fname = f"{mname}.stl"
            data = trimesh.Trimesh(vertices=pv, faces=pf, process=False).export(file_type="stl")
            if not isinstance(data, bytes):  # pragma: no cover - binary STL is bytes
                raise SimulationError("trimesh did not write a binary STL")
            (adir / fname).write_bytes(data)
            spec.assets = {**dict(spec.assets or {}), fname: data}
            spec.add_mesh(name=mname, file=fname)
        else:
            spec.add_mesh(name=mname, uservert=pv.ravel().tolist(), userface=pf.ravel().tolist())
        body.add_geom(name=mname, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mname, mass=0.0,
                      **gk)
        geoms.append(mname)
        meshes.append(mname)
    body.explicitinertial = True
    body.mass = m_total
    body.ipos = [float(c) for c in com]
    body.fullinertia = [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
                        float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])]
    hv, _ = _hull(v)
    hv.setflags(write=False)
    return MeshBody(points=hv, mass=m_total, center_of_mass=com, inertia=inertia, volume=vol,
                    parts=len(parts), decomposition=kind, cached=cached,
                    geom_names=tuple(geoms), mesh_names=tuple(meshes))
