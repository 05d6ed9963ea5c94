"""Brute-force d⁺ / d⁻ of two point fingers on a square grid: the ground truth of the test suite.

Written from the definitions only; it shares no code with ``solver``.

Method (the one of ``tests/data/oracle/README.md``):

1. A square grid of spacing ``h = D / R`` (``D`` = diagonal of the object's bounding box) covers the bounding
   box grown by ``margin * D`` per side, origin shifted by ``offset * h`` on both axes. Nodes strictly clear of
   the (closed) polygons are kept, and the 8-neighbour grid edges whose segment misses the closed polygons.
2. A configuration is an ordered pair of free nodes; a move takes one finger along one grid edge; the
   separation is the distance of the two nodes. Swapping the fingers is a symmetry, so every quantity is
   stored once per *unordered* pair, in slots ordered by separation (see :class:`Grid`).
3. ``d_plus`` (squeeze) = minimax separation over move sequences ending at a pair whose segment misses the
   object's interior ("visible" pair, value = its own separation).
   ``d_minus`` (stretch) = maximin separation over move sequences ending at a pair one of whose outward rays
   (from a finger, pointing away from the other finger) misses the object's interior; 0 if none is reachable.
4. A query snaps each finger to the nearest free node it can see and reads the grid values there, with the
   exact shortcuts: ``d_plus = w`` if segment uv misses the interior, else ``max(w, grid)``;
   ``d_minus = w`` if an outward ray of u or v misses the interior, else ``min(w, grid)``.

Both bottleneck problems are solved by a threshold sweep with a disjoint-set forest, which is equivalent to a
bottleneck Dijkstra from the source pairs: ``d_plus(p)`` is the least ``t`` such that ``p`` and a visible pair
lie in one connected component of the product graph restricted to pairs with separation ``<= t`` (for
``d_minus``: the largest ``t`` with separation ``>= t``). Node separations are ``h * sqrt(k)`` with integer
``k = di**2 + dj**2``, so the sweep visits lattice displacement vectors in order of ``k`` and never sorts the
pairs. Grid values are stored as those integer keys (``-1`` = never reached).

Holes (``holes``: per polygon a list of rings): the free space then has bounded components. A finger in one
can never get away from the object, whatever the other finger does: such a configuration is *trapped* (no
d values). Which nodes lie in a bounded component is read off the grid graph itself: those not connected by
free grid edges to the grid's frame.

Grid values carry a bias of order ``h`` (fingers stay about ``h`` off the walls): compare against references
with a tolerance such as ``max(2.5 h, 2 |fine - coarse|)`` (see :func:`brute_force_with_tolerance`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from numba import njit, prange
from scipy.spatial import cKDTree

__all__ = [
    "FINE_OFFSET",
    "COARSE_OFFSET",
    "SEG_FREE",
    "RAY_A_FREE",
    "RAY_B_FREE",
    "Grid",
    "BruteForce",
    "BruteForceResult",
    "build_grid",
    "pair_flags",
    "classify_pair",
    "sweep",
    "brute_force",
    "brute_force_with_tolerance",
    "segment_misses_interior",
    "outward_ray_misses_interior",
]

FINE_OFFSET = 0.381966  # grid origin shift (in units of h) used by the oracle's fine grid
COARSE_OFFSET = 0.723606  # ... and by its coarse grid; irrational-looking to avoid degenerate alignments

SEG_FREE = 1  # pair flag: the segment between the two nodes misses the object's interior
RAY_A_FREE = 2  # the outward ray of the first point a (away from b) misses the interior; for grid pairs a is
RAY_B_FREE = 4  # the node at the lexicographically smaller grid index (i, j); RAY_B: the ray of b (away from a)

_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1))

Polygons = Sequence[Sequence[Sequence[float]]]
Holes = Sequence[Sequence[Sequence[Sequence[float]]]] | None


# ----------------------------------------------------------------------------------------------- geometry
def _object_geometry(polygons: Polygons, holes: Holes = None) -> shapely.Geometry:
    """The object as one shapely (multi)polygon; raises ValueError unless simple and pairwise disjoint."""
    rings = holes if holes is not None else [[] for _ in polygons]
    polys = [
        shapely.Polygon(np.asarray(p, dtype=float), [np.asarray(r, dtype=float) for r in rs])
        for p, rs in zip(polygons, rings, strict=True)
    ]
    for p in polys:
        if not p.is_valid:
            raise ValueError(f"polygon is not simple: {shapely.is_valid_reason(p)}")
    geom = shapely.MultiPolygon(polys) if len(polys) > 1 else polys[0]
    if len(polys) > 1 and not geom.is_valid:
        raise ValueError("polygons are not pairwise disjoint")
    return geom


def _edges(polygons: Polygons) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenated vertices and the (start, end) vertex index of every polygon edge."""
    verts, e0, e1 = [], [], []
    base = 0
    for p in polygons:
        q = np.asarray(p, dtype=float)
        n = len(q)
        verts.append(q)
        idx = np.arange(n)
        e0.append(base + idx)
        e1.append(base + (idx + 1) % n)
        base += n
    return np.concatenate(verts), np.concatenate(e0).astype(np.int64), np.concatenate(e1).astype(np.int64)


def _blocks_interior(geom: shapely.Geometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For segments a[i]→b[i]: does the open segment meet the object's interior (exact shapely predicate)?"""
    out = np.zeros(len(a), dtype=bool)
    nz = np.any(a != b, axis=1)
    if np.any(nz):
        lines = shapely.linestrings(np.stack([a[nz], b[nz]], axis=1))
        out[nz] = shapely.relate_pattern(lines, geom, "T********")
    return out


def segment_misses_interior(polygons: Polygons, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectorised: does the closed segment uv avoid the interior of every polygon (touching is allowed)?"""
    geom = _object_geometry(polygons)
    return ~_blocks_interior(geom, np.atleast_2d(u).astype(float), np.atleast_2d(v).astype(float))


def outward_ray_misses_interior(polygons: Polygons, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectorised: does the ray from u pointing away from v avoid the object's interior? False when u == v."""
    geom = _object_geometry(polygons)
    return _ray_free(geom, np.atleast_2d(u).astype(float), np.atleast_2d(v).astype(float))


def _ray_free(geom: shapely.Geometry, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Outward rays u + s(u − v), s > 0, as segments long enough to leave the bounding box, vs the interior."""
    d = u - v
    n = np.linalg.norm(d, axis=1)
    ok = n > 0
    x0, y0, x1, y1 = geom.bounds
    reach = np.hypot(x1 - x0, y1 - y0) + np.max(np.abs(u - [(x0 + x1) / 2, (y0 + y1) / 2]), axis=1) * 2 + 1.0
    far = u + d / np.where(ok, n, 1.0)[:, None] * reach[:, None]
    return ok & ~_blocks_interior(geom, u, far)


# ----------------------------------------------------------------------------------------------- the grid
@dataclass
class Grid:
    """Free grid nodes, grid edges and the storage layout of node pairs of one object (step 1)."""

    polygons: list[np.ndarray]  # outer rings, then the hole rings (the edges of the object)
    h: float
    R: float
    margin: float
    offset: float
    D: float
    origin: np.ndarray  # (2,) coordinates of grid index (0, 0)
    nx: int
    ny: int
    nodes: np.ndarray  # (N, 2) float64 coordinates of the free nodes
    ij: np.ndarray  # (N, 2) int64 grid indices of the free nodes
    cell: np.ndarray  # (nx, ny) int32: node id at a grid index, -1 where not free
    nbr: np.ndarray  # (N, 8) int32: node reached along a free grid edge in each direction, -1 if none
    # Pair layout: one block per lattice displacement (di, dj) with di > 0 or (di == 0, dj >= 0), blocks in
    # order of di**2 + dj**2; slot of the pair (cell (i, j), cell (i + di, j + dj)) in block t is
    # vstart[t] + i * wj[t] + (j - j0[t]). Sweeping slots in order is sweeping pairs by separation.
    vdx: np.ndarray
    vdy: np.ndarray
    vkey: np.ndarray
    vstart: np.ndarray
    j0: np.ndarray
    wj: np.ndarray
    vid: np.ndarray  # (nx, 2 ny - 1) block index of displacement (di, dj + ny - 1), -1 if not canonical
    bounded: np.ndarray  # (N,) bool: the node is not connected to the grid's frame (it lies in a hole)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_slots(self) -> int:
        """Storage slots of pairs (free pairs plus holes at non-free cells)."""
        return int(self.vstart[-1])

    def pair_slot(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Storage slot of the unordered node pairs {a[k], b[k]}."""
        ia, ja = self.ij[a, 0], self.ij[a, 1]
        ib, jb = self.ij[b, 0], self.ij[b, 1]
        flip = (ib < ia) | ((ib == ia) & (jb < ja))
        bi, bj = np.where(flip, ib, ia), np.where(flip, jb, ja)
        t = self.vid[np.abs(ib - ia), np.where(flip, ja - jb, jb - ja) + self.ny - 1]
        return self.vstart[t] + bi * self.wj[t] + (bj - self.j0[t])


def build_grid(
    polygons: Polygons, R: float = 60.0, *, margin: float = 0.3, offset: float = FINE_OFFSET, holes: Holes = None
) -> Grid:
    """Free nodes and 8-neighbour edges of the grid h = D/R over the bounding box grown by margin*D."""
    geom = _object_geometry(polygons, holes)
    shapely.prepare(geom)
    x0, y0, x1, y1 = geom.bounds
    D = float(np.hypot(x1 - x0, y1 - y0))
    h = D / R
    lo = np.array([x0, y0]) - margin * D
    hi = np.array([x1, y1]) + margin * D
    origin = lo + offset * h
    nx, ny = (np.floor((hi - origin) / h).astype(int) + 1).tolist()
    gi, gj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    ij = np.stack([gi.ravel(), gj.ravel()], axis=1)
    xy = origin + ij * h
    free = ~shapely.intersects_xy(geom, xy[:, 0], xy[:, 1])
    ij, xy = ij[free], xy[free]
    cell = np.full((nx, ny), -1, dtype=np.int32)
    cell[ij[:, 0], ij[:, 1]] = np.arange(len(ij), dtype=np.int32)
    nbr = np.full((len(ij), 8), -1, dtype=np.int32)
    for k, (di, dj) in enumerate(_NEIGHBOURS):
        ti, tj = ij[:, 0] + di, ij[:, 1] + dj
        inside = (ti >= 0) & (ti < nx) & (tj >= 0) & (tj < ny)
        tgt = np.full(len(ij), -1, dtype=np.int32)
        tgt[inside] = cell[ti[inside], tj[inside]]
        src = np.nonzero(tgt >= 0)[0]
        if len(src):
            segs = shapely.linestrings(np.stack([xy[src], xy[tgt[src]]], axis=1))
            ok = ~shapely.intersects(geom, segs)
            nbr[src[ok], k] = tgt[src[ok]]
    # pair layout
    di, dj = np.meshgrid(np.arange(nx), np.arange(-ny + 1, ny), indexing="ij")
    di, dj = di.ravel(), dj.ravel()
    keep = (di > 0) | (dj >= 0)
    di, dj = di[keep], dj[keep]
    order = np.argsort(di * di + dj * dj, kind="stable")
    vdx, vdy = di[order].astype(np.int64), dj[order].astype(np.int64)
    wj = ny - np.abs(vdy)
    vstart = np.zeros(len(vdx) + 1, dtype=np.int64)
    np.cumsum((nx - vdx) * wj, out=vstart[1:])
    vid = np.full((nx, 2 * ny - 1), -1, dtype=np.int64)
    vid[vdx, vdy + ny - 1] = np.arange(len(vdx))
    return Grid(
        polygons=[np.asarray(p, dtype=float) for p in polygons]
        + [np.asarray(r, dtype=float) for rs in (holes or []) for r in rs],
        h=h, R=float(R), margin=margin, offset=offset, D=D, origin=origin, nx=nx, ny=ny,
        nodes=xy, ij=ij.astype(np.int64), cell=cell, nbr=nbr,
        vdx=vdx, vdy=vdy, vkey=(vdx * vdx + vdy * vdy).astype(np.int64), vstart=vstart,
        j0=np.maximum(0, -vdy), wj=wj, vid=vid, bounded=_bounded(ij, nbr, nx, ny),
    )


def _bounded(ij: np.ndarray, nbr: np.ndarray, nx: int, ny: int) -> np.ndarray:
    """Nodes not connected by free grid edges to a node on the grid's frame: the nodes inside holes."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    src, k = np.nonzero(nbr >= 0)
    n = len(ij)
    graph = coo_matrix((np.ones(len(src)), (src, nbr[src, k])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    frame = (ij[:, 0] == 0) | (ij[:, 1] == 0) | (ij[:, 0] == nx - 1) | (ij[:, 1] == ny - 1)
    return ~np.isin(label, np.unique(label[frame]))


# ------------------------------------------------------------------------------------- visibility of pairs
@njit(cache=True)
def _inside(px: float, py: float, V: np.ndarray, E0: np.ndarray, E1: np.ndarray, eps: float) -> bool:
    """Strictly inside the object (crossing number over all edges; within eps of an edge counts as outside)."""
    inside = False
    for e in range(E0.shape[0]):
        ax, ay = V[E0[e], 0], V[E0[e], 1]
        bx, by = V[E1[e], 0], V[E1[e], 1]
        ex, ey = bx - ax, by - ay
        ll = ex * ex + ey * ey
        s = ((px - ax) * ex + (py - ay) * ey) / ll
        s = min(1.0, max(0.0, s))
        if (px - ax - s * ex) ** 2 + (py - ay - s * ey) ** 2 <= eps * eps:
            return False
        if (ay > py) != (by > py) and px < ax + (py - ay) * ex / ey:
            inside = not inside
    return inside


@njit(cache=True)
def _classify_slow(ax, ay, bx, by, V, E0, E1, o, eps):  # pragma: no cover - numba
    """Exact-topology fallback when the line ab passes exactly through a vertex: test the midpoints of the
    pieces between consecutive boundary contacts along the line (t < 0: ray of a, 0..1: segment, > 1: ray of b).
    """
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    ts = np.empty(V.shape[0] + E0.shape[0] + 2)
    ts[0] = 0.0
    ts[1] = 1.0
    m = 2
    for k in range(V.shape[0]):
        if o[k] == 0.0:
            ts[m] = ((V[k, 0] - ax) * dx + (V[k, 1] - ay) * dy) / dd
            m += 1
    for e in range(E0.shape[0]):
        o0, o1 = o[E0[e]], o[E1[e]]
        if (o0 > 0.0 and o1 < 0.0) or (o0 < 0.0 and o1 > 0.0):
            s = o0 / (o0 - o1)
            px = V[E0[e], 0] + s * (V[E1[e], 0] - V[E0[e], 0])
            py = V[E0[e], 1] + s * (V[E1[e], 1] - V[E0[e], 1])
            ts[m] = ((px - ax) * dx + (py - ay) * dy) / dd
            m += 1
    ts = np.sort(ts[:m])
    flags = SEG_FREE | RAY_A_FREE | RAY_B_FREE
    for i in range(m - 1):
        t0, t1 = ts[i], ts[i + 1]
        if t1 - t0 <= 1e-12:
            continue
        tm = 0.5 * (t0 + t1)
        if _inside(ax + tm * dx, ay + tm * dy, V, E0, E1, eps):
            if tm < 0.0:
                flags &= ~RAY_A_FREE
            elif tm < 1.0:
                flags &= ~SEG_FREE
            else:
                flags &= ~RAY_B_FREE
    return flags


@njit(cache=True)
def classify_pair(ax, ay, bx, by, V, E0, E1, eps):  # pragma: no cover - numba
    """SEG_FREE | RAY_A_FREE | RAY_B_FREE bits of two points outside the object (V: vertices; E0, E1: edges).

    The line through a and b meets edge pq transversally iff p and q lie strictly on opposite sides of it;
    the crossing lies on the segment iff a and b are on opposite sides of line pq, else beyond the point
    nearer to line pq. A transversal crossing enters the interior, so it blocks that part of the line.
    Lines exactly through a vertex (symmetric objects on the grid) go to the exact fallback.
    """
    o = np.empty(V.shape[0])
    ex, ey = bx - ax, by - ay
    degenerate = False
    for k in range(V.shape[0]):
        o[k] = ex * (V[k, 1] - ay) - ey * (V[k, 0] - ax)
        if o[k] == 0.0:
            degenerate = True
    f = SEG_FREE | RAY_A_FREE | RAY_B_FREE
    for e in range(E0.shape[0]):
        o0, o1 = o[E0[e]], o[E1[e]]
        if (o0 > 0.0 and o1 < 0.0) or (o0 < 0.0 and o1 > 0.0):
            px, py = V[E0[e], 0], V[E0[e], 1]
            qx, qy = V[E1[e], 0] - px, V[E1[e], 1] - py
            la = qx * (ay - py) - qy * (ax - px)
            lb = qx * (by - py) - qy * (bx - px)
            if (la > 0.0) != (lb > 0.0):
                f &= ~SEG_FREE
            elif abs(la) < abs(lb):
                f &= ~RAY_A_FREE
            else:
                f &= ~RAY_B_FREE
    if degenerate and f != 0:
        f &= _classify_slow(ax, ay, bx, by, V, E0, E1, o, eps)
    return f


@njit(cache=True, parallel=True)
def _pair_flags(cell, origin, h, vdx, vdy, vstart, j0, wj, V, E0, E1, eps):  # pragma: no cover - numba
    """Visibility bits of every pair slot (RAY_A refers to the node at the block's base cell)."""
    nx, ny = cell.shape
    flags = np.zeros(vstart[-1], dtype=np.uint8)
    for t in prange(vdx.shape[0]):
        dx, dy = vdx[t], vdy[t]
        for i in range(nx - dx):
            for j in range(j0[t], j0[t] + wj[t]):
                if cell[i, j] < 0 or cell[i + dx, j + dy] < 0:
                    continue
                s = vstart[t] + i * wj[t] + (j - j0[t])
                if dx == 0 and dy == 0:
                    flags[s] = SEG_FREE  # coincident fingers: they have met; no outward ray
                    continue
                flags[s] = classify_pair(origin[0] + i * h, origin[1] + j * h, origin[0] + (i + dx) * h,
                                         origin[1] + (j + dy) * h, V, E0, E1, eps)
    return flags


def pair_flags(grid: Grid) -> np.ndarray:
    """Visibility bits (SEG_FREE, RAY_A_FREE, RAY_B_FREE) of every pair slot of the grid."""
    V, E0, E1 = _edges(grid.polygons)
    return _pair_flags(grid.cell, grid.origin, grid.h, grid.vdx, grid.vdy, grid.vstart, grid.j0, grid.wj,
                       V, E0, E1, 1e-9 * grid.D)


# ------------------------------------------------------------------------------------ the threshold sweep
@njit(cache=True, inline="always")
def _find(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@njit(cache=True)
def _sweep(cell, ij, nbr, flags, mask, vdx, vdy, vkey, vstart, j0, wj, vid, descending):  # pragma: no cover
    """Threshold sweep of all pair slots by separation (ascending for d⁺, descending for d⁻).

    Each pair joins the components of its already-swept neighbours (one finger moved along a grid edge).
    ``val`` holds, for every pair, the key at which its component first contained a source; sourceless
    components keep their members on a circular list (``ring``) so they can be stamped when that happens.
    For roots, "the component has a source" is exactly ``val[root] >= 0``.
    """
    nx, ny = cell.shape
    S = vstart[-1]
    T = vdx.shape[0]
    parent = np.empty(S, dtype=np.int32)
    ring = np.empty(S, dtype=np.int32)
    val = np.full(S, -1, dtype=np.int32)
    for step in range(T):
        t = T - 1 - step if descending else step
        dx, dy, key = vdx[t], vdy[t], vkey[t]
        for i in range(nx - dx):
            for j in range(j0[t], j0[t] + wj[t]):
                a = cell[i, j]
                b = cell[i + dx, j + dy]
                if a < 0 or b < 0:
                    continue
                p = vstart[t] + i * wj[t] + (j - j0[t])
                parent[p] = p
                ring[p] = p
                rp = p
                if flags[p] & mask:
                    val[p] = key
                for side in range(2):
                    fixed = b if side == 0 else a
                    moving = a if side == 0 else b
                    fi, fj = ij[fixed, 0], ij[fixed, 1]
                    for k in range(8):
                        m = nbr[moving, k]
                        if m < 0:
                            continue
                        mi, mj = ij[m, 0], ij[m, 1]
                        ddx, ddy = fi - mi, fj - mj
                        bi, bj = mi, mj
                        if ddx < 0 or (ddx == 0 and ddy < 0):
                            ddx, ddy, bi, bj = -ddx, -ddy, fi, fj
                        tq = vid[ddx, ddy + ny - 1]
                        q = vstart[tq] + bi * wj[tq] + (bj - j0[tq])
                        # swept already: earlier block in sweep order, or earlier slot of this block
                        if tq == t:
                            if q > p:
                                continue
                        elif (tq > t) != descending:
                            continue
                        rq = _find(parent, q)
                        if rp == rq:
                            continue
                        sp, sq = val[rp] >= 0, val[rq] >= 0
                        if sp != sq:  # the sourceless side reaches a source at this threshold
                            r = rq if sp else rp
                            x = r
                            while True:
                                val[x] = key
                                x = ring[x]
                                if x == r:
                                    break
                        elif not sp:  # merge the two member rings
                            ring[rp], ring[rq] = ring[rq], ring[rp]
                        if rq < rp:
                            rp, rq = rq, rp
                        parent[rq] = rp
    return val


def sweep(grid: Grid, flags: np.ndarray, *, minus: bool) -> np.ndarray:
    """Grid d⁺ (minus=False) or d⁻ (minus=True) of every pair slot, as integer keys k: value = h*sqrt(k).

    -1 marks pairs from which no source pair is reachable (d⁺: no value; d⁻: value 0) and holes.
    """
    mask = np.uint8((RAY_A_FREE | RAY_B_FREE) if minus else SEG_FREE)
    return _sweep(grid.cell, grid.ij, grid.nbr, flags, mask, grid.vdx, grid.vdy, grid.vkey, grid.vstart,
                  grid.j0, grid.wj, grid.vid, minus)


# ---------------------------------------------------------------------------------------------- queries
@dataclass
class BruteForceResult:
    """Per-configuration brute-force answers (NaN where a finger is strictly inside the object)."""

    separation: np.ndarray
    valid: np.ndarray  # neither finger strictly inside the object
    trapped: np.ndarray  # valid, and a finger snaps to a node in a hole (then d_plus and d_minus are NaN)
    segment_free: np.ndarray  # segment uv misses the interior
    rays_free: np.ndarray  # an outward ray of u or of v misses the interior
    d_plus: np.ndarray  # inf where the grid gives no value
    d_minus: np.ndarray
    d_plus_grid: np.ndarray  # raw grid values at the snapped nodes
    d_minus_grid: np.ndarray
    snap: np.ndarray  # (M, 2) snapped node ids (-1: none visible)
    h: float
    R: float
    n_nodes: int
    timings: dict[str, float] = field(default_factory=dict)


class BruteForce:
    """A solved grid of one object, answering batches of queries.

    Parameters: ``R`` (h = D/R), ``margin`` (box growth, units of D), ``offset`` (origin shift, units of h),
    ``plus`` / ``minus`` to skip a sweep. Cost: about (cells²/2) pair slots (cells = nx·ny), 9 bytes each kept
    plus 12 during a sweep; at R = 60 (~5,000 nodes, ~20 M slots) about 2 s per sweep and 0.4 GB; at R = 90
    (~12,000 nodes, ~90 M slots) about 8 s per sweep and 1.5 GB.
    """

    def __init__(
        self,
        polygons: Polygons,
        R: float = 60.0,
        *,
        margin: float = 0.3,
        offset: float = FINE_OFFSET,
        plus: bool = True,
        minus: bool = True,
        holes: Holes = None,
    ) -> None:
        self.timings: dict[str, float] = {}
        t0 = time.perf_counter()
        self.geom = _object_geometry(polygons, holes)
        self.grid = build_grid(polygons, R, margin=margin, offset=offset, holes=holes)
        t1 = time.perf_counter()
        flags = pair_flags(self.grid)
        t2 = time.perf_counter()
        self.plus_keys = sweep(self.grid, flags, minus=False) if plus else None
        t3 = time.perf_counter()
        self.minus_keys = sweep(self.grid, flags, minus=True) if minus else None
        t4 = time.perf_counter()
        self.flags = flags
        self.timings.update(grid=t1 - t0, flags=t2 - t1, sweep_plus=t3 - t2, sweep_minus=t4 - t3)
        self._tree = cKDTree(self.grid.nodes)

    def snap(self, points: np.ndarray) -> np.ndarray:
        """Nearest free node whose segment to the point misses the object's interior (-1 if none)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.full(len(pts), -1, dtype=np.int64)
        todo = np.arange(len(pts))
        k = 8
        while len(todo) and k <= 4 * self.grid.n_nodes:
            kk = min(k, self.grid.n_nodes)
            _, cand = self._tree.query(pts[todo], k=kk)
            cand = cand.reshape(len(todo), kk)
            for c in range(kk):
                live = out[todo] < 0
                if not live.any():
                    break
                idx = todo[live]
                nodes = cand[live, c]
                ok = ~_blocks_interior(self.geom, pts[idx], self.grid.nodes[nodes])
                out[idx[ok]] = nodes[ok]
            todo = todo[out[todo] < 0]
            if kk == self.grid.n_nodes:
                break
            k *= 8
        return out

    def grid_values(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid d⁺ (inf if unreached) and d⁻ (0 if unreached) at node pairs (a, b); NaN where not computed."""
        idx = self.grid.pair_slot(np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64))
        h = self.grid.h
        if self.plus_keys is None:
            dp = np.full(len(a), np.nan)
        else:
            kp = self.plus_keys[idx]
            dp = np.where(kp >= 0, h * np.sqrt(np.maximum(kp, 0)), np.inf)
        if self.minus_keys is None:
            dm = np.full(len(a), np.nan)
        else:
            km = self.minus_keys[idx]
            dm = np.where(km >= 0, h * np.sqrt(np.maximum(km, 0)), 0.0)
        return dp, dm

    def query(self, configs: np.ndarray) -> BruteForceResult:
        """d⁺ and d⁻ of configurations (M, 2, 2), with the exact shortcuts of step 4."""
        t0 = time.perf_counter()
        c = np.asarray(configs, dtype=float).reshape(-1, 2, 2)
        u, v = c[:, 0], c[:, 1]
        M = len(c)
        w = np.linalg.norm(u - v, axis=1)
        inside = shapely.contains_xy(self.geom, u[:, 0], u[:, 1]) | shapely.contains_xy(self.geom, v[:, 0], v[:, 1])
        valid = ~inside
        seg_free = ~_blocks_interior(self.geom, u, v)
        rays_free = _ray_free(self.geom, u, v) | _ray_free(self.geom, v, u)
        snap = np.full((M, 2), -1, dtype=np.int64)
        snap[valid, 0] = self.snap(u[valid])
        snap[valid, 1] = self.snap(v[valid])
        dpg = np.full(M, np.nan)
        dmg = np.full(M, np.nan)
        ok = valid & (snap[:, 0] >= 0) & (snap[:, 1] >= 0)
        dpg[ok], dmg[ok] = self.grid_values(snap[ok, 0], snap[ok, 1])
        d_plus = np.where(seg_free, w, np.maximum(w, dpg))
        d_minus = np.where(rays_free, w, np.minimum(w, dmg))
        bounded = self.grid.bounded
        trapped = valid & (((snap[:, 0] >= 0) & bounded[snap[:, 0]]) | ((snap[:, 1] >= 0) & bounded[snap[:, 1]]))
        d_plus[~valid | trapped] = np.nan
        d_minus[~valid | trapped] = np.nan
        timings = dict(self.timings, query=time.perf_counter() - t0)
        return BruteForceResult(
            separation=w, valid=valid, trapped=trapped, segment_free=seg_free, rays_free=rays_free, d_plus=d_plus,
            d_minus=d_minus, d_plus_grid=dpg, d_minus_grid=dmg, snap=snap, h=self.grid.h, R=self.grid.R,
            n_nodes=self.grid.n_nodes, timings=timings,
        )


def brute_force(polygons: Polygons, configs: np.ndarray, R: float = 60.0, **options: Any) -> BruteForceResult:
    """Brute-force d⁺ / d⁻ of configurations (M, 2, 2) on the grid h = D/R (see the module docstring).

    ``options``: the keyword arguments of :class:`BruteForce` (margin, offset, plus, minus).
    """
    return BruteForce(polygons, R, **options).query(configs)


def brute_force_with_tolerance(
    polygons: Polygons,
    configs: np.ndarray,
    R: float = 60.0,
    R_coarse: float | None = None,
    *,
    margin: float = 0.3,
    plus: bool = True,
    minus: bool = True,
    holes: Holes = None,
) -> tuple[BruteForceResult, BruteForceResult, np.ndarray, np.ndarray]:
    """Fine and coarse answers plus per-configuration tolerances (tol_plus, tol_minus).

    tol = max(2.5 h_fine, 2 |fine - coarse|), the oracle's rule; the coarse grid (default R * 67/90) uses a
    different origin offset so that the two grids' errors are independent.
    """
    if R_coarse is None:
        R_coarse = R * 67.0 / 90.0
    fine = brute_force(polygons, configs, R, margin=margin, offset=FINE_OFFSET, plus=plus, minus=minus, holes=holes)
    coarse = brute_force(polygons, configs, R_coarse, margin=margin, offset=COARSE_OFFSET, plus=plus,
                         minus=minus, holes=holes)
    with np.errstate(invalid="ignore"):
        tol_plus = np.maximum(2.5 * fine.h, np.nan_to_num(2 * np.abs(fine.d_plus - coarse.d_plus), nan=0.0))
        tol_minus = np.maximum(2.5 * fine.h, np.nan_to_num(2 * np.abs(fine.d_minus - coarse.d_minus), nan=0.0))
    return fine, coarse, tol_plus, tol_minus
