"""Maximal (squeeze) cages of a 3D mesh over pairs of convex cells (thesis Ch. VII, VII.2; the note's point 5).

A piece is R_A × R_B for two convex cells of :mod:`solver.cells3d`. It is convex in ℝ⁶ and the separation is
convex on it, so d⁺(u, v) = max(|u − v|, δ_AB) for every configuration in it. Pieces (A, C) and (B, C) are
joined where A and B share a face s, at cost min{|x − y| : x ∈ s, y ∈ C}; δ is the bottleneck value from the
diagonal pieces (A, A) (Lemma IV.2.4), found by the min–max Dijkstra of Fig. V.4, which also merges caging sets
into cages (V.4).

The piece graph is never built: with r cells it has ~r²/2 pieces and (interfaces × r) transitions. Instead:

- the least separation of every piece, ``ext`` (the distance between its two cells), is computed first (GJK,
  certified, with exhaustive feature pairs as the fallback: :func:`solver.predicates3d.hull_distance`);
- the propagation generates each piece's transitions when the piece is settled and costs one exactly only when
  it can matter: every transition cost into (N, F) is at least max(ext of both pieces), so a neighbour whose
  tentative δ is already at most that bound, or already equal to its own ``ext`` (δ ≥ ext always), is skipped
  without computing anything (lazy evaluation; ``stats`` counts the exact costs).

A piece cages when its least separation is below δ by more than the mesh tolerance; pieces with one
disjoint-set root form one cage (:func:`solver.cages.form_cages`). Each cage's grasp is canonical: among the
closest pairs of its member pieces within the tolerance of its least separation, the lexicographically least
(fingers ordered), found from every vertex–triangle and edge–edge closest pair of the two cells — where the
least separation is reached along a family (parallel faces or edges) the least end of it, whatever the face
and vertex order. The cages are a :class:`solver.cages.CageTable` with D = 3, ranked as in 2D.

The propagation's priority queue is numba's ``heapq`` on (δ, piece) pairs with lazy deletion (an improved
piece is pushed again; stale entries are skipped when popped); its disjoint set is the one of
:mod:`solver.mesh`. Nothing here depends on :mod:`solver.propagate`.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from typing import Any, ClassVar

import numba as nb
import numpy as np

from .cages import CageGroups, CageTable, Kind, canonical_grasps, form_cages, offer_grasp3
from .cells3d import CellComplex, _locate_one, build_cells
from .mesh import Mesh, _root
from .predicates3d import closest_on_segments, closest_on_triangle, feature_distance, hull_distance

__all__ = ["MeshSqueeze", "piece_index", "piece_pairs"]

Progress = Callable[[float, str], None] | None


# ------------------------------------------------------------------------------------------ piece indexing
def piece_index(i: Any, j: Any, r: int) -> np.ndarray:
    """Index of the unordered cell pair {i, j} among r(r+1)/2 pieces (row-major upper triangle)."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    a, b = np.minimum(i, j), np.maximum(i, j)
    return a * r - (a * (a - 1)) // 2 + (b - a)


def piece_pairs(p: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`piece_index` (i <= j)."""
    p = np.asarray(p, dtype=np.int64)
    i = np.empty_like(p)
    j = np.empty_like(p)
    _decode_many(p, r, i, j)
    return i, j


@nb.njit(cache=True, inline="always")
def _tri(i, j, r):
    if i > j:
        i, j = j, i
    return i * r - (i * (i - 1)) // 2 + (j - i)


@nb.njit(cache=True)
def _decode(p, r):
    b = 2 * r + 1
    i = int((b - math.sqrt(max(0.0, b * b - 8.0 * p))) / 2.0)
    i = max(0, min(r - 1, i))
    while i > 0 and i * r - (i * (i - 1)) // 2 > p:
        i -= 1
    while i + 1 < r and (i + 1) * r - ((i + 1) * i) // 2 <= p:
        i += 1
    return i, i + (p - (i * r - (i * (i - 1)) // 2))


@nb.njit(cache=True)
def _decode_many(p, r, I, J):
    for k in range(p.shape[0]):
        I[k], J[k] = _decode(p[k], r)


# ------------------------------------------------------------------------------------------ distances
@nb.njit(cache=True)
def _set_distance(Pv, PT, PE, Qv, QT, QE, slack, out, stats):
    d = hull_distance(Pv, Qv, slack, out)
    if d < 0.0:
        stats[1] += 1
        d = feature_distance(Pv, PT, PE, Qv, QT, QE)
    return d


@nb.njit(cache=True, parallel=True)
def _all_ext(cvptr, cxyz, ctptr, ctri, ceptr, cedge, slack, ext, fallbacks):
    r = cvptr.shape[0] - 1
    for i in nb.prange(r):
        out = np.empty(6)
        stats = np.zeros(2, dtype=np.int64)
        base = i * r - (i * (i - 1)) // 2
        ext[base] = 0.0
        Pv = cxyz[cvptr[i] : cvptr[i + 1]]
        PT = ctri[ctptr[i] : ctptr[i + 1]]
        PE = cedge[ceptr[i] : ceptr[i + 1]]
        for j in range(i + 1, r):
            ext[base + j - i] = _set_distance(
                Pv, PT, PE, cxyz[cvptr[j] : cvptr[j + 1]], ctri[ctptr[j] : ctptr[j + 1]],
                cedge[ceptr[j] : ceptr[j + 1]], slack, out, stats,
            )  # fmt: skip
        fallbacks[i] = stats[1]


# ------------------------------------------------------------------------------------------ propagation
@nb.njit(cache=True)
def _cost(s, c, ivptr, ixyz, itptr, itri, ieptr, iedge, cvptr, cxyz, ctptr, ctri, ceptr, cedge, slack, out, stats):
    stats[0] += 1
    return _set_distance(
        ixyz[ivptr[s] : ivptr[s + 1]], itri[itptr[s] : itptr[s + 1]], iedge[ieptr[s] : ieptr[s + 1]],
        cxyz[cvptr[c] : cvptr[c + 1]], ctri[ctptr[c] : ctptr[c + 1]], cedge[ceptr[c] : ceptr[c + 1]],
        slack, out, stats,
    )  # fmt: skip


@nb.njit(cache=True)
def _propagate_lazy(
    r, ext, adj_ptr, adj_if, adj_nb, ivptr, ixyz, itptr, itri, ieptr, iedge,
    cvptr, cxyz, ctptr, ctri, ceptr, cedge, slack, tol, delta, parent, stats,
):  # fmt: skip
    """Min–max Dijkstra over the implicit piece graph with lazily costed transitions (see the module doc)."""
    n = delta.shape[0]
    done = np.zeros(n, dtype=np.bool_)
    out = np.empty(6)
    heap = [(0.0, _tri(i, i, r)) for i in range(r)]  # already a heap: equal keys, increasing pieces
    for i in range(r):
        delta[_tri(i, i, r)] = 0.0
    while len(heap) > 0:
        dp, p = heapq.heappop(heap)
        if done[p] or dp > delta[p]:
            continue  # a stale entry of a piece improved or settled since
        done[p] = True
        ep = ext[p]
        A, C = _decode(p, r)
        for side in range(2):
            if side == 1 and A == C:
                break
            M = A if side == 0 else C
            X = C if side == 0 else A
            for k in range(adj_ptr[M], adj_ptr[M + 1]):
                N = adj_nb[k]
                q = _tri(N, X, r)
                eq = ext[q]
                if done[q]:
                    # caging sets merge through a transition cheaper than their common δ by more than tol
                    if delta[q] == dp and max(ep, eq) < dp - tol:
                        t = _cost(adj_if[k], X, ivptr, ixyz, itptr, itri, ieptr, iedge, cvptr, cxyz, ctptr, ctri,
                                  ceptr, cedge, slack, out, stats)  # fmt: skip
                        if t < dp - tol:
                            rp = _root(parent, p)
                            rq = _root(parent, q)
                            if rp != rq:
                                parent[max(rp, rq)] = min(rp, rq)
                    continue
                dq = delta[q]
                if dq <= eq or max(dp, max(ep, eq)) >= dq:
                    continue
                if X == M or X == N:  # noqa: SIM109 (numba)
                    t = 0.0
                else:
                    t = _cost(adj_if[k], X, ivptr, ixyz, itptr, itri, ieptr, iedge, cvptr, cxyz, ctptr, ctri,
                              ceptr, cedge, slack, out, stats)  # fmt: skip
                v = max(dp, t)
                if v < dq:
                    delta[q] = v
                    heapq.heappush(heap, (v, q))
    for i in range(n):
        parent[i] = _root(parent, i)


# ------------------------------------------------------------------------------------------ canonical grasps
@nb.njit(cache=True, parallel=True)
def _least_pairs(I, J, thr, cvptr, cxyz, ctptr, ctri, ceptr, cedge, tol, out):
    """Per piece (cells I[k], J[k]): the least closest-pair candidate within thr[k] (rows of ``out``, zeroed):
    every vertex of one cell with its closest point on each boundary triangle of the other, and the closest
    points of every edge pair (see ``offer_grasp3``). The vertices of the set of closest pairs of two convex
    cells are among them (a vertex of either in the other's face, or two edges crossing), so its least pair is."""
    for k in nb.prange(I.shape[0]):
        t2 = thr[k] * thr[k]
        for side in range(2):
            a = I[k] if side == 0 else J[k]
            b = J[k] if side == 0 else I[k]
            P = cxyz[cvptr[a] : cvptr[a + 1]]
            Q = cxyz[cvptr[b] : cvptr[b + 1]]
            QT = ctri[ctptr[b] : ctptr[b + 1]]
            for i in range(P.shape[0]):
                px, py, pz = P[i, 0], P[i, 1], P[i, 2]
                for t in range(QT.shape[0]):
                    x, y, z = QT[t, 0], QT[t, 1], QT[t, 2]
                    qx, qy, qz = closest_on_triangle(
                        px, py, pz, Q[x, 0], Q[x, 1], Q[x, 2], Q[y, 0], Q[y, 1], Q[y, 2], Q[z, 0], Q[z, 1], Q[z, 2]
                    )
                    if (qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2 <= t2:
                        offer_grasp3(out, k, px, py, pz, qx, qy, qz, tol)
        P = cxyz[cvptr[I[k]] : cvptr[I[k] + 1]]
        Q = cxyz[cvptr[J[k]] : cvptr[J[k] + 1]]
        PE = cedge[ceptr[I[k]] : ceptr[I[k] + 1]]
        QE = cedge[ceptr[J[k]] : ceptr[J[k] + 1]]
        for e in range(PE.shape[0]):
            a0, a1 = P[PE[e, 0]], P[PE[e, 1]]
            for f in range(QE.shape[0]):
                b0, b1 = Q[QE[f, 0]], Q[QE[f, 1]]
                s, t = closest_on_segments(a0[0], a0[1], a0[2], a1[0], a1[1], a1[2], b0[0], b0[1], b0[2], b1[0],
                                           b1[1], b1[2])  # fmt: skip
                ux, uy, uz = a0[0] + s * (a1[0] - a0[0]), a0[1] + s * (a1[1] - a0[1]), a0[2] + s * (a1[2] - a0[2])
                vx, vy, vz = b0[0] + t * (b1[0] - b0[0]), b0[1] + t * (b1[1] - b0[1]), b0[2] + t * (b1[2] - b0[2])
                if (ux - vx) ** 2 + (uy - vy) ** 2 + (uz - vz) ** 2 <= t2:
                    offer_grasp3(out, k, ux, uy, uz, vx, vy, vz, tol)


def _canonical_grasps(
    cx: CellComplex, groups: CageGroups, ext: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """The canonical grasp of each cage (see the module doc): (u, v), each (g, 3)."""
    group, pieces = groups.near_best(ext, tol)
    I, J = piece_pairs(pieces, cx.n_cells)
    out = np.zeros((len(pieces), 7))
    if len(pieces):
        thr = ext[groups.best][group] + tol
        _least_pairs(I, J, thr, cx.cell_vptr, cx.cell_xyz, cx.cell_tptr, cx.cell_tri, cx.cell_eptr, cx.cell_edge,
                     tol, out)  # fmt: skip
    found = out[:, 6] > 0
    return canonical_grasps(group[found], out[found, :3], out[found, 3:6], len(groups), tol)


# --------------------------------------------------------------------------------------------- queries
@nb.njit(cache=True, parallel=True)
def _query_kernel(
    P, T, tet_cell, lo, params, start, tets, corners, center, n_inner, faces, r, delta, cage_of, U, V,
    w_out, coll, d_out, id_out,
):  # fmt: skip
    h = params[0]
    n = int(params[1])
    for k in nb.prange(U.shape[0]):
        a = _locate_one(P, T, tet_cell, lo, h, n, start, tets, corners, center, n_inner, faces, U[k])
        b = _locate_one(P, T, tet_cell, lo, h, n, start, tets, corners, center, n_inner, faces, V[k])
        dx, dy, dz = U[k, 0] - V[k, 0], U[k, 1] - V[k, 1], U[k, 2] - V[k, 2]
        w = math.sqrt(dx * dx + dy * dy + dz * dz)
        w_out[k] = w
        if a < 0 or b < 0:
            coll[k] = True
            d_out[k] = math.nan
            id_out[k] = -1
            continue
        coll[k] = False
        q = _tri(a, b, r)
        d = delta[q]
        c = cage_of[q]
        if w < d and c >= 0:
            d_out[k] = d
            id_out[k] = c
        else:
            d_out[k] = w
            id_out[k] = -1


class MeshSqueeze:
    """The convex-cell piece graph of a mesh, propagated: δ per cell pair and the maximal cages."""

    method = "convex3d"
    kind: ClassVar[Kind] = "maximal"
    prefix: ClassVar[str] = "m3_"

    def __init__(
        self,
        cells: CellComplex,
        delta: np.ndarray,
        cage_of: np.ndarray,
        cages: CageTable,
        tol: float,
        timings: dict[str, float] | None = None,
        counts: dict[str, int] | None = None,
    ) -> None:
        self.cells = cells
        self.delta = delta
        self.cage_of = cage_of
        self.cages = cages
        self.tol = tol
        self.timings = dict(timings or {})
        self.counts = dict(counts or {})

    @property
    def n_cells(self) -> int:
        return self.cells.n_cells

    @classmethod
    def build(cls, mesh: Mesh, progress: Progress = None) -> MeshSqueeze:
        timings: dict[str, float] = {}
        cx, t_cells = build_cells(mesh)
        timings.update(t_cells)
        if progress:
            progress(0.2, "convex cells")
        r = cx.n_cells
        n_pieces = r * (r + 1) // 2
        geo = (cx.cell_vptr, cx.cell_xyz, cx.cell_tptr, cx.cell_tri, cx.cell_eptr, cx.cell_edge)
        t0 = time.perf_counter()
        ext = np.empty(n_pieces)
        fb = np.zeros(r, dtype=np.int64)
        _all_ext(*geo, mesh.slack, ext, fb)
        timings["piece_minima"] = time.perf_counter() - t0
        if progress:
            progress(0.45, "piece minima")
        t0 = time.perf_counter()
        delta = np.full(n_pieces, np.inf)
        parent = np.arange(n_pieces, dtype=np.int64)
        stats = np.zeros(2, dtype=np.int64)
        ifs = (cx.if_vptr, cx.if_xyz, cx.if_tptr, cx.if_tri, cx.if_eptr, cx.if_edge)
        _propagate_lazy(r, ext, cx.adj_ptr, cx.adj_if, cx.adj_nb, *ifs, *geo, mesh.slack, mesh.tol, delta, parent,
                        stats)  # fmt: skip
        timings["propagation"] = time.perf_counter() - t0
        if progress:
            progress(0.9, "propagation")
        t0 = time.perf_counter()
        groups = form_cages(delta, parent, ext, squeeze=True, tol=mesh.tol)
        u, v = _canonical_grasps(cx, groups, ext, mesh.tol)
        I, J = piece_pairs(groups.members, r)
        table, cage_of = groups.table(u, v, ext[groups.best], np.stack([I, J], axis=1), r, mesh.tol)
        cage_of = cage_of.astype(np.int32)
        timings["cages"] = time.perf_counter() - t0
        counts = {
            "tetrahedra": int(cx.n_tets_total),
            "free_tetrahedra": int((cx.tet_cell >= 0).sum()),
            "cells": int(r),
            "interfaces": int(cx.n_interfaces),
            "pieces": int(n_pieces),
            "transitions": int(cx.n_interfaces * r),
            "transitions_costed": int(stats[0]),
            "distance_fallbacks": int(stats[1] + fb.sum()),
            "maximal_cages": len(table),
        }
        return cls(cx, delta, cage_of, table, mesh.tol, timings, counts)

    # --- queries -----------------------------------------------------------------------------------------
    def query(self, U: np.ndarray, V: np.ndarray):
        """(separation, in_collision, d_plus, maximal_cage_id) of configurations U, V (N, 3) each."""
        cx = self.cells
        N = len(U)
        w = np.empty(N)
        coll = np.empty(N, dtype=np.bool_)
        d = np.empty(N)
        ids = np.empty(N, dtype=np.int64)
        from .cells3d import _FACES_NB

        _query_kernel(
            cx.points, cx.tets, cx.tet_cell, cx.loc_origin, cx.loc_params, cx.loc_start, cx.loc_tets, cx.corners,
            cx.center, cx.n_inner, _FACES_NB, cx.n_cells, self.delta, self.cage_of, U, V, w, coll, d, ids,
        )  # fmt: skip
        return w, coll, d, ids

    def squeeze_cells_for(self, cell: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For a first finger in ``cell``: every cell B, δ of the piece (cell, B), and its cage id (-1 none)."""
        r = self.n_cells
        B = np.arange(r)
        idx = piece_index(np.full(r, cell), B, r)
        return B, np.asarray(self.delta[idx]), np.asarray(self.cage_of[idx]).astype(np.int64)

    # --- (de)serialisation -------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        out = self.cells.arrays("m3_cells_")
        out["m3_delta"] = self.delta
        out["m3_cage_of"] = self.cage_of
        out.update(self.cages.to_arrays("m3_cage_"))
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], tol: float, counts: dict[str, int]) -> MeshSqueeze:
        cells = CellComplex.from_arrays("m3_cells_", a)
        cages = CageTable.from_arrays("m3_cage_", a, "maximal")
        return cls(cells, a["m3_delta"], a["m3_cage_of"], cages, tol, {}, counts)
