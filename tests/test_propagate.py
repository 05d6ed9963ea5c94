"""Kruskal's order (``bottleneck``) gives the min–max Dijkstra's values and cage roots exactly, on random graphs
(ties, costs a few ulps apart, negated costs, several sources with their own values, unreachable nodes), and on
pair graphs; the packed sort behind it is an exact argsort."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.propagate import argsort_values, bottleneck, bottleneck_dijkstra, bottleneck_pairs


def _graph(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 80))
    m = int(rng.integers(0, 4 * n))
    a, b = rng.integers(0, n, m), rng.integers(0, n, m)
    cost = rng.integers(0, 6, m).astype(float) if seed % 2 else rng.random(m)  # many ties, or none
    if seed % 7 == 0:  # distinct values that share their leading bits: the packed sort's cut keys tie
        near = 1.0 + rng.integers(0, 40, m) * np.finfo(float).eps
        cost = np.where(rng.random(m) < 0.8, near, rng.random(m) * 1e6)  # (a wide range: keys are cut)
    if seed % 3 == 0:
        cost = -cost  # the stretch problem propagates negated costs
    init = np.full(n, np.inf)
    src = rng.integers(0, n, int(rng.integers(0, 5)))
    init[src] = rng.integers(-2, 3, len(src)) if seed % 2 else 0.0
    if seed % 5 == 0 and len(src):
        init[src[0]] = -np.inf
    return n, a, b, cost, init, [0.0, 0.5, 1.0][seed % 3]


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_kruskal_equals_dijkstra(seed: int) -> None:
    n, a, b, cost, init, tol = _graph(seed)
    d1, r1 = bottleneck(n, a, b, cost, init, tol)
    d2, r2 = bottleneck_dijkstra(n, a, b, cost, init, tol)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(r1, r2)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_pair_graph_equals_explicit_graph(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r = int(rng.integers(1, 15))
    k = int(rng.integers(0, 2 * r))
    ca, cb = rng.integers(0, r, k), rng.integers(0, r, k)
    cost = rng.integers(0, 4, (k, r)).astype(float)
    n = r * (r + 1) // 2

    def tri(i, j):
        i, j = np.minimum(i, j), np.maximum(i, j)
        return i * r - (i * (i - 1)) // 2 + (j - i)

    C = np.arange(r)[None, :]
    a = tri(ca[:, None], C).ravel()
    b = tri(cb[:, None], C).ravel()
    init = np.full(n, np.inf)
    init[tri(np.arange(r), np.arange(r))] = 0.0
    d1, r1 = bottleneck_pairs(ca, cb, r, cost, init.copy(), 0.5)
    d2, r2 = bottleneck_dijkstra(n, a, b, cost.ravel(), init, 0.5)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(r1, r2)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_argsort_values_sorts_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 3000))
    x = [
        rng.standard_normal(n),
        rng.integers(-3, 4, n).astype(float),  # ties
        np.r_[1e-9, 1e9, 1.0 + rng.integers(-50, 50, n) * np.finfo(float).eps][:n],  # cut keys tie, values differ
        rng.choice([0.0, -0.0, np.inf, -np.inf, 1e-300, -1e-300, 5e300, 2.0], n),
    ][seed % 4]
    order = argsort_values(x)
    np.testing.assert_array_equal(np.sort(order), np.arange(n))
    np.testing.assert_array_equal(x[order], np.sort(x))
