"""Test objects for two-finger caging: plain lists of polygons (lists of [x, y]), plus rigid-motion helpers.

Every object is a list of pairwise disjoint simple polygons, vertices not repeated at the end, in no
particular orientation (use :func:`ccw` / :func:`reverse_orientation` to control it). :data:`SHAPES` maps a
name to a zero-argument constructor; :data:`CONVEX` names the shapes without any cage. :data:`PROBES` holds
configurations whose d⁺ or d⁻ follows from a short geometric argument (see each ``why``).

Motion helpers take either an object (list of polygons) or an array of points of shape (..., 2) — for
example configurations (M, 2, 2) — and return the same kind, so an object and its queries move together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar, overload

import numpy as np
import shapely

__all__ = [
    "Polygon",
    "Object",
    "Probe",
    "SHAPES",
    "CONVEX",
    "PROBES",
    "validate",
    "is_valid_object",
    "ccw",
    "rect",
    "union_of_rects",
    "regular_polygon",
    "triangle",
    "square",
    "hexagon",
    "convex_random",
    "dumbbell",
    "h_shape",
    "i_beam",
    "plus",
    "comb",
    "c_ring",
    "hook",
    "mug",
    "u_shape",
    "facing_cups",
    "facing_brackets",
    "barbed_pocket",
    "flask",
    "two_squares",
    "block_ring",
    "three_blocks",
    "interlocking_combs",
    "interlocking_hooks",
    "random_polygon",
    "random_object",
    "rotate",
    "translate",
    "scale",
    "reflect",
    "reverse_orientation",
    "rotate_start",
    "permute_polygons",
]

Polygon = list[list[float]]
Object = list[Polygon]
PointsOrObject = TypeVar("PointsOrObject", np.ndarray, list)


# ------------------------------------------------------------------------------------------- validation
def validate(polygons: Sequence[Sequence[Sequence[float]]]) -> None:
    """Raise ValueError unless every polygon is simple (>= 3 vertices) and the polygons are pairwise disjoint."""
    polys = []
    for k, p in enumerate(polygons):
        if len(p) < 3:
            raise ValueError(f"polygon {k} has fewer than 3 vertices")
        g = shapely.Polygon(np.asarray(p, dtype=float))
        if not g.is_valid or g.area <= 0:
            raise ValueError(f"polygon {k} is not simple: {shapely.is_valid_reason(g)}")
        polys.append(g)
    for a in range(len(polys)):
        for b in range(a + 1, len(polys)):
            if polys[a].intersects(polys[b]):
                raise ValueError(f"polygons {a} and {b} touch or overlap")


def is_valid_object(polygons: Sequence[Sequence[Sequence[float]]]) -> bool:
    """True when :func:`validate` accepts the object."""
    try:
        validate(polygons)
    except ValueError:
        return False
    return True


def _signed_area(p: Sequence[Sequence[float]]) -> float:
    q = np.asarray(p, dtype=float)
    x, y = q[:, 0], q[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def ccw(polygons: Sequence[Sequence[Sequence[float]]]) -> Object:
    """The object with every polygon counter-clockwise."""
    return [_as_list(p if _signed_area(p) > 0 else p[::-1]) for p in polygons]


def _as_list(p: Sequence[Sequence[float]]) -> Polygon:
    return [[float(x), float(y)] for x, y in p]


# ---------------------------------------------------------------------------------------------- builders
def rect(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    """Axis-aligned rectangle, counter-clockwise."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def union_of_rects(*rects: tuple[float, float, float, float]) -> Polygon:
    """The outline of a union of rectangles that must form one simple polygon (no holes)."""
    g = shapely.union_all([shapely.box(*r) for r in rects])
    if not isinstance(g, shapely.Polygon) or len(g.interiors):
        raise ValueError("rectangles do not form one simple polygon")
    g = shapely.simplify(shapely.normalize(g), 0.0)  # drops collinear vertices
    ring = np.asarray(g.exterior.coords)[:-1]
    return ccw([ring.round(12).tolist()])[0]


def regular_polygon(n: int, r: float = 1.0, center: tuple[float, float] = (0.0, 0.0), phase: float = 0.0) -> Polygon:
    """Regular n-gon of circumradius r."""
    t = phase + 2 * math.pi * np.arange(n) / n
    return np.stack([center[0] + r * np.cos(t), center[1] + r * np.sin(t)], axis=1).tolist()


def triangle() -> Object:
    """A scalene triangle: convex, so d⁺ = d⁻ = w everywhere."""
    return [[[0.0, 0.0], [2.0, 0.0], [0.7, 1.5]]]


def square() -> Object:
    """The unit square: convex."""
    return [rect(0.0, 0.0, 1.0, 1.0)]


def hexagon() -> Object:
    """A regular hexagon: convex."""
    return [regular_polygon(6, 1.0, phase=0.1)]


def convex_random(n: int = 9, seed: int = 0) -> Object:
    """Convex hull of n random points (at least 3 hull vertices)."""
    rng = np.random.default_rng(seed)
    hull = shapely.MultiPoint(rng.uniform(-1, 1, (max(n, 3), 2))).convex_hull
    return [np.asarray(hull.exterior.coords)[:-1].tolist()]


def dumbbell(bar: float = 0.2) -> Object:
    """Two unit squares joined by a bar of thickness ``bar``: fingers above and below the bar are caged."""
    lo, hi = 0.5 - bar / 2, 0.5 + bar / 2
    return [union_of_rects((0, 0, 1, 1), (1, lo, 2, hi), (2, 0, 3, 1))]


def h_shape() -> Object:
    """An H: two posts 0.3 x 1.6 joined by a crossbar; a finger in each pocket is squeeze-caged."""
    return [union_of_rects((0, 0, 0.3, 1.6), (0.3, 0.65, 1.3, 0.95), (1.3, 0, 1.6, 1.6))]


def i_beam() -> Object:
    """An I-beam: wide flanges, thin web; fingers either side of the web are squeeze-caged."""
    return [union_of_rects((0, 0, 1.8, 0.25), (0.8, 0.25, 1.0, 1.35), (0, 1.35, 1.8, 1.6))]


def plus() -> Object:
    """A plus sign of arm width 0.4 (the oracle's ``plus``); fingers in opposite corners are caged."""
    return [union_of_rects((-1, -0.2, 1, 0.2), (-0.2, -1, 0.2, 1))]


def comb(teeth: int = 4, tooth: float = 0.2, gap: float = 0.3, length: float = 1.0) -> Object:
    """A comb: a base bar with ``teeth`` teeth; fingers in neighbouring gaps are squeeze-caged."""
    width = teeth * tooth + (teeth - 1) * gap
    rects = [(0.0, 0.0, width, 0.3)]
    rects += [(k * (tooth + gap), 0.3, k * (tooth + gap) + tooth, 0.3 + length) for k in range(teeth)]
    return [union_of_rects(*rects)]


def c_ring(r_out: float = 1.0, r_in: float = 0.7, gap: float = 0.9, n: int = 24) -> Object:
    """A C: an annulus with an opening of angle ``gap`` (radians) on the +x side — a handle around a pocket.

    A finger inside can only leave through the opening, flying off the boundary across free space.
    """
    t = np.linspace(gap / 2, 2 * math.pi - gap / 2, n)
    outer = np.stack([r_out * np.cos(t), r_out * np.sin(t)], axis=1)
    inner = np.stack([r_in * np.cos(t[::-1]), r_in * np.sin(t[::-1])], axis=1)
    return [np.concatenate([outer, inner]).tolist()]


def hook() -> Object:
    """A J-hook: a stem with a curled end whose tip points back at the stem, leaving a narrow mouth."""
    return [union_of_rects((0, 0, 0.25, 2.0), (0.25, 0, 1.3, 0.25), (1.05, 0.25, 1.3, 1.2), (0.6, 0.95, 1.05, 1.2))]


def mug() -> Object:
    """A mug: a body with a loop-like handle whose upper arm stops short of the body (a 0.15 slot).

    A finger in the handle's pocket escapes only through the slot next to the body.
    """
    return [union_of_rects((0, 0, 1, 1.2), (1, 0.15, 1.6, 0.3), (1.45, 0.3, 1.6, 1.0), (1.15, 0.85, 1.45, 1.0))]


def u_shape() -> Object:
    """The oracle's U (walls 0.45): fingers on both sides of the bottom are squeeze-caged (d⁺ = 0.45√2)."""
    return [union_of_rects((0, 0, 1.8, 0.45), (0, 0.45, 0.45, 1.6), (1.35, 0.45, 1.8, 1.6))]


def _cup(x0: float, y0: float, width: float, depth: float, wall: float, up: bool) -> Polygon:
    if up:
        return union_of_rects(
            (x0, y0, x0 + width, y0 + wall),
            (x0, y0, x0 + wall, y0 + depth),
            (x0 + width - wall, y0, x0 + width, y0 + depth),
        )
    top = y0 + depth
    return union_of_rects(
        (x0, top - wall, x0 + width, top), (x0, y0, x0 + wall, top), (x0 + width - wall, y0, x0 + width, top)
    )


def facing_cups(width: float = 2.0, depth: float = 1.0, wall: float = 0.3, gap: float = 0.6) -> Object:
    """Two cups whose mouths face each other across ``gap`` (the oracle's ``cups_vertical`` by default).

    Fingers deep in the two pockets are stretch-caged: d⁻ = √((width − 2 wall)² + (gap + depth − wall)²).
    """
    return [_cup(0, 0, width, depth, wall, up=True), _cup(0, depth + gap, width, depth, wall, up=False)]


def facing_brackets(height: float = 2.0, arm: float = 0.6, wall: float = 0.2, gap: float = 0.8) -> Object:
    """Two brackets "[ ]" facing each other: a chamber open only at the gaps between the arm tips."""
    left = union_of_rects((0, 0, wall, height), (wall, 0, wall + arm, wall), (wall, height - wall, wall + arm, height))
    x1 = 2 * (wall + arm) + gap
    right = union_of_rects(
        (x1 - wall, 0, x1, height),
        (x1 - wall - arm, 0, x1 - wall, wall),
        (x1 - wall - arm, height - wall, x1 - wall, height),
    )
    return [left, right]


def barbed_pocket() -> Object:
    """A pocket with a narrow mouth (0.2 wide channel) whose lips end in barbs pointing into the pocket.

    The barb tips are convex vertices both of whose edges recede from a finger deep in the pocket — the
    configuration where escapes around a convex tip matter for d⁻.
    """
    return [
        [
            [0, 0],
            [2, 0],
            [2, 1.8],
            [1.1, 1.8],
            [1.1, 1.2],
            [1.35, 1.55],
            [1.75, 1.55],
            [1.75, 0.25],
            [0.25, 0.25],
            [0.25, 1.55],
            [0.65, 1.55],
            [0.9, 1.2],
            [0.9, 1.8],
            [0, 1.8],
        ]
    ]


def flask() -> Object:
    """The oracle's flask: a chamber with a 0.25 neck off-centre; d⁻ of fingers at both ends = √(1.95² + 0.6²)."""
    return [
        [
            [0, 0],
            [3.0, 0],
            [3.0, 1.1],
            [1.3, 1.1],
            [1.3, 1.4],
            [1.05, 1.4],
            [1.05, 0.85],
            [2.75, 0.85],
            [2.75, 0.25],
            [0.25, 0.25],
            [0.25, 0.85],
            [0.8, 0.85],
            [0.8, 1.4],
            [0.55, 1.4],
            [0.55, 1.1],
            [0, 1.1],
        ]
    ]


def two_squares(gap: float = 0.4) -> Object:
    """Two unit squares ``gap`` apart: no cage (fingers in the slot can slide out of it)."""
    return [rect(0, 0, 1, 1), rect(1 + gap, 0, 2 + gap, 1)]


def block_ring(n: int = 6, radius: float = 1.0, size: float = 0.55, slot: float = 0.12) -> Object:
    """n blocks on a circle with narrow slots between them: a finger inside and one outside are caged.

    Each block is an isosceles trapezoid between two rays from the centre; consecutive blocks leave a
    parallel-sided slot of width ``slot``.
    """
    polys = []
    r_in, r_out = radius - size / 2, radius + size / 2
    for k in range(n):
        lo, hi = 2 * math.pi * (k - 0.5) / n, 2 * math.pi * (k + 0.5) / n  # the slots' centre rays
        d_lo, d_hi = np.array([math.cos(lo), math.sin(lo)]), np.array([math.cos(hi), math.sin(hi)])
        n_lo, n_hi = np.array([-d_lo[1], d_lo[0]]), np.array([d_hi[1], -d_hi[0]])  # normals into block k
        off_lo, off_hi = n_lo * slot / 2, n_hi * slot / 2
        pts = [r_in * d_lo + off_lo, r_in * d_hi + off_hi, r_out * d_hi + off_hi, r_out * d_lo + off_lo]
        polys.append(np.asarray(pts).round(12).tolist())
    return polys


def three_blocks() -> Object:
    """Three separate blocks around a central chamber with three narrow (0.15) exits."""
    return [rect(0, 0, 2.0, 0.3), rect(0, 0.45, 0.3, 1.8), union_of_rects((0.45, 1.5, 2.0, 1.8), (1.7, 0.45, 2.0, 1.5))]


def interlocking_combs() -> Object:
    """Two combs whose teeth interleave without touching (0.1 clearance)."""
    lower = union_of_rects((0, 0, 2.1, 0.3), (0, 0.3, 0.3, 1.3), (0.9, 0.3, 1.2, 1.3), (1.8, 0.3, 2.1, 1.3))
    upper = union_of_rects((0, 1.4, 2.1, 1.7), (0.4, 0.4, 0.8, 1.4), (1.3, 0.4, 1.7, 1.4))
    return [lower, upper]


def interlocking_hooks() -> Object:
    """Two L-hooks, each tip inside the other's pocket (like hands clasped), not touching."""
    a = union_of_rects((0, 0, 0.25, 1.5), (0.25, 0, 1.6, 0.25), (1.35, 0.25, 1.6, 0.8))
    b = union_of_rects((0.45, 0.45, 0.7, 1.5), (0.7, 1.25, 2.0, 1.5), (1.75, 0.45, 2.0, 1.25))
    return [a, b]


# -------------------------------------------------------------------------------------------- random
def random_polygon(n: int, seed: int, concavity: float = 0.7, *, min_angle: float = 0.25) -> Polygon:
    """A simple star-shaped polygon around the origin with n vertices (radial random).

    Angles are sorted uniform random (spacing at least ``min_angle`` times the mean spacing); radii are
    ``1 − concavity·U`` with U uniform in [0, 1), so large ``concavity`` gives deep notches. Star-shaped
    with strictly increasing angles implies simple. Counter-clockwise.
    """
    if n < 3 or not 0.0 <= concavity < 1.0:
        raise ValueError("need n >= 3 and 0 <= concavity < 1")
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.0, 1.0, n)
    gaps = 2 * math.pi / n * (min_angle + (1.0 - min_angle) * n * w / w.sum())
    t = rng.uniform(0, 2 * math.pi) + np.cumsum(gaps)
    r = 1.0 - concavity * rng.uniform(0.0, 1.0, n)
    pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1).round(6)
    poly = pts.tolist()
    validate([poly])
    return poly


def spiky_star(n: int, valley: float = 0.2) -> Polygon:
    """The cage-rich family: a regular star of n vertices (n even), spikes at radius 1 and a deep valley at
    radius ``valley`` between every pair of spikes. Every two valleys facing each other across the centre
    form a maximal cage, so the number of cages grows as n² (124,250 at n = 1,000). Counter-clockwise.
    """
    if n < 6 or n % 2:
        raise ValueError("need an even n >= 6")
    t = 2 * math.pi * np.arange(n) / n
    r = np.where(np.arange(n) % 2 == 0, 1.0, valley)
    return np.stack([r * np.cos(t), r * np.sin(t)], axis=1).tolist()


def spiky_arc(n: int, spiky: int, valley: float = 0.2) -> Polygon:
    """A star whose first ``spiky`` vertices (even) alternate between radius 1 and ``valley`` over the arc
    they span at the spacing of an n-gon, the other n − spiky on the unit circle: n vertices with about
    (spiky/2)²/2 maximal cages (2,000 vertices and 102,376 cages for spiky = 900). Counter-clockwise."""
    if spiky < 6 or spiky % 2 or n < spiky + 3:
        raise ValueError("need an even spiky >= 6 and n >= spiky + 3")
    t = 2 * math.pi * np.arange(n) / n
    r = np.where((np.arange(n) < spiky) & (np.arange(n) % 2 == 1), valley, 1.0)
    return np.stack([r * np.cos(t), r * np.sin(t)], axis=1).tolist()


def facing_combs(n: int) -> Object:
    """The stretch stress family of ``bench/bench_stretch.py``: two combs whose teeth face each other across a
    gap, rotated by 0.1 rad — about n/8 pockets facing n/8 others, so many minimal cages (n vertices in all,
    to within 8)."""
    teeth = max(2, (n - 8) // 8)

    def one(y0: float, up: bool) -> Polygon:
        rects = [shapely.box(0, y0, 0.3 * teeth + 0.1, y0 + 0.3)]
        for k in range(teeth + 1):
            x = 0.3 * k
            rects.append(shapely.box(x, y0 + 0.3, x + 0.1, y0 + 0.8) if up else shapely.box(x, y0 - 0.5, x + 0.1, y0))
        return np.asarray(shapely.union_all(rects).exterior.coords)[:-1].tolist()

    return rotate([one(0.0, True), one(1.6, False)], 0.1)  # tooth tips 0.3 apart


def random_object(seed: int, *, max_polygons: int = 3, concavity: float = 0.7) -> Object:
    """1 to ``max_polygons`` disjoint random polygons (5–12 vertices each), at least 0.15 apart."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, max_polygons + 1))
    placed: list[Polygon] = []
    geoms: list[shapely.Polygon] = []
    attempts = 0
    while len(placed) < k:
        attempts += 1
        if attempts > 1000:
            raise RuntimeError("could not place disjoint polygons")
        p = np.asarray(random_polygon(int(rng.integers(5, 13)), int(rng.integers(2**31)), concavity))
        p = p * rng.uniform(0.45, 0.9) + rng.uniform(-0.9, 0.9, 2) * (k > 1)
        g = shapely.Polygon(p)
        if all(g.distance(o) >= 0.15 for o in geoms):
            placed.append(p.round(6).tolist())
            geoms.append(g)
    validate(placed)
    return placed


# ------------------------------------------------------------------------------------------- motions
@overload
def _map(obj: np.ndarray, f: Callable[[np.ndarray], np.ndarray]) -> np.ndarray: ...
@overload
def _map(obj: list, f: Callable[[np.ndarray], np.ndarray]) -> list: ...
def _map(obj, f):
    """Apply a point map to an array (..., 2) or to every polygon of an object."""
    if isinstance(obj, np.ndarray):
        return f(obj.astype(float))
    return [f(np.asarray(p, dtype=float)).tolist() for p in obj]


def rotate(obj: PointsOrObject, angle: float, center: Sequence[float] = (0.0, 0.0)) -> PointsOrObject:
    """Rotate by ``angle`` radians about ``center``."""
    c, s = math.cos(angle), math.sin(angle)
    m = np.array([[c, -s], [s, c]])
    o = np.asarray(center, dtype=float)
    return _map(obj, lambda p: (p - o) @ m.T + o)


def translate(obj: PointsOrObject, offset: Sequence[float]) -> PointsOrObject:
    """Translate by ``offset``."""
    d = np.asarray(offset, dtype=float)
    return _map(obj, lambda p: p + d)


def scale(obj: PointsOrObject, factor: float, center: Sequence[float] = (0.0, 0.0)) -> PointsOrObject:
    """Scale by ``factor`` > 0 about ``center`` (d⁺ and d⁻ scale by the same factor)."""
    o = np.asarray(center, dtype=float)
    return _map(obj, lambda p: (p - o) * factor + o)


def reflect(obj: PointsOrObject, axis: int = 0) -> PointsOrObject:
    """Mirror across the y axis (axis=0: x → −x) or the x axis (axis=1); flips every polygon's orientation."""
    sign = np.array([-1.0, 1.0]) if axis == 0 else np.array([1.0, -1.0])
    return _map(obj, lambda p: p * sign)


def reverse_orientation(polygons: Sequence[Sequence[Sequence[float]]]) -> Object:
    """Every polygon's vertex order reversed (same object)."""
    return [_as_list(p[::-1]) for p in polygons]


def rotate_start(polygons: Sequence[Sequence[Sequence[float]]], k: int = 1) -> Object:
    """Every polygon's vertex list rolled so that it starts k vertices later (same object)."""
    return [_as_list(list(p[k % len(p) :]) + list(p[: k % len(p)])) for p in polygons]


def permute_polygons(polygons: Sequence[Sequence[Sequence[float]]], perm: Sequence[int] | int = 0) -> Object:
    """The polygons in another order: an explicit permutation, or a seed for a random one."""
    if isinstance(perm, int):
        perm = np.random.default_rng(perm).permutation(len(polygons)).tolist()
    if sorted(perm) != list(range(len(polygons))):
        raise ValueError("not a permutation of the polygons")
    return [_as_list(polygons[i]) for i in perm]


# ------------------------------------------------------------------------------------ registry, probes
SHAPES: dict[str, Callable[[], Object]] = {
    "triangle": triangle,
    "square": square,
    "hexagon": hexagon,
    "convex_random": convex_random,
    "dumbbell": dumbbell,
    "h_shape": h_shape,
    "i_beam": i_beam,
    "plus": plus,
    "comb": comb,
    "c_ring": c_ring,
    "hook": hook,
    "mug": mug,
    "u_shape": u_shape,
    "facing_cups": facing_cups,
    "facing_brackets": facing_brackets,
    "barbed_pocket": barbed_pocket,
    "flask": flask,
    "two_squares": two_squares,
    "block_ring": block_ring,
    "three_blocks": three_blocks,
    "interlocking_combs": interlocking_combs,
    "interlocking_hooks": interlocking_hooks,
}

CONVEX = ("triangle", "square", "hexagon", "convex_random")


@dataclass(frozen=True)
class Probe:
    """A configuration of a named shape with an analytic d⁺ and/or d⁻ (None: not known analytically)."""

    shape: str
    u: tuple[float, float]
    v: tuple[float, float]
    d_plus: float | None
    d_minus: float | None
    why: str

    @property
    def config(self) -> np.ndarray:
        return np.array([self.u, self.v], dtype=float)


PROBES: tuple[Probe, ...] = (
    Probe(
        "facing_cups",
        (0.35, 0.35),
        (1.65, 2.25),
        None,
        math.hypot(1.4, 1.3),
        "one finger must cross its cup's mouth at a lip corner while the other is at best in the far "
        "bottom corner of the other pocket: √(1.4² + (0.6 + 0.7)²)",
    ),
    Probe("facing_cups", (1.6, 0.4), (0.4, 2.2), None, math.hypot(1.4, 1.3), "same cage, other diagonal"),
    Probe(
        "flask",
        (0.3, 0.55),
        (2.7, 0.55),
        None,
        math.hypot(1.95, 0.6),
        "the left finger leaves through the neck entrance (0.8, 0.85) while the right one waits in the "
        "far corner (2.75, 0.25); escaping by the right finger is worse",
    ),
    Probe(
        "dumbbell",
        (1.5, 0.65),
        (1.5, 0.35),
        1.0,
        None,
        "the fingers must pass around a unit block; they can do so at separation 1 along its far side",
    ),
    Probe(
        "u_shape",
        (0.9, 0.5),
        (0.9, -0.05),
        0.45 * math.sqrt(2),
        None,
        "both fingers slide to a bottom corner of the U, where the wall is crossed at the diagonal 0.45√2",
    ),
    Probe(
        "plus",
        (0.35, 0.35),
        (-0.35, -0.35),
        math.hypot(1.2, 0.4),
        None,
        "fingers in opposite corners: one finger rounds an arm's tip (-1, -0.2) while the other waits in the "
        "inner corner (0.2, 0.2); the oracle's exact value",
    ),
    Probe(
        "h_shape",
        (0.8, 1.2),
        (0.8, 0.4),
        math.hypot(0.3, 0.95),
        None,
        "one finger climbs over a post's top corner (0, 1.6) while the other waits high in the other pocket "
        "at the crossbar's corner (0.3, 0.65)",
    ),
    Probe(
        "i_beam",
        (0.5, 0.8),
        (1.3, 0.8),
        math.hypot(1.0, 0.25),
        None,
        "one finger rounds a flange's end (0, 1.6) while the other waits under that flange against the web "
        "at (1.0, 1.35)",
    ),
    Probe(
        "barbed_pocket",
        (0.3, 0.3),
        (1.7, 1.5),
        None,
        math.hypot(0.85, 0.95),
        "a finger leaves past a barb tip (the mouth is the segment between the tips) while the other waits "
        "in the pocket's far bottom corner",
    ),
    Probe(
        "facing_brackets",
        (0.3, 0.3),
        (2.1, 1.7),
        None,
        math.hypot(1.4, 1.6),
        "a finger leaves through a 0.8 gap between arm tips, at best at the tip's inner corner, while the "
        "other waits in the chamber's opposite corner",
    ),
)
