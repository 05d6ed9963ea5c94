"""Exact path checks (Analysis.check_paths) and caged path planning (Analysis.plan_path), issue 10.

The verdicts are exact, so dense sampling of every path with Analysis.query must agree with them: a path
reported caged throughout has every sample caged in the reported cage, no sample before a reported first
violation is uncaged, and the configuration at the violation is not caged (or on the cage's boundary, to the
tolerance), or, for a collision, the finger goes into the object right after it. The convex-cell and edge-pair
methods give the same verdicts on the same paths. Analytic cases give the violation's parameter in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapes import SHAPES, dumbbell, facing_cups, random_object, random_polygon, rotate, translate
from walks import caged_walks, uniform_paths

import solver
from solver import InvalidConfigurationError
from solver.paths import COLLISION, NOT_CAGED, REACHED

METHODS = ("convex", "edges")


@pytest.fixture(scope="module")
def bells() -> dict[str, solver.Analysis]:
    return {m: solver.analyze(dumbbell(), method=m) for m in METHODS}


@pytest.fixture(scope="module")
def cups() -> solver.Analysis:
    return solver.analyze(facing_cups())


# ------------------------------------------------------------------------------------------- dense sampling
def _interp(W: np.ndarray, k: np.ndarray, t: np.ndarray) -> np.ndarray:
    return W[k] + t[:, None, None] * (W[k + 1] - W[k])


def _piece_margin(a: solver.Analysis, problem: str, C: np.ndarray) -> np.ndarray:
    """Margin of each configuration against its own piece's critical value (caged side positive)."""
    model = a.squeeze if problem == "squeeze" else a.stretch
    crit, _ = model.pieces(a.grid, C[:, 0], C[:, 1])
    w = np.hypot(*(C[:, 0] - C[:, 1]).T)
    return crit - w if problem == "squeeze" else w - crit


def assert_sampling_agrees(a: solver.Analysis, paths: np.ndarray, problem: str, samples: int = 120) -> None:
    """Dense sampling of every segment up to the first violation agrees with the exact verdicts."""
    res = a.check_paths(paths)
    V = getattr(res, problem)
    tol = 16 * a.object.tol
    P, K = paths.shape[:2]
    seg, vt = V.violation_segment, V.violation_t
    np.testing.assert_array_equal(V.caged_throughout, seg < 0)
    # every sample before the first violation, of every path, in one query
    i = np.repeat(np.arange(P), (K - 1) * samples)
    k = np.tile(np.repeat(np.arange(K - 1), samples), P)
    t = np.tile(np.linspace(0.0, 1.0, samples), P * (K - 1))
    keep = (seg[i] < 0) | (k < seg[i]) | ((k == seg[i]) & (t < vt[i] - 1e-9))
    i, k, t = i[keep], k[keep], t[keep]
    C = paths[i, k] + t[:, None, None] * (paths[i, k + 1] - paths[i, k])
    q = a.query(C)
    ids = q.maximal_cage_id if problem == "squeeze" else q.minimal_cage_id
    assert not q.in_collision.any(), i[q.in_collision][:3]
    wrong = (ids != V.cage_id[i]) | (ids < 0)
    if wrong.any():  # only configurations on the cage's boundary, to the tolerance, may disagree
        near = np.abs(_piece_margin(a, problem, C[wrong])) <= tol
        assert near.all(), (i[wrong][~near][:3], k[wrong][~near][:3], t[wrong][~near][:3], ids[wrong][:3])
    whole = V.caged_throughout[i]
    assert (V.min_margin[i[whole]] <= _piece_margin(a, problem, C[whole]) + tol).all()
    # the configuration at each violation
    for j in np.flatnonzero(seg >= 0):
        W, sj, tj, reason, cid = paths[j], int(seg[j]), vt[j], int(V.violation_reason[j]), V.cage_id[j]
        at = _interp(W, np.array([sj]), np.array([tj]))
        np.testing.assert_allclose(at[0, 0], V.violation_u[j], atol=1e-12)
        q0 = a.query(at)
        if reason == COLLISION:
            assert not res.collision_free[j]
            if not (sj == 0 and tj == 0 and q0.in_collision[0]):
                after = _interp(W, np.full(19, sj), np.linspace(tj, min(1.0, tj + 0.05), 20)[1:])
                assert a.query(after).in_collision.any(), j
            continue
        assert V.min_margin[j] == 0.0
        if sj == 0 and tj == 0 and reason == NOT_CAGED and cid < 0:
            assert not (q0.squeeze_caged if problem == "squeeze" else q0.stretch_caged)[0]
            continue
        ids0 = q0.maximal_cage_id if problem == "squeeze" else q0.minimal_cage_id
        assert ids0[0] != cid or abs(_piece_margin(a, problem, at)[0]) <= tol, (j, sj, tj, reason)


def _paths_for(a: solver.Analysis, problem: str, seed: int) -> np.ndarray:
    return np.concatenate([caged_walks(a, problem, 30, 6, seed, step=0.02), uniform_paths(a, 10, 6, seed)])


@pytest.mark.parametrize("angle", [0.0, 0.3])
@pytest.mark.parametrize("name", sorted(SHAPES))
def test_designed_shapes_sampling_and_methods_agree(name: str, angle: float) -> None:
    obj = rotate(SHAPES[name](), angle)
    A = {m: solver.analyze(obj, method=m) for m in METHODS}
    for problem in ("squeeze", "stretch"):
        paths = _paths_for(A["convex"], problem, 11)
        for m in METHODS:
            assert_sampling_agrees(A[m], paths, problem)
        a, b = (getattr(A[m].check_paths(paths), problem) for m in METHODS)
        np.testing.assert_array_equal(a.caged_throughout, b.caged_throughout)
        np.testing.assert_array_equal(a.violation_segment, b.violation_segment)
        np.testing.assert_array_equal(a.violation_reason, b.violation_reason)
        np.testing.assert_allclose(a.violation_t, b.violation_t, atol=1e-9)
        np.testing.assert_allclose(a.min_margin, b.min_margin, atol=1e-9)


@pytest.mark.parametrize("seed", [3, 8, 21])
def test_random_objects_methods_agree(seed: int) -> None:
    obj = random_object(seed)
    A = {m: solver.analyze(obj, method=m) for m in METHODS}
    paths = _paths_for(A["convex"], "squeeze", seed)
    a, b = (A[m].check_paths(paths).squeeze for m in METHODS)
    np.testing.assert_array_equal(a.caged_throughout, b.caged_throughout)
    np.testing.assert_array_equal(a.violation_reason, b.violation_reason)
    np.testing.assert_allclose(a.violation_t, b.violation_t, atol=1e-9)
    assert_sampling_agrees(A["edges"], paths, "squeeze")


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(40))
def test_random_objects_sweep(seed: int) -> None:
    """The long sweep: random objects and spiky polygons, both problems, sampling and method agreement."""
    obj = random_object(seed) if seed % 2 else [random_polygon(60 + 5 * seed, seed, concavity=0.85)]
    A = {m: solver.analyze(obj, method=m) for m in METHODS}
    for problem in ("squeeze", "stretch"):
        paths = _paths_for(A["convex"], problem, seed)
        for m in METHODS:
            assert_sampling_agrees(A[m], paths, problem, samples=200)
        a, b = (getattr(A[m].check_paths(paths), problem) for m in METHODS)
        np.testing.assert_array_equal(a.violation_reason, b.violation_reason)
        np.testing.assert_allclose(a.violation_t, b.violation_t, atol=1e-9)


# ------------------------------------------------------------------------------------------- analytic cases
@pytest.mark.parametrize("method", METHODS)
def test_dumbbell_sliding_along_the_bar(bells, method: str) -> None:
    """Fingers on the bar's two faces (on the boundary: allowed) slide; d⁺ = 1 in the whole cage."""
    a = bells[method]
    along = np.array([[[1.1, 0.6], [1.1, 0.4]], [[1.9, 0.6], [1.9, 0.4]], [[1.3, 0.6], [1.6, 0.4]]])
    # u slides right along the top face from x = 1.2 to 2.0, v left along the bottom one from 1.2 to 1.0:
    # w(t)² = t² + 0.2² reaches d⁺ = 1 at t = √0.96
    apart = np.array([[[1.2, 0.6], [1.2, 0.4]], [[2.0, 0.6], [1.0, 0.4]]])
    res = a.check_paths([along, apart])
    assert res.collision_free.tolist() == [True, True]
    sq = res.squeeze
    assert sq.caged_throughout.tolist() == [True, False]
    assert sq.cage_id[0] == sq.cage_id[1] >= 0
    assert sq.min_margin[0] == pytest.approx(1.0 - math.hypot(0.3, 0.2), abs=1e-12)
    assert sq.violation_segment[1] == 0 and sq.violation_reason[1] == REACHED
    assert sq.violation_t[1] == pytest.approx(math.sqrt(0.96), abs=1e-12)
    assert sq.min_margin[1] == 0.0
    rec = res.to_records()[1]["squeeze"]
    assert rec["first_violation"]["reason"] == "separation reached d_plus"
    assert rec["first_violation"]["u"] == pytest.approx([1.2 + 0.8 * math.sqrt(0.96), 0.6])


@pytest.mark.parametrize("method", METHODS)
def test_collisions(bells, method: str) -> None:
    a = bells[method]
    into = np.array([[[1.5, 0.65], [1.5, 0.35]], [[1.5, 0.55], [1.5, 0.35]]])  # u enters the bar at t = 1/2
    inside = np.array([[[1.5, 0.5], [1.5, 0.35]], [[1.5, 0.7], [1.5, 0.35]]])  # starts inside the bar
    res = a.check_paths([into, inside])
    assert res.collision_free.tolist() == [False, False]
    sq = res.squeeze
    assert sq.violation_reason[0] == COLLISION and sq.violation_t[0] == pytest.approx(0.5, abs=1e-12)
    assert sq.min_margin[0] == pytest.approx(0.7, abs=1e-12)  # caged before the collision
    assert sq.violation_reason[1] == COLLISION and sq.violation_t[1] == 0.0
    assert math.isnan(sq.min_margin[1]) and res.to_records()[1]["squeeze"]["min_margin"] is None
    assert res.stretch.violation_reason[1] == COLLISION


def test_facing_cups_stretch(cups) -> None:
    """Fingers deep in facing cups are stretch-caged while w > d⁻ = √(1.4² + 1.3²): u rising from the floor
    of the lower cup towards its mouth, w(t) = √(1.3² + (1.9 − 0.65 t)²), reaches d⁻ at t = 0.5 / 0.65."""
    a = cups
    d_minus = math.hypot(1.4, 1.3)
    rise = np.array([[[0.35, 0.35], [1.65, 2.25]], [[0.35, 1.0], [1.65, 2.25]]])
    floor = np.array([[[0.35, 0.35], [1.65, 2.25]], [[1.0, 0.3], [1.65, 2.25]], [[1.6, 0.35], [1.0, 2.3]]])
    res = a.check_paths([rise, floor])
    st = res.stretch
    assert st.cage_id[0] >= 0 and st.cage_id[0] == st.cage_id[1]
    assert a.minimal_cages[st.cage_id[0]].d_minus == pytest.approx(d_minus, abs=1e-12)
    assert st.violation_reason[0] == REACHED
    assert st.violation_t[0] == pytest.approx(0.5 / 0.65, abs=1e-9)
    assert res.to_records()[0]["stretch"]["first_violation"]["reason"] == "separation reached d_minus"
    assert st.caged_throughout[1]
    # the least margin is inside segment 1, at the closest approach: u − v = (−0.65 + 1.25 t, −1.95)
    assert st.min_margin[1] == pytest.approx(1.95 - d_minus, abs=1e-12)
    assert (st.min_margin_segment[1], st.min_margin_t[1]) == (1, pytest.approx(0.52, abs=1e-12))
    assert_sampling_agrees(a, np.stack([rise, rise]), "stretch")


@pytest.mark.parametrize("method", METHODS)
def test_rigid_motion_invariance(method: str) -> None:
    base = dumbbell()
    a0 = solver.analyze(base, method=method)
    paths = _paths_for(a0, "squeeze", 5)
    r0 = a0.check_paths(paths).squeeze
    angle, offset = 0.7, (3.0, -2.0)
    a1 = solver.analyze(translate(rotate(base, angle), offset), method=method)
    moved = translate(rotate(paths, angle), offset)
    r1 = a1.check_paths(moved).squeeze
    np.testing.assert_array_equal(r0.caged_throughout, r1.caged_throughout)
    np.testing.assert_array_equal(r0.violation_segment, r1.violation_segment)
    np.testing.assert_array_equal(r0.violation_reason, r1.violation_reason)
    np.testing.assert_allclose(r0.violation_t, r1.violation_t, atol=1e-7)
    np.testing.assert_allclose(r0.min_margin, r1.min_margin, atol=1e-9)


# ------------------------------------------------------------------------------------------- degenerate paths
@pytest.mark.parametrize("method", METHODS)
def test_degenerate_paths(bells, method: str) -> None:
    """Stationary segments, repeated waypoints, a single waypoint, fingers through object and cell vertices."""
    a = bells[method]
    still = np.array([[[1.5, 0.65], [1.5, 0.35]]] * 3)
    one = np.array([[[1.5, 0.65], [1.5, 0.35]]])
    corners = np.array([[[1.0, 0.6], [1.0, 0.4]], [[2.0, 0.6], [2.0, 0.4]], [[1.2, 0.6], [2.0, 0.4]]])
    only_u = np.array([[[1.5, 0.65], [1.5, 0.35]], [[1.9, 0.9], [1.5, 0.35]], [[1.1, 0.8], [1.5, 0.35]]])
    paths = [still, one, corners, only_u]
    res = a.check_paths(paths)
    assert res.collision_free.all()
    assert res.squeeze.caged_throughout.tolist() == [True, True, True, True]
    assert res.squeeze.min_margin[0] == pytest.approx(0.7)
    assert res.squeeze.min_margin[2] == pytest.approx(1.0 - math.hypot(0.8, 0.2))


@pytest.mark.parametrize("method", METHODS)
def test_ties(bells, method: str) -> None:
    """Events at the same t are decided one way: (1) u grazes the convex corner (2, 1) exactly when w reaches
    d⁺ = 1 (not a collision: w is what breaks); (2) u enters the right block exactly when w reaches 1 (the
    collision decides); (3) both fingers cross cell boundaries together (mirror motions)."""
    a = bells[method]
    graze = np.array([[[1.5, 0.9], [1.2, 0.4]], [[2.5, 1.1], [1.2, 0.4]]])
    enter = np.array([[[1.5, 0.7], [2.0 - math.sqrt(0.91), 0.4]], [[2.5, 0.7], [2.0 - math.sqrt(0.91), 0.4]]])
    mirror = np.array([[[1.1, 0.7], [1.1, 0.3]], [[1.9, 0.7], [1.9, 0.3]], [[1.5, 0.9], [1.5, 0.1]]])
    res = a.check_paths([graze, enter, mirror])
    sq = res.squeeze
    assert res.collision_free.tolist() == [True, False, True]
    assert sq.violation_reason[:2].tolist() == [REACHED, COLLISION]
    assert sq.violation_t[0] == pytest.approx(0.5, abs=1e-12)
    assert sq.violation_t[1] == pytest.approx(0.5, abs=1e-12)
    assert sq.caged_throughout[2] and sq.min_margin[2] == pytest.approx(0.2, abs=1e-12)
    assert (sq.min_margin_segment[2], sq.min_margin_t[2]) == (1, 1.0)


# ------------------------------------------------------------------------------------------- input and output
def test_input_forms_and_errors(bells) -> None:
    a = bells["convex"]
    p = np.array([[[1.2, 0.65], [1.2, 0.35]], [[1.8, 0.65], [1.8, 0.35]]])
    r1 = a.check_paths([p, p[:1]])
    r2 = a.check_paths(np.concatenate([p, p[:1]]), offsets=[0, 2, 3])
    r3 = a.check_paths(np.stack([p, p]))
    assert r1.to_records() == r2.to_records()
    assert r3.squeeze.caged_throughout.tolist() == [True, True]
    assert len(a.check_paths([])) == 0
    bad = p.copy()
    bad[1, 1, 0] = math.nan
    with pytest.raises(InvalidConfigurationError) as info:
        a.check_paths([p, bad])
    assert (info.value.path, info.value.waypoint) == (1, 1)
    assert "path 1, waypoint 1" in str(info.value)
    with pytest.raises(InvalidConfigurationError) as info:
        a.check_paths([p, p[:, 0]])
    assert info.value.path == 1
    with pytest.raises(InvalidConfigurationError) as info:
        a.check_paths([p, np.zeros((0, 2, 2))])
    assert info.value.path == 1
    with pytest.raises(InvalidConfigurationError):
        a.check_paths(np.concatenate([p, p]), offsets=[0, 3, 2, 4])
    with pytest.raises(InvalidConfigurationError):
        a.check_paths([[[["a", 1], [2, 3]]]])


@pytest.mark.parametrize("method", METHODS)
def test_loaded_artifacts_answer_the_same(bells, method: str) -> None:
    a = bells[method]
    back = solver.Analysis.from_bytes(a.to_bytes())
    paths = _paths_for(a, "squeeze", 4)
    assert a.check_paths(paths).to_records() == back.check_paths(paths).to_records()


def test_records_and_columns(bells) -> None:
    a = bells["convex"]
    paths = [np.array([[[1.2, 0.65], [1.2, 0.35]], [[2.0, 0.65], [1.0, 0.35]]])]
    res = a.check_paths(paths)
    rec = res.to_records()[0]
    assert list(rec) == ["collision_free", "squeeze", "stretch"]
    assert list(rec["squeeze"]) == ["caged_throughout", "maximal_cage_id", "first_violation", "min_margin",
                                    "min_margin_at"]  # fmt: skip
    assert list(rec["stretch"])[1] == "minimal_cage_id" and rec["stretch"]["minimal_cage_id"] is None
    assert list(rec["squeeze"]["first_violation"]) == ["segment", "t", "u", "v", "reason"]
    assert list(rec["squeeze"]["min_margin_at"]) == ["segment", "t", "u", "v"]
    cols = res.columns()
    assert all(isinstance(c, np.ndarray) and len(c) == 1 for c in cols.values())
    assert {"collision_free", "squeeze_caged_throughout", "squeeze_maximal_cage_id", "squeeze_first_violation_t",
            "stretch_minimal_cage_id", "squeeze_min_margin_u_x"} <= set(cols)  # fmt: skip
    only = solver.analyze(dumbbell(), minimal=False).check_paths(paths)
    assert only.stretch is None and only.to_records()[0]["stretch"] is None


# ------------------------------------------------------------------------------------------- planning
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", ["dumbbell", "h_shape", "plus", "mug", "interlocking_combs"])
def test_plans_pass_the_check(name: str, method: str) -> None:
    a = solver.analyze(rotate(SHAPES[name](), 0.3), method=method, minimal=False)
    C = caged_walks(a, "squeeze", 30, 6, 2, step=0.03).reshape(-1, 2, 2)
    q = a.query(C)
    caged = np.flatnonzero(q.squeeze_caged)
    rng = np.random.default_rng(1)
    found = 0
    for _ in range(12):
        i, j = rng.choice(caged, 2, replace=False)
        plan = a.plan_path(C[i], C[j])
        same = q.maximal_cage_id[i] == q.maximal_cage_id[j]
        assert plan.reason in (None, "different cages", "fingers exchanged"), plan.reason
        assert plan.found == (plan.reason is None)
        if not same:
            assert plan.reason == "different cages"
            continue
        if not plan.found:
            continue
        found += 1
        W = plan.waypoints
        np.testing.assert_array_equal(W[0], C[i])
        np.testing.assert_array_equal(W[-1], C[j])
        check = a.check_paths([W])
        assert check.collision_free[0] and check.squeeze.caged_throughout[0]
        assert check.squeeze.cage_id[0] == plan.cage_id
        assert plan.margin == pytest.approx(check.squeeze.min_margin[0])
        # the plan's margin is at least that of the straight motion, when that one is caged
        direct = a.check_paths([np.stack([C[i], C[j]])]).squeeze
        if direct.caged_throughout[0]:
            assert plan.margin >= direct.min_margin[0] - 1e-12
        assert_sampling_agrees(a, W[None], "squeeze", samples=60)
    assert found > 0


def test_plan_reasons(bells) -> None:
    a = bells["convex"]
    s = [[1.2, 0.65], [1.2, 0.35]]
    assert a.plan_path(s, [[1.2, 0.35], [1.2, 0.65]]).reason == "fingers exchanged"
    assert a.plan_path(s, [[5, 5], [1.2, 0.35]]).reason == "goal not caged"
    assert a.plan_path([[5, 5], [1.2, 0.35]], s).reason == "start not caged"
    assert a.plan_path([[1.5, 0.5], [1.2, 0.35]], s).reason == "start in collision"
    assert a.plan_path(s, [[1.5, 0.5], [1.2, 0.35]]).reason == "goal in collision"
    p = a.plan_path(s, s)
    assert p.found and len(p.waypoints) == 2 and p.margin == pytest.approx(0.7)
    d = p.to_dict()
    assert set(d) == {"found", "problem", "reason", "cage_id", "goal_cage_id", "waypoints", "margin"}
    with pytest.raises(InvalidConfigurationError):
        a.plan_path([[1, 2]], s)
    with pytest.raises(ValueError):
        a.plan_path(s, s, problem="wiggle")


def test_plan_stretch(cups) -> None:
    """Facing cups: from one diagonal of the pockets to the other (the same minimal cage, other nodes)."""
    s = np.array([[0.35, 0.35], [1.65, 2.25]])
    g = np.array([[1.6, 0.4], [0.4, 2.2]])
    p = cups.plan_path(s, g, "stretch")
    assert p.found and p.cage_id == p.goal_cage_id >= 0
    check = cups.check_paths([p.waypoints])
    assert check.collision_free[0] and check.stretch.caged_throughout[0] and check.stretch.cage_id[0] == p.cage_id
    assert p.margin == pytest.approx(check.stretch.min_margin[0]) and p.margin > 0
    assert_sampling_agrees(cups, p.waypoints[None], "stretch", samples=60)
    assert cups.plan_path(s, g[::-1], "stretch").reason == "fingers exchanged"
    assert cups.plan_path(s, [[5, 5], [6, 6]], "stretch").reason == "goal not caged"


@pytest.mark.parametrize("name", ["barbed_pocket", "flask", "facing_brackets", "interlocking_combs"])
def test_stretch_plans_pass_the_check(name: str) -> None:
    a = solver.analyze(rotate(SHAPES[name](), 0.3))
    lo, hi = a.object.vertices.min(axis=0), a.object.vertices.max(axis=0)
    C = np.random.default_rng(0).uniform(lo, hi, (40000, 2, 2))
    q = a.query(C)
    caged = np.flatnonzero(q.stretch_caged)
    rng = np.random.default_rng(1)
    found = 0
    for _ in range(8):
        i = rng.choice(caged)
        j = rng.choice(caged[q.minimal_cage_id[caged] == q.minimal_cage_id[i]])
        plan = a.plan_path(C[i], C[j], "stretch")
        assert plan.reason in (None, "fingers exchanged"), plan.reason
        if plan.found:
            found += 1
            check = a.check_paths([plan.waypoints]).stretch
            assert check.caged_throughout[0] and check.cage_id[0] == plan.cage_id
            assert plan.margin == pytest.approx(check.min_margin[0])
        else:
            assert a.plan_path(C[i], C[j][::-1], "stretch").found
    assert found > 0
