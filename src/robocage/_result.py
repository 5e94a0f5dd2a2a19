"""The result protocol every result value of robocage follows.

A result (``Shape``, ``Plan``, ``CageResult``, ``CageTolerance``, ``EpisodeResult``,
``ResultSet``, ``Report``) is an immutable value with

* ``to_json()`` -> dict of plain JSON types, carrying ``schema_version``;
* ``plot(ax=None, **kw)`` -> the matplotlib ``Axes`` it drew into (``ax`` when given, else
  the main axes of a new figure; ``.figure`` is the figure);
* ``save(path)``: a figure for ``.png/.pdf/.svg``, JSON for ``.json``; the extension and the
  target directory are validated **before** any work is done;
* a short ``repr`` (the headline numbers, never whole arrays) and ``_repr_png_`` (the
  figure, for Jupyter).

The mixin keeps the protocol in one place; plotting stays in :mod:`robocage.viz`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import OutputError

__all__ = ["FIGURE_SUFFIXES", "JSON_SUFFIXES", "ResultMixin", "check_output_path", "as_axes",
           "as_figure", "short_repr"]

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


def as_axes(drawn: Any) -> Any:
    """The ``Axes`` of what a plotting function returned (a ``Figure``: its first axes)."""
    if hasattr(drawn, "savefig"):  # a Figure
        axes = drawn.axes
        return axes[0] if axes else drawn
    return drawn


def as_figure(drawn: Any) -> Any:
    """The ``Figure`` of an ``Axes`` or a ``Figure``."""
    if hasattr(drawn, "savefig"):
        return drawn
    fig = drawn.figure
    return fig if hasattr(fig, "savefig") else fig.figure  # a SubFigure: its root figure


def _short(v: Any) -> str:
    import enum
    import numbers

    if isinstance(v, enum.Enum):
        return repr(str(v.value))
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        return f"{float(v):.4g}"
    shape = getattr(v, "shape", None)
    if shape is not None:
        return f"<array {'x'.join(str(n) for n in shape)}>"
    if isinstance(v, str):
        return repr(v if len(v) <= 48 else v[:45] + "...")
    if isinstance(v, (tuple, list)):
        return f"<{len(v)} items>" if len(v) > 4 else "(" + ", ".join(_short(x) for x in v) + ")"
    text = repr(v)
    return text if len(text) <= 48 else f"<{type(v).__name__}>"


def short_repr(obj: Any, *names: str, head: str | None = None) -> str:
    """``Type(head, name=value, ...)`` with floats to 4 digits and arrays as their shape.

    Examples
    --------
    >>> import numpy as np
    >>> class R:
    ...     verdict, band, robot_positions = "caged", 0.0123456, np.zeros((4, 2))
    >>> short_repr(R(), "verdict", "band", "robot_positions", head="paper:a")
    "R(paper:a, verdict='caged', band=0.01235, robot_positions=<array 4x2>)"
    """
    parts = [head] if head else []
    parts += [f"{n}={_short(getattr(obj, n, None))}" for n in names]
    return f"{type(obj).__name__}({', '.join(parts)})"


class ResultMixin:
    """``save``, ``_repr_png_`` for result values that define ``to_json`` and ``plot``."""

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
        fig = as_figure(self.plot(**kwargs))
        try:
            fig.savefig(p, dpi=dpi, bbox_inches="tight")
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)
        return p

    def _repr_png_(self) -> bytes | None:
        """The figure of :meth:`plot` as PNG bytes (Jupyter shows it); None if it cannot draw."""
        from .errors import RobocageError

        try:
            from .viz import figure_png

            return figure_png(self.plot())
        except (RobocageError, ImportError):
            return None
