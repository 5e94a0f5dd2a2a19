"""Quasi-static tipping: analytic boxes on a slope, rigid-motion invariance, meshes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from robocage.errors import InvalidParameterError
from robocage.shapes import from_mesh, paper_object, rectangle
from robocage.tipping import predict_tipping


@pytest.mark.parametrize("w,H", [(0.4, 2.0), (1.0, 0.4), (0.3, 0.9)])
def test_box_critical_slope_is_the_moment_balance(w, H):
    p = predict_tipping(rectangle(w, w).with_height(H), robot_height=0.28, slope=0.2)
    mid = 0.5 * min(0.28, H)
    # the centre of mass is w/2 from the edge and H/2 high; push at the band's middle
    assert p.critical_slope == pytest.approx(math.atan2(0.5 * w, abs(0.5 * H - mid)))
    top, zc, d = min(0.28, H), 0.5 * H, 0.5 * w
    uphill = math.atan2(d, top - zc) if top > zc else math.pi / 2  # pushed at the top
    downhill = math.atan2(d, zc)  # held back at the ground
    assert p.critical_slope_worst == pytest.approx(min(uphill, downhill))
    assert p.verdict == ("tips" if p.critical_slope <= 0.2 else
                         "may tip" if p.critical_slope_worst <= 0.2 or p.critical_slope < 0.3
                         else "stable")


def test_the_dynamic_margin_matches_the_simulated_boxes():
    # bench_tipping: the 1.6 m box (critical 0.29 rad) tipped in MuJoCo, the 1.2 m one not
    assert predict_tipping(rectangle(0.4, 0.4).with_height(1.6)).verdict == "may tip"
    assert predict_tipping(rectangle(0.4, 0.4).with_height(1.2)).verdict == "stable"
    assert predict_tipping(rectangle(0.4, 0.4).with_height(1.6), dynamic_margin=1.0).verdict \
        == "stable"


def test_the_paper_box_is_stable_and_a_column_tips():
    assert predict_tipping(rectangle(1.0, 0.6).with_height(0.4)).verdict == "stable"
    assert predict_tipping(rectangle(0.2, 0.2).with_height(3.0)).verdict == "tips"
    assert predict_tipping(paper_object("c")).verdict == "rolls"


def test_mesh_prediction_matches_the_prism_it_is():
    box = trimesh.creation.box((0.4, 0.4, 2.0)).apply_translation([0.7, -0.3, 1.0])
    m = predict_tipping(from_mesh(box), slope=0.2)
    p = predict_tipping(rectangle(0.4, 0.4).with_height(2.0), slope=0.2)
    assert m.critical_slope == pytest.approx(p.critical_slope, rel=1e-6)
    assert m.critical_slope_worst == pytest.approx(p.critical_slope_worst, rel=1e-6)
    assert np.allclose(m.center_of_mass, (0.7, -0.3, 1.0), atol=1e-9)


def test_worst_direction_is_the_narrow_side():
    s = rectangle(1.0, 0.2).with_height(1.0)
    along = predict_tipping(s, direction=(1.0, 0.0))
    worst = predict_tipping(s, direction=None)
    assert worst.support_distance == pytest.approx(0.1, rel=1e-6)
    assert along.support_distance == pytest.approx(0.5, rel=1e-6)
    assert worst.critical_slope < along.critical_slope


def test_bad_input_is_typed():
    with pytest.raises(InvalidParameterError):
        predict_tipping(rectangle(1, 1).with_height(1), slope=2.0)
    with pytest.raises(InvalidParameterError):
        predict_tipping(rectangle(1, 1).with_height(1), direction=(0, 0))
