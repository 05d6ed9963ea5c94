"""The edge-pair squeeze method (thesis Ch. IV–V, solver.squeeze): exact d⁺, cages, invariances, round trip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import solver
from solver.convex import ConvexSqueeze
from solver.predicates import EdgeGrid, build_edge_grid, strictly_inside
from solver.squeeze import TILE, EdgePairSqueeze, n_piece_ids, piece_edges, piece_index
from tests import shapes as S

ORACLE = Path(__file__).parent / "data" / "oracle"
CASES = sorted(p.stem for p in ORACLE.glob("*.json") if not p.stem.startswith("_"))
MODES = ("basic", "complete")
U_POCKET = [[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]]


def _build(polygons, transitions: str = "basic") -> tuple[solver.CagingObject, EdgeGrid, EdgePairSqueeze]:
    obj = solver.make_object(polygons)
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    model = EdgePairSqueeze.build(obj, grid, None, transitions=transitions)  # type: ignore[arg-type]
    assert model.stats["unreachable_pieces"] == 0
    return obj, grid, model


def _free_configs(obj: solver.CagingObject, grid: EdgeGrid, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random configurations not in collision: free points around the object, boundary points and vertices."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = obj.bounds
    pad = 0.3 * max(x1 - x0, y1 - y0)
    P = rng.uniform([x0 - pad, y0 - pad], [x1 + pad, y1 + pad], (3 * m, 2))
    P = P[~strictly_inside(grid, P)]
    e = rng.integers(0, obj.n_vertices, m)
    B = obj.vertices[e] + rng.uniform(0, 1, (m, 1)) * (obj.vertices[obj.nxt[e]] - obj.vertices[e])
    pts = np.concatenate([P, B, obj.vertices])
    return pts[rng.integers(0, len(pts), m)], pts[rng.integers(0, len(pts), m)]


def _query(polygons, U: np.ndarray, V: np.ndarray, transitions: str = "basic") -> tuple[np.ndarray, np.ndarray]:
    _, grid, model = _build(polygons, transitions)
    return model.query(grid, U, V)


# ------------------------------------------------------------------------------------------- basics
@pytest.mark.parametrize("n", [1, 63, 64, 65, 300])
def test_piece_index_round_trip(n: int) -> None:
    i, j = np.triu_indices(n)
    p = piece_index(j, i)
    assert len(np.unique(p)) == len(p) and p.min() >= 0 and p.max() < n_piece_ids(n)
    np.testing.assert_array_equal(p, piece_index(i, j))
    np.testing.assert_array_equal(piece_edges(p), np.stack([i, j], axis=1))
    assert n_piece_ids(n) <= n * (n + 1) // 2 + 2 * n * TILE + TILE * TILE


@pytest.mark.parametrize("transitions", MODES)
def test_convex_polygon_has_no_cage(transitions: str) -> None:
    rng = np.random.default_rng(3)
    a = np.sort(rng.uniform(0, 2 * np.pi, 40))
    obj, grid, model = _build([np.c_[np.cos(a), np.sin(a)].tolist()], transitions)
    assert len(model.cages) == 0
    assert len(model.cell) == 0
    U, V = _free_configs(obj, grid, 3000, 0)
    d, cage = model.query(grid, U, V)
    np.testing.assert_array_equal(d, np.hypot(*(U - V).T))
    assert np.all(cage == -1)


@pytest.mark.parametrize("transitions", MODES)
def test_u_pocket_analytic(transitions: str) -> None:
    """A finger in the U's pocket and one below its base: the outside finger must round a bottom corner,
    (3, 0), while the inside one is at best at the pocket corner (2, 1): d⁺ = √2; the grasp is across the base."""
    _, grid, model = _build([U_POCKET], transitions)
    assert len(model.cages) == 1
    cage = model.cages[0]
    assert cage.d_plus == pytest.approx(math.sqrt(2), rel=1e-12)
    assert cage.grasp.separation == pytest.approx(1.0, rel=1e-12)
    assert cage.grasp.u[1] == pytest.approx(0.0, abs=1e-12) and cage.grasp.v[1] == pytest.approx(1.0, abs=1e-12)
    U = np.array([[1.5, 1.2], [1.5, 1.3], [1.2, 1.0], [1.5, 3.5]])
    V = np.array([[1.5, -0.2], [1.6, -0.05], [1.8, 0.0], [1.5, -0.2]])
    d, cid = model.query(grid, U, V)
    w = np.hypot(*(U - V).T)
    np.testing.assert_allclose(d[:2], math.sqrt(2), rtol=1e-12)
    assert d[2] == pytest.approx(math.sqrt(2), rel=1e-12)
    assert d[3] == w[3] and cid[3] == -1  # separation above √2: not caged
    assert list(cid[:3]) == [0, 0, 0]


@pytest.mark.parametrize("transitions", MODES)
@pytest.mark.parametrize("probe", [p for p in S.PROBES if p.d_plus is not None], ids=lambda p: p.shape)
def test_analytic_probes(probe: S.Probe, transitions: str) -> None:
    d, cid = _query(S.SHAPES[probe.shape](), np.array([probe.u]), np.array([probe.v]), transitions)
    assert d[0] == pytest.approx(probe.d_plus, rel=1e-9), probe.why
    assert (cid[0] >= 0) == (probe.d_plus > math.dist(probe.u, probe.v))


def test_dumbbell_cage() -> None:
    """Fingers above and below the bar of the dumbbell pass around a unit block at separation 1."""
    _, grid, model = _build(S.dumbbell(0.2))
    caged = [c for c in model.cages if c.d_plus == pytest.approx(1.0, rel=1e-12)]
    assert len(caged) == 1
    assert caged[0].grasp.separation == pytest.approx(0.2, rel=1e-12)
    U = np.array([[1.5, 0.6], [1.1, 0.61], [1.9, 0.9]])
    V = np.array([[1.5, 0.4], [1.7, 0.39], [1.4, 0.1]])
    d, cid = model.query(grid, U, V)
    np.testing.assert_allclose(d, 1.0, rtol=1e-12)
    assert np.all(cid == caged[0].cage_id)


def test_visible_and_degenerate_configurations() -> None:
    obj, grid, model = _build([U_POCKET])
    U = np.array([[1.5, 2.0], [2.0, 2.0], [1.5, 1.0], [0.0, 0.0], [-1.0, 1.0]])
    V = np.array([[1.5, 2.0], [1.0, 2.0], [1.5, 3.0], [3.0, 0.0], [-1.0, 2.0]])
    d, cid = model.query(grid, U, V)
    # coincident; across the pocket wall to wall; up the pocket; along the base edge; outside
    np.testing.assert_array_equal(d, np.hypot(*(U - V).T))
    assert np.all(cid == -1)


# ----------------------------------------------------------------------------- exactness references
@pytest.mark.parametrize("name", CASES)
def test_oracle_d_plus_exact(name: str) -> None:
    """Both transition sets reproduce the oracle's exact (convex-cell) d⁺ to 1e-9 relative."""
    case = json.loads((ORACLE / f"{name}.json").read_text())
    C = np.array(case["configurations"], dtype=float)
    ref = np.array([np.nan if r["d_plus_exact"] is None else r["d_plus_exact"] for r in case["answers"]["results"]])
    ok = np.isfinite(ref)
    assert ok.sum() >= 150
    for transitions in MODES:
        d, cid = _query(case["object"]["polygons"], C[ok, 0], C[ok, 1], transitions)
        np.testing.assert_allclose(d, ref[ok], rtol=1e-9, atol=1e-12)
        w = np.hypot(*(C[ok, 0] - C[ok, 1]).T)
        np.testing.assert_array_equal(cid >= 0, d > w)


def _rectilinear_pair() -> S.Object:
    """Two disjoint rectangles (no cage), a counterexample found for the convex method when rotated by π/2."""
    return [[[5.0, 6.0], [5.0, 9.0], [7.0, 9.0], [7.0, 6.0]], [[3.0, 7.0], [3.0, 9.0], [4.0, 9.0], [4.0, 7.0]]]


@pytest.mark.parametrize(
    "name,angle",
    [
        ("dumbbell", 0.0), ("dumbbell", math.pi / 2), ("h_shape", 0.0), ("h_shape", 0.3), ("i_beam", math.pi / 2),
        ("plus", 0.0), ("plus", math.pi / 4), ("comb", 0.0), ("comb", 1.0), ("c_ring", 0.0), ("hook", 0.3),
        ("mug", 0.0), ("barbed_pocket", 0.0), ("interlocking_combs", 0.0), ("interlocking_hooks", math.pi / 2),
        ("facing_cups", 0.0), ("block_ring", 0.0),
    ],
)  # fmt: skip
def test_agrees_with_convex_method(name: str, angle: float) -> None:
    """d⁺ per configuration equals the convex-partition method's (exact by construction) to 1e-9 relative."""
    polys = S.rotate(S.SHAPES[name](), angle) if angle else S.SHAPES[name]()
    obj = solver.make_object(polys)
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    U, V = _free_configs(obj, grid, 1500, 5)
    ref, _ = ConvexSqueeze.build(obj, grid, None).query(grid, U, V)
    for transitions in MODES:
        d, _ = EdgePairSqueeze.build(obj, grid, None, transitions=transitions).query(grid, U, V)  # type: ignore[arg-type]
        np.testing.assert_allclose(d, ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", [1, 3, 5, 12])
def test_random_objects_agree_with_convex_method(seed: int) -> None:
    """Random multi-polygon objects with deep notches (odd and even vertex counts)."""
    obj = solver.make_object(S.random_object(seed, max_polygons=3, concavity=0.9))
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    U, V = _free_configs(obj, grid, 2000, seed)
    ref, _ = ConvexSqueeze.build(obj, grid, None).query(grid, U, V)
    for transitions in MODES:
        d, _ = EdgePairSqueeze.build(obj, grid, None, transitions=transitions).query(grid, U, V)  # type: ignore[arg-type]
        np.testing.assert_allclose(d, ref, rtol=1e-9, atol=1e-12)


#: Configurations where the literal thesis (flights along an edge at v dropped, V.1's "empty" pieces dropped)
#: reports d⁺ too high (∞ for the first three shapes: a cage that does not exist); exact values from the
#: convex-partition method.
LITERAL_THESIS_FAILURES = [
    ("dumbbell", (1.84, 1.06), (1.35, -0.09), 1.2500399993600206),
    ("dumbbell", (1.05, -0.1), (1.65, 0.85), 1.1236102527122116),
    ("h_shape", (0.44, 1.2), (0.59, 0.05), 1.1597413504743201),
    ("h_shape", (0.96, 0.54), (0.46, 1.15), 0.9962429422585637),
    ("i_beam", (2.03, 0.55), (-0.25, 1.06), 2.336343296692504),
    ("i_beam", (0.77, 0.53), (1.71, 0.33), 1.0307764064044151),
    ("plus", (0.29, 0.35), (-0.31, -0.32), 1.2649110640673518),
    ("plus", (-0.23, -0.57), (0.35, 0.45), 1.2649110640673518),
]


@pytest.mark.parametrize("transitions", MODES)
@pytest.mark.parametrize("name,u,v,ref", LITERAL_THESIS_FAILURES)
def test_regression_literal_thesis_failures(name: str, u, v, ref: float, transitions: str) -> None:
    for angle in (0.0, math.pi / 2):
        U, V = S.rotate(np.array([u], dtype=float), angle), S.rotate(np.array([v], dtype=float), angle)
        d, cid = _query(S.rotate(S.SHAPES[name](), angle), U, V, transitions)
        assert d[0] == pytest.approx(ref, rel=1e-9)
        assert (cid[0] >= 0) == (ref > math.dist(u, v) * (1 + 1e-12))


def test_two_rectangles_rotated_have_no_cage() -> None:
    """Regression: fingers on the boundary of a π/2-rotated rectangle pair (coordinates off by 1e-15)."""
    U = S.rotate(np.array([[-7.6052727299866305, 5.000000000000001]]), -math.pi / 2)
    V = S.rotate(np.array([[-8.822694995090933, 7.000000000000001]]), -math.pi / 2)
    for angle in (0.0, math.pi / 2):
        polys = S.rotate(_rectilinear_pair(), angle)
        d, cid = _query(polys, S.rotate(U, angle), S.rotate(V, angle))
        assert d[0] == pytest.approx(math.dist(U[0], V[0]), rel=1e-12)
        assert cid[0] == -1


# ----------------------------------------------------------------------------------------- invariance
@pytest.mark.parametrize("name,axes", [("h_shape", ((0, 1.6), (1, 1.6))), ("comb", ((0, 1.7),))])
def test_symmetric_object_gives_symmetric_cages(name: str, axes: tuple[tuple[int, float], ...]) -> None:
    """Mirror-symmetric objects (x -> c - x or y -> c - y): mirrored configurations have the same d⁺, and the
    mirror image of each cage's grasp lies in a cage of the same value."""
    obj, grid, model = _build(S.SHAPES[name]())
    assert model.cages
    U, V = _free_configs(obj, grid, 2000, 7)
    d0, c0 = model.query(grid, U, V)
    G = np.array([[c.grasp.u, c.grasp.v] for c in model.cages])
    mid = 0.5 * (G[:, 0] + G[:, 1])
    GU, GV = G[:, 0] + 1e-6 * (G[:, 0] - mid), G[:, 1] + 1e-6 * (G[:, 1] - mid)
    crit = np.array([c.d_plus for c in model.cages])
    for axis, c in axes:
        M, off = np.ones(2), np.zeros(2)
        M[axis], off[axis] = -1.0, c
        d1, c1 = model.query(grid, U * M + off, V * M + off)
        np.testing.assert_allclose(d1, d0, rtol=1e-9)
        np.testing.assert_array_equal(c0 >= 0, c1 >= 0)
        d, cid = model.query(grid, GU * M + off, GV * M + off)
        assert np.all(cid >= 0)
        np.testing.assert_allclose(crit[cid], crit, rtol=1e-9)
        np.testing.assert_allclose(d, crit, rtol=1e-9)


@pytest.mark.parametrize("name", ["plus", "barbed_pocket", "interlocking_hooks", "key"])
def test_invariance(name: str) -> None:
    """d⁺ is invariant under rigid motions, vertex order, orientation and polygon order, and scales linearly."""
    polys = (
        S.SHAPES[name]()
        if name in S.SHAPES
        else json.loads((ORACLE / f"{name}.json").read_text())["object"]["polygons"]
    )
    obj, grid, _ = _build(polys)
    U, V = _free_configs(obj, grid, 1500, 11)
    d0, c0 = _query(polys, U, V)
    angle, shift, k = 0.7, np.array([3.0, -2.0]), 2.5
    variants = [
        (S.translate(S.rotate(polys, angle), shift), lambda P: S.translate(S.rotate(P, angle), shift), 1.0),
        (S.scale(polys, k), lambda P: S.scale(P, k), k),
        (S.rotate_start(polys, 3), lambda P: P, 1.0),
        (S.reverse_orientation(polys), lambda P: P, 1.0),
        (S.reflect(polys, 0), lambda P: S.reflect(P, 0), 1.0),
    ]
    if len(polys) > 1:
        variants.append((S.permute_polygons(polys, 1), lambda P: P, 1.0))
    for moved, f, factor in variants:
        d, c = _query(moved, f(U), f(V))
        np.testing.assert_allclose(d, factor * d0, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(c >= 0, c0 >= 0)


# ------------------------------------------------------------------------------- cages and round trip
@pytest.mark.parametrize("transitions", MODES)
def test_cages_are_consistent_with_queries(transitions: str) -> None:
    obj, grid, model = _build(S.interlocking_combs(), transitions)
    assert model.cages
    for c in model.cages:
        assert c.grasp.separation < c.d_plus
        assert c.grasp.separation == pytest.approx(math.dist(c.grasp.u, c.grasp.v), rel=1e-12)
        assert c.pieces.ndim == 2 and c.pieces.shape[1] == 2 and np.all(c.pieces[:, 0] <= c.pieces[:, 1])
    # the grasp itself is caged, in its own cage, with d⁺ = the cage's value
    G = np.array([[c.grasp.u, c.grasp.v] for c in model.cages])
    mid = 0.5 * (G[:, 0] + G[:, 1])
    U = G[:, 0] + 1e-6 * (G[:, 0] - mid)
    V = G[:, 1] + 1e-6 * (G[:, 1] - mid)
    d, cid = model.query(grid, U, V)
    np.testing.assert_array_equal(cid, [c.cage_id for c in model.cages])
    np.testing.assert_allclose(d, [c.d_plus for c in model.cages], rtol=1e-12)
    # every caged query reports a cage with its d⁺
    U, V = _free_configs(obj, grid, 3000, 2)
    d, cid = model.query(grid, U, V)
    w = np.hypot(*(U - V).T)
    assert np.all((cid >= 0) == (d > w))
    crit = np.array([c.d_plus for c in model.cages])
    np.testing.assert_array_equal(d[cid >= 0], crit[cid[cid >= 0]])


@pytest.mark.parametrize("transitions", MODES)
def test_arrays_round_trip(transitions: str) -> None:
    obj, grid, model = _build(S.random_object(4, max_polygons=3, concavity=0.85), transitions)
    a = model.arrays()
    assert all(k.startswith("sq_") for k in a)
    assert all(isinstance(v, np.ndarray) for v in a.values())
    back = EdgePairSqueeze.from_arrays({k: v.copy() for k, v in a.items()})
    assert back.transitions == transitions
    U, V = _free_configs(obj, grid, 3000, 3)
    d0, c0 = model.query(grid, U, V)
    d1, c1 = back.query(EdgeGrid.from_arrays(grid.arrays()), U, V)
    np.testing.assert_array_equal(d0, d1)
    np.testing.assert_array_equal(c0, c1)
    assert [c.to_dict() for c in back.cages] == [c.to_dict() for c in model.cages]


def test_progress_and_timings() -> None:
    calls: list[tuple[float, str]] = []
    obj = solver.make_object(S.comb())
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    model = EdgePairSqueeze.build(obj, grid, lambda f, s: calls.append((f, s)), transitions="complete")
    fractions = [f for f, _ in calls]
    assert 3 <= len(calls) <= 10 and fractions == sorted(fractions)
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(isinstance(s, str) and s for _, s in calls)
    assert set(model.timings) >= {"squeeze_flights", "squeeze_graph", "squeeze_propagate", "squeeze_cages"}
    with pytest.raises(ValueError):
        EdgePairSqueeze.build(obj, grid, None, transitions="all")  # type: ignore[arg-type]
