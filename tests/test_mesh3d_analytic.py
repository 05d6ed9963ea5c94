"""Analytic 3D cases: values derived by hand, at several mesh resolutions.

- **Biconcave disc** (rim thickness 1, a spherical dimple in each face leaving 0.2 at the centre): fingers in the
  two dimples are caged with d⁺ = 1, the rim thickness. They can leave the dimples only by sliding outward on
  either side until the disc is 1 thick (the flat annulus) and then around the rim; any other route has one
  finger out of its dimple while the other is still in its own, farther apart than 1. Fingers beyond the rim
  thickness apart, or on one side, are not caged (d⁺ = w).
- **Pocket plate** (thickness T, a square pocket in each face, rim at least T wide): fingers in the two pockets
  have d⁺ = T. When the second finger leaves its pocket the first is above the plate (separation ≥ T) or has
  gone round the rim (≥ the rim width ≥ T); sliding both to a pocket wall, climbing it and going round the edge
  costs exactly T. A through-hole farther than T from the pockets (genus 1) changes nothing.
- **Convex bodies** never cage: d⁺ = w everywhere.
"""

from __future__ import annotations

import numpy as np
import pytest

import solver
from tests.shapes3d import biconcave_disc, box, combine, icosphere, pocket_plate, transform

# fingers in the two dimples of the disc (any resolution: the dimple surface is below |z| = 0.15 there)
DIMPLE_U = np.array([[0.0, 0.0, 0.2], [0.3, -0.2, 0.3], [-0.4, 0.1, 0.25], [0.2, 0.2, 0.35]])
DIMPLE_V = np.array([[0.0, 0.0, -0.2], [-0.1, 0.3, -0.3], [0.3, 0.0, -0.4], [0.25, 0.15, -0.3]])


@pytest.mark.parametrize("n_theta, n_rings", [(8, 2), (16, 3), (24, 5)])
def test_biconcave_disc_is_caged_at_its_rim_thickness(n_theta, n_rings):
    res = solver.analyze_mesh(biconcave_disc(n_theta, n_rings))
    cages = res.maximal_cages
    assert len(cages) == 1
    assert cages.critical[0] == pytest.approx(1.0, abs=1e-9)
    assert cages.separation[0] == pytest.approx(0.2, abs=1e-9)  # the dimples' centres
    q = res.query(DIMPLE_U, DIMPLE_V)
    assert not q.in_collision.any()
    np.testing.assert_allclose(q.d_plus, 1.0, atol=1e-9)
    assert q.squeeze_caged.all() and (q.maximal_cage_id == 0).all()
    # not caged: farther apart than the rim, on one side, or at the rim
    U = np.array([[1.8, 0.0, 0.6], [0.0, 0.0, 0.3], [0.0, 0.0, 0.7], [2.1, 0.0, 0.0]])
    V = np.array([[1.8, 0.0, -0.6], [0.0, 0.0, 0.9], [0.0, 0.0, -0.7], [-2.1, 0.0, 0.0]])
    q = res.query(U, V)
    assert not q.squeeze_caged.any()
    np.testing.assert_array_equal(q.d_plus, q.separation)
    # inside the disc: collision, no values
    q = res.query(np.array([[[1.7, 0.0, 0.3], [0.0, 0.0, 0.3]]]))
    assert q.in_collision[0] and np.isnan(q.d_plus[0])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_pocket_plate_is_caged_at_its_thickness(k):
    res = solver.analyze_mesh(pocket_plate(T=1.0, t=0.2, a=1.0, b=3.0, k=k))
    assert len(res.maximal_cages) == 1
    assert res.maximal_cages.critical[0] == pytest.approx(1.0, abs=1e-9)
    assert res.maximal_cages.separation[0] == pytest.approx(0.2, abs=1e-9)
    rng = np.random.default_rng(k)
    U = np.column_stack([rng.uniform(-0.95, 0.95, (200, 2)), rng.uniform(0.11, 0.5, 200)])
    V = np.column_stack([rng.uniform(-0.95, 0.95, (200, 2)), rng.uniform(-0.5, -0.11, 200)])
    q = res.query(U, V)
    inside = q.separation < 1.0
    assert inside.sum() > 10
    np.testing.assert_allclose(q.d_plus[inside], 1.0, atol=1e-9)
    assert q.squeeze_caged[inside].all()
    np.testing.assert_array_equal(q.d_plus[~inside], q.separation[~inside])


def test_genus_one_plate_and_two_bodies():
    plate = pocket_plate(T=1.0, t=0.2, a=1.0, b=4.0, hole=True)
    m = solver.make_mesh(*plate)
    assert m.n_bodies == 1
    res = solver.analyze_mesh(m)
    assert res.maximal_cages.critical.tolist() == pytest.approx([1.0], abs=1e-9)
    # two bodies: a disc (d+ = 1) and a thinner plate far away (d+ = 0.8)
    V2, F2 = pocket_plate(T=0.8, t=0.2, a=1.0, b=2.0)
    res = solver.analyze_mesh(combine(biconcave_disc(12, 2), (transform(V2, t=(8.0, 0.0, 0.0)), F2)))
    assert res.counts["bodies"] == 2
    assert sorted(res.maximal_cages.critical.tolist()) == pytest.approx([0.8, 1.0], abs=1e-9)
    q = res.query(np.array([[[0.0, 0.0, 0.2], [0.0, 0.0, -0.2]], [[8.0, 0.0, 0.2], [8.0, 0.0, -0.2]]]))
    np.testing.assert_allclose(q.d_plus, [1.0, 0.8], atol=1e-9)
    assert q.maximal_cage_id[0] != q.maximal_cage_id[1]


@pytest.mark.parametrize("shape", ["icosphere", "box", "long_box"])
def test_convex_bodies_never_cage(shape):
    V, F = {"icosphere": icosphere(2), "box": box(k=2), "long_box": box((3.0, 1.0, 0.3))}[shape]
    res = solver.analyze_mesh((V, F))
    assert len(res.maximal_cages) == 0
    rng = np.random.default_rng(0)
    C = rng.uniform(-2, 2, (2000, 2, 3))
    q = res.query(C)
    free = ~q.in_collision
    assert free.sum() > 1000
    np.testing.assert_array_equal(q.d_plus[free], q.separation[free])
    assert not q.squeeze_caged.any()
