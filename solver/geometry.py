"""The object model: k >= 1 disjoint simple polygons, possibly with holes, validated and normalized.

Every algorithm in the solver works on a :class:`CagingObject`: the vertices of all polygons concatenated
polygon by polygon, each polygon counter-clockwise (interior on the left of every edge), with repeated and
collinear vertices removed. Edge ``i`` runs from vertex ``i`` to vertex ``nxt[i]``.

Holes. A hole is a bounded component of the free space: a finger inside it (or on its boundary) is *trapped*,
the object cannot escape whatever the other finger does. Fingers outside every hole can never reach one, so
their answers are those of the object with its holes filled: ``polygons`` (and ``vertices``, ``nxt``, …) are
the *filled* polygons, on which every caging algorithm runs unchanged, and ``holes`` (clockwise rings, the
material on the left) only decide which fingers are trapped and which are in collision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LinearRing, MultiPolygon, Polygon

from .errors import InvalidObjectError, LimitExceededError, OutOfRangeError
from .expansion import EPSILON
from .predicates import EPS_REL

__all__ = [
    "CagingObject",
    "make_object",
    "DEFAULT_MAX_VERTICES",
    "DEFAULT_ARC_TOLERANCE",
    "COORDINATE_LIMIT",
    "SIZE_MIN",
    "FEATURE_MIN_REL",
    "FEATURE_MIN_ULPS",
    "FINGER_RADIUS_MAX_REL",
    "check_coordinates",
]

DEFAULT_MAX_VERTICES = 100_000
#: Disc fingers: the grown object's arcs are replaced by inscribed chords whose sagitta is at most this
#: fraction of the finger radius (so the polygonal object lies inside the exact grown object by at most
#: ``DEFAULT_ARC_TOLERANCE * finger_radius``).
DEFAULT_ARC_TOLERANCE = 1e-3

# --- the input range ---------------------------------------------------------------------------------------
# Inside these bounds every product and square the solver forms stays a normal double, so the exact predicates
# (solver.expansion) are exact and the tolerance EPS_REL * size separates real features from rounding. Objects
# outside are refused (OutOfRangeError, naming the cause) rather than answered by luck.

#: Every coordinate (of the object, and of the fingers in a query) and the finger radius are at most this in
#: magnitude (``overflow`` beyond).
COORDINATE_LIMIT = 1e60
#: The object's size (its bounding-box diagonal) is at least this (``underflow`` below).
SIZE_MIN = 1e-60
#: Every edge, and every gap between two edges that do not share a vertex, is at least this fraction of the
#: object's size ...
FEATURE_MIN_REL = 1e-8
#: ... and at least this many units in the last place of the object's largest coordinate (an object far from
#: the origin is resolved only to the precision of its coordinates).
FEATURE_MIN_ULPS = 64.0
#: The finger radius is at most this multiple of the object's size (``radius_too_large`` beyond: the grown
#: object would be a disc whose features are lost to rounding).
FINGER_RADIUS_MAX_REL = 1e6


@dataclass(frozen=True, eq=False)
class CagingObject:
    """A validated planar object: CCW simple polygons, pairwise disjoint (the filled outlines), and per polygon
    its holes as CW rings, pairwise disjoint and strictly inside it (``holes[i]``: the holes of polygon ``i``;
    ``()`` when the object has none)."""

    polygons: tuple[np.ndarray, ...]
    finger_radius: float = 0.0
    holes: tuple[tuple[np.ndarray, ...], ...] = ()
    vertices: np.ndarray = field(init=False, repr=False)
    nxt: np.ndarray = field(init=False, repr=False)
    prv: np.ndarray = field(init=False, repr=False)
    polygon_of: np.ndarray = field(init=False, repr=False)
    offsets: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        holes = tuple(tuple(h) for h in self.holes)
        if not any(holes):
            holes = tuple(() for _ in self.polygons)
        if len(holes) != len(self.polygons):
            raise InvalidObjectError(f"holes has {len(holes)} entries for {len(self.polygons)} polygons")
        object.__setattr__(self, "holes", holes)
        vertices, nxt, prv, polygon_of, offsets = ring_topology(self.polygons)
        for name, value in (
            ("vertices", vertices),
            ("nxt", nxt),
            ("prv", prv),
            ("polygon_of", polygon_of),
            ("offsets", offsets),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_polygons(self) -> int:
        return len(self.polygons)

    @property
    def n_holes(self) -> int:
        return sum(len(h) for h in self.holes)

    def hole_rings(self) -> list[np.ndarray]:
        """Every hole's ring (CW), polygon by polygon."""
        return [ring for rings in self.holes for ring in rings]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @property
    def scale(self) -> float:
        """The bounding-box diagonal: the length every tolerance is relative to."""
        x0, y0, x1, y1 = self.bounds
        return float(math.hypot(x1 - x0, y1 - y0))

    @property
    def tol(self) -> float:
        """Absolute geometric tolerance (see :mod:`solver.predicates`)."""
        return EPS_REL * self.scale

    def canonical_polygons(self) -> list[list[list[float]]]:
        """Polygons in a canonical form: CCW, each starting at its lexicographically least vertex, sorted.

        Two inputs that differ only in orientation, start vertex or polygon order have the same form.
        """
        return [p for p, _ in self._canonical()]

    def canonical_holes(self) -> list[list[list[list[float]]]]:
        """The holes in the order of :meth:`canonical_polygons`: per polygon its rings, each CCW from its least
        vertex, sorted (empty lists for an object without holes)."""
        return [h for _, h in self._canonical()]

    def _canonical(self) -> list[tuple[list[list[float]], list[list[list[float]]]]]:
        pairs = [(_canonical_ring(p), sorted(_canonical_ring(r[::-1]) for r in rings))
                 for p, rings in zip(self.polygons, self.holes, strict=True)]  # fmt: skip
        pairs.sort(key=lambda pair: pair[0])
        return pairs

    def shapely(self) -> MultiPolygon:
        """The object as shapely geometry, with its holes."""
        return MultiPolygon([Polygon(p, list(h)) for p, h in zip(self.polygons, self.holes, strict=True)])

    def filled(self) -> MultiPolygon:
        """The object with its holes filled (what the caging algorithms see)."""
        return MultiPolygon([Polygon(p) for p in self.polygons])


def ring_topology(rings: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Rings concatenated: (vertices, nxt, prv, ring_of, offsets), edge ``i`` from vertex ``i`` to ``nxt[i]``."""
    sizes = np.array([len(p) for p in rings], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    vertices = np.ascontiguousarray(np.concatenate(rings, axis=0), dtype=np.float64)
    idx = np.arange(len(vertices), dtype=np.int64)
    ring_of = np.repeat(np.arange(len(sizes), dtype=np.int64), sizes)
    start = offsets[ring_of]
    size = sizes[ring_of]
    nxt = start + (idx - start + 1) % size
    prv = start + (idx - start - 1) % size
    return vertices, nxt, prv, ring_of, offsets


def _canonical_ring(p: np.ndarray) -> list[list[float]]:
    k = min(range(len(p)), key=lambda i: (p[i, 0], p[i, 1]))
    return [[float(x), float(y)] for x, y in np.roll(p, -k, axis=0)]


def make_object(
    polygons: Any,
    finger_radius: float = 0.0,
    *,
    holes: Any = None,
    max_vertices: int = DEFAULT_MAX_VERTICES,
    arc_tolerance: float = DEFAULT_ARC_TOLERANCE,
) -> CagingObject:
    """Validate and normalize ``polygons`` (a sequence of vertex lists) into a :class:`CagingObject`.

    ``holes``, optional, is parallel to ``polygons``: per polygon a list of rings (vertex lists, not closed,
    either orientation), each a simple ring strictly inside its polygon, the rings of a polygon pairwise
    disjoint. No polygon may lie inside a hole (an island would be a second boundary of the free space in the
    hole; refused rather than half supported).

    With ``finger_radius > 0`` the object is grown by the radius (disc fingers become points, thesis I.3):
    components that merge are merged, holes shrink by the radius, a hole too small for the disc finger
    vanishes (is filled), and a region enclosed by merged components becomes a hole.

    Raises
    ------
    InvalidObjectError
        naming the polygon, the hole and the vertex (input indices) and what is wrong.
    LimitExceededError
        when the object has more than ``max_vertices`` vertices (holes included).
    """
    if isinstance(polygons, CagingObject):
        if finger_radius:
            return make_object(
                [p.tolist() for p in polygons.polygons],
                finger_radius,
                holes=[[r.tolist() for r in rings] for rings in polygons.holes],
                max_vertices=max_vertices,
                arc_tolerance=arc_tolerance,
            )
        return polygons
    try:
        radius = float(finger_radius)
    except (TypeError, ValueError):
        raise InvalidObjectError("finger_radius must be a number") from None
    if not math.isfinite(radius) or radius < 0:
        raise InvalidObjectError(f"finger_radius must be finite and >= 0, got {finger_radius!r}")
    raw = _parse(polygons, max_vertices)
    raw_holes = _parse_holes(holes, len(raw), sum(len(p) for p in raw), max_vertices)
    _check_magnitudes(raw)
    scale = _scale(raw)
    _check_radius(radius, scale)
    polys = [_normalize(p, i, scale) for i, p in enumerate(raw)]
    _check_simple(polys)
    rings = [[_hole_ring(r, i, h, scale) for h, r in enumerate(rs)] for i, rs in enumerate(raw_holes)]
    _check_holes(polys, rings)
    _check_disjoint(polys, rings)
    _check_features(polys, scale, max(float(np.abs(p).max()) for p in raw))
    if radius > 0:
        return _grow(polys, rings, radius, arc_tolerance, scale, max_vertices)
    return CagingObject(tuple(p for p, _ in polys), radius, tuple(tuple(r[::-1].copy() for r, _ in rs) for rs in rings))


# --- parsing -------------------------------------------------------------------------------------------


def _parse(polygons: Any, max_vertices: int) -> list[np.ndarray]:
    if isinstance(polygons, np.ndarray) and polygons.ndim == 3:
        polygons = list(polygons)
    if not isinstance(polygons, Sequence | np.ndarray) or isinstance(polygons, str | bytes):
        raise InvalidObjectError("polygons must be a list of polygons, each a list of [x, y] vertices")
    if len(polygons) == 0:
        raise InvalidObjectError("the object needs at least one polygon")
    out = []
    total = 0
    for i, poly in enumerate(polygons):
        if isinstance(poly, str | bytes) or not isinstance(poly, Sequence | np.ndarray):
            raise InvalidObjectError("a polygon must be a list of [x, y] vertices", polygon=i)
        total += len(poly)
        if total > max_vertices:
            raise LimitExceededError("vertices", sum(len(p) for p in polygons), max_vertices)
        out.append(_parse_ring(poly, i, None))
    return out


def _parse_ring(poly: Any, i: int, hole: int | None) -> np.ndarray:
    """One ring's vertices as an (n, 2) float array; errors name polygon ``i``, ``hole`` and the vertex."""
    rows = []
    for j, pt in enumerate(poly):
        if isinstance(pt, str | bytes) or not isinstance(pt, Sequence | np.ndarray) or len(pt) != 2:
            raise InvalidObjectError("a vertex must be a pair [x, y]", polygon=i, vertex=j, hole=hole)
        try:
            x, y = float(pt[0]), float(pt[1])
        except (TypeError, ValueError):
            raise InvalidObjectError("vertex coordinates must be numbers", i, j, hole=hole) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidObjectError("vertex coordinates must be finite (no NaN or inf)", i, j, hole=hole)
        rows.append((x, y))
    if len(rows) < 3:
        what = "a polygon" if hole is None else "a hole"
        raise InvalidObjectError(f"{what} needs at least 3 vertices, got {len(rows)}", polygon=i, hole=hole)
    return np.array(rows, dtype=np.float64)


def _parse_holes(holes: Any, n_polygons: int, used: int, max_vertices: int) -> list[list[np.ndarray]]:
    """``holes`` (None, or one list of rings per polygon) as arrays; counts toward the vertex limit."""
    if holes is None:
        return [[] for _ in range(n_polygons)]
    if isinstance(holes, np.ndarray):
        holes = list(holes)
    if not isinstance(holes, Sequence) or isinstance(holes, str | bytes) or len(holes) != n_polygons:
        n = len(holes) if isinstance(holes, Sequence) and not isinstance(holes, str | bytes) else None
        got = f", got {n} entries for {n_polygons} polygons" if n is not None else ""
        raise InvalidObjectError(f"holes must be a list with one entry (a list of rings) per polygon{got}")
    out = []
    total = used
    for i, rings in enumerate(holes):
        if rings is None:
            rings = []
        if isinstance(rings, str | bytes) or not isinstance(rings, Sequence | np.ndarray):
            raise InvalidObjectError("the holes of a polygon must be a list of rings", polygon=i)
        parsed = []
        for h, ring in enumerate(rings):
            if isinstance(ring, str | bytes) or not isinstance(ring, Sequence | np.ndarray):
                raise InvalidObjectError("a hole must be a list of [x, y] vertices", polygon=i, hole=h)
            total += len(ring)
            if total > max_vertices:
                raise LimitExceededError("vertices", total, max_vertices)
            parsed.append(_parse_ring(ring, i, h))
        out.append(parsed)
    return out


def _check_magnitudes(raw: list[np.ndarray]) -> None:
    """``overflow``: a coordinate beyond :data:`COORDINATE_LIMIT` (names the polygon and vertex)."""
    for i, p in enumerate(raw):
        big = np.abs(p).max(axis=1)
        if big.max() > COORDINATE_LIMIT:
            j = int(np.argmax(big))
            raise OutOfRangeError(
                "overflow",
                f"coordinate {float(big[j]):.3g} is beyond the input range (|coordinate| <= {COORDINATE_LIMIT:g}): "
                "products of such coordinates overflow",
                float(big[j]), COORDINATE_LIMIT, polygon=i, vertex=j,
            )  # fmt: skip


def check_coordinates(points: np.ndarray) -> int:
    """Index of the first row of ``points`` (N, ...) with a coordinate beyond :data:`COORDINATE_LIMIT`, or -1."""
    a = np.abs(np.asarray(points, dtype=np.float64))
    bad = (a > COORDINATE_LIMIT).reshape(len(a), -1).any(axis=1) if a.size else np.zeros(len(a), dtype=bool)
    return int(np.argmax(bad)) if bad.any() else -1


def _check_radius(radius: float, scale: float) -> None:
    if radius > COORDINATE_LIMIT:
        raise OutOfRangeError(
            "overflow",
            f"finger_radius {radius:.3g} is beyond the input range (<= {COORDINATE_LIMIT:g})",
            radius, COORDINATE_LIMIT,
        )  # fmt: skip
    if radius > FINGER_RADIUS_MAX_REL * scale:
        raise OutOfRangeError(
            "radius_too_large",
            f"finger_radius {radius:.3g} is too large for the object: more than {FINGER_RADIUS_MAX_REL:g} times "
            f"its size {scale:.3g} (its bounding-box diagonal)",
            radius, FINGER_RADIUS_MAX_REL * scale,
        )  # fmt: skip


def _check_features(polys: list[tuple[np.ndarray, np.ndarray]], scale: float, magnitude: float) -> None:
    """``feature_too_small``: an edge, or a gap between two edges without a common vertex, shorter than
    :data:`FEATURE_MIN_REL` of the size and :data:`FEATURE_MIN_ULPS` units in the last place."""
    by_size = FEATURE_MIN_REL * scale
    by_ulp = FEATURE_MIN_ULPS * EPSILON * 2.0 * magnitude
    bound = max(by_size, by_ulp)
    why = (
        f"less than {FEATURE_MIN_REL:g} of the object's size {scale:.3g}"
        if by_size >= by_ulp
        else f"less than {FEATURE_MIN_ULPS:g} units in the last place of coordinates of magnitude {magnitude:.3g} "
        "(move the object nearer to the origin)"
    )
    for index, (p, ids) in enumerate(polys):
        lengths = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
        if lengths.min() < bound:
            j = int(np.argmin(lengths))
            raise OutOfRangeError(
                "feature_too_small",
                f"the edge starting at vertex {int(ids[j])} is {float(lengths[j]):.3g} long, {why}",
                float(lengths[j]), bound, polygon=index, vertex=int(ids[j]),
            )  # fmt: skip
    # GEOS's minimum clearance (the least distance from a vertex to a segment not containing it) is at most every
    # gap below: well above the bound, no pair of edges need be looked at (the pair query costs 1.5 s on the
    # 4,000-vertex spiky star, whose spikes' boxes all overlap; the clearance 0.1 s)
    if shapely.minimum_clearance(MultiPolygon([Polygon(p) for p, _ in polys])) > 2.0 * bound:
        return
    P = np.concatenate([p for p, _ in polys])
    sizes = np.array([len(p) for p, _ in polys])
    start = np.repeat(np.cumsum(sizes) - sizes, sizes)
    k = np.arange(len(P))
    nxt = start + (k - start + 1) % np.repeat(sizes, sizes)
    segs = shapely.linestrings(np.stack([P, P[nxt]], axis=1))
    a, b = shapely.STRtree(segs).query(segs, predicate="dwithin", distance=bound)
    sel = (a < b) & (nxt[a] != b) & (nxt[b] != a)
    if not sel.any():
        return
    a, b = a[sel], b[sel]
    gap = shapely.distance(segs[a], segs[b])
    m = int(np.argmin(gap))
    poly_of = np.repeat(np.arange(len(polys)), sizes)
    (pa, va), (pb, vb) = ((int(poly_of[e]), int(polys[poly_of[e]][1][e - start[e]])) for e in (a[m], b[m]))
    raise OutOfRangeError(
        "feature_too_small",
        f"the edges starting at vertex {va} of polygon {pa} and at vertex {vb} of polygon {pb} are "
        f"{float(gap[m]):.3g} apart, {why}",
        float(gap[m]), bound, polygon=pa, vertex=va,
    )  # fmt: skip


def _scale(raw: list[np.ndarray]) -> float:
    allv = np.concatenate(raw)
    d = float(np.hypot(*(allv.max(axis=0) - allv.min(axis=0))))
    if d == 0.0:
        raise InvalidObjectError("the object has zero extent")
    if d < SIZE_MIN:
        raise OutOfRangeError(
            "underflow",
            f"the object's size {d:.3g} (its bounding-box diagonal) is below the input range (>= {SIZE_MIN:g}): "
            "products of its coordinate differences underflow",
            d, SIZE_MIN,
        )  # fmt: skip
    return d


def _normalize(p: np.ndarray, index: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Drop repeated and collinear vertices and orient CCW; returns (coords, input vertex indices)."""
    ids = np.arange(len(p))
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(p[1:] != p[:-1], axis=1)
    p, ids = p[keep], ids[keep]
    if len(p) > 1 and np.all(p[0] == p[-1]):
        p, ids = p[:-1], ids[:-1]
    if len(p) < 3:
        raise InvalidObjectError("fewer than 3 distinct vertices", polygon=index)
    changed = True
    while changed and len(p) >= 3:
        a = np.roll(p, 1, axis=0)
        c = np.roll(p, -1, axis=0)
        u, w = p - a, c - p
        cross = u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
        dot = u[:, 0] * w[:, 0] + u[:, 1] * w[:, 1]
        lens = np.hypot(u[:, 0], u[:, 1]) * np.hypot(w[:, 0], w[:, 1])
        flat = np.abs(cross) <= EPS_REL * lens
        spikes = flat & (dot < 0)
        if spikes.any() and len(p) > 3:
            j = int(np.argmax(spikes))
            raise InvalidObjectError(
                "the boundary folds back on itself here (a zero-width spike)", polygon=index, vertex=int(ids[j])
            )
        changed = bool(flat.any())
        if changed:
            # drop every other flagged vertex so that runs of collinear vertices shrink safely
            drop = flat & ~np.roll(flat, 1)
            if not drop.any():
                drop = flat
            p, ids = p[~drop], ids[~drop]
    if len(p) < 3:
        raise InvalidObjectError("the polygon has zero area (all vertices are collinear)", polygon=index)
    x, y = p[:, 0] - p[0, 0], p[:, 1] - p[0, 1]  # relative to a vertex: no cancellation far from the origin
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if abs(area2) <= EPS_REL * scale * scale:
        if not LinearRing(p).is_simple:
            return np.ascontiguousarray(p), ids  # _check_simple names the crossing edges
        raise InvalidObjectError("the polygon has zero area", polygon=index)
    if area2 < 0:
        p, ids = p[::-1].copy(), ids[::-1].copy()
    return np.ascontiguousarray(p), ids


def _check_simple(polys: list[tuple[np.ndarray, np.ndarray]]) -> None:
    for index, (p, ids) in enumerate(polys):
        if LinearRing(p).is_simple:
            continue
        n = len(p)
        segs = shapely.linestrings(np.stack([p, np.roll(p, -1, axis=0)], axis=1))
        tree = shapely.STRtree(segs)
        a, b = tree.query(segs, predicate="intersects")
        sel = a < b
        a, b = a[sel], b[sel]
        adjacent = ((b - a) == 1) | ((a == 0) & (b == n - 1))
        bad = ~adjacent
        if not bad.any():  # adjacent edges overlap: should have been caught as a spike
            bad = adjacent
        i, j = int(a[bad][0]), int(b[bad][0])
        raise InvalidObjectError(
            f"self-intersection: the edge starting at vertex {int(ids[i])} meets the edge starting at "
            f"vertex {int(ids[j])}",
            polygon=index,
            vertex=int(ids[i]),
        )


def _hole_ring(r: np.ndarray, polygon: int, hole: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """A hole's ring normalized like a polygon (CCW here; stored CW), errors naming the polygon and the hole."""
    try:
        ring = _normalize(r, polygon, scale)
        _check_simple([ring])
    except InvalidObjectError as exc:
        raise InvalidObjectError(exc.reason, polygon, exc.vertex, hole=hole) from None
    return ring


def _check_holes(polys: list[tuple[np.ndarray, np.ndarray]], rings: list[list[tuple[np.ndarray, np.ndarray]]]) -> None:
    """Each hole strictly inside its polygon (not touching its boundary), the holes of a polygon disjoint."""
    for i, ((p, _), rs) in enumerate(zip(polys, rings, strict=True)):
        if not rs:
            continue
        outer = Polygon(p)
        shapely.prepare(outer)
        geoms = [Polygon(r) for r, _ in rs]
        for h, (r, ids) in enumerate(rs):
            if outer.contains_properly(geoms[h]):
                continue
            out = np.flatnonzero(~shapely.contains_xy(outer, r[:, 0], r[:, 1]))
            if out.size:
                j = int(out[0])
                where = "on the polygon's boundary" if outer.boundary.distance(shapely.Point(r[j])) == 0 else "outside"
                raise InvalidObjectError(
                    f"a hole must lie strictly inside its polygon: this vertex is {where}", i, int(ids[j]), hole=h
                )
            raise InvalidObjectError(
                "a hole must lie strictly inside its polygon: its boundary crosses or touches the polygon's",
                polygon=i,
                hole=h,
            )
        tree = shapely.STRtree(geoms)
        a, b = tree.query(geoms, predicate="intersects")
        sel = a < b
        if sel.any():
            g, k = int(a[sel][0]), int(b[sel][0])
            gi, gk = geoms[g], geoms[k]
            kind = "contains" if gi.contains(gk) or gk.contains(gi) else (
                "overlaps" if gi.intersection(gk).area > 0 else "touches")  # fmt: skip
            raise InvalidObjectError(f"hole {g} {kind} hole {k}: the holes of a polygon must be disjoint", i, hole=g)


def _check_disjoint(
    polys: list[tuple[np.ndarray, np.ndarray]], rings: list[list[tuple[np.ndarray, np.ndarray]]] | None = None
) -> None:
    if len(polys) < 2:
        return
    geoms = [Polygon(p) for p, _ in polys]
    tree = shapely.STRtree(geoms)
    a, b = tree.query(geoms, predicate="intersects")
    sel = a < b
    if not sel.any():
        return
    i, j = int(a[sel][0]), int(b[sel][0])
    gi, gj = geoms[i], geoms[j]
    if gi.contains(gj) or gj.contains(gi):
        outer, inner = (i, j) if gi.contains(gj) else (j, i)
        for h, (r, _) in enumerate(rings[outer] if rings else []):
            if Polygon(r).intersects(geoms[inner]):
                raise InvalidObjectError(
                    f"polygon {inner} lies inside hole {h} of polygon {outer}: a component inside a hole (an "
                    "island) is not supported",
                    polygon=inner,
                )
        raise InvalidObjectError(
            f"polygon {inner} lies inside polygon {outer}: components must be disjoint (give a hole as a ring "
            f"of polygon {outer} in `holes`)",
            polygon=inner,
        )
    kind = "overlaps" if gi.intersection(gj).area > 0 else "touches"
    raise InvalidObjectError(f"polygon {i} {kind} polygon {j}: components must be disjoint", polygon=i)


def _grow(
    polys: list[tuple[np.ndarray, np.ndarray]],
    rings: list[list[tuple[np.ndarray, np.ndarray]]],
    radius: float,
    arc_tolerance: float,
    scale: float,
    max_vertices: int,
) -> CagingObject:
    """Minkowski sum with a disc of ``radius``, arcs replaced by inscribed chords (sagitta <= tol * r).

    The grown object's holes are the bounded components of its free space: input holes shrunk by the radius
    (those too small for the disc vanish) and regions enclosed by components that merged."""
    if not (0 < arc_tolerance < 1):
        raise InvalidObjectError("arc_tolerance must be in (0, 1)")
    quad_segs = max(1, math.ceil((math.pi / 4) / math.acos(1 - arc_tolerance)))
    solids = [Polygon(p, [r for r, _ in rs]) for (p, _), rs in zip(polys, rings, strict=True)]
    grown = shapely.union_all([g.buffer(radius, quad_segs=quad_segs) for g in solids])
    parts = list(grown.geoms) if isinstance(grown, MultiPolygon) else [grown]
    size = scale + 2 * radius
    out: list[tuple[np.ndarray, np.ndarray]] = []
    out_rings: list[list[tuple[np.ndarray, np.ndarray]]] = []
    for part in parts:
        out.append(_normalize(np.asarray(part.exterior.coords)[:-1], len(out), size))
        out_rings.append([_normalize(np.asarray(r.coords)[:-1], len(out) - 1, size) for r in part.interiors])
    total = sum(len(p) for p, _ in out) + sum(len(r) for rs in out_rings for r, _ in rs)
    if total > max_vertices:
        raise LimitExceededError("vertices after growing by the finger radius", total, max_vertices)
    _check_simple(out)
    for rs in out_rings:
        _check_simple(rs)
    try:
        _check_disjoint(out, out_rings)
    except InvalidObjectError as exc:
        raise InvalidObjectError(
            f"growing the object by the finger radius {radius} leaves a component inside a hole of another: "
            "not supported"
        ) from exc
    return CagingObject(
        tuple(p for p, _ in out), radius, tuple(tuple(r[::-1].copy() for r, _ in rs) for rs in out_rings)
    )
