"""Minimal cages and d⁻ (solver.stretch, thesis Ch. VI).

Checked against: analytic values (facing cups, facing brackets, flask), the oracle cases, the grid brute force
(tests/bruteforce.py) on convex shapes, facing pockets, narrow mouths, necks, several and interlocking
components and random objects, the literal full graph of VI.4 (state by state), and rigid motions, scaling,
vertex order, orientation and polygon order.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
import shapely
import shapes as S
from bruteforce import COARSE_OFFSET, FINE_OFFSET, BruteForce
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracle import case_names, check_result, load_case

from solver.geometry import CagingObject, make_object
from solver.predicates import EdgeGrid, build_edge_grid, strictly_inside
from solver.stretch import VertexPairStretch, pair_index, pair_of_index

Model = tuple[CagingObject, EdgeGrid, VertexPairStretch]


def _key(polys) -> tuple:
    return tuple(tuple(map(tuple, p)) for p in polys)


@cache
def _build(key: tuple, full: bool = False) -> Model:
    obj = make_object([list(map(list, p)) for p in key])
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    return obj, grid, VertexPairStretch.build(obj, grid, full=full)


def build(polys, full: bool = False) -> Model:
    return _build(_key(polys), full)


def neck_middle() -> S.Object:
    """A long chamber whose 0.25 neck opens in the middle of its long top side."""
    outer = shapely.box(0, 0, 3.0, 1.1)
    g = outer.difference(shapely.box(0.25, 0.25, 2.75, 0.85)).difference(shapely.box(1.375, 0.8, 1.625, 1.2))
    return [np.asarray(g.exterior.coords)[:-1].tolist()]


def chamber(seed: int) -> S.Object:
    """A random radial outline minus a random radial chamber, opened by a random straight neck; sometimes a
    second body inside the chamber."""
    rng = np.random.default_rng(seed)

    def radial(n: int, r0: float, r1: float) -> shapely.Polygon:
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = rng.uniform(r0, r1, n)
        return shapely.Polygon(np.stack([r * np.cos(t), r * np.sin(t)], 1))

    while True:
        outer, inner = radial(int(rng.integers(6, 14)), 1.0, 1.4), radial(int(rng.integers(5, 12)), 0.45, 0.8)
        wd, a = rng.uniform(0.06, 0.22), rng.uniform(0, 2 * np.pi)
        neck = shapely.affinity.rotate(shapely.box(0, -wd / 2, 2, wd / 2), a, origin=(0, 0), use_radians=True)
        if not (outer.is_valid and inner.is_valid):
            continue
        g = outer.difference(inner).difference(neck)
        parts = list(getattr(g, "geoms", [g]))
        body = shapely.affinity.translate(radial(int(rng.integers(4, 8)), 0.1, 0.3), *rng.uniform(-0.2, 0.2, 2))
        if rng.random() < 0.5 and body.is_valid and g.distance(body) > 0.06:
            parts.append(body)
        if any(len(p.interiors) or p.area < 1e-3 for p in parts):
            continue
        polys = [np.asarray(shapely.simplify(p, 1e-9).exterior.coords)[:-1].round(9).tolist() for p in parts]
        if S.is_valid_object(polys):
            return polys


def queries(model: Model, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(w, d⁻, cage id) of configurations (M, 2, 2) known not to be in collision."""
    obj, grid, m = model
    d, cid = m.query(grid, C[:, 0], C[:, 1])
    return np.hypot(*(C[:, 0] - C[:, 1]).T), d, cid


def free_configs(model: Model, count: int, seed: int, grow: float = 0.1) -> np.ndarray:
    """Random configurations in the bounding box grown by ``grow`` D, neither finger inside the object."""
    obj, grid, _ = model
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = obj.bounds
    pad = grow * obj.scale
    C = rng.uniform([x0 - pad, y0 - pad], [x1 + pad, y1 + pad], (4 * count, 2, 2))
    C = C[~(strictly_inside(grid, C[:, 0]) | strictly_inside(grid, C[:, 1]))]
    return C[:count]


# ----------------------------------------------------------------------------------------------- indexing
def test_pair_index_is_a_bijection_onto_the_upper_triangle() -> None:
    n = 7
    p, q = np.triu_indices(n + 1)
    idx = pair_index(p, q, n)
    assert np.array_equal(idx, np.arange((n + 1) * (n + 2) // 2))
    assert np.array_equal(pair_index(q, p, n), idx)
    pp, qq = pair_of_index(idx, n)
    assert np.array_equal(pp, p) and np.array_equal(qq, q)


# --------------------------------------------------------------------------------- analytic values, probes
@pytest.mark.parametrize("probe", [p for p in S.PROBES if p.d_minus is not None], ids=lambda p: p.shape)
def test_analytic_probes(probe: S.Probe) -> None:
    model = build(S.SHAPES[probe.shape]())
    w, d, cid = queries(model, probe.config[None])
    assert d[0] == pytest.approx(probe.d_minus, rel=1e-12)
    assert cid[0] >= 0 and model[2].cages[cid[0]].d_minus == pytest.approx(probe.d_minus, rel=1e-12)


@pytest.mark.parametrize("width,depth,wall,gap", [(2.0, 1.0, 0.3, 0.6), (3.0, 1.2, 0.2, 0.4), (1.5, 2.0, 0.25, 1.0)])
def test_facing_cups_formula(width: float, depth: float, wall: float, gap: float) -> None:
    """Fingers in the far corners of two facing cups: d⁻ = √((width − 2 wall)² + (gap + depth − wall)²).

    The two diagonals form one cage when the fingers can swap corners along the pocket floors above d⁻ (floor
    distance H > d⁻), two cages with the same d⁻ otherwise.
    """
    model = build(S.facing_cups(width, depth, wall, gap))
    expect = math.hypot(width - 2 * wall, gap + depth - wall)
    floors = 2 * depth + gap - 2 * wall
    e = 0.05
    C = np.array([[[wall + e, wall + e], [width - wall - e, 2 * depth + gap - wall - e]],
                  [[width - wall - e, wall + e], [wall + e, 2 * depth + gap - wall - e]]])  # fmt: skip
    w, d, cid = queries(model, C)
    assert np.allclose(d, expect, rtol=1e-12, atol=0) and np.all(cid >= 0)
    cages = model[2].cages
    assert len(cages) == (1 if floors > expect else 2) and (cid[0] == cid[1]) == (floors > expect)
    assert all(c.d_minus == pytest.approx(expect, rel=1e-12) for c in cages)
    assert cages[0].grasp.separation == pytest.approx(math.hypot(width - 2 * wall, floors), rel=1e-12)


def test_grasp_of_every_cage_is_caged_at_its_value() -> None:
    for name in ("facing_cups", "facing_brackets", "barbed_pocket", "flask", "interlocking_combs", "c_ring", "hook"):
        model = build(S.SHAPES[name]())
        for c in model[2].cages:
            w, d, cid = queries(model, np.array([[c.grasp.u, c.grasp.v]]))
            assert w[0] == c.grasp.separation and d[0] == c.d_minus and cid[0] == c.cage_id, (name, c)
            assert c.d_minus < c.grasp.separation and len(c.pieces) >= 1
            assert np.all(c.pieces >= 0) and np.all(c.pieces[:, 0] < c.pieces[:, 1])


# ---------------------------------------------------------------------------------------------- exact rules
@pytest.mark.parametrize("name", S.CONVEX)
def test_convex_shapes_have_no_minimal_cage(name: str) -> None:
    model = build(S.SHAPES[name]())
    assert len(model[2].cages) == 0
    w, d, cid = queries(model, free_configs(model, 500, seed=1))
    assert np.array_equal(d, w) and np.all(cid == -1)


def test_a_free_outward_ray_gives_d_minus_w_exactly() -> None:
    """Either finger's ray away from the other misses the object: that finger flies off, d⁻ = w exactly."""
    from bruteforce import outward_ray_misses_interior

    for name in ("facing_cups", "barbed_pocket", "interlocking_combs", "flask"):
        polys = S.SHAPES[name]()
        model = build(polys)
        C = free_configs(model, 1500, seed=2)
        U, V = C[:, 0], C[:, 1]
        free = outward_ray_misses_interior(polys, U, V) | outward_ray_misses_interior(polys, V, U)
        assert free.sum() > 300
        w, d, cid = queries(model, C[free])
        assert np.array_equal(d, w) and np.all(cid == -1)


def test_coincident_fingers() -> None:
    model = build(S.facing_cups())
    P = np.array([[0.5, 0.5], [1.0, 1.3]])
    w, d, cid = queries(model, np.stack([P, P], 1))
    assert np.all(w == 0) and np.all(d == 0) and np.all(cid == -1)


def test_every_result_is_at_most_w_and_caged_exactly_below_it() -> None:
    for name in ("barbed_pocket", "flask", "facing_brackets", "c_ring"):
        model = build(S.SHAPES[name]())
        w, d, cid = queries(model, free_configs(model, 3000, seed=3, grow=0.0))
        assert np.all(d <= w)
        caged = cid >= 0
        assert np.all(d[~caged] == w[~caged]) and np.all(w[caged] - d[caged] > model[2].tol)
        crit = np.array([c.d_minus for c in model[2].cages])
        assert np.array_equal(d[caged], crit[cid[caged]])


# -------------------------------------------------------------------------- the contracted graph is exact
def _full_vs_contracted(polys) -> None:
    obj, _, mf = build(polys, full=True)
    _, _, mc = build(polys)
    n = obj.n_vertices
    p, q = np.triu_indices(n + 1)
    assert mf.unreached == 0 and mc.unreached == 0
    assert np.array_equal(mf.pair_d_minus(p, q), mc.pair_d_minus(p, q))
    assert sorted((c.d_minus, c.pieces.tobytes()) for c in mf.cages) == sorted(
        (c.d_minus, c.pieces.tobytes()) for c in mc.cages
    )


@pytest.mark.parametrize("angle", [0.0, 0.3])
@pytest.mark.parametrize("name", sorted(S.SHAPES))
def test_contracted_graph_equals_full_graph_on_shapes(name: str, angle: float) -> None:
    _full_vs_contracted(S.rotate(S.SHAPES[name](), angle))


def test_contracted_graph_equals_full_graph_on_random_objects() -> None:
    for seed in range(40):
        _full_vs_contracted(S.random_object(seed))
    for seed in range(6):
        _full_vs_contracted(chamber(seed))
    _full_vs_contracted(neck_middle())


def test_full_graph_reaches_every_pair() -> None:
    """Every pair gets a value from a source (no pair is left at the 'unreached' default)."""
    obj, _, mf = build(S.barbed_pocket(), full=True)
    assert mf.unreached == 0 and len(mf.node_d) == (obj.n_vertices + 1) * (obj.n_vertices + 2) // 2


# -------------------------------------------------------------------------------------------------- oracle
@pytest.mark.parametrize("name", case_names())
def test_oracle_cases(name: str) -> None:
    case = load_case(name)
    model = build(case.polygons)
    obj, grid, m = model
    C = case.configurations
    hit = strictly_inside(grid, C[:, 0]) | strictly_inside(grid, C[:, 1])
    d = np.full(len(C), np.nan)
    cid = np.full(len(C), -1)
    w = np.hypot(*(C[:, 0] - C[:, 1]).T)
    d[~hit], cid[~hit] = m.query(grid, C[~hit, 0], C[~hit, 1])
    result = {"in_collision": hit, "d_minus": d, "stretch_caged": cid >= 0, "separation": w}
    assert check_result(case, result, plus=False) == []
    assert np.all(np.abs(d[~hit] - case.d_minus[~hit]) <= case.tol_minus[~hit])


def test_oracle_stretch_caged_configurations_are_found() -> None:
    total = found = 0
    for name in case_names():
        case = load_case(name)
        obj, grid, m = build(case.polygons)
        clear = case.valid & (case.separation - case.d_minus > case.tol_minus)
        _, cid = m.query(grid, case.configurations[clear, 0], case.configurations[clear, 1])
        total += int(clear.sum())
        found += int((cid >= 0).sum())
    assert total >= 25 and found == total


# --------------------------------------------------------------------------------------------- brute force
BRUTE_R = 48.0


@cache
def _brute(key: tuple) -> tuple[BruteForce, BruteForce]:
    polys = [list(map(list, p)) for p in key]
    return (
        BruteForce(polys, BRUTE_R, offset=FINE_OFFSET, plus=False),
        BruteForce(polys, BRUTE_R * 67 / 90, offset=COARSE_OFFSET, plus=False),
    )


def _grazing(model: Model, count: int, seed: int) -> np.ndarray:
    """Configurations whose outward ray of u passes exactly through a vertex (u halfway from v to it)."""
    obj, grid, _ = model
    rng = np.random.default_rng(seed)
    v = free_configs(model, count, seed, grow=0.0)[:, 0]
    c = obj.vertices[rng.integers(0, obj.n_vertices, len(v))]
    u = v + 0.5 * (c - v)
    C = np.stack([u, v], 1)
    return C[~strictly_inside(grid, u)]


def brute_check(polys, seed: int = 0) -> dict[str, int]:
    """Compare d⁻ with the brute force on random configurations, configurations the grid finds clearly
    caged, configurations this solver finds caged, and grazing ones. Returns counts; asserts agreement."""
    model = build(polys)
    fine, coarse = _brute(_key(polys))
    rng = np.random.default_rng(seed)
    h = fine.grid.h
    a, b = rng.integers(0, fine.grid.n_nodes, (2, 200_000))
    _, dm = fine.grid_values(a, b)
    sel = np.flatnonzero(dm < np.linalg.norm(fine.grid.nodes[a] - fine.grid.nodes[b], axis=1) - 3 * h)[:150]
    C_grid = np.stack([fine.grid.nodes[a[sel]], fine.grid.nodes[b[sel]]], 1)
    C_rand = free_configs(model, 3000, seed)
    w, d, _ = queries(model, C_rand)
    C_mine = C_rand[d < w - 3 * h][:150]
    C = np.concatenate([C_rand[:250], C_grid, C_mine, _grazing(model, 100, seed)])
    w, d, cid = queries(model, C)
    rf, rc = fine.query(C), coarse.query(C)
    tol = np.maximum(2.5 * h, np.nan_to_num(2 * np.abs(rf.d_minus - rc.d_minus)))
    ok = rf.valid & np.isfinite(rf.d_minus)
    off = np.flatnonzero(ok & (np.abs(d - rf.d_minus) > tol))
    assert len(off) == 0, [(C[i].tolist(), w[i], d[i], rf.d_minus[i], tol[i]) for i in off[:5]]
    ref_margin = w - rf.d_minus
    missed = ok & (ref_margin > tol) & (cid < 0)
    false = ok & (ref_margin <= 0) & (w - d > tol)
    assert not missed.any() and not false.any()
    return {"checked": int(ok.sum()), "caged": int((ok & (ref_margin > tol)).sum())}


# name: (shape, least number of configurations the grid finds clearly stretch-caged)
BRUTE_SHAPES = {
    "square": (S.square, 0),
    "facing_cups": (S.facing_cups, 5),
    "facing_brackets_rotated": (lambda: S.rotate(S.facing_brackets(), 0.3), 1),
    "barbed_pocket": (S.barbed_pocket, 50),
    "neck_middle": (neck_middle, 50),
    "interlocking_hooks": (S.interlocking_hooks, 0),
    "interlocking_combs": (S.interlocking_combs, 1),
    "three_blocks": (S.three_blocks, 0),
    "chamber8": (lambda: chamber(8), 1),
}


@pytest.mark.parametrize("name", list(BRUTE_SHAPES))
def test_brute_force(name: str) -> None:
    shape, least_caged = BRUTE_SHAPES[name]
    counts = brute_check(shape())
    assert counts["checked"] >= 250 and counts["caged"] >= least_caged


SWEEP = [*sorted(S.SHAPES), "neck_middle", *(f"chamber{s}" for s in range(12)), *(f"random{s}" for s in (46, 50, 52))]


@pytest.mark.slow
@pytest.mark.parametrize("name", SWEEP)
def test_brute_force_sweep(name: str) -> None:
    if name.startswith("chamber"):
        polys = chamber(int(name[7:]))
    elif name.startswith("random"):
        polys = S.random_object(int(name[6:]))
    else:
        polys = neck_middle() if name == "neck_middle" else S.SHAPES[name]()
    brute_check(polys, seed=len(name))


# ---------------------------------------------------------------------------------------------- invariance
INVARIANCE_SHAPES = ("facing_cups", "facing_brackets", "flask", "barbed_pocket", "interlocking_hooks", "mug")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(INVARIANCE_SHAPES),
    angle=st.floats(0, 2 * math.pi),
    shift=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    factor=st.floats(0.05, 20),
    start=st.integers(0, 7),
    reverse=st.booleans(),
    mirror=st.booleans(),
    perm=st.integers(0, 5),
)
def test_invariance(name, angle, shift, factor, start, reverse, mirror, perm) -> None:
    polys = S.SHAPES[name]()
    base = build(polys)
    C = free_configs(base, 200, seed=7)
    w0, d0, c0 = queries(base, C)

    def move(x):
        x = S.rotate(x, angle)
        x = S.reflect(x) if mirror else x
        return S.translate(S.scale(x, factor), shift)

    moved = move(polys)
    moved = S.permute_polygons(S.rotate_start(S.reverse_orientation(moved) if reverse else moved, start), perm)
    model = build(moved)
    w1, d1, c1 = queries(model, move(C))
    crit0 = sorted(c.d_minus * factor for c in base[2].cages)
    crit1 = sorted(c.d_minus for c in model[2].cages)
    assert np.allclose(crit1, crit0, rtol=1e-9, atol=0)
    assert np.allclose(d1, d0 * factor, rtol=1e-9, atol=0)
    assert np.array_equal(c1 >= 0, c0 >= 0)


# --------------------------------------------------------------------------------------- artifact, queries
def test_arrays_round_trip() -> None:
    obj, grid, m = build(S.interlocking_combs())
    a = {k: np.array(v) for k, v in m.arrays().items()}
    assert all(k.startswith("st_") for k in a)
    m2 = VertexPairStretch.from_arrays(a)
    C = free_configs((obj, grid, m), 2000, seed=4)
    for x, y in zip(m.query(grid, C[:, 0], C[:, 1]), m2.query(grid, C[:, 0], C[:, 1]), strict=True):
        assert np.array_equal(x, y)
    assert [c.to_dict() for c in m.cages] == [c.to_dict() for c in m2.cages]


def test_many_queries_on_a_large_object() -> None:
    """Queries are vectorized: 100k configurations on a 1,000-vertex object."""
    polys = [S.random_polygon(1000, seed=3, concavity=0.6)]
    model = build(polys)
    C = free_configs(model, 100_000, seed=5, grow=0.05)
    w, d, cid = queries(model, C)
    assert len(d) == len(C) and np.all(d <= w) and np.all((cid >= 0) == (d < w))
