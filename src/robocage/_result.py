"""The result protocol every result value of robocage follows.

A result (``Shape``, ``Plan``, ``CageResult``, ``CageTolerance``, ``EpisodeResult``,
``ResultSet``, ``Report``) is an immutable value with

* ``to_json()`` -> dict of plain JSON types, carrying ``schema_version``;
* ``plot(ax=None, **kw)`` -> a matplotlib ``Figure`` (drawing into ``ax`` when given);
* ``save(path)``: a figure for ``.png/.pdf/.svg``, JSON for ``.json``; the extension and the
  target directory are validated **before** any work is done.

The mixin keeps the protocol in one place; plotting stays in :mod:`robocage.viz`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import OutputError

__all__ = ["FIGURE_SUFFIXES", "JSON_SUFFIXES", "ResultMixin", "check_output_path"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
JSON_SUFFIXES = (".json",)


def check_output_path(path: Any, suffixes: tuple[str, ...] = FIGURE_SUFFIXES + JSON_SUFFIXES,
                      *, what: str = "output", overwrite: bool = True) -> Path:
    """Validate an output file path before any work; return it as a :class:`Path`.

    The suffix must be one of ``suffixes``, the parent directory must exist and be writable,
    and the path must not be a directory (nor an existing file when ``overwrite`` is False).

    Raises
    ------
    OutputError
        With a one-line message naming the path and the problem.
    """
    try:
        p = Path(os.fspath(path))
    except TypeError:
        raise OutputError(f"{what} path must be a string or a path, got {type(path).__name__}") from None
    if p.suffix.lower() not in suffixes:
        raise OutputError(f"{what} {p}: unsupported extension {p.suffix or '(none)'!r} "
                          f"(use {', '.join(suffixes)})")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{what} {p}: directory {parent} does not exist")
    if p.is_dir():
        raise OutputError(f"{what} {p} is a directory")
    if p.exists() and not overwrite:
        raise OutputError(f"{what} {p} already exists")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise OutputError(f"{what} {p}: not writable")
    return p


class ResultMixin:
    """``save`` for result values that define ``to_json`` and ``plot``."""

    def to_json(self) -> dict[str, Any]:  # pragma: no cover - implemented by each result
        raise NotImplementedError

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:  # pragma: no cover - per result
        raise NotImplementedError

    def save(self, path: Any, **kwargs: Any) -> Path:
        """Write a figure (``.png``, ``.pdf``, ``.svg``) or JSON (``.json``) by suffix.

        The path is validated first (:func:`check_output_path`); ``kwargs`` go to
        :meth:`plot`. Returns the path written.
        """
        p = check_output_path(path, what=f"{type(self).__name__} output")
        if p.suffix.lower() in JSON_SUFFIXES:
            from ._json import dumps

            p.write_text(dumps(self.to_json(), indent=2) + "\n")
            return p
        dpi = kwargs.pop("dpi", 150)
        fig = self.plot(**kwargs)
        try:
            fig.savefig(p, dpi=dpi, bbox_inches="tight")
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)
        return p
