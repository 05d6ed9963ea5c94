"""Caging regions of the second finger around a 3D mesh, exact, and their export as triangle meshes.

With the first finger at u in cell A, d⁺(u, v) = max(|u − v|, δ_AB) for every v in cell B (thesis VII: the
piece A × B is convex), so the squeeze-caging region of the second finger is exactly the union over the cells B
whose piece (A, B) cages of B ∩ ball(u, δ_AB) (open ball: caged means |u − v| < d⁺). :class:`MeshCagingRegion`
holds that description (cells, radii, cage ids) and answers membership exactly; :meth:`MeshCagingRegion.to_mesh`
tessellates it (manifold3d booleans of each convex cell with an inscribed geodesic sphere whose faces lie within
``tolerance`` of the ball; the cells' flat faces are exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import MissingDependencyError
from .predicates3d import hull_distance

__all__ = ["MeshCagingRegion", "caging_region_3d", "DEFAULT_REGION_TOLERANCE_REL"]

#: Default tessellation tolerance of exported balls: this fraction of the mesh's bounding-box diagonal.
DEFAULT_REGION_TOLERANCE_REL = 1e-3


@dataclass(frozen=True, eq=False)
class MeshCagingRegion:
    """Where the second finger cages the object for a first finger at ``u``: ∪ cell[k] ∩ ball(u, d_plus[k]).

    ``cells``, ``d_plus`` and ``cage_id`` are parallel arrays (only pieces that cage and whose ball meets the
    cell); ``first_cell`` is the cell of u.
    """

    u: np.ndarray
    first_cell: int
    cells: np.ndarray
    d_plus: np.ndarray
    cage_id: np.ndarray
    analysis: Any

    def __len__(self) -> int:
        return int(len(self.cells))

    def contains(self, points: Any) -> np.ndarray:
        """Exactly (point location and the open ball): is a second finger at each point caging?"""
        V = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        res = self.analysis.query(np.repeat(self.u[None, :], len(V), axis=0), V)
        return np.asarray(res.squeeze_caged)

    def cell_polytope(self, c: int, reach: float) -> np.ndarray:
        """Vertices of cell c; an unbounded cone is cut far enough to hold every point within ``reach`` of u."""
        cx = self.analysis.squeeze.cells
        if c < cx.n_inner:
            return cx.cell_vertices(c)
        scale = max(6.0, (float(np.linalg.norm(self.u - cx.center)) + reach) / cx.half + 1.0)
        return cx.outer_cell_vertices(c - cx.n_inner, scale)

    def to_mesh(self, tolerance: float | None = None, by_cage: bool = False):
        """The region as a closed triangle mesh ``(vertices (n, 3), faces (m, 3))`` (or, with ``by_cage``, a
        dict cage id -> mesh). Balls are geodesic spheres inscribed in the exact ball with every point of their
        surface within ``tolerance`` (default :data:`DEFAULT_REGION_TOLERANCE_REL` × the mesh diagonal)."""
        try:
            import manifold3d
        except ImportError:  # pragma: no cover - exercised only without the extra
            raise MissingDependencyError("manifold3d", "3d", "exporting caging regions as meshes") from None
        tol = tolerance if tolerance is not None else DEFAULT_REGION_TOLERANCE_REL * self.analysis.mesh.scale
        groups: dict[int, list] = {}
        for c, d, cid in zip(self.cells.tolist(), self.d_plus.tolist(), self.cage_id.tolist(), strict=True):
            hull = manifold3d.Manifold.hull_points(np.ascontiguousarray(self.cell_polytope(c, d)))
            seg = _segments(d, tol)
            ball = manifold3d.Manifold.sphere(d, seg).translate(tuple(float(x) for x in self.u))
            part = hull ^ ball
            if not part.is_empty():
                groups.setdefault(int(cid), []).append(part)

        def mesh_of(parts: list) -> tuple[np.ndarray, np.ndarray]:
            if not parts:
                return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
            m = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add) if len(parts) > 1 else parts[0]
            mm = m.to_mesh64() if hasattr(m, "to_mesh64") else m.to_mesh()
            return np.asarray(mm.vert_properties, dtype=np.float64)[:, :3], np.asarray(mm.tri_verts, dtype=np.int64)

        if by_cage:
            return {cid: mesh_of(parts) for cid, parts in sorted(groups.items())}
        return mesh_of([p for parts in groups.values() for p in parts])


def _segments(radius: float, tol: float) -> int:
    """Segments along a diameter so that an inscribed polygon's sagitta r(1 − cos(π/n)) is at most tol."""
    if tol <= 0 or tol >= radius:
        return 8
    n = math.ceil(math.pi / math.acos(1.0 - tol / radius))
    return int(min(512, max(8, 4 * math.ceil(n / 4))))


def caging_region_3d(analysis: Any, u: Any) -> MeshCagingRegion:
    """The exact squeeze-caging region of the second finger for a first finger at u (see the module doc)."""
    a, B, delta, cid = analysis.squeeze_cells_for(u)
    P = np.asarray(u, dtype=np.float64).reshape(1, 3)
    cx = analysis.squeeze.cells
    keep = []
    out = np.empty(6)
    for b in np.flatnonzero(cid >= 0).tolist():
        Q = cx.cell_vertices(b) if b < cx.n_inner else cx.outer_cell_vertices(b - cx.n_inner, 6.0)
        d = hull_distance(P, np.ascontiguousarray(Q), analysis.mesh.slack, out)
        if d < 0 or d < delta[b]:  # uncertified: keep (the export decides emptiness)
            keep.append(b)
    k = np.array(keep, dtype=np.int64)
    return MeshCagingRegion(P[0], a, k, delta[k], cid[k], analysis)
