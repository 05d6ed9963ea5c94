"""Exact orientation predicates against rational arithmetic, on inputs a plain float formula gets wrong."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from solver.expansion import exact_sum_sign, grow_expansion, two_product, two_sum
from solver.predicates import orient2d, orient3d


def _sign(x: Fraction | float) -> int:
    return int(x > 0) - int(x < 0)


def _orient2d_q(a, b, c) -> int:
    ax, ay, bx, by, cx, cy = (Fraction(float(x)) for x in (*a, *b, *c))
    return _sign((ax - cx) * (by - cy) - (ay - cy) * (bx - cx))


def _orient3d_q(a, b, c, d) -> int:
    m = [[Fraction(float(p[i])) - Fraction(float(d[i])) for i in range(3)] for p in (a, b, c)]
    det = (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )
    return _sign(det)


def test_two_sum_and_two_product_are_exact() -> None:
    rng = np.random.default_rng(0)
    for a, b in rng.normal(size=(500, 2)) * 10.0 ** rng.integers(-30, 30, (500, 2)):
        x, y = two_sum(a, b)
        assert Fraction(x) + Fraction(y) == Fraction(a) + Fraction(b)
        x, y = two_product(a, b)
        assert Fraction(x) + Fraction(y) == Fraction(a) * Fraction(b)


def test_expansion_sum_sign() -> None:
    rng = np.random.default_rng(1)
    for _ in range(300):
        t = rng.normal(size=int(rng.integers(1, 20))) * 10.0 ** rng.integers(-20, 20)
        t = np.concatenate([t, -t[: len(t) // 2]])  # cancellation
        rng.shuffle(t)
        assert exact_sum_sign(t) == _sign(sum(Fraction(float(x)) for x in t))
    e = np.zeros(4)
    m = grow_expansion(e, 0, 1.0)
    m = grow_expansion(e, m, 1e-30)
    m = grow_expansion(e, m, -1.0)
    assert m == 1 and e[0] == 1e-30


def _near_collinear(rng: np.random.Generator, n: int) -> list[tuple]:
    """Triples on a line through two random points, the third moved by a few ulps (or not at all)."""
    out = []
    for _ in range(n):
        a, b = rng.uniform(-1, 1, (2, 2)) * 10.0 ** rng.integers(-6, 7)
        t = rng.uniform(-2, 3)
        c = a + t * (b - a)
        c = c + rng.integers(-2, 3, 2) * np.spacing(np.abs(c))
        out.append((a, b, c))
    return out


def test_orient2d_exact_sign() -> None:
    rng = np.random.default_rng(2)
    wrong = 0
    for a, b, c in _near_collinear(rng, 3000):
        exact = _orient2d_q(a, b, c)
        assert _sign(orient2d(*a, *b, *c)) == exact
        naive = (a[0] - c[0]) * (b[1] - c[1]) - (a[1] - c[1]) * (b[0] - c[0])
        wrong += _sign(naive) != exact
    assert wrong > 100  # the inputs are hard: a plain float formula gets many of them wrong


@pytest.mark.parametrize("offset", [0.0, 1e6, -3.3e12])
def test_orient2d_on_45_degree_lines(offset: float) -> None:
    """Points on x = y (and a shifted copy) are collinear exactly where rational arithmetic says so."""
    xs = np.linspace(-5.0, 5.0, 41) + offset
    for x0, x1, x2 in np.random.default_rng(3).choice(xs, (400, 3)):
        a, b, c = (x0, x0), (x1, x1 + 0.0), (x2, x2)
        assert _sign(orient2d(*a, *b, *c)) == _orient2d_q(a, b, c) == 0
        c2 = (x2, np.nextafter(x2, np.inf))
        assert _sign(orient2d(*a, *b, *c2)) == _orient2d_q(a, b, c2)


def test_orient3d_exact_sign() -> None:
    rng = np.random.default_rng(4)
    wrong = 0
    for _ in range(1500):
        a, b, c = rng.uniform(-1, 1, (3, 3)) * 10.0 ** rng.integers(-4, 5)
        s, t = rng.uniform(-1, 2, 2)
        d = a + s * (b - a) + t * (c - a)
        d = d + rng.integers(-2, 3, 3) * np.spacing(np.abs(d))
        exact = _orient3d_q(a, b, c, d)
        assert _sign(orient3d(*a, *b, *c, *d)) == exact
        m = np.array([a - d, b - d, c - d])
        naive = (
            m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
            - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
            + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
        )
        wrong += _sign(naive) != exact
    assert wrong > 50


def test_orient_conventions() -> None:
    assert orient2d(0, 0, 1, 0, 0, 1) > 0  # c left of a->b
    assert orient2d(0, 0, 1, 0, 0, -1) < 0
    assert orient3d(0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -1) > 0  # d below the CCW triangle abc
    assert orient3d(0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1) < 0
    assert orient3d(0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 7, 0) == 0
