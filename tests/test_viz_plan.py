"""Plan and cage figures, checked from matplotlib's renderer: legends off the data, short
titles, labelled axes, planar mode and units, the T_tau panel's sampling and the plan's tau."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from robocage.errors import OutputError  # noqa: E402
from robocage.planner import plan  # noqa: E402
from robocage.viz.plan import field_of, plot_plan, shape_label  # noqa: E402


@pytest.fixture(scope="module")
def plans():
    return {"box": plan("paper:a", robot_count=4),
            "bar": plan("rect:2.0,0.1", robot_count=6, samples=200)}


def _robot_boxes(fig, renderer):
    out = []
    for ax in fig.axes:
        for p in ax.patches:
            if str(p.get_gid() or "").startswith("robot"):
                out.append(p.get_window_extent(renderer))
    return out


def _texts(fig):
    txt = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        txt += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
    return txt


@pytest.mark.parametrize("name", ["box", "bar"])
def test_plan_figure_layout(plans, name, tmp_path):
    p = plans[name]
    fig = plot_plan(p)
    fig.canvas.draw()
    rend = fig.canvas.get_renderer()
    robots = _robot_boxes(fig, rend)
    k = field_of(p, "robot_count", "k")
    assert len(robots) == k
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 3
    for leg in legends:
        lb = leg.get_window_extent(rend)
        assert not any(lb.overlaps(rb) for rb in robots), "a legend covers a robot"
        for ax in fig.axes:  # outside every data area
            assert not lb.overlaps(ax.get_window_extent(rend))
    title = fig._suptitle.get_text()
    assert len(title) <= 60 and title.startswith(p.shape.name) and "robots" in title
    texts = " | ".join(_texts(fig))
    assert "planar mode: footprint" in texts and "lengths in m" in texts
    main, cobs, prof = fig.axes[:3]
    assert main.get_xlabel() == "x (m)" and main.get_ylabel() == "y (m)"
    assert "(m)" in cobs.get_xlabel() and "(m)" in cobs.get_ylabel()
    assert prof.get_xlabel() == "tau (m)"
    # the T_tau panel says which samples it used and marks the plan's own tau
    assert "samples" in prof.get_title()
    n_plan = p.params["samples"]
    if f"plan's {n_plan} samples" not in prof.get_title():
        assert f"plan: {n_plan}" in prof.get_title()
    vlines = [ln for ln in prof.get_lines() if isinstance(ln, Line2D)
              and len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]]
    assert any(abs(ln.get_xdata()[0] - p.tau) < 1e-12 for ln in vlines)
    # robot numbers: a halo, and off the normal arrow through the robot centre
    nums = [t for t in main.texts if t.get_text().isdigit()]
    assert len(nums) == k and all(t.get_path_effects() for t in nums)
    pos = np.asarray(field_of(p, "robot_positions", "positions"))
    for t in nums:
        off = np.hypot(*(np.asarray(t.get_position()) - pos[int(t.get_text())]))
        assert off >= 0.5 * p.robot_radius
    out = tmp_path / f"{name}.png"
    plot_plan(p, out)
    assert out.stat().st_size > 10_000
    matplotlib.pyplot.close("all")


def test_plan_figure_into_given_axes_and_bad_paths(plans, tmp_path):
    plt = matplotlib.pyplot
    fig, ax = plt.subplots()
    assert plot_plan(plans["box"], ax=ax) is fig
    assert "planar mode" in ax.get_title()
    with pytest.raises(OutputError, match="extension"):
        plot_plan(plans["box"], tmp_path / "plan.xyz")
    with pytest.raises(OutputError, match="special file system"):
        plot_plan(plans["box"], "/proc/plan.png")
    plot_plan(plans["box"], tmp_path / "missing" / "plan.png")  # missing folders are created
    assert (tmp_path / "missing" / "plan.png").stat().st_size > 0
    plt.close("all")


def test_short_labels():
    from robocage.shapes import parse_shape

    long_spec = "polygon:" + ";".join(f"{np.cos(a):.4f},{np.sin(a):.4f}"
                                      for a in np.linspace(0, 6, 6, endpoint=False))
    assert shape_label(parse_shape(long_spec)) == "polygon, 6 vertices"
    assert shape_label(parse_shape("rect:2.0,0.1")) == "rect:2.0,0.1"


def test_cage_figure(plans):
    from robocage.cspace import check_cage

    p = plans["box"]
    pos = np.asarray(field_of(p, "robot_positions", "positions"))
    caged = check_cage(p.shape, pos, p.robot_radius)
    loose = check_cage(p.shape, pos * 1.6, p.robot_radius)
    for res in (caged, loose):
        fig = res.plot().figure
        fig.canvas.draw()
        rend = fig.canvas.get_renderer()
        ax = fig.axes[0]
        lb = ax.get_legend().get_window_extent(rend)
        assert not lb.overlaps(ax.get_window_extent(rend))
        title = ax.get_title()
        assert title.startswith("paper:a: ") and "planar mode" in title and "lengths in m" in title
        assert ax.get_xlabel() == "x (m)"
    assert str(getattr(loose.verdict, "value", loose.verdict)) == "escapes"
    matplotlib.pyplot.close("all")
