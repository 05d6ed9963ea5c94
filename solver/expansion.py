"""Exact floating-point expansion arithmetic (Shewchuk, "Adaptive precision floating-point arithmetic and fast
robust geometric predicates", 1997): the arithmetic under the exact predicates of :mod:`solver.predicates`.

An *expansion* is a sum of doubles that do not overlap, stored smallest magnitude first; its sign is the sign of
its last (largest) non-zero component. ``two_sum`` and ``two_product`` return a double result and its exact
rounding error, so sums and products of doubles can be carried exactly. These are numba functions, callable
from the solver's kernels; the exact paths allocate small arrays and are meant for the rare inputs that a
floating-point filter cannot decide.

Exactness holds barring overflow and underflow: every product formed must stay in the normal range (|x| below
about 1e150 per coordinate keeps products of two or three coordinates representable; subnormal products lose
the guarantee). :mod:`solver.geometry` bounds the input range accordingly.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["EPSILON", "two_sum", "two_product", "grow_expansion", "expansion_sign", "exact_sum_sign"]

#: The unit roundoff of float64, 2⁻⁵³ (Shewchuk's ε).
EPSILON = 2.0**-53
_SPLITTER = 2.0**27 + 1.0

_jit = nb.njit(cache=True, nogil=True, fastmath=False)


@_jit
def two_sum(a: float, b: float) -> tuple[float, float]:
    """(x, y) with x = fl(a + b) and x + y = a + b exactly (Knuth's Two-Sum)."""
    x = a + b
    bvirt = x - a
    avirt = x - bvirt
    return x, (a - avirt) + (b - bvirt)


@_jit
def _split(a: float) -> tuple[float, float]:
    """(hi, lo) with hi + lo = a, each with at most 26 significant bits (Dekker/Veltkamp)."""
    c = _SPLITTER * a
    abig = c - a
    hi = c - abig
    return hi, a - hi


@_jit
def two_product(a: float, b: float) -> tuple[float, float]:
    """(x, y) with x = fl(a · b) and x + y = a · b exactly (Dekker's Two-Product)."""
    x = a * b
    ahi, alo = _split(a)
    bhi, blo = _split(b)
    err1 = x - ahi * bhi
    err2 = err1 - alo * bhi
    err3 = err2 - ahi * blo
    return x, alo * blo - err3


@_jit
def grow_expansion(e: np.ndarray, m: int, b: float) -> int:
    """Add the double ``b`` to the expansion ``e[:m]`` in place (zero components eliminated); the new length.

    ``e`` must have room for ``m + 1`` components. Shewchuk's Grow-Expansion: the result is again
    non-overlapping and ordered by increasing magnitude.
    """
    q = b
    k = 0
    for i in range(m):
        q, h = two_sum(q, e[i])
        if h != 0.0:
            e[k] = h
            k += 1
    if q != 0.0 or k == 0:
        e[k] = q
        k += 1
    return k


@_jit
def expansion_sign(e: np.ndarray, m: int) -> float:
    """-1.0, 0.0 or 1.0: the sign of the expansion ``e[:m]`` (its largest component's)."""
    for i in range(m - 1, -1, -1):
        if e[i] > 0.0:
            return 1.0
        if e[i] < 0.0:
            return -1.0
    return 0.0


@_jit
def exact_sum_sign(terms: np.ndarray) -> float:
    """The exact sign of the sum of the doubles in ``terms`` (any order)."""
    e = np.zeros(terms.shape[0] + 1)
    m = 0
    for i in range(terms.shape[0]):
        if terms[i] != 0.0:
            m = grow_expansion(e, m, terms[i])
    return expansion_sign(e, m)
