"""Plotting: the only part of robocage that imports matplotlib.

Result values (``CageResult``, ``Plan``, ``EpisodeResult``, ...) have a ``.plot()`` method
that delegates to a function of this package. Modules here import matplotlib lazily through
:func:`pyplot`, which selects the non-interactive Agg backend unless one is already chosen.
"""

from __future__ import annotations

__all__ = ["pyplot", "save_figure"]


def pyplot():
    """Return ``matplotlib.pyplot`` with a headless backend if none was chosen."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
        from ..errors import MissingDependencyError

        raise MissingDependencyError("plotting needs matplotlib: pip install matplotlib") from exc
    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        import os

        if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi: int = 120) -> str:
    """Save ``fig`` to ``path`` (parent folders are created), close it, return the path."""
    import os

    path = os.fspath(path)
    parent = os.path.dirname(path)
    if parent:
        os.makedirs(parent, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    pyplot().close(fig)
    return path
