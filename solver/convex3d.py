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
disjoint-set root form one cage. Cages are stored as columns (:class:`MeshCageTable`), strongest first.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .cells3d import CellComplex, _locate_one, build_cells
from .mesh import Mesh
from .predicates3d import feature_distance, hull_distance
from .propagate import _find, _flatten, _sift_down, _sift_up

__all__ = ["MeshSqueeze", "MeshCageTable", "piece_index"]

Progress = Callable[[float, str], None] | None


# ------------------------------------------------------------------------------------------- cage table
@dataclass(frozen=True, eq=False)
class MeshCageTable:
    """Maximal cages as columns, strongest first (largest margin = d⁺ − grasp separation, then d⁺).

    Row ``i`` is cage id ``i``: ``critical[i]`` its d⁺, ``u[i]``, ``v[i]`` (ℝ³) and ``separation[i]`` its grasp
    (the least-separation configuration of the cage), ``margin[i]``, and its member pieces (pairs of cell ids)
    ``pieces[offsets[i]:offsets[i + 1]]``. The column layout of :class:`solver.cages.CageTable` (D = 3).
    """

    critical: np.ndarray
    u: np.ndarray
    v: np.ndarray
    separation: np.ndarray
    margin: np.ndarray
    offsets: np.ndarray
    pieces: np.ndarray

    def __len__(self) -> int:
        return int(self.critical.shape[0])

    @property
    def d_plus(self) -> np.ndarray:
        return self.critical

    def to_records(self, start: int = 0, stop: int | None = None) -> list[dict[str, Any]]:
        """JSON-ready rows ``start:stop`` (the product's vocabulary): cage_id, d_plus, margin, grasp, pieces."""
        stop = len(self) if stop is None else min(stop, len(self))
        rows = []
        for i in range(max(0, start), stop):
            rows.append(
                {
                    "cage_id": i,
                    "d_plus": float(self.critical[i]),
                    "margin": float(self.margin[i]),
                    "grasp": {
                        "u": self.u[i].tolist(),
                        "v": self.v[i].tolist(),
                        "separation": float(self.separation[i]),
                    },
                    "pieces": self.pieces[self.offsets[i] : self.offsets[i + 1]].tolist(),
                }
            )
        return rows

    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {prefix + k: getattr(self, k) for k in self.__dataclass_fields__}

    @classmethod
    def from_arrays(cls, prefix: str, a: dict[str, np.ndarray]) -> MeshCageTable:
        return cls(**{k: a[prefix + k] for k in cls.__dataclass_fields__})


def _cage_table(
    delta: np.ndarray, root: np.ndarray, ext: np.ndarray, r: int, tol: float, grasp: Callable
) -> tuple[np.ndarray, MeshCageTable]:
    """Group caging pieces by their disjoint-set root into a :class:`MeshCageTable` (strongest first) and the
    per-piece cage id (int32, -1 = none). ``grasp(I, J)`` gives closest points (k, 6) and distances of cells."""
    caging = np.isfinite(delta) & (ext < delta - tol)
    members = np.flatnonzero(caging)
    cage_of = np.full(len(delta), -1, dtype=np.int32)
    if len(members) == 0:
        z3 = np.zeros((0, 3))
        empty = MeshCageTable(np.zeros(0), z3, z3.copy(), np.zeros(0), np.zeros(0), np.zeros(1, np.int64),
                              np.zeros((0, 2), np.int64))  # fmt: skip
        return cage_of, empty
    order = np.lexsort((members, ext[members], root[members]))
    members = members[order]
    rt = root[members]
    first = np.flatnonzero(np.r_[True, rt[1:] != rt[:-1]])
    bounds = np.r_[first, len(members)]
    best = members[first]
    crit = delta[best]
    sep = ext[best]
    margin = crit - sep
    bi, bj = piece_pairs(best, r)
    pts, _ = grasp(bi, bj)
    rank = np.lexsort((pts[:, 2], pts[:, 1], pts[:, 0], np.round(sep, 9), np.round(-crit, 9), np.round(-margin, 9)))
    cid = np.empty(len(rank), dtype=np.int64)
    cid[rank] = np.arange(len(rank))
    sizes = np.diff(bounds)
    cage_of[members] = np.repeat(cid, sizes).astype(np.int32)
    # member pieces in cage order
    grp_of_member = np.repeat(np.arange(len(first)), sizes)
    morder = np.lexsort((members, cid[grp_of_member]))
    mi, mj = piece_pairs(members[morder], r)
    offsets = np.zeros(len(rank) + 1, dtype=np.int64)
    np.cumsum(sizes[rank], out=offsets[1:])
    table = MeshCageTable(
        critical=crit[rank], u=np.ascontiguousarray(pts[rank, :3]), v=np.ascontiguousarray(pts[rank, 3:]),
        separation=sep[rank], margin=margin[rank], offsets=offsets,
        pieces=np.stack([mi, mj], axis=1).astype(np.int64),
    )  # fmt: skip
    return cage_of, table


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


@nb.njit(cache=True, parallel=True)
def _grasps(I, J, cvptr, cxyz, ctptr, ctri, ceptr, cedge, slack, pts, dist):
    for k in nb.prange(I.shape[0]):
        out = np.empty(6)
        stats = np.zeros(2, dtype=np.int64)
        i, j = I[k], J[k]
        dist[k] = _set_distance(
            cxyz[cvptr[i] : cvptr[i + 1]], ctri[ctptr[i] : ctptr[i + 1]], cedge[ceptr[i] : ceptr[i + 1]],
            cxyz[cvptr[j] : cvptr[j + 1]], ctri[ctptr[j] : ctptr[j + 1]], cedge[ceptr[j] : ceptr[j + 1]],
            slack, out, stats,
        )  # fmt: skip
        for t in range(6):
            pts[k, t] = out[t]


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
    heap = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)  # -1: never queued, -2: done
    out = np.empty(6)
    size = 0
    for i in range(r):
        p = _tri(i, i, r)
        delta[p] = 0.0
        heap[size] = p
        pos[p] = size
        size += 1
        _sift_up(heap, pos, delta, size - 1)
    while size > 0:
        p = heap[0]
        size -= 1
        if size > 0:
            heap[0] = heap[size]
            pos[heap[0]] = 0
            _sift_down(heap, pos, delta, 0, size)
        pos[p] = -2
        dp = delta[p]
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
                if pos[q] == -2:
                    # caging sets merge through a transition cheaper than their common δ by more than tol
                    if delta[q] == dp and max(ep, eq) < dp - tol:
                        t = _cost(adj_if[k], X, ivptr, ixyz, itptr, itri, ieptr, iedge, cvptr, cxyz, ctptr, ctri,
                                  ceptr, cedge, slack, out, stats)  # fmt: skip
                        if t < dp - tol:
                            rp = _find(parent, p)
                            rq = _find(parent, q)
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
                    if pos[q] == -1:
                        heap[size] = q
                        pos[q] = size
                        size += 1
                        _sift_up(heap, pos, delta, size - 1)
                    else:
                        _sift_up(heap, pos, delta, pos[q])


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

    def __init__(
        self,
        cells: CellComplex,
        delta: np.ndarray,
        cage_of: np.ndarray,
        cages: MeshCageTable,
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
        _flatten(parent)
        timings["propagation"] = time.perf_counter() - t0
        if progress:
            progress(0.9, "propagation")
        t0 = time.perf_counter()

        def grasp(I: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pts = np.empty((len(I), 6))
            dist = np.empty(len(I))
            if len(I):
                _grasps(I, J, *geo, mesh.slack, pts, dist)
            return pts, dist

        cage_of, table = _cage_table(delta, parent, ext, r, mesh.tol, grasp)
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
        out.update(self.cages.arrays("m3_cage_"))
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], tol: float, counts: dict[str, int]) -> MeshSqueeze:
        cells = CellComplex.from_arrays("m3_cells_", a)
        cages = MeshCageTable.from_arrays("m3_cage_", a)
        return cls(cells, a["m3_delta"], a["m3_cage_of"], cages, tol, {}, counts)
