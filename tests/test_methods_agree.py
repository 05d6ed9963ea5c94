"""The two independent squeeze methods, edge pairs (Ch. IV–V) and convex cells (Ch. VII), agree exactly.

Both are exact, so on every configuration their d⁺ must match to rounding (1e-9 relative) and their verdicts
and cage structure must coincide; a disagreement points at a missing transition in the edge-pair graph.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapes import SHAPES, random_object, random_polygon, rotate

import solver


def _agree(polygons, seed: int, n: int = 400) -> None:
    a = solver.analyze(polygons, method="convex", minimal=False)
    b = solver.analyze(polygons, method="edges", minimal=False)
    lo = a.object.vertices.min(axis=0)
    hi = a.object.vertices.max(axis=0)
    pad = 0.3 * (hi - lo)
    rng = np.random.default_rng(seed)
    C = rng.uniform(lo - pad, hi + pad, (n, 2, 2))
    # add configurations next to every grasp so that caged configurations are tested too
    extra = []
    for cage in a.maximal_cages[:50]:
        u, v = np.array(cage.grasp.u), np.array(cage.grasp.v)
        for s in (1e-3, 0.05):
            extra.append([u + s * (u - v), v + s * (v - u)])
    if extra:
        C = np.concatenate([C, np.array(extra)])
    qa, qb = a.query(C), b.query(C)
    np.testing.assert_array_equal(qa.in_collision, qb.in_collision)
    ok = ~qa.in_collision
    np.testing.assert_allclose(qb.d_plus[ok], qa.d_plus[ok], rtol=1e-9, atol=1e-12 * a.object.scale)
    # the same cages in the same order: count, critical values, grasps, separations and margins, row by row
    ta, tb = a.maximal_cages, b.maximal_cages
    assert len(ta) == len(tb)
    atol = 1e-12 * a.object.scale
    for column in ("critical", "separation", "margin", "grasp_u", "grasp_v"):
        np.testing.assert_allclose(getattr(tb, column), getattr(ta, column), rtol=1e-9, atol=atol, err_msg=column)
    # so one cage is the same cage, of the same id, in both: caged configurations get the same ids
    caged = ok & qa.squeeze_caged
    np.testing.assert_array_equal(qa.maximal_cage_id[caged], qb.maximal_cage_id[caged])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1))
def test_random_objects(seed: int) -> None:
    _agree(random_object(seed), seed)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(20, 120))
def test_random_spiky_polygons(seed: int, n: int) -> None:
    _agree([random_polygon(n, seed, concavity=0.85)], seed, n=300)


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(sorted(SHAPES)), angle=st.sampled_from([0.0, np.pi / 2, np.pi / 4, 0.3, np.pi]))
def test_designed_shapes_and_rotations(name: str, angle: float) -> None:
    """Axis-aligned shapes (where the literal thesis fails) and their rotations."""
    _agree(rotate(SHAPES[name](), angle), 7)
