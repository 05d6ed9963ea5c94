"""Maximal cages over edge pairs: the contact-cell piece graph of thesis Ch. IV–V.

States are *all* unordered edge pairs {i, j}, i <= j (the contact cells e_i × e_j; "why the pieces work" §3:
one δ per cell, and cells no squeeze ends at still connect their neighbours). δ = 0 where the fingers can meet:
i == j and adjacent edges. Transitions are explicit collision-free motions, generated from every pair of a
vertex v and an edge e_i, with e_j = edge prv[v] (ends at v) and e_k = edge v (starts at v):

(a) adjacent (IV.4(i)): a finger slides over v while the other waits at the point x of e_i closest to v:
    {P_ij, P_ik}, cost dist(v, e_i).
(b) non-adjacent (IV.4(ii), V.2): the finger at v flies toward x (accepted unless the direction goes strictly
    into the object at v; running along an edge at v is fine) and lands on the first edge e_l it enters before
    x, or meets the other finger (e_l = e_i): {P_ij, P_il}, {P_ik, P_il}, cost |v − x|.
(c) complete form (the note): the same flight toward every point b of e_i; e_l is constant between the
    directions of the vertices v sees, so per such angular sub-interval of e_i one flight at the least |v − b|.

(a)+(b) are ``transitions="basic"``, (a)+(b)+(c) ``"complete"``. δ is the bottleneck distance to a source
(V.3, :mod:`solver.propagate`), cages group by the disjoint set (V.4), and a query squeezes the fingers onto an
edge pair with two ray shots (V.5): d⁺ = max(w, δ_ij).

Flights into a source piece (an escape: the fingers meet, or land on adjacent edges) become initial values
instead of graph edges; this is the same bottleneck problem with a smaller graph. The CSR adjacency is built
here, row-parallel with int32 neighbours, and handed to :mod:`solver.propagate`'s kernel directly
(``propagate.to_csr`` would take several times the memory at n = 5,000).

The default is "basic": on every object tried (the shapes of ``tests/shapes.py`` and their rotations,
thousands of random, rectilinear and scattered objects, grown objects) it gives the same δ as "complete" on
every caging piece, and the same d⁺ as the convex-cell method. Of the note's remedies, keeping every pair as a
state is the one that matters: with it, (a)+(b) matched even with flights along an edge at v dropped; with
V.1's empty-piece filter, up to ~15% of configurations on axis-aligned shapes get d⁺ too high (often ∞).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import ClassVar, Literal, Self

import numba as nb
import numpy as np

from .cages import CageTable, Kind, canonical_grasps, form_cages, offer_grasp
from .errors import InvalidArgumentError, LimitExceededError
from .geometry import CagingObject
from .predicates import (
    EPS_REL,
    EdgeGrid,
    _enters_at_vertex,
    closest_point_on_segment,
    first_entry_kernel,
    orient2d,
    point_segment_distance,
    segment_segment_distance,
)
from .propagate import bottleneck_csr

__all__ = ["EdgePairSqueeze", "piece_index", "piece_edges", "n_piece_ids", "TILE"]

Progress = Callable[[float, str], None] | None
Transitions = Literal["basic", "complete"]

#: piece ids are int64; neighbour lists are int32, so the number of pieces must stay below 2**31
MAX_VERTICES = 65_000

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)


# --------------------------------------------------------------------------------------------- pieces
#: Pieces {i, j}, i <= j, are numbered in TILE x TILE tiles of the (i, j) triangle, tiles in triangular order:
#: the pieces a transition joins ({i, j±1}, {i±1, j}) mostly share a tile, which keeps the graph build and the
#: propagation local in memory. Ids of pairs with i > j in diagonal tiles, or past n, are unused.
TILE = 64


@_jit
def _tri(i: int, j: int) -> int:
    """Piece id of the unordered edge pair {i, j} (tiled triangular order, see TILE)."""
    if i > j:
        i, j = j, i
    ti, tj = i // TILE, j // TILE
    return ((tj * (tj + 1) // 2 + ti) * TILE + i % TILE) * TILE + j % TILE


def n_piece_ids(n: int) -> int:
    """Size of the piece-id range for n edges (n(n+1)/2 pieces plus unused ids)."""
    t = -(-n // TILE)
    return t * (t + 1) // 2 * TILE * TILE


def piece_index(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Vectorized piece id of unordered edge pairs."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    ti, tj = lo // TILE, hi // TILE
    return ((tj * (tj + 1) // 2 + ti) * TILE + lo % TILE) * TILE + hi % TILE


def piece_edges(p: np.ndarray) -> np.ndarray:
    """Inverse of :func:`piece_index`: (m, 2) edge pairs (i, j), i <= j."""
    p = np.ascontiguousarray(p, dtype=np.int64)
    out = np.empty((len(p), 2), dtype=np.int64)
    _piece_edges(p, out)
    return out


@_pjit
def _piece_edges(p, out):
    for r in nb.prange(p.shape[0]):
        tile, rest = divmod(p[r], TILE * TILE)
        tj = int((math.sqrt(8.0 * tile + 1.0) - 1.0) // 2)
        while tj * (tj + 1) // 2 > tile:  # guard the float square root
            tj -= 1
        while (tj + 1) * (tj + 2) // 2 <= tile:
            tj += 1
        ti = tile - tj * (tj + 1) // 2
        out[r, 0] = ti * TILE + rest // TILE
        out[r, 1] = tj * TILE + rest % TILE


# -------------------------------------------------------------------------------------- (b) flights
# -------------------------------------------------------------------------------------- (b) flights
@_pjit
def _basic_flights(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, LT):
    """LT[i, v] = the edge the flight from v toward e_i's closest point lands on (IV.4(ii) with the note's
    remedy: running along an edge at v is allowed): i when the fingers meet, -1 when there is no flight."""
    n = V.shape[0]
    for i in nb.prange(n):
        ax, ay, bx, by = V[i, 0], V[i, 1], V[nxt[i], 0], V[nxt[i], 1]
        for v in range(n):
            LT[i, v] = -1
            if i == v or i == prv[v]:
                continue
            vx, vy = V[v, 0], V[v, 1]
            cx, cy, _ = closest_point_on_segment(vx, vy, ax, ay, bx, by)
            dx, dy = cx - vx, cy - vy
            d = math.hypot(dx, dy)
            if d <= tol:
                LT[i, v] = i
                continue
            ux, uy = dx / d, dy / d
            if _enters_at_vertex(V, nxt, prv, v, ux, uy):
                continue
            e, t = first_entry_kernel(
                V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vx, vy, ux, uy, -tol, d, v
            )
            LT[i, v] = i if (e < 0 or t >= d - tol) else e


# ---------------------------------------------------------------------------- (c) the complete form
@_jit
def _ccw_angle(bx, by, dx, dy) -> float:
    """CCW angle from unit b to d in [0, 2π) (tiny negative angles are 0)."""
    a = math.atan2(bx * dy - by * dx, bx * dx + by * dy)
    if a < 0.0:
        a = 0.0 if a > -EPS_REL else a + 2.0 * math.pi
    return a


@_jit
def _cone(V, nxt, prv, v):
    """The free directions at v: the angles [0, phi_a] CCW from b (unit, back along the incoming edge)."""
    vx, vy = V[v, 0], V[v, 1]
    bx, by = V[prv[v], 0] - vx, V[prv[v], 1] - vy
    lb = math.hypot(bx, by)
    bx, by = bx / lb, by / lb
    ax, ay = V[nxt[v], 0] - vx, V[nxt[v], 1] - vy
    return bx, by, _ccw_angle(bx, by, ax, ay)


@_jit
def _cone_angle(V, nxt, prv, v, bx, by, phia, p) -> float:
    """Angle of vertex p seen from v within the free cone [0, phia], or -1 when that direction enters."""
    if p == prv[v]:
        return 0.0
    if p == nxt[v]:
        return phia
    dx, dy = V[p, 0] - V[v, 0], V[p, 1] - V[v, 1]
    d = math.hypot(dx, dy)
    dx, dy = dx / d, dy / d
    if _enters_at_vertex(V, nxt, prv, v, dx, dy):
        return -1.0
    a = _ccw_angle(bx, by, dx, dy)
    if a > phia:  # on a cone boundary up to rounding
        a = phia if a - phia < 2.0 * math.pi - a else 0.0
    return a


@_pjit
def _visible_vertices(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vis):
    """vis[v, p] = 1 when v sees vertex p: the flight from v to p enters nothing strictly before p."""
    n = V.shape[0]
    for v in nb.prange(n):
        bx, by, phia = _cone(V, nxt, prv, v)
        vx, vy = V[v, 0], V[v, 1]
        for p in range(n):
            vis[v, p] = 0
            if p == v or _cone_angle(V, nxt, prv, v, bx, by, phia, p) < 0.0:
                continue
            dx, dy = V[p, 0] - vx, V[p, 1] - vy
            d = math.hypot(dx, dy)
            e, t = first_entry_kernel(
                V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vx, vy, dx / d, dy / d, -tol, d, v
            )
            if e < 0 or t >= d - tol:
                vis[v, p] = 1


@_pjit
def _visibility_intervals(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vis, off, theta, edge, cnt):
    """Per vertex v: the sorted distinct angles of the vertices it sees, theta[off[v]: off[v] + cnt[v]], and the
    edge seen between consecutive angles, edge[off[v] + k] (-1: the flight leaves to infinity)."""
    n = V.shape[0]
    for v in nb.prange(n):
        bx, by, phia = _cone(V, nxt, prv, v)
        vx, vy = V[v, 0], V[v, 1]
        o = off[v]
        m = 0
        buf = np.empty(off[v + 1] - o, dtype=np.float64)
        for p in range(n):
            if vis[v, p]:
                buf[m] = _cone_angle(V, nxt, prv, v, bx, by, phia, p)
                m += 1
        buf = np.sort(buf[:m])
        k = 0
        for q in range(m):  # merge angles closer than EPS_REL
            if k == 0 or buf[q] - theta[o + k - 1] > EPS_REL:
                theta[o + k] = buf[q]
                k += 1
        cnt[v] = k
        for q in range(k - 1):
            a = 0.5 * (theta[o + q] + theta[o + q + 1])
            ca, sa = math.cos(a), math.sin(a)
            e, _ = first_entry_kernel(
                V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol,
                vx, vy, bx * ca - by * sa, bx * sa + by * ca, -tol, math.inf, v,
            )  # fmt: skip
            edge[o + q] = e


@_pjit
def _cones_and_angles(V, nxt, prv, cone, ang):
    """cone[v] = (b, phi_a) of :func:`_cone`; ang[p, v] = CCW angle from v's b to vertex p (raw, unclamped)."""
    n = V.shape[0]
    for v in nb.prange(n):
        bx, by, phia = _cone(V, nxt, prv, v)
        cone[v, 0], cone[v, 1], cone[v, 2] = bx, by, phia
    for p in nb.prange(n):
        for v in range(n):
            dx, dy = V[p, 0] - V[v, 0], V[p, 1] - V[v, 1]
            d = math.hypot(dx, dy)
            ang[p, v] = 0.0 if d == 0.0 else _ccw_angle(cone[v, 0], cone[v, 1], dx / d, dy / d)


@_jit
def _point_at(vx, vy, bx, by, a, a0, a1, px, py, qx, qy, swapped):
    """The point of segment pq in direction a (CCW from b) seen from v; a0, a1 are the directions of the
    segment's ends (of q and p when ``swapped``)."""
    if a in (a0, a1):
        return (px, py) if (a == a0) != swapped else (qx, qy)
    ca, sa = math.cos(a), math.sin(a)
    dx, dy = bx * ca - by * sa, bx * sa + by * ca
    ex, ey = qx - px, qy - py
    s = ((px - vx) * dy - (py - vy) * dx) / (dx * ey - dy * ex)  # parameter on pq
    s = min(1.0, max(0.0, s))
    return px + s * ex, py + s * ey


# -------------------------------------------------------------------------------------------- graph
@_jit
def _is_source(i, x, nxt) -> bool:
    """δ = 0: the same edge or adjacent edges (the fingers meet at the shared vertex)."""
    return i == x or nxt[i] == x or nxt[x] == i


@_jit
def _emit(i, x, y, c, nxt, fill, cnt, init, pos, nbr, cst) -> int:
    """Transition {P_ix, P_iy} of row i (``cnt``, ``init``, ``pos`` are row i of the ordered-pair arrays).

    A transition touching a source becomes an initial value of the other piece (same bottleneck problem).
    """
    if x == y:
        return 0
    sx, sy = _is_source(i, x, nxt), _is_source(i, y, nxt)
    if sx and sy:
        return 0
    if sx or sy:
        if not fill:
            t = y if sx else x
            if c < init[t]:
                init[t] = c
        return 0
    if fill:
        k = pos[x]
        nbr[k] = _tri(i, y)
        cst[k] = c
        pos[x] = k + 1
        k = pos[y]
        nbr[k] = _tri(i, x)
        cst[k] = c
        pos[y] = k + 1
    else:
        cnt[x] += 1
        cnt[y] += 1
    return 1


@_jit
def _flight(i, v, l, c, nxt, prv, fill, cnt, init, pos, nbr, cst) -> int:
    """A finger at v flies to e_l while the other stays on e_i: {P_ij, P_il} and {P_ik, P_il}."""
    m = _emit(i, prv[v], l, c, nxt, fill, cnt, init, pos, nbr, cst)
    return m + _emit(i, v, l, c, nxt, fill, cnt, init, pos, nbr, cst)


@_jit
def _complete_flights(i, v, V, nxt, prv, cone, ang, off, theta, edge, cnt_v, fill, cnt, init, pos, nbr, cst):
    """(c): a flight from v per angular sub-interval of e_i (between directions of vertices v sees) of positive
    width, landing on the edge seen there, at the least distance from v to the sub-interval's part of e_i.

    Returns (transitions, flights)."""
    two_pi = 2.0 * math.pi
    bx, by, phia = cone[v, 0], cone[v, 1], cone[v, 2]
    vx, vy = V[v, 0], V[v, 1]
    px, py = V[i, 0], V[i, 1]
    qx, qy = V[nxt[i], 0], V[nxt[i], 1]
    a0, a1 = ang[i, v], ang[nxt[i], v]
    swapped = orient2d(vx, vy, px, py, qx, qy) < 0.0
    if swapped:
        a0, a1 = a1, a0
    if a1 < a0:
        a1 += two_pi
    m = 0
    f = 0
    if a1 - a0 <= EPS_REL or a1 - a0 >= math.pi:  # e_i on a line through v: (b) covers it
        return m, f
    o, k = off[v], cnt_v[v]
    for wrap in range(2):
        shift = wrap * two_pi
        lo_a = max(a0, shift)
        hi_a = min(a1, shift + phia)
        if hi_a - lo_a <= EPS_REL:
            continue
        s, t = 0, k - 1  # the first interval that ends beyond lo_a
        while s < t:
            mid = (s + t) // 2
            if theta[o + mid + 1] + shift <= lo_a:
                s = mid + 1
            else:
                t = mid
        for q in range(s, k - 1):
            t0 = theta[o + q] + shift
            if t0 >= hi_a:
                break
            g0 = max(lo_a, t0)
            g1 = min(hi_a, theta[o + q + 1] + shift)
            l = edge[o + q]
            if g1 - g0 <= EPS_REL or l < 0:
                continue
            x0, y0 = _point_at(vx, vy, bx, by, g0, a0, a1, px, py, qx, qy, swapped)
            x1, y1 = _point_at(vx, vy, bx, by, g1, a0, a1, px, py, qx, qy, swapped)
            c = point_segment_distance(vx, vy, x0, y0, x1, y1)
            m += _flight(i, v, l, c, nxt, prv, fill, cnt, init, pos, nbr, cst)
            f += 1
    return m, f


@_pjit
def _graph_rows(V, nxt, prv, LT, complete, cone, ang, off, theta, edge, cnt_v, fill, cnt2, init2, pos2, nbr, cst, out):
    """All transitions, row by row: those generated from (v, e_i) join pieces {i, x} only, so row i of the
    ordered-pair arrays is private to iteration i. Counts (fill=False: degrees, initial values) or writes."""
    n = V.shape[0]
    for i in nb.prange(n):
        cnt, init, pos = cnt2[i], init2[i], pos2[i]
        ax, ay, bx, by = V[i, 0], V[i, 1], V[nxt[i], 0], V[nxt[i], 1]
        m = 0
        f = 0
        for v in range(n):
            j, k = prv[v], v
            if i in (j, k):
                continue
            c = point_segment_distance(V[v, 0], V[v, 1], ax, ay, bx, by)
            m += _emit(i, j, k, c, nxt, fill, cnt, init, pos, nbr, cst)  # (a)
            l = LT[i, v]
            if l >= 0:  # (b)
                m += _flight(i, v, l, c, nxt, prv, fill, cnt, init, pos, nbr, cst)
            if complete:  # (c)
                mm, ff = _complete_flights(
                    i, v, V, nxt, prv, cone, ang, off, theta, edge, cnt_v, fill, cnt, init, pos, nbr, cst
                )
                m += mm
                f += ff
        out[i, 0] = m
        out[i, 1] = f


@_jit
def _balanced_row(jj, t, n) -> int:
    """Row t (0 or 1) of parallel iteration jj over a triangular array: rows jj and n - 1 - jj are paired so
    that iterations do equal work; -1 for the repeat of the middle row of an odd n."""
    x = jj + t * (n - 1 - 2 * jj)
    return -1 if t == 1 and x == jj else x


@_pjit
def _combine_rows(nxt, cnt2, init2, deg, init):
    """Unordered piece {i, x} = ordered rows (i, x) and (x, i): degrees and initial values (``deg`` zeroed and
    ``init`` inf beforehand, for the unused ids)."""
    n = nxt.shape[0]
    for jj in nb.prange((n + 1) // 2):
        for t in range(2):
            x = _balanced_row(jj, t, n)
            if x < 0:
                continue
            for i in range(x + 1):
                p = _tri(i, x)
                if _is_source(i, x, nxt):
                    init[p] = 0.0
                else:
                    init[p] = min(init2[i, x], init2[x, i])
                    deg[p] = cnt2[i, x] + cnt2[x, i]


@_pjit
def _row_positions(indptr, cnt2):
    """Turn the ordered counts into write positions: row min(i, x) first, then row max(i, x)."""
    n = cnt2.shape[0]
    for jj in nb.prange((n + 1) // 2):
        for t in range(2):
            x = _balanced_row(jj, t, n)
            if x < 0:
                continue
            for i in range(x):
                p = _tri(i, x)
                a = cnt2[i, x]
                cnt2[i, x] = indptr[p]
                cnt2[x, i] = indptr[p] + a
            cnt2[x, x] = indptr[_tri(x, x)]


@_jit
def _behind(V, nxt, i, j, tol):
    """The part of e_i strictly behind the line of e_j (on its interior side) as (ok, ax, ay, bx, by).

    A squeezed pair (x, y) on (e_i, e_j) has each finger behind the other's edge: the segment xy goes into the
    object at both ends (IV.3). Configurations of the cell outside these parts squeeze further, into another
    piece, so only these parts can hold a cage's configurations (a δ found on the rest is no cage).
    """
    ax, ay = V[i, 0], V[i, 1]
    bx, by = V[nxt[i], 0], V[nxt[i], 1]
    px, py = V[j, 0], V[j, 1]
    dx, dy = V[nxt[j], 0] - px, V[nxt[j], 1] - py
    ln = math.hypot(dx, dy)
    nx_, ny_ = dy / ln, -dx / ln  # outward unit normal of e_j
    fa = nx_ * (ax - px) + ny_ * (ay - py)
    fb = nx_ * (bx - px) + ny_ * (by - py)
    if fa >= -tol and fb >= -tol:
        return False, ax, ay, bx, by
    if fa < -tol and fb < -tol:
        return True, ax, ay, bx, by
    s = fa / (fa - fb)
    cx, cy = ax + s * (bx - ax), ay + s * (by - ay)
    if fa < -tol:
        return True, ax, ay, cx, cy
    return True, cx, cy, bx, by


@_jit
def _squeezed_distance(V, nxt, i, j, tol):
    """Least separation of the squeezed pairs of piece (e_i, e_j); inf when it has none."""
    ok1, a0, a1, a2, a3 = _behind(V, nxt, i, j, tol)
    ok2, b0, b1, b2, b3 = _behind(V, nxt, j, i, tol)
    if not (ok1 and ok2):
        return math.inf
    return segment_segment_distance(a0, a1, a2, a3, b0, b1, b2, b3)


@_pjit
def _caging_mask(V, nxt, delta, tol, out):
    """Pieces whose least squeezed separation is below δ by more than tol (``out`` zeroed)."""
    n = V.shape[0]
    for jj in nb.prange((n + 1) // 2):
        for t in range(2):
            j = _balanced_row(jj, t, n)
            if j < 0:
                continue
            for i in range(j + 1):
                p = _tri(i, j)
                d = delta[p]
                if d <= tol:
                    continue
                out[p] = d > _squeezed_distance(V, nxt, i, j, tol) + tol


@_pjit
def _edge_distances(V, nxt, edges, tol, out):
    """Per edge pair (i, j): the least separation of the piece's squeezed pairs."""
    for r in nb.prange(edges.shape[0]):
        out[r] = _squeezed_distance(V, nxt, edges[r, 0], edges[r, 1], tol)


@_pjit
def _least_pairs(V, nxt, edges, thr, tol, out):
    """Per edge pair (i, j): the least (see ``offer_grasp``) closest-pair candidate of its squeezed parts within
    thr[r] — each endpoint of one part projected onto the other (non-crossing segments: the least separation
    is at one of them, and where it is reached along parallel parts, the ends of that family are among them)
    — as x on e_i, y on e_j in row r of ``out`` (zeroed)."""
    for r in nb.prange(edges.shape[0]):
        i, j = edges[r, 0], edges[r, 1]
        _, a0, a1, a2, a3 = _behind(V, nxt, i, j, tol)
        _, b0, b1, b2, b3 = _behind(V, nxt, j, i, tol)
        a = (a0, a1, a2, a3)
        b = (b0, b1, b2, b3)
        for s in range(4):
            src, dst = (a, b) if s < 2 else (b, a)
            px, py = (src[0], src[1]) if s % 2 == 0 else (src[2], src[3])
            qx, qy, _ = closest_point_on_segment(px, py, dst[0], dst[1], dst[2], dst[3])
            if math.hypot(px - qx, py - qy) <= thr[r]:
                if s < 2:
                    offer_grasp(out, r, px, py, qx, qy, tol)
                else:
                    offer_grasp(out, r, qx, qy, px, py, tol)


# ------------------------------------------------------------------------------------------- queries
def _grid_tuple(grid: EdgeGrid) -> tuple:
    return (
        grid.vertices, grid.nxt, grid.prv, grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start,
        grid.cell_edges, grid.tol,
    )  # fmt: skip


@_jit
def _lookup(cell, cell_cage, critical, x, y):
    """(δ, cage) of the caging piece {x, y}, or (-inf, -1) when it is not one."""
    p = _tri(x, y)
    k = np.searchsorted(cell, p)
    if k < cell.shape[0] and cell[k] == p:
        c = cell_cage[k]
        return critical[c], np.int64(c)
    return -math.inf, np.int64(-1)


@_jit
def _other_edge(V, nxt, prv, tol, e, hx, hy):
    """The other edge at the vertex a squeeze ended on (``e`` itself when it ended inside the edge)."""
    if math.hypot(hx - V[e, 0], hy - V[e, 1]) <= 4 * tol:
        return prv[e]
    f = nxt[e]
    if math.hypot(hx - V[f, 0], hy - V[f, 1]) <= 4 * tol:
        return f
    return e


@_jit
def squeeze_piece(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, cell, cell_cage, critical, ux, uy, vx, vy):
    """Squeeze one configuration (thesis V.5): u toward v and v toward u by two first-entry ray shots.

    Returns (δ, cage, ei, ai, ej, aj): the critical value and cage of the caging piece it lands on ((-inf, -1)
    for none, or when the fingers see each other), and the edges it lands on (-1 without a squeeze); a squeeze
    that ends on a vertex lies in the cells of both edges there, ``ai``/``aj`` (else equal to ``ei``/``ej``),
    and the larger δ of the looked-up pieces wins.
    """
    dx, dy = vx - ux, vy - uy
    w = math.hypot(dx, dy)
    none = np.int64(-1)
    if w <= tol or cell.shape[0] == 0:
        return -math.inf, none, none, none, none, none
    dx, dy = dx / w, dy / w
    ei, ti = first_entry_kernel(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, ux, uy, dx, dy, -tol, w, -1)
    if ei < 0 or ti >= w - tol:
        return -math.inf, none, none, none, none, none
    ej, tj = first_entry_kernel(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, vx, vy, -dx, -dy, -tol, w, -1)
    if ej < 0:
        return -math.inf, none, none, none, none, none
    ai = _other_edge(V, nxt, prv, tol, ei, ux + ti * dx, uy + ti * dy)
    aj = _other_edge(V, nxt, prv, tol, ej, vx - tj * dx, vy - tj * dy)
    best_d, best_c = -math.inf, none
    for x in (ei, ai):
        for y in (ej, aj):
            d, c = _lookup(cell, cell_cage, critical, x, y)
            if d > best_d:
                best_d, best_c = d, c
    return best_d, best_c, np.int64(ei), np.int64(ai), np.int64(ej), np.int64(aj)


@_pjit
def _pieces_many(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, cell, cell_cage, critical, U, W, crit, cage):
    for k in nb.prange(U.shape[0]):
        d, c, _, _, _, _ = squeeze_piece(
            V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, cell, cell_cage, critical,
            U[k, 0], U[k, 1], W[k, 0], W[k, 1],
        )  # fmt: skip
        crit[k] = d
        cage[k] = c


# -------------------------------------------------------------------------------------------- model
class EdgePairSqueeze:
    """The edge-pair squeeze model (thesis Ch. IV–V): the caging edge pairs, their cages, the cages.

    Only the pieces that hold a caging set (least separation below δ) are kept: every other piece answers
    d⁺ = w, since a configuration squeezed onto it has w >= its least separation >= δ. A kept piece's δ is its
    cage's d⁺ (pieces join a cage only at equal δ, V.4); -1 marks a piece no source reaches (δ = ∞, which a
    complete transition set never leaves: ``stats["unreachable_pieces"]``).
    """

    method = "edges"
    kind: ClassVar[Kind] = "maximal"
    prefix: ClassVar[str] = "sq_"

    def __init__(
        self,
        n: int,
        cell: np.ndarray,
        cell_cage: np.ndarray,
        cages: CageTable,
        transitions: Transitions,
        timings: dict[str, float] | None = None,
        stats: dict[str, int] | None = None,
    ) -> None:
        self.n = n
        self.cell = cell  # sorted piece ids of the caging pieces
        self.cell_cage = cell_cage  # their cage ids
        self.cages = cages
        self.transitions = transitions
        self.timings: dict[str, float] = timings or {}
        self.stats: dict[str, int] = stats or {}

    # ------------------------------------------------------------------------------------- build
    @classmethod
    def build(
        cls,
        obj: CagingObject,
        grid: EdgeGrid,
        progress: Progress = None,
        *,
        transitions: Transitions = "basic",
    ) -> Self:
        """Generate the piece graph (IV.5, V.2), propagate δ (V.3) and form the cages (V.4)."""
        if transitions not in ("basic", "complete"):
            raise InvalidArgumentError(f"transitions must be 'basic' or 'complete', got {transitions!r}")
        n = obj.n_vertices
        if n > MAX_VERTICES:
            raise LimitExceededError("vertices for the edge-pair squeeze", n, MAX_VERTICES)
        V, nxt, prv = grid.vertices, grid.nxt, grid.prv
        g = (grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start, grid.cell_edges, grid.tol)
        timings: dict[str, float] = {}
        clock = [time.perf_counter()]

        def stage(fraction: float, name: str, done: str | None = None) -> None:
            now = time.perf_counter()
            if done:
                timings[done] = now - clock[0]
            clock[0] = now
            if progress is not None:
                progress(fraction, name)

        stage(0.0, "squeeze: flights")
        LT = np.empty((n, n), dtype=np.int32)
        _basic_flights(V, nxt, prv, *g, LT)
        complete = transitions == "complete"
        if complete:
            stage(0.2, "squeeze: visibility", "squeeze_flights")
            off, theta, edge, cnt_v = _visibility(V, nxt, prv, g)
            cone = np.empty((n, 3), dtype=np.float64)
            ang = np.empty((n, n), dtype=np.float64)
            _cones_and_angles(V, nxt, prv, cone, ang)
        else:
            off = cnt_v = np.zeros(1, np.int64)
            theta = np.zeros(1, np.float64)
            edge = np.zeros(1, np.int32)
            cone = ang = np.zeros((1, 3), np.float64)
        stage(0.4, "squeeze: graph", "squeeze_visibility" if complete else "squeeze_flights")
        n_pieces = n * (n + 1) // 2
        n_ids = n_piece_ids(n)
        cnt2 = np.zeros((n, n), dtype=np.int64)
        init2 = np.full((n, n), np.inf)
        out = np.zeros((n, 2), dtype=np.int64)
        none_i, none_f = np.zeros(0, np.int32), np.zeros(0, np.float64)
        _graph_rows(
            V, nxt, prv, LT, complete, cone, ang, off, theta, edge, cnt_v, False, cnt2, init2, cnt2, none_i, none_f, out
        )
        m, flights = (int(x) for x in out.sum(axis=0))
        deg = np.zeros(n_ids, dtype=np.int64)
        delta = np.full(n_ids, np.inf)
        _combine_rows(nxt, cnt2, init2, deg, delta)
        del init2
        indptr = np.zeros(n_ids + 1, dtype=np.int64)
        np.cumsum(deg, out=indptr[1:])
        del deg
        _row_positions(indptr, cnt2)
        nbr = np.empty(2 * m, dtype=np.int32)
        cst = np.empty(2 * m, dtype=np.float64)
        _graph_rows(
            V, nxt, prv, LT, complete, cone, ang, off, theta, edge, cnt_v, True, cnt2, cnt2, cnt2, nbr, cst, out
        )
        del cnt2, LT, off, theta, edge, cnt_v, cone, ang

        stage(0.6, "squeeze: propagate", "squeeze_graph")
        delta, root = bottleneck_csr(indptr, nbr, cst, delta, grid.tol)
        del indptr, nbr, cst

        stage(0.9, "squeeze: cages", "squeeze_propagate")
        mask = np.zeros(n_ids, dtype=np.bool_)
        _caging_mask(V, nxt, delta, grid.tol, mask)
        cell = np.flatnonzero(mask).astype(np.int64)
        del mask
        unreachable = int(np.count_nonzero(~np.isfinite(delta))) - (n_ids - n_pieces)
        edges = piece_edges(cell)
        extreme = np.empty(len(cell), dtype=np.float64)
        _edge_distances(V, nxt, edges, grid.tol, extreme)
        groups = form_cages(delta[cell], root[cell], extreme, squeeze=True, tol=grid.tol)
        # the canonical grasp: the least of the closest pairs of the members within tol of the cage's least
        group, near = groups.near_best(extreme, grid.tol)
        least = np.zeros((len(near), 5), dtype=np.float64)
        _least_pairs(V, nxt, edges[near], extreme[groups.best][group] + grid.tol, grid.tol, least)
        found = least[:, 4] > 0
        u, v = canonical_grasps(group[found], least[found, :2], least[found, 2:4], len(groups), grid.tol)
        cages, cage_of = groups.table(u, v, extreme[groups.best], edges[groups.members], n, grid.tol)
        stage(1.0, "squeeze: done", "squeeze_cages")
        stats = {
            "pieces": n_pieces,
            "transitions": m,
            "complete_flights": flights,
            "caging_pieces": int(len(cell)),
            "unreachable_pieces": unreachable,
        }
        return cls(n, cell, cage_of.astype(np.int32), cages, transitions, timings, stats)

    # ------------------------------------------------------------------------------------- query
    def pieces(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The piece each configuration squeezes to (thesis V.5), whatever its separation: (δ, cage id).

        δ is the critical value of the caging piece the squeeze lands on (its cage's d⁺), -inf where it lands
        on no caging piece or the fingers see each other (no squeeze); the cage id is -1 there. A
        configuration is squeeze-caged exactly when w < δ (:meth:`query`; path checks use δ directly).
        """
        U = np.ascontiguousarray(U, dtype=np.float64).reshape(-1, 2)
        V = np.ascontiguousarray(V, dtype=np.float64).reshape(-1, 2)
        crit = np.empty(len(U), dtype=np.float64)
        cage = np.empty(len(U), dtype=np.int64)
        _pieces_many(*self.kernel_args(grid), U, V, crit, cage)
        return crit, cage

    def kernel_args(self, grid: EdgeGrid) -> tuple:
        """The arrays :func:`squeeze_piece` takes after the grid's (for kernels that squeeze in a loop)."""
        critical = np.ascontiguousarray(self.cages.critical, dtype=np.float64)  # every kept piece is in a cage
        return (*_grid_tuple(grid), self.cell, self.cell_cage, critical)

    def query(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d⁺ and cage id (-1: not caged) of configurations not in collision (thesis V.5): squeeze u toward v
        and v toward u with two ray shots onto (e_i, e_j); d⁺ = max(w, δ_ij), caged iff w < δ_ij."""
        U = np.ascontiguousarray(U, dtype=np.float64).reshape(-1, 2)
        V = np.ascontiguousarray(V, dtype=np.float64).reshape(-1, 2)
        w = np.hypot(U[:, 0] - V[:, 0], U[:, 1] - V[:, 1])
        crit, cage = self.pieces(grid, U, V)
        caged = w < crit
        return np.maximum(w, crit), np.where(caged, cage, -1)

    # ---------------------------------------------------------------------------- serialisation
    def arrays(self) -> dict[str, np.ndarray]:
        p = self.prefix
        out = {
            f"{p}meta": np.array([self.n, 1 if self.transitions == "complete" else 0], dtype=np.int64),
            f"{p}cell": self.cell,
            f"{p}cell_cage": self.cell_cage,
        }
        out.update(self.cages.to_arrays(f"{p}cage_"))
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> Self:
        p = cls.prefix
        meta = a[f"{p}meta"]
        return cls(
            int(meta[0]),
            np.asarray(a[f"{p}cell"], dtype=np.int64),
            np.asarray(a[f"{p}cell_cage"], dtype=np.int32),
            CageTable.from_arrays(f"{p}cage_", a, "maximal"),
            "complete" if int(meta[1]) else "basic",
        )


def _visibility(V: np.ndarray, nxt: np.ndarray, prv: np.ndarray, g: tuple) -> tuple[np.ndarray, ...]:
    """Per vertex, the angular intervals between the vertices it sees and the edge seen in each (for (c))."""
    n = len(V)
    vis = np.empty((n, n), dtype=np.uint8)
    _visible_vertices(V, nxt, prv, *g, vis)
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(vis.sum(axis=1, dtype=np.int64), out=off[1:])
    theta = np.empty(max(1, int(off[-1])), dtype=np.float64)
    edge = np.full(max(1, int(off[-1])), -1, dtype=np.int32)
    cnt = np.zeros(n, dtype=np.int64)
    _visibility_intervals(V, nxt, prv, *g, vis, off, theta, edge, cnt)
    return off, theta, edge, cnt
