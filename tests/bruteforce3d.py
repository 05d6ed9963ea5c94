"""Brute-force d⁺ of two point fingers around a closed triangle mesh, on a cubic lattice.

Written from the definitions only; it shares no code with ``solver`` (its own point-in-mesh test by winding
numbers and its own floating-point segment–triangle test).

1. A cubic lattice of spacing ``h`` covers the mesh's bounding box grown by ``margin`` per side, its origin
   shifted by ``offset * h``. Nodes clear of the closed mesh (winding number < 1/2, and farther than a tiny
   ``eps`` from every face) are kept, and the 26-neighbour lattice moves whose segment misses the closed mesh.
2. A configuration is an unordered pair of free nodes; a move takes one finger along one lattice move.
3. d⁺ = the least threshold t such that the pair is connected, through pairs of separation ≤ t, to a pair whose
   segment misses the mesh ("visible", value its own separation). Computed level by level: pairs are swept in
   order of separation with a disjoint-set forest (a component's value is the level at which it first holds a
   visible pair), equivalent to the bottleneck flood.
4. A query snaps each finger to the nearest free node it can see, answers d⁺ = w if the segment uv misses the
   mesh, else max(w, grid value).

Values carry a bias of order h: compare with the oracle's rule |value − reference| <= max(2.5 h, 2 |fine − coarse|)
(:func:`brute_force_with_tolerance`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["BruteForce3D", "brute_force_with_tolerance", "segment_clear", "inside_mesh"]

FINE_OFFSET = 0.381966
COARSE_OFFSET = 0.723606


def inside_mesh(V: np.ndarray, F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Winding number > 1/2 (van Oosterom–Strackee solid angles), vectorised."""
    T = V[F]
    out = np.zeros(len(P), dtype=bool)
    for s in range(0, len(P), 256):
        Q = P[s : s + 256]
        a, b, c = (T[None, :, k, :] - Q[:, None, :] for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("kij,kij->ki", a, np.cross(b, c))
        den = la * lb * lc + (a * b).sum(2) * lc + (b * c).sum(2) * la + (c * a).sum(2) * lb
        out[s : s + 256] = np.abs(np.arctan2(det, den).sum(axis=1) / (2 * np.pi)) > 0.5
    return out


@njit(cache=True)
def _seg_hits_tri(p, q, a, b, c, eps):
    """Float test: does segment pq come within (about) eps of the closed triangle abc? (Möller–Trumbore with
    a widened triangle, plus the segment's end points near the plane.)"""
    d = q - p
    e1 = b - a
    e2 = c - a
    hx = d[1] * e2[2] - d[2] * e2[1]
    hy = d[2] * e2[0] - d[0] * e2[2]
    hz = d[0] * e2[1] - d[1] * e2[0]
    det = e1[0] * hx + e1[1] * hy + e1[2] * hz
    nx = e1[1] * e2[2] - e1[2] * e2[1]
    ny = e1[2] * e2[0] - e1[0] * e2[2]
    nz = e1[0] * e2[1] - e1[1] * e2[0]
    nn = np.sqrt(nx * nx + ny * ny + nz * nz)
    dp = ((p[0] - a[0]) * nx + (p[1] - a[1]) * ny + (p[2] - a[2]) * nz) / nn
    dq = ((q[0] - a[0]) * nx + (q[1] - a[1]) * ny + (q[2] - a[2]) * nz) / nn
    if (dp > eps and dq > eps) or (dp < -eps and dq < -eps):
        return False
    if abs(det) < 1e-14 * nn * np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2) + 1e-300:
        return False  # parallel and within eps of the plane: a grazing segment, treated as clear
    inv = 1.0 / det
    sx, sy, sz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    u = (sx * hx + sy * hy + sz * hz) * inv
    qx = sy * e1[2] - sz * e1[1]
    qy = sz * e1[0] - sx * e1[2]
    qz = sx * e1[1] - sy * e1[0]
    v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv
    t = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv
    w = 1e-9
    return u >= -w and v >= -w and u + v <= 1 + w and t >= -w and t <= 1 + w


@njit(cache=True)
def _clear(p, q, T, lo, hi, eps):
    mnx, mny, mnz = min(p[0], q[0]) - eps, min(p[1], q[1]) - eps, min(p[2], q[2]) - eps
    mxx, mxy, mxz = max(p[0], q[0]) + eps, max(p[1], q[1]) + eps, max(p[2], q[2]) + eps
    for f in range(T.shape[0]):
        if lo[f, 0] > mxx or hi[f, 0] < mnx or lo[f, 1] > mxy or hi[f, 1] < mny or lo[f, 2] > mxz or hi[f, 2] < mnz:
            continue
        if _seg_hits_tri(p, q, T[f, 0], T[f, 1], T[f, 2], eps):
            return False
    return True


@njit(cache=True, parallel=True)
def _clear_many(P, Q, T, lo, hi, eps, out):
    for k in prange(P.shape[0]):
        out[k] = _clear(P[k], Q[k], T, lo, hi, eps)


def segment_clear(V: np.ndarray, F: np.ndarray, P: np.ndarray, Q: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Vectorised: does each segment P[k]Q[k] miss the closed mesh (its surface; ends must be outside)?"""
    T = np.ascontiguousarray(V[F])
    out = np.empty(len(P), dtype=np.bool_)
    _clear_many(np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(Q, dtype=float), T,
                T.min(axis=1), T.max(axis=1), eps, out)  # fmt: skip
    return out


@njit(cache=True, inline="always")
def _tri(a, b, n):
    if a > b:
        a, b = b, a
    return a * n - (a * (a - 1)) // 2 + (b - a)


@njit(cache=True, parallel=True)
def _pair_flags(nodes, T, lo, hi, eps, n, vis):
    for a_ in prange(n):
        a = np.int64(a_)
        for b in range(a, n):
            k = _tri(a, np.int64(b), np.int64(n))
            vis[k] = True if a == b else _clear(nodes[a], nodes[b], T, lo, hi, eps)


@njit(cache=True)
def _find(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@njit(cache=True)
def _sweep(order, key, rank, vis, nbr, n, pa, pb):
    """Bottleneck sweep: val[p] = the key at which p's component first holds a visible pair (-1: never)."""
    S = order.shape[0]
    parent = np.arange(S).astype(np.int32)
    ring = np.arange(S).astype(np.int32)
    val = np.full(S, -1, dtype=np.int64)
    for s in range(S):
        p = order[s]
        kp = key[p]
        rp = p
        if vis[p]:
            val[p] = kp
        for side in range(2):
            fixed = pb[p] if side == 0 else pa[p]
            moving = pa[p] if side == 0 else pb[p]
            for m in range(nbr.shape[1]):
                x = nbr[moving, m]
                if x < 0:
                    continue
                q = _tri(x, fixed, n)
                if rank[q] > s:
                    continue
                rq = _find(parent, q)
                rp = _find(parent, rp)
                if rp == rq:
                    continue
                sp, sq = val[rp] >= 0, val[rq] >= 0
                if sp != sq:
                    r = rq if sp else rp
                    y = r
                    while True:
                        val[y] = kp
                        y = ring[y]
                        if y == r:
                            break
                elif not sp:
                    ring[rp], ring[rq] = ring[rq], ring[rp]
                if rq < rp:
                    rp, rq = rq, rp
                parent[rq] = rp
        rp = _find(parent, p)
    return val


class BruteForce3D:
    """A solved lattice of one mesh: ``h`` spacing, ``margin`` box growth (absolute), ``offset`` in units of h."""

    def __init__(self, V: np.ndarray, F: np.ndarray, h: float, margin: float | None = None,
                 offset: float = FINE_OFFSET) -> None:  # fmt: skip
        self.V = np.asarray(V, dtype=float)
        self.F = np.asarray(F, dtype=np.int64)
        self.h = h
        lo0, hi0 = self.V.min(axis=0), self.V.max(axis=0)
        D = float(np.linalg.norm(hi0 - lo0))
        self.eps = 1e-9 * D
        margin = 2.5 * h if margin is None else margin
        origin = lo0 - margin + offset * h
        dims = (np.floor((hi0 + margin - origin) / h).astype(int) + 1).tolist()
        g = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), axis=-1).reshape(-1, 3)
        xyz = origin + g * h
        T = np.ascontiguousarray(self.V[self.F])
        self._T, self._lo, self._hi = T, T.min(axis=1), T.max(axis=1)
        inside = inside_mesh(self.V, self.F, xyz)
        near = np.zeros(len(xyz), dtype=bool)
        free = ~inside & ~near
        ids = np.full(len(xyz), -1, dtype=np.int64)
        ids[free] = np.arange(free.sum())
        self.nodes = np.ascontiguousarray(xyz[free])
        gi = g[free]
        n = len(self.nodes)
        self.n = n
        dims_a = np.array(dims)
        steps = (-1, 0, 1)
        moves = np.array([(i, j, k) for i in steps for j in steps for k in steps if (i, j, k) != (0, 0, 0)])
        nbr = np.full((n, len(moves)), -1, dtype=np.int64)
        for m, d in enumerate(moves):
            t = gi + d
            ok = np.all((t >= 0) & (t < dims_a), axis=1)
            tgt = np.full(n, -1, dtype=np.int64)
            tgt[ok] = ids[np.ravel_multi_index(t[ok].T, dims)]
            src = np.flatnonzero(tgt >= 0)
            clear = segment_clear(self.V, self.F, self.nodes[src], self.nodes[tgt[src]], self.eps)
            nbr[src[clear], m] = tgt[src[clear]]
        S = n * (n + 1) // 2
        vis = np.empty(S, dtype=np.bool_)
        _pair_flags(self.nodes, T, self._lo, self._hi, self.eps, n, vis)
        a, b = np.triu_indices(n)
        dg = gi[b] - gi[a]
        key = (dg * dg).sum(axis=1).astype(np.int64)
        order = np.argsort(key, kind="stable")
        rank = np.empty(S, dtype=np.int64)
        rank[order] = np.arange(S)
        self.val = _sweep(order, key, rank, vis, nbr, n, a.astype(np.int64), b.astype(np.int64))
        self._gi = gi

    def snap(self, P: np.ndarray) -> np.ndarray:
        """Nearest free node visible from each point (-1 if none among the 64 nearest)."""
        from scipy.spatial import cKDTree

        tree = cKDTree(self.nodes)
        k = min(64, self.n)
        _, cand = tree.query(P, k=k)
        cand = np.asarray(cand).reshape(len(P), k)
        out = np.full(len(P), -1, dtype=np.int64)
        for c in range(k):
            live = np.flatnonzero(out < 0)
            if len(live) == 0:
                break
            ok = segment_clear(self.V, self.F, P[live], self.nodes[cand[live, c]], self.eps)
            out[live[ok]] = cand[live[ok], c]
        return out

    def d_plus(self, U: np.ndarray, W: np.ndarray) -> np.ndarray:
        """Brute-force d⁺ of configurations (u, w); NaN where a finger is inside; inf where unreached."""
        U = np.asarray(U, dtype=float).reshape(-1, 3)
        W = np.asarray(W, dtype=float).reshape(-1, 3)
        sep = np.linalg.norm(U - W, axis=1)
        bad = inside_mesh(self.V, self.F, U) | inside_mesh(self.V, self.F, W)
        seg = segment_clear(self.V, self.F, U, W, self.eps)
        a, b = self.snap(U), self.snap(W)
        ok = (a >= 0) & (b >= 0)
        grid = np.full(len(U), np.inf)
        lo, hi = np.minimum(a[ok], b[ok]), np.maximum(a[ok], b[ok])
        v = self.val[lo * self.n - (lo * (lo - 1)) // 2 + (hi - lo)]
        grid[ok] = np.where(v >= 0, self.h * np.sqrt(np.maximum(v, 0)), np.inf)
        out = np.where(seg, sep, np.maximum(sep, grid))
        out[bad] = np.nan
        return out


def brute_force_with_tolerance(V, F, U, W, h: float, h_coarse: float | None = None, margin: float | None = None):
    """Fine and coarse brute-force d⁺ and the tolerance max(2.5 h, 2 |fine − coarse|) per configuration."""
    h_coarse = h * 1.25 if h_coarse is None else h_coarse
    fine = BruteForce3D(V, F, h, margin, FINE_OFFSET).d_plus(U, W)
    coarse = BruteForce3D(V, F, h_coarse, margin, COARSE_OFFSET).d_plus(U, W)
    with np.errstate(invalid="ignore"):
        tol = np.maximum(2.5 * h, np.nan_to_num(2 * np.abs(fine - coarse), nan=0.0, posinf=np.inf))
    return fine, coarse, tol
