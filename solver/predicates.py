"""Geometric predicates and primitives, the only place in the solver that decides with a tolerance.

Exact orientation: :func:`orient2d` and :func:`orient3d` return a value whose *sign* is exact for any finite
double inputs (barring overflow/underflow, see :mod:`solver.expansion`): a floating-point filter with
Shewchuk's error bound decides almost every call, and an exact expansion sum decides the rest.

Tolerance: ``tol = EPS_REL * scale`` (``scale`` = the object's bounding-box diagonal). Two points closer than
``tol`` are the same point, a vertex within ``tol`` of a ray lies on it, an edge whose extent across a ray is at
most ``tol`` runs along it. Directions are compared through cross products of unit vectors against ``EPS_REL``.

The :class:`EdgeGrid` is a uniform bucket grid over the object's edges (about two cells per edge). It answers
*first entry* ray shooting (the first point where a ray goes into the object's interior; grazing a vertex or
running along an edge does not count) and *strictly inside* point tests. Both are numba kernels that visit the
cells along the ray or the one cell of the point, so a query costs O(edges met), not O(n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from .errors import InvalidObjectError
from .expansion import EPSILON, exact_sum_sign, two_product

__all__ = [
    "EPS_REL",
    "orient2d",
    "orient3d",
    "EdgeGrid",
    "build_edge_grid",
    "first_entry",
    "strictly_inside",
    "on_segment",
    "crosses",
    "point_segment_distance",
    "segment_segment_distance",
    "closest_point_on_segment",
]

EPS_REL = 1e-12

_jit = nb.njit(cache=True, nogil=True, fastmath=False)

# ------------------------------------------------------------------------------------ exact orientation
_CCW_ERR_A = (3.0 + 16.0 * EPSILON) * EPSILON
_O3D_ERR_A = (7.0 + 56.0 * EPSILON) * EPSILON


@_jit
def _orient2d_exact(ax, ay, bx, by, cx, cy) -> float:
    """Exact sign of ax·by − ax·cy − ay·bx + ay·cx + bx·cy − by·cx (the expanded orient2d determinant)."""
    t = np.empty(12)
    t[0], t[1] = two_product(ax, by)
    t[2], t[3] = two_product(-ax, cy)
    t[4], t[5] = two_product(-ay, bx)
    t[6], t[7] = two_product(ay, cx)
    t[8], t[9] = two_product(bx, cy)
    t[10], t[11] = two_product(-by, cx)
    return exact_sum_sign(t)


@_jit
def orient2d(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Orientation of the triangle abc with an exact sign: > 0 when c lies left of the line a→b (abc
    counter-clockwise), < 0 when right, 0 exactly when the three points are collinear.

    The magnitude approximates twice the signed area when the floating-point filter decides (Shewchuk's
    orient2d, error bound A); otherwise the exact stage returns -1.0, 0.0 or 1.0.
    """
    detleft = (ax - cx) * (by - cy)
    detright = (ay - cy) * (bx - cx)
    det = detleft - detright
    if detleft > 0.0:
        if detright <= 0.0:
            return det
        detsum = detleft + detright
    elif detleft < 0.0:
        if detright >= 0.0:
            return det
        detsum = -detleft - detright
    else:
        return det
    errbound = _CCW_ERR_A * detsum
    if det >= errbound or -det >= errbound:
        return det
    return _orient2d_exact(ax, ay, bx, by, cx, cy)


@_jit
def _triple_terms(t, k, s, px, py, pz, qx, qy, qz, rx, ry, rz):
    """Write the 24 exact components of s · det[p; q; r] into t[k:k+24]."""
    for sign, a, b, c in (
        (s, px, qy, rz), (-s, px, qz, ry), (-s, py, qx, rz), (s, py, qz, rx), (s, pz, qx, ry), (-s, pz, qy, rx),
    ):  # fmt: skip
        x, y = two_product(sign * a, b)
        t[k], t[k + 1] = two_product(x, c)
        t[k + 2], t[k + 3] = two_product(y, c)
        k += 4
    return k


@_jit
def _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz) -> float:
    """Exact sign of det[a − d; b − d; c − d] = det[a; b; c] − det[d; b; c] − det[a; d; c] − det[a; b; d]."""
    t = np.empty(96)
    k = _triple_terms(t, 0, 1.0, ax, ay, az, bx, by, bz, cx, cy, cz)
    k = _triple_terms(t, k, -1.0, dx, dy, dz, bx, by, bz, cx, cy, cz)
    k = _triple_terms(t, k, -1.0, ax, ay, az, dx, dy, dz, cx, cy, cz)
    _triple_terms(t, k, -1.0, ax, ay, az, bx, by, bz, dx, dy, dz)
    return exact_sum_sign(t)


@_jit
def orient3d(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz) -> float:
    """Orientation of the tetrahedron abcd with an exact sign (Shewchuk's convention): > 0 when d lies below
    the plane of a, b, c, where "above" is the side from which a, b, c appear counter-clockwise; < 0 above;
    0 exactly when the four points are coplanar. The value is det[a − d; b − d; c − d] when the filter
    decides, else -1.0, 0.0 or 1.0."""
    adx, ady, adz = ax - dx, ay - dy, az - dz
    bdx, bdy, bdz = bx - dx, by - dy, bz - dz
    cdx, cdy, cdz = cx - dx, cy - dy, cz - dz
    bdxcdy, cdxbdy = bdx * cdy, cdx * bdy
    cdxady, adxcdy = cdx * ady, adx * cdy
    adxbdy, bdxady = adx * bdy, bdx * ady
    det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady)
    permanent = (
        (abs(bdxcdy) + abs(cdxbdy)) * abs(adz)
        + (abs(cdxady) + abs(adxcdy)) * abs(bdz)
        + (abs(adxbdy) + abs(bdxady)) * abs(cdz)
    )
    errbound = _O3D_ERR_A * permanent
    if det > errbound or -det > errbound:
        return det
    return _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz)


@_jit
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@_jit
def closest_point_on_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float):
    """The point of segment ab closest to p (clamped to the segment) and its parameter s in [0, 1]."""
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    s = 0.0 if ee == 0.0 else ((px - ax) * ex + (py - ay) * ey) / ee
    s = min(1.0, max(0.0, s))
    return ax + s * ex, ay + s * ey, s


@_jit
def point_segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    cx, cy, _ = closest_point_on_segment(px, py, ax, ay, bx, by)
    return math.hypot(px - cx, py - cy)


@_jit
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """Do the segments ab and cd cross at a point interior to both? Exact."""
    d1 = orient2d(ax, ay, bx, by, cx, cy)
    d2 = orient2d(ax, ay, bx, by, dx, dy)
    d3 = orient2d(cx, cy, dx, dy, ax, ay)
    d4 = orient2d(cx, cy, dx, dy, bx, by)
    return ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 != 0 and d2 != 0 and d3 != 0 and d4 != 0


@_jit
def segment_segment_distance(ax, ay, bx, by, cx, cy, dx, dy) -> float:
    """Euclidean distance between the closed segments ab and cd."""
    if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
        return 0.0
    d = point_segment_distance(ax, ay, cx, cy, dx, dy)
    d = min(d, point_segment_distance(bx, by, cx, cy, dx, dy))
    d = min(d, point_segment_distance(cx, cy, ax, ay, bx, by))
    return min(d, point_segment_distance(dx, dy, ax, ay, bx, by))


@dataclass(frozen=True, eq=False)
class EdgeGrid:
    """Uniform bucket grid of the object's edges (CSR layout), with one reference point per cell whose side of
    the boundary is decided exactly (it never lies on an edge)."""

    vertices: np.ndarray  # (n, 2)
    nxt: np.ndarray  # (n,)
    prv: np.ndarray  # (n,)
    origin: np.ndarray  # (2,)
    h: float
    nx: int
    ny: int
    cell_start: np.ndarray  # (nx*ny + 1,)
    cell_edges: np.ndarray  # edge ids
    ref_points: np.ndarray  # (nx*ny, 2): each cell's reference point, inside the cell and on no edge
    ref_inside: np.ndarray  # (nx*ny,) bool: is the cell's reference point inside the object
    tol: float

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "vertices": self.vertices,
            "nxt": self.nxt,
            "prv": self.prv,
            "origin": self.origin,
            "cell_start": self.cell_start,
            "cell_edges": self.cell_edges,
            "ref_points": self.ref_points,
            "ref_inside": self.ref_inside,
            "params": np.array([self.h, self.nx, self.ny, self.tol], dtype=np.float64),
        }

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> EdgeGrid:
        h, nx, ny, tol = (float(x) for x in a["params"])
        return cls(
            a["vertices"], a["nxt"], a["prv"], a["origin"], h, int(nx), int(ny),
            a["cell_start"], a["cell_edges"], a["ref_points"], a["ref_inside"], tol,
        )  # fmt: skip


#: Candidate reference points of a cell, as fractions of the cell on each axis: the additive recurrence of the
#: plastic number (Roberts' R2 sequence) squeezed into [0.1, 0.9]². The two axes use different fractions, so the
#: candidates do not line up on the 45° diagonals through the grid origin; a candidate that lies on an edge of
#: its cell (decided exactly) is passed over for the next one.
_R2 = 1.324717957244746
_REF_FRACS = np.array(
    [[0.1 + 0.8 * ((0.5 + k / _R2) % 1.0), 0.1 + 0.8 * ((0.5 + k / _R2**2) % 1.0)] for k in range(1, 65)]
)

#: Bucketing pads every cell by this many tolerances, and by at least this many units in the last place of the
#: largest coordinate, so that an edge that meets a cell is listed in it despite rounding of the cell's corners.
GRID_PAD_TOLS = 4.0
GRID_PAD_ULPS = 64.0


def build_edge_grid(vertices: np.ndarray, nxt: np.ndarray, prv: np.ndarray, tol: float, cells_per_edge=2.0):
    """Bucket every edge into the grid cells it meets; choose and classify each cell's reference point."""
    n = len(vertices)
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    nxt = np.asarray(nxt, np.int64)
    lo = V.min(axis=0)
    hi = V.max(axis=0)
    ext = hi - lo
    bpad = max(tol * GRID_PAD_TOLS, GRID_PAD_ULPS * EPSILON * float(np.abs(V).max()))
    pad = max(float(ext.max()) * 1e-6, tol * 16, 4 * bpad)
    lo = lo - pad
    ext = ext + 2 * pad
    target = max(16.0, cells_per_edge * n)
    h = float(math.sqrt(ext[0] * ext[1] / target))
    h = max(h, float(ext.max()) / 4096.0)
    nx = max(1, int(math.ceil(ext[0] / h)))
    ny = max(1, int(math.ceil(ext[1] / h)))
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    _bucket_edges(V, nxt, lo, h, nx, ny, bpad, counts, np.empty(0, np.int64), True)
    cell_start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.cumsum(counts[:-1], out=cell_start[1:])
    cell_edges = np.empty(int(cell_start[-1]), dtype=np.int64)
    fill = cell_start[:-1].copy()
    _bucket_edges(V, nxt, lo, h, nx, ny, bpad, fill, cell_edges, False)
    ref_points = np.empty((nx * ny, 2), dtype=np.float64)
    ref_inside = np.empty(nx * ny, dtype=np.bool_)
    if not _reference_points(V, nxt, lo, h, nx, ny, cell_start, cell_edges, _REF_FRACS, ref_points, ref_inside):
        raise InvalidObjectError(
            f"every candidate reference point of a grid cell lies on an edge ({len(_REF_FRACS)} tried)"
        )
    return EdgeGrid(
        V, nxt, np.asarray(prv, np.int64), np.asarray(lo, np.float64), h, nx, ny, cell_start, cell_edges,
        ref_points, ref_inside, float(tol),
    )  # fmt: skip


@_jit
def on_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> bool:
    """Does p lie on the closed segment ab? Exact."""
    if orient2d(ax, ay, bx, by, px, py) != 0.0:
        return False
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@_jit
def crosses(rx: float, ry: float, px: float, py: float, ax: float, ay: float, bx: float, by: float) -> bool:
    """Does the edge ab cross the segment r→p? Exact; the crossing-number term of a point-in-polygon test.

    Neither r nor p may lie on the closed edge (:func:`on_segment`). A vertex on the line rp counts as lying on
    its negative side (a symbolic perturbation), so the two edges at a vertex are counted consistently and the
    parity of the crossings of r→p with a closed boundary says whether r and p are on the same side.
    """
    oa = orient2d(rx, ry, px, py, ax, ay) > 0.0
    ob = orient2d(rx, ry, px, py, bx, by) > 0.0
    if oa == ob:
        return False
    sr = orient2d(ax, ay, bx, by, rx, ry)
    sp = orient2d(ax, ay, bx, by, px, py)
    return (sr > 0.0 and sp < 0.0) or (sr < 0.0 and sp > 0.0)


@_jit
def _reference_points(V, nxt, lo, h, nx, ny, cell_start, cell_edges, fracs, ref, inside) -> bool:
    """Choose each cell's reference point (the first candidate on no edge of the cell) and decide exactly
    whether it is inside: walk each row of cells from a point left of the object, counting the crossings of
    the segment between consecutive reference points with the edges of the two cells it runs through."""
    mark = np.full(V.shape[0], -1, dtype=np.int64)
    for c in range(nx * ny):
        i = c % nx
        j = c // nx
        found = False
        for f in range(fracs.shape[0]):
            rx = lo[0] + (i + fracs[f, 0]) * h
            ry = lo[1] + (j + fracs[f, 1]) * h
            clear = True
            for k in range(cell_start[c], cell_start[c + 1]):
                e = cell_edges[k]
                if on_segment(rx, ry, V[e, 0], V[e, 1], V[nxt[e], 0], V[nxt[e], 1]):
                    clear = False
                    break
            if clear:
                ref[c, 0] = rx
                ref[c, 1] = ry
                found = True
                break
        if not found:
            return False
    for j in range(ny):
        # lo lies left of every vertex (the grid is padded), so this start point is outside the object
        qx, qy = lo[0], ref[j * nx, 1]
        state = False
        for i in range(nx):
            c = j * nx + i
            rx, ry = ref[c, 0], ref[c, 1]
            for cc in (c - 1, c):
                if cc < j * nx:
                    continue
                for k in range(cell_start[cc], cell_start[cc + 1]):
                    e = cell_edges[k]
                    if mark[e] == c:
                        continue
                    mark[e] = c
                    if crosses(qx, qy, rx, ry, V[e, 0], V[e, 1], V[nxt[e], 0], V[nxt[e], 1]):
                        state = not state
            inside[c] = state
            qx, qy = rx, ry
    return True


@_jit
def _bucket_edges(V, nxt, lo, h, nx, ny, pad, out, cell_edges, counting):
    for e in range(V.shape[0]):
        ax, ay = V[e, 0], V[e, 1]
        bx, by = V[nxt[e], 0], V[nxt[e], 1]
        i0 = max(0, int(math.floor((min(ax, bx) - pad - lo[0]) / h)))
        i1 = min(nx - 1, int(math.floor((max(ax, bx) + pad - lo[0]) / h)))
        j0 = max(0, int(math.floor((min(ay, by) - pad - lo[1]) / h)))
        j1 = min(ny - 1, int(math.floor((max(ay, by) + pad - lo[1]) / h)))
        ex, ey = bx - ax, by - ay
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                # separating axis: the edge's normal against the cell's (padded) corners
                x0 = lo[0] + i * h - pad
                y0 = lo[1] + j * h - pad
                x1 = x0 + h + 2 * pad
                y1 = y0 + h + 2 * pad
                c1 = _cross(ex, ey, x0 - ax, y0 - ay)
                c2 = _cross(ex, ey, x1 - ax, y0 - ay)
                c3 = _cross(ex, ey, x0 - ax, y1 - ay)
                c4 = _cross(ex, ey, x1 - ax, y1 - ay)
                if (c1 > 0 and c2 > 0 and c3 > 0 and c4 > 0) or (c1 < 0 and c2 < 0 and c3 < 0 and c4 < 0):
                    continue
                c = j * nx + i
                if counting:
                    out[c] += 1
                else:
                    cell_edges[out[c]] = e
                    out[c] += 1


@_jit
def _enters_at_vertex(V, nxt, prv, w, dx, dy) -> bool:
    """Does the unit direction d go strictly into the object's interior at vertex w?"""
    ax, ay = V[nxt[w], 0] - V[w, 0], V[nxt[w], 1] - V[w, 1]  # outgoing edge direction
    bx, by = V[prv[w], 0] - V[w, 0], V[prv[w], 1] - V[w, 1]  # back along the incoming edge
    la = math.hypot(ax, ay)
    lb = math.hypot(bx, by)
    ax, ay, bx, by = ax / la, ay / la, bx / lb, by / lb
    # the interior is the CCW cone from a to b
    cad = _cross(ax, ay, dx, dy)
    cdb = _cross(dx, dy, bx, by)
    if _cross(ax, ay, bx, by) > 0:  # convex vertex: cone narrower than pi
        return cad > EPS_REL and cdb > EPS_REL
    # reflex vertex: inside unless d lies in the closed exterior cone from b to a
    return not (cad <= EPS_REL and cdb <= EPS_REL)


@_jit
def _test_cell(V, nxt, prv, cell_edges, s0, s1, ox, oy, dx, dy, tmin, skip, tol, best_t, best_e):
    for k in range(s0, s1):
        e = cell_edges[k]
        ax, ay = V[e, 0], V[e, 1]
        bx, by = V[nxt[e], 0], V[nxt[e], 1]
        ex, ey = bx - ax, by - ay
        denom = _cross(dx, dy, ex, ey)
        if (
            denom < -tol and e != skip and nxt[e] != skip
        ):  # transversal and front-facing: a proper entry through the edge's interior
            t = _cross(ax - ox, ay - oy, ex, ey) / denom
            if t >= tmin and t < best_t:  # (the costlier tests only for a nearer candidate)
                s = _cross(ax - ox, ay - oy, dx, dy) / denom
                le = math.hypot(ex, ey)
                if s * le > tol and (1.0 - s) * le > tol:
                    best_t = t
                    best_e = e
        # the edge's start vertex, if it lies on the ray
        if e != skip:
            rx, ry = ax - ox, ay - oy
            t = rx * dx + ry * dy
            if (
                t >= tmin
                and t < best_t
                and abs(_cross(dx, dy, rx, ry)) <= tol
                and _enters_at_vertex(V, nxt, prv, e, dx, dy)
            ):
                best_t = t
                best_e = e if denom < 0 else prv[e]
    return best_t, best_e


@_jit
def first_entry_kernel(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, ox, oy, dx, dy, tmin, tmax, skip):
    """First entry of the ray o + t d (d a unit vector) into the object, for tmin <= t <= tmax.

    Returns (edge, t); edge -1 when the ray stays clear. ``skip`` is a vertex the ray starts from (its two
    edges are ignored), or -1.
    """
    best_t = math.inf
    best_e = -1
    # clip the ray to the grid box
    x0, y0 = lo[0], lo[1]
    x1, y1 = lo[0] + nx * h, lo[1] + ny * h
    t0, t1 = tmin, tmax
    if dx != 0.0:
        ta, tb = (x0 - ox) / dx, (x1 - ox) / dx
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
    elif ox < x0 or ox > x1:
        return -1, math.inf
    if dy != 0.0:
        ta, tb = (y0 - oy) / dy, (y1 - oy) / dy
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
    elif oy < y0 or oy > y1:
        return -1, math.inf
    if t0 > t1:
        return -1, math.inf
    px, py = ox + t0 * dx, oy + t0 * dy
    i = min(nx - 1, max(0, int(math.floor((px - x0) / h))))
    j = min(ny - 1, max(0, int(math.floor((py - y0) / h))))
    step_i = 1 if dx > 0 else -1
    step_j = 1 if dy > 0 else -1
    if dx != 0.0:
        nxt_x = x0 + (i + (1 if dx > 0 else 0)) * h
        tmx = (nxt_x - ox) / dx
        tdx = h / abs(dx)
    else:
        tmx = math.inf
        tdx = math.inf
    if dy != 0.0:
        nxt_y = y0 + (j + (1 if dy > 0 else 0)) * h
        tmy = (nxt_y - oy) / dy
        tdy = h / abs(dy)
    else:
        tmy = math.inf
        tdy = math.inf
    while True:
        c = j * nx + i
        best_t, best_e = _test_cell(
            V, nxt, prv, cell_edges, cell_start[c], cell_start[c + 1], ox, oy, dx, dy, tmin, skip, tol, best_t, best_e
        )
        t_exit = min(tmx, tmy)
        if best_t <= t_exit + tol or t_exit > t1:
            break
        if tmx < tmy:
            i += step_i
            tmx += tdx
            if i < 0 or i >= nx:
                break
        else:
            j += step_j
            tmy += tdy
            if j < 0 or j >= ny:
                break
    if best_t > tmax:
        return -1, math.inf
    return best_e, best_t


@nb.njit(cache=True, parallel=True)
def _first_entry_many(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, O, D, tmin, tmax, skip, out_e, out_t):
    for k in nb.prange(O.shape[0]):
        e, t = first_entry_kernel(
            V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol,
            O[k, 0], O[k, 1], D[k, 0], D[k, 1], tmin[k], tmax[k], skip[k],
        )  # fmt: skip
        out_e[k] = e
        out_t[k] = t


def first_entry(
    grid: EdgeGrid,
    origins: np.ndarray,
    directions: np.ndarray,
    tmax: np.ndarray | float = math.inf,
    tmin: np.ndarray | float | None = None,
    skip: np.ndarray | int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized first entry: for rays o + t d (d is normalized here), the edge entered first and its t.

    ``t`` is in length units. ``tmin`` defaults to ``-tol`` (an origin on the boundary pointing inward enters at
    t = 0). Rays that stay clear within ``tmax`` get edge -1 and t = inf.
    """
    O = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
    D = np.ascontiguousarray(directions, dtype=np.float64).reshape(-1, 2)
    m = len(O)
    norm = np.hypot(D[:, 0], D[:, 1])
    norm[norm == 0] = 1.0
    D = D / norm[:, None]
    tmax_a = np.broadcast_to(np.asarray(tmax, dtype=np.float64), (m,)).copy()
    tmin_a = np.broadcast_to(np.asarray(-grid.tol if tmin is None else tmin, dtype=np.float64), (m,)).copy()
    skip_a = np.broadcast_to(np.asarray(skip, dtype=np.int64), (m,)).copy()
    out_e = np.empty(m, dtype=np.int64)
    out_t = np.empty(m, dtype=np.float64)
    _first_entry_many(
        grid.vertices, grid.nxt, grid.prv, grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start,
        grid.cell_edges, grid.tol, O, D, tmin_a, tmax_a, skip_a, out_e, out_t,
    )  # fmt: skip
    return out_e, out_t


@_jit
def strictly_inside_kernel(V, nxt, lo, h, nx, ny, cell_start, cell_edges, ref, ref_inside, tol, px, py) -> bool:
    """Is p strictly inside the object (farther than tol from its boundary)? The side is decided exactly: the
    parity of the crossings of the segment from the cell's reference point to p (:func:`crosses`)."""
    i = int(math.floor((px - lo[0]) / h))
    j = int(math.floor((py - lo[1]) / h))
    if i < 0 or j < 0 or i >= nx or j >= ny:
        return False
    c = j * nx + i
    rx, ry = ref[c, 0], ref[c, 1]
    inside = ref_inside[c]
    for k in range(cell_start[c], cell_start[c + 1]):
        e = cell_edges[k]
        ax, ay = V[e, 0], V[e, 1]
        bx, by = V[nxt[e], 0], V[nxt[e], 1]
        if on_segment(px, py, ax, ay, bx, by) or point_segment_distance(px, py, ax, ay, bx, by) <= tol:
            return False  # on the boundary, or within the tolerance of it: a finger there is free
        if crosses(rx, ry, px, py, ax, ay, bx, by):
            inside = not inside
    return inside


@nb.njit(cache=True, parallel=True)
def _inside_many(V, nxt, lo, h, nx, ny, cell_start, cell_edges, ref, ref_inside, tol, P, out):
    for k in nb.prange(P.shape[0]):
        out[k] = strictly_inside_kernel(
            V, nxt, lo, h, nx, ny, cell_start, cell_edges, ref, ref_inside, tol, P[k, 0], P[k, 1]
        )


def strictly_inside(grid: EdgeGrid, points: np.ndarray) -> np.ndarray:
    """Vectorized: which points lie strictly inside the object (a finger there is in collision)."""
    P = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.empty(len(P), dtype=np.bool_)
    _inside_many(
        grid.vertices, grid.nxt, grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start, grid.cell_edges,
        grid.ref_points, grid.ref_inside, grid.tol, P, out,
    )  # fmt: skip
    return out
