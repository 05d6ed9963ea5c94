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

__all__ = ["render_svg", "COLORS", "query_outcome", "DEFAULT_TOP", "MAX_TOP", "DEFAULT_WIDTH", "MIN_WIDTH", "MAX_WIDTH"]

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

#: The strongest cages of each kind drawn by default, and at most; the picture says how many more there are.
DEFAULT_TOP, MAX_TOP = 20, 500
#: Pixels across the longer side of the plot: default and bounds.
DEFAULT_WIDTH, MIN_WIDTH, MAX_WIDTH = 720, 100, 4000

_LEGEND_WIDTH = 250
_LEGEND_ROW = 18
_MARGIN = 16
_PAD = 1.02  # the plotted box is the points' bounding box grown by 2 %
_FINGER_PX = 3.5
_FONT_PX = 11
_LABEL_ALONG = (0.5, 0.35, 0.65, 0.2, 0.8)  # where along the grasp a label may sit (fraction from u to v)
_LABEL_STEPS = 8  # offsets from the grasp, on each side (beyond the first, a leader line joins label and grasp)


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
    top: int = DEFAULT_TOP,
    width: int = DEFAULT_WIDTH,
    title: str | None = None,
) -> str:
    """An SVG picture of ``analysis``: its polygons and its ``top`` strongest cages of each kind.

    Size and time are bounded whatever the number of cages: only the first ``top`` rows of each (ranked)
    cage table are drawn, labels are placed greedily where they overlap no other label (a label that finds no
    free place is left out; the cage's ``<title>`` still holds its value), and the legend says how many cages
    there are and how many more were not drawn.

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
        Write the d⁺ / d⁻ label beside each drawn grasp (where it overlaps no other label).
    top : int
        Draw the ``top`` strongest cages of each kind (0 … ``MAX_TOP``; default ``DEFAULT_TOP``).
    width : int
        Pixels across the longer side of the plot (``MIN_WIDTH`` … ``MAX_WIDTH``; its other side follows the
        aspect; the legend is added to the right).
    title : str, optional
        The picture's ``<title>``.

    Returns
    -------
    str
        The SVG document.

    Raises
    ------
    InvalidConfigurationError
        For ``top`` or ``width`` out of bounds, or queries not of shape (N, 2, 2).
    """
    top, width = _bounded("top", top, 0, MAX_TOP), _bounded("width", width, MIN_WIDTH, MAX_WIDTH)
    obj = analysis.object
    tables = {"maximal": analysis.maximal_cages, "minimal": analysis.minimal_cages}
    drawn = {"maximal": maximal, "minimal": minimal}
    shown = {k: t[: min(top, len(t))] if drawn[k] else t[:0] for k, t in tables.items()}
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

    # the frame holds every cage's grasp (drawn or not), so that it does not depend on ``top``
    x0, y0, x1, y1 = default_bounds(analysis)  # room for the default caging regions
    pts = [obj.vertices, np.array([[x0, y0], [x1, y1]])]
    for k, t in tables.items():
        if drawn[k] and len(t):  # column by column: a reduction along axis 0 of an (m, 2) array is far slower
            cols = [g[:, j] for g in (t.grasp_u, t.grasp_v) for j in range(2)]
            lo = [min(float(cols[j].min()), float(cols[j + 2].min())) for j in range(2)]
            hi = [max(float(cols[j].max()), float(cols[j + 2].max())) for j in range(2)]
            pts.append(np.array([lo, hi]))
    pts.append(configs.reshape(-1, 2))
    if region is not None:
        x0, y0, x1, y1 = region.bounds
        pts.append(np.array([[x0, y0], [x1, y1]]))
    counts = {k: (len(shown[k]), len(tables[k])) for k in tables if drawn[k]}
    legend = _legend_rows(analysis, counts, outcomes, region)
    view = _View(np.concatenate(pts), width, min_height=2 * _MARGIN + _LEGEND_ROW * len(legend))

    out: list[str] = []
    w_total, h_total = width + _LEGEND_WIDTH, view.height
    totals = "".join(f' data-{k}-total="{n}" data-{k}-shown="{m}"' for k, (m, n) in counts.items())
    out.append(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w_total}" height="{h_total}" '
        f'viewBox="0 0 {w_total} {h_total}" class="caging-picture" '
        f'data-method={quoteattr(str(analysis.method))} data-finger-radius="{_num(analysis.finger_radius)}" '
        f'data-scale="{_num(view.s)}" data-top="{top}"{totals}>'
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
    placed = _Placed((0.0, 0.0, float(width), float(view.height)))
    for kind, sym, key in (("maximal", "d⁺", "d-plus"), ("minimal", "d⁻", "d-minus")):
        t = shown[kind]
        out.append(f'<g class="{kind}-cages" id="{kind}-cages">')
        for cid, d, u, v, w in zip(
            t.cage_id.tolist(), t.critical.tolist(), t.grasp_u.tolist(), t.grasp_v.tolist(), t.separation.tolist(),
            strict=True,
        ):  # fmt: skip
            label = f"{sym} = {_fmt(d)}"
            out.append(
                f'<g class="{kind}-cage" id="{kind}-cage-{cid}" data-cage-id="{cid}" '
                f'data-{key}="{_num(d)}" data-u="{_num(u[0])},{_num(u[1])}" '
                f'data-v="{_num(v[0])},{_num(v[1])}" data-separation="{_num(w)}">'
                f"<title>{escape(f'{kind} cage {cid}: {label}, grasp separation {_fmt(w)}')}</title>"
                f"{_segment('grasp', u, v)}{_dot('finger', u, r)}{_dot('finger', v, r)}</g>"
            )
            if labels:
                text.extend(_label(kind, cid, label, u, v, view, placed))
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


def _bounded(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi]; an InvalidConfigurationError naming the parameter otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= int(value) <= hi:
        raise InvalidConfigurationError(f"{name} must be an integer from {lo} to {hi}, got {value!r}")
    return int(value)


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
    """Pixel boxes of the labels placed so far, bucketed on a coarse grid so that a test is O(1); a box fits
    when it lies inside ``frame`` (the plot) and overlaps none of them."""

    _CELL = 64.0

    def __init__(self, frame: tuple[float, float, float, float]) -> None:
        self._frame = frame
        self._buckets: dict[tuple[int, int], list[tuple[float, float, float, float]]] = {}

    def _keys(self, box: tuple[float, float, float, float]) -> list[tuple[int, int]]:
        c = self._CELL
        return [
            (i, j)
            for i in range(math.floor(box[0] / c), math.floor(box[2] / c) + 1)
            for j in range(math.floor(box[1] / c), math.floor(box[3] / c) + 1)
        ]

    def fits(self, box: tuple[float, float, float, float]) -> bool:
        f = self._frame
        if box[0] < f[0] or box[1] < f[1] or box[2] > f[2] or box[3] > f[3]:
            return False
        return not any(
            b[0] < box[2] and box[0] < b[2] and b[1] < box[3] and box[1] < b[3]
            for k in self._keys(box)
            for b in self._buckets.get(k, ())
        )

    def add(self, box: tuple[float, float, float, float]) -> None:
        for k in self._keys(box):
            self._buckets.setdefault(k, []).append(box)


def label_box(x: float, y: float, text: str) -> tuple[float, float, float, float]:
    """The pixel box (x0, y0, x1, y1) a label of ``text`` anchored (middle, baseline) at (x, y) is taken to
    cover: about 0.6 em per character, 1.2 em high."""
    half_w, h = 0.3 * _FONT_PX * len(text), 1.2 * _FONT_PX
    return (x - half_w, y - h, x + half_w, y + 0.25 * _FONT_PX)


def _label(kind: str, cage_id: int, label: str, u: Any, v: Any, view: _View, placed: _Placed) -> list[str]:
    """A label beside the grasp segment: the first free place among a few points along it (its midpoint
    first), each offset along the segment's normal on either side by a few steps (greedy, in rank order; a
    label moved off its grasp gets a leader line to it). No label (an empty list) when every place overlaps
    a label already ``placed`` or leaves the plot."""
    (ax, ay), (bx, by) = view.px(u), view.px(v)
    dx, dy = bx - ax, by - ay
    n = math.hypot(dx, dy)
    nx, ny = (-dy / n, dx / n) if n > 0 else (0.0, -1.0)
    if ny > 0:
        nx, ny = -nx, -ny
    for step in range(_LABEL_STEPS):
        off = 7 + step * (_FONT_PX + 2)
        for f in _LABEL_ALONG:
            mx, my = ax + f * dx, ay + f * dy
            for side in (1.0, -1.0):
                x, y = mx + side * off * nx, my + side * off * ny + (0.0 if side > 0 else _FONT_PX)
                box = label_box(x, y, label)
                if placed.fits(box):
                    placed.add(box)
                    out = []
                    if step:
                        ex, ey = x - side * nx * 0.6 * _FONT_PX, (box[1] + box[3]) / 2 - side * ny * 0.6 * _FONT_PX
                        out.append(
                            f'<line class="leader {kind}-leader" data-cage-id="{cage_id}" x1="{mx:.1f}" '
                            f'y1="{my:.1f}" x2="{ex:.1f}" y2="{ey:.1f}"/>'
                        )
                    out.append(
                        f'<text class="label {kind}-label" data-cage-id="{cage_id}" x="{x:.1f}" y="{y:.1f}">'
                        f"{escape(label)}</text>"
                    )
                    return out
    return []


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
    analysis: Analysis, counts: dict[str, tuple[int, int]], outcomes: list[str], region: CagingRegion | None
) -> list[tuple[str, str, str, str]]:
    """(colour key, mark, text, attributes) per legend entry: what the picture shows, with counts; ``counts``
    maps each kind drawn to (cages shown, cages in all), and a kind with more cages than shown gets a note
    row (``data-shown``, ``data-total``, ``data-more``)."""
    n_poly = len(analysis.object.polygons)
    n_holes = analysis.object.n_holes
    holes = f", {n_holes} hole{'s' if n_holes != 1 else ''}" if n_holes else ""
    obj = f"object ({n_poly} polygon{'s' if n_poly != 1 else ''}{holes})"
    if analysis.finger_radius:
        obj = f"object grown by finger radius {_fmt(analysis.finger_radius)}"
    rows = [("object", "swatch", obj, "")]
    for kind, what in (("maximal", "squeeze, d⁺"), ("minimal", "stretch, d⁻")):
        if kind in counts:
            shown, total = counts[kind]
            rows.append((kind, "grasp", f"{kind} cages ({what}): {total:,}", ""))
            if shown < total:
                more = total - shown
                attrs = f' data-shown="{shown}" data-total="{total}" data-more="{more}"'
                rows.append((kind, "note", f"{shown:,} strongest shown, {more:,} more", attrs))
    if region is not None:
        rows.append(("u", "dot", "first finger u", ""))
        rows.append(("squeeze", "swatch", "v squeeze-caged with u", ""))
        rows.append(("stretch", "swatch", "v stretch-caged with u", ""))
    for res in _OUTCOME_TEXT:
        k = outcomes.count(res)
        if k:
            rows.append((res, "grasp", f"query {_OUTCOME_TEXT[res]}: {k}", ""))
    return rows


def _legend(rows: list[tuple[str, str, str, str]], width: int) -> list[str]:
    out = [f'<g class="legend" id="legend" transform="translate({width + 4},{_MARGIN})">']
    for i, (key, mark, text, attrs) in enumerate(rows):
        y = 8 + _LEGEND_ROW * i
        col = COLORS[key]
        if mark == "note":  # how many cages of a kind are not drawn (the counts in ``attrs``)
            out.append(
                f'<g class="more-note" data-kind="{key}"{attrs}><text x="24" y="{y + 4}">{escape(text)}</text></g>'
            )
            continue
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
    ".leader{stroke-width:0.6px;stroke-opacity:0.6}"
    f".maximal-leader{{stroke:{COLORS['maximal']}}}.minimal-leader{{stroke:{COLORS['minimal']}}}"
    ".legend text{fill:#212529}.more-note text{fill:#495057;font-style:italic}"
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
