"""Figure of a formation's tolerance ``eps*`` (`CageTolerance`).

One horizontal bar in centimetres from 0 to the robot radius: the proven part
``[0, eps_star]``, the unresolved bracket ``[eps_star, upper]`` and the rest.
"""

from __future__ import annotations

from typing import Any

from . import pyplot

__all__ = ["plot_tolerance"]


def plot_tolerance(tol: Any, ax: Any = None, *, title: bool = True) -> Any:
    """Draw ``tol`` (a CageTolerance) as a bar; returns the matplotlib Figure.

    Parameters
    ----------
    tol : CageTolerance
    ax : matplotlib Axes, optional
        Drawn on a new figure if omitted.
    title : bool
        Put `describe` in the title.
    """
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 1.8))
    r_cm = float(tol.robot_radius) * 100
    eps = float(tol.eps_star) * 100
    up = float(tol.upper) * 100
    ax.barh([0], [eps], color="#0072B2", label="proven")
    if up > eps:
        ax.barh([0], [up - eps], left=[eps], color="#ff7f0e", label="unresolved")
    if r_cm > up:
        ax.barh([0], [r_cm - up], left=[up], color="#dddddd", label="not proven")
    ax.set_xlim(0, max(r_cm, 1e-3))
    ax.set_yticks([])
    ax.set_xlabel("robot displacement eps (cm); bar ends at the robot radius")
    if title:
        ax.set_title(tol.describe(), fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    return ax.figure
