"""Tests of the brute-force verifier (bruteforce.py), the shape library (shapes.py) and the oracle checks
(oracle.py): the evidence the solver is judged by must itself be checked against known answers."""

from __future__ import annotations

import math

import bruteforce as bf
import numpy as np
import oracle
import pytest
import shapely
import shapes

FAST_EXACT = ("two_squares",)  # coarse-grid reproductions run by default; the rest are slow
FAST_R60 = ("u_shape",)


def _slow_unless(name: str, fast: tuple[str, ...]) -> pytest.param:
    return pytest.param(name, marks=() if name in fast else pytest.mark.slow)


# ------------------------------------------------------------------------------------ pair visibility
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
L_SHAPE = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]])
ALL = bf.SEG_FREE | bf.RAY_A_FREE | bf.RAY_B_FREE


def _classify(poly: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> int:
    n = len(poly)
    e0 = np.arange(n, dtype=np.int64)
    ax, ay, bx, by = (float(x) for x in (*a, *b))
    return int(bf.classify_pair(ax, ay, bx, by, poly, e0, (e0 + 1) % n, 1e-9))


@pytest.mark.parametrize(
    ("poly", "a", "b", "expected"),
    [
        (SQUARE, (-1, -1), (2, 2), bf.RAY_A_FREE | bf.RAY_B_FREE),  # diagonal through two corners
        (SQUARE, (-1, 1), (1, -1), ALL),  # grazes the corner (0, 0) only
        (SQUARE, (-1, 0), (2, 0), ALL),  # runs along the bottom edge
        (SQUARE, (0.5, -1), (0.5, -0.5), bf.SEG_FREE | bf.RAY_A_FREE),  # b's ray enters the square
        (SQUARE, (0.5, -0.5), (0.5, -1), bf.SEG_FREE | bf.RAY_B_FREE),  # same, fingers swapped
        (SQUARE, (1, -1), (1, 2), ALL),  # along the right edge, through two vertices
        (L_SHAPE, (3, -1), (-1, 3), bf.RAY_A_FREE | bf.RAY_B_FREE),  # through the reflex vertex (1, 1)
        (L_SHAPE, (1.5, 1.5), (3, 3), bf.SEG_FREE | bf.RAY_B_FREE),  # a's ray passes the reflex vertex
        (L_SHAPE, (2, 3), (2, 1.5), ALL),  # b's ray runs down the edge x = 2
        (L_SHAPE, (1.5, 3), (1.5, 1.5), bf.SEG_FREE | bf.RAY_A_FREE),  # b's ray enters through y = 1
    ],
)
def test_classify_pair_on_degenerate_lines(poly: np.ndarray, a, b, expected: int) -> None:
    """Lines through vertices and along edges: touching the boundary is free, entering the interior is not."""
    assert _classify(poly, a, b) == expected


@pytest.mark.parametrize("name", ["plus", "barbed_pocket", "random"])
def test_pair_flags_match_shapely(name: str) -> None:
    """The fast numba visibility bits agree with shapely's exact predicates on random node pairs."""
    polys = shapes.random_object(7) if name == "random" else shapes.SHAPES[name]()
    grid = bf.build_grid(polys, 24, margin=0.2)
    flags = bf.pair_flags(grid)
    rng = np.random.default_rng(1)
    a = rng.integers(0, grid.n_nodes, 3000)
    b = rng.integers(0, grid.n_nodes, 3000)
    b[:200] = a[:200] + 1  # a few near neighbours
    b = np.minimum(b, grid.n_nodes - 1)
    f = flags[grid.pair_slot(a, b)]
    pa, pb = grid.nodes[a], grid.nodes[b]
    np.testing.assert_array_equal((f & bf.SEG_FREE) > 0, bf.segment_misses_interior(polys, pa, pb))
    ray_a = bf.outward_ray_misses_interior(polys, pa, pb)
    ray_b = bf.outward_ray_misses_interior(polys, pb, pa)
    bits = np.sort(np.stack([(f & bf.RAY_A_FREE) > 0, (f & bf.RAY_B_FREE) > 0], axis=1), axis=1)
    np.testing.assert_array_equal(bits, np.sort(np.stack([ray_a, ray_b], axis=1), axis=1))


# ------------------------------------------------------------------- the sweep against the definition
def _fixed_point(grid: bf.Grid, polys, minus: bool) -> np.ndarray:
    """Grid d⁺ / d⁻ of all ordered pairs by iterating the defining recursion to its fixed point
    (value = max(sep, min over moves) from visible pairs; value = min(sep, max over moves) from free rays)."""
    N = grid.n_nodes
    a, b = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    a, b = a.ravel(), b.ravel()
    sep = np.linalg.norm(grid.nodes[a] - grid.nodes[b], axis=1).reshape(N, N)
    pa, pb = grid.nodes[a], grid.nodes[b]
    if minus:
        src = (bf.outward_ray_misses_interior(polys, pa, pb) | bf.outward_ray_misses_interior(polys, pb, pa))
        src &= a != b
    else:
        src = bf.segment_misses_interior(polys, pa, pb) | (a == b)
    src = src.reshape(N, N)
    fill = 0.0 if minus else np.inf
    val = np.where(src, sep, fill)
    while True:
        padded = np.vstack([val, np.full((1, N), fill)])  # row N: "no such move"
        moves = [padded[grid.nbr[:, k]] for k in range(8)]  # first finger moves
        moves += [np.hstack([val, np.full((N, 1), fill)])[:, grid.nbr[:, k]] for k in range(8)]
        if minus:
            new = np.maximum(val, np.minimum(sep, np.max(moves, axis=0)))
        else:
            new = np.minimum(val, np.maximum(sep, np.min(moves, axis=0)))
        if np.array_equal(new, val):
            return val
        val = new


@pytest.mark.parametrize("name", ["facing_cups", "flask", "random"])
def test_sweep_equals_bottleneck_fixed_point(name: str) -> None:
    """The union-find threshold sweep gives exactly the values of the defining min–max recursion."""
    polys = shapes.random_object(11) if name == "random" else shapes.SHAPES[name]()
    solved = bf.BruteForce(polys, 20, margin=0.1)
    grid = solved.grid
    N = grid.n_nodes
    a, b = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    dp, dm = solved.grid_values(a.ravel(), b.ravel())
    ref_plus = _fixed_point(grid, polys, minus=False)
    ref_minus = _fixed_point(grid, polys, minus=True)
    np.testing.assert_allclose(dp.reshape(N, N), ref_plus, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dm.reshape(N, N), ref_minus, rtol=1e-12, atol=1e-12)
    sep = np.linalg.norm(grid.nodes[:, None] - grid.nodes[None], axis=2)
    if name != "random":  # both kinds of cage exist on these grids, so the test is not vacuous
        assert np.any(ref_plus > sep + 1e-9) and np.any(ref_minus < sep - 1e-9)


# ------------------------------------------------------------------------------------ known answers
@pytest.mark.parametrize("name", shapes.CONVEX)
def test_convex_objects_have_no_cages(name: str) -> None:
    """A convex object cages nothing: d⁻ = w exactly (an outward ray is always free), d⁺ = w up to the grid."""
    polys = shapes.SHAPES[name]()
    rng = np.random.default_rng(2)
    x0, y0, x1, y1 = shapely.MultiPolygon([shapely.Polygon(p) for p in polys]).bounds
    configs = rng.uniform([x0 - 0.5, y0 - 0.5], [x1 + 0.5, y1 + 0.5], (300, 2, 2))
    r = bf.brute_force(polys, configs, R=30)
    ok = r.valid
    assert ok.sum() > 100 and not r.segment_free[ok].all()
    np.testing.assert_array_equal(r.d_minus[ok], r.separation[ok])
    assert np.all(r.d_plus[ok] >= r.separation[ok])
    assert np.all(r.d_plus[ok] - r.separation[ok] <= 2.5 * r.h)
    assert np.all(np.isnan(r.d_plus[~ok])) and np.all(np.isnan(r.d_minus[~ok]))


@pytest.mark.parametrize("probe", shapes.PROBES, ids=lambda p: p.shape)
def test_analytic_probes(probe: shapes.Probe) -> None:
    """Hand-derived d⁺ / d⁻ (shapes.PROBES) within 2.5 h; the grid errs the expected way (d⁺ high, d⁻ low)."""
    polys = shapes.SHAPES[probe.shape]()
    r = bf.brute_force(polys, probe.config[None], R=60, margin=0.15,
                       plus=probe.d_plus is not None, minus=probe.d_minus is not None)
    if probe.d_plus is not None:
        assert r.separation[0] < probe.d_plus  # really a squeeze cage
        assert probe.d_plus - r.h <= r.d_plus[0] <= probe.d_plus + 2.5 * r.h
    if probe.d_minus is not None:
        assert r.separation[0] > probe.d_minus  # really a stretch cage
        assert probe.d_minus - 2.5 * r.h <= r.d_minus[0] <= probe.d_minus + r.h


@pytest.mark.parametrize("name", [_slow_unless(n, FAST_EXACT) for n in oracle.case_names()])
def test_reproduces_oracle_coarse_grid_exactly(name: str) -> None:
    """Same grid as the oracle's coarse one (R = 67, offset 0.723606): identical raw grid values."""
    case = oracle.load_case(name)
    g = case.grids["coarse"]
    r = bf.brute_force(case.polygons, case.configurations, R=g["R"], margin=g["margin"], offset=g["offset"])
    assert r.n_nodes == g["N"]
    assert r.h == pytest.approx(case.h_coarse, rel=1e-12)
    np.testing.assert_array_equal(r.valid, case.valid)
    np.testing.assert_array_equal(r.segment_free[case.valid], case.segment_free[case.valid])
    np.testing.assert_array_equal(r.rays_free[case.valid], case.rays_free[case.valid])
    np.testing.assert_allclose(r.d_plus, np.where(np.isnan(case.d_plus_coarse), np.inf, case.d_plus_coarse),
                               rtol=1e-12)
    np.testing.assert_allclose(r.d_minus, case.d_minus_coarse, rtol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["two_squares", "cups_vertical"])
def test_reproduces_oracle_fine_grid_exactly(name: str) -> None:
    """The oracle's fine grid (R = 90): ~75–95 M pair slots, ~15–25 s and ~1.5 GB each."""
    case = oracle.load_case(name)
    g = case.grids["fine"]
    r = bf.brute_force(case.polygons, case.configurations, R=g["R"], margin=g["margin"], offset=g["offset"])
    assert r.n_nodes == g["N"]
    np.testing.assert_allclose(r.d_plus, np.where(np.isnan(case.d_plus), np.inf, case.d_plus), rtol=1e-12)
    np.testing.assert_allclose(r.d_minus, case.d_minus, rtol=1e-12)


@pytest.mark.parametrize("name", [_slow_unless(n, FAST_R60) for n in oracle.case_names()])
def test_independent_grid_agrees_with_oracle(name: str) -> None:
    """A different grid (R = 60, the fine offset) agrees with the oracle's fine answers within its tolerance,
    and its d⁺ never falls more than h below the exact d⁺ (a grid path is a real motion, up to snapping)."""
    case = oracle.load_case(name)
    r = bf.brute_force(case.polygons, case.configurations, R=60)
    ok = case.valid & ~np.isnan(case.d_plus)
    assert np.all(np.abs(r.d_plus - case.d_plus)[ok] <= case.tol_plus[ok])
    assert np.all(np.abs(r.d_minus - case.d_minus)[case.valid] <= case.tol_minus[case.valid])
    exact = case.valid & ~np.isnan(case.d_plus_exact)
    assert np.all(r.d_plus[exact] >= case.d_plus_exact[exact] - r.h)


def test_cups_vertical_stretch_cage_value() -> None:
    """The oracle's facing cups: configurations deep in both pockets have d⁻ = √(1.4² + 1.3²)."""
    case = oracle.load_case("cups_vertical")
    idx = np.array([200, 201, 203])  # hand-placed "cage" probes of the case
    fine, coarse, _, tol_minus = bf.brute_force_with_tolerance(case.polygons, case.configurations[idx], R=60,
                                                              margin=0.15, plus=False)
    exact = math.hypot(1.4, 1.3)
    assert np.all(case.separation[idx] > exact)
    assert np.all(np.abs(fine.d_minus - exact) <= tol_minus)
    assert np.all(np.abs(case.d_minus[idx] - exact) <= case.tol_minus[idx])
    assert coarse.h > fine.h and np.all(tol_minus >= 2.5 * fine.h)


# ----------------------------------------------------------------------------------- invariances
def test_rigid_motion_and_scaling() -> None:
    """Rotating, translating, mirroring and scaling object and fingers together moves the answers only by the
    grid error (d± scale with the object)."""
    polys = shapes.u_shape()
    configs = np.array([[[0.9, 0.5], [0.9, -0.05]], [[0.2, 1.8], [1.6, 1.7]], [[-0.3, 0.8], [2.1, 0.8]]])
    base = bf.brute_force(polys, configs, R=45, margin=0.15)

    def moved(p):
        return shapes.translate(shapes.scale(shapes.rotate(shapes.reflect(p), 0.5), 2.0), (3.0, -1.0))

    r = bf.brute_force(moved(polys), moved(configs), R=45, margin=0.15)
    np.testing.assert_allclose(r.separation, 2.0 * base.separation, rtol=1e-12)
    tol = 2.5 * (r.h + 2.0 * base.h)
    assert np.all(np.abs(r.d_plus - 2.0 * base.d_plus) <= tol)
    assert np.all(np.abs(r.d_minus - 2.0 * base.d_minus) <= tol)
    assert base.d_plus[0] > base.separation[0] + 0.05  # the first configuration is squeeze-caged


# ------------------------------------------------------------------------------------- shape library
@pytest.mark.parametrize("name", sorted(shapes.SHAPES))
def test_shapes_are_simple_and_disjoint(name: str) -> None:
    polys = shapes.SHAPES[name]()
    shapes.validate(polys)
    assert all(len(p) >= 3 for p in polys)


def test_random_polygons_and_objects() -> None:
    """Seeded, simple, star-shaped about the origin, strongly concave; objects have 1–3 disjoint parts."""
    counts = set()
    for seed in range(40):
        p = shapes.random_polygon(12, seed, concavity=0.8)
        assert p == shapes.random_polygon(12, seed, concavity=0.8)
        g = shapely.Polygon(p)
        assert g.is_valid and shapes._signed_area(p) > 0
        assert g.area / g.convex_hull.area < 0.9
        assert all(g.contains(shapely.LineString([(0, 0), (0.999 * x, 0.999 * y)])) for x, y in p)
        obj = shapes.random_object(seed)
        shapes.validate(obj)
        counts.add(len(obj))
    assert counts == {1, 2, 3}
    with pytest.raises(ValueError):
        shapes.validate([shapes.rect(0, 0, 1, 1), shapes.rect(1, 0, 2, 1)])  # touching squares
    with pytest.raises(ValueError):
        shapes.validate([[[0, 0], [1, 1], [1, 0], [0, 1]]])  # bow tie


def test_motion_helpers() -> None:
    """Isometries keep distances; order/orientation helpers keep the point set; both apply to configurations."""
    polys = shapes.interlocking_hooks()
    pts = np.concatenate([np.asarray(p) for p in polys])
    d0 = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    for f in (lambda p: shapes.rotate(p, 1.1, (0.3, 0.2)), lambda p: shapes.translate(p, (5, -2)), shapes.reflect):
        moved = f(polys)
        shapes.validate(moved)
        q = np.concatenate([np.asarray(p) for p in moved])
        np.testing.assert_allclose(np.linalg.norm(q[:, None] - q[None], axis=2), d0, atol=1e-12)
        np.testing.assert_allclose(f(pts), q, atol=1e-12)
    np.testing.assert_allclose(shapes.scale(pts, 3.0, (1, 1)), (pts - 1) * 3 + 1)
    same = shapely.MultiPolygon([shapely.Polygon(p) for p in polys])
    for variant in (shapes.reverse_orientation(polys), shapes.rotate_start(polys, 3),
                    shapes.permute_polygons(polys, [1, 0]), shapes.ccw(shapes.reverse_orientation(polys))):
        assert shapely.MultiPolygon([shapely.Polygon(p) for p in variant]).equals(same)
    assert all(shapes._signed_area(p) < 0 for p in shapes.reverse_orientation(shapes.ccw(polys)))
    with pytest.raises(ValueError):
        shapes.permute_polygons(polys, [0, 0])


# ------------------------------------------------------------------------------------- oracle checks
def _exact_answers(case: oracle.OracleCase) -> dict[str, np.ndarray]:
    dp = np.where(case.valid, case.d_plus_exact, np.nan)
    dm = np.array(case.d_minus)
    return dict(d_plus=dp, d_minus=dm, squeeze_caged=dp > case.separation, stretch_caged=dm < case.separation,
                in_collision=~case.valid, separation=np.array(case.separation))


@pytest.mark.parametrize("name", oracle.case_names())
def test_oracle_cases_are_consistent(name: str) -> None:
    """Each case loads, its tolerances follow the rule, and answers equal to the exact d⁺ pass every check."""
    case = oracle.load_case(name)
    assert len(case) >= 200 and len(case.kinds) == len(case)
    assert np.all(case.tol_plus >= 2.5 * case.h_fine) and np.all(case.tol_minus >= 2.5 * case.h_fine)
    v = case.valid
    assert np.all(case.d_plus_exact[v] >= case.separation[v] - 1e-12)
    assert np.all(case.d_minus[v] <= case.separation[v] + 1e-12)
    assert oracle.check_result(case, _exact_answers(case)) == []


def test_check_result_reports_faults() -> None:
    """Wrong values, flipped verdicts and missed collisions are each reported."""
    case = oracle.load_case("u_shape")
    i = int(np.nanargmax(case.d_plus_exact - case.separation))  # a clearly squeeze-caged configuration
    good = _exact_answers(case)
    assert oracle.check_result(case, good) == []

    bad = {k: np.array(x) for k, x in good.items()}
    bad["d_plus"][i] += 5 * case.h_fine
    msgs = oracle.check_result(case, bad)
    assert any("reference" in m and f"[{i}]" in m for m in msgs) and any("exact" in m for m in msgs)

    bad = {k: np.array(x) for k, x in good.items()}
    bad["d_plus"][i] = case.separation[i]
    bad["squeeze_caged"][i] = False
    assert any("is caged by a margin" in m for m in oracle.check_result(case, bad))

    bad = {k: np.array(x) for k, x in good.items()}
    bad["in_collision"][0] = True
    assert any("in_collision=True" in m for m in oracle.check_result(case, bad))

    bad = {k: np.array(x) for k, x in good.items()}
    bad["stretch_caged"][0] = True
    assert any("contract" in m for m in oracle.check_result(case, bad))
    assert oracle.check_result(case, {"d_plus": good["d_plus"]})  # missing fields are reported
