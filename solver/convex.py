"""Maximal cages over pairs of convex cells of the free space (thesis Ch. VII).

A piece is R_A × R_B for two convex cells. The piece is convex in R⁴ and the separation is convex on it, so
every configuration in it reaches the piece's least-separation configuration without the separation ever
exceeding its own: d⁺(u, v) = max(|u − v|, δ_AB) for all (u, v) in the piece (the note's point 5). Two pieces
(A, C) and (B, C) are adjacent where A and B share a boundary s; the transition's cost is the least separation
on their common boundary, min{|x − y| : x ∈ s, y ∈ C} (Lemma IV.2.4). δ then comes from the min–max propagation
started at the pieces (A, A), and a query is two point locations and a table look-up.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import ClassVar

import numba as nb
import numpy as np

from .cages import CageGroups, CageTable, Kind, canonical_grasps, form_cages, offer_grasp
from .geometry import CagingObject
from .predicates import EdgeGrid, _segments_cross, orient2d, point_segment_distance, segment_segment_distance
from .propagate import bottleneck_pairs
from .triangulate import RAY, ConvexPartition, partition_free_space

__all__ = ["ConvexSqueeze"]

Progress = Callable[[float, str], None] | None


class ConvexSqueeze:
    """The convex-cell piece graph of an object, propagated: δ per cell pair and the maximal cages."""

    method = "convex"
    kind: ClassVar[Kind] = "maximal"
    prefix: ClassVar[str] = "cx_"

    def __init__(
        self,
        part: ConvexPartition,
        delta: np.ndarray,
        cage_of: np.ndarray,
        cages: CageTable,
        locator: dict[str, np.ndarray],
        timings: dict[str, float],
    ) -> None:
        self.part = part
        self.delta = delta
        self.cage_of = cage_of
        self.cages = cages
        self.locator = locator
        self.timings = timings

    @property
    def n_cells(self) -> int:
        return self.part.n_cells

    @classmethod
    def build(cls, obj: CagingObject, grid: EdgeGrid, progress: Progress = None) -> ConvexSqueeze:
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        part = partition_free_space(obj)
        r = part.n_cells
        timings["convex_partition"] = time.perf_counter() - t0
        if progress:
            progress(0.15, "convex partition")
        t0 = time.perf_counter()
        cost, extreme = _transitions_and_minima(part)
        n_pieces = r * (r + 1) // 2
        init = np.full(n_pieces, np.inf)
        diag = np.arange(r)
        init[_tri(diag, diag, r)] = 0.0
        timings["convex_transitions"] = time.perf_counter() - t0  # with the piece minima, in one pass
        if progress:
            progress(0.5, "transitions")
        t0 = time.perf_counter()
        delta, root = bottleneck_pairs(part.boundary_cells[:, 0], part.boundary_cells[:, 1], r, cost, init, obj.tol)
        del cost, init  # init is delta, updated in place
        timings["convex_propagate"] = time.perf_counter() - t0
        if progress:
            progress(0.8, "propagation")
        t0 = time.perf_counter()
        groups = form_cages(delta, root, extreme, squeeze=True, tol=obj.tol)
        u, v = _least_grasps(part, groups, extreme, obj.tol)
        sep = extreme[groups.best]
        cages, cage_of = groups.table(u, v, sep, _untri(groups.members, r), r, obj.tol)
        locator = _build_locator(part)
        timings["convex_cages"] = time.perf_counter() - t0
        return cls(part, delta, cage_of, cages, locator, timings)

    # --- queries ---------------------------------------------------------------------------------------

    def locate(self, P: np.ndarray) -> np.ndarray:
        """The cell containing each point (points in the object get the nearest free triangle's cell)."""
        P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 2)
        out = np.empty(len(P), dtype=np.int64)
        L = self.locator
        _locate_many(
            L["tri_xy"], L["tri_cell"], L["origin"], L["params"], L["cell_start"], L["cell_tris"],
            self.part.center, self.part.half, self.part.n_cells - 4, P, out,
        )  # fmt: skip
        return out

    def pieces(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The piece R_A × R_B of each configuration, whatever its separation: (δ_AB, cage id or -1).

        d⁺ = max(w, δ_AB) on the whole piece (VII.1); the configuration is squeeze-caged exactly when w < δ_AB
        and the piece belongs to a cage (:meth:`query`).
        """
        A = self.locate(U)
        B = self.locate(V)
        idx = _tri(np.minimum(A, B), np.maximum(A, B), self.n_cells)
        return self.delta[idx], self.cage_of[idx]

    def query(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d⁺ and the maximal cage id of configurations not in collision."""
        d, cage = self.pieces(grid, U, V)
        w = np.hypot(U[:, 0] - V[:, 0], U[:, 1] - V[:, 1])
        caged = (w < d) & (cage >= 0)
        return np.where(caged, d, w), np.where(caged, cage, -1)

    def squeeze_cells_for(self, u: tuple[float, float]) -> list[tuple[np.ndarray, float, int]]:
        """For a first finger at u: every cell B with δ of the piece (cell(u), B) and its cage id.

        The exact squeeze-caging region of the second finger is the union of B ∩ disc(u, δ) over the pieces
        that are caging there (thesis VII: d⁺ = max(w, δ_AB) on the whole piece).
        """
        A = int(self.locate(np.array([u], dtype=np.float64))[0])
        r = self.n_cells
        Bs = np.arange(r)
        idx = _tri(np.minimum(A, Bs), np.maximum(A, Bs), r)
        return [
            (self.part.cell_polygon(int(b)), float(self.delta[i]), int(self.cage_of[i]))
            for b, i in zip(Bs, idx, strict=True)
        ]

    # --- (de)serialisation -----------------------------------------------------------------------------

    def arrays(self) -> dict[str, np.ndarray]:
        p = self.part
        out = {
            "cx_center": p.center,
            "cx_half": np.array([p.half]),
            "cx_points": p.points,
            "cx_triangles": p.triangles,
            "cx_triangle_cell": p.triangle_cell,
            "cx_elements": p.elements,
            "cx_cell_start": p.cell_start,
            "cx_boundaries": p.boundaries,
            "cx_boundary_cells": p.boundary_cells,
            "cx_delta": self.delta,
            "cx_cage_of": self.cage_of,
        }
        out.update({f"cx_loc_{k}": v for k, v in self.locator.items()})
        out.update(self.cages.to_arrays("cx_cage_"))
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> ConvexSqueeze:
        part = ConvexPartition(
            center=a["cx_center"],
            half=float(a["cx_half"][0]),
            points=a["cx_points"],
            triangles=a["cx_triangles"],
            triangle_cell=a["cx_triangle_cell"],
            elements=a["cx_elements"],
            cell_start=a["cx_cell_start"],
            boundaries=a["cx_boundaries"],
            boundary_cells=a["cx_boundary_cells"],
        )
        locator = {k[len("cx_loc_") :]: v for k, v in a.items() if k.startswith("cx_loc_")}
        cages = CageTable.from_arrays("cx_cage_", a, "maximal")
        return cls(part, a["cx_delta"], a["cx_cage_of"], cages, locator, {})


# --- piece indexing ----------------------------------------------------------------------------------------


def _tri(i: np.ndarray, j: np.ndarray, r: int) -> np.ndarray:
    """Index of the unordered pair {i, j} (i <= j) among r(r+1)/2 pieces."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    return i * r - (i * (i - 1)) // 2 + (j - i)


def _untri(p: np.ndarray, r: int) -> np.ndarray:
    """The cell pairs (i, j), i <= j, of piece indices ``p`` (the inverse of :func:`_tri`), as (len(p), 2)."""
    p = np.asarray(p, dtype=np.int64)
    b = 2 * r + 1
    # i is the largest row whose first index i*r - i(i-1)/2 is <= p; the float root is corrected by one step
    i = np.floor((b - np.sqrt(np.maximum(b * b - 8.0 * p, 0.0))) / 2).astype(np.int64)
    i = np.clip(i, 0, r - 1)
    i -= _tri(i, i, r) > p
    i += (i + 1 < r) & (_tri(np.minimum(i + 1, r - 1), np.minimum(i + 1, r - 1), r) <= p)
    return np.stack([i, p - _tri(i, i, r) + i], axis=1)


# --- distances between boundary elements (segments and rays) -----------------------------------------------


@nb.njit(cache=True)
def _point_ray_distance(px, py, ox, oy, dx, dy):
    t = max(0.0, (px - ox) * dx + (py - oy) * dy)
    return math.hypot(px - ox - t * dx, py - oy - t * dy)


@nb.njit(cache=True)
def _point_element_distance(px, py, e):
    if e[4] == RAY:
        return _point_ray_distance(px, py, e[0], e[1], e[2], e[3])
    return point_segment_distance(px, py, e[0], e[1], e[2], e[3])


@nb.njit(cache=True)
def _ray_hits(ox, oy, dx, dy, ax, ay, bx, by, b_is_ray):
    """Does the ray (o, d) properly cross the segment ab (or the ray from a with direction b)?"""
    ex, ey = (bx, by) if b_is_ray else (bx - ax, by - ay)
    den = dx * ey - dy * ex
    if den == 0.0:
        return False
    t = ((ax - ox) * ey - (ay - oy) * ex) / den
    s = ((ax - ox) * dy - (ay - oy) * dx) / den
    return t > 0.0 and s > 0.0 and (b_is_ray or s < 1.0)


@nb.njit(cache=True)
def _element_distance(e, f):
    """Distance between two boundary elements, each a segment or a ray."""
    if e[4] != RAY and f[4] != RAY:
        return segment_segment_distance(e[0], e[1], e[2], e[3], f[0], f[1], f[2], f[3])
    if e[4] == RAY and _ray_hits(e[0], e[1], e[2], e[3], f[0], f[1], f[2], f[3], f[4] == RAY):
        return 0.0
    if f[4] == RAY and _ray_hits(f[0], f[1], f[2], f[3], e[0], e[1], e[2], e[3], e[4] == RAY):
        return 0.0
    d = min(_point_element_distance(e[0], e[1], f), _point_element_distance(f[0], f[1], e))
    if e[4] != RAY:
        d = min(d, _point_element_distance(e[2], e[3], f))
    if f[4] != RAY:
        d = min(d, _point_element_distance(f[2], f[3], e))
    return d


@nb.njit(cache=True, parallel=True)
def _transition_costs(boundaries, elements, cell_start):
    """dist(s, C) for every boundary s (rows of ``boundaries``) and every cell C, as (B, r)."""
    nb_, r = boundaries.shape[0], cell_start.shape[0] - 1
    cost = np.empty((nb_, r), dtype=np.float64)
    for k in nb.prange(nb_):
        s = boundaries[k]
        for c in range(r):
            d = math.inf
            for m in range(cell_start[c], cell_start[c + 1]):
                d = min(d, _element_distance(s, elements[m]))
                if d == 0.0:
                    break
            cost[k, c] = d
    return cost


@nb.njit(cache=True)
def _boundary_elements(boundaries, boundary_cells, elements, cell_start, elem_bnd):
    """Mark in ``elem_bnd`` the element of one of its two cells that is each boundary row itself (bit for bit);
    returns the number of boundaries without one."""
    missing = 0
    for k in range(boundaries.shape[0]):
        found = False
        for side in range(2):
            c = boundary_cells[k, side]
            for m in range(cell_start[c], cell_start[c + 1]):
                if elem_bnd[m] < 0 and np.all(elements[m] == boundaries[k]):
                    elem_bnd[m] = k
                    found = True
                    break
            if found:
                break
        if not found:
            missing += 1
    return missing


@nb.njit(cache=True)
def _is_ring(elements, cell_start, c):
    """Are cell c's elements segments that close up end to start, bit for bit (every cell but the wedges)?"""
    c0, c1 = cell_start[c], cell_start[c + 1]
    for p in range(c0, c1):
        q = p + 1 if p + 1 < c1 else c0
        e = elements[p]
        if e[4] == RAY or e[2] != elements[q, 0] or e[3] != elements[q, 1]:
            return False
    return True


@nb.njit(cache=True)
def _ring_distances(elements, i0, i1, j0, j1, ps, sp, dist):
    """dist[p, q] = the distance between segments i0 + p and j0 + q of two rings of segments, bit for bit
    :func:`segment_segment_distance`, with each vertex-to-segment distance computed once, not twice."""
    m, k = i1 - i0, j1 - j0
    for p in range(m):
        ax, ay = elements[i0 + p, 0], elements[i0 + p, 1]
        for q in range(k):
            f = elements[j0 + q]
            ps[p, q] = point_segment_distance(ax, ay, f[0], f[1], f[2], f[3])
    for q in range(k):
        bx, by = elements[j0 + q, 0], elements[j0 + q, 1]
        for p in range(m):
            e = elements[i0 + p]
            sp[q, p] = point_segment_distance(bx, by, e[0], e[1], e[2], e[3])
    for p in range(m):
        p1 = p + 1 if p + 1 < m else 0
        e = elements[i0 + p]
        for q in range(k):
            q1 = q + 1 if q + 1 < k else 0
            f = elements[j0 + q]
            if _segments_cross(e[0], e[1], e[2], e[3], f[0], f[1], f[2], f[3]):
                dist[p, q] = 0.0
            else:
                dist[p, q] = min(min(ps[p, q], ps[p1, q]), min(sp[q, p], sp[q1, p]))


@nb.njit(cache=True)
def _block_distances(elements, cell_start, ring, i, j, ps, sp, dist):
    """dist[p, q]: the distance between the p-th element of cell i and the q-th of cell j."""
    i0, i1, j0, j1 = cell_start[i], cell_start[i + 1], cell_start[j], cell_start[j + 1]
    if ring[i] and ring[j]:
        _ring_distances(elements, i0, i1, j0, j1, ps, sp, dist)
    else:
        for p in range(i0, i1):
            for q in range(j0, j1):
                dist[p - i0, q - j0] = _element_distance(elements[p], elements[q])


@nb.njit(cache=True)
def _rings(elements, cell_start):
    """Per cell: :func:`_is_ring`, and the largest number of elements of a cell."""
    r = cell_start.shape[0] - 1
    ring = np.empty(r, dtype=np.bool_)
    width = 1
    for c in range(r):
        width = max(width, cell_start[c + 1] - cell_start[c])
        ring[c] = _is_ring(elements, cell_start, c)
    return ring, width


@nb.njit(cache=True)
def _pair_row(i, r, elements, cell_start, ring, elem_bnd, cost, extreme, ps, sp, dist):
    """Row i of :func:`_pair_distances`: cells j >= i."""
    base = i * r - (i * (i - 1)) // 2
    i0, i1 = cell_start[i], cell_start[i + 1]
    for j in range(i, r):
        j0, j1 = cell_start[j], cell_start[j + 1]
        _block_distances(elements, cell_start, ring, i, j, ps, sp, dist)
        d = math.inf
        for p in range(i1 - i0):
            dp = math.inf
            for q in range(j1 - j0):
                dp = min(dp, dist[p, q])
            d = min(d, dp)
            if elem_bnd[i0 + p] >= 0:
                cost[elem_bnd[i0 + p], j] = dp
        for q in range(j1 - j0):
            if elem_bnd[j0 + q] >= 0:
                dq = math.inf
                for p in range(i1 - i0):
                    dq = min(dq, dist[p, q])
                cost[elem_bnd[j0 + q], i] = dq
        extreme[base + j - i] = 0.0 if j == i else d


@nb.njit(cache=True, parallel=True)
def _pair_distances(elements, cell_start, elem_bnd, chunks, cost, extreme):
    """One pass over the cell pairs {i, j}: the least separation of each piece (``extreme``, 0 on the diagonal)
    and dist(s, C) of every boundary s to every cell C (``cost[k, C]``, for the boundaries marked in
    ``elem_bnd``), from the same element distances (the distance is symmetric, bit for bit). Rows are dealt
    to ``chunks`` parallel chunks, each with its own scratch."""
    r = cell_start.shape[0] - 1
    ring, width = _rings(elements, cell_start)
    half = (r + 1) // 2
    for t in nb.prange(chunks):  # scratch per chunk; rows h and r-1-h together: equal work per row pair
        ps = np.empty((width, width), dtype=np.float64)
        sp = np.empty((width, width), dtype=np.float64)
        dist = np.empty((width, width), dtype=np.float64)
        for h in range(t, half, chunks):
            _pair_row(h, r, elements, cell_start, ring, elem_bnd, cost, extreme, ps, sp, dist)
            if r - 1 - h != h:
                _pair_row(r - 1 - h, r, elements, cell_start, ring, elem_bnd, cost, extreme, ps, sp, dist)


def _transitions_and_minima(part: ConvexPartition) -> tuple[np.ndarray, np.ndarray]:
    """The transitions' costs dist(s, C) as (boundaries, cells) and the least separation of every piece.

    A transition {(A, C), (B, C)} crosses the shared boundary s of cells A and B at cost dist(s, C); s is an
    element of A (or B), so both come from the distances between the elements of every cell pair."""
    r = part.n_cells
    elem_bnd = np.full(len(part.elements), -1, dtype=np.int64)
    missing = _boundary_elements(part.boundaries, part.boundary_cells, part.elements, part.cell_start, elem_bnd)
    cost = np.empty((len(part.boundaries), r), dtype=np.float64)
    extreme = np.empty(r * (r + 1) // 2, dtype=np.float64)
    _pair_distances(part.elements, part.cell_start, elem_bnd, 4 * nb.get_num_threads(), cost, extreme)
    if missing:  # a boundary that is no cell's element row (never in practice): its costs directly
        rows = np.setdiff1d(np.arange(len(part.boundaries)), elem_bnd[elem_bnd >= 0])
        cost[rows] = _transition_costs(np.ascontiguousarray(part.boundaries[rows]), part.elements, part.cell_start)
    return cost, extreme


@nb.njit(cache=True)
def _project_on_element(px, py, g):
    ox, oy = g[0], g[1]
    if g[4] == RAY:
        dx, dy = g[2], g[3]
    else:
        dx, dy = g[2] - g[0], g[3] - g[1]
    dd = dx * dx + dy * dy
    t = 0.0 if dd == 0.0 else max(0.0, ((px - ox) * dx + (py - oy) * dy) / dd)
    if g[4] != RAY:
        t = min(1.0, t)
    return ox + t * dx, oy + t * dy


@nb.njit(cache=True)
def _offer_endpoint_pairs(e, f, thr, tol, out, k):
    """Offer the closest-pair candidates of elements e and f within ``thr`` for row k (see ``offer_grasp``):
    each endpoint of one projected onto the other (where the least separation is reached along parallel
    segments, the ends of that family are among them), as (point on e, point on f)."""
    for side in range(2):
        g, o = (e, f) if side == 0 else (f, e)
        for end in range(2):
            if end == 1 and g[4] == RAY:
                continue
            px, py = g[2 * end], g[2 * end + 1]
            qx, qy = _project_on_element(px, py, o)
            if math.hypot(px - qx, py - qy) <= thr:
                if side == 0:
                    offer_grasp(out, k, px, py, qx, qy, tol)
                else:
                    offer_grasp(out, k, qx, qy, px, py, tol)


@nb.njit(cache=True, parallel=True)
def _least_pairs(elements, cell_start, I, J, thr, tol, chunks, out):
    """Per piece (cells I[k], J[k]): the least closest-pair candidate within thr[k] (rows of ``out``, zeroed)."""
    ring, width = _rings(elements, cell_start)
    for t in nb.prange(chunks):  # scratch per chunk
        ps = np.empty((width, width), dtype=np.float64)
        sp = np.empty((width, width), dtype=np.float64)
        dist = np.empty((width, width), dtype=np.float64)
        for k in range(t, I.shape[0], chunks):
            i, j = I[k], J[k]
            _block_distances(elements, cell_start, ring, i, j, ps, sp, dist)
            for p in range(cell_start[i], cell_start[i + 1]):
                for q in range(cell_start[j], cell_start[j + 1]):
                    if dist[p - cell_start[i], q - cell_start[j]] <= thr[k]:
                        _offer_endpoint_pairs(elements[p], elements[q], thr[k], tol, out, k)


def _least_grasps(
    part: ConvexPartition, groups: CageGroups, extreme: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """The canonical grasp of each cage: among the configurations of least separation of its member pieces
    (cell pairs within tol of the cage's least separation), the lexicographically least one."""
    group, pieces = groups.near_best(extreme, tol)
    cells = _untri(pieces, part.n_cells)
    out = np.zeros((len(pieces), 5))
    if len(pieces):
        thr = extreme[groups.best][group] + tol
        I, J = cells[:, 0].copy(), cells[:, 1].copy()
        _least_pairs(part.elements, part.cell_start, I, J, thr, tol, 4 * nb.get_num_threads(), out)
    found = out[:, 4] > 0
    return canonical_grasps(group[found], out[found, :2], out[found, 2:4], len(groups), tol)


# --- point location of cells: a bucket grid over the free triangles -----------------------------------------


def _build_locator(part: ConvexPartition) -> dict[str, np.ndarray]:
    tri_xy = np.ascontiguousarray(part.points[part.triangles].reshape(-1, 6))
    lo = part.center - part.half
    size = 2 * part.half
    n = max(1, int(math.ceil(math.sqrt(2 * len(tri_xy)))))
    h = size / n
    counts = np.zeros(n * n + 1, dtype=np.int64)
    _bucket_triangles(tri_xy, lo, h, n, counts, np.empty(0, np.int64), True)
    cell_start = np.zeros(n * n + 1, dtype=np.int64)
    np.cumsum(counts[:-1], out=cell_start[1:])
    cell_tris = np.empty(int(cell_start[-1]), dtype=np.int64)
    fill = cell_start[:-1].copy()
    _bucket_triangles(tri_xy, lo, h, n, fill, cell_tris, False)
    return {
        "tri_xy": tri_xy,
        "tri_cell": part.triangle_cell,
        "origin": lo.astype(np.float64),
        "params": np.array([h, n], dtype=np.float64),
        "cell_start": cell_start,
        "cell_tris": cell_tris,
    }


@nb.njit(cache=True)
def _bucket_triangles(X, lo, h, n, out, cell_tris, counting):
    for t in range(X.shape[0]):
        xs = (X[t, 0], X[t, 2], X[t, 4])
        ys = (X[t, 1], X[t, 3], X[t, 5])
        i0 = max(0, int(math.floor((min(xs) - lo[0]) / h)))
        i1 = min(n - 1, int(math.floor((max(xs) - lo[0]) / h)))
        j0 = max(0, int(math.floor((min(ys) - lo[1]) / h)))
        j1 = min(n - 1, int(math.floor((max(ys) - lo[1]) / h)))
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                x0 = lo[0] + i * h
                y0 = lo[1] + j * h
                x1 = x0 + h
                y1 = y0 + h
                sep = False
                for k in range(3):
                    ax, ay = xs[k], ys[k]
                    bx, by = xs[(k + 1) % 3], ys[(k + 1) % 3]
                    # the triangle lies left of each CCW edge: the cell is separated if all corners are right
                    c1 = orient2d(ax, ay, bx, by, x0, y0)
                    c2 = orient2d(ax, ay, bx, by, x1, y0)
                    c3 = orient2d(ax, ay, bx, by, x0, y1)
                    c4 = orient2d(ax, ay, bx, by, x1, y1)
                    if c1 < 0 and c2 < 0 and c3 < 0 and c4 < 0:
                        sep = True
                        break
                if sep:
                    continue
                c = j * n + i
                if counting:
                    out[c] += 1
                else:
                    cell_tris[out[c]] = t
                    out[c] += 1


@nb.njit(cache=True)
def _triangle_contains(X, t, px, py) -> bool:
    """Is p in the closed CCW triangle t (rows of X: x0, y0, x1, y1, x2, y2)? Exact."""
    for m in range(3):
        ax, ay = X[t, 2 * m], X[t, 2 * m + 1]
        bx, by = X[t, (2 * m + 2) % 6], X[t, (2 * m + 3) % 6]
        if orient2d(ax, ay, bx, by, px, py) < 0.0:
            return False
    return True


@nb.njit(cache=True)
def _locate_one(X, tri_cell, lo, h, n, cell_start, cell_tris, center, half, n_in, px, py):
    dx, dy = px - center[0], py - center[1]
    if max(abs(dx), abs(dy)) > half:
        if dy <= -abs(dx):
            return n_in + 0
        if dx >= abs(dy):
            return n_in + 1
        if dy >= abs(dx):
            return n_in + 2
        return n_in + 3
    i = min(n - 1, max(0, int(math.floor((px - lo[0]) / h))))
    j = min(n - 1, max(0, int(math.floor((py - lo[1]) / h))))
    c = j * n + i
    best = -1
    best_score = -math.inf
    for k in range(cell_start[c], cell_start[c + 1]):
        t = cell_tris[k]
        score = math.inf
        for m in range(3):
            ax, ay = X[t, 2 * m], X[t, 2 * m + 1]
            bx, by = X[t, (2 * m + 2) % 6], X[t, (2 * m + 3) % 6]
            ex, ey = bx - ax, by - ay
            le = math.hypot(ex, ey)
            score = min(score, (ex * (py - ay) - ey * (px - ax)) / le)  # signed distance, inside > 0
        if _triangle_contains(X, t, px, py):  # exact: p in the closed triangle
            best = t
            break
        if score > best_score:  # else the nearest triangle (p in the object, within rounding of a cell)
            best_score = score
            best = t
    if best < 0:
        return -1
    return tri_cell[best]


@nb.njit(cache=True, parallel=True)
def _locate_many(X, tri_cell, lo, params, cell_start, cell_tris, center, half, n_in, P, out):
    h = params[0]
    n = int(params[1])
    for k in nb.prange(P.shape[0]):
        out[k] = _locate_one(X, tri_cell, lo, h, n, cell_start, cell_tris, center, half, n_in, P[k, 0], P[k, 1])
