"""The result of analysing a 3D mesh: its maximal cages and batched per-configuration queries.

:func:`analyze_mesh` validates the mesh (:mod:`solver.mesh`), builds the convex cells of its free space
(:mod:`solver.cells3d`) and propagates the cell-pair pieces (:mod:`solver.convex3d`). Queries use the product's
vocabulary (:class:`solver.analysis.QueryResult`): ``separation, in_collision, d_plus, squeeze_caged,
maximal_cage_id``; minimal (stretch) cages are not implemented for meshes, so ``d_minus`` is NaN,
``stretch_caged`` False and ``minimal_cage_id`` −1 (as with ``minimal=False`` in 2D), and asking for them
(``analyze_mesh(..., minimal=True)``, :attr:`MeshAnalysis.minimal_cages`) raises
:class:`~solver.errors.UnsupportedError`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from . import artifact
from .analysis import QueryResult
from .cages import CageTable
from .convex3d import MeshSqueeze
from .errors import ArtifactError, InvalidConfigurationError, UnsupportedError
from .mesh import DEFAULT_MAX_FACES, DEFAULT_MAX_MESH_VERTICES, Mesh, load_mesh, make_mesh

__all__ = ["MeshAnalysis", "analyze_mesh", "MESH_FORMAT_VERSION", "MESH_ARTIFACT_KIND"]

#: Bump whenever 3D artifacts or answers change (part of the service's content hash of a mesh).
#: 2: the cage table is a :class:`solver.cages.CageTable` (canonical grasps, ranking with tie ranks).
MESH_FORMAT_VERSION = 2
#: The ``kind`` tag in the artifact header of a 3D analysis (2D artifacts have none).
MESH_ARTIFACT_KIND = "mesh3d"

Progress = Callable[[float, str], None] | None
#: Query coordinates beyond this magnitude are refused (orient3d's exactness needs products in range).
MAX_COORDINATE = 1e100


class MeshAnalysis:
    """Every maximal cage of a mesh, and the data to answer queries about it."""

    method = "convex3d"

    def __init__(self, mesh: Mesh, squeeze: MeshSqueeze, timings: dict[str, float] | None = None) -> None:
        self.mesh = mesh
        self.squeeze = squeeze
        self.timings = dict(timings or {})

    @property
    def finger_radius(self) -> float:
        return self.mesh.finger_radius

    @property
    def maximal_cages(self) -> CageTable:
        """The maximal cages (a :class:`~solver.cages.CageTable` with D = 3), strongest first."""
        return self.squeeze.cages

    @property
    def minimal_cages(self) -> CageTable:
        """Not computed for meshes: raises :class:`~solver.errors.UnsupportedError` (an empty table would say
        that the mesh has no minimal cages, which nobody has computed)."""
        raise UnsupportedError("minimal (stretch) cages are not computed for 3D meshes")

    @property
    def dim(self) -> int:
        """The dimension of configurations' points: 3."""
        return 3

    @property
    def n_vertices(self) -> int:
        return self.mesh.n_vertices

    @property
    def n_faces(self) -> int:
        return self.mesh.n_faces

    @property
    def n_bodies(self) -> int:
        return self.mesh.n_bodies

    @property
    def counts(self) -> dict[str, int]:
        """Sizes: faces, vertices, bodies, tetrahedra, cells, interfaces, pieces, transitions, cages."""
        c = {"faces": self.mesh.n_faces, "vertices": self.mesh.n_vertices, "bodies": self.mesh.n_bodies}
        c.update(self.squeeze.counts)
        c["maximal_cages"] = len(self.maximal_cages)
        return c

    def locate(self, points: Any) -> np.ndarray:
        """The convex cell of each point (N, 3); -1 for a point strictly inside the object (exact)."""
        P = _points(points)
        return self.squeeze.cells.locate(P)

    def query(self, u: Any, v: Any = None) -> QueryResult:
        """Answer configurations: ``query(U, V)`` with (N, 3) arrays, or ``query(C)`` with C of shape (N, 2, 3)."""
        U, V = _configurations(u, v)
        w, coll, d, ids = self.squeeze.query(U, V)
        n = len(U)
        return QueryResult(
            separation=w, in_collision=coll, d_plus=d, squeeze_caged=ids >= 0, maximal_cage_id=ids,
            d_minus=np.full(n, np.nan), stretch_caged=np.zeros(n, dtype=bool),
            minimal_cage_id=np.full(n, -1, dtype=np.int64), trapped=np.zeros(n, dtype=bool),
        )  # fmt: skip

    def squeeze_cells_for(self, u: Any) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """For a first finger at u: its cell A and, for every cell B, δ of the piece (A, B) and its cage id.

        The exact squeeze-caging region of the second finger is the union of B ∩ ball(u, δ) over the B whose
        cage id is not -1 (d⁺ = max(w, δ_AB) on the whole piece). Raises InvalidConfigurationError when u is
        strictly inside the object.
        """
        P = _points(u)
        if len(P) != 1:
            raise InvalidConfigurationError("u must be one point [x, y, z]")
        a = int(self.squeeze.cells.locate(P)[0])
        if a < 0:
            raise InvalidConfigurationError("the first finger is inside the object (in collision)")
        B, delta, cid = self.squeeze.squeeze_cells_for(a)
        return a, B, delta, cid

    def caging_region(self, u: Any):
        """The exact squeeze-caging region of the second finger for a first finger at u
        (:class:`solver.region3d.MeshCagingRegion`; exportable as a triangle mesh)."""
        from .region3d import caging_region_3d

        return caging_region_3d(self, u)

    # --- (de)serialisation ------------------------------------------------------------------------------
    def to_bytes(self) -> bytes:
        """A self-contained, pickle-free, memory-mappable artifact (header ``kind`` = ``"mesh3d"``)."""
        m = self.mesh
        arrays = {
            "mesh_vertices": m.vertices, "mesh_faces": m.faces, "mesh_body": m.body,
            "mesh_input_vertex": m.input_vertex, "mesh_input_face": m.input_face, "mesh_volumes": m.volumes,
        }  # fmt: skip
        arrays.update(self.squeeze.arrays())
        meta = {
            "kind": MESH_ARTIFACT_KIND,
            "format_version": MESH_FORMAT_VERSION,
            "method": self.method,
            "finger_radius": m.finger_radius,
            "maximal": True,
            "minimal": False,
            "timings": self.timings,
            "counts": self.squeeze.counts,
        }
        return artifact.dump(meta, arrays)

    @classmethod
    def from_bytes(cls, data: Any) -> MeshAnalysis:
        """Load an artifact written by :meth:`to_bytes` (zero-copy from bytes, memoryview or mmap)."""
        meta, a = artifact.load(data)
        if meta.get("kind") != MESH_ARTIFACT_KIND:
            raise ArtifactError("not a 3D mesh analysis (the artifact's kind is not 'mesh3d')")
        if meta.get("format_version") != MESH_FORMAT_VERSION:
            raise ArtifactError(
                f"mesh artifact format {meta.get('format_version')} != solver mesh format {MESH_FORMAT_VERSION}"
            )
        try:
            mesh = Mesh(
                a["mesh_vertices"], a["mesh_faces"], a["mesh_body"], a["mesh_input_vertex"], a["mesh_input_face"],
                float(meta["finger_radius"]), a["mesh_volumes"],
            )  # fmt: skip
            squeeze = MeshSqueeze.from_arrays(a, mesh.tol, dict(meta.get("counts", {})))
        except KeyError as exc:
            raise ArtifactError(f"the mesh artifact lacks the array {exc}") from None
        return cls(mesh, squeeze, meta.get("timings"))


def _points(p: Any) -> np.ndarray:
    try:
        P = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidConfigurationError("points must be numbers") from None
    if P.ndim == 1:
        P = P.reshape(1, -1)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InvalidConfigurationError(f"points must have shape (N, 3), got {P.shape}")
    bad = ~np.isfinite(P).all(axis=1) | (np.abs(P) > MAX_COORDINATE).any(axis=1)
    if bad.any():
        raise InvalidConfigurationError(
            f"coordinates must be finite and at most {MAX_COORDINATE:g} in magnitude", index=int(np.argmax(bad))
        )
    return np.ascontiguousarray(P)


def _configurations(u: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
    try:
        if v is None:
            C = np.asarray(u, dtype=np.float64)
            if C.ndim != 3 or C.shape[1:] != (2, 3):
                raise InvalidConfigurationError(
                    f"configurations must have shape (N, 2, 3) as [[[ux, uy, uz], [vx, vy, vz]], ...], got {C.shape}"
                )
            U, V = C[:, 0, :], C[:, 1, :]
        else:
            U = np.asarray(u, dtype=np.float64)
            V = np.asarray(v, dtype=np.float64)
            U = U.reshape(1, -1) if U.ndim == 1 else U
            V = V.reshape(1, -1) if V.ndim == 1 else V
            if U.ndim != 2 or U.shape[1] != 3 or U.shape != V.shape:
                raise InvalidConfigurationError(f"u and v must both have shape (N, 3), got {U.shape} and {V.shape}")
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InvalidConfigurationError):
            raise
        raise InvalidConfigurationError(f"configurations must be numbers: {exc}") from None
    bad = ~(np.isfinite(U).all(axis=1) & np.isfinite(V).all(axis=1))
    if bad.any():
        raise InvalidConfigurationError("coordinates must be finite (no NaN or inf)", index=int(np.argmax(bad)))
    big = (np.abs(U) > MAX_COORDINATE).any(axis=1) | (np.abs(V) > MAX_COORDINATE).any(axis=1)
    if big.any():
        raise InvalidConfigurationError(
            f"coordinates must be at most {MAX_COORDINATE:g} in magnitude (exact predicates)", index=int(np.argmax(big))
        )
    return np.ascontiguousarray(U), np.ascontiguousarray(V)


def analyze_mesh(
    mesh: Any,
    finger_radius: float = 0.0,
    *,
    file_type: str | None = None,
    maximal: bool = True,
    minimal: bool = False,
    max_faces: int = DEFAULT_MAX_FACES,
    max_vertices: int = DEFAULT_MAX_MESH_VERTICES,
    progress: Progress = None,
) -> MeshAnalysis:
    """Compute every maximal cage of a 3D mesh.

    ``mesh``: a :class:`Mesh`, a ``(vertices, faces)`` pair, the JSON form as a dict, or a path / bytes / file
    object of an STL, OBJ, PLY, glTF/GLB or JSON file (``file_type`` for bytes and file objects).
    ``progress(fraction, stage)`` is called as the work proceeds. ``minimal=True`` raises UnsupportedError
    (stretch cages are not implemented in 3D); ``maximal=False`` too (there would be nothing to compute).
    """
    if minimal:
        raise UnsupportedError("minimal (stretch) cages are not computed for 3D meshes")
    if not maximal:
        raise UnsupportedError("a 3D analysis computes maximal cages; maximal=False leaves nothing to do")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    limits = {"max_faces": max_faces, "max_vertices": max_vertices}
    if isinstance(mesh, Mesh):
        m = mesh
    elif isinstance(mesh, tuple) and len(mesh) == 2:
        m = make_mesh(mesh[0], mesh[1], finger_radius, **limits)
    else:
        m = load_mesh(mesh, file_type, finger_radius=finger_radius, **limits)
    timings["validate"] = time.perf_counter() - t0
    if progress:
        progress(0.02, "validated")

    def stage(f: float, s: str) -> None:
        if progress:
            progress(0.02 + 0.98 * min(1.0, max(0.0, f)), s)

    sq = MeshSqueeze.build(m, stage if progress else None)
    timings.update(sq.timings)
    if progress:
        progress(1.0, "done")
    return MeshAnalysis(m, sq, timings)


def load_analysis(data: Any):
    """Load any artifact: a 2D :class:`solver.Analysis` or a 3D :class:`MeshAnalysis`, by its header's kind."""
    meta, _ = artifact.load(data)
    if meta.get("kind") == MESH_ARTIFACT_KIND:
        return MeshAnalysis.from_bytes(data)
    from .analysis import Analysis

    return Analysis.from_bytes(data)
