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
Kruskal's order comes from one uint64 sort of cut cost keys packed with the indices (:func:`packed_sort`, several
times faster than ``np.argsort``); the few runs of tied cut keys are put in exact order as the pass reads them.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = [
    "argsort_values",
    "bottleneck",
    "bottleneck_dijkstra",
    "bottleneck_csr",
    "bottleneck_sorted",
    "bottleneck_pairs",
    "packed_sort",
    "to_csr",
]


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
    n = len(delta)
    parent = np.arange(n, dtype=np.int32 if n < 2**31 else np.int64)
    packed, ib, exact = packed_sort(cost)
    _kruskal(packed, ib, exact, a, b, 0, cost, delta, parent)
    del packed
    return _roots(a, b, 0, cost, delta, parent, tol)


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
    packed, ib, exact = packed_sort(flat)
    _kruskal(packed, ib, exact, a, b, n_cells, flat, delta, parent)
    del packed  # the largest array of the propagation: gone before the cage pass
    return _roots(a, b, n_cells, flat, delta, parent, tol)


def _sorted(order, a, b, r, cost, delta, tol):
    n = len(delta)
    parent = np.arange(n, dtype=np.int32 if n < 2**31 else np.int64)
    order = np.ascontiguousarray(order, dtype=np.uint64)  # a packed order of bare indices (ib = 63), exact
    _kruskal(order, 63, True, a, b, r, cost, delta, parent)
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
def _kruskal(packed, ib, exact, a, b, r, cost, delta, parent):
    """δ by Kruskal's order over explicit transitions (a[k], b[k], cost[k]); sources are the finite ``delta``.

    The transitions come in :func:`packed_sort`'s order (a run of equal cut keys is put in exact order here,
    unless ``exact``). A source with initial value x is a transition of cost x from a virtual source, merged
    into the same order.
    """
    n = delta.shape[0]
    nxt = np.arange(n).astype(parent.dtype)
    sourced = np.zeros(n, dtype=np.bool_)
    src = np.flatnonzero(delta < np.inf)
    src = src[np.argsort(delta[src], kind="mergesort")]
    init = delta[src].copy()
    for i in range(n):
        delta[i] = np.inf
    mask = np.uint64((1 << ib) - 1)
    m = packed.shape[0]
    run = np.empty(0, dtype=np.int64)
    done = 0
    s = 0
    i = 0
    while i < m:
        j = i + 1 if exact else _run_end(packed, i, ib)
        if j - i > run.shape[0]:
            run = np.empty(2 * (j - i), dtype=np.int64)
        for k in range(i, j):
            run[k - i] = np.int64(packed[k] & mask)
        if j - i > 1:
            _order_run(run[: j - i], cost)
        for k in range(j - i):
            e = run[k]
            t = cost[e]
            while s < src.shape[0] and init[s] <= t:
                done += _source(parent, nxt, sourced, delta, src[s], init[s])
                s += 1
            if done == n:
                return
            p, q = _ends(e, a, b, r)
            done += _join(parent, nxt, sourced, delta, p, q, t)
        i = j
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


# --- sorting float keys -----------------------------------------------------------------------------------


def packed_sort(x: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """The indices of the float64 array ``x`` (no NaN) sorted by value, packed in a uint64 array: index
    ``p & (2**ib - 1)`` under an order-preserving cut of the value's bit pattern in the upper bits.

    ``np.argsort`` is several times slower than ``np.sort``, hence one uint64 sort. Returns (packed, ib, exact):
    unless ``exact``, runs of equal cut keys (``p >> ib``) may hold distinct values out of order, and the user
    puts them in order (:func:`argsort_values`, or :func:`_kruskal` while it reads the costs anyway)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    n = len(x)
    ib = max(1, int(n - 1).bit_length())
    packed = np.empty(n, dtype=np.uint64)
    if n == 0:
        return packed, ib, True
    lo, hi = _key_range(x)
    shift = max(0, int(hi - lo).bit_length() - (64 - ib))
    _pack(x, np.uint64(lo), shift, ib, packed)
    packed.sort()
    return packed, ib, shift == 0


@nb.njit(cache=True)
def _key_range(x):  # pragma: no cover - numba
    xs = x.view(np.uint64)
    lo = np.uint64(0xFFFFFFFFFFFFFFFF)
    hi = np.uint64(0)
    top = np.uint64(1 << 63)
    for i in range(xs.shape[0]):
        b = xs[i]
        k = ~b if b >> np.uint64(63) else b | top
        lo = min(lo, k)
        hi = max(hi, k)
    return lo, hi


@nb.njit(cache=True)
def _pack(x, lo, shift, ib, out):  # pragma: no cover - numba
    xs = x.view(np.uint64)
    top = np.uint64(1 << 63)
    sh = np.uint64(shift)
    sb = np.uint64(ib)
    for i in range(xs.shape[0]):
        b = xs[i]
        k = ~b if b >> np.uint64(63) else b | top
        out[i] = (((k - lo) >> sh) << sb) | np.uint64(i)


def argsort_values(x: np.ndarray) -> np.ndarray:
    """An argsort of the float64 array ``x`` (ascending, no NaN; the order among equal values unspecified),
    by :func:`packed_sort`: exact, the order of distinct values is theirs."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    packed, ib, exact = packed_sort(x)
    order = (packed & np.uint64((1 << ib) - 1)).astype(np.int64)
    if not exact:
        _exact_runs(packed, order, x, ib)
    return order


@nb.njit(cache=True)
def _run_end(packed, i, ib):  # pragma: no cover - numba
    """The end of the run of equal cut keys that starts at i."""
    c = packed[i] >> np.uint64(ib)
    j = i + 1
    while j < packed.shape[0] and packed[j] >> np.uint64(ib) == c:
        j += 1
    return j


@nb.njit(cache=True)
def _order_run(run, x):  # pragma: no cover - numba
    """Sort the indices ``run`` (in place) by ``x``; nothing to do when they all hold one value (a tie)."""
    x0 = x[run[0]]
    for p in range(1, run.shape[0]):
        if x[run[p]] != x0:
            run[:] = run[np.argsort(x[run], kind="mergesort")]
            return


@nb.njit(cache=True)
def _exact_runs(packed, order, x, ib):  # pragma: no cover - numba
    """Sort each run of equal cut keys of ``order`` by the values."""
    n = packed.shape[0]
    i = 0
    while i < n:
        j = _run_end(packed, i, ib)
        if j - i > 1:
            _order_run(order[i:j], x)
        i = j
