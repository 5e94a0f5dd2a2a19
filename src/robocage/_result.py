"""The result protocol every result value of robocage follows.

A result (``Shape``, ``Plan``, ``CageResult``, ``CageTolerance``, ``EpisodeResult``,
``ResultSet``, ``Report``) is an immutable value with

* ``to_json()`` -> dict of plain JSON types, carrying ``schema_version``;
* ``plot(ax=None, **kw)`` -> the matplotlib ``Axes`` it drew into (``ax`` when given, else
  the main axes of a new figure; ``.figure`` is the figure);
* ``save(path)``: a figure for ``.png/.pdf/.svg``, JSON for ``.json``; the extension and the
  target are validated **before** any work is done (`check_output_place`, the one
  output-path policy: missing folders are created, special and read-only places refused);
* a short ``repr`` (the headline numbers, never whole arrays) and ``_repr_png_`` (the
  figure, for Jupyter).

The mixin keeps the protocol in one place; plotting stays in `robocage.viz`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import OutputError

__all__ = ["FIGURE_SUFFIXES", "JSON_SUFFIXES", "ResultMixin", "check_output_path",
           "check_output_place", "make_parents", "SPECIAL_ROOTS", "as_axes", "as_figure",
           "short_repr"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
JSON_SUFFIXES = (".json",)


#: file systems that are never a place for outputs (their files are kernel interfaces)
SPECIAL_ROOTS = ("/proc", "/sys", "/dev")
#: ... except this ordinary memory file system
_ORDINARY = ("/dev/shm",)


def _under(path: Path, roots: tuple[str, ...]) -> str | None:
    for root in roots:
        r = Path(root)
        if path == r or r in path.parents:
            return root
    return None


def _nearest_existing(p: Path) -> Path:
    q = Path(os.path.abspath(p)).parent
    while not (q.exists() or q.is_symlink()) and q != q.parent:
        q = q.parent
    return q


def check_output_place(path: Any, what: str = "output", *, directory: bool = False) -> Path:
    """The one output-path policy of every command, checked before any work.

    * Missing folders are created when the output is written (never here), so any path
      whose nearest existing ancestor is a writable directory is accepted.
    * Special file systems (``/proc``, ``/sys``, ``/dev`` except ``/dev/shm``), also through
      a symbolic link, are refused.
    * An existing output must be a regular file (``directory``: a directory); a device such
      as a link to ``/dev/full``, a FIFO or a broken link is refused.
    * Read-only places are refused: a file is created and removed in the folder that will
      hold the output (permission bits alone say nothing for root or a read-only mount).

    Raises
    ------
    OutputError
        One line naming the path and the problem.
    """
    try:
        p = Path(os.fspath(path))
    except TypeError:
        raise OutputError(f"{what} path must be a string or a path, got "
                          f"{type(path).__name__}") from None
    if not str(p).strip():
        raise OutputError(f"{what}: empty path")
    try:
        real = Path(os.path.realpath(p))
    except (OSError, ValueError) as exc:
        raise OutputError(f"{what} {p}: {exc}") from None
    special = _under(real, SPECIAL_ROOTS)
    if special is not None and _under(real, _ORDINARY) is None:
        via = "" if real == Path(os.path.abspath(p)) else f"it leads to {real}: "
        raise OutputError(f"{what} {p}: {via}{special} is a special file system, not a place "
                          "for outputs")
    if p.exists() or p.is_symlink():
        if directory:
            if not p.is_dir():
                raise OutputError(f"{what} {p} exists and is not a directory")
            folder = p
        else:
            if p.is_dir():
                raise OutputError(f"{what} {p} is a directory")
            if not p.is_file():
                raise OutputError(f"{what} {p} is not a regular file (a device, a FIFO or a "
                                  "broken link)")
            if not os.access(p, os.W_OK):
                raise OutputError(f"{what} {p}: not writable")
            folder = p.parent if str(p.parent) else Path(".")
    else:
        folder = _nearest_existing(p)
        if not folder.is_dir():
            raise OutputError(f"{what} {p}: {folder} is not a directory")
    _probe(folder, p, what)
    return p


def _probe(folder: Path, p: Path, what: str) -> None:
    import tempfile

    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {p}: directory {folder} is not writable")
    try:
        fd, name = tempfile.mkstemp(prefix=".robocage-write-test-", dir=folder)
    except OSError as exc:
        raise OutputError(f"{what} {p}: cannot write in {folder} "
                          f"({exc.strerror or type(exc).__name__})") from None
    os.close(fd)
    try:
        os.unlink(name)
    except OSError:  # pragma: no cover - removed by someone else
        pass


def make_parents(path: Any) -> None:
    """Create the missing folders of an output file (the policy of `check_output_place`)."""
    parent = Path(os.fspath(path)).parent
    if str(parent) and not parent.is_dir():
        parent.mkdir(parents=True, exist_ok=True)


def check_output_path(path: Any, suffixes: tuple[str, ...] = FIGURE_SUFFIXES + JSON_SUFFIXES,
                      *, what: str = "output", overwrite: bool = True) -> Path:
    """Validate an output file path before any work; return it as a `Path`.

    The suffix must be one of ``suffixes``; then the one policy of
    `check_output_place` (missing folders are created when writing; special file
    systems, devices and read-only places are refused), and not an existing file when
    ``overwrite`` is False.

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
    if p.exists() and not p.is_dir() and not overwrite:
        raise OutputError(f"{what} {p} already exists")
    return check_output_place(p, what)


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

        The path is validated first (`check_output_path`); ``kwargs`` go to
        `plot`. Returns the path written.
        """
        p = check_output_path(path, what=f"{type(self).__name__} output")
        make_parents(p)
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
        """The figure of `plot` as PNG bytes (Jupyter shows it); None if it cannot draw."""
        from .errors import RobocageError

        try:
            from .viz import figure_png

            return figure_png(self.plot())
        except (RobocageError, ImportError):
            return None
