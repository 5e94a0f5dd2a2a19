"""Figure of a robust caging plan (paper Figs. 5 and 6).

Panels: (1) the object, ``O+``, the contacts and the fine-tuned robots, object frame (m);
(2) the C-obstacles ``CO_i = c_i - O+`` of the robots at the start orientation and the
intersections of adjacent ones (Fig. 5), with the object's reference point; (3) the size of
``T_tau`` and the smallest scatter in ``T_tau`` as functions of tau (Fig. 6).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import fill_geometry, pyplot, save_figure

__all__ = ["plot_plan"]


def _line(ax, geom, **kw) -> None:
    import shapely

    first = True
    for part in shapely.get_parts(geom):
        if part.is_empty or part.geom_type != "Polygon":
            continue
        xy = np.asarray(part.exterior.coords)
        ax.plot(xy[:, 0], xy[:, 1], **(kw if first else {k: v for k, v in kw.items()
                                                        if k != "label"}))
        first = False


def plot_plan(plan: Any, path: Any = None, *, profile: bool = True,
              profile_max_formations: int = 2_000_000, quad_segs: int = 32) -> Any:
    """Draw a :class:`~robocage.planner.Plan`.

    Parameters
    ----------
    plan : Plan
    path : str or PathLike, optional
        Save the figure there (and close it); the path is returned instead of the figure.
    profile : bool
        Add the Fig. 6 panel (|T_tau| and best scatter versus tau); computed by
        :func:`robocage.planner.tau_profile`, re-sampling the boundary if needed.
    profile_max_formations : int
        Work bound of the profile (number of immobilizing formations enumerated).

    Returns
    -------
    matplotlib Figure, or the saved path
    """
    import shapely
    from shapely import affinity

    plt = pyplot()
    ncols = 3 if profile else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 5.0))
    shape, r = plan.shape, plan.robot_radius
    obj = shape.to_shapely(quad_segs=quad_segs)
    oplus = obj.buffer(r, quad_segs=quad_segs) if r > 0 else obj

    # (1) object, O+, robots
    ax = axes[0]
    fill_geometry(ax, obj, color="#c9c9c9", lw=0, label="object O")
    _line(ax, oplus, color="#555555", ls="--", lw=1, label="O+ = O (+) robot disk")
    pos, con, nrm = plan.positions, plan.contacts, plan.normals
    for i, (x, y) in enumerate(pos):
        ax.add_patch(plt.Circle((x, y), r, fill=False, color="#1f77b4", lw=1.5,
                                label="robots (fine-tuned)" if i == 0 else None))
        ax.annotate(str(i), (x, y), ha="center", va="center", fontsize=8, color="#1f77b4")
    ax.plot(con[:, 0], con[:, 1], "k.", ms=5, label="contacts on O+")
    scale = 0.25 * max(shape.rho, r, 1e-6)
    ax.quiver(con[:, 0], con[:, 1], nrm[:, 0], nrm[:, 1], angles="xy", scale_units="xy",
              scale=1.0 / scale, width=0.004, color="#444444")
    cyc = np.vstack([con, con[:1]])
    ax.plot(cyc[:, 0], cyc[:, 1], color="#9467bd", lw=0.8, alpha=0.7)
    tol = "-" if plan.tolerance is None else f"{plan.tolerance:.3f} m"
    ax.set_title(f"{shape.name}: k = {plan.k}, {plan.verdict}, eps* {tol}", fontsize=10)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.legend(fontsize=7, loc="upper right")

    # (2) C-obstacles at the start orientation and adjacent intersections (Fig. 5)
    ax = axes[1]
    neg = affinity.scale(oplus, -1.0, -1.0, origin=(0.0, 0.0))
    cos = [affinity.translate(neg, float(x), float(y)) for x, y in pos]
    for i, g in enumerate(cos):
        fill_geometry(ax, g, color="#9bb7d4", alpha=0.35, lw=0,
              label="C-obstacles c_i - O+ (theta = 0)" if i == 0 else None)
        _line(ax, g, color="#4a78a8", lw=0.8)
    k = len(cos)
    for i in range(k):
        inter = cos[i].intersection(cos[(i + 1) % k])
        if not inter.is_empty:
            fill_geometry(ax, inter, color="#e377c2", alpha=0.8, lw=0,
                  label="adjacent intersections" if i == 0 else None)
    ax.plot([0.0], [0.0], "k+", ms=10, mew=2, label="object reference (start)")
    ax.set_title(f"C-obstacles at theta = 0; e_t {plan.e_t:.3f} m, tau_max "
                 f"{plan.tau_max:.3f} m", fontsize=10)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.legend(fontsize=7, loc="upper right")
    del shapely

    # (3) |T_tau| and best scatter versus tau (Fig. 6)
    if profile:
        ax = axes[2]
        prof = plan.tau_profile(max_formations=profile_max_formations)
        taus = np.asarray(prof["tau"], dtype=float)
        size = np.asarray(prof["size"], dtype=float)
        best = np.array([np.nan if v is None else v for v in prof["best_scatter"]], float)
        ax.semilogy(taus, np.maximum(size, 0.5), color="k", label="|T_tau|")
        ax.set_xlabel("tau (m)")
        ax.set_ylabel("|T_tau| (formations)")
        ax2 = ax.twinx()
        ax2.plot(taus, best, color="#2ca02c", label="smallest scatter in T_tau")
        ax2.set_ylabel("smallest scatter (m^3)", color="#2ca02c")
        if prof["tau_max"]:
            a = plan.params.get("alpha", 0.7)
            ax.axvline(a * prof["tau_max"], color="#1f77b4", ls="--", lw=1,
                       label=f"tau = {a:g} tau_max")
        ax.set_title(f"k = {plan.k}: T_tau and scatter ({prof['samples']} samples, "
                     f"{prof['formations']} immobilizing)", fontsize=10)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="lower left")
    fig.tight_layout()
    if path is not None:
        return save_figure(fig, path)
    return fig
