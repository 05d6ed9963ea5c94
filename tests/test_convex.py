"""The convex-partition method (Ch. VII): exact d⁺ on the oracle cases, invariances, structure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import solver
from solver.convex import ConvexSqueeze
from solver.predicates import build_edge_grid
from solver.triangulate import partition_free_space

ORACLE = Path(__file__).parent / "data" / "oracle"
PLUS = [[-0.2, -1], [0.2, -1], [0.2, -0.2], [1, -0.2], [1, 0.2], [0.2, 0.2], [0.2, 1], [-0.2, 1], [-0.2, 0.2],
        [-1, 0.2], [-1, -0.2], [-0.2, -0.2]]  # fmt: skip


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _case(name: str) -> dict:
    return json.loads((ORACLE / f"{name}.json").read_text())


def _cells_cover_plane(obj: solver.CagingObject) -> None:
    part = partition_free_space(obj)
    area_free_in_frame = (2 * part.half) ** 2 - obj.shapely().area
    tri = part.points[part.triangles]
    a = 0.5 * _cross2(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(a > 0)
    assert a.sum() == pytest.approx(area_free_in_frame, rel=1e-12)
    for c in range(part.n_cells - 4):
        p = part.cell_polygon(c)
        e = np.roll(p, -1, axis=0) - p
        turn = _cross2(e, np.roll(e, -1, axis=0))
        assert np.all(turn >= -1e-12 * obj.scale**2), f"cell {c} is not convex"


@pytest.mark.parametrize("name", ["plus", "key", "flask", "two_squares"])
def test_partition_is_convex_and_exact(name: str) -> None:
    _cells_cover_plane(solver.make_object(_case(name)["object"]["polygons"]))


def test_convex_polygon_has_no_cage() -> None:
    rng = np.random.default_rng(3)
    a = np.sort(rng.uniform(0, 2 * np.pi, 40))
    hull = np.c_[np.cos(a), np.sin(a)]
    res = solver.analyze([hull.tolist()], minimal=False)
    assert len(res.maximal_cages) == 0
    C = rng.uniform(-2, 2, (2000, 2, 2))
    q = res.query(C)
    free = ~q.in_collision
    assert free.sum() > 500
    np.testing.assert_array_equal(q.d_plus[free], q.separation[free])
    assert not q.squeeze_caged.any()


def test_plus_has_two_symmetric_cages() -> None:
    """Fingers in opposite re-entrant corners of a plus: squeezing ends at the corners (distance 0.4·√2)."""
    res = solver.analyze([PLUS], minimal=False)
    cages = res.maximal_cages
    assert len(cages) == 2
    for c in cages:
        assert c.grasp.separation == pytest.approx(0.4 * math.sqrt(2))
        assert c.d_plus > c.grasp.separation
    assert cages[0].d_plus == pytest.approx(cages[1].d_plus)
    # a configuration near the grasp is caged with that cage's d⁺
    g = cages[0].grasp
    u = np.array(g.u) + 0.01 * (np.array(g.u) - np.array(g.v))
    v = np.array(g.v) + 0.01 * (np.array(g.v) - np.array(g.u))
    q = res.query(u[None], v[None])
    assert q.squeeze_caged[0] and q.maximal_cage_id[0] in (0, 1)
    assert q.d_plus[0] == pytest.approx(cages[q.maximal_cage_id[0]].d_plus)


def _transform(P: np.ndarray, angle: float, scale: float, shift: np.ndarray) -> np.ndarray:
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return scale * P @ R.T + shift


@settings(max_examples=25, deadline=None)
@given(
    angle=st.floats(0, 2 * math.pi),
    scale=st.floats(0.01, 100),
    shift=st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    start=st.integers(0, 21),
    reverse=st.booleans(),
)
def test_rigid_motions_scaling_and_vertex_order(angle, scale, shift, start, reverse) -> None:
    case = _case("key")
    poly = np.array(case["object"]["polygons"][0], dtype=float)
    C = np.array(case["configurations"][:60], dtype=float)
    base = solver.analyze([poly.tolist()], minimal=False).query(C)
    shift_a = np.array(shift)
    moved = _transform(poly, angle, scale, shift_a)
    moved = np.roll(moved, -start, axis=0)
    if reverse:
        moved = moved[::-1]
    q = solver.analyze([moved.tolist()], minimal=False).query(
        _transform(C.reshape(-1, 2), angle, scale, shift_a).reshape(C.shape)
    )
    np.testing.assert_array_equal(q.in_collision, base.in_collision)
    ok = ~base.in_collision
    np.testing.assert_allclose(q.d_plus[ok], scale * base.d_plus[ok], rtol=1e-9)
    np.testing.assert_array_equal(q.squeeze_caged[ok], base.squeeze_caged[ok])


def test_polygon_order_does_not_matter() -> None:
    case = _case("two_squares")
    polys = case["object"]["polygons"]
    C = np.array(case["configurations"], dtype=float)
    a = solver.analyze(polys, minimal=False).query(C)
    b = solver.analyze(polys[::-1], minimal=False).query(C)
    np.testing.assert_array_equal(a.d_plus, b.d_plus)


def test_artifact_round_trip_answers_identically() -> None:
    case = _case("flask")
    res = solver.analyze(case["object"]["polygons"], minimal=False)
    C = np.random.default_rng(0).uniform(-1, 4, (5000, 2, 2))
    back = solver.Analysis.from_bytes(res.to_bytes())
    a, b = res.query(C), back.query(C)
    for f in ("separation", "in_collision", "d_plus", "squeeze_caged", "maximal_cage_id"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert [c.to_dict() for c in back.maximal_cages] == [c.to_dict() for c in res.maximal_cages]


def test_locate_agrees_with_cell_polygons() -> None:
    obj = solver.make_object([PLUS])
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    model = ConvexSqueeze.build(obj, grid)
    import shapely

    P = np.random.default_rng(1).uniform(-3, 3, (3000, 2))
    P = P[~shapely.contains_xy(obj.shapely(), P[:, 0], P[:, 1])]
    cells = model.locate(P)
    for c in np.unique(cells):
        poly = shapely.Polygon(model.part.cell_polygon(int(c), far=100.0))
        inside = shapely.intersects_xy(poly.buffer(1e-9), P[cells == c, 0], P[cells == c, 1])
        assert inside.all(), c
