"""Every method against the independent grid brute force (tests/bruteforce.py) on designed shapes.

Configurations: random pairs around each object, and pairs next to every grasp the solver reports (so caged
configurations are well represented). Agreement is within the oracle's tolerance rule
max(2.5 h, 2 |fine - coarse|); verdicts must agree wherever the brute force's margin exceeds it.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import shapely
from bruteforce import brute_force_with_tolerance
from shapes import PROBES, SHAPES

import solver

R = 45.0


@functools.cache
def _analysis(name: str, method: str) -> solver.Analysis:
    return solver.analyze(SHAPES[name](), method=method)


def _configs(name: str) -> np.ndarray:
    res = _analysis(name, "convex")
    lo = res.object.vertices.min(axis=0)
    hi = res.object.vertices.max(axis=0)
    pad = 0.25 * (hi - lo)
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    C = [rng.uniform(lo - pad, hi + pad, (120, 2, 2))]
    for cage in [*res.maximal_cages[:20], *res.minimal_cages[:20]]:
        u, v = np.array(cage.grasp.u), np.array(cage.grasp.v)
        d = (u - v) / max(cage.grasp.separation, 1e-12)
        squeeze = isinstance(cage, solver.MaximalCage)
        for s in (0.02, 0.1):
            step = s * res.object.scale * (1 if squeeze else -1)
            C.append(np.array([[u + step * d, v - step * d]]))
    C = np.concatenate(C)
    # a finger within rounding of the boundary is ambiguous between "on" and "inside": leave those out
    boundary = res.object.shapely().boundary
    near = shapely.distance(boundary, shapely.points(C.reshape(-1, 2))).reshape(-1, 2).min(axis=1)
    return C[near > 1e-9 * res.object.scale]


@functools.cache
def _reference(name: str):
    C = _configs(name)
    fine, _, tol_plus, tol_minus = brute_force_with_tolerance(SHAPES[name](), C, R=R)
    return C, fine, tol_plus, tol_minus


def _check(name: str, method: str, family: str) -> None:
    C, ref, tol_plus, tol_minus = _reference(name)
    q = _analysis(name, method).query(C)
    np.testing.assert_array_equal(q.in_collision, ~ref.valid)
    ok = ref.valid
    value = q.d_plus if family == "plus" else q.d_minus
    expect = ref.d_plus if family == "plus" else ref.d_minus
    tol = tol_plus if family == "plus" else tol_minus
    w = q.separation
    bad = []
    for k in np.flatnonzero(ok & np.isfinite(expect)):
        if abs(value[k] - expect[k]) > tol[k]:
            bad.append(f"#{k} u={C[k, 0].tolist()} v={C[k, 1].tolist()}: {value[k]:.6f} vs brute force {expect[k]:.6f}")
        margin = (expect[k] - w[k]) if family == "plus" else (w[k] - expect[k])
        caged = q.squeeze_caged[k] if family == "plus" else q.stretch_caged[k]
        if margin > tol[k] and not caged:
            bad.append(f"#{k}: brute force cages it by {margin:.4f} > tol {tol[k]:.4f}, solver does not")
    assert not bad, f"{name}/{method}/d_{family}: " + "; ".join(bad[:8])


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_convex_d_plus(name: str) -> None:
    _check(name, "convex", "plus")


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_edges_d_plus(name: str) -> None:
    _check(name, "edges", "plus")


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_stretch_d_minus(name: str) -> None:
    _check(name, "convex", "minus")


@pytest.mark.parametrize("probe", PROBES, ids=lambda p: f"{p.shape}-{p.u}")
@pytest.mark.parametrize("method", ["convex", "edges"])
def test_analytic_probes(probe, method: str) -> None:
    """Configurations whose d⁺ or d⁻ is known in closed form are answered exactly."""
    q = _analysis(probe.shape, method).query(probe.config[None])
    if probe.d_plus is not None:
        assert q.d_plus[0] == pytest.approx(probe.d_plus, rel=1e-9), probe.why
        assert q.squeeze_caged[0]
    if probe.d_minus is not None:
        assert q.d_minus[0] == pytest.approx(probe.d_minus, rel=1e-9), probe.why
        assert q.stretch_caged[0]
    assert math.isfinite(q.separation[0])
