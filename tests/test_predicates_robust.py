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


def _sweep(seeds: range, transforms, n: int) -> None:
    for name, family in sorted(FAMILIES.items()):
        for seed in seeds:
            rng = np.random.default_rng(seed)
            base = family(rng)
            for factor, offset in transforms:
                for k45 in range(8):
                    polygons = transformed(base, k45, factor, offset)
                    try:
                        make_object(polygons)
                    except solver.OutOfRangeError as exc:
                        # only a hair-thin gap far from the origin may fall below the coordinates' precision
                        assert exc.cause == "feature_too_small" and offset and name == "near_touching", exc
                        continue
                    _check_against_shapely(polygons, seed=seed * 8 + k45, n=n)


def test_point_in_object_families() -> None:
    _sweep(range(2), TRANSFORMS, 500)


@pytest.mark.slow
def test_point_in_object_families_long() -> None:
    _sweep(range(2, 40), TRANSFORMS, 3000)
