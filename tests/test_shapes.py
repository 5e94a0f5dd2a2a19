"""Shapes: construction, validation, parsing, distances (checked against shapely/brute force)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from robocage.errors import InvalidParameterError, InvalidShapeError, ShapeFileError
from robocage.shapes import (
    Disk,
    Polygon,
    as_pose,
    circle,
    equilateral_triangle,
    paper_object,
    parse_shape,
    polygon,
    rectangle,
    regular_polygon,
    transform_points,
)

L_SHAPE = [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]


def test_rectangle_centred_ccw():
    r = rectangle(1.0, 0.6)
    assert r.area == pytest.approx(0.6)
    assert np.allclose(r.vertices.mean(axis=0), 0.0)
    assert shapely.Polygon(r.vertices).exterior.is_ccw
    assert r.rho == pytest.approx(math.hypot(0.5, 0.3))
    assert r.is_convex


def test_clockwise_input_is_reoriented_and_keeps_its_frame():
    p = polygon(L_SHAPE[::-1])
    assert p.area > 0
    ref = shapely.Polygon(L_SHAPE)
    assert tuple(p.centroid) == pytest.approx(ref.centroid.coords[0])
    assert shapely.Polygon(p.vertices).equals(ref)  # same coordinates, never re-centred
    assert np.allclose(p.centred().vertices.mean(axis=0) * 0 + p.centred().centroid, 0.0)
    assert p.area == pytest.approx(ref.area)
    assert not p.is_convex


def test_closing_and_duplicate_vertices_dropped():
    p = polygon([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]])
    assert len(p.vertices) == 4


@pytest.mark.parametrize("verts, word", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "not simple"),
    ([[0, 0], [1, 0]], "at least 3"),
    ([[0, 0], [1, 0], [2, 0]], "zero area"),
    ([[0, 0], [1, float("nan")], [0, 1]], "NaN"),
    ([[0, 0], [1, float("inf")], [0, 1]], "NaN or infinite"),
    ([1, 2, 3], "shape"),
])
def test_invalid_polygons(verts, word):
    with pytest.raises(InvalidShapeError, match=word):
        polygon(verts)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_invalid_radius(bad):
    with pytest.raises(InvalidShapeError):
        circle(bad)
    with pytest.raises(ValueError):  # typed errors are ValueErrors too
        Disk(bad)


def test_constructors():
    t = equilateral_triangle(1.0)
    assert t.area == pytest.approx(math.sqrt(3) / 4)
    assert np.allclose(np.hypot(*t.vertices.T), 1 / math.sqrt(3))
    h = regular_polygon(6, 1.0)
    assert h.area == pytest.approx(3 * math.sqrt(3) / 2)
    with pytest.raises(InvalidShapeError):
        regular_polygon(2, 1.0)
    with pytest.raises(InvalidShapeError):
        regular_polygon(3.5, 1.0)


def test_paper_objects_and_planar_modes():
    a, b, d = paper_object("a"), paper_object("b"), paper_object("d")
    assert a.area == pytest.approx(0.6) and a.height == 0.4
    assert b.area == pytest.approx(math.sqrt(3) / 4)
    assert isinstance(d, Disk) and d.radius == 1.0 and d.solid == "cylinder"
    band = paper_object("c")
    proj = paper_object("c", mode="projection")
    assert band.radius == pytest.approx(math.sqrt(0.5**2 - 0.22**2))
    assert band.radius == pytest.approx(0.449, abs=5e-4)
    assert proj.radius == 0.5
    assert band.planar_mode == "band" and proj.planar_mode == "projection"
    assert band.solid == "ball"
    with pytest.raises(InvalidShapeError):
        paper_object("e")
    with pytest.raises(InvalidShapeError):
        paper_object("c", mode="sideways")


@pytest.mark.parametrize("spec, area", [
    ("rect:1,0.6", 0.6),
    ("triangle:1", math.sqrt(3) / 4),
    ("regular:4,1", 2.0),
    ("circle:0.5", math.pi * 0.25),
    ("polygon:0,0;2,0;2,1;1,1;1,2;0,2", 3.0),
    ("paper:a", 0.6),
    ("paper:d", math.pi),
])
def test_parse_shape(spec, area):
    assert parse_shape(spec).area == pytest.approx(area)


@pytest.mark.parametrize("spec", ["rect:1", "rect:a,b", "hexagon:1", "", "circle:-1",
                                  "rect:nan,1", "polygon:0,0;1,1;1,0;0,1", "paper:z"])
def test_parse_shape_errors(spec):
    with pytest.raises(InvalidShapeError):
        parse_shape(spec)


def test_shape_files(tmp_path):
    good = tmp_path / "l.json"
    good.write_text(json.dumps({"type": "polygon", "vertices": L_SHAPE}))
    assert parse_shape(str(good)).area == pytest.approx(3.0)
    disk = tmp_path / "c.json"
    disk.write_text(json.dumps({"type": "circle", "radius": 0.3}))
    assert parse_shape(str(disk)).radius == 0.3
    with pytest.raises(ShapeFileError, match="not found"):
        parse_shape(str(tmp_path / "missing.json"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ShapeFileError, match="not valid JSON"):
        parse_shape(str(bad))
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"type": "ellipse"}))
    with pytest.raises(InvalidShapeError, match="unknown shape type"):
        parse_shape(str(wrong))
    with pytest.raises(ShapeFileError):
        parse_shape(str(tmp_path))  # a directory is unreadable as a file
    # OSError subclass for callers that do not know robocage
    with pytest.raises(OSError):
        parse_shape(str(tmp_path / "missing.json"))


def test_json_round_trip():
    p = polygon(L_SHAPE, name="L")
    from robocage.shapes import shape_from_json
    back = shape_from_json(json.loads(json.dumps(p.to_json())))
    assert np.array_equal(back.vertices, p.vertices)  # exact: centred vertices are kept
    d = shape_from_json(paper_object("c").to_json())
    assert d.radius == pytest.approx(paper_object("c").radius) and d.solid == "ball"


def _brute_signed_distance(poly: shapely.Polygon, pts: np.ndarray) -> np.ndarray:
    d = np.array([poly.exterior.distance(shapely.Point(p)) for p in pts])
    inside = np.array([poly.contains(shapely.Point(p)) for p in pts])
    return np.where(inside, -d, d)


def test_signed_distance_matches_shapely_nonconvex():
    p = polygon(L_SHAPE)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-2, 2, size=(300, 2))
    ref = _brute_signed_distance(p.to_shapely(), pts)
    assert np.allclose(p.signed_distance(pts), ref, atol=1e-12)
    q = p.nearest_boundary_point(pts)
    assert np.allclose(np.hypot(*(q - pts).T), np.abs(ref), atol=1e-12)


def test_disk_distance():
    d = Disk(0.5)
    pts = np.array([[0, 0], [1, 0], [0.3, 0.4]])
    assert np.allclose(d.signed_distance(pts), [-0.5, 0.5, 0.0])
    assert np.allclose(np.hypot(*d.nearest_boundary_point(pts).T), 0.5)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), th=st.floats(-7, 7), s=st.floats(0.1, 10))
def test_rigid_motion_and_scaling(x, y, th, s):
    p = polygon(L_SHAPE)
    world = p.to_shapely((x, y, th))
    assert world.area == pytest.approx(p.area, rel=1e-9)
    c = transform_points(p.centroid[None, :], (x, y, th))[0]
    assert world.centroid.distance(shapely.Point(*c)) < 1e-9
    assert p.scaled(s).area == pytest.approx(p.area * s * s, rel=1e-9)
    assert p.scaled(s).rho == pytest.approx(p.rho * s, rel=1e-9)
    pts = np.array([[0.3, -0.2], [2.0, 1.0]])
    w = transform_points(pts, (x, y, th))
    assert np.allclose(np.hypot(*(w - [x, y]).T), np.hypot(*pts.T))


def test_pose_validation():
    with pytest.raises(InvalidParameterError):
        as_pose((0, 0))
    with pytest.raises(InvalidParameterError):
        as_pose((0, float("nan"), 0))


# ------------------------------------------------------------- 0.2: frame, solid keys, bad input


def test_shapely_polygon_input_keeps_its_coordinates():
    sq = shapely.Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    for p in (parse_shape(sq), polygon(sq), Polygon(sq)):
        assert shapely.Polygon(p.vertices).equals(sq)
        assert p.centroid.tolist() == [0.5, 0.5]
        assert p.to_json()["centroid"] == [0.5, 0.5]
    ring = sq.difference(shapely.box(0.4, 0.4, 0.6, 0.6))
    for bad, word in [(ring, "hole"), (shapely.MultiPolygon([sq, shapely.box(2, 2, 3, 3)]),
                                         "MultiPolygon"),
                      (shapely.GeometryCollection([sq]), "GeometryCollection"),
                      (shapely.Polygon(), "empty"), (shapely.Point(0, 0), "Point")]:
        with pytest.raises(InvalidShapeError, match=word):
            parse_shape(bad)


def test_height_and_mass_on_every_shape():
    from robocage.shapes import shape_from_json

    for s in (rectangle(1, 0.6), circle(0.5), paper_object("c"), polygon(L_SHAPE)):
        h = s.with_height(0.7)
        m = s.with_mass(2.5)
        assert h.height == 0.7 and h.mass is None and m.mass == 2.5 and m.height == s.height
        back = shape_from_json(json.loads(json.dumps(m.to_json())))
        assert back.mass == 2.5 and back.height == s.height and back.solid == s.solid
    assert rectangle(1, 0.6, mass=3.0).mass == 3.0 and circle(1.0, height=0.2).height == 0.2
    with pytest.raises(InvalidShapeError, match="mass"):
        rectangle(1, 0.6).with_mass(-1.0)
    with pytest.raises(InvalidShapeError, match="height"):
        rectangle(1, 0.6).with_height(float("nan"))


@pytest.mark.parametrize("doc, word", [
    ({"type": "polygon", "vertices": L_SHAPE, "height": "tall"}, "height must be a number"),
    ({"type": "polygon", "vertices": L_SHAPE, "mass": [1]}, "mass must be a number"),
    ({"type": "polygon", "vertices": L_SHAPE, "solid": "jelly"}, "unknown solid"),
    ({"type": "circle", "radius": 1.0, "solid": "prism!"}, "unknown solid"),
    ({"type": "circle", "radius": 1.0, "solid": "mesh"}, "cylinder or ball"),
    ({"type": "polygon", "vertices": L_SHAPE, "planar_mode": "sideways"}, "planar mode"),
    ({"type": "polygon", "vertices": L_SHAPE, "hieght": 0.3}, "unknown key"),
    ({"type": "circle", "radius": 10**400}, "must be"),
    ({"type": "circle", "radius": 1.0, "center": "middle"}, "center"),
    ({"type": "polygon", "vertices": [[0, 0], [1e300, 0], [0, 1]]}, "limit"),
])
def test_bad_shape_json_is_one_typed_line(doc, word):
    from robocage.errors import InvalidInputError
    from robocage.shapes import shape_from_json

    with pytest.raises(InvalidInputError, match=word) as exc:
        shape_from_json(doc)
    assert "\n" not in str(exc.value) and len(str(exc.value)) < 300


@pytest.mark.parametrize("spec", ["rect:1e300,1", "rect:1e150,1e150", "circle:1e300",
                                  "triangle:2e6", "regular:1000000000,1"])
def test_huge_shapes_are_limit_errors(spec):
    from robocage.errors import LimitExceededError

    with pytest.raises(LimitExceededError, match="limit"):
        parse_shape(spec)


def test_api_constructors_raise_typed_errors():
    from robocage.errors import LimitExceededError

    with pytest.raises(LimitExceededError):
        rectangle(1e300, 1e300)
    with pytest.raises(InvalidShapeError):
        rectangle("wide", 1.0)


def test_hostile_shape_files(tmp_path):
    import os
    import subprocess
    import sys

    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ShapeFileError, match="nested too deeply"):
        parse_shape(str(deep))
    binary = tmp_path / "bin.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ShapeFileError, match="UTF-8"):
        parse_shape(str(binary))
    if os.path.exists("/dev/zero"):
        # a device never ends: refused at once (in a subprocess with a timeout, so a
        # regression cannot hang the test run)
        code = ("from robocage.shapes import parse_shape\n"
                "try:\n    parse_shape('/dev/zero')\n"
                "except Exception as e:\n    print(type(e).__name__, e)\n")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=60, env={**os.environ})
        assert out.stdout.startswith("ShapeFileError") and "not a regular file" in out.stdout


@settings(max_examples=150, deadline=None, derandomize=True)
@given(text=st.one_of(
    st.text(max_size=40),
    st.from_regex(r"(rect|circle|triangle|regular|polygon|paper):[-0-9e.,;a-z ]{0,30}",
                  fullmatch=True)))
def test_parse_shape_fuzz_gives_a_shape_or_a_typed_error(text):
    from robocage.errors import RobocageError

    try:
        s = parse_shape(text)
    except RobocageError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg
    else:
        assert s.area > 0 and math.isfinite(s.area)


def test_shape_is_a_result_value(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from robocage._json import SCHEMA_VERSION
    from robocage.errors import OutputError
    from robocage.shapes import shape_from_json

    p = polygon(L_SHAPE, name="L")
    js = p.to_json()
    assert js["schema_version"] == SCHEMA_VERSION and js["centroid"] == list(p.centroid)
    out = p.save(tmp_path / "l.json")
    back = shape_from_json(json.loads(out.read_text()))
    assert np.array_equal(back.vertices, p.vertices)
    ax = p.plot(robot_radius=0.15)
    assert ax.get_xlabel() == "x (m)" and "planar mode: footprint" in ax.get_title()
    assert p.save(tmp_path / "l.png").stat().st_size > 5000
    with pytest.raises(OutputError):
        p.save(tmp_path / "l.txt")
    matplotlib.pyplot.close("all")
