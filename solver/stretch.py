"""Minimal cages over vertex pairs and the vertex at infinity (thesis Ch. VI).

A *state* is an unordered pair {p, q} of vertex indices 0..n-1 or the vertex at infinity v₀ (index ``n``
here). Every pair is a state: VI.3's claim that no piece P_pq is empty is false, and pairs that no stretch
ends at still carry transitions. d⁻ of the pieces P_0k is ∞ (VI.5); d⁻ of the others is the max–min separation
over transitions, propagated from them by :func:`solver.propagate.bottleneck` on negated costs (VI.6).

The transitions of VI.4, each an explicit collision-free motion whose least separation is its cost, with the
two changes that the brute-force checks require (docs/stretch.md):

* adjacent: a finger fixed at v_i, the other sliding along an edge e = (v_a, v_b), i ∉ {a, b}, through the
  point of e closest to v_i *clamped to the segment* (it may be v_a or v_b): {P_ia, P_ib} at dist(v_i, e).
  The literal VI.4(i) takes a perpendicular foot inside e only and so misses a finger escaping round a convex
  tip whose two edges both recede from the other finger (false cages).
* non-adjacent: v_i fixed, the other finger flying from v_j straight away from v_i (where that direction does
  not go strictly into the object at v_j) to the first entry point y, then sliding along the entered edge away
  from the foot of v_i to a vertex v_k: {P_ij, P_ik} at |v_i - v_j|; a ray that enters nothing: {P_ij, P_i0}.

``VertexPairStretch.build(..., full=True)`` propagates over exactly that graph: O(n²) nodes and transitions,
n² ray shots. The default gives the same δ⁻ for every pair (tested state by state) on a contracted graph:

1. *Ascent.* Each pair that is not a local maximum of the separation gets one successor, an upward transition
   of cost its own separation: a slide along a receding edge, or, only if neither finger has one, a flight.
   Since every transition costs at most the separation of both its pairs, δ⁻(s) = min(|s|, δ⁻(succ s)), so
   along the chain δ⁻(s) = min(|s|, δ⁻(r)) with r the local maximum (or v₀) it ends at — its *node*.
2. *Saddles.* Every adjacent transition (all of VI.4(i), O(n²) cheap tests) that joins two different nodes
   becomes an edge between them at its cost; edges inside a node are dropped. Other flights never join
   different nodes' ascending directions: a flight starts where the outward direction is free, and the
   separation then rises to first order in a connected set of directions that contains the pair's receding
   slide (second-order ascents along a perpendicular edge, as between parallel facing walls, are adjacent
   transitions). The propagation then runs over the local maxima only.

Queries (VI.3's stretching): a finger whose outward ray (away from the other) misses the object flies off, so
d⁻ = w; otherwise both fly out to x ∈ e_i, y ∈ e_j, x slides along e_i away from the foot of y to a vertex
v_p, then y along e_j away from the foot of v_p to v_q, the separation rising all the way, and
d⁻ = min(w, δ⁻_pq). Two ray shots and two table look-ups per configuration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import ClassVar, Self

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from .cages import CageTable, Kind, form_cages
from .geometry import CagingObject
from .predicates import EdgeGrid, _enters_at_vertex, closest_point_on_segment, first_entry_kernel
from .propagate import bottleneck

__all__ = ["VertexPairStretch", "pair_index", "pair_of_index"]

Progress = Callable[[float, str], None] | None


# --------------------------------------------------------------------------------------------- pair indexing
def pair_index(p: ArrayLike, q: ArrayLike, n: int) -> np.ndarray:
    """State index of the unordered pairs {p, q}, p, q in 0..n (n = v₀): row-major upper triangle of the
    (n+1) x (n+1) pair table."""
    p = np.asarray(p, dtype=np.int64)
    q = np.asarray(q, dtype=np.int64)
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    return lo * (n + 1) - (lo * (lo - 1)) // 2 + (hi - lo)


def pair_of_index(idx: ArrayLike, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pair_index`: (p, q) with p <= q."""
    idx = np.asarray(idx, dtype=np.int64)
    rows = np.arange(n + 1, dtype=np.int64)
    starts = rows * (n + 1) - (rows * (rows - 1)) // 2
    p = np.searchsorted(starts, idx, side="right") - 1
    return p, idx - starts[p] + p


@nb.njit(cache=True, inline="always")
def _pidx(p, q, n):
    p, q, n = np.int64(p), np.int64(q), np.int64(n)  # prange indices are unsigned: keep the arithmetic integral
    if p > q:
        p, q = q, p
    return p * (n + 1) - (p * (p - 1)) // 2 + (q - p)


# ------------------------------------------------------------------------------------------ local geometry
@nb.njit(cache=True, inline="always")
def _dist(V, i, j):
    """|v_i - v_j|: the one formula for every vertex-pair separation (costs, extremes, grasps), so that a pair
    whose δ⁻ is its own separation compares equal."""
    return math.hypot(V[i, 0] - V[j, 0], V[i, 1] - V[j, 1])


@nb.njit(cache=True, parallel=True)
def _dists(V, I, J, out):
    for k in nb.prange(I.shape[0]):
        out[k] = _dist(V, I[k], J[k])


def _pair_dist(V: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    out = np.empty(len(i), dtype=np.float64)
    _dists(V, np.ascontiguousarray(i, dtype=np.int64), np.ascontiguousarray(j, dtype=np.int64), out)
    return out


@nb.njit(cache=True, inline="always")
def _receding(V, nxt, prv, j, ox, oy):
    """A neighbour k of v_j whose edge recedes from o (its point closest to o is v_j), or -1."""
    rx, ry = V[j, 0] - ox, V[j, 1] - oy
    k = nxt[j]
    if rx * (V[k, 0] - V[j, 0]) + ry * (V[k, 1] - V[j, 1]) >= 0.0:
        return k
    k = prv[j]
    if rx * (V[k, 0] - V[j, 0]) + ry * (V[k, 1] - V[j, 1]) >= 0.0:
        return k
    return -1


@nb.njit(cache=True, inline="always")
def _fly(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, a, b):
    """The finger at v_b flies straight away from v_a, then slides along the edge it enters away from the foot
    of v_a (VI.4(ii)). Returns (k, k2): the vertex it ends at (n = it never enters: v₀; -1 = the direction goes
    into the object at v_b) and, when it enters exactly at the foot (either way rises), the other end, else -1."""
    n = V.shape[0]
    dx, dy = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1]
    ln = math.hypot(dx, dy)
    dx, dy = dx / ln, dy / ln
    if _enters_at_vertex(V, nxt, prv, b, dx, dy):
        return -1, -1
    e, t = first_entry_kernel(
        V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, V[b, 0], V[b, 1], dx, dy, -tol, math.inf, b
    )
    if e < 0:
        return n, -1
    f = nxt[e]
    ex, ey = V[f, 0] - V[e, 0], V[f, 1] - V[e, 1]
    # signed length from the foot of v_a to the entry point y, along the edge
    off = ((V[b, 0] + t * dx - V[a, 0]) * ex + (V[b, 1] + t * dy - V[a, 1]) * ey) / math.hypot(ex, ey)
    if off > tol:
        return (f if f != a else e), -1  # (the end is never v_a itself; guard against rounding)
    if off < -tol:
        return (e if e != a else f), -1
    if f == a:
        return e, -1
    if e == a:
        return f, -1
    return f, e


# ----------------------------------------------------------------------------------------- the transitions
@nb.njit(cache=True, parallel=True)
def _flights(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, K1, K2):
    """VI.4(ii) for every ordered pair (v_i fixed, v_j flying): K1/K2[i, j] = where it ends (see _fly)."""
    n = V.shape[0]
    for i in nb.prange(n):
        for j in range(n):
            K1[i, j] = -1
            K2[i, j] = -1
            if j != i:
                K1[i, j], K2[i, j] = _fly(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, i, j)


@nb.njit(cache=True, parallel=True)
def _successors(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, succ):
    """succ[s]: one upward transition out of the pair s = {i, j} — a slide of either finger along an edge
    receding from the other (the clamped VI.4(i) transition, cost |v_i - v_j|), else a flight of either
    (VI.4(ii), same cost) — or -1 where there is none: {v_i, v_j} is a local maximum of the separation.
    Pairs with v₀ and coincident pairs lead to v₀'s root {v₀, v₀}. Rays are shot only for pairs without a
    receding edge."""
    n = V.shape[0]
    top = _pidx(n, n, n)
    for k in nb.prange((n + 1) // 2):  # rows k and n-1-k together: balanced work per iteration
        for r in range(2):
            i = np.int64(k) if r == 0 else np.int64(n - 1) - np.int64(k)
            if r == 1 and i == k:
                continue
            succ[_pidx(i, i, n)] = top
            succ[_pidx(i, n, n)] = top
            for j in range(i + 1, n):
                t = -1
                c = _receding(V, nxt, prv, j, V[i, 0], V[i, 1])
                if c >= 0:
                    t = _pidx(i, c, n)
                else:
                    c = _receding(V, nxt, prv, i, V[j, 0], V[j, 1])
                    if c >= 0:
                        t = _pidx(c, j, n)
                    else:
                        c, _ = _fly(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, i, j)
                        if c >= 0:
                            t = _pidx(i, c, n)
                        else:
                            c, _ = _fly(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, j, i)
                            if c >= 0:
                                t = _pidx(j, c, n)
                succ[_pidx(i, j, n)] = t
    succ[top] = -1


@nb.njit(cache=True)
def _roots(succ):
    """The root each state's chain of successors ends at (a cycle, impossible in exact arithmetic since each
    step raises the separation, would be cut where it closes)."""
    S = succ.shape[0]
    root = np.full(S, -1, dtype=np.int64)  # -1 unknown, -2 on the current path
    stack = np.empty(1024, dtype=np.int64)
    for s0 in range(S):
        if root[s0] >= 0:
            continue
        top = 0
        s = s0
        while True:
            rs = root[s]
            if rs >= 0:
                r = rs
                break
            if rs == -2:
                r = s
                break
            t = succ[s]
            if t < 0:
                r = s
                break
            root[s] = -2
            if top == stack.shape[0]:
                bigger = np.empty(2 * top, dtype=np.int64)
                bigger[:top] = stack
                stack = bigger
            stack[top] = s
            top += 1
            s = t
        root[r] = r
        for k in range(top):
            root[stack[k]] = r
    return root


@nb.njit(cache=True)
def _number_nodes(root, node_of):
    """node_of[s] = the number of s's root among the roots in index order; returns the number of nodes."""
    k = 0
    for s in range(root.shape[0]):
        if root[s] == s:
            node_of[s] = k
            k += 1
    for s in range(root.shape[0]):
        node_of[s] = node_of[root[s]]
    return k


@nb.njit(cache=True, parallel=True)
def _transitions(V, nxt, K1, K2, node_of, offsets, fill, A, B, C, counts):
    """The transitions of VI.4 — (i) clamped adjacent, (ii) the flights in K1/K2 (empty: none) — as edges
    between the nodes their states belong to; edges inside one node are dropped. The first pass counts per
    row, the second (``fill``) writes."""
    n = V.shape[0]
    for i in nb.prange(n):
        k = offsets[i]
        px, py = V[i, 0], V[i, 1]
        row = np.empty(n, dtype=node_of.dtype)  # the nodes of the pairs {i, e}: one gather, each read twice
        for e in range(n):
            row[e] = node_of[_pidx(i, e, n)]
        for e in range(n):
            b = nxt[e]
            if e == i or b == i:
                continue
            na, nb_ = row[e], row[b]
            if na == nb_:
                continue
            if fill:
                cx, cy, s = closest_point_on_segment(px, py, V[e, 0], V[e, 1], V[b, 0], V[b, 1])
                A[k] = na
                B[k] = nb_
                if s <= 0.0:  # clamped to an end: exactly that pair's separation
                    C[k] = _dist(V, i, e)
                elif s >= 1.0:
                    C[k] = _dist(V, i, b)
                else:
                    C[k] = math.hypot(px - cx, py - cy)
            k += 1
        for j in range(K1.shape[1]):
            if j == i:
                continue
            na = node_of[_pidx(i, j, n)]
            for K in (K1, K2):
                t = K[i, j]
                if t < 0:
                    continue
                nb_ = node_of[_pidx(i, t, n)]
                if na == nb_:
                    continue
                if fill:
                    A[k] = na
                    B[k] = nb_
                    C[k] = _dist(V, i, j)
                k += 1
        counts[i] = k - offsets[i]


def _grid_args(grid: EdgeGrid) -> tuple:
    return (
        grid.vertices, grid.nxt, grid.prv, grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start,
        grid.cell_edges, grid.tol,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def _slide_end(V, nxt, e, px, py, fx, fy):
    """The end of edge e reached by sliding a finger at p along e away from the foot of f (VI.3(b))."""
    f = nxt[e]
    off = (px - fx) * (V[f, 0] - V[e, 0]) + (py - fy) * (V[f, 1] - V[e, 1])
    return f if off >= 0.0 else e


@nb.njit(cache=True)
def stretch_piece(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, node_of, node_d, node_cage, ux, uy, vx, vy):
    """Stretch one configuration (VI.3): both fingers fly out along their line, away from each other, to
    x ∈ e_u, y ∈ e_w; x slides along e_u away from the foot of y to v_p, then y along e_w away from the foot
    of v_p to v_q.

    Returns (δ⁻, cage, eu, ew, p, q): the value and minimal cage of the pair's node, the entered edges and the
    pair; (∞, -1, -1, -1, -1, -1) when an outward ray is free (that finger flies off) or the fingers coincide.
    """
    n = V.shape[0]
    none = np.int64(-1)
    dx, dy = ux - vx, uy - vy
    w = math.hypot(dx, dy)
    if w == 0.0:
        return math.inf, none, none, none, none, none
    dx, dy = dx / w, dy / w
    eu, tu = first_entry_kernel(
        V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, ux, uy, dx, dy, -tol, math.inf, -1
    )
    if eu < 0:
        return math.inf, none, none, none, none, none
    ew, tw = first_entry_kernel(
        V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vx, vy, -dx, -dy, -tol, math.inf, -1
    )
    if ew < 0:
        return math.inf, none, none, none, none, none
    xx, xy = ux + tu * dx, uy + tu * dy
    yx, yy = vx - tw * dx, vy - tw * dy
    p = _slide_end(V, nxt, eu, xx, xy, yx, yy)
    q = _slide_end(V, nxt, ew, yx, yy, V[p, 0], V[p, 1])
    node = node_of[_pidx(p, q, n)]
    return node_d[node], np.int64(node_cage[node]), np.int64(eu), np.int64(ew), np.int64(p), np.int64(q)


@nb.njit(cache=True, parallel=True)
def _pieces_many(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, node_of, node_d, node_cage, U, W, crit, cage):
    for k in nb.prange(U.shape[0]):
        d, c, _, _, _, _ = stretch_piece(
            V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, node_of, node_d, node_cage,
            U[k, 0], U[k, 1], W[k, 0], W[k, 1],
        )  # fmt: skip
        crit[k] = d
        cage[k] = c


# ------------------------------------------------------------------------------------------------- the model
class VertexPairStretch:
    """The stretch model of one object: δ⁻ of every vertex pair, the minimal cages, d⁻ queries (Ch. VI).

    Storage: per state (see :func:`pair_index`) the node of the propagated graph it takes its value from
    (``node_of``); per node δ⁻ (``node_d``, ∞ at v₀) and the minimal cage id (``node_cage``, -1 if none).
    δ⁻ of a state is min(its separation, ``node_d[node_of[state]]``). A cage needs a margin above ``tol``:
    separations within the geometric tolerance of δ⁻ count as equal. Cage pieces are vertex index pairs
    (p, q), p < q; v₀ (which would be written -1) is never in a cage.
    """

    method = "stretch"
    kind: ClassVar[Kind] = "minimal"
    prefix: ClassVar[str] = "st_"

    def __init__(
        self,
        vertices: np.ndarray,
        nxt: np.ndarray,
        tol: float,
        node_of: np.ndarray,
        node_d: np.ndarray,
        node_cage: np.ndarray,
        cages: CageTable,
        timings: dict[str, float] | None = None,
        unreached: int = 0,
    ) -> None:
        self.vertices = vertices
        self.nxt = nxt
        self.n = int(len(vertices))
        self.tol = float(tol)
        self.node_of = node_of
        self.node_d = node_d
        self.node_cage = node_cage
        self.cages = cages
        self.timings = dict(timings or {})
        self.unreached = unreached  # nodes no transition reaches (0 unless the transition set is incomplete)

    @classmethod
    def build(cls, obj: CagingObject, grid: EdgeGrid, progress: Progress = None, *, full: bool = False) -> Self:
        """States, transitions (VI.4–VI.5), max–min propagation and disjoint-set cages (VI.6).

        ``full=True`` propagates over every state with every transition of VI.4 (O(n²) nodes; the reference the
        default contracted graph is tested against).
        """
        report = progress or (lambda f, s: None)
        timings: dict[str, float] = {}
        V = np.ascontiguousarray(obj.vertices, dtype=np.float64)
        nxt = np.asarray(obj.nxt, dtype=np.int64)
        n = len(V)
        S = (n + 1) * (n + 2) // 2
        idx_t = np.int32 if S < 2**31 else np.int64
        top = int(pair_index(n, n, n))
        t0 = time.perf_counter()
        report(0.0, "stretch: ascent")
        if full:  # every flight of VI.4(ii), for the edges of the full graph
            K1 = np.empty((n, n), dtype=idx_t)
            K2 = np.empty((n, n), dtype=idx_t)
            _flights(*_grid_args(grid), K1, K2)
            node_of = np.arange(S, dtype=idx_t)
            n_nodes = S
            sources = np.concatenate([pair_index(np.arange(n + 1), n, n), pair_index(np.arange(n), np.arange(n), n)])
        else:  # flights only where they are a pair's way up; every other flight stays inside its node
            K1 = K2 = np.empty((0, 0), dtype=idx_t)
            succ = np.empty(S, dtype=np.int64)
            _successors(*_grid_args(grid), succ)
            root = _roots(succ)
            del succ
            node_of = np.empty(S, dtype=idx_t)
            n_nodes = int(_number_nodes(root, node_of))
            del root
            sources = np.array([top])
        t2 = time.perf_counter()
        timings["stretch_ascent"] = t2 - t0
        report(0.7, "stretch: transitions")
        counts = np.zeros(n, dtype=np.int64)
        zi, zf = np.empty(0, dtype=np.int64), np.empty(0, dtype=np.float64)
        _transitions(V, nxt, K1, K2, node_of, np.zeros(n, dtype=np.int64), False, zi, zi, zf, counts)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        m = int(counts.sum())
        a = np.empty(m, dtype=np.int64)
        b = np.empty(m, dtype=np.int64)
        cost = np.empty(m, dtype=np.float64)
        _transitions(V, nxt, K1, K2, node_of, offsets, True, a, b, cost, counts)
        del K1, K2
        t3 = time.perf_counter()
        timings["stretch_transitions"] = t3 - t2
        report(0.85, "stretch: propagation")
        init = np.full(n_nodes, np.inf)
        init[node_of[sources]] = -np.inf  # δ⁻ = ∞ at v₀ (VI.5)
        neg, dsu = bottleneck(n_nodes, a, b, -cost, init, grid.tol)
        del a, b, cost, init
        unreached = int(np.sum(neg == np.inf))
        node_d = np.where(neg == np.inf, 0.0, -neg)
        t4 = time.perf_counter()
        timings["stretch_propagate"] = t4 - t3
        report(0.95, "stretch: cages")
        node_cage, cages = _cages(V, n, obj.tol, node_of, node_d, dsu)
        timings["stretch_cages"] = time.perf_counter() - t4
        report(1.0, "stretch: done")
        return cls(V, nxt, obj.tol, node_of, node_d, node_cage, cages, timings, unreached)

    # ------------------------------------------------------------------------------------------------ query
    def pieces(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vertex pair each configuration stretches to (VI.3), whatever its separation: (δ⁻, cage id).

        δ⁻ is the value of the pair's node (∞ where a finger's outward ray is free or the fingers coincide:
        the vertex at infinity); the cage id is the node's minimal cage or -1. A configuration is
        stretch-caged exactly when w > δ⁻ + tol and the id is not -1 (:meth:`query`).
        """
        U = np.ascontiguousarray(U, dtype=np.float64).reshape(-1, 2)
        W = np.ascontiguousarray(V, dtype=np.float64).reshape(-1, 2)
        crit = np.empty(len(U), dtype=np.float64)
        cage = np.empty(len(U), dtype=np.int64)
        _pieces_many(*self.kernel_args(grid), U, W, crit, cage)
        return crit, cage

    def kernel_args(self, grid: EdgeGrid) -> tuple:
        """The arrays :func:`stretch_piece` takes (for kernels that stretch in a loop)."""
        return (*_grid_args(grid), self.node_of, self.node_d, self.node_cage)

    def query(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d⁻ and the minimal cage id (-1 = none) of configurations (U, V) not in collision (VI.3, like V.5)."""
        U = np.ascontiguousarray(U, dtype=np.float64).reshape(-1, 2)
        W = np.ascontiguousarray(V, dtype=np.float64).reshape(-1, 2)
        w = np.hypot(*(U - W).T)
        crit, cage = self.pieces(grid, U, W)
        caged = (w > crit + self.tol) & (cage >= 0)
        return np.where(caged, crit, w), np.where(caged, cage, -1)

    def pair_d_minus(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """δ⁻ of the configurations at vertex pairs (v_p, v_q); index n or -1 is v₀ (δ⁻ = ∞)."""
        p = np.asarray(p, dtype=np.int64).ravel()
        q = np.asarray(q, dtype=np.int64).ravel()
        p = np.where(p < 0, self.n, p)
        q = np.where(q < 0, self.n, q)
        sep = np.full(len(p), np.inf)
        real = (p < self.n) & (q < self.n)
        sep[real] = _pair_dist(self.vertices, p[real], q[real])
        return np.minimum(sep, self.node_d[self.node_of[pair_index(p, q, self.n)]])

    # --------------------------------------------------------------------------------------- serialisation
    def arrays(self) -> dict[str, np.ndarray]:
        out = {
            "st_vertices": self.vertices,
            "st_nxt": self.nxt,
            "st_tol": np.array([self.tol]),
            "st_node_of": self.node_of,
            "st_node_d": self.node_d,
            "st_node_cage": self.node_cage,
        }
        out.update(self.cages.to_arrays("st_cage_"))
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> Self:
        return cls(
            a["st_vertices"], a["st_nxt"], float(a["st_tol"][0]), a["st_node_of"], a["st_node_d"],
            a["st_node_cage"], CageTable.from_arrays("st_cage_", a, "minimal"),
        )  # fmt: skip


@nb.njit(cache=True, parallel=True)
def _caging_rows(V, n, tol, node_of, node_d, mask, counts):
    """mask[s] for the pairs p < q whose separation exceeds their node's finite δ⁻ by more than tol; counts[p]
    their number per row p."""
    for k in nb.prange((n + 1) // 2):  # rows k and n-1-k together: balanced work per iteration
        for r in range(2):
            i = np.int64(k) if r == 0 else np.int64(n - 1) - np.int64(k)
            if r == 1 and i == k:
                continue
            s = _pidx(i, i, n)  # the row's states {i, j}, j > i, follow {i, i} in order
            m = 0
            for j in range(i + 1, n):
                s += 1
                d = node_d[node_of[s]]
                hit = math.isfinite(d) and _dist(V, i, j) > d + tol
                mask[s] = hit
                m += hit
            counts[i] = m


@nb.njit(cache=True, parallel=True)
def _caging_fill(V, n, node_of, node_d, mask, offsets, cand, P, Q, sep, dl):
    for k in nb.prange((n + 1) // 2):
        for r in range(2):
            i = np.int64(k) if r == 0 else np.int64(n - 1) - np.int64(k)
            if r == 1 and i == k:
                continue
            s = _pidx(i, i, n)
            m = offsets[i]
            for j in range(i + 1, n):
                s += 1
                if mask[s]:
                    cand[m], P[m], Q[m], sep[m], dl[m] = s, i, j, _dist(V, i, j), node_d[node_of[s]]
                    m += 1


def _caging_pairs(
    V: np.ndarray, n: int, tol: float, node_of: np.ndarray, node_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The vertex pairs p < q (states in increasing order) whose separation exceeds their node's finite δ⁻ by
    more than tol, row-parallel in two passes: (state, p, q, separation, δ⁻)."""
    mask = np.zeros(len(node_of), dtype=np.bool_)
    counts = np.zeros(n, dtype=np.int64)
    _caging_rows(V, n, tol, node_of, node_d, mask, counts)
    offsets = np.zeros(n, dtype=np.int64)
    np.cumsum(counts[:-1], out=offsets[1:])
    m = int(counts.sum())
    cand, P, Q = (np.empty(m, dtype=np.int64) for _ in range(3))
    sep, dl = np.empty(m, dtype=np.float64), np.empty(m, dtype=np.float64)
    _caging_fill(V, n, node_of, node_d, mask, offsets, cand, P, Q, sep, dl)
    return cand, P, Q, sep, dl


def _cages(
    V: np.ndarray, n: int, tol: float, node_of: np.ndarray, node_d: np.ndarray, dsu: np.ndarray
) -> tuple[np.ndarray, CageTable]:
    """Minimal cages (VI.6): the pairs whose separation exceeds their δ⁻ (by more than tol), grouped by the
    disjoint-set root of their node; the grasp is the member pair of greatest separation. Pieces are vertex
    index pairs p <= q (v₀, which would be -1, is never in a cage)."""
    node_cage = np.full(len(node_d), -1, dtype=np.int32)
    cand, p, q, sep, delta = _caging_pairs(V, n, tol, node_of, node_d)
    nodes = node_of[cand]
    groups = form_cages(delta, dsu[nodes], sep, squeeze=False, tol=tol)
    best, members = groups.best, groups.members
    pieces = np.stack([p[members], q[members]], axis=1)
    cages, cage_of = groups.table(V[p[best]], V[q[best]], sep[best], pieces, n, tol)
    node_cage[nodes] = cage_of
    return node_cage, cages
