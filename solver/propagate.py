"""Bottleneck propagation over a piece graph and the disjoint set that groups caging sets into cages.

The values are those of thesis Fig. V.4 (and, with negated costs, Fig. VI.6): δ_P is the least, over paths
from an escape piece, of the greatest transition cost on the path (and the source's own value). Two labelled
neighbours P, Q joined by a transition of cost t < δ_P = δ_Q have caging sets in the same cage (V.4), and are
merged in a disjoint set. Shared by the edge-pair, convex-cell and stretch methods.

Two ways compute the same values (they are chosen among the costs and the initial values, no arithmetic):
:func:`bottleneck` is Kruskal's order — one pass over the transitions sorted by cost with a disjoint set, a
component taking the cost of the transition that first joins it to a source — and :func:`bottleneck_dijkstra`
is the thesis's min–max Dijkstra (kept as the reference the tests compare with). The cage grouping is then
one pass over the transitions whose ends share δ (:func:`_cage_roots`), as the Dijkstra does while it runs.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["bottleneck", "bottleneck_dijkstra", "bottleneck_csr", "bottleneck_sorted", "bottleneck_pairs", "to_csr"]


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
    """:func:`bottleneck_dijkstra`'s values and roots, by Kruskal's order (:func:`bottleneck_sorted`)."""
    a = np.ascontiguousarray(a)
    b = np.ascontiguousarray(b)
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    delta = np.ascontiguousarray(init, dtype=np.float64).copy()
    return bottleneck_sorted(np.argsort(cost), a, b, cost, delta, tol)


def bottleneck_sorted(
    order: np.ndarray, a: np.ndarray, b: np.ndarray, cost: np.ndarray, delta: np.ndarray, tol: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bottleneck` with the transitions' order by cost given (``order``: an argsort of ``cost``).

    ``delta`` (the initial values) is updated in place. Returns ``(delta, root)``.
    """
    return _sorted(order, a, b, 0, cost, delta, tol)


def bottleneck_pairs(
    a: np.ndarray, b: np.ndarray, n_cells: int, cost: np.ndarray, delta: np.ndarray, tol: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bottleneck` on a graph of unordered pairs of cells, its transitions given implicitly.

    Nodes are the pairs {i, j} of ``n_cells`` cells, numbered ``i * r - i (i - 1) / 2 + (j - i)`` for i <= j;
    the transition (k, c) joins {a[k], c} and {b[k], c} at ``cost[k, c]`` (``cost`` of shape (len(a), r)).
    No endpoint arrays are built: the convex-cell piece graph has one transition per shared boundary and cell.
    ``delta`` (float64, the initial values) is updated in place, as in :func:`bottleneck_csr`.
    """
    flat = np.ascontiguousarray(cost, dtype=np.float64).reshape(-1)
    a = np.ascontiguousarray(a, dtype=np.int64)
    b = np.ascontiguousarray(b, dtype=np.int64)
    parent = np.arange(len(delta), dtype=np.int32 if len(delta) < 2**31 else np.int64)
    order = np.argsort(flat)
    _kruskal(order, a, b, n_cells, flat, delta, parent)
    del order  # the largest array of the propagation: gone before the cage pass
    return _roots(a, b, n_cells, flat, delta, parent, tol)


def _sorted(order, a, b, r, cost, delta, tol):
    n = len(delta)
    parent = np.arange(n, dtype=np.int32 if n < 2**31 else np.int64)
    _kruskal(order, a, b, r, cost, delta, parent)
    return _roots(a, b, r, cost, delta, parent, tol)


def _roots(a, b, r, cost, delta, parent, tol):
    parent[:] = np.arange(len(parent), dtype=parent.dtype)
    _cage_roots(a, b, r, cost, delta, parent, tol)
    _flatten(parent)
    return delta, parent.astype(np.int64, copy=False)


def bottleneck_dijkstra(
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


# --- Kruskal's order -------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _label(nxt, delta, start, value):
    """Give every node of the circular member list through ``start`` the value ``value``; returns how many."""
    x = start
    got = 0
    while True:
        delta[x] = value
        got += 1
        x = nxt[x]
        if x == start:
            return got


@nb.njit(cache=True)
def _join(parent, nxt, sourced, delta, p, q, t):
    """Kruskal's step for a transition p–q of cost t: a component without a source that meets one takes δ = t.

    Returns the number of nodes that got their value."""
    rp = _find(parent, p)
    rq = _find(parent, q)
    if rp == rq:
        return 0
    got = 0
    if sourced[rp] != sourced[rq]:
        got = _label(nxt, delta, rq if sourced[rp] else rp, t)
    lo, hi = min(rp, rq), max(rp, rq)
    parent[hi] = lo
    sourced[lo] = sourced[lo] or sourced[hi]
    nxt[lo], nxt[hi] = nxt[hi], nxt[lo]  # splice the two circular member lists
    return got


@nb.njit(cache=True)
def _ends(e, a, b, r):
    """The two nodes of transition e: (a[e], b[e]), or for a pair graph over r cells (r > 0) the pairs
    {a[k], c} and {b[k], c} of e = k * r + c."""
    if r == 0:
        return a[e], b[e]
    k = e // r
    c = e - k * r
    i, j = min(a[k], c), max(a[k], c)
    p = i * r - (i * (i - 1)) // 2 + (j - i)
    i, j = min(b[k], c), max(b[k], c)
    return p, i * r - (i * (i - 1)) // 2 + (j - i)


@nb.njit(cache=True)
def _kruskal(order, a, b, r, cost, delta, parent):
    """δ by Kruskal's order over explicit transitions (a[k], b[k], cost[k]); sources are the finite ``delta``.

    A source with initial value x is a transition of cost x from a virtual source, merged into the same order.
    """
    n = delta.shape[0]
    nxt = np.arange(n).astype(parent.dtype)
    sourced = np.zeros(n, dtype=np.bool_)
    src = np.flatnonzero(delta < np.inf)
    src = src[np.argsort(delta[src], kind="mergesort")]
    init = delta[src].copy()
    for i in range(n):
        delta[i] = np.inf
    done = 0
    s = 0
    for k in range(order.shape[0]):
        e = order[k]
        t = cost[e]
        while s < src.shape[0] and init[s] <= t:
            done += _source(parent, nxt, sourced, delta, src[s], init[s])
            s += 1
        if done == n:
            return
        p, q = _ends(e, a, b, r)
        done += _join(parent, nxt, sourced, delta, p, q, t)
    while s < src.shape[0]:
        done += _source(parent, nxt, sourced, delta, src[s], init[s])
        s += 1


@nb.njit(cache=True)
def _source(parent, nxt, sourced, delta, i, value):
    """Kruskal's step for the source i of initial value ``value``: its component takes it, if still unsourced."""
    r = _find(parent, i)
    if sourced[r]:
        return 0
    sourced[r] = True
    return _label(nxt, delta, r, value)


@nb.njit(cache=True)
def _cage_roots(a, b, r, cost, delta, parent, tol):
    """Merge the caging sets of P, Q joined by a transition cheaper than δ_P = δ_Q (finite) by more than tol."""
    for k in range(cost.shape[0]):
        p, q = _ends(k, a, b, r)
        d = delta[p]
        if d == delta[q] and d < np.inf and cost[k] < d - tol:
            rp = _find(parent, p)
            rq = _find(parent, q)
            if rp != rq:
                parent[max(rp, rq)] = min(rp, rq)
