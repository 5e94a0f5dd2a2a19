"""Plotting: the only part of robocage that imports matplotlib.

Result values (``CageResult``, ``Plan``, ``EpisodeResult``, ...) have a ``.plot()`` method
that delegates to a function of this package. Modules here import matplotlib lazily through
`pyplot`, which selects the non-interactive Agg backend unless one is already chosen.
"""

from __future__ import annotations

__all__ = ["pyplot", "save_figure", "figure_png", "fill_geometry", "OKABE_ITO", "SEQUENTIAL_CMAP",
           "OUTCOME_COLORS", "OUTCOME_MARKERS", "VERDICT_COLORS"]

#: the Okabe-Ito palette: told apart with every common form of colour blindness
OKABE_ITO = {"blue": "#0072B2", "vermillion": "#D55E00", "orange": "#E69F00",
             "sky": "#56B4E9", "green": "#009E73", "yellow": "#F0E442", "purple": "#CC79A7",
             "black": "#000000", "grey": "#7F7F7F"}

#: colour map of rates in [0, 1] (perceptually uniform, colour-blind safe; no red-green)
SEQUENTIAL_CMAP = "cividis"

#: episode outcomes: colour and marker (never colour alone)
OUTCOME_COLORS = {"delivered": OKABE_ITO["blue"], "escaped": OKABE_ITO["vermillion"],
                  "jammed": OKABE_ITO["purple"], "timeout": OKABE_ITO["orange"],
                  "unstable": OKABE_ITO["sky"], "error": OKABE_ITO["grey"]}
OUTCOME_MARKERS = {"delivered": "o", "escaped": "X", "jammed": "s", "timeout": "^",
                   "unstable": "D", "error": "."}

#: certified verdicts
VERDICT_COLORS = {"caged": OKABE_ITO["blue"], "escapes": OKABE_ITO["vermillion"],
                  "uncertain": OKABE_ITO["orange"]}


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


def figure_png(drawn, dpi: int = 100) -> bytes:
    """PNG bytes of a ``Figure`` (or of the figure of an ``Axes``); the figure is closed."""
    import io

    fig = drawn if hasattr(drawn, "savefig") else drawn.figure
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        pyplot().close(fig)
    return buf.getvalue()


def fill_geometry(ax, geom, **kw) -> None:
    """Fill a shapely (multi)polygon on ``ax``, holes included, as one path patch."""
    import numpy as np
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    verts, codes = [], []
    for part in shapely.get_parts(geom):
        if part.is_empty or part.geom_type != "Polygon":
            continue
        for ring in [part.exterior, *part.interiors]:
            xy = np.asarray(ring.coords)
            verts.append(xy)
            codes.append([Path.MOVETO] + [Path.LINETO] * (len(xy) - 2) + [Path.CLOSEPOLY])
    if verts:
        ax.add_patch(PathPatch(Path(np.vstack(verts), np.concatenate(codes)), **kw))
