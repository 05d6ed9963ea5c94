"""Closed triangle meshes for the 3D tests and benchmarks, built from formulas (no files, no repair).

Each returns ``(vertices (n, 3), faces (m, 3))`` with faces counter-clockwise seen from outside. Analytic
values (derivations in ``tests/test_mesh3d_analytic.py``):

- :func:`biconcave_disc`: fingers in the two dimples have d⁺ = the rim thickness (1.0 by default);
- :func:`pocket_plate`: a plate of thickness ``T`` with a pocket in each face; fingers in the two pockets have
  d⁺ = T when the rim is at least T wide (and a far through-hole does not change it);
- :func:`box` and :func:`icosphere`: convex, no cage anywhere.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["biconcave_disc", "pocket_plate", "box", "icosphere", "subdivide", "combine", "transform"]


def _quad(a: int, b: int, c: int, d: int) -> list[list[int]]:
    return [[a, b, c], [a, c, d]]


def biconcave_disc(
    n_theta: int = 16, n_rings: int = 3, radius: float = 2.0, thickness: float = 1.0, centre: float = 0.2,
    dimple_radius: float = 1.5,
) -> tuple[np.ndarray, np.ndarray]:
    """A polygonal disc (``n_theta`` sides) of the given rim thickness with a spherical dimple in each face
    leaving ``centre`` at the middle; the dimple meets the flat face at ``dimple_radius``."""
    half = thickness / 2
    depth = half - centre / 2
    rho_s = (dimple_radius**2 + depth**2) / (2 * depth)  # radius of the dimple's sphere
    th = 2 * math.pi * np.arange(n_theta) / n_theta
    rings = [dimple_radius * k / n_rings for k in range(1, n_rings + 1)] + [radius]

    def z_of(rho: float) -> float:
        if rho >= dimple_radius:
            return half
        return centre / 2 + rho_s - math.sqrt(rho_s**2 - rho**2)

    V: list[list[float]] = []
    F: list[list[int]] = []
    ids = {}
    for side, sgn in (("top", 1.0), ("bot", -1.0)):
        ids[side, -1] = len(V)
        V.append([0.0, 0.0, sgn * centre / 2])
        for k, rho in enumerate(rings):
            ids[side, k] = len(V)
            z = half if k >= n_rings - 1 else z_of(rho)
            for t in th:
                V.append([rho * math.cos(t), rho * math.sin(t), sgn * z])
    n = n_theta
    for side, up in (("top", True), ("bot", False)):
        c = ids[side, -1]
        r0 = ids[side, 0]
        for j in range(n):
            tri = [c, r0 + j, r0 + (j + 1) % n]
            F.append(tri if up else tri[::-1])
        for k in range(len(rings) - 1):
            a0, b0 = ids[side, k], ids[side, k + 1]
            for j in range(n):
                q = _quad(a0 + j, b0 + j, b0 + (j + 1) % n, a0 + (j + 1) % n)
                F.extend(q if up else [t[::-1] for t in q])
    t0, b0 = ids["top", len(rings) - 1], ids["bot", len(rings) - 1]
    for j in range(n):
        F.extend(_quad(t0 + j, b0 + j, b0 + (j + 1) % n, t0 + (j + 1) % n))
    return np.array(V, dtype=np.float64), np.array(F, dtype=np.int64)


def _grid_quad(P00, P10, P11, P01, k: int, V: list, F: list, index: dict) -> None:
    """Add the planar quad P00→P10→P11→P01 (CCW seen from outside) split into a k×k grid of triangle pairs."""
    P00, P10, P11, P01 = (np.asarray(p, dtype=np.float64) for p in (P00, P10, P11, P01))

    def vid(i: int, j: int) -> int:
        s, t = i / k, j / k
        p = (1 - s) * (1 - t) * P00 + s * (1 - t) * P10 + s * t * P11 + (1 - s) * t * P01
        key = tuple(np.round(p, 12))
        if key not in index:
            index[key] = len(V)
            V.append(p.tolist())
        return index[key]

    for i in range(k):
        for j in range(k):
            F.extend(_quad(vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)))


def _boxes_mesh(cells: np.ndarray, xs: np.ndarray, ys: np.ndarray, zs: np.ndarray, k: int):
    """The boundary of a union of grid boxes (cells[i, j, l] True = solid) as CCW quads split k×k."""
    V: list = []
    F: list = []
    index: dict = {}
    nx, ny, nz = cells.shape

    def solid(i, j, l):
        return 0 <= i < nx and 0 <= j < ny and 0 <= l < nz and cells[i, j, l]

    for i in range(nx):
        for j in range(ny):
            for l in range(nz):
                if not cells[i, j, l]:
                    continue
                x0, x1, y0, y1, z0, z1 = xs[i], xs[i + 1], ys[j], ys[j + 1], zs[l], zs[l + 1]
                if not solid(i - 1, j, l):
                    _grid_quad([x0, y0, z0], [x0, y0, z1], [x0, y1, z1], [x0, y1, z0], k, V, F, index)
                if not solid(i + 1, j, l):
                    _grid_quad([x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1], k, V, F, index)
                if not solid(i, j - 1, l):
                    _grid_quad([x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1], k, V, F, index)
                if not solid(i, j + 1, l):
                    _grid_quad([x0, y1, z0], [x0, y1, z1], [x1, y1, z1], [x1, y1, z0], k, V, F, index)
                if not solid(i, j, l - 1):
                    _grid_quad([x0, y0, z0], [x0, y1, z0], [x1, y1, z0], [x1, y0, z0], k, V, F, index)
                if not solid(i, j, l + 1):
                    _grid_quad([x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1], k, V, F, index)
    return np.array(V), np.array(F, dtype=np.int64)


def pocket_plate(
    T: float = 1.0, t: float = 0.2, a: float = 1.0, b: float = 3.0, k: int = 1, hole: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """A square plate |x|, |y| <= b, |z| <= T/2 with a square pocket |x|, |y| <= a in each face leaving a
    membrane of thickness t; ``hole`` adds a square through-hole near a corner (genus 1). Faces are split k×k.

    Built from grid boxes so that coplanar neighbours share their vertices (a conforming, closed mesh).
    """
    h = (b - a) / 2 if not hole else (b - a) / 3
    xs = np.array([-b, -a, a, a + h, a + 2 * h, b]) if hole else np.array([-b, -a, a, b])
    ys = xs.copy()
    zs = np.array([-T / 2, -t / 2, t / 2, T / 2])
    nx = len(xs) - 1
    cells = np.ones((nx, nx, 3), dtype=bool)
    ia = int(np.searchsorted(xs, -a))
    cells[ia, ia, 0] = False
    cells[ia, ia, 2] = False
    if hole:
        cells[3, 3, :] = False
    # the grid boxes of the rim are merged faces-wise by the vertex index; split faces for resolution k
    return _boxes_mesh(cells, xs, ys, zs, k)


def box(size=(1.0, 1.0, 1.0), k: int = 1) -> tuple[np.ndarray, np.ndarray]:
    sx, sy, sz = (s / 2 for s in size)
    return _boxes_mesh(np.ones((1, 1, 1), bool), np.array([-sx, sx]), np.array([-sy, sy]), np.array([-sz, sz]), k)


def icosphere(subdivisions: int = 1, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    p = (1 + math.sqrt(5)) / 2
    V = np.array(
        [[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p], [0, -1, -p], [0, 1, -p],
         [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], dtype=np.float64,
    )  # fmt: skip
    F = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64,
    )  # fmt: skip
    V = V / np.linalg.norm(V, axis=1)[:, None]
    for _ in range(subdivisions):
        V, F = subdivide(V, F)
        V = V / np.linalg.norm(V, axis=1)[:, None]
    return V * radius, F


def subdivide(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split every face into four at its edge midpoints (the surface is unchanged)."""
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(edges, axis=0, return_inverse=True)
    mid = len(V) + inv.reshape(3, -1).T  # (m, 3): midpoint of edges 01, 12, 20
    V2 = np.concatenate([V, (V[uniq[:, 0]] + V[uniq[:, 1]]) / 2])
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    ab, bc, ca = mid[:, 0], mid[:, 1], mid[:, 2]
    F2 = np.concatenate([np.stack(x, axis=1) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return V2, F2


def combine(*meshes: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    Vs, Fs, base = [], [], 0
    for V, F in meshes:
        Vs.append(V)
        Fs.append(F + base)
        base += len(V)
    return np.concatenate(Vs), np.concatenate(Fs)


def transform(V: np.ndarray, R: np.ndarray | None = None, t=(0.0, 0.0, 0.0), s: float = 1.0) -> np.ndarray:
    """s · R · v + t for every vertex."""
    R = np.eye(3) if R is None else R
    return s * V @ R.T + np.asarray(t, dtype=np.float64)
