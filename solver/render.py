"""SVG pictures of an analyzed object: polygons, cages as their grasps, query configurations, caging regions.

The picture is plain SVG text (no plotting backend). Geometry is drawn inside one ``<g class="world">`` whose
transform maps object coordinates to pixels (y up), so every coordinate in it is an object coordinate;
labels and the legend are in pixel coordinates outside it. Elements carry stable ids, classes and ``data-``
attributes (``class="maximal-cage" data-cage-id="3" data-d-plus="…"``) so that programs can find them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from .analysis import Analysis
from .errors import InvalidConfigurationError
from .region import CagingRegion, default_bounds

__all__ = ["render_svg", "COLORS", "query_outcome"]

#: Colours by meaning; the legend shows the ones a picture uses.
COLORS: dict[str, str] = {
    "object": "#9aa3ad",
    "object-stroke": "#4a525a",
    "maximal": "#1f5fbf",
    "minimal": "#d9480f",
    "squeeze": "#2b8a3e",
    "stretch": "#ae3ec9",
    "both": "#845ef7",
    "free": "#868e96",
    "collision": "#212529",
    "u": "#e67700",
}

_LEGEND_WIDTH = 230
_LEGEND_ROW = 18
_MARGIN = 16
_PAD = 1.02  # the plotted box is the points' bounding box grown by 2 %
_FINGER_PX = 3.5
_FONT_PX = 11
_LABEL_STEPS = 6


def query_outcome(in_collision: bool, squeeze_caged: bool, stretch_caged: bool) -> str:
    """The colour class of one query result: collision, both, squeeze, stretch or free."""
    if in_collision:
        return "collision"
    if squeeze_caged and stretch_caged:
        return "both"
    if squeeze_caged:
        return "squeeze"
    if stretch_caged:
        return "stretch"
    return "free"


def render_svg(
    analysis: Analysis,
    *,
    queries: Any = None,
    region: CagingRegion | None = None,
    maximal: bool = True,
    minimal: bool = True,
    labels: bool = True,
    width: int = 720,
    title: str | None = None,
) -> str:
    """An SVG picture of ``analysis``.

    Parameters
    ----------
    analysis : Analysis
        The analyzed object; its polygons are drawn as analyzed (grown by the finger radius, if any).
    queries : (N, 2, 2) array-like, optional
        Configurations to draw, each coloured by its query result (see :func:`query_outcome`).
    region : CagingRegion, optional
        A caging region of the second finger to draw under the cages (the exact squeeze region when it has
        one, else the traced raster polygons) with its first finger ``u``.
    maximal, minimal : bool
        Draw the maximal cages (squeeze grasps, labelled d⁺) and the minimal cages (stretch grasps, d⁻).
    labels : bool
        Write the d⁺ / d⁻ label beside each grasp.
    width : int
        Pixels across the longer side of the plot (its other side follows the aspect; the legend is added
        to the right).
    title : str, optional
        The picture's ``<title>``.

    Returns
    -------
    str
        The SVG document.
    """
    obj = analysis.object
    max_cages = list(analysis.maximal_cages) if maximal else []
    min_cages = list(analysis.minimal_cages) if minimal else []
    configs = _configs(queries)
    outcomes: list[str] = []
    trapped: list[bool] = []
    if len(configs):
        q = analysis.query(configs)
        trapped = q.trapped.tolist()
        outcomes = [
            query_outcome(bool(c), bool(s), bool(t))
            for c, s, t in zip(q.in_collision, q.squeeze_caged, q.stretch_caged, strict=True)
        ]

    x0, y0, x1, y1 = default_bounds(analysis)  # room for the default caging regions
    pts = [obj.vertices, np.array([[x0, y0], [x1, y1]])]
    for g in [c.grasp for c in max_cages] + [c.grasp for c in min_cages]:
        pts.append(np.array([g.u, g.v], dtype=np.float64))
    pts.append(configs.reshape(-1, 2))
    if region is not None:
        x0, y0, x1, y1 = region.bounds
        pts.append(np.array([[x0, y0], [x1, y1]]))
    legend = _legend_rows(analysis, len(max_cages), len(min_cages), outcomes, region)
    view = _View(np.concatenate(pts), width, min_height=2 * _MARGIN + _LEGEND_ROW * len(legend))

    out: list[str] = []
    w_total, h_total = width + _LEGEND_WIDTH, view.height
    out.append(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w_total}" height="{h_total}" '
        f'viewBox="0 0 {w_total} {h_total}" class="caging-picture" '
        f'data-method={quoteattr(str(analysis.method))} data-finger-radius="{_num(analysis.finger_radius)}" '
        f'data-scale="{_num(view.s)}">'
    )
    out.append(f"<title>{escape(title or 'two-finger cages')}</title>")
    out.append(_STYLE)
    out.append(f'<rect class="background" x="0" y="0" width="{w_total}" height="{h_total}"/>')
    out.append(f'<g class="world" id="world" transform="{view.transform}">')

    if region is not None:  # under the object: raster cells overhang its boundary
        out.extend(_region(region))

    out.append('<g class="object" id="object">')
    for i, (poly, holes) in enumerate(zip(obj.polygons, obj.holes, strict=True)):
        rings = _ring_path(poly) + "".join(_ring_path(h) for h in holes)
        attrs = f' data-holes="{len(holes)}" fill-rule="evenodd"' if holes else ""
        out.append(f'<path class="polygon" id="polygon-{i}" data-polygon="{i}"{attrs} d="{rings}"/>')
    out.append("</g>")

    r = _FINGER_PX / view.s
    text: list[str] = []
    placed = _Placed()
    for kind, cages, sym, key in (
        ("maximal", max_cages, "d⁺", "d_plus"),
        ("minimal", min_cages, "d⁻", "d_minus"),
    ):
        out.append(f'<g class="{kind}-cages" id="{kind}-cages">')
        for c in cages:
            d = float(getattr(c, key))
            u, v = c.grasp.u, c.grasp.v
            label = f"{sym} = {_fmt(d)}"
            sep = _fmt(c.grasp.separation)
            out.append(
                f'<g class="{kind}-cage" id="{kind}-cage-{c.cage_id}" data-cage-id="{c.cage_id}" '
                f'data-{key.replace("_", "-")}="{_num(d)}" data-u="{_num(u[0])},{_num(u[1])}" '
                f'data-v="{_num(v[0])},{_num(v[1])}" data-separation="{_num(c.grasp.separation)}">'
                f"<title>{escape(f'{kind} cage {c.cage_id}: {label}, grasp separation {sep}')}</title>"
                f"{_segment('grasp', u, v)}{_dot('finger', u, r)}{_dot('finger', v, r)}</g>"
            )
            if labels:
                text.append(_label(kind, c.cage_id, label, u, v, view, placed))
        out.append("</g>")

    if len(configs):
        out.append('<g class="queries" id="queries">')
        for i, ((u, v), res) in enumerate(zip(configs, outcomes, strict=True)):
            mark = ' data-trapped="true"' if trapped[i] else ""
            out.append(
                f'<g class="query {res}" id="query-{i}" data-index="{i}" data-result="{res}"{mark}>'
                f"{_segment('grasp', u, v)}{_dot('finger', u, r)}{_dot('finger', v, r)}</g>"
            )
        out.append("</g>")
    if region is not None:
        out.append(_dot("first-finger", region.u, 1.6 * _FINGER_PX / view.s))
    out.append("</g>")  # world

    out.append('<g class="labels" id="labels">')
    out.extend(text)
    out.append("</g>")
    out.extend(_legend(legend, width))
    out.append("</svg>")
    return "\n".join(out) + "\n"


# --- pieces of the picture -----------------------------------------------------------------------------


class _View:
    """Object → pixel mapping (y up): the points' bounding box, padded, ``width`` pixels across its longer
    side; the height follows the box's aspect (at least ``min_height``)."""

    def __init__(self, pts: np.ndarray, width: int, min_height: int) -> None:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        ext = np.maximum(hi - lo, 1e-300) * _PAD
        inner = width - 2 * _MARGIN
        self.s = inner / float(ext.max())
        self.height = max(min_height, math.ceil(float(ext[1]) * self.s) + 2 * _MARGIN)
        c = (lo + hi) / 2
        self.tx = width / 2 - float(c[0]) * self.s
        self.ty = self.height / 2 + float(c[1]) * self.s
        self.transform = f"matrix({_num(self.s)} 0 0 {_num(-self.s)} {_num(self.tx)} {_num(self.ty)})"

    def px(self, p: Iterable[float]) -> tuple[float, float]:
        x, y = p
        return self.tx + float(x) * self.s, self.ty - float(y) * self.s


class _Placed:
    """Pixel boxes of the labels placed so far, bucketed on a coarse grid so that a test is O(1)."""

    _CELL = 64.0

    def __init__(self) -> None:
        self._buckets: dict[tuple[int, int], list[tuple[float, float, float, float]]] = {}

    def _keys(self, box: tuple[float, float, float, float]) -> list[tuple[int, int]]:
        c = self._CELL
        return [
            (i, j)
            for i in range(math.floor(box[0] / c), math.floor(box[2] / c) + 1)
            for j in range(math.floor(box[1] / c), math.floor(box[3] / c) + 1)
        ]

    def overlaps(self, box: tuple[float, float, float, float]) -> bool:
        return any(
            b[0] < box[2] and box[0] < b[2] and b[1] < box[3] and box[1] < b[3]
            for k in self._keys(box)
            for b in self._buckets.get(k, ())
        )

    def add(self, box: tuple[float, float, float, float]) -> None:
        for k in self._keys(box):
            self._buckets.setdefault(k, []).append(box)


def _label(kind: str, cage_id: int, label: str, u: Any, v: Any, view: _View, placed: _Placed) -> str:
    """A label beside the grasp segment's midpoint, offset along its normal (upwards) in pixels, and pushed
    further along it past the labels already ``placed`` (a few steps at most; then it may overlap)."""
    (ax, ay), (bx, by) = view.px(u), view.px(v)
    mx, my = (ax + bx) / 2, (ay + by) / 2
    dx, dy = bx - ax, by - ay
    n = math.hypot(dx, dy)
    nx, ny = (-dy / n, dx / n) if n > 0 else (0.0, -1.0)
    if ny > 0:
        nx, ny = -nx, -ny
    half_w, half_h = 0.3 * _FONT_PX * len(label), 0.6 * _FONT_PX
    for step in range(_LABEL_STEPS):
        off = 7 + step * (_FONT_PX + 2)
        x, y = mx + off * nx, my + off * ny
        box = (x - half_w, y - 2 * half_h, x + half_w, y)
        if not placed.overlaps(box):
            break
    placed.add(box)
    return f'<text class="label {kind}-label" data-cage-id="{cage_id}" x="{x:.1f}" y="{y:.1f}">{escape(label)}</text>'


def _region(region: CagingRegion) -> list[str]:
    exact = region.exact_squeeze is not None
    squeeze = region.exact_squeeze if region.exact_squeeze is not None else region.squeeze
    out = [
        f'<g class="caging-region" id="caging-region" data-u="{_num(region.u[0])},{_num(region.u[1])}" '
        f'data-exact-squeeze="{str(exact).lower()}">'
    ]
    for kind, pieces in (("squeeze", squeeze), ("stretch", region.stretch)):
        key = "d-plus" if kind == "squeeze" else "d-minus"
        sym = "d⁺" if kind == "squeeze" else "d⁻"
        for p in pieces:
            if p.trapped:  # caged by a finger in a hole: no cage, no d value
                out.append(
                    f'<path class="region {kind}-region" data-trapped="true" fill-rule="evenodd" '
                    f'd="{_geometry_path(p.geometry)}"><title>{kind}-caged: trapped (a finger in a hole)</title></path>'
                )
                continue
            out.append(
                f'<path class="region {kind}-region" data-cage-id="{p.cage_id}" data-{key}="{_num(p.value)}" '
                f'fill-rule="evenodd" d="{_geometry_path(p.geometry)}">'
                f"<title>{escape(f'{kind}-caged: {sym} = {_fmt(p.value)}')}</title></path>"
            )
    out.append("</g>")
    return out


def _legend_rows(
    analysis: Analysis, n_max: int, n_min: int, outcomes: list[str], region: CagingRegion | None
) -> list[tuple[str, str, str]]:
    """(colour key, mark, text) per legend entry: what the picture shows, with counts."""
    n_poly = len(analysis.object.polygons)
    n_holes = analysis.object.n_holes
    holes = f", {n_holes} hole{'s' if n_holes != 1 else ''}" if n_holes else ""
    obj = f"object ({n_poly} polygon{'s' if n_poly != 1 else ''}{holes})"
    if analysis.finger_radius:
        obj = f"object grown by finger radius {_fmt(analysis.finger_radius)}"
    rows = [
        ("object", "swatch", obj),
        ("maximal", "grasp", f"maximal cage (squeeze, d⁺): {n_max}"),
        ("minimal", "grasp", f"minimal cage (stretch, d⁻): {n_min}"),
    ]
    if region is not None:
        rows.append(("u", "dot", "first finger u"))
        rows.append(("squeeze", "swatch", "v squeeze-caged with u"))
        rows.append(("stretch", "swatch", "v stretch-caged with u"))
    for res in _OUTCOME_TEXT:
        k = outcomes.count(res)
        if k:
            rows.append((res, "grasp", f"query {_OUTCOME_TEXT[res]}: {k}"))
    return rows


def _legend(rows: list[tuple[str, str, str]], width: int) -> list[str]:
    out = [f'<g class="legend" id="legend" transform="translate({width + 4},{_MARGIN})">']
    for i, (key, mark, text) in enumerate(rows):
        y = 8 + _LEGEND_ROW * i
        col = COLORS[key]
        if mark == "swatch":
            sym = f'<rect x="0" y="{y - 5}" width="18" height="10" fill="{col}" fill-opacity="0.6" stroke="{col}"/>'
        elif mark == "dot":
            sym = f'<circle cx="9" cy="{y}" r="4" fill="{col}"/>'
        else:
            sym = (
                f'<line x1="0" y1="{y}" x2="18" y2="{y}" stroke="{col}" stroke-width="2"/>'
                f'<circle cx="0" cy="{y}" r="2.5" fill="{col}"/>'
                f'<circle cx="18" cy="{y}" r="2.5" fill="{col}"/>'
            )
        out.append(f'<g class="legend-entry" data-key="{key}">{sym}<text x="24" y="{y + 4}">{escape(text)}</text></g>')
    out.append("</g>")
    return out


_OUTCOME_TEXT = {
    "squeeze": "squeeze-caged",
    "stretch": "stretch-caged",
    "both": "both caged",
    "free": "not caged",
    "collision": "in collision",
}

_STYLE = (
    "<style>"
    f".background{{fill:#ffffff}}"
    f".polygon{{fill:{COLORS['object']};stroke:{COLORS['object-stroke']};stroke-width:1.2px;"
    "stroke-linejoin:round}"
    f".maximal-cage{{stroke:{COLORS['maximal']};fill:{COLORS['maximal']}}}"
    f".minimal-cage{{stroke:{COLORS['minimal']};fill:{COLORS['minimal']}}}"
    ".grasp{stroke-width:1.6px;fill:none}"
    ".finger{stroke:none}"
    + "".join(f".query.{k}{{stroke:{COLORS[k]};fill:{COLORS[k]}}}" for k in _OUTCOME_TEXT)
    + ".query .grasp{stroke-dasharray:4 3}"
    f".squeeze-region{{fill:{COLORS['squeeze']};fill-opacity:0.35;stroke:{COLORS['squeeze']};stroke-width:0.8px}}"
    f".stretch-region{{fill:{COLORS['stretch']};fill-opacity:0.35;stroke:{COLORS['stretch']};stroke-width:0.8px}}"
    f".first-finger{{fill:{COLORS['u']};stroke:#ffffff;stroke-width:1px}}"
    "text{font-family:DejaVu Sans,Arial,sans-serif;"
    f"font-size:{_FONT_PX}px}}"
    f".label{{text-anchor:middle;paint-order:stroke;stroke:#ffffff;stroke-width:3px}}"
    f".maximal-label{{fill:{COLORS['maximal']}}}.minimal-label{{fill:{COLORS['minimal']}}}"
    ".legend text{fill:#212529}"
    ".world *{vector-effect:non-scaling-stroke}"
    "</style>"
)


# --- SVG primitives --------------------------------------------------------------------------------------


def _segment(cls: str, u: Any, v: Any) -> str:
    return (
        f'<line class="{cls}" x1="{_num(u[0])}" y1="{_num(u[1])}" x2="{_num(v[0])}" y2="{_num(v[1])}" '
        'vector-effect="non-scaling-stroke"/>'
    )


def _dot(cls: str, p: Any, r: float) -> str:
    return f'<circle class="{cls}" cx="{_num(p[0])}" cy="{_num(p[1])}" r="{_num(r)}"/>'


def _ring_path(ring: Any) -> str:
    pts = np.asarray(ring, dtype=np.float64)
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    return "M" + "L".join(f"{_num(x)} {_num(y)}" for x, y in pts) + "Z"


def _geometry_path(geom: Polygon | MultiPolygon) -> str:
    parts = geom.geoms if isinstance(geom, MultiPolygon) else [geom]
    rings = []
    for p in parts:
        if p.is_empty:
            continue
        rings.append(_ring_path(p.exterior.coords))
        rings.extend(_ring_path(h.coords) for h in p.interiors)
    return "".join(rings)


def _configs(queries: Any) -> np.ndarray:
    """Query configurations as an (N, 2, 2) array (N = 0 without queries)."""
    if queries is None:
        return np.zeros((0, 2, 2))
    try:
        a = np.asarray(queries, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidConfigurationError("queries must be an (N, 2, 2) array of numbers") from None
    if a.size == 0:
        return a.reshape(0, 2, 2)
    if a.ndim != 3 or a.shape[1:] != (2, 2):
        raise InvalidConfigurationError(f"queries must have shape (N, 2, 2), got {a.shape}")
    return a


def _num(x: float) -> str:
    """A coordinate or value in SVG: shortest round-trip form of the float."""
    x = float(x)
    if math.isfinite(x):
        return repr(x) if x != int(x) or abs(x) >= 1e16 else str(int(x))
    return "inf" if x > 0 else ("-inf" if x < 0 else "nan")


def _fmt(x: float) -> str:
    """A value for people: four significant digits, ∞ for infinity."""
    x = float(x)
    if math.isinf(x):
        return "∞"
    return f"{x:.4g}"
