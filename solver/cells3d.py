"""A partition of all of ℝ³ outside a mesh into convex cells (the 3D form of thesis VII.1, sketched in VII.2).

1. **Constrained tetrahedralisation.** A cube around the mesh (half-size: half the mesh's larger extent plus
   ``BOX_MARGIN`` × its diagonal) and the mesh's faces form a piecewise linear complex, tetrahedralised by TetGen
   (the ``tetgen`` package, switches ``pYMzQ``: no Steiner point on any input face or on the cube, coplanar input
   faces not merged). The output is checked, exactly with ``orient3d``: the input vertices are kept bit for bit,
   every tetrahedron has non-zero volume, every interior face is shared by two tetrahedra, every mesh face is
   an interior face and the faces on the outside of the complex lie on the cube. Tetrahedra reached from the cube
   without crossing a mesh face are the free space; the mesh face's free tetrahedron must lie on its outer side.
   Together these make the free tetrahedra an exact partition of the closed cube minus the open object.
2. **Convex merge** (a 3D Hertel–Mehlhorn): shared faces are visited largest first, and two cells are merged when
   their union is convex — decided exactly: every vertex of each lies on the inner side (or on the plane) of every
   boundary face of the other except the faces they share. A cell is not grown beyond ``MAX_CELL_FACES``
   boundary triangles (cost of the later distance computations).
3. **Unbounded cells.** Six convex cells cover the outside of the cube exactly: the cone from the cube's centre
   over each face, beyond that face (intersections of five half-spaces: the face's plane and the four planes
   through the centre and the face's edges). For distances they are truncated at ``FRUSTUM_SCALE`` times the
   cube about its centre, which changes no distance the solver uses (see :data:`FRUSTUM_SCALE`).

Point location is exact: a point outside the closed cube is in the first cone (in face order −x, +x, −y, +y,
−z, +z) that contains it; a point in the closed cube is in the first free tetrahedron (by index, through a bucket
grid) that contains it, and a point in none is strictly inside the object. Points on a shared face go to the
first container, deterministically; d⁺ = max(w, δ) holds on each closed piece, so either answer is right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .errors import CagingError, MissingDependencyError
from .mesh import Mesh
from .predicates3d import o3

__all__ = ["CellComplex", "build_cells", "BOX_MARGIN", "MAX_CELL_FACES", "FRUSTUM_SCALE", "N_OUTER"]

BOX_MARGIN = 0.25
MAX_CELL_FACES = 48
#: The unbounded cones are cut at this multiple of the cube (about its centre) for distance computations. Any
#: two of the cones' parts are closest with one point on the cube (scale both points towards the centre), the
#: other within √3 cube half-sizes of the centre; a point in the cube and a cone are closest within
#: 3√3 ≈ 5.2 half-sizes of the centre: 6 keeps every least distance between cells and shared faces unchanged.
FRUSTUM_SCALE = 6.0
N_OUTER = 6
#: Bucket grid of the point locator: about this many grid cells per free tetrahedron.
LOCATOR_CELLS_PER_TET = 32.0

# cube corners: index bit 0 -> x, bit 1 -> y, bit 2 -> z (0 low, 1 high)
# faces in order -x, +x, -y, +y, -z, +z, each CCW seen from outside
_CUBE_FACES = np.array(
    [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]], dtype=np.int64
)


@dataclass(frozen=True, eq=False)
class CellComplex:
    """Convex cells covering ℝ³ minus the open object, their shared faces, and an exact point locator.

    Cells ``0 .. n_cells-7`` are unions of free tetrahedra; the last six are the cones beyond the cube's faces.
    Geometry for distances is in CSR form: cell ``c`` has vertices ``cell_xyz[cell_vptr[c]:cell_vptr[c+1]]``,
    boundary triangles ``cell_tri[cell_tptr[c]:cell_tptr[c+1]]`` and edges ``cell_edge[...]`` (indices local to
    the cell's vertices); interface ``s`` (the common face of cells ``if_cells[s]``) likewise in ``if_*``.
    ``adj_ptr / adj_if / adj_nb``: for each cell, its interfaces and the cell across each.
    """

    center: np.ndarray
    half: float
    points: np.ndarray  # (P, 3): mesh vertices, then the 8 cube corners, then Steiner points
    tets: np.ndarray  # (T, 4) all tetrahedra of the cube, orient3d > 0
    tet_cell: np.ndarray  # (T,) the cell of each free tetrahedron, -1 inside the object
    cell_vptr: np.ndarray
    cell_xyz: np.ndarray
    cell_tptr: np.ndarray
    cell_tri: np.ndarray
    cell_eptr: np.ndarray
    cell_edge: np.ndarray
    cell_object_faces: np.ndarray  # (r,) number of mesh faces on each cell's boundary
    if_cells: np.ndarray
    if_vptr: np.ndarray
    if_xyz: np.ndarray
    if_tptr: np.ndarray
    if_tri: np.ndarray
    if_eptr: np.ndarray
    if_edge: np.ndarray
    adj_ptr: np.ndarray
    adj_if: np.ndarray
    adj_nb: np.ndarray
    loc_origin: np.ndarray  # (3,)
    loc_params: np.ndarray  # (h, n)
    loc_start: np.ndarray
    loc_tets: np.ndarray
    n_tets_total: int = 0

    @property
    def n_cells(self) -> int:
        return int(len(self.cell_vptr) - 1)

    @property
    def n_inner(self) -> int:
        return self.n_cells - N_OUTER

    @property
    def n_interfaces(self) -> int:
        return int(len(self.if_cells))

    @property
    def corners(self) -> np.ndarray:
        return _corners(self.center, self.half)

    def cell_vertices(self, c: int) -> np.ndarray:
        return self.cell_xyz[self.cell_vptr[c] : self.cell_vptr[c + 1]]

    def cell_triangles(self, c: int) -> np.ndarray:
        return self.cell_tri[self.cell_tptr[c] : self.cell_tptr[c + 1]]

    def outer_cell_vertices(self, k: int, scale: float) -> np.ndarray:
        """The cone beyond cube face k cut at ``scale`` times the cube (for pictures of far regions)."""
        q = self.corners[_CUBE_FACES[k]]
        return np.concatenate([q, self.center + scale * (q - self.center)])

    def locate(self, P: np.ndarray) -> np.ndarray:
        """The cell of each point (N, 3), or -1 for a point strictly inside the object (exact)."""
        P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(P), dtype=np.int64)
        _locate_many(
            self.points, self.tets, self.tet_cell, self.loc_origin, self.loc_params, self.loc_start,
            self.loc_tets, self.corners, self.center, self.n_inner, P, out,
        )  # fmt: skip
        return out

    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        out = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            out[prefix + name] = np.asarray(v) if isinstance(v, np.ndarray) else np.array([v], dtype=np.float64)
        return out

    @classmethod
    def from_arrays(cls, prefix: str, a: dict[str, np.ndarray]) -> CellComplex:
        kw: dict[str, Any] = {}
        for name in cls.__dataclass_fields__:
            v = a[prefix + name]
            if name == "half":
                kw[name] = float(v[0])
            elif name == "n_tets_total":
                kw[name] = int(v[0])
            else:
                kw[name] = v
        return cls(**kw)


def _corners(center: np.ndarray, half: float) -> np.ndarray:
    lo = center - half
    hi = center + half
    return np.array([[(hi if (k >> a) & 1 else lo)[a] for a in range(3)] for k in range(8)], dtype=np.float64)


def _tetgen():
    try:
        import tetgen
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise MissingDependencyError(
            "tetgen", "3d", "the convex cells of a 3D mesh (constrained tetrahedralisation)"
        ) from None
    return tetgen


def build_cells(mesh: Mesh, max_cell_faces: int = MAX_CELL_FACES) -> tuple[CellComplex, dict[str, float]]:
    """Tetrahedralise, merge into convex cells, add the six cones; returns the complex and stage timings."""
    import time

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    lo, hi = mesh.bounds
    center = (lo + hi) / 2
    half = float(0.5 * np.max(hi - lo) + BOX_MARGIN * mesh.scale)
    corners = _corners(center, half)
    n = mesh.n_vertices
    P_in = np.concatenate([mesh.vertices, corners])
    cube_tris = np.concatenate([_CUBE_FACES[:, [0, 1, 2]], _CUBE_FACES[:, [0, 2, 3]]]) + n
    F_in = np.concatenate([mesh.faces, cube_tris]).astype(np.int32)
    tg = _tetgen().TetGen(P_in, F_in)
    try:  # -pYMzQ: a PLC, no Steiner points on input faces, coplanar faces kept apart, zero-based, quiet
        nodes, elem = tg.tetrahedralize(
            plc=True, nobisect=True, nomergefacet=True, quality=False, zeroindex=True, quiet=True
        )[:2]
    except Exception as exc:  # TetGen reports failures as RuntimeError
        raise CagingError(f"the constrained tetrahedralisation failed: {exc}") from None
    P = np.ascontiguousarray(nodes, dtype=np.float64)
    T = np.ascontiguousarray(elem, dtype=np.int64)
    if len(P) < len(P_in) or not np.array_equal(P[: len(P_in)], P_in):
        raise CagingError("the tetrahedralisation moved or dropped input vertices")
    timings["tetrahedralize"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    T = _orient_positive(P, T)
    faces, opp, twin = _tet_faces(T)
    free = _classify(P, T, faces, opp, twin, mesh, n, center, half)
    timings["classify"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cell_of_tet = _merge(P, T, faces, twin, free, max_cell_faces)
    timings["merge"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cx = _assemble(P, T, faces, twin, free, cell_of_tet, mesh, center, half, len(T))
    timings["cells"] = time.perf_counter() - t0
    return cx, timings


@nb.njit(cache=True)
def _orient_kernel(P, T):
    bad = -1
    for t in range(T.shape[0]):
        s = o3(P[T[t, 0]], P[T[t, 1]], P[T[t, 2]], P[T[t, 3]])
        if s == 0:
            bad = t
            break
        if s < 0:
            T[t, 0], T[t, 1] = T[t, 1], T[t, 0]
    return bad


def _orient_positive(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Every tetrahedron (a, b, c, d) with orient3d(a, b, c, d) > 0 (d below abc: abc faces outward)."""
    T = T.copy()
    bad = _orient_kernel(P, T)
    if bad >= 0:
        raise CagingError(f"the tetrahedralisation has a flat tetrahedron ({bad})")
    return T


# local faces of a positive tetrahedron (a, b, c, d), each CCW seen from outside, opposite vertex last
_LOCAL = np.array([[0, 1, 2, 3], [0, 3, 1, 2], [1, 3, 2, 0], [0, 2, 3, 1]], dtype=np.int64)


def _tet_faces(T: np.ndarray):
    """Outward faces (4T, 3), their opposite vertices, and each face's twin in the neighbouring tet (-1: none)."""
    faces = T[:, _LOCAL[:, :3]].reshape(-1, 3)
    opp = T[:, _LOCAL[:, 3]].reshape(-1)
    key = np.sort(faces, axis=1)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    ks = key[order]
    same = np.all(ks[1:] == ks[:-1], axis=1)
    twin = np.full(len(faces), -1, dtype=np.int64)
    i = np.flatnonzero(same)
    if len(i) and np.any(np.diff(i) == 1):
        raise CagingError("the tetrahedralisation has a face shared by more than two tetrahedra")
    twin[order[i]] = order[i + 1]
    twin[order[i + 1]] = order[i]
    return faces, opp, twin


def _classify(P, T, faces, opp, twin, mesh: Mesh, n: int, center, half) -> np.ndarray:
    """Free tetrahedra: reached from the cube's boundary without crossing a mesh face (checked exactly)."""
    key = np.sort(faces, axis=1)
    mkey = np.sort(mesh.faces, axis=1)
    big = np.int64(len(P))
    fk = (key[:, 0] * big + key[:, 1]) * big + key[:, 2]
    mk = (mkey[:, 0] * big + mkey[:, 1]) * big + mkey[:, 2]
    is_obj = np.isin(fk, mk)
    # faces without a twin must lie on the cube
    outer = np.flatnonzero(twin < 0)
    lo, hi = center - half, center + half
    Pf = P[faces[outer]]  # (k, 3, 3)
    on = np.zeros(len(outer), dtype=bool)
    for a in range(3):
        on |= np.all(Pf[:, :, a] == lo[a], axis=1) | np.all(Pf[:, :, a] == hi[a], axis=1)
    if not on.all() or is_obj[outer].any():
        raise CagingError("the tetrahedralisation's outer faces do not lie on the bounding cube")
    # every mesh face must be an interior face of the complex
    obj_faces = np.flatnonzero(is_obj)
    if len(obj_faces) != 2 * mesh.n_faces:
        raise CagingError("the tetrahedralisation did not keep every mesh face")
    nt = len(T)
    free = np.zeros(nt, dtype=bool)
    _flood(twin, is_obj, outer // 4, free)
    # the free tetrahedron of every mesh face lies on its outer side (faces are CCW seen from outside)
    fi = obj_faces[free[obj_faces // 4]]
    if len(fi) != mesh.n_faces:
        raise CagingError("a mesh face has free space on both sides or on neither (inconsistent complex)")
    mf = mesh.faces
    pos = np.searchsorted(mk[np.argsort(mk)], fk[fi])
    which = np.argsort(mk)[pos]
    if _any_inner_side(P, mf[which], opp[fi]):
        raise CagingError("free space lies on the inner side of a mesh face (inconsistent orientation)")
    return free


@nb.njit(cache=True)
def _flood(twin, is_obj, seeds, free):
    stack = np.empty(free.shape[0] + seeds.shape[0], dtype=np.int64)
    top = 0
    for s in seeds:
        if not free[s]:
            free[s] = True
            stack[top] = s
            top += 1
    while top > 0:
        top -= 1
        t = stack[top]
        for k in range(4):
            f = 4 * t + k
            g = twin[f]
            if g < 0 or is_obj[f]:
                continue
            u = g // 4
            if not free[u]:
                free[u] = True
                stack[top] = u
                top += 1


@nb.njit(cache=True)
def _any_inner_side(P, tri, w):
    for k in range(tri.shape[0]):  # noqa: SIM110 (numba)
        if o3(P[tri[k, 0]], P[tri[k, 1]], P[tri[k, 2]], P[w[k]]) >= 0:
            return True
    return False


@nb.njit(cache=True)
def _convex_union(P, fa, va, fb, vb) -> bool:
    """Every vertex of B on the inner side of (or on) every face of A in ``fa`` and vice versa (exact)."""
    for k in range(fa.shape[0]):
        a, b, c = P[fa[k, 0]], P[fa[k, 1]], P[fa[k, 2]]
        for v in vb:
            if o3(a, b, c, P[v]) < 0:
                return False
    for k in range(fb.shape[0]):
        a, b, c = P[fb[k, 0]], P[fb[k, 1]], P[fb[k, 2]]
        for v in va:
            if o3(a, b, c, P[v]) < 0:
                return False
    return True


def _merge(P, T, faces, twin, free, max_cell_faces: int) -> np.ndarray:
    """Greedy convex merge of free tetrahedra across shared faces, largest face first."""
    nt = len(T)
    parent = np.arange(nt)
    bfaces: dict[int, set[int]] = {}
    verts: dict[int, set[int]] = {}
    for t in np.flatnonzero(free).tolist():
        bfaces[t] = {4 * t, 4 * t + 1, 4 * t + 2, 4 * t + 3}
        verts[t] = set(T[t].tolist())
    cand = np.flatnonzero((twin >= 0) & (np.arange(len(faces)) < twin))
    cand = cand[free[cand // 4] & free[twin[cand] // 4]]
    A = P[faces[cand]]
    area = np.linalg.norm(np.cross(A[:, 1] - A[:, 0], A[:, 2] - A[:, 0]), axis=1)
    cand = cand[np.argsort(-area, kind="stable")]

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return int(x)

    for f in cand.tolist():
        ca, cb = find(f // 4), find(int(twin[f]) // 4)
        if ca == cb:
            continue
        fa_set, fb_set = bfaces[ca], bfaces[cb]
        shared_a = {h for h in fa_set if twin[h] >= 0 and twin[h] in fb_set}
        shared_b = {int(twin[h]) for h in shared_a}
        if len(fa_set) + len(fb_set) - 2 * len(shared_a) > max_cell_faces:
            continue
        fa = faces[np.fromiter(fa_set - shared_a, dtype=np.int64)]
        fb = faces[np.fromiter(fb_set - shared_b, dtype=np.int64)]
        va = np.fromiter(verts[ca], dtype=np.int64)
        vb = np.fromiter(verts[cb], dtype=np.int64)
        if not _convex_union(P, fa, va, fb, vb):
            continue
        keep, gone = min(ca, cb), max(ca, cb)
        parent[gone] = keep
        bfaces[keep] = (fa_set - shared_a) | (fb_set - shared_b)
        verts[keep] = verts[ca] | verts[cb]
        del bfaces[gone], verts[gone]
    roots = np.array([find(t) for t in range(nt)])
    return roots


def _local(P: np.ndarray, tri_global: np.ndarray):
    """Vertices, local triangles and local edges of a set of triangles given by global vertex indices."""
    g, inv = np.unique(tri_global.ravel(), return_inverse=True)
    tri = inv.reshape(-1, 3)
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return P[g], tri, e


class _CSR:
    def __init__(self) -> None:
        self.xyz: list[np.ndarray] = []
        self.tri: list[np.ndarray] = []
        self.edge: list[np.ndarray] = []

    def add(self, xyz, tri, edge) -> None:
        self.xyz.append(xyz)
        self.tri.append(tri)
        self.edge.append(edge)

    def arrays(self):
        def pack(parts, width, dtype):
            ptr = np.zeros(len(parts) + 1, dtype=np.int64)
            np.cumsum([len(p) for p in parts], out=ptr[1:])
            data = np.concatenate(parts).astype(dtype) if parts else np.zeros((0, width), dtype)
            return ptr, np.ascontiguousarray(data.reshape(-1, width))

        vptr, xyz = pack(self.xyz, 3, np.float64)
        tptr, tri = pack(self.tri, 3, np.int64)
        eptr, edge = pack(self.edge, 2, np.int64)
        return vptr, xyz, tptr, tri, eptr, edge


def _assemble(P, T, faces, twin, free, root, mesh: Mesh, center, half, n_total: int) -> CellComplex:
    free_t = np.flatnonzero(free)
    uniq, tet_cell = np.unique(root[free_t], return_inverse=True)
    r_in = len(uniq)
    cell_of = np.full(len(T), -1, dtype=np.int64)
    cell_of[free_t] = tet_cell
    corners = _corners(center, half)
    # boundary faces of every inner cell, and the interfaces between cells
    fid = (4 * free_t[:, None] + np.arange(4)[None, :]).ravel()
    c1 = cell_of[fid // 4]
    tw = twin[fid]
    c2 = np.where(tw >= 0, cell_of[np.maximum(tw, 0) // 4], -2)
    boundary = c1 != c2
    fid, c1, c2 = fid[boundary], c1[boundary], c2[boundary]
    # faces on the cube: their cone by the face's axis and side
    on_cube = c2 == -2
    if on_cube.any():
        Pf = P[faces[fid[on_cube]]]
        k = np.full(len(Pf), -1, dtype=np.int64)
        lo, hi = center - half, center + half
        for a in range(3):
            k = np.where(np.all(Pf[:, :, a] == lo[a], axis=1), 2 * a, k)
            k = np.where(np.all(Pf[:, :, a] == hi[a], axis=1), 2 * a + 1, k)
        c2 = c2.copy()
        c2[on_cube] = r_in + k
    obj_face = c2 == -1  # across a mesh face: the object
    cells = _CSR()
    n_obj = np.zeros(r_in + N_OUTER, dtype=np.int64)
    order = np.argsort(c1, kind="stable")
    fid_s, c1_s = fid[order], c1[order]
    starts = np.searchsorted(c1_s, np.arange(r_in + 1))
    np.add.at(n_obj, c1[obj_face], 1)
    for c in range(r_in):
        tri_g = faces[fid_s[starts[c] : starts[c + 1]]]
        cells.add(*_local(P, tri_g))
    cone_tris = []
    for face in range(N_OUTER):
        q = corners[_CUBE_FACES[face]]
        xyz = np.concatenate([q, center + FRUSTUM_SCALE * (q - center)])
        # 8 vertices: inner square 0..3, outer square 4..7; triangles (orientation irrelevant for distances)
        tri = np.array(
            [[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]] + [[i, (i + 1) % 4, 4 + (i + 1) % 4] for i in range(4)]
            + [[i, 4 + (i + 1) % 4, 4 + i] for i in range(4)],
            dtype=np.int64,
        )
        e = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
        cells.add(xyz, tri, e)
        cone_tris.append(tri)
    # interfaces: inner-inner and inner-cone (grouped by cell pair), cone-cone (12 cube edges)
    inter = ~obj_face & (c1 < c2)
    pa, pb, pf = c1[inter], c2[inter], fid[inter]
    order = np.lexsort((pb, pa))
    pa, pb, pf = pa[order], pb[order], pf[order]
    grp = np.flatnonzero(np.r_[True, (pa[1:] != pa[:-1]) | (pb[1:] != pb[:-1])])
    bounds = np.r_[grp, len(pa)]
    ifs = _CSR()
    if_cells = []
    for g in range(len(grp)):
        s, e_ = bounds[g], bounds[g + 1]
        ifs.add(*_local(P, faces[pf[s:e_]]))
        if_cells.append((int(pa[s]), int(pb[s])))
    # cone-cone: each cube edge is shared by two faces of the cube
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for kk in range(N_OUTER):
        f = _CUBE_FACES[kk]
        for i in range(4):
            ea, eb = int(f[i]), int(f[(i + 1) % 4])
            edge_faces.setdefault((min(ea, eb), max(ea, eb)), []).append(kk)
    for (ea, eb), ks in sorted(edge_faces.items()):
        qa, qb = corners[ea], corners[eb]
        xyz = np.array([qa, qb, center + FRUSTUM_SCALE * (qb - center), center + FRUSTUM_SCALE * (qa - center)])
        tri = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
        ifs.add(xyz, tri, np.array([[0, 1], [1, 2], [2, 3], [0, 3], [0, 2]], dtype=np.int64))
        if_cells.append((r_in + min(ks), r_in + max(ks)))
    if_cells_a = np.array(if_cells, dtype=np.int64).reshape(-1, 2)
    r = r_in + N_OUTER
    # adjacency CSR
    a_ = np.concatenate([if_cells_a[:, 0], if_cells_a[:, 1]])
    nb_ = np.concatenate([if_cells_a[:, 1], if_cells_a[:, 0]])
    sid = np.concatenate([np.arange(len(if_cells_a)), np.arange(len(if_cells_a))])
    order = np.lexsort((nb_, a_))
    adj_ptr = np.zeros(r + 1, dtype=np.int64)
    np.cumsum(np.bincount(a_, minlength=r), out=adj_ptr[1:])
    cvptr, cxyz, ctptr, ctri, ceptr, cedge = cells.arrays()
    ivptr, ixyz, itptr, itri, ieptr, iedge = ifs.arrays()
    # the locator holds every tetrahedron (object ones with cell -1): a point strictly inside an object
    # tetrahedron is answered at once instead of after testing every free candidate
    Tf = np.ascontiguousarray(T)
    all_cell = np.full(len(T), -1, dtype=np.int64)
    all_cell[free_t] = tet_cell
    tet_cell = all_cell
    origin, params, start, lt = _build_locator(P, Tf, center, half)
    return CellComplex(
        center=np.asarray(center, dtype=np.float64), half=float(half), points=P, tets=Tf,
        tet_cell=tet_cell.astype(np.int64), cell_vptr=cvptr, cell_xyz=cxyz, cell_tptr=ctptr, cell_tri=ctri,
        cell_eptr=ceptr, cell_edge=cedge, cell_object_faces=n_obj, if_cells=if_cells_a, if_vptr=ivptr,
        if_xyz=ixyz, if_tptr=itptr, if_tri=itri, if_eptr=ieptr, if_edge=iedge, adj_ptr=adj_ptr,
        adj_if=sid[order].astype(np.int64), adj_nb=nb_[order].astype(np.int64), loc_origin=origin,
        loc_params=params, loc_start=start, loc_tets=lt, n_tets_total=int(n_total),
    )  # fmt: skip


# ------------------------------------------------------------------------------------------ point location
def _build_locator(P: np.ndarray, T: np.ndarray, center: np.ndarray, half: float):
    lo = center - half
    n = max(1, int(math.ceil((LOCATOR_CELLS_PER_TET * len(T)) ** (1.0 / 3.0))))
    h = 2.0 * half / n
    X = P[T]  # (T, 4, 3)
    tlo = X.min(axis=1)
    thi = X.max(axis=1)
    counts = np.zeros(n * n * n + 1, dtype=np.int64)
    _bucket(P, T, tlo, thi, lo, h, n, counts, np.empty(0, np.int64), True)
    start = np.zeros(n * n * n + 1, dtype=np.int64)
    np.cumsum(counts[:-1], out=start[1:])
    tets = np.empty(int(start[-1]), dtype=np.int64)
    fill = start[:-1].copy()
    _bucket(P, T, tlo, thi, lo, h, n, fill, tets, False)
    return lo.astype(np.float64), np.array([h, n], dtype=np.float64), start, tets


@nb.njit(cache=True)
def _cell_index(x, lo, h, n):
    i = int(math.floor((x - lo) / h))
    return min(n - 1, max(0, i))


@nb.njit(cache=True)
def _bucket(P, T, tlo, thi, lo, h, n, out, tets, counting):
    """Bucket each tetrahedron into the grid cells it may meet. Ranges use the query's monotone formula, and a
    cell is skipped only when it lies beyond one of the tetrahedron's face planes by a clear float margin, so
    a point in a tetrahedron always finds it in its grid cell."""
    hb = 0.5 * h * (1.0 + 1e-9)
    for t in range(tlo.shape[0]):
        i0, i1 = _cell_index(tlo[t, 0], lo[0], h, n), _cell_index(thi[t, 0], lo[0], h, n)
        j0, j1 = _cell_index(tlo[t, 1], lo[1], h, n), _cell_index(thi[t, 1], lo[1], h, n)
        k0, k1 = _cell_index(tlo[t, 2], lo[2], h, n), _cell_index(thi[t, 2], lo[2], h, n)
        nrm = np.empty((4, 4))
        for f in range(4):
            a = P[T[t, _LOCAL_NB[f, 0]]]
            b = P[T[t, _LOCAL_NB[f, 1]]]
            c = P[T[t, _LOCAL_NB[f, 2]]]
            ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
            nx_, ny_, nz_ = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
            nrm[f, 0], nrm[f, 1], nrm[f, 2] = nx_, ny_, nz_
            nrm[f, 3] = nx_ * a[0] + ny_ * a[1] + nz_ * a[2]
        for k in range(k0, k1 + 1):
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    cx_ = lo[0] + (i + 0.5) * h
                    cy_ = lo[1] + (j + 0.5) * h
                    cz_ = lo[2] + (k + 0.5) * h
                    skip = False
                    for f in range(4):
                        nx_, ny_, nz_ = nrm[f, 0], nrm[f, 1], nrm[f, 2]
                        amax = abs(nx_) + abs(ny_) + abs(nz_)
                        gap = nx_ * cx_ + ny_ * cy_ + nz_ * cz_ - nrm[f, 3] - amax * hb
                        scale = abs(nrm[f, 3]) + amax * (abs(cx_) + abs(cy_) + abs(cz_) + h)
                        if gap > 1e-9 * scale:
                            skip = True
                            break
                    if skip:
                        continue
                    c = (k * n + j) * n + i
                    if counting:
                        out[c] += 1
                    else:
                        tets[out[c]] = t
                        out[c] += 1


_LOCAL_NB = _LOCAL.copy()
_FACES_NB = _CUBE_FACES.copy()


@nb.njit(cache=True)
def _in_cone(p, corners, center, faces, k):
    """Exactly: 1 if p is inside the cone from the centre over cube face k (four planes through the centre),
    2 if on its boundary, 0 if outside."""
    on = False
    for e in range(4):
        qa = corners[faces[k, e]]
        qb = corners[faces[k, (e + 1) % 4]]
        qr = corners[faces[k, (e + 2) % 4]]
        s = o3(center, qa, qb, p)
        if s == 0:
            on = True
        elif s != o3(center, qa, qb, qr):
            return 0
    return 2 if on else 1


@nb.njit(cache=True)
def _in_positive_tet(p, a, b, c, d) -> int:
    """Exactly, for a tetrahedron with orient3d(a, b, c, d) > 0: 1 if p is in its interior, 2 if on its
    boundary, 0 if outside."""
    s1 = o3(p, b, c, d)
    if s1 < 0:
        return 0
    s2 = o3(a, p, c, d)
    if s2 < 0:
        return 0
    s3 = o3(a, b, p, d)
    if s3 < 0:
        return 0
    s4 = o3(a, b, c, p)
    if s4 < 0:
        return 0
    return 1 if (s1 > 0 and s2 > 0 and s3 > 0 and s4 > 0) else 2


@nb.njit(cache=True)
def _locate_one(P, T, tet_cell, lo, h, n, start, tets, corners, center, n_inner, faces, p):
    if (
        p[0] < corners[0, 0] or p[0] > corners[7, 0] or p[1] < corners[0, 1] or p[1] > corners[7, 1]
        or p[2] < corners[0, 2] or p[2] > corners[7, 2]
    ):  # fmt: skip
        # outside the closed cube: the cone of the dominant coordinate first (a guess), then all in order
        ax = 0
        best = -1.0
        for a in range(3):
            x = abs(p[a] - center[a])
            if x > best:
                best = x
                ax = a
        k = 2 * ax + (1 if p[ax] > center[ax] else 0)
        if _in_cone(p, corners, center, faces, k) == 1:  # interior: no other cone holds p
            return n_inner + k
        for kk in range(6):  # on a boundary (or a wrong guess): the first cone in face order
            if _in_cone(p, corners, center, faces, kk) != 0:
                return n_inner + kk
        return -2  # unreachable: the cones cover space
    i = _cell_index(p[0], lo[0], h, n)
    j = _cell_index(p[1], lo[1], h, n)
    k = _cell_index(p[2], lo[2], h, n)
    c = (k * n + j) * n + i
    # interior of a tetrahedron: no other holds p. On boundaries: the first free tetrahedron by index.
    first = -1
    for m in range(start[c], start[c + 1]):
        t = tets[m]
        w = _in_positive_tet(p, P[T[t, 0]], P[T[t, 1]], P[T[t, 2]], P[T[t, 3]])
        if w == 1:
            return tet_cell[t]
        if w == 2 and first < 0 and tet_cell[t] >= 0:
            first = tet_cell[t]
    return first


@nb.njit(cache=True, parallel=True)
def _locate_kernel(P, T, tet_cell, lo, params, start, tets, corners, center, n_inner, faces, Q, out):
    h = params[0]
    n = int(params[1])
    for q in nb.prange(Q.shape[0]):
        out[q] = _locate_one(P, T, tet_cell, lo, h, n, start, tets, corners, center, n_inner, faces, Q[q])


def _locate_many(P, T, tet_cell, lo, params, start, tets, corners, center, n_inner, Q, out):
    _locate_kernel(P, T, tet_cell, lo, params, start, tets, corners, center, n_inner, _FACES_NB, Q, out)
