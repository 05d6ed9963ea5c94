"""Degenerate object families for the robustness tests (tests/test_predicates_robust.py).

Each family is a function ``(rng) -> polygons`` drawing one object: the inputs that make floating-point geometry
decide by luck — pixel-exact staircases (every pixel corner a vertex), 45° chamfers, axis-parallel combs, long
collinear runs, components a hair apart. :func:`transformed` applies the rigid motions and scalings of the
sweep: a rotation by a multiple of 45°, a scale factor, an offset.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import shapely
from shapes import rotate, scale, translate

__all__ = ["FAMILIES", "HOURGLASS", "chamfered_i_beam", "transformed", "TRANSFORMS"]

Polygons = list[list[list[float]]]

#: The hourglass of issue 9: the free wedges beside its waist were reported in collision.
HOURGLASS: Polygons = [[[5.3, -5.15], [0.15, 0.0], [5.3, 5.15], [-5.3, 5.15], [-0.15, 0.0], [-5.3, -5.15]]]


def _with_all_corners(poly: shapely.Polygon, step: float = 1.0) -> list[list[float]]:
    """The exterior ring with a vertex at every multiple of ``step`` along axis-parallel runs."""
    ring = np.asarray(shapely.segmentize(poly, step).exterior.coords)[:-1]
    return ring.tolist()


def pixel_disc(rng: np.random.Generator) -> Polygons:
    """A pixelised disc: staircases on all four sides, every pixel corner a vertex."""
    r = int(rng.integers(3, 12))
    boxes = []
    for j in range(-r, r):
        w = int(round(math.sqrt(max(r * r - (j + 0.5) ** 2, 0.0))))
        if w > 0:
            boxes.append(shapely.box(-w, j, w, j + 1))
    return [_with_all_corners(shapely.union_all(boxes))]


def staircase(rng: np.random.Generator) -> Polygons:
    """A Young-diagram staircase: columns of non-increasing random height, every pixel corner a vertex."""
    n = int(rng.integers(3, 14))
    heights = np.sort(rng.integers(1, 12, n))[::-1]
    poly = shapely.union_all([shapely.box(i, 0, i + 1, int(h)) for i, h in enumerate(heights)])
    return [_with_all_corners(poly)]


def chamfered_i_beam(rng: np.random.Generator | None = None) -> Polygons:
    """An I-beam with 45° chamfers where the web meets the flanges (a CAD profile)."""
    w, t, web, c = 10.0, 1.5, 1.0, 1.0
    if rng is not None:
        w, t, web = float(rng.integers(6, 14)), float(rng.integers(1, 3)), float(rng.integers(1, 3))
        c = float(rng.integers(1, 3)) * 0.5
    h = 10.0
    x = web / 2
    p = [
        [-w / 2, 0], [w / 2, 0], [w / 2, t], [x + c, t], [x, t + c], [x, h - t - c], [x + c, h - t],
        [w / 2, h - t], [w / 2, h], [-w / 2, h], [-w / 2, h - t], [-x - c, h - t], [-x, h - t - c],
        [-x, t + c], [-x - c, t], [-w / 2, t],
    ]  # fmt: skip
    return [p]


def hourglass(rng: np.random.Generator) -> Polygons:
    """Hourglasses with a random waist: long 45°-ish edges meeting at a thin neck."""
    a = float(rng.integers(2, 12))
    waist = float(rng.integers(1, 6)) * 0.05
    b = a - float(rng.integers(0, 2)) * 0.15
    return [[[a, -b], [waist, 0.0], [a, b], [-a, b], [-waist, 0.0], [-a, -b]]]


def chamfered_octagon(rng: np.random.Generator) -> Polygons:
    """A rectangle with 45° chamfers of random (integer) sizes at its four corners."""
    w, h = float(rng.integers(4, 12)), float(rng.integers(4, 12))
    c = [float(rng.integers(1, 3)) for _ in range(4)]
    return [[
        [c[0], 0], [w - c[1], 0], [w, c[1]], [w, h - c[2]], [w - c[2], h], [c[3], h], [0, h - c[3]], [0, c[0]],
    ]]  # fmt: skip


def comb(rng: np.random.Generator) -> Polygons:
    """An axis-parallel comb: teeth and gaps of integer widths, every unit a vertex on the spine."""
    teeth = int(rng.integers(2, 7))
    tooth, gap, length = int(rng.integers(1, 3)), int(rng.integers(1, 3)), int(rng.integers(2, 6))
    width = teeth * tooth + (teeth - 1) * gap
    boxes = [shapely.box(0, 0, width, 1)]
    boxes += [shapely.box(i * (tooth + gap), 1, i * (tooth + gap) + tooth, 1 + length) for i in range(teeth)]
    return [_with_all_corners(shapely.union_all(boxes))]


def collinear_runs(rng: np.random.Generator) -> Polygons:
    """A sawtooth on a long base: many collinear vertices, teeth at 45°."""
    n = int(rng.integers(3, 10))
    base = [[float(i), 0.0] for i in range(2 * n + 1)]
    top = []
    for i in range(n, 0, -1):
        top += [[2.0 * i, 2.0], [2.0 * i - 1, 3.0]]
    return [[*base, *top, [0.0, 2.0]]]


def near_touching(rng: np.random.Generator) -> Polygons:
    """Two or three unit squares a hair apart (gaps of 1e-7 to 1e-5 of their size), corners or sides facing."""
    gap = float(10.0 ** rng.uniform(-7, -5))
    a = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    b = [[1.0 + gap, 0.0], [2.0 + gap, 0.0], [2.0 + gap, 1.0], [1.0 + gap, 1.0]]
    c = [[1.0 + gap, 1.0 + gap], [2.0, 1.0 + gap], [2.0, 2.0], [1.0 + gap, 2.0]]
    return [a, b, c] if rng.integers(2) else [a, b]


FAMILIES: dict[str, Callable[[np.random.Generator], Polygons]] = {
    "pixel_disc": pixel_disc,
    "staircase": staircase,
    "chamfered_i_beam": chamfered_i_beam,
    "hourglass": hourglass,
    "chamfered_octagon": chamfered_octagon,
    "comb": comb,
    "collinear_runs": collinear_runs,
    "near_touching": near_touching,
}

#: (scale factor, offset) pairs of the sweep; every one combined with rotations by k·45°.
TRANSFORMS: list[tuple[float, float]] = [(1.0, 0.0), (1e-4, 0.0), (1e4, 0.0), (1.0, 1e6), (1e-2, 1e6), (1e4, 1e6)]


def transformed(polygons: Polygons, k45: int, factor: float, offset: float) -> Polygons:
    """``polygons`` rotated by k45·45° about the origin, scaled by ``factor``, then moved by (offset, offset)."""
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])  # 90° exactly, so axis-parallel edges stay axis-parallel
    p = [(np.asarray(q, dtype=float) @ np.linalg.matrix_power(quarter, (k45 // 2) % 4).T).tolist() for q in polygons]
    p = rotate(p, math.pi / 4) if k45 % 2 else p
    p = scale(p, factor) if factor != 1.0 else p
    return translate(p, (offset, offset)) if offset else p
