"""Worlds: files, schema, geometry checks, scattered starts, terrain, CLI and top view."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from _world_text import MINIMAL_WORLD
from robocage import schema
from robocage.cli import main
from robocage.errors import InvalidInputError, WorldError
from robocage.shapes import rectangle
from robocage.world import World, load_world, parse_world, world_from_json, world_names

PACKAGED = ("paper-ridge", "corridor-turn", "doorway", "cluttered")

MINIMAL = MINIMAL_WORLD


def test_packaged_worlds_are_listed_and_load():
    assert set(PACKAGED) <= set(world_names())
    for name in PACKAGED:
        w = load_world(name)
        assert w.name == name
        schema.validate(w.to_json(), "world")


@pytest.mark.parametrize("name", PACKAGED)
def test_round_trip_json(name, tmp_path):
    w = load_world(name)
    again = World.from_json(json.loads(json.dumps(w.to_json())))
    assert again == w
    p = tmp_path / f"{name}.json"
    w.save(p)
    assert load_world(str(p)) == w


def test_toml_file_of_ones_own(tmp_path):
    p = tmp_path / "tiny.toml"
    p.write_text(MINIMAL)
    w = load_world(str(p))
    assert w.name == "tiny" and len(w.walls) == 1 and w.given_starts.shape == (4, 2)
    assert w.in_goal((5.0, 0.0)) and not w.in_goal((0.0, 0.0))


BAD = [
    ("missing floor", MINIMAL.replace("[floor]\nbounds = [-2.0, -2.0, 6.0, 2.0]\n", ""), "floor"),
    ("unknown key", MINIMAL.replace('name = "tiny"', 'name = "tiny"\ncolour = "red"'), "colour"),
    ("negative height", MINIMAL.replace("height = 0.5", "height = -0.5"), "height"),
    ("bow tie wall", MINIMAL.replace("[[2.0, -2.0], [2.2, -2.0], [2.2, -0.8], [2.0, -0.8]]",
                                     "[[2.0, -2.0], [2.2, -0.8], [2.2, -2.0], [2.0, -0.8]]"),
     "simple polygon"),
    ("start in a wall", MINIMAL.replace("object_pose = [0.0, 0.0, 0.0]", "object_pose = [2.1, -1.5, 0.0]"),
     "inside a wall"),
    ("goal off the floor", MINIMAL.replace("box = [4.0, -1.0, 5.5, 1.0]", "box = [8.0, -1.0, 9.5, 1.0]"),
     "goal"),
    ("inverted bounds", MINIMAL.replace("bounds = [-2.0, -2.0, 6.0, 2.0]", "bounds = [6.0, -2.0, -2.0, 2.0]"),
     "xmin < xmax"),
    ("not toml", "name = [", "TOML"),
    ("both start kinds", MINIMAL + "[robot_starts.scatter]\nseed = 1\n", "robot_starts"),
    ("ridge with two slopes", MINIMAL + '[[terrain]]\nkind = "ridge"\nfoot = [0, 0]\nslope = 0.2\n'
     'down_slope = 0.1\nheight = 0.2\n', "ramp"),
    ("slope too steep", MINIMAL + '[[terrain]]\nkind = "ramp"\nfoot = [0, 0]\nslope = 2.0\nheight = 0.2\n',
     "slope"),
]


@pytest.mark.parametrize("label,text,word", BAD, ids=[b[0] for b in BAD])
def test_bad_worlds_are_one_line_world_errors(label, text, word):
    with pytest.raises(WorldError) as info:
        parse_world(text, "bad.toml")
    msg = str(info.value)
    assert "\n" not in msg and word in msg, msg
    assert isinstance(info.value, InvalidInputError) and isinstance(info.value, ValueError)


def test_unknown_world_name():
    with pytest.raises(WorldError, match="unknown world"):
        load_world("no-such-world")


def test_scattered_starts_are_deterministic_and_keep_their_distances():
    w = load_world("cluttered")
    box = rectangle(1.0, 0.6)
    r = 0.15
    a = w.robot_starts(5, box, r)
    b = w.robot_starts(5, box, r)
    assert np.array_equal(a, b)
    sc = w.scatter
    obj = box.to_shapely(w.object_pose)
    for i, p in enumerate(a):
        pt = shapely.Point(p)
        assert obj.distance(pt) - r >= sc["min_distance"] - 1e-12
        assert w.blocked.distance(pt) >= r
        x0, y0, x1, y1 = sc["region"]
        assert x0 <= p[0] <= x1 and y0 <= p[1] <= y1
        for q in a[i + 1:]:
            assert math.dist(p, q) >= 2 * r + sc["min_separation"] - 1e-12
    doc = w.to_json()
    doc["robot_starts"]["scatter"]["seed"] = 99
    other = world_from_json(doc)
    assert not np.array_equal(other.robot_starts(5, box, r), a)


def test_given_starts_are_checked():
    w = parse_world(MINIMAL)
    with pytest.raises(WorldError, match="4 robot starts given"):
        w.robot_starts(5, rectangle(1.0, 0.6), 0.15)
    close = parse_world(MINIMAL.replace("[-1.5, -1.5]", "[-1.4, 1.5]"))
    with pytest.raises(WorldError, match="overlap"):
        close.robot_starts(4, rectangle(1.0, 0.6), 0.15)


def test_ridge_terrain_heights_and_patches():
    w = load_world("paper-ridge")
    (f,) = w.terrain
    run = 0.25 / math.tan(0.2)
    x0 = f.foot[0]
    pts = np.array([[x0 - 0.5, 0], [x0, 0], [x0 + run / 2, 0], [x0 + run + 0.3, 0],
                    [x0 + run + 0.6 + run / 2, 0], [x0 + 2 * run + 0.6 + 1, 0], [x0 + run / 2, 6.0]])
    z = w.terrain_height(pts)
    assert np.allclose(z, [0, 0, 0.125, 0.25, 0.125, 0, 0], atol=1e-12)
    parts = [(p.part, p.slope) for p in w.terrain_patches()]
    assert parts == [("up", 0.2), ("top", 0.0), ("down", -0.2)]
    # the patches tile the feature: total area = length x width
    area = sum(shapely.Polygon(p.polygon).area for p in w.terrain_patches())
    assert area == pytest.approx(f.length * f.width)


def test_cli_world_list_and_show(capsys, tmp_path):
    assert main(["world", "list"]) == 0
    out = capsys.readouterr().out
    assert all(n in out for n in PACKAGED)
    png = tmp_path / "w.png"
    assert main(["world", "show", "doorway", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    capsys.readouterr()
    assert main(["world", "show", "corridor-turn", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    schema.validate(doc, "world")


def test_cli_world_show_bad_file_is_one_line(capsys, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(MINIMAL.replace("height = 0.5", "height = 0"))
    assert main(["world", "show", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "height" in err


def test_world_plot_returns_a_figure():
    fig = load_world("paper-ridge").plot(robot_starts=[[0.0, 2.0]], shape=rectangle(1.0, 0.6))
    assert fig.axes
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_world_package_never_imports_sim_or_plotting():
    import subprocess
    import sys

    code = ("import sys\n"
            "from robocage.world import load_world\n"
            "from robocage.world.route import formation_footprint, plan_route\n"
            "from robocage.world import gather, certificate, task\n"
            "from robocage.shapes import rectangle\n"
            "w = load_world('doorway')\n"
            "fp = formation_footprint(rectangle(1.0, 0.6), [[0.7, 0], [-0.7, 0], [0, 0.5], [0, -0.5]],"
            " 0.15, 0.02)\n"
            "plan_route(w, fp, headings=8)\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'mujoco', 'dask') "
            "or m.startswith(('robocage.sim', 'robocage.viz', 'robocage.experiments'))]\n"
            "print(','.join(sorted(bad)))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "", res.stdout
