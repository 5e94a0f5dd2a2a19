"""Slope sections (robocage.terrain) against the closed form of docs/slope-section.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robocage.errors import InvalidParameterError
from robocage.shapes import parse_shape
from robocage.terrain import ridge_tolerance, slope_band, slope_section

R, H = 0.15, 0.28


def _pos(p):
    """Planned robot positions under either the 0.2 or the 0.1 attribute name."""
    return np.asarray(p.robot_positions if hasattr(p, "robot_positions") else p.positions)


def _box_range(L, alpha, height=0.4, r=R, h=H):
    """Closed form of docs/slope-section.md: the section's x range on an up slope."""
    a = r * math.tan(alpha)
    b = h - a
    w0, w1 = a * math.cos(alpha), min(b * math.cos(alpha), height)
    return (-L / 2 * math.cos(alpha) - w1 * math.sin(alpha),
            L / 2 * math.cos(alpha) - w0 * math.sin(alpha))


def test_box_section_on_the_slope_matches_the_closed_form():
    box = parse_shape("paper:a")  # 1.0 x 0.6, height 0.4
    sec = slope_section(box, 0.2, robot_radius=R, robot_height=H)
    v = sec.vertices
    lo, hi = _box_range(1.0, 0.2)
    assert (lo, hi) == pytest.approx((-0.538631, 0.484113), abs=1e-6)  # the table in the doc
    assert v[:, 0].min() == pytest.approx(lo, abs=1e-3)
    assert v[:, 0].max() == pytest.approx(hi, abs=1e-3)
    assert v[:, 1].min() == pytest.approx(-0.3, abs=1e-3)
    assert v[:, 1].max() == pytest.approx(0.3, abs=1e-3)
    assert sec.area == pytest.approx((hi - lo) * 0.6, abs=1e-3)
    assert len(v) == 4
    # the down slope mirrors it
    down = slope_section(box, -0.2, robot_radius=R, robot_height=H).vertices
    assert down[:, 0].min() == pytest.approx(-hi, abs=1e-3)
    assert down[:, 0].max() == pytest.approx(-lo, abs=1e-3)


@pytest.mark.parametrize("alpha, L, height", [(0.1, 2.0, 0.5), (0.3, 0.7, 0.15)])
def test_box_closed_form_other_sizes(alpha, L, height):
    """Also when the box is lower than the band (w1 = H)."""
    from robocage.shapes import rectangle

    box = rectangle(L, 0.5, height=height)
    v = slope_section(box, alpha, robot_radius=R, robot_height=H).vertices
    lo, hi = _box_range(L, alpha, height)
    assert v[:, 0].min() == pytest.approx(lo, abs=1e-3)
    assert v[:, 0].max() == pytest.approx(hi, abs=1e-3)


def test_flat_section_is_the_band_section():
    for name in ("paper:a", "paper:b", "paper:d"):
        shp = parse_shape(name)
        sec = slope_section(shp, 0.0, robot_radius=R, robot_height=H)
        # inscribed polygons and the 0.1 mm shrink: slightly smaller, never larger
        assert shp.area * 0.995 < sec.area <= shp.area
    ball = parse_shape("paper:c")  # band: radius 0.449 at z = h
    sec = slope_section(ball, 0.0, robot_radius=R, robot_height=H)
    assert np.hypot(*sec.vertices.T).max() == pytest.approx(math.sqrt(0.5**2 - 0.22**2), abs=2e-3)


def test_section_is_equivariant_under_heading_and_translation():
    """Translating the object translates its section; a heading is a rotation of the solid."""
    from robocage.shapes import polygon

    L = polygon([[0, 0], [1.2, 0], [1.2, 0.4], [0.4, 0.4], [0.4, 1.0], [0, 1.0]])
    a = slope_section(L, 0.2, heading=0.0)
    moved = polygon(L.vertices + [3.0, -2.0])
    b = slope_section(moved, 0.2, heading=0.0)
    # a translated object: the same section, translated (tilt about the frame origin moves
    # it along the slope by the heights' lean, which is the same for every point)
    assert b.area == pytest.approx(a.area, rel=1e-6)
    np.testing.assert_allclose(np.sort(b.vertices[:, 1]), np.sort(a.vertices[:, 1]) - 2.0,
                               atol=1e-6)
    # heading theta = the object turned by theta in its own frame (rigid-transform check)
    th = 0.7
    c, sn = math.cos(th), math.sin(th)
    rot = np.array([[c, -sn], [sn, c]])
    turned = polygon(L.vertices @ rot.T)
    direct = slope_section(L, 0.2, heading=th).to_shapely()
    via = slope_section(turned, 0.2, heading=0.0)
    via = polygon(via.vertices @ rot).to_shapely()  # back into L's frame
    assert direct.symmetric_difference(via).area < 1e-6
    assert abs(direct.area - a.area) > 1e-3  # the heading matters for a non-symmetric solid


def test_band_and_errors():
    lo, hi = slope_band(0.2, R, H)
    assert lo == pytest.approx(R * math.tan(0.2)) and hi == pytest.approx(H - lo)
    with pytest.raises(InvalidParameterError):
        slope_band(1.2, 0.15, 0.28)  # 2 r tan(1.2) > h: no common band
    with pytest.raises(InvalidParameterError):
        slope_band(math.pi, 0.15, 0.28)


@pytest.mark.slow
def test_ridge_tolerance_of_the_box_plan():
    from robocage.cspace import cage_tolerance
    from robocage.planner import plan

    box = parse_shape("paper:a")
    pl = plan(box, robot_radius=R)
    rt = ridge_tolerance(box, _pos(pl), R)
    flat = cage_tolerance(box, _pos(pl), R)
    flat_eps = flat.eps_star if hasattr(flat, "eps_star") else flat.eps
    assert rt.flat.eps_star == pytest.approx(flat_eps)
    assert rt.eps_star == min(rt.flat.eps_star, rt.up.eps_star, rt.down.eps_star)
    assert rt.up.section_area > rt.flat.section_area  # longer on the slope
    assert rt.up.clearance > 0 and rt.down.clearance > 0
    out = rt.to_json()
    assert out["eps_star"] == rt.eps_star and "schema_version" in out
    assert set(out) >= {"flat", "up", "down"}


@pytest.mark.parametrize("spec", ["paper:a", "paper:c", "paper:d"])
@pytest.mark.parametrize("normal", [(-math.tan(0.2), 0.0, 1.0), (0.0, 0.0, 1.0)])
def test_convex_slab_projection_equals_the_cut_mesh_union(spec, normal):
    """The hull of the slab's vertices and edge crossings (convex solids) against the trimesh
    cut and the union of the projected triangles (the general path)."""
    from robocage.terrain import _tilt, slab_projection, solid_mesh

    v, f = solid_mesh(parse_shape(spec))
    vt = _tilt(v, 0.2, 0.7)
    n = np.asarray(normal)
    fast = slab_projection(vt, f, n, 0.03, 0.25, convex=True)
    cut = slab_projection(vt, f, n, 0.03, 0.25, convex=False)
    assert cut.area > 0.1
    assert fast.symmetric_difference(cut).area < 1e-9
    assert slab_projection(vt, f, n, 5.0, 6.0, convex=True) is None  # above the object


_RIDGE = np.array([[0.0, 0.0], [0.25 / math.tan(0.2), 0.25], [0.25 / math.tan(0.2) + 0.6, 0.25],
                   [2 * 0.25 / math.tan(0.2) + 0.6, 0.0]])


def _brute_blocked(points, u, t, ball_radius=None):
    """Object-frame (x, y) of the solid's sample points a robot surely covers, brute force:
    pitch the point cloud by t, lift it onto the ridge by its own points, keep the heights
    r tan a .. h - r tan a above the terrain under each point."""
    ct, st = math.cos(t), math.sin(t)
    x = ct * points[:, 0] - st * points[:, 2] + u
    z = st * points[:, 0] + ct * points[:, 2]
    if ball_radius is None:
        z = z + np.max(np.interp(x, _RIDGE[:, 0], _RIDGE[:, 1]) - z)
    else:  # a sphere: centre height from a dense sampling of the ridge line
        q = np.linspace(u - ball_radius, u + ball_radius, 4001)
        zq = np.interp(q, _RIDGE[:, 0], _RIDGE[:, 1])
        zc = np.max(zq + np.sqrt(np.maximum(ball_radius ** 2 - (q - u) ** 2, 0.0)))
        z = z + zc - ball_radius
    zeta = z - np.interp(x, _RIDGE[:, 0], _RIDGE[:, 1])
    lo, hi = slope_band(0.2, R, H)
    keep = (zeta >= lo - 0.005) & (zeta <= hi + 0.005)
    return np.column_stack([x[keep] - u, points[keep, 1]])


@pytest.mark.parametrize("spec", ["paper:a", "paper:c"])
def test_transition_bound_lies_inside_brute_force_configurations(spec):
    """The bound across the crest against brute-force sampled configurations: random object
    positions in the window (off the bound's grid) and pitches between the slopes under it."""
    import shapely

    from robocage.transition import transition_section

    shape = parse_shape(spec)
    ts = transition_section(shape, _RIDGE, 0.0, (0.9, 1.6), robot_radius=R, robot_height=H,
                            du=0.05, margin=0.008)
    assert ts.section is not None and "transition bound" in ts.approximation
    sec = ts.section.to_shapely()
    g = np.arange(-1.0, 1.0001, 0.02)
    if spec == "paper:c":
        X, Y, Z = np.meshgrid(g * 0.5, g * 0.5, (g + 1.0) * 0.5, indexing="ij")
        pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
        pts = pts[np.linalg.norm(pts - [0, 0, 0.5], axis=1) <= 0.5]
    else:
        X, Y, Z = np.meshgrid(g * 0.5, g * 0.3, (g + 1.0) * 0.2, indexing="ij")
        pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    from scipy.spatial import cKDTree

    inner = sec.buffer(-0.005)
    probe = shapely.get_coordinates(inner.exterior.segmentize(0.01))
    rng = np.random.default_rng(7)
    for u in rng.uniform(0.9, 1.6, 5):  # straddling the crest (up 0.2 rad | top): pitch 0..0.2
        for t in [0.0] if spec == "paper:c" else rng.uniform(0.0, 0.2, 2):
            blocked = _brute_blocked(pts, u, t, 0.5 if spec == "paper:c" else None)
            d, _ = cKDTree(blocked).query(probe)
            # a point of the true blocked set is within a 2 cm cell's half-diagonal of a sample
            assert d.max() < 0.0145, (u, t, d.max())
    # the bound is strictly inside the flat section (the band and the pitch cost something)
    assert sec.area < shape.to_shapely().area
