"""The 3D answers do not depend on the frame or on how the mesh is written down."""

from __future__ import annotations

import numpy as np
import pytest

import solver
from tests.shapes3d import biconcave_disc, pocket_plate, transform


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _configs(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    dimples = np.stack(
        [np.column_stack([rng.uniform(-0.5, 0.5, (60, 2)), rng.uniform(0.2, 0.45, 60)]),
         np.column_stack([rng.uniform(-0.5, 0.5, (60, 2)), rng.uniform(-0.45, -0.2, 60)])], axis=1,
    )  # fmt: skip
    return np.concatenate([dimples, rng.uniform(-3, 3, (300, 2, 3))])


@pytest.mark.parametrize("shape", ["disc", "plate"])
def test_rigid_motions_and_scaling(shape):
    V, F = biconcave_disc(12, 3) if shape == "disc" else pocket_plate(k=2)
    C = _configs()
    base = solver.analyze_mesh((V, F))
    qb = base.query(C)
    for seed, s, t in ((1, 1.0, (0.0, 0.0, 0.0)), (2, 2.5, (10.0, -3.0, 7.0)), (3, 0.01, (1e3, 0.0, -2e2))):
        R = _rotation(seed)
        res = solver.analyze_mesh((transform(V, R, t, s), F))
        q = res.query(transform(C.reshape(-1, 3), R, t, s).reshape(C.shape))
        np.testing.assert_array_equal(q.in_collision, qb.in_collision)
        free = ~q.in_collision
        np.testing.assert_allclose(q.d_plus[free], s * qb.d_plus[free], rtol=1e-9)
        np.testing.assert_array_equal(q.squeeze_caged, qb.squeeze_caged)
        assert len(res.maximal_cages) == len(base.maximal_cages)
        np.testing.assert_allclose(res.maximal_cages.critical, s * base.maximal_cages.critical, rtol=1e-9)
        np.testing.assert_allclose(res.maximal_cages.margin, s * base.maximal_cages.margin, rtol=1e-9)
    assert qb.squeeze_caged.sum() >= 30


def test_face_order_vertex_order_and_rotation_of_faces():
    V, F = biconcave_disc(12, 3)
    rng = np.random.default_rng(5)
    perm_v = rng.permutation(len(V))
    inv = np.argsort(perm_v)
    V2 = V[perm_v]
    F2 = inv[F][rng.permutation(len(F))]
    F2 = np.take_along_axis(F2, (rng.integers(0, 3, len(F2))[:, None] + np.arange(3)) % 3, axis=1)
    m1, m2 = solver.make_mesh(V, F), solver.make_mesh(V2, F2)
    for a, b in zip(m1.canonical(), m2.canonical(), strict=True):
        np.testing.assert_array_equal(a, b)
    assert m1.digest() == m2.digest()
    assert m1.digest() != solver.make_mesh(transform(V, t=(1e-9, 0, 0)), F).digest()
    C = _configs(1)
    q1 = solver.analyze_mesh(m1).query(C)
    r2 = solver.analyze_mesh(m2)
    q2 = r2.query(C)
    np.testing.assert_array_equal(q1.in_collision, q2.in_collision)
    np.testing.assert_allclose(q1.d_plus, q2.d_plus, rtol=1e-12)
    np.testing.assert_array_equal(q1.squeeze_caged, q2.squeeze_caged)
    assert r2.maximal_cages.critical.tolist() == pytest.approx([1.0])
