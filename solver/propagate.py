"""Bottleneck propagation over a piece graph and the disjoint set that groups caging sets into cages.

This is the algorithm of thesis Fig. V.4 (and, with negated costs, Fig. VI.6): Dijkstra's algorithm with
``max`` in place of ``+``, started from every escape piece at once. While it runs, two already-labelled
neighbours P, Q joined by a transition of cost t < δ_P = δ_Q have caging sets in the same cage (V.4), and are
merged in a disjoint set. Shared by the edge-pair, convex-cell and stretch methods.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["bottleneck", "bottleneck_csr", "to_csr"]


def to_csr(n_nodes: int, a: np.ndarray, b: np.ndarray, cost: np.ndarray):
    """Undirected transitions (a, b, cost) as a CSR adjacency: (indptr, neighbour, cost), by counting sort."""
    a = np.ascontiguousarray(a, dtype=np.int64)
    b = np.ascontiguousarray(b, dtype=np.int64)
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(a, minlength=n_nodes) + np.bincount(b, minlength=n_nodes), out=indptr[1:])
    nbr = np.empty(2 * len(a), dtype=np.int64)
    cst = np.empty(2 * len(a), dtype=np.float64)
    _fill_csr(a, b, cost, indptr[:-1].copy(), nbr, cst)
    return indptr, nbr, cst


@nb.njit(cache=True)
def _fill_csr(a, b, cost, pos, nbr, cst):
    for k in range(a.shape[0]):
        i, j = a[k], b[k]
        nbr[pos[i]] = j
        cst[pos[i]] = cost[k]
        pos[i] += 1
        nbr[pos[j]] = i
        cst[pos[j]] = cost[k]
        pos[j] += 1


def bottleneck(
    n_nodes: int, a: np.ndarray, b: np.ndarray, cost: np.ndarray, init: np.ndarray, tol: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Least bottleneck value of every node and the disjoint-set root of its caging set.

    ``init`` holds the known values (the escape pieces) and ``inf`` elsewhere. Returns ``delta`` with
    ``delta[p] = min over paths from a source of max(init[source], costs on the path)`` and ``root`` where nodes
    whose caging sets belong to one cage share a root. Two caging sets merge only through a transition cheaper
    than their δ by more than ``tol`` (the object's tolerance): a transition costing δ itself, up to rounding,
    is where a cage ends, not a passage inside it.
    """
    indptr, nbr, cst = to_csr(n_nodes, a, b, cost)
    return bottleneck_csr(indptr, nbr, cst, np.ascontiguousarray(init, dtype=np.float64).copy(), tol)


def bottleneck_csr(
    indptr: np.ndarray, nbr: np.ndarray, cst: np.ndarray, delta: np.ndarray, tol: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bottleneck` on a ready CSR adjacency; ``delta`` (the initial values) is updated in place."""
    root = np.arange(len(delta), dtype=np.int64)
    _propagate(indptr, nbr, cst, delta, root, tol)
    _flatten(root)
    return delta, root


@nb.njit(cache=True)
def _find(parent, x):
    r = x
    while parent[r] != r:
        r = parent[r]
    while parent[x] != r:
        parent[x], x = r, parent[x]
    return r


@nb.njit(cache=True)
def _flatten(parent):
    for i in range(parent.shape[0]):
        parent[i] = _find(parent, i)


@nb.njit(cache=True)
def _sift_up(heap, pos, key, k):
    node = heap[k]
    kv = key[node]
    while k > 0:
        p = (k - 1) >> 1
        if key[heap[p]] <= kv:
            break
        heap[k] = heap[p]
        pos[heap[k]] = k
        k = p
    heap[k] = node
    pos[node] = k


@nb.njit(cache=True)
def _sift_down(heap, pos, key, k, size):
    node = heap[k]
    kv = key[node]
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and key[heap[c + 1]] < key[heap[c]]:
            c += 1
        if key[heap[c]] >= kv:
            break
        heap[k] = heap[c]
        pos[heap[k]] = k
        k = c
    heap[k] = node
    pos[node] = k


@nb.njit(cache=True)
def _propagate(indptr, nbr, cst, delta, parent, tol):
    n = delta.shape[0]
    heap = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)  # -1: never queued, -2: done
    size = 0
    for i in range(n):
        if delta[i] < np.inf:
            heap[size] = i
            pos[i] = size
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
        for k in range(indptr[p], indptr[p + 1]):
            q = nbr[k]
            t = cst[k]
            if pos[q] == -2:
                if t < dp - tol and delta[q] == dp:
                    rp = _find(parent, p)
                    rq = _find(parent, q)
                    if rp != rq:
                        parent[max(rp, rq)] = min(rp, rq)
                continue
            v = max(dp, t)
            if v < delta[q]:
                delta[q] = v
                if pos[q] == -1:
                    heap[size] = q
                    pos[q] = size
                    size += 1
                    _sift_up(heap, pos, delta, size - 1)
                else:
                    _sift_up(heap, pos, delta, pos[q])
