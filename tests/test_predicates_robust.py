"""Point-in-object decided exactly on degenerate objects (issue 9): shapely is the reference away from the
boundary, and a finger on the boundary is free.

The families of tests/families.py (pixel staircases, 45° chamfers, combs, collinear runs, near-touching
components), each rotated by multiples of 45°, scaled from 1e-4 to 1e4 and moved to 1e6. On the same families
the two squeeze methods agree and d⁺ matches the brute force of tests/bruteforce.py. The compact sweep runs in
``make test``; the long one is marked slow.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from bruteforce import brute_force_with_tolerance
from families import FAMILIES, HOURGLASS, TRANSFORMS, chamfered_i_beam, transformed

import solver
from solver.geometry import make_object
from solver.predicates import build_edge_grid, strictly_inside


def _grid(polygons):
    obj = make_object(polygons)
    return obj, build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)


def _check_against_shapely(polygons, seed: int, n: int = 4000) -> None:
    obj, grid = _grid(polygons)
    x0, y0, x1, y1 = obj.bounds
    pad = 0.1 * max(x1 - x0, y1 - y0)
    rng = np.random.default_rng(seed)
    P = [rng.uniform([x0 - pad, y0 - pad], [x1 + pad, y1 + pad], (n, 2))]
    # points on the 45° diagonals and axis lines through the vertices, where luck used to decide
    V = obj.vertices
    t = rng.uniform(-1, 1, (len(V), 4)) * max(x1 - x0, y1 - y0)
    P += [V + t[:, :1] * [1, 1], V + t[:, 1:2] * [1, -1], V + t[:, 2:3] * [1, 0], V + t[:, 3:4] * [0, 1]]
    # the cells' reference points themselves
    P.append(grid.ref_points)
    P = np.concatenate(P)
    geom = obj.shapely()
    ref = shapely.contains_xy(geom, P[:, 0], P[:, 1])
    far = shapely.distance(geom.boundary, shapely.points(P)) > 1e-7 * obj.scale
    got = strictly_inside(grid, P)
    bad = np.flatnonzero(far & (got != ref))
    assert len(bad) == 0, f"{len(bad)} points decided wrongly, e.g. {P[bad[:3]].tolist()} (inside={ref[bad[:3]]})"
    # on the boundary a finger is free: every vertex, and the midpoints of axis-parallel edges (exact)
    W = obj.vertices[obj.nxt]
    axis = (V[:, 0] == W[:, 0]) | (V[:, 1] == W[:, 1])
    on = np.concatenate([V, ((V + W) / 2)[axis]])
    assert not strictly_inside(grid, on).any()


@pytest.mark.parametrize("factor, offset", TRANSFORMS)
@pytest.mark.parametrize("polygons", [HOURGLASS, chamfered_i_beam()], ids=["hourglass", "chamfered_i_beam"])
def test_issue_9_regressions(polygons, factor: float, offset: float) -> None:
    """The hourglass's finger at (-4.544, -3.897) is 0.35 outside the object: free, not in collision."""
    for k45 in range(8):
        _check_against_shapely(transformed(polygons, k45, factor, offset), seed=k45)
    if polygons is HOURGLASS:
        p = transformed(HOURGLASS, 0, factor, offset)
        obj, grid = _grid(p)
        finger = np.array([[-4.544, -3.897]]) * factor + offset
        assert not strictly_inside(grid, finger)[0]
        pair = [[finger[0], finger[0] + [0.0, 0.01 * factor]]]
        assert not solver.analyze(p, minimal=False).query(pair).in_collision[0]


def _in_range(polygons, name: str, offset: float) -> bool:
    """Whether the object is inside the input range; only a hair-thin gap far from the origin may fall below
    the precision of its coordinates (feature_too_small)."""
    try:
        make_object(polygons)
    except solver.OutOfRangeError as exc:
        assert exc.cause == "feature_too_small" and offset and name == "near_touching", exc
        return False
    return True


def _sweep(seeds: range, transforms, n: int, rotations: range = range(8)) -> None:
    for name, family in sorted(FAMILIES.items()):
        for seed in seeds:
            rng = np.random.default_rng(seed)
            base = family(rng)
            for factor, offset in transforms:
                for k45 in rotations:
                    polygons = transformed(base, k45, factor, offset)
                    if _in_range(polygons, name, offset):
                        _check_against_shapely(polygons, seed=seed * 8 + k45, n=n)


def test_point_in_object_families() -> None:
    _sweep(range(1), TRANSFORMS, 300, range(4))


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_point_in_object_families_long() -> None:
    """8 families × 12 draws × 6 scalings and offsets × 8 rotations: 4,608 objects."""
    _sweep(range(1, 13), TRANSFORMS, 2000)


# --- the two squeeze methods and the brute force on the same families --------------------------------------


def _points(C: np.ndarray, k45: int, factor: float, offset: float) -> np.ndarray:
    return np.array(transformed([C.reshape(-1, 2).tolist()], k45, factor, offset)[0]).reshape(C.shape)


def _configs(polygons, seed: int, n: int) -> np.ndarray:
    """Random pairs around the object and pairs next to every grasp; none within rounding of the boundary."""
    a = solver.analyze(polygons, minimal=False)
    lo, hi = a.object.vertices.min(axis=0), a.object.vertices.max(axis=0)
    C = [np.random.default_rng(seed).uniform(lo - 0.25 * (hi - lo), hi + 0.25 * (hi - lo), (n, 2, 2))]
    for cage in a.maximal_cages[:10]:
        u, v = np.array(cage.grasp.u), np.array(cage.grasp.v)
        C += [np.array([[u + s * (u - v), v + s * (v - u)]]) for s in (0.02, 0.1)]
    C = np.concatenate(C)
    near = shapely.distance(a.object.shapely().boundary, shapely.points(C.reshape(-1, 2))).reshape(-1, 2)
    return C[near.min(axis=1) > 1e-6 * a.object.scale]


def _methods_and_bruteforce(name: str, seed: int, motions, n: int = 60, R: float = 40.0) -> None:
    base = FAMILIES[name](np.random.default_rng(seed))
    C = _configs(base, seed, n)
    # a gap of 1e-7 is below the brute force's resolution (its grid cannot pass it): methods only
    check_bf = name != "near_touching"
    if check_bf:
        ref, _, tol, _ = brute_force_with_tolerance(base, C, R=R, minus=False)
    for k45, factor, offset in motions:
        polygons = transformed(base, k45, factor, offset)
        if not _in_range(polygons, name, offset):
            continue
        Ct = _points(C, k45, factor, offset)
        qa = solver.analyze(polygons, method="convex", minimal=False).query(Ct)
        qb = solver.analyze(polygons, method="edges", minimal=False).query(Ct)
        where = f"{name}#{seed} rotated {45 * k45}°, ×{factor:g}, +{offset:g}"
        np.testing.assert_array_equal(qa.in_collision, qb.in_collision, err_msg=where)
        ok = ~qa.in_collision
        np.testing.assert_allclose(qb.d_plus[ok], qa.d_plus[ok], rtol=1e-9, atol=1e-9 * factor, err_msg=where)
        np.testing.assert_array_equal(qa.squeeze_caged, qb.squeeze_caged, err_msg=where)
        if check_bf:
            np.testing.assert_array_equal(qa.in_collision, ~ref.valid, err_msg=where)
            finite = ok & np.isfinite(ref.d_plus)
            err = np.abs(qa.d_plus[finite] / factor - ref.d_plus[finite]) - tol[finite]
            assert (err <= 0).all(), f"{where}: d+ off the brute force by {err.max():.3g} beyond its tolerance"


MOTIONS = [(0, 1.0, 0.0), (1, 1e-4, 0.0), (2, 1e4, 0.0), (3, 1.0, 1e6), (5, 1e-2, 1e6)]


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_methods_and_bruteforce_on_families(name: str) -> None:
    _methods_and_bruteforce(name, 0, MOTIONS)


@pytest.mark.slow
@pytest.mark.timeout(3600)
@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_methods_and_bruteforce_on_families_long(name: str) -> None:
    motions = [(k, f, o) for k in range(8) for f, o in TRANSFORMS]
    for seed in range(1, 6):
        _methods_and_bruteforce(name, seed, motions, n=150)
