"""The object model: every kind of bad input raises InvalidObjectError naming polygon and vertex."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import InvalidObjectError, LimitExceededError, make_object

SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]


def _err(polygons, **kw) -> InvalidObjectError:
    with pytest.raises(InvalidObjectError) as info:
        make_object(polygons, **kw)
    return info.value


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_coordinates_name_the_vertex(bad: float) -> None:
    e = _err([SQUARE, [[3, 0], [4, 0], [4, bad]]])
    assert (e.polygon, e.vertex) == (1, 2)
    assert "finite" in e.reason


def test_too_few_vertices() -> None:
    e = _err([[[0, 0], [1, 0]]])
    assert e.polygon == 0 and "at least 3" in e.reason
    e = _err([[[0, 0], [1, 0], [1, 0], [0, 0]]])
    assert "fewer than 3 distinct" in e.reason


def test_wrong_types() -> None:
    assert "list" in _err("square").reason
    assert _err([[[0, 0], [1, "a"], [1, 1]]]).vertex == 1
    assert _err([[[0, 0], [1], [1, 1]]]).reason.startswith("a vertex must be a pair")
    assert "at least one polygon" in _err([]).reason


def test_self_intersection_names_both_edges() -> None:
    e = _err([[[0, 0], [1, 1], [1, 0], [0, 1]]])
    assert e.polygon == 0 and "self-intersection" in e.reason
    assert e.vertex in (0, 1, 2, 3)


def test_zero_area_and_spikes() -> None:
    assert "zero area" in _err([[[0, 0], [1, 0], [2, 0]]]).reason
    e = _err([[[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [1, 1], [0, 1]]])
    assert "spike" in e.reason and e.vertex == 4


def test_components_must_be_disjoint() -> None:
    e = _err([SQUARE, [[0.5, 0.5], [2, 0.5], [2, 2]]])
    assert "overlaps" in e.reason
    e = _err([SQUARE, [[1, 0], [2, 0], [2, 1]]])
    assert "touches" in e.reason
    e = _err([[[0, 0], [10, 0], [10, 10], [0, 10]], [[2, 2], [3, 2], [3, 3]]])
    assert "inside polygon 0" in e.reason and "holes" in e.reason and e.polygon == 1


def test_vertex_limit() -> None:
    with pytest.raises(LimitExceededError) as info:
        make_object([SQUARE, SQUARE], max_vertices=7)
    assert info.value.limit == "vertices" and info.value.value == 8 and info.value.maximum == 7


def test_normalization_orients_ccw_and_drops_redundant_vertices() -> None:
    obj = make_object([[[0, 1], [1, 1], [1, 0.5], [1, 0], [1, 0], [0, 0]]])  # CW, a collinear and a repeat
    assert obj.n_vertices == 4
    p = obj.polygons[0]
    area2 = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    assert area2 > 0
    assert obj.canonical_polygons() == [[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]


def test_canonical_form_ignores_orientation_start_and_polygon_order() -> None:
    a = make_object([SQUARE, [[3, 0], [4, 0], [4, 1]]])
    b = make_object([[[4, 1], [4, 0], [3, 0]], SQUARE[2:] + SQUARE[:2]])
    assert a.canonical_polygons() == b.canonical_polygons()


def test_finger_radius_grows_and_merges() -> None:
    obj = make_object([SQUARE, [[1.1, 0], [2, 0], [2, 1], [1.1, 1]]], finger_radius=0.1)
    assert obj.n_polygons == 1
    x0, y0, x1, y1 = obj.bounds
    assert x0 == pytest.approx(-0.1) and x1 == pytest.approx(2.1) and y1 == pytest.approx(1.1)
    assert obj.finger_radius == 0.1


def test_finger_radius_that_closes_a_mouth_makes_a_hole() -> None:
    ring = [[0, 0], [3, 0], [3, 3], [0, 3], [0, 1.6], [2, 1.6], [2, 1.0], [1, 1.0], [1, 1.45], [0, 1.45]]
    assert make_object([ring]).n_holes == 0  # a C-shape whose mouth is 0.15 wide: open for point fingers
    grown = make_object([ring], finger_radius=0.1)  # the mouth closes: the cavity traps a disc finger
    assert grown.n_holes == 1 and grown.holes[0][0].shape[1] == 2


def test_bad_finger_radius() -> None:
    assert "finger_radius" in _err([SQUARE], finger_radius=-1).reason
    assert "finger_radius" in _err([SQUARE], finger_radius=math.nan).reason
