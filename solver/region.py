"""Caging regions of the second finger: with the first finger fixed at ``u``, where can the second one go?

For a fixed ``u`` the squeeze region is the set of positions ``v`` with ``(u, v)`` squeeze-caged
(w < d⁺) and the stretch region those with ``(u, v)`` stretch-caged (w > d⁻). :func:`caging_region`
answers both on a raster of cell centres with one batched :meth:`Analysis.query` (every cell's value is the
solver's exact answer at its centre), traces polygons from the raster (exact unions of raster cells), and,
for the convex-partition method, builds the exact squeeze region: in a piece R_A × R_B of two convex cells
d⁺(u, v) = max(w, δ_AB) (thesis VII.1), so with u ∈ R_A the region is the union over cells B of
B ∩ disk(u, δ_AB).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon

from .analysis import Analysis, QueryResult
from .errors import InvalidConfigurationError

__all__ = [
    "CagingRegion",
    "RegionPiece",
    "caging_region",
    "default_bounds",
    "DEFAULT_RESOLUTION",
    "MAX_RESOLUTION",
    "DEFAULT_ARC_TOLERANCE_REL",
    "DEFAULT_MARGIN",
]

#: Cells along the longer side of the raster.
DEFAULT_RESOLUTION = 128
#: Largest accepted resolution (the raster then holds at most MAX_RESOLUTION² points).
MAX_RESOLUTION = 1024
#: The exact squeeze region's circular arcs are replaced by inscribed chords whose sagitta is at most this
#: fraction of the object's bounding-box diagonal: the polygons lie inside the exact (open) region and every
#: point of it is within that distance of them. Straight boundaries (cell edges) are exact.
DEFAULT_ARC_TOLERANCE_REL = 1e-4
#: Default raster bounds: the object's bounding box grown by this fraction of its longer side on every side.
DEFAULT_MARGIN = 0.15

_MAX_QUAD_SEGS = 1024


@dataclass(frozen=True, eq=False)
class RegionPiece:
    """One part of a caging region where a single cage and a single value hold.

    ``kind`` is ``"squeeze"`` (``value`` is d⁺, ``cage_id`` a maximal cage) or ``"stretch"`` (``value`` is d⁻,
    ``cage_id`` a minimal cage). ``geometry`` is a shapely (Multi)Polygon in object coordinates. A ``trapped``
    piece is caged because a finger is in a hole: no cage, ``cage_id`` -1 and ``value`` NaN.
    """

    kind: str
    cage_id: int
    value: float
    geometry: Polygon | MultiPolygon
    trapped: bool = False

    @property
    def area(self) -> float:
        return float(self.geometry.area)

    def polygons(self) -> list[list[list[list[float]]]]:
        """The geometry as a list of polygons, each a list of rings (exterior first, then holes), each a
        list of ``[x, y]`` (closed: the first point is repeated at the end, as in GeoJSON)."""
        parts = self.geometry.geoms if isinstance(self.geometry, MultiPolygon) else [self.geometry]
        out = []
        for p in parts:
            if p.is_empty:
                continue
            rings = [p.exterior, *p.interiors]
            out.append([np.asarray(r.coords, dtype=np.float64).tolist() for r in rings])
        return out

    def to_dict(self) -> dict[str, Any]:
        key = "d_plus" if self.kind == "squeeze" else "d_minus"
        cage_key = "maximal_cage_id" if self.kind == "squeeze" else "minimal_cage_id"
        return {
            "kind": self.kind,
            cage_key: None if self.cage_id < 0 else self.cage_id,
            key: _json_float(self.value),
            "trapped": self.trapped,
            "area": self.area,
            "polygons": self.polygons(),
        }


@dataclass(frozen=True, eq=False)
class CagingRegion:
    """The caging regions of the second finger for a fixed first finger ``u``.

    The raster has ``ny × nx`` square cells of side ``cell`` covering ``bounds`` (xmin, ymin, xmax, ymax);
    row ``i``, column ``j`` is the cell centred at ``(xs[j], ys[i])``. The per-cell arrays, of shape
    ``(ny, nx)``, are the fields of :class:`QueryResult` for ``(u, centre)``. ``squeeze`` and ``stretch``
    are the caged cells grouped by (cage, value) and traced into polygons: exact unions of raster cells.
    ``exact_squeeze`` is the exact squeeze region (convex-partition method only, else None), its circular
    arcs approximated within ``arc_tolerance``.
    """

    u: tuple[float, float]
    bounds: tuple[float, float, float, float]
    cell: float
    xs: np.ndarray
    ys: np.ndarray
    in_collision: np.ndarray
    separation: np.ndarray
    d_plus: np.ndarray
    squeeze_caged: np.ndarray
    maximal_cage_id: np.ndarray
    d_minus: np.ndarray
    stretch_caged: np.ndarray
    minimal_cage_id: np.ndarray
    trapped: np.ndarray
    squeeze: list[RegionPiece]
    stretch: list[RegionPiece]
    exact_squeeze: list[RegionPiece] | None
    arc_tolerance: float | None

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``: rows (increasing y) by columns (increasing x)."""
        return int(self.ys.size), int(self.xs.size)

    def points(self) -> np.ndarray:
        """Cell centres, shape ``(ny * nx, 2)``, row-major (the order of the flattened arrays)."""
        return _centres(self.xs, self.ys)

    def to_dict(self, *, raster: bool = True) -> dict[str, Any]:
        """JSON-ready form; the raster arrays are flattened row-major (nan → None, -1 → None)."""
        ny, nx = self.shape
        out: dict[str, Any] = {
            "u": list(self.u),
            "grid": {
                "bounds": list(self.bounds),
                "cell": self.cell,
                "nx": nx,
                "ny": ny,
                "x0": float(self.xs[0]),
                "y0": float(self.ys[0]),
                "order": "row-major, rows of increasing y, cell centres x0 + j*cell, y0 + i*cell",
            },
            "counts": {
                "squeeze_caged": int(self.squeeze_caged.sum()),
                "stretch_caged": int(self.stretch_caged.sum()),
                "in_collision": int(self.in_collision.sum()),
                "trapped": int(self.trapped.sum()),
            },
            "squeeze": [p.to_dict() for p in self.squeeze],
            "stretch": [p.to_dict() for p in self.stretch],
            "exact_squeeze": None if self.exact_squeeze is None else [p.to_dict() for p in self.exact_squeeze],
            "arc_tolerance": self.arc_tolerance,
        }
        if raster:
            out["raster"] = {
                "in_collision": self.in_collision.ravel().tolist(),
                "squeeze_caged": self.squeeze_caged.ravel().tolist(),
                "stretch_caged": self.stretch_caged.ravel().tolist(),
                "trapped": self.trapped.ravel().tolist(),
                "d_plus": [_json_float(x) for x in self.d_plus.ravel()],
                "d_minus": [_json_float(x) for x in self.d_minus.ravel()],
                "maximal_cage_id": [None if c < 0 else int(c) for c in self.maximal_cage_id.ravel()],
                "minimal_cage_id": [None if c < 0 else int(c) for c in self.minimal_cage_id.ravel()],
            }
        return out


def caging_region(
    analysis: Analysis,
    u: Sequence[float] | np.ndarray,
    resolution: int = DEFAULT_RESOLUTION,
    bounds: Sequence[float] | None = None,
    *,
    exact: bool = True,
    arc_tolerance: float | None = None,
) -> CagingRegion:
    """The squeeze and stretch caging regions of the second finger with the first finger at ``u``.

    Parameters
    ----------
    analysis : Analysis
        An analyzed object.
    u : (2,) array-like
        The first finger.
    resolution : int
        Raster cells along the longer side of ``bounds`` (2 … MAX_RESOLUTION); cells are square.
    bounds : (xmin, ymin, xmax, ymax), optional
        The area to rasterize; default :func:`default_bounds`, grown further to contain ``u``. The raster is
        centred on it and may overhang it by under a cell.
    exact : bool
        Also build the exact squeeze region when ``analysis.method == "convex"``.
    arc_tolerance : float, optional
        Largest sagitta of the chords replacing arcs in the exact region; default
        DEFAULT_ARC_TOLERANCE_REL × the object's bounding-box diagonal.

    Raises
    ------
    InvalidConfigurationError
        when ``u`` is not a finite point, lies strictly inside the object, or the resolution or bounds are
        unusable.

    Examples
    --------
    >>> import solver
    >>> a = solver.analyze([[[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]]])
    >>> r = caging_region(a, (1.5, 1.05), resolution=32)  # on the floor of the pocket
    >>> bool(r.squeeze_caged.any())
    True
    """
    uu = _point(u)
    res = _resolution(resolution)
    box = _bounds(analysis, uu, bounds)
    xs, ys, cell, box = _grid(box, res)
    pts = _centres(xs, ys)
    n = len(pts)
    # One batched query; the extra configuration (u, u) is in collision exactly when u is.
    vs = np.vstack([pts, uu[None, :]])
    us = np.broadcast_to(uu, vs.shape)
    q = analysis.query(us, vs)
    if bool(q.in_collision[n]):
        raise InvalidConfigurationError(f"the first finger u = ({uu[0]:g}, {uu[1]:g}) is inside the object")
    shape = (ys.size, xs.size)

    def field(name: str) -> np.ndarray:
        a = np.asarray(getattr(q, name))[:n].reshape(shape)
        a.setflags(write=False)
        return a

    f = {name: field(name) for name in _FIELDS}
    t = f["trapped"]
    squeeze = _trace("squeeze", f["squeeze_caged"], f["maximal_cage_id"], f["d_plus"], t, box[0], box[1], cell)
    stretch = _trace("stretch", f["stretch_caged"], f["minimal_cage_id"], f["d_minus"], t, box[0], box[1], cell)
    exact_pieces: list[RegionPiece] | None = None
    tol: float | None = None
    if exact and analysis.method == "convex":
        tol = float(arc_tolerance) if arc_tolerance is not None else DEFAULT_ARC_TOLERANCE_REL * analysis.object.scale
        if not (math.isfinite(tol) and tol > 0):
            raise InvalidConfigurationError(f"arc_tolerance must be finite and > 0, got {arc_tolerance!r}")
        exact_pieces = exact_squeeze_region(analysis, uu, tol, box, trapped=bool(q.trapped[n]))
    return CagingRegion(
        u=(float(uu[0]), float(uu[1])),
        bounds=box,
        cell=cell,
        xs=xs,
        ys=ys,
        squeeze=squeeze,
        stretch=stretch,
        exact_squeeze=exact_pieces,
        arc_tolerance=tol,
        **f,
    )


def exact_squeeze_region(
    analysis: Analysis,
    u: np.ndarray,
    arc_tolerance: float,
    bounds: tuple[float, float, float, float],
    *,
    trapped: bool = False,
) -> list[RegionPiece]:
    """The exact squeeze region for the convex-partition method: ∪_B B ∩ disk(u, δ_AB) over the cells B
    paired with u's cell A (thesis VII.1), grouped by (cage, δ). Disks are inscribed polygons with sagitta at
    most ``arc_tolerance``; a piece with δ = ∞ is clipped to ``bounds``.

    Holes: with u in a hole (``trapped``) every free v in ``bounds`` is caged (one trapped piece: the box less
    the material); with u outside, the cells B are the filled object's and the holes form one trapped piece."""
    box = shapely.box(*bounds)
    if trapped:
        return [RegionPiece("squeeze", -1, math.nan, _as_polygonal(box.difference(analysis.object.shapely())), True)]
    groups: dict[tuple[int, float], list[Polygon]] = {}
    pu = Point(float(u[0]), float(u[1]))
    for cell_polygon, delta, cage_id in analysis.squeeze_cells_for((float(u[0]), float(u[1]))):
        delta = float(delta)
        if not delta > 0 or int(cage_id) < 0:
            continue
        cell = Polygon(np.asarray(cell_polygon, dtype=np.float64))
        if math.isfinite(delta):
            if not cell.distance(pu) < delta:
                continue
            reach = pu.buffer(delta, quad_segs=_quad_segs(delta, arc_tolerance))
        else:
            reach = shapely.box(*bounds)
        piece = cell.intersection(reach)
        if piece.area > 0:
            groups.setdefault((int(cage_id), delta), []).append(piece)
    pieces = [
        RegionPiece("squeeze", cid, d, _as_polygonal(shapely.union_all(parts)))
        for (cid, d), parts in sorted(groups.items())
    ]
    if analysis.object.n_holes:
        holes = shapely.union_all([Polygon(r) for r in analysis.object.hole_rings()]).intersection(box)
        if holes.area > 0:
            pieces.append(RegionPiece("squeeze", -1, math.nan, _as_polygonal(holes), True))
    return pieces


# --- helpers -------------------------------------------------------------------------------------------

#: The per-point answers of a query, by name (the product's vocabulary), held by CagingRegion as rasters.
_FIELDS = tuple(f.name for f in dataclasses.fields(QueryResult))


def _trace(
    kind: str,
    mask: np.ndarray,
    cage: np.ndarray,
    value: np.ndarray,
    trapped: np.ndarray,
    x0: float,
    y0: float,
    cell: float,
) -> list[RegionPiece]:
    """Polygons of the caged cells, one piece per (cage, value) and one of the trapped cells: the union of the
    cells' squares, built from maximal horizontal runs of cells (exact on the raster; vertices on the raster's
    grid lines)."""
    caged = mask & ~trapped
    ids = cage[caged]
    vals = value[caged]
    keys = sorted({(int(c), float(d)) for c, d in zip(ids.tolist(), vals.tolist(), strict=True)})
    out = []
    for cid, d in keys:
        sel = caged & (cage == cid) & (value == d)
        out.append(RegionPiece(kind, cid, d, _cells_polygon(sel, x0, y0, cell)))
    if trapped.any():
        out.append(RegionPiece(kind, -1, math.nan, _cells_polygon(trapped, x0, y0, cell), True))
    return out


def _cells_polygon(mask: np.ndarray, x0: float, y0: float, cell: float) -> Polygon | MultiPolygon:
    """The union of the true cells of ``mask`` as a (Multi)Polygon with collinear vertices removed."""
    ny, nx = mask.shape
    pad = np.zeros((ny, nx + 2), dtype=np.int8)
    pad[:, 1:-1] = mask
    step = np.diff(pad, axis=1)
    rs, cs = np.nonzero(step == 1)  # runs start at column cs ...
    re, ce = np.nonzero(step == -1)  # ... and end before column ce, row-major so they pair up in order
    assert np.array_equal(rs, re)
    gx = x0 + np.arange(nx + 1) * cell
    gy = y0 + np.arange(ny + 1) * cell
    boxes = shapely.box(gx[cs], gy[rs], gx[ce], gy[rs + 1])
    merged = shapely.simplify(shapely.union_all(boxes), 0.0)
    return _as_polygonal(merged)


def _as_polygonal(geom: Any) -> Polygon | MultiPolygon:
    """The areal parts of a shapely geometry (intersections can leave parts of lower dimension)."""
    if isinstance(geom, Polygon | MultiPolygon):
        return geom.normalize()
    parts: list[Polygon] = []
    for g in getattr(geom, "geoms", []):
        if isinstance(g, Polygon):
            parts.append(g)
        elif isinstance(g, MultiPolygon):
            parts.extend(g.geoms)
    return MultiPolygon(parts).normalize()


def _quad_segs(radius: float, tol: float) -> int:
    """Segments per quarter circle so that the inscribed polygon's sagitta ``r(1 - cos(π/4q))`` is ≤ tol."""
    if tol >= radius:
        return 1
    half_angle = math.acos(1.0 - tol / radius)
    return int(min(_MAX_QUAD_SEGS, max(1, math.ceil(math.pi / (4.0 * half_angle)))))


def _centres(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _point(u: Sequence[float] | np.ndarray) -> np.ndarray:
    try:
        a = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidConfigurationError("u must be a point (x, y) of two numbers") from None
    if a.shape != (2,):
        raise InvalidConfigurationError(f"u must be a point (x, y), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidConfigurationError("u must have finite coordinates")
    return a


def _resolution(resolution: int) -> int:
    if isinstance(resolution, bool) or not isinstance(resolution, int | np.integer):
        raise InvalidConfigurationError(f"resolution must be an integer, got {resolution!r}")
    if not 2 <= int(resolution) <= MAX_RESOLUTION:
        raise InvalidConfigurationError(f"resolution must be between 2 and {MAX_RESOLUTION}, got {resolution}")
    return int(resolution)


def default_bounds(analysis: Analysis) -> tuple[float, float, float, float]:
    """The object's surroundings: its bounding box grown by DEFAULT_MARGIN of its longer side per side."""
    x0, y0, x1, y1 = analysis.object.bounds
    m = DEFAULT_MARGIN * max(x1 - x0, y1 - y0)
    return x0 - m, y0 - m, x1 + m, y1 + m


def _bounds(analysis: Analysis, u: np.ndarray, bounds: Sequence[float] | None) -> tuple[float, float, float, float]:
    if bounds is None:
        x0, y0, x1, y1 = default_bounds(analysis)
        pad = 0.05 * max(x1 - x0, y1 - y0)
        return (
            min(x0, float(u[0]) - pad),
            min(y0, float(u[1]) - pad),
            max(x1, float(u[0]) + pad),
            max(y1, float(u[1]) + pad),
        )
    try:
        b = [float(x) for x in bounds]
    except (TypeError, ValueError):
        raise InvalidConfigurationError("bounds must be four numbers xmin, ymin, xmax, ymax") from None
    if len(b) != 4 or not all(math.isfinite(x) for x in b) or not (b[0] < b[2] and b[1] < b[3]):
        raise InvalidConfigurationError(f"bounds must be finite xmin < xmax, ymin < ymax, got {list(bounds)!r}")
    return b[0], b[1], b[2], b[3]


def _grid(
    box: tuple[float, float, float, float], resolution: int
) -> tuple[np.ndarray, np.ndarray, float, tuple[float, float, float, float]]:
    """Square cells, ``resolution`` along the longer side, centred on ``box``; returns centres and the
    raster's own bounds."""
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    cell = max(w, h) / resolution
    if w >= h:
        nx, ny = resolution, min(resolution, max(1, math.ceil(h / cell)))
    else:
        nx, ny = min(resolution, max(1, math.ceil(w / cell))), resolution
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    gx0, gy0 = cx - nx * cell / 2, cy - ny * cell / 2
    xs = gx0 + (np.arange(nx) + 0.5) * cell
    ys = gy0 + (np.arange(ny) + 0.5) * cell
    for a in (xs, ys):
        a.setflags(write=False)
    return xs, ys, float(cell), (gx0, gy0, gx0 + nx * cell, gy0 + ny * cell)


def _json_float(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None
