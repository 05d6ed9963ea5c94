"""A partition of the whole plane outside the object into convex cells (thesis VII.1).

The free space inside a square frame around the object is triangulated (constrained Delaunay, Shewchuk's
Triangle) and the triangles are merged by Hertel–Mehlhorn (drop every diagonal whose removal keeps both
merged cells convex; at most four times the optimal number of cells). The unbounded rest of the plane is
covered exactly by four convex wedges, one beyond each side of the frame, bounded by the rays that continue
the frame's diagonals. Every cell is described by its boundary *elements*: segments, and for wedges rays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import shapely
import triangle

from .errors import CagingError
from .geometry import CagingObject
from .predicates import orient2d
from .propagate import _find

__all__ = ["ConvexPartition", "partition_free_space", "SEGMENT", "RAY"]

SEGMENT = 0
RAY = 1
#: frame half-size = half the object's larger extent plus this fraction of its diagonal
FRAME_MARGIN = 0.25


@dataclass(frozen=True, eq=False)
class ConvexPartition:
    """Convex cells covering the plane outside the object.

    Cells ``0 .. n_cells-5`` lie inside the frame, the last four are the wedges beyond the frame's bottom,
    right, top and left sides. ``elements`` rows are ``(px, py, qx, qy, kind)``: a segment p→q, or a ray from p
    with unit direction q. ``cell_start`` indexes each cell's boundary elements (CCW). ``boundaries`` are the
    shared boundaries of adjacent cells as element rows, with the two cells in ``boundary_cells``.
    """

    center: np.ndarray  # (2,)
    half: float
    points: np.ndarray  # triangulation vertices (m, 2); frame corners first
    triangles: np.ndarray  # free triangles (T, 3), CCW
    triangle_cell: np.ndarray  # (T,)
    elements: np.ndarray  # (E, 5)
    cell_start: np.ndarray  # (n_cells + 1,)
    boundaries: np.ndarray  # (B, 5)
    boundary_cells: np.ndarray  # (B, 2)

    @property
    def n_cells(self) -> int:
        return int(len(self.cell_start) - 1)

    def cell_polygon(self, c: int, far: float | None = None) -> np.ndarray:
        """Vertices (CCW) of cell ``c``; wedges are cut off at distance ``far`` (default 4 frame half-sizes)."""
        el = self.elements[self.cell_start[c] : self.cell_start[c + 1]]
        if c < self.n_cells - 4:
            return el[:, :2].copy()
        far = 4 * self.half if far is None else far
        (o1, d1), (o2, d2) = (el[0, :2], el[0, 2:4]), (el[2, :2], el[2, 2:4])
        return np.array([o2 + far * d2, o2, o1, o1 + far * d1])


def partition_free_space(obj: CagingObject) -> ConvexPartition:
    """Triangulate the free space inside a frame, merge by Hertel–Mehlhorn, add the four wedges."""
    x0, y0, x1, y1 = obj.bounds
    center = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = 0.5 * max(x1 - x0, y1 - y0) + FRAME_MARGIN * obj.scale
    corners = center + half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    V = np.concatenate([corners, obj.vertices])
    seg_obj = np.stack([np.arange(obj.n_vertices), obj.nxt], axis=1) + 4
    seg_frame = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    holes = np.array([shapely.Polygon(p).point_on_surface().coords[0] for p in obj.polygons])
    pslg = {"vertices": V, "segments": np.concatenate([seg_frame, seg_obj]), "holes": holes}
    try:
        out = triangle.triangulate(pslg, "pQn")
    except RuntimeError as exc:  # Triangle's own failure: the solver raises only its own types
        raise CagingError(f"triangulating the free space failed: {exc}") from None
    P = np.asarray(out["vertices"], dtype=np.float64)
    T = np.asarray(out["triangles"], dtype=np.int64)
    N = np.asarray(out["neighbors"], dtype=np.int64)
    if len(T) == 0:
        raise CagingError("triangulating the free space failed")
    face, nxt, prv, twin, alive = _hertel_mehlhorn(P, T, N)
    return _cells(P, T, center, half, face, nxt, prv, twin, alive)


def _hertel_mehlhorn(P: np.ndarray, T: np.ndarray, N: np.ndarray):
    """Half-edge structure of the triangles with every removable diagonal removed."""
    nt = len(T)
    h = np.arange(3 * nt)
    tri, k = h // 3, h % 3
    nxt = 3 * tri + (k + 1) % 3
    prv = 3 * tri + (k + 2) % 3
    org = T[tri, k]
    dst = T[tri, (k + 1) % 3]
    nb_t = N[tri, (k + 2) % 3]  # Triangle: neighbour i is opposite vertex i
    twin = np.full(3 * nt, -1, dtype=np.int64)
    has = nb_t >= 0
    # the twin in the neighbour runs dst -> org
    cand = 3 * nb_t[has][:, None] + np.arange(3)[None, :]
    match = (T[nb_t[has]] == dst[has][:, None]) & (T[nb_t[has]][:, [1, 2, 0]] == org[has][:, None])
    twin[has] = cand[np.arange(len(cand)), np.argmax(match, axis=1)]
    face = np.arange(nt, dtype=np.int64)
    alive = np.ones(3 * nt, dtype=np.bool_)
    _hm_merge(P, org, dst, nxt, prv, twin, face, alive)
    return face, nxt, prv, twin, alive


@nb.njit(cache=True)
def _hm_merge(P, org, dst, nxt, prv, twin, face, alive):
    for h in range(len(org)):
        t = twin[h]
        if t < h or not alive[h]:
            continue
        a = org[h]
        b = dst[h]
        pa = org[prv[h]]
        na = dst[nxt[t]]
        pb = org[prv[t]]
        nb_ = dst[nxt[h]]
        if orient2d(P[pa, 0], P[pa, 1], P[a, 0], P[a, 1], P[na, 0], P[na, 1]) < 0:
            continue
        if orient2d(P[pb, 0], P[pb, 1], P[b, 0], P[b, 1], P[nb_, 0], P[nb_, 1]) < 0:
            continue
        ph, nh, pt, ntw = prv[h], nxt[h], prv[t], nxt[t]
        nxt[ph] = ntw
        prv[ntw] = ph
        nxt[pt] = nh
        prv[nh] = pt
        alive[h] = False
        alive[t] = False
        fa = _find(face, h // 3)
        fb = _find(face, t // 3)
        face[max(fa, fb)] = min(fa, fb)


def _cells(P, T, center, half, face, nxt, prv, twin, alive) -> ConvexPartition:
    nt = len(T)
    roots = np.array([_find(face, f) for f in range(nt)], dtype=np.int64)
    uniq, triangle_cell = np.unique(roots, return_inverse=True)
    n_in = len(uniq)
    he_cell = triangle_cell[np.arange(3 * nt) // 3]
    org = T[np.arange(3 * nt) // 3, np.arange(3 * nt) % 3]
    dst = T[np.arange(3 * nt) // 3, (np.arange(3 * nt) % 3 + 1) % 3]
    # walk each cell's boundary once, starting from its lowest live half-edge
    start = np.full(n_in, -1, dtype=np.int64)
    live = np.flatnonzero(alive)
    for h in live[::-1]:
        start[he_cell[h]] = h
    elements: list[list[float]] = []
    cell_start = [0]
    for c in range(n_in):
        h = start[c]
        first = h
        while True:
            a, b = org[h], dst[h]
            elements.append([P[a, 0], P[a, 1], P[b, 0], P[b, 1], SEGMENT])
            h = nxt[h]
            if h == first:
                break
        cell_start.append(len(elements))
    corners = P[:4]
    dirs = (corners - center) / np.linalg.norm(corners - center, axis=1)[:, None]
    for k in range(4):
        k1 = (k + 1) % 4
        elements.append([*corners[k], *dirs[k], RAY])
        elements.append([*corners[k], *corners[k1], SEGMENT])
        elements.append([*corners[k1], *dirs[k1], RAY])
        cell_start.append(len(elements))
    bnd: list[list[float]] = []
    bcells: list[tuple[int, int]] = []
    for h in live:
        t = twin[h]
        if t > h:
            a, b = org[h], dst[h]
            bnd.append([P[a, 0], P[a, 1], P[b, 0], P[b, 1], SEGMENT])
            bcells.append((int(he_cell[h]), int(he_cell[t])))
        elif t < 0 and org[h] < 4 and dst[h] < 4:  # a frame side: the cell inside against its wedge
            a, b = org[h], dst[h]
            k = int(a) if (a + 1) % 4 == b else int(b)
            bnd.append([P[a, 0], P[a, 1], P[b, 0], P[b, 1], SEGMENT])
            bcells.append((int(he_cell[h]), n_in + k))
    for k in range(4):
        bnd.append([*corners[k], *dirs[k], RAY])
        bcells.append((n_in + (k - 1) % 4, n_in + k))
    if not math.isfinite(half):
        raise CagingError("the frame around the object is not finite")
    return ConvexPartition(
        center=center,
        half=float(half),
        points=P,
        triangles=T,
        triangle_cell=triangle_cell.astype(np.int64),
        elements=np.array(elements, dtype=np.float64),
        cell_start=np.array(cell_start, dtype=np.int64),
        boundaries=np.array(bnd, dtype=np.float64),
        boundary_cells=np.array(bcells, dtype=np.int64),
    )
