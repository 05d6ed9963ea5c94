"""The result of analysing an object: all maximal and minimal cages, and batched per-configuration queries.

:func:`analyze` validates the object, builds the shared edge grid, runs one squeeze method (edge pairs,
Ch. IV–V, or convex cells, Ch. VII) and the stretch method (Ch. VI). :meth:`Analysis.query` answers any number
of configurations with vectorized kernels: two point-in-object tests, then the squeeze model's and the stretch
model's look-ups, each O(log n)-like per configuration (bucket grids, never a scan of the object).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from . import artifact
from .cages import CageTable
from .errors import ArtifactError, InvalidArgumentError, InvalidConfigurationError, UnsupportedError
from .geometry import (
    COORDINATE_LIMIT,
    DEFAULT_MAX_VERTICES,
    CagingObject,
    check_coordinates,
    make_object,
    ring_topology,
)
from .models import SQUEEZE_METHODS, STRETCH_METHOD, CageModel, model_class
from .predicates import EdgeGrid, build_edge_grid, strictly_inside

if TYPE_CHECKING:
    from .analysis3d import MeshAnalysis
    from .paths import PathCheckResult
    from .plan import PathPlan

__all__ = ["Analysis", "QueryResult", "analyze", "FORMAT_VERSION", "METHODS"]

#: Bump whenever artifacts or answers change: it is part of the service's content hash.
FORMAT_VERSION = 4

#: The maximal-cage (squeeze) methods of :func:`analyze`, the default first (models in :mod:`solver.models`).
METHODS = SQUEEZE_METHODS

Progress = Callable[[float, str], None] | None


@dataclass(frozen=True, eq=False)
class QueryResult:
    """Per-configuration answers, one array entry per configuration (the product's field names)."""

    separation: np.ndarray
    in_collision: np.ndarray
    d_plus: np.ndarray
    squeeze_caged: np.ndarray
    maximal_cage_id: np.ndarray
    d_minus: np.ndarray
    stretch_caged: np.ndarray
    minimal_cage_id: np.ndarray
    #: A finger in a hole (or on its boundary), the other not in collision: caged by both problems with
    #: null d values and cage ids; the object cannot escape whatever the other finger does.
    trapped: np.ndarray

    def __len__(self) -> int:
        return int(self.separation.shape[0])

    def to_records(self) -> list[dict[str, Any]]:
        """JSON-ready rows: NaN becomes None, cage id -1 becomes None."""
        cols = {f.name: getattr(self, f.name).tolist() for f in fields(self)}
        rows = []
        for k in range(len(self)):
            row: dict[str, Any] = {}
            for name, col in cols.items():
                x = col[k]
                if isinstance(x, float) and math.isnan(x) or name.endswith("_cage_id") and x < 0:
                    x = None
                row[name] = x
            rows.append(row)
        return rows


class Analysis:
    """Every maximal and minimal cage of an object, and the data to answer queries about it."""

    def __init__(
        self,
        obj: CagingObject,
        grid: EdgeGrid,
        method: str,
        squeeze: CageModel | None,
        stretch: CageModel | None,
        timings: dict[str, float] | None = None,
        material: EdgeGrid | None = None,
    ) -> None:
        self.object = obj
        self.grid = grid
        #: The edge grid of the object with its holes (None without holes): the collision test; ``grid`` is
        #: that of the filled object, which the caging models read.
        self.material = material if material is not None or not obj.n_holes else material_grid(obj)
        self.method = method
        self.squeeze = squeeze
        self.stretch = stretch
        self.timings = dict(timings or {})

    @property
    def finger_radius(self) -> float:
        return self.object.finger_radius

    @property
    def maximal_cages(self) -> CageTable:
        """The maximal cages, strongest first (an empty table when ``maximal=False``)."""
        return self.squeeze.cages if self.squeeze is not None else CageTable.empty("maximal")

    @property
    def minimal_cages(self) -> CageTable:
        """The minimal cages, strongest first (an empty table when ``minimal=False``)."""
        return self.stretch.cages if self.stretch is not None else CageTable.empty("minimal")

    @property
    def counts(self) -> dict[str, int]:
        return {"maximal_cages": len(self.maximal_cages), "minimal_cages": len(self.minimal_cages)}

    @property
    def dim(self) -> int:
        """The dimension of configurations' points: 2 (3 for a :class:`solver.MeshAnalysis`)."""
        return 2

    @property
    def n_vertices(self) -> int:
        return self.object.n_vertices

    @property
    def n_polygons(self) -> int:
        return self.object.n_polygons

    def squeeze_cells_for(self, u: tuple[float, float]) -> list[tuple[np.ndarray, float, int]]:
        """Convex method only: cells B with δ of the piece (cell(u), B) and its cage id (see ConvexSqueeze)."""
        if self.method != "convex" or self.squeeze is None:
            raise InvalidArgumentError("exact squeeze regions need the convex method with maximal cages analysed")
        return self.squeeze.squeeze_cells_for(u)  # type: ignore[attr-defined]

    @property
    def n_holes(self) -> int:
        return self.object.n_holes

    def classify(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Per point (N, 2): is it strictly inside the material (a finger there is in collision), and is it in
        a hole, its boundary included (a finger there is trapped)?"""
        P = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        filled = strictly_inside(self.grid, P)
        if self.material is None:
            return filled, np.zeros(len(P), dtype=bool)
        material = strictly_inside(self.material, P)
        return material, filled & ~material

    def query(self, u: Any, v: Any = None) -> QueryResult:
        """Answer configurations: ``query(U, V)`` with (N, 2) arrays, or ``query(C)`` with C of shape (N, 2, 2).

        A configuration with a finger in a hole (and none in collision) is ``trapped``: caged by both problems,
        d values and cage ids null. With both fingers outside the holes the answers are those of the object
        with its holes filled (``self.grid``), which the fingers cannot enter."""
        U, V = _configurations(u, v)
        w = np.hypot(U[:, 0] - V[:, 0], U[:, 1] - V[:, 1])
        cu, hu = self.classify(U)
        cv, hv = self.classify(V)
        hit = cu | cv
        trapped = ~hit & (hu | hv)
        free = np.flatnonzero(~hit & ~trapped)
        Uf, Vf = U[free], V[free]
        n = len(U)
        d_plus = np.full(n, np.nan)
        d_minus = np.full(n, np.nan)
        max_id = np.full(n, -1, dtype=np.int64)
        min_id = np.full(n, -1, dtype=np.int64)
        if self.squeeze is not None and len(free):
            d_plus[free], max_id[free] = self.squeeze.query(self.grid, Uf, Vf)
        if self.stretch is not None and len(free):
            d_minus[free], min_id[free] = self.stretch.query(self.grid, Uf, Vf)
        # caged exactly when a cage holds the configuration (the models answer d = w where the id is -1)
        return QueryResult(
            w, hit, d_plus, (max_id >= 0) | trapped, max_id, d_minus, (min_id >= 0) | trapped, min_id, trapped
        )

    def check_paths(self, paths: Any, offsets: Any = None) -> PathCheckResult:
        """Exact verdicts for motions: does each path of waypoints keep the object caged the whole way?

        ``paths``: a list of (K_i, 2, 2) waypoint arrays ``[[[ux, uy], [vx, vy]], ...]`` (between consecutive
        waypoints both fingers move linearly with one parameter t ∈ [0, 1]), a (P, K, 2, 2) array, or one flat
        (S, 2, 2) array with ``offsets`` (P + 1,). Returns per path ``collision_free`` and, per analysed problem,
        ``caged_throughout``, the cage, the first violation (segment, t, u, v, reason) and the least margin
        with where it occurs — exact, not sampled (:mod:`solver.paths`). Malformed input raises
        :class:`InvalidConfigurationError` naming the path and the waypoint.
        """
        from .paths import check_paths

        return check_paths(self, paths, offsets)

    def plan_path(self, start: Any, goal: Any, problem: str = "squeeze") -> PathPlan:
        """A collision-free path from ``start`` to ``goal`` (each [[ux, uy], [vx, vy]]) that keeps the object
        caged throughout, with the largest margin, checked by :meth:`check_paths` — or the reason there is none
        (:mod:`solver.plan`). ``problem`` is ``"squeeze"`` (maximal cages) or ``"stretch"`` (minimal cages)."""
        from .plan import plan_path

        return plan_path(self, start, goal, problem)

    # --- (de)serialisation ------------------------------------------------------------------------------

    def to_bytes(self) -> bytes:
        """A self-contained, pickle-free, memory-mappable artifact of this analysis."""
        obj = self.object
        arrays = {"obj_vertices": obj.vertices, "obj_offsets": obj.offsets}
        arrays.update({f"grid_{k}": v for k, v in self.grid.arrays().items()})
        if self.material is not None:
            rings = obj.hole_rings()
            arrays["obj_hole_vertices"] = np.concatenate(rings)
            arrays["obj_hole_offsets"] = np.cumsum([0] + [len(r) for r in rings]).astype(np.int64)
            arrays["obj_hole_polygon"] = np.repeat(np.arange(obj.n_polygons), [len(h) for h in obj.holes])
            arrays.update({f"material_{k}": v for k, v in self.material.arrays().items()})
        if self.squeeze is not None:
            arrays.update(self.squeeze.arrays())
        if self.stretch is not None:
            arrays.update(self.stretch.arrays())
        meta = {
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "finger_radius": obj.finger_radius,
            "maximal": self.squeeze is not None,
            "minimal": self.stretch is not None,
            "timings": self.timings,
        }
        return artifact.dump(meta, arrays)

    @classmethod
    def from_bytes(cls, data: Any) -> Analysis:
        """Load an artifact written by :meth:`to_bytes` (zero-copy from bytes, memoryview or mmap)."""
        meta, a = artifact.load(data)
        if meta.get("format_version") != FORMAT_VERSION:
            raise ArtifactError(f"artifact format {meta.get('format_version')} != solver format {FORMAT_VERSION}")
        if meta.get("method") not in METHODS:
            raise ArtifactError(f"artifact has unknown method {meta.get('method')!r}")
        off = a["obj_offsets"]
        verts = a["obj_vertices"]
        polygons = tuple(verts[off[i] : off[i + 1]] for i in range(len(off) - 1))
        holes: list[list[np.ndarray]] = [[] for _ in polygons]
        material = None
        if "obj_hole_vertices" in a:
            hoff, hverts = a["obj_hole_offsets"], a["obj_hole_vertices"]
            for k, i in enumerate(a["obj_hole_polygon"].tolist()):
                holes[i].append(hverts[hoff[k] : hoff[k + 1]])
            material = EdgeGrid.from_arrays({k[9:]: v for k, v in a.items() if k.startswith("material_")})
        obj = CagingObject(polygons, meta["finger_radius"], tuple(tuple(h) for h in holes))
        grid = EdgeGrid.from_arrays({k[5:]: v for k, v in a.items() if k.startswith("grid_")})
        squeeze = model_class(meta["method"]).from_arrays(a) if meta["maximal"] else None
        stretch = model_class(STRETCH_METHOD).from_arrays(a) if meta["minimal"] else None
        return cls(obj, grid, meta["method"], squeeze, stretch, meta.get("timings"), material)


def material_grid(obj: CagingObject) -> EdgeGrid:
    """The edge grid of an object with holes over its outer and hole rings: strictly inside is the material."""
    vertices, nxt, prv, _, _ = ring_topology([*obj.polygons, *obj.hole_rings()])
    return build_edge_grid(vertices, nxt, prv, obj.tol)  # exact parity over every ring: the material


def _configurations(u: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
    try:
        if v is None:
            C = np.asarray(u, dtype=np.float64)
            if C.ndim != 3 or C.shape[1:] != (2, 2):
                raise InvalidConfigurationError(
                    f"configurations must have shape (N, 2, 2) as [[[ux, uy], [vx, vy]], ...], got {C.shape}"
                )
            U, V = C[:, 0, :], C[:, 1, :]
        else:
            U = np.asarray(u, dtype=np.float64).reshape(-1, 2) if np.ndim(u) == 1 else np.asarray(u, np.float64)
            V = np.asarray(v, dtype=np.float64).reshape(-1, 2) if np.ndim(v) == 1 else np.asarray(v, np.float64)
            if U.ndim != 2 or U.shape[1] != 2 or U.shape != V.shape:
                raise InvalidConfigurationError(f"u and v must both have shape (N, 2), got {U.shape} and {V.shape}")
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InvalidConfigurationError):
            raise
        raise InvalidConfigurationError(f"configurations must be numbers: {exc}") from None
    bad = ~(np.isfinite(U).all(axis=1) & np.isfinite(V).all(axis=1))
    if bad.any():
        raise InvalidConfigurationError("coordinates must be finite (no NaN or inf)", index=int(np.argmax(bad)))
    far = check_coordinates(np.concatenate([U, V], axis=1))
    if far >= 0:
        raise InvalidConfigurationError(
            f"a finger coordinate is beyond the input range (|coordinate| <= {COORDINATE_LIMIT:g}): overflow",
            index=far,
        )
    return np.ascontiguousarray(U), np.ascontiguousarray(V)


def _is_mesh(x: Any) -> bool:
    """A 3D object: a :class:`solver.Mesh`, the JSON form ``{"mesh": ...}``, or the path of a mesh file."""
    mesh_module = sys.modules.get("solver.mesh")  # never imported: nothing can be a Mesh yet
    if mesh_module is not None and isinstance(x, mesh_module.Mesh):
        return True
    if isinstance(x, dict):
        return "mesh" in x
    if isinstance(x, str | os.PathLike):
        from .mesh import MESH_FILE_TYPES

        return os.path.splitext(os.fspath(x))[1].lstrip(".").lower() in MESH_FILE_TYPES
    return False


def analyze(
    polygons: Any,
    finger_radius: float = 0.0,
    *,
    holes: Any = None,
    method: str = "convex",
    maximal: bool = True,
    minimal: bool | None = None,
    max_vertices: int | None = None,
    max_faces: int | None = None,
    progress: Progress = None,
) -> Analysis | MeshAnalysis:
    """Compute every maximal cage (unless ``maximal=False``) and minimal cage (unless ``minimal=False``).

    ``method`` chooses the squeeze algorithm: ``"convex"`` (convex-cell pairs, Ch. VII, the default) or
    ``"edges"`` (edge pairs, Ch. IV–V); both give the same d⁺. ``progress(fraction, stage)`` is called as
    the work proceeds. ``max_vertices`` defaults to :data:`solver.DEFAULT_MAX_VERTICES`. ``holes``: per
    polygon a list of hole rings (see :func:`solver.make_object`); the cages are those of the filled object.

    A 3D object — a :class:`solver.Mesh`, ``{"mesh": {"vertices", "faces"}, "finger_radius"}`` or the path of
    an STL, OBJ, PLY, glTF/GLB file — is analysed by :func:`solver.analyze_mesh` (convex cells) and gives a
    :class:`solver.MeshAnalysis`: maximal cages only, so ``minimal`` (by default: every problem the object
    has) must not be True for it (:class:`~solver.errors.UnsupportedError`); ``max_faces`` and
    ``max_vertices`` default to the mesh limits.
    """
    if _is_mesh(polygons):
        from .analysis3d import analyze_mesh
        from .mesh import DEFAULT_MAX_FACES, DEFAULT_MAX_MESH_VERTICES

        if holes is not None:
            raise UnsupportedError("holes are given with polygons; a mesh's cavities are part of its faces")
        if method != "convex":
            raise UnsupportedError(f"meshes are analysed by convex cells only (method 'convex'), not {method!r}")
        return analyze_mesh(
            polygons, finger_radius, maximal=maximal, minimal=bool(minimal), progress=progress,
            max_faces=DEFAULT_MAX_FACES if max_faces is None else max_faces,
            max_vertices=DEFAULT_MAX_MESH_VERTICES if max_vertices is None else max_vertices,
        )  # fmt: skip
    if method not in METHODS:
        raise InvalidArgumentError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    minimal = True if minimal is None else minimal
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    limit = DEFAULT_MAX_VERTICES if max_vertices is None else max_vertices
    obj = make_object(polygons, finger_radius, holes=holes, max_vertices=limit)
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    timings["prepare"] = time.perf_counter() - t0

    def stage(lo: float, hi: float) -> Progress:
        if progress is None:
            return None
        return lambda f, s: progress(lo + (hi - lo) * min(1.0, max(0.0, f)), s)

    if progress:
        progress(0.02, "validated")
    split = 0.6 if (maximal and minimal) else 1.0
    squeeze = stretch = None
    if maximal:
        t0 = time.perf_counter()
        squeeze = model_class(method).build(obj, grid, stage(0.02, split))
        timings["maximal"] = time.perf_counter() - t0
    if minimal:
        t0 = time.perf_counter()
        stretch = model_class(STRETCH_METHOD).build(obj, grid, stage(split if maximal else 0.02, 1.0))
        timings["minimal"] = time.perf_counter() - t0
    for model in (squeeze, stretch):
        if model is not None:
            timings.update({k: float(v) for k, v in model.timings.items() if k not in timings})
    if progress:
        progress(1.0, "done")
    return Analysis(obj, grid, method, squeeze, stretch, timings)
