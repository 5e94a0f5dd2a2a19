"""Data shipped with robocage: the paper experiment's configuration and sample meshes.

Examples
--------
>>> from robocage.data import sample_mesh, SAMPLES
>>> sorted(SAMPLES)
['bracket']
>>> sample_mesh("bracket").name
'bracket.stl'

On the command line the same mesh is ``--shape sample:bracket``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InvalidShapeError

__all__ = ["SAMPLES", "sample_mesh"]

#: sample name -> (file in this package, length unit of the file, what it is)
SAMPLES: dict[str, tuple[str, str, str]] = {
    "bracket": ("bracket.stl", "mm",
                "an L-shaped bracket, 800 x 600 x 300 mm, a 40 mm bolt hole in each arm "
                "(412 triangles)"),
}


def sample_mesh(name: str = "bracket") -> Path:
    """Path of a sample mesh shipped with robocage.

    Parameters
    ----------
    name : str
        A key of `SAMPLES` (default ``"bracket"``).

    Returns
    -------
    pathlib.Path
        The file inside the installed package. Read it with
        ``robocage.from_mesh(path, units=SAMPLES[name][1])`` (the bracket is in millimetres).

    Raises
    ------
    InvalidShapeError
        Unknown sample name.
    """
    try:
        fname = SAMPLES[name][0]
    except (KeyError, TypeError):
        raise InvalidShapeError(f"unknown sample mesh {name!r}: use one of "
                                f"{', '.join(sorted(SAMPLES))}") from None
    return Path(str(resources.files(__name__).joinpath(fname)))
