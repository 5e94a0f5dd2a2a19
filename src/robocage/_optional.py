"""Optional dependencies: which extra installs each, and a one-line error naming it (private).

The core install (``pip install robocage``) plans and checks; the extras add the rest:
``[sim]`` MuJoCo, ``[mesh]`` mesh files (trimesh, manifold3d, mapbox-earcut, CoACD),
``[dask]`` clusters, ``[rl]`` the Gymnasium environment, ``[video]`` MP4 output, ``[all]``
everything.

Examples
--------
>>> EXTRAS["trimesh"], package_of("mapbox_earcut")
('mesh', 'mapbox-earcut')
>>> str(missing_dependency(ModuleNotFoundError("No module named 'trimesh'", name="trimesh")))
"this needs trimesh, which is not installed: pip install 'robocage[mesh]'"
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import MissingDependencyError

__all__ = ["EXTRAS", "require", "missing_dependency", "package_of"]

#: top-level module -> the extra that installs it
EXTRAS = {
    "mujoco": "sim",
    "trimesh": "mesh",
    "manifold3d": "mesh",
    "mapbox_earcut": "mesh",
    "coacd": "mesh",
    "dask": "dask",
    "distributed": "dask",
    "gymnasium": "rl",
    "pettingzoo": "rl",
    "imageio_ffmpeg": "video",
}

_PACKAGES = {"mapbox_earcut": "mapbox-earcut", "imageio_ffmpeg": "imageio-ffmpeg",
             "distributed": "dask[distributed]"}


def package_of(module: str) -> str:
    """The package index name of a top-level module."""
    return _PACKAGES.get(module, module)


def _message(module: str, what: str | None) -> str:
    extra = EXTRAS.get(module, "all")
    return (f"{what or 'this'} needs {package_of(module)}, which is not installed: "
            f"pip install 'robocage[{extra}]'")


def require(module: str, what: str | None = None) -> ModuleType:
    """Import ``module`` or raise `MissingDependencyError` naming the extra.

    Parameters
    ----------
    module : str
        A module name (its top-level package decides the extra).
    what : str, optional
        The feature that needs it, for the message (``"reading a mesh file"``).
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        top = (exc.name or module).split(".")[0]
        if top != module.split(".")[0]:
            raise  # the module is there, one of its own dependencies is not
        raise MissingDependencyError(_message(top, what)) from exc


def missing_dependency(exc: BaseException) -> MissingDependencyError | None:
    """The actionable error for a ``ModuleNotFoundError`` of an optional dependency, or None."""
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return None
    top = exc.name.split(".")[0]
    if top not in EXTRAS:
        return None
    return MissingDependencyError(_message(top, None))
