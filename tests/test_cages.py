"""The columnar cage table (solver.cages): rows, views, filters, ranking, artifacts, and agreement of methods.

A table's columns are the cages; everything a caller does with many cages (slices, filters, serialisation,
loading an artifact) must stay columnar: loading an artifact creates the same number of Python objects
whatever the number of cages.
"""

from __future__ import annotations

import gc
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapes import SHAPES, random_object, rotate, spiky_star

import solver
from solver.cages import CageTable, MaximalCage, MinimalCage, index_dtype, ragged_take, tie_ranks


def _table(m: int = 7, dim: int = 2, kind: str = "maximal", seed: int = 0) -> CageTable:
    """A synthetic table: cage i has i % 3 + 1 pieces, margins decreasing."""
    rng = np.random.default_rng(seed)
    sizes = np.arange(m) % 3 + 1
    off = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    u, v = rng.normal(size=(m, dim)), rng.normal(size=(m, dim))
    sep = np.linalg.norm(u - v, axis=1)
    margin = np.linspace(1.0, 0.1, m)
    crit = sep + margin if kind == "maximal" else sep - margin
    pieces = np.arange(2 * off[-1], dtype=np.int16).reshape(-1, 2)
    return CageTable(kind, crit, u, v, sep, margin, off, pieces)  # type: ignore[arg-type]


def _assert_same(a: CageTable, b: CageTable, pieces: bool = True) -> None:
    assert a.kind == b.kind and len(a) == len(b)
    np.testing.assert_array_equal(a.cage_id, b.cage_id)
    for name in ("critical", "grasp_u", "grasp_v", "separation", "margin"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if pieces:
        np.testing.assert_array_equal(a.piece_offsets, b.piece_offsets)
        np.testing.assert_array_equal(a.pieces, b.pieces)


def test_rows_views_and_ids() -> None:
    t = _table()
    assert len(t) == 7 and t.dim == 2 and t.critical_name == "d_plus" and t.d_plus is t.critical
    with pytest.raises(AttributeError):
        _ = t.d_minus
    row = t[4]
    assert isinstance(row, MaximalCage) and row.cage_id == 4 and row.d_plus == t.critical[4]
    assert row.grasp.u == tuple(t.grasp_u[4]) and row.grasp.separation == t.separation[4]
    assert row.margin == pytest.approx(t.margin[4]) and row.to_dict()["margin"] == row.margin
    np.testing.assert_array_equal(row.pieces, t.pieces_of(4))
    assert t[-1].cage_id == 6 and len(t.pieces_of(2)) == 3
    with pytest.raises(IndexError):
        t[7]
    view = t[2:5]
    assert len(view) == 3 and view.cage_id.tolist() == [2, 3, 4] and view.piece_offsets[0] == 0
    assert np.shares_memory(view.critical, t.critical) and np.shares_memory(view.pieces, t.pieces)
    np.testing.assert_array_equal(view.pieces_of(1), t.pieces_of(3))
    assert [c.cage_id for c in view] == [2, 3, 4] and [c.cage_id for c in t[5:]] == [5, 6]
    assert len(t[5:2]) == 0 and len(t[:0].pieces) == 0
    picked = t[np.array([5, 1, 3])]
    assert picked.cage_id.tolist() == [5, 1, 3]
    for k, i in enumerate([5, 1, 3]):
        np.testing.assert_array_equal(picked.pieces_of(k), t.pieces_of(i))
        assert picked[k].cage_id == i and picked[k].d_plus == t.critical[i]
    assert t[::3].cage_id.tolist() == [0, 3, 6] and t.take(np.array([-1])).cage_id.tolist() == [6]


def test_filter_and_take_by_mask() -> None:
    t = _table(10)
    strong = t.filter(min_margin=0.5)
    assert strong.cage_id.tolist() == np.flatnonzero(t.margin >= 0.5).tolist()
    assert np.shares_memory(strong.critical, t.critical)  # a prefix stays a view
    assert t.filter(None) is t and len(t.filter(5.0)) == 0
    mask = np.arange(10) % 2 == 1
    odd = t[mask]
    assert odd.cage_id.tolist() == [1, 3, 5, 7, 9] and odd[2].cage_id == 5
    assert odd.filter(0.6).cage_id.tolist() == [1, 3]  # ids survive a second filter
    with pytest.raises(IndexError):
        t.take(np.ones(3, dtype=bool))


def test_dimension_agnostic_minimal_table() -> None:
    t = _table(5, dim=3, kind="minimal")
    assert t.dim == 3 and t.critical_name == "d_minus"
    row = t[1]
    assert isinstance(row, MinimalCage) and len(row.grasp.u) == 3 and row.margin == pytest.approx(t.margin[1])
    back = CageTable.from_arrays("x_", t[1:4].to_arrays("x_"), "minimal")
    _assert_same(back, t[1:4])
    empty = CageTable.empty("minimal", dim=3)
    assert len(empty) == 0 and empty.grasp_u.shape == (0, 3) and list(empty) == []


def test_helpers() -> None:
    assert [index_dtype(b) for b in (1, 128, 129, 32768, 32769, 2**31 + 1)] == [
        np.int8, np.int8, np.int16, np.int16, np.int32, np.int64,
    ]  # fmt: skip
    off = np.array([0, 2, 2, 5])
    new, idx = ragged_take(off, np.array([2, 0, 1]))
    assert new.tolist() == [0, 3, 5, 5] and idx.tolist() == [2, 3, 4, 0, 1]
    x = np.array([3.0, 1.0, 1.0 + 1e-13, 2.0, 1.0 + 2e-13, 5.0])
    assert tie_ranks(x, 1e-12).tolist() == [2, 0, 0, 1, 0, 3]  # chained within eps: one class
    assert tie_ranks(x * 1e6, 1e-6).tolist() == tie_ranks(x, 1e-12).tolist()


def test_tables_of_an_analysis() -> None:
    res = solver.analyze(SHAPES["c_ring"]())
    for t in (res.maximal_cages, res.minimal_cages):
        if len(t) == 0:
            continue
        sign = 1.0 if t.kind == "maximal" else -1.0
        np.testing.assert_array_equal(t.margin, sign * (t.critical - t.separation))
        assert np.all(t.margin > res.object.tol)
        assert np.all(np.diff(t.margin) <= res.object.tol)  # strongest first, up to ties
        np.testing.assert_allclose(np.linalg.norm(t.grasp_u - t.grasp_v, axis=1), t.separation, atol=1e-9)
        assert t.pieces.dtype == index_dtype(int(t.pieces.max()) + 1) or t.pieces.dtype.itemsize <= 2


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_ranking_is_scale_and_translation_invariant(scale: float) -> None:
    base = solver.analyze([spiky_star(60)], minimal=False).maximal_cages
    moved = solver.analyze([(np.asarray(spiky_star(60)) * scale + 7 * scale).tolist()], minimal=False).maximal_cages
    assert len(base) == len(moved) == 30 * 27 // 2
    np.testing.assert_allclose(moved.critical, base.critical * scale, rtol=1e-9)
    np.testing.assert_allclose(moved.grasp_u, base.grasp_u * scale + 7 * scale, rtol=1e-9, atol=1e-9 * scale)


def _agree_tables(polygons: list) -> None:
    """The two squeeze methods' tables agree row by row in all but their pieces (grasps are canonical: where
    the least separation is reached by a family of configurations, both report the same end of it)."""
    a = solver.analyze(polygons, minimal=False).maximal_cages
    b = solver.analyze(polygons, method="edges", minimal=False).maximal_cages
    assert len(a) == len(b)
    scale = float(np.ptp(np.concatenate([np.asarray(p, dtype=float) for p in polygons]), axis=0).max())
    for name in ("critical", "separation", "margin", "grasp_u", "grasp_v"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-9, atol=1e-12 * scale, err_msg=name)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_methods_agree_on_designed_shapes(name: str) -> None:
    for angle in (0.0, 0.3, np.pi / 2):
        _agree_tables(rotate(SHAPES[name](), angle))


@pytest.mark.parametrize("seed", range(12))
def test_methods_agree_on_random_objects(seed: int) -> None:
    _agree_tables(random_object(seed))


@pytest.mark.parametrize("n", [40, 160])
def test_methods_agree_on_the_cage_rich_family(n: int) -> None:
    """The cage-rich stars: every tie of margin is broken the same way (by the grasps)."""
    a = solver.analyze([spiky_star(n)], minimal=False).maximal_cages
    b = solver.analyze([spiky_star(n)], method="edges", minimal=False).maximal_cages
    assert len(a) == len(b) == (n // 2) * (n // 2 - 3) // 2
    for name in ("critical", "separation", "margin", "grasp_u", "grasp_v"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12, atol=1e-14, err_msg=name)
    assert a.pieces.dtype == np.int16 if n > 100 else np.int8


def _objects_made_by_loading(blob: bytes) -> int:
    gc.collect()
    gc.disable()
    try:
        before = sys.getallocatedblocks()
        loaded = solver.Analysis.from_bytes(blob)
        made = sys.getallocatedblocks() - before
    finally:
        gc.enable()
    assert len(loaded.maximal_cages) >= 0
    return made


def test_artifact_round_trip_is_columnar_and_constant_in_objects() -> None:
    res = solver.analyze([spiky_star(40)])
    blob = res.to_bytes()
    back = solver.Analysis.from_bytes(blob)
    _assert_same(back.maximal_cages, res.maximal_cages)
    _assert_same(back.minimal_cages, res.minimal_cages)
    assert not back.maximal_cages.critical.flags.owndata  # a view of the artifact, not a copy
    origin = np.zeros((1, 2, 2))
    np.testing.assert_array_equal(back.query(origin).maximal_cage_id, res.query(origin).maximal_cage_id)

    # the same object with a table 3,000 times larger: loading makes as many Python objects
    t = res.maximal_cages
    reps = 3000
    big = CageTable(
        "maximal",
        np.tile(t.critical, reps),
        np.tile(t.grasp_u, (reps, 1)),
        np.tile(t.grasp_v, (reps, 1)),
        np.tile(t.separation, reps),
        np.tile(t.margin, reps),
        np.r_[0, np.cumsum(np.tile(np.diff(t.piece_offsets), reps))],
        np.tile(t.pieces, (reps, 1)),
    )
    res.squeeze.cages = big  # type: ignore[union-attr]
    big_blob = res.to_bytes()
    assert len(solver.Analysis.from_bytes(big_blob).maximal_cages) == 170 * reps
    small, large = _objects_made_by_loading(blob), _objects_made_by_loading(big_blob)
    assert abs(large - small) <= 16, (small, large)
    assert small < 2000


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_packed_sort_keys_keep_the_order(seed: int) -> None:
    """Merging lexsort keys into fewer int64 keys orders the rows exactly as the keys themselves."""
    from solver.cages import _packed

    rng = np.random.default_rng(seed)
    m = int(rng.integers(0, 300))
    keys = [rng.integers(0, int(rng.choice([1, 2, 7, 2**20, 2**40])), m) for _ in range(int(rng.integers(1, 7)))]
    np.testing.assert_array_equal(np.lexsort(_packed(keys)), np.lexsort(keys))


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_lexsort_by_uint64_sorts_matches_numpy(seed: int) -> None:
    """The cage ranking's multi-key sort is np.lexsort's order exactly, ties (by row index) included."""
    from solver.cages import _lexsort

    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 3000))
    keys = [rng.integers(0, 2 ** int(rng.integers(0, 45)), n) for _ in range(int(rng.integers(1, 6)))]
    np.testing.assert_array_equal(_lexsort(keys), np.lexsort(keys))
