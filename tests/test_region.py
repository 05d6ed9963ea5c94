"""Caging regions of the second finger (solver.region): the raster is the solver's query answer point by point,
the traced polygons are exactly the caged cells, and the exact squeeze region (convex method) agrees with the
raster away from its boundary."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import shapely
from oracle import load_case

import solver
from solver.region import MAX_RESOLUTION, caging_region

FIELDS = [f.name for f in dataclasses.fields(solver.QueryResult)]
# u in the corner of the key's bow: both a squeeze region (outside the corner) and a stretch region (the far
# corner of the bow); u above the key's shaft: a squeeze region below it.
U_BOW = (0.3, 0.3)
U_SHAFT = (1.6, 0.85)


@pytest.fixture(scope="module")
def key() -> solver.Analysis:
    return solver.analyze(load_case("key").polygons)


@pytest.fixture(scope="module")
def key_edges() -> solver.Analysis:
    return solver.analyze(load_case("key").polygons, method="edges")


def test_raster_is_the_query_answer_point_by_point(key: solver.Analysis) -> None:
    r = caging_region(key, U_BOW, resolution=64)
    ny, nx = r.shape
    assert (ny, nx) == r.d_plus.shape and max(ny, nx) == 64
    assert r.squeeze_caged.any() and r.stretch_caged.any() and r.in_collision.any()
    for i in range(ny):  # one query per raster row: a different batching than the region's single call
        v = np.column_stack([r.xs, np.full(nx, r.ys[i])])
        q = key.query(np.broadcast_to(r.u, v.shape), v)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(r, name)[i], getattr(q, name), err_msg=f"{name}, row {i}")
    # and a few single configurations, as a user would ask them
    for i, j in [(0, 0), (ny // 2, nx // 3), (ny - 1, nx - 1)]:
        q = key.query([[r.u, (r.xs[j], r.ys[i])]])
        assert q.d_plus[0] == r.d_plus[i, j] or math.isnan(q.d_plus[0]) and math.isnan(r.d_plus[i, j])


def test_grid_square_cells_centred_on_bounds(key: solver.Analysis) -> None:
    bounds = (-0.5, -0.25, 3.5, 1.75)  # 4 x 2
    r = caging_region(key, U_BOW, resolution=40, bounds=bounds)
    assert r.shape == (20, 40) and r.cell == pytest.approx(0.1)
    np.testing.assert_allclose(np.diff(r.xs), 0.1)
    np.testing.assert_allclose(np.diff(r.ys), 0.1)
    assert r.bounds == pytest.approx(bounds)
    assert r.xs[0] == pytest.approx(-0.45) and r.ys[-1] == pytest.approx(1.7)
    np.testing.assert_array_equal(r.points()[:40, 0], r.xs)
    # the default bounds hold the object with a margin
    d = caging_region(key, U_BOW, resolution=32)
    x0, y0, x1, y1 = key.object.bounds
    assert d.bounds[0] < x0 and d.bounds[1] < y0 and d.bounds[2] > x1 and d.bounds[3] > y1


@pytest.mark.parametrize("u", [U_BOW, U_SHAFT])
def test_traced_polygons_are_exactly_the_caged_cells(key: solver.Analysis, u: tuple[float, float]) -> None:
    r = caging_region(key, u, resolution=80)
    pts = r.points()
    for pieces, mask, cage, value in (
        (r.squeeze, r.squeeze_caged, r.maximal_cage_id, r.d_plus),
        (r.stretch, r.stretch_caged, r.minimal_cage_id, r.d_minus),
    ):
        covered = np.zeros(mask.size, dtype=bool)
        for p in pieces:
            sel = (mask & (cage == p.cage_id) & (value == p.value)).ravel()
            assert sel.any()
            inside = shapely.contains_xy(p.geometry, pts[:, 0], pts[:, 1])
            np.testing.assert_array_equal(inside, sel)
            assert p.area == pytest.approx(sel.sum() * r.cell**2, rel=1e-9)
            assert p.geometry.is_valid
            covered |= sel
        np.testing.assert_array_equal(covered, mask.ravel())  # every caged cell is in one piece
    assert r.squeeze  # both u's have a squeeze region
    if u == U_BOW:
        assert r.stretch and {p.cage_id for p in r.stretch} <= {c.cage_id for c in key.minimal_cages}
        cage = {c.cage_id: c.d_minus for c in key.minimal_cages}
        assert all(p.value == cage[p.cage_id] for p in r.stretch)


@pytest.mark.parametrize("u", [U_BOW, U_SHAFT])
def test_exact_squeeze_region_agrees_with_the_raster(key: solver.Analysis, u: tuple[float, float]) -> None:
    r = caging_region(key, u, resolution=96)
    assert r.exact_squeeze is not None and r.arc_tolerance is not None
    assert r.arc_tolerance == pytest.approx(1e-4 * key.object.scale)
    pts = r.points()
    uu = np.array(u)
    exact = shapely.union_all([p.geometry for p in r.exact_squeeze])
    # the pieces are inscribed in their disks: no vertex farther from u than the piece's d⁺
    for p in r.exact_squeeze:
        for poly in p.polygons():
            ring = np.asarray(poly[0])
            assert np.hypot(*(ring - uu).T).max() <= p.value * (1 + 1e-12)
    # away from the boundary (farther than the arc tolerance plus rounding) the two agree point by point
    far = shapely.distance(exact.boundary, shapely.points(pts)) > 2 * r.arc_tolerance
    inside = shapely.contains_xy(exact, pts[:, 0], pts[:, 1])
    caged = r.squeeze_caged.ravel()
    assert far.sum() > 0.95 * len(pts)
    np.testing.assert_array_equal(inside[far], caged[far])
    # and each exact piece carries the d⁺ and cage of the raster points inside it
    for p in r.exact_squeeze:
        at = shapely.contains_xy(p.geometry, pts[:, 0], pts[:, 1]) & far
        assert at.any()
        assert (r.d_plus.ravel()[at] == p.value).all()
        assert (r.maximal_cage_id.ravel()[at] == p.cage_id).all()
    # the traced raster region approximates the exact one to about a cell along its boundary
    traced = shapely.union_all([p.geometry for p in r.squeeze])
    assert traced.symmetric_difference(exact).area < exact.boundary.length * r.cell


def test_edge_method_same_raster_no_exact_region(key: solver.Analysis, key_edges: solver.Analysis) -> None:
    a = caging_region(key, U_SHAFT, resolution=48)
    b = caging_region(key_edges, U_SHAFT, resolution=48)
    assert b.exact_squeeze is None and b.arc_tolerance is None
    np.testing.assert_array_equal(a.squeeze_caged, b.squeeze_caged)
    np.testing.assert_allclose(a.d_plus, b.d_plus, rtol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(a.stretch_caged, b.stretch_caged)


def test_arc_tolerance_bounds_the_chords(key: solver.Analysis) -> None:
    coarse = caging_region(key, U_SHAFT, resolution=16, arc_tolerance=1e-2)
    fine = caging_region(key, U_SHAFT, resolution=16, arc_tolerance=1e-6)
    assert coarse.exact_squeeze and fine.exact_squeeze
    a = shapely.union_all([p.geometry for p in coarse.exact_squeeze])
    b = shapely.union_all([p.geometry for p in fine.exact_squeeze])
    # both are inscribed: the coarse one lies in the fine one up to the fine one's sagitta
    assert b.buffer(1e-6 + 1e-9).covers(a) and a.hausdorff_distance(b) <= 1e-2 + 1e-9
    assert len(shapely.get_coordinates(b)) > len(shapely.get_coordinates(a))


def test_json_form(key: solver.Analysis) -> None:
    r = caging_region(key, U_BOW, resolution=24)
    doc = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    ny, nx = r.shape
    g = doc["grid"]
    assert (g["nx"], g["ny"]) == (nx, ny) and g["x0"] == r.xs[0] and g["y0"] == r.ys[0]
    raster = doc["raster"]
    assert all(len(col) == nx * ny for col in raster.values())
    assert sum(raster["squeeze_caged"]) == doc["counts"]["squeeze_caged"] == int(r.squeeze_caged.sum())
    k = int(np.flatnonzero(r.in_collision.ravel())[0])
    assert raster["d_plus"][k] is None and raster["maximal_cage_id"][k] is None
    piece = doc["squeeze"][0]
    assert piece["kind"] == "squeeze" and piece["d_plus"] == r.squeeze[0].value
    ring = piece["polygons"][0][0]
    assert ring[0] == ring[-1]
    assert "raster" not in r.to_dict(raster=False)


def test_bad_input(key: solver.Analysis) -> None:
    with pytest.raises(solver.InvalidConfigurationError, match="inside the object"):
        caging_region(key, (0.1, 0.6), resolution=8)  # in the bow's wall
    for bad in (1, MAX_RESOLUTION + 1, 2.5, True):
        with pytest.raises(solver.InvalidConfigurationError, match="resolution"):
            caging_region(key, U_BOW, resolution=bad)  # type: ignore[arg-type]
    for u in ((math.nan, 0.0), (1.0,), "1,2"):
        with pytest.raises(solver.InvalidConfigurationError):
            caging_region(key, u, resolution=8)  # type: ignore[arg-type]
    with pytest.raises(solver.InvalidConfigurationError, match="bounds"):
        caging_region(key, U_BOW, resolution=8, bounds=(1, 0, 0, 1))
