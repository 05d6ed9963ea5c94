"""The 3D object model: closed triangle meshes of one or more disjoint bodies, validated, never repaired.

A :class:`Mesh` holds vertices ``(n, 3)`` and triangular faces ``(m, 3)``, every face counter-clockwise seen
from outside (outward normals), every body closed, consistently oriented, manifold, free of self-intersections
and disjoint from the other bodies; any genus is allowed. Vertices are identified by their coordinates: input
vertices with exactly equal coordinates are one vertex (an STL file stores every face's corners separately),
and vertices no face uses are dropped. Nothing else is changed: a mesh that is not valid raises
:class:`~solver.errors.InvalidMeshError` naming the face, edge, vertex or body (input indices).

Checks, in order: shapes and finite numbers; limits (``max_faces``, ``max_vertices``); degenerate faces (a
repeated vertex, or three collinear vertices: zero area, decided exactly); duplicate faces; closedness (every
edge shared by exactly two faces); consistent orientation (the two faces traverse a shared edge in opposite
directions); manifold vertices (the faces around a vertex form one fan); self-intersections and bodies that
touch (exact triangle–triangle tests built on ``orient3d``, :mod:`solver.predicates3d`); inverted bodies
(inward-facing: negative volume — an inward-facing shell is a cavity, not supported); bodies inside other
bodies (not supported, like holes in 2D).

Fingers: point fingers only for now. A ball finger (``finger_radius > 0``) would need the mesh grown by the
radius (a Minkowski sum with a ball), which is not implemented: ``finger_radius > 0`` raises
:class:`~solver.errors.InvalidMeshError` — grow the mesh yourself and pass ``finger_radius=0``.

Loading files (STL, OBJ, PLY, glTF/GLB) uses trimesh (the ``[3d]`` extra) with ``process=False``: no merging,
no repair, no re-orientation by the loader. Faces of more than three vertices (OBJ polygons) are split into
triangles by the loader.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from .errors import InvalidMeshError, MeshLimitExceededError, MissingDependencyError
from .predicates3d import _o2, _projection, collinear3, o3, segment_meets_triangle, triangles_meet

__all__ = [
    "Mesh",
    "make_mesh",
    "load_mesh",
    "mesh_from_json",
    "DEFAULT_MAX_FACES",
    "DEFAULT_MAX_MESH_VERTICES",
    "MESH_FILE_TYPES",
]

#: Default limits of :func:`make_mesh` (the analysis is quadratic in the number of convex cells).
DEFAULT_MAX_FACES = 5_000
DEFAULT_MAX_MESH_VERTICES = 5_000
#: Relative tolerance of 3D value comparisons (distances come from GJK, certified to 1e-11 × the diagonal).
MESH_EPS_REL = 1e-9
#: File types understood by :func:`load_mesh` (besides ``"json"``).
MESH_FILE_TYPES = ("stl", "obj", "ply", "glb", "gltf")


@dataclass(frozen=True, eq=False)
class Mesh:
    """A validated closed triangle mesh: outward-oriented, manifold, disjoint bodies.

    ``vertices (n, 3) float64``; ``faces (m, 3) int64`` (CCW seen from outside); ``body (m,) int64`` the body
    of each face (bodies numbered by their lowest input face); ``input_vertex (n,)`` and ``input_face (m,)``
    the input indices they come from.
    """

    vertices: np.ndarray
    faces: np.ndarray
    body: np.ndarray
    input_vertex: np.ndarray
    input_face: np.ndarray
    finger_radius: float = 0.0
    volumes: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for a in (self.vertices, self.faces, self.body, self.input_vertex, self.input_face, self.volumes):
            a.setflags(write=False)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def n_bodies(self) -> int:
        return int(self.body.max()) + 1 if len(self.body) else 0

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @property
    def scale(self) -> float:
        """The bounding-box diagonal: the length every tolerance is relative to."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))

    @property
    def tol(self) -> float:
        """Absolute tolerance of value comparisons: ``MESH_EPS_REL`` × the diagonal. A cage needs a margin above
        it, and two caging sets merge only through a transition cheaper than their δ by more than it."""
        return MESH_EPS_REL * self.scale

    @property
    def slack(self) -> float:
        """Certificate slack of the compiled hull distances (:func:`solver.predicates3d.hull_distance`)."""
        return 1e-2 * self.tol

    def canonical(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertices sorted lexicographically, faces re-indexed, each rotated to start at its least index (its
        orientation kept), faces sorted: the same for any face order, vertex order or rotation of a face."""
        V = self.vertices
        order = np.lexsort((V[:, 2], V[:, 1], V[:, 0]))
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        F = rank[self.faces]
        k = np.argmin(F, axis=1)
        idx = (k[:, None] + np.arange(3)[None, :]) % 3
        F = np.take_along_axis(F, idx, axis=1)
        F = F[np.lexsort((F[:, 2], F[:, 1], F[:, 0]))]
        return np.ascontiguousarray(V[order]), np.ascontiguousarray(F)

    def canonical_dict(self) -> dict[str, Any]:
        """The canonical mesh in the JSON form accepted by :func:`mesh_from_json`."""
        V, F = self.canonical()
        return {"mesh": {"vertices": V.tolist(), "faces": F.tolist()}, "finger_radius": self.finger_radius}

    def canonical_bytes(self) -> bytes:
        """A byte string of the canonical mesh and finger radius (little-endian), for content hashing."""
        V, F = self.canonical()
        head = json.dumps({"kind": "mesh3d", "n": len(V), "m": len(F), "r": self.finger_radius}).encode()
        return head + b"\n" + V.astype("<f8").tobytes() + F.astype("<i8").tobytes()

    def digest(self) -> str:
        """SHA-256 (hex) of :meth:`canonical_bytes`."""
        return hashlib.sha256(self.canonical_bytes()).hexdigest()


# ---------------------------------------------------------------------------------------------- loading
def _trimesh():
    try:
        import trimesh
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise MissingDependencyError("trimesh", "3d", "loading mesh files") from None
    return trimesh


def load_mesh(
    source: Any,
    file_type: str | None = None,
    *,
    finger_radius: float = 0.0,
    max_faces: int = DEFAULT_MAX_FACES,
    max_vertices: int = DEFAULT_MAX_MESH_VERTICES,
) -> Mesh:
    """Load and validate a mesh from a file path, bytes or a binary file object (STL, OBJ, PLY, glTF/GLB, or
    the JSON form of :func:`mesh_from_json`), or from the JSON form as a dict.

    ``file_type`` (``"stl"``, ``"obj"``, ``"ply"``, ``"glb"``, ``"gltf"``, ``"json"``) is required for bytes
    and file objects, and taken from the suffix of a path otherwise. A glTF scene's meshes are placed by their
    node transforms and concatenated; each must be triangles.
    """
    limits = {"max_faces": max_faces, "max_vertices": max_vertices}
    if isinstance(source, dict):
        return mesh_from_json(source, **limits)
    if isinstance(source, str | os.PathLike):
        path = os.fspath(source)
        if file_type is None:
            file_type = os.path.splitext(path)[1].lstrip(".").lower()
        with open(path, "rb") as fh:
            data = fh.read()
    elif isinstance(source, bytes | bytearray | memoryview):
        data = bytes(source)
    elif hasattr(source, "read"):
        data = source.read()
        if isinstance(data, str):
            data = data.encode()
    else:
        raise InvalidMeshError("a mesh source must be a path, bytes, a file object or a dict")
    ft = (file_type or "").lower().lstrip(".")
    if ft == "json":
        try:
            obj = json.loads(data)
        except ValueError as exc:
            raise InvalidMeshError(f"the mesh JSON does not parse: {exc}") from None
        return mesh_from_json(obj, **limits)
    if ft not in MESH_FILE_TYPES:
        raise InvalidMeshError(
            f"unknown mesh file type {file_type!r}: expected one of {', '.join(MESH_FILE_TYPES)}, json"
        )
    V, F = _read_with_trimesh(data, ft)
    return make_mesh(V, F, finger_radius, **limits)


def _read_with_trimesh(data: bytes, ft: str) -> tuple[np.ndarray, np.ndarray]:
    trimesh = _trimesh()
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=ft, process=False, maintain_order=True)
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise InvalidMeshError(f"the {ft.upper()} file could not be read: {exc}") from None
    if isinstance(loaded, trimesh.Scene):
        parts = []
        for name in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[name]
            geom = loaded.geometry[geom_name]
            if not isinstance(geom, trimesh.Trimesh):
                raise InvalidMeshError(f"the {ft.upper()} file holds a {type(geom).__name__}, not triangles")
            V = np.asarray(geom.vertices, dtype=np.float64)
            V = V @ np.asarray(transform[:3, :3]).T + np.asarray(transform[:3, 3])
            parts.append((V, np.asarray(geom.faces, dtype=np.int64)))
        if not parts:
            raise InvalidMeshError(f"the {ft.upper()} file holds no triangle mesh")
        base = np.cumsum([0] + [len(v) for v, _ in parts])
        faces = np.concatenate([f + b for (_, f), b in zip(parts, base, strict=False)])
        return np.concatenate([v for v, _ in parts]), faces
    if not isinstance(loaded, trimesh.Trimesh):
        raise InvalidMeshError(f"the {ft.upper()} file holds a {type(loaded).__name__}, not a triangle mesh")
    return np.asarray(loaded.vertices, dtype=np.float64), np.asarray(loaded.faces, dtype=np.int64)


def mesh_from_json(
    obj: Any, *, max_faces: int = DEFAULT_MAX_FACES, max_vertices: int = DEFAULT_MAX_MESH_VERTICES
) -> Mesh:
    """A mesh from ``{"mesh": {"vertices": [[x, y, z], ...], "faces": [[i, j, k], ...]}, "finger_radius": r}``."""
    if not isinstance(obj, dict) or not isinstance(obj.get("mesh"), dict):
        raise InvalidMeshError('expected {"mesh": {"vertices": [[x, y, z], ...], "faces": [[i, j, k], ...]}, ...}')
    m = obj["mesh"]
    if "vertices" not in m or "faces" not in m:
        raise InvalidMeshError('the mesh needs "vertices" and "faces"')
    r = obj.get("finger_radius", 0.0)
    return make_mesh(m["vertices"], m["faces"], r, max_faces=max_faces, max_vertices=max_vertices)


# ------------------------------------------------------------------------------------------- validation
def make_mesh(
    vertices: Any,
    faces: Any,
    finger_radius: float = 0.0,
    *,
    max_faces: int = DEFAULT_MAX_FACES,
    max_vertices: int = DEFAULT_MAX_MESH_VERTICES,
) -> Mesh:
    """Validate a triangle mesh (see the module docstring); raises :class:`InvalidMeshError` naming the face,
    edge, vertex or body (input indices), or :class:`MeshLimitExceededError`."""
    if isinstance(vertices, Mesh):
        return vertices
    radius = _radius(finger_radius)
    V0 = _array(vertices, np.float64, "vertices", "[x, y, z]")
    F0 = _array(faces, np.int64, "faces", "[i, j, k]")
    if len(F0) > max_faces:
        raise MeshLimitExceededError("faces", len(F0), max_faces)
    if len(V0) > max_vertices:
        raise MeshLimitExceededError("vertices", len(V0), max_vertices)
    if len(F0) < 4:
        raise InvalidMeshError(f"a closed mesh needs at least 4 faces, got {len(F0)}")
    bad = ~np.isfinite(V0).all(axis=1)
    if bad.any():
        raise InvalidMeshError("vertex coordinates must be finite (no NaN or inf)", vertex=int(np.argmax(bad)))
    if np.abs(V0).max() > 1e100:
        raise InvalidMeshError("vertex coordinates must be below 1e100 in magnitude (exact predicates)")
    out_of_range = (F0 < 0) | (len(V0) <= F0)
    if out_of_range.any():
        f = int(np.argmax(out_of_range.any(axis=1)))
        raise InvalidMeshError(f"face refers to a vertex index outside 0..{len(V0) - 1}", face=f)
    if radius > 0:
        raise InvalidMeshError(
            f"ball fingers (finger_radius = {radius}) are not supported for 3D meshes yet: grow the mesh by the "
            "radius (a Minkowski sum with a ball) and pass finger_radius=0"
        )
    # vertices are identified by their coordinates; unused ones are dropped
    uniq, first, inv = np.unique(V0, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    F1 = inv[F0]
    used = np.zeros(len(uniq), dtype=bool)
    used[F1.ravel()] = True
    new = np.cumsum(used) - 1
    V = np.ascontiguousarray(uniq[used])
    F = np.ascontiguousarray(new[F1])
    in_vertex = first[used].astype(np.int64)  # the least input index of each vertex's coordinates
    _check_faces(V, F, F0, in_vertex)
    he_twin = _check_edges(F, in_vertex)
    _check_fans(F, in_vertex)
    body = _bodies(F, he_twin)
    _check_intersections(V, F, body)
    volumes = _check_volumes(V, F, body)
    _check_nesting(V, F, body)
    return Mesh(V, F, body, in_vertex, np.arange(len(F), dtype=np.int64), radius, volumes)


def _radius(r: Any) -> float:
    try:
        radius = float(r)
    except (TypeError, ValueError):
        raise InvalidMeshError("finger_radius must be a number") from None
    if not math.isfinite(radius) or radius < 0:
        raise InvalidMeshError(f"finger_radius must be finite and >= 0, got {r!r}")
    return radius


def _array(x: Any, dtype: Any, name: str, row: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidMeshError(f"{name} must be a list of {row} numbers") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidMeshError(f"{name} must be a list of {row} rows, got an array of shape {a.shape}")
    if dtype is np.int64:
        if not np.isfinite(a).all() or np.any(a != np.round(a)):
            bad = ~(np.isfinite(a) & (a == np.round(a)))
            raise InvalidMeshError("face indices must be integers", face=int(np.argmax(bad.any(axis=1))))
        return a.astype(np.int64)
    return np.ascontiguousarray(a)


def _check_faces(V: np.ndarray, F: np.ndarray, F0: np.ndarray, in_vertex: np.ndarray) -> None:
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    if rep.any():
        f = int(np.argmax(rep))
        a, b, c = F[f]
        v = a if a in (b, c) else b
        raise InvalidMeshError(
            "degenerate face: a vertex repeats (vertices with equal coordinates are one vertex)",
            face=f,
            vertex=int(in_vertex[v]),
        )
    f = _first_collinear(V, F)
    if f >= 0:
        raise InvalidMeshError("degenerate face: its three vertices are collinear (zero area)", face=f)
    key = np.sort(F, axis=1)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    ks = key[order]
    same = np.all(ks[1:] == ks[:-1], axis=1)
    if same.any():
        k = int(np.argmax(same))
        i, j = sorted((int(order[k]), int(order[k + 1])))
        raise InvalidMeshError(f"face {j} repeats the vertices of face {i}", face=i, other_face=j)


@nb.njit(cache=True)
def _first_collinear(V, F):
    for f in range(F.shape[0]):
        if collinear3(V[F[f, 0]], V[F[f, 1]], V[F[f, 2]]):
            return f
    return -1


def _check_edges(F: np.ndarray, in_vertex: np.ndarray) -> np.ndarray:
    """Every edge in exactly two faces, traversed in opposite directions; returns each half-edge's twin."""
    m = len(F)
    org = F.ravel()
    dst = F[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(org, dst), np.maximum(org, dst)
    n = int(F.max()) + 1
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    counts = np.diff(np.r_[starts, len(ks)])
    bad = counts != 2
    if bad.any():
        g = int(np.argmax(bad))
        h = int(order[starts[g]])
        a, b = int(org[h]), int(dst[h])
        k = int(counts[g])
        what = "lies on the boundary of a hole (used by 1 face)" if k == 1 else f"is shared by {k} faces (non-manifold)"
        raise InvalidMeshError(
            f"the mesh is not closed: the edge {what}", face=h // 3, edge=(int(in_vertex[a]), int(in_vertex[b]))
        )
    h1 = order[starts]
    h2 = order[starts + 1]
    same_dir = org[h1] == org[h2]
    if same_dir.any():
        g = int(np.argmax(same_dir))
        i, j = sorted((int(h1[g]) // 3, int(h2[g]) // 3))
        a, b = int(org[h1[g]]), int(dst[h1[g]])
        raise InvalidMeshError(
            f"inconsistently oriented: faces {i} and {j} traverse their shared edge in the same direction",
            face=i,
            other_face=j,
            edge=(int(in_vertex[a]), int(in_vertex[b])),
        )
    twin = np.empty(3 * m, dtype=np.int64)
    twin[h1] = h2
    twin[h2] = h1
    return twin


def _check_fans(F: np.ndarray, in_vertex: np.ndarray) -> None:
    """The faces around each vertex form a single fan (one cycle of corners)."""
    m = len(F)
    n = int(F.max()) + 1
    # corner (v, a, b): face f rotated to start at v; the next corner around v starts with b
    v = F.ravel()
    a = F[:, [1, 2, 0]].ravel()
    b = F[:, [2, 0, 1]].ravel()
    key = v * n + a
    order = np.argsort(key)
    nxt = order[np.searchsorted(key[order], v * n + b)]
    f = _first_pinched(v, nxt, n)
    if f >= 0:
        raise InvalidMeshError(
            "non-manifold vertex: the faces around it form more than one fan (bodies or parts of a body touch "
            "at this vertex)",
            face=f // 3 if f < 3 * m else None,
            vertex=int(in_vertex[v[f]]),
        )


@nb.njit(cache=True)
def _first_pinched(v, nxt, n):
    seen = np.zeros(v.shape[0], dtype=np.bool_)
    cycles = np.zeros(n, dtype=np.int64)
    for c in range(v.shape[0]):
        if seen[c]:
            continue
        cycles[v[c]] += 1
        if cycles[v[c]] > 1:
            return c
        x = c
        while not seen[x]:
            seen[x] = True
            x = nxt[x]
    return -1


def _bodies(F: np.ndarray, twin: np.ndarray) -> np.ndarray:
    m = len(F)
    parent = np.arange(m, dtype=np.int64)
    _union_faces(parent, np.arange(3 * m) // 3, twin // 3)
    roots = np.array([_root(parent, i) for i in range(m)], dtype=np.int64)
    _, first, inv = np.unique(roots, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))  # bodies numbered by their lowest face
    return rank[inv.reshape(-1)].astype(np.int64)


@nb.njit(cache=True)
def _root(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@nb.njit(cache=True)
def _union_faces(parent, a, b):
    for k in range(a.shape[0]):
        ra = _root(parent, a[k])
        rb = _root(parent, b[k])
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)


@nb.njit(cache=True)
def _improper_contact(V, F, i, j) -> bool:
    """Exactly: do faces i and j meet anywhere but in the vertices and edge they share?"""
    shared = 0
    for x in range(3):
        for y in range(3):
            if F[i, x] == F[j, y]:
                shared += 1
    a, b, c = V[F[i, 0]], V[F[i, 1]], V[F[i, 2]]
    d, e, f = V[F[j, 0]], V[F[j, 1]], V[F[j, 2]]
    if shared == 0:
        return triangles_meet(a, b, c, d, e, f)
    if shared == 1:
        # rotate both to start at the shared vertex: the faces meet elsewhere iff an opposite edge meets the
        # other face
        for x in range(3):
            for y in range(3):
                if F[i, x] == F[j, y]:
                    p1, p2 = V[F[i, (x + 1) % 3]], V[F[i, (x + 2) % 3]]
                    q1, q2 = V[F[j, (y + 1) % 3]], V[F[j, (y + 2) % 3]]
                    return segment_meets_triangle(p1, p2, d, e, f) or segment_meets_triangle(q1, q2, a, b, c)
    if shared == 2:
        # a shared edge: only a coplanar fold (the third vertices on the same side of the edge) overlaps
        ci = -1
        for x in range(3):
            hit = False
            for y in range(3):
                if F[i, x] == F[j, y]:
                    hit = True
            if not hit:
                ci = x
        dj = -1
        for y in range(3):
            hit = False
            for x in range(3):
                if F[i, x] == F[j, y]:
                    hit = True
            if not hit:
                dj = y
        p = V[F[i, ci]]
        q = V[F[j, dj]]
        u, w = V[F[i, (ci + 1) % 3]], V[F[i, (ci + 2) % 3]]
        return _fold(u, w, p, q)
    return True


@nb.njit(cache=True)
def _fold(u, w, p, q) -> bool:
    """Triangles uwp and uwq (sharing the edge uw) are coplanar with p and q on the same side of uw."""
    if o3(u, w, p, q) != 0:
        return False
    i, j = _projection(u, w, p)
    return _o2(u, w, p, i, j) == _o2(u, w, q, i, j)


@nb.njit(cache=True)
def _first_intersection(V, F, order, lo, hi):
    """Sweep faces by their lowest x; the first pair (i, j) of faces that meet improperly, or (-1, -1)."""
    m = order.shape[0]
    for s in range(m):
        i = order[s]
        for t in range(s + 1, m):
            j = order[t]
            if lo[j, 0] > hi[i, 0]:
                break
            if lo[j, 1] > hi[i, 1] or hi[j, 1] < lo[i, 1] or lo[j, 2] > hi[i, 2] or hi[j, 2] < lo[i, 2]:
                continue
            if _improper_contact(V, F, i, j):
                return min(i, j), max(i, j)
    return -1, -1


def _check_intersections(V: np.ndarray, F: np.ndarray, body: np.ndarray) -> None:
    T = V[F]
    lo, hi = T.min(axis=1), T.max(axis=1)
    order = np.argsort(lo[:, 0], kind="stable").astype(np.int64)
    i, j = _first_intersection(V, F, order, np.ascontiguousarray(lo), np.ascontiguousarray(hi))
    if i < 0:
        return
    if body[i] != body[j]:
        raise InvalidMeshError(
            f"bodies {int(body[i])} and {int(body[j])} touch or overlap: faces {i} and {j} meet",
            face=i,
            other_face=j,
            body=int(body[i]),
        )
    raise InvalidMeshError(f"self-intersection: faces {i} and {j} meet", face=i, other_face=j, body=int(body[i]))


def _check_volumes(V: np.ndarray, F: np.ndarray, body: np.ndarray) -> np.ndarray:
    nb_ = int(body.max()) + 1
    c = V.mean(axis=0)
    a, b, d = V[F[:, 0]] - c, V[F[:, 1]] - c, V[F[:, 2]] - c
    vol = np.einsum("ij,ij->i", a, np.cross(b, d)) / 6.0
    volumes = np.bincount(body, weights=vol, minlength=nb_)
    for k in range(nb_):
        if not volumes[k] > 0:
            face = int(np.argmax(body == k))
            raise InvalidMeshError(
                "inverted body: its faces point inward (negative volume; an inward-facing shell is a cavity, "
                "which is not supported)",
                body=k,
                face=face,
            )
    return volumes


def _winding(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Generalised winding numbers of points P (k, 3) w.r.t. the closed triangle soup T (m, 3, 3)."""
    out = np.zeros(len(P))
    for s in range(0, len(P), 64):
        Q = P[s : s + 64]
        a = T[None, :, 0, :] - Q[:, None, :]
        b = T[None, :, 1, :] - Q[:, None, :]
        c = T[None, :, 2, :] - Q[:, None, :]
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("kij,kij->ki", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("kij,kij->ki", a, b) * lc
            + np.einsum("kij,kij->ki", b, c) * la
            + np.einsum("kij,kij->ki", c, a) * lb
        )
        out[s : s + 64] = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out


def _check_nesting(V: np.ndarray, F: np.ndarray, body: np.ndarray) -> None:
    nb_ = int(body.max()) + 1
    if nb_ < 2:
        return
    T = V[F]
    lo = np.array([T[body == k].reshape(-1, 3).min(axis=0) for k in range(nb_)])
    hi = np.array([T[body == k].reshape(-1, 3).max(axis=0) for k in range(nb_)])
    for i in range(nb_):
        p = T[np.argmax(body == i), 0]
        for j in range(nb_):
            if i == j or np.any(p < lo[j]) or np.any(p > hi[j]):
                continue
            if abs(_winding(p[None, :], T[body == j])[0]) > 0.5:
                raise InvalidMeshError(
                    f"body {i} lies inside body {j}: nested bodies (and cavities) are not supported",
                    body=i,
                    face=int(np.argmax(body == i)),
                )
