"""The 3D convex-cell solver against the independent lattice brute force (tests/bruteforce3d.py).

Tolerance: the oracle's rule, |d⁺ − brute force| <= max(2.5 h, 2 |fine − coarse|). Coarse lattices by default
(small meshes); finer ones behind ``-m slow``.
"""

from __future__ import annotations

import numpy as np
import pytest

import solver
from tests.bruteforce3d import brute_force_with_tolerance
from tests.shapes3d import biconcave_disc, pocket_plate


def _configs(seed: int, n: int, lo, hi) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(lo, hi, (n, 2, 3))


def _check(V, F, C, h):
    res = solver.analyze_mesh((V, F))
    q = res.query(C)
    free = ~q.in_collision
    fine, coarse, tol = brute_force_with_tolerance(V, F, C[:, 0], C[:, 1], h)
    ok = free & np.isfinite(fine)
    assert ok.sum() >= 0.8 * free.sum()
    err = np.abs(q.d_plus[ok] - fine[ok])
    bad = err > tol[ok]
    assert not bad.any(), (C[ok][bad][:5], q.d_plus[ok][bad][:5], fine[ok][bad][:5], tol[ok][bad][:5])
    return q, fine, tol, ok


def test_pocket_plate_against_brute_force():
    V, F = pocket_plate(T=1.0, t=0.2, a=0.5, b=1.6)
    rng = np.random.default_rng(0)
    pockets = np.stack(
        [np.column_stack([rng.uniform(-0.45, 0.45, (40, 2)), rng.uniform(0.15, 0.45, 40)]),
         np.column_stack([rng.uniform(-0.45, 0.45, (40, 2)), rng.uniform(-0.45, -0.15, 40)])], axis=1,
    )  # fmt: skip
    C = np.concatenate([pockets, _configs(1, 60, [-2.0, -2.0, -1.0], [2.0, 2.0, 1.0])])
    q, fine, tol, ok = _check(V, F, C, h=0.3)
    caged = q.squeeze_caged & ok
    assert caged.sum() >= 20  # the pocket configurations are caged in both
    assert (fine[caged] > q.separation[caged]).all()


def test_biconcave_disc_against_brute_force():
    V, F = biconcave_disc(8, 2)
    rng = np.random.default_rng(2)
    dimples = np.stack(
        [np.column_stack([rng.uniform(-0.4, 0.4, (30, 2)), rng.uniform(0.25, 0.45, 30)]),
         np.column_stack([rng.uniform(-0.4, 0.4, (30, 2)), rng.uniform(-0.45, -0.25, 30)])], axis=1,
    )  # fmt: skip
    C = np.concatenate([dimples, _configs(3, 60, [-2.5, -2.5, -1.0], [2.5, 2.5, 1.0])])
    q, fine, tol, ok = _check(V, F, C, h=0.35)
    assert (q.squeeze_caged & ok).sum() >= 20


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["plate", "disc"])
def test_against_finer_brute_force(shape):
    if shape == "plate":
        V, F = pocket_plate(T=1.0, t=0.2, a=0.5, b=1.6, k=2)
        C = _configs(4, 200, [-1.0, -1.0, -0.6], [1.0, 1.0, 0.6])
    else:
        V, F = biconcave_disc(12, 3)
        C = _configs(5, 200, [-1.6, -1.6, -0.7], [1.6, 1.6, 0.7])
    _check(V, F, C, h=0.2)
