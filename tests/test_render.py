"""SVG pictures (solver.render): the document parses, and holds one element per polygon, cage and query with
the analysis's own coordinates and values (counts and numbers, not pixels)."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from oracle import load_case
from shapes import spiky_star

import solver
from solver.region import caging_region, default_bounds
from solver.render import DEFAULT_TOP, MAX_TOP, MAX_WIDTH, MIN_WIDTH, label_box, query_outcome, render_svg

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def key() -> solver.Analysis:
    return solver.analyze(load_case("key").polygons)


def _parse(svg: str) -> ET.Element:
    root = ET.fromstring(svg)
    assert root.tag == f"{SVG}svg"
    return root


def _by_class(root: ET.Element, cls: str) -> list[ET.Element]:
    return [e for e in root.iter() if cls in (e.get("class") or "").split()]


def _pair(text: str | None) -> tuple[float, float]:
    assert text is not None
    x, y = text.split(",")
    return float(x), float(y)


def _ends(line: ET.Element) -> tuple[tuple[float, float], tuple[float, float]]:
    return (
        (float(line.get("x1", "nan")), float(line.get("y1", "nan"))),
        (float(line.get("x2", "nan")), float(line.get("y2", "nan"))),
    )


def _path_points(d: str) -> np.ndarray:
    nums = [float(t) for t in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", d)]
    return np.array(nums).reshape(-1, 2)


def _matrix(transform: str) -> tuple[float, ...]:
    m = re.fullmatch(r"matrix\(([^)]*)\)", transform)
    assert m is not None
    return tuple(float(t) for t in m.group(1).split())


def test_one_group_per_cage_with_its_grasp_and_value(key: solver.Analysis) -> None:
    assert key.counts["maximal_cages"] > 0 and key.counts["minimal_cages"] > 0
    root = _parse(render_svg(key))
    for kind, cages, attr, sym in (
        ("maximal", key.maximal_cages, "data-d-plus", "d⁺"),
        ("minimal", key.minimal_cages, "data-d-minus", "d⁻"),
    ):
        groups = _by_class(root, f"{kind}-cage")
        assert len(groups) == len(cages)
        by_id = {int(g.get("data-cage-id", -1)): g for g in groups}
        assert sorted(by_id) == sorted(c.cage_id for c in cages)
        for c in cages:
            g = by_id[c.cage_id]
            assert g.get("id") == f"{kind}-cage-{c.cage_id}"
            d = c.d_plus if kind == "maximal" else c.d_minus
            assert float(g.get(attr, "nan")) == d
            assert _pair(g.get("data-u")) == c.grasp.u and _pair(g.get("data-v")) == c.grasp.v
            (line,) = g.iter(f"{SVG}line")
            assert _ends(line) == (c.grasp.u, c.grasp.v)
            fingers = [(float(e.get("cx", "nan")), float(e.get("cy", "nan"))) for e in g.iter(f"{SVG}circle")]
            assert fingers == [c.grasp.u, c.grasp.v]
            title = g.find(f"{SVG}title")
            assert title is not None and f"{sym} = {d:.4g}" in (title.text or "")
        labels = _by_class(root, f"{kind}-label")
        assert sorted(int(t.get("data-cage-id", -1)) for t in labels) == sorted(c.cage_id for c in cages)
        for t in labels:
            cage = next(c for c in cages if c.cage_id == int(t.get("data-cage-id", -1)))
            d = cage.d_plus if kind == "maximal" else cage.d_minus
            assert t.text == f"{sym} = {d:.4g}"


def test_labels_of_coincident_grasps_are_moved_apart(key: solver.Analysis) -> None:
    # the key's bow has two minimal cages whose grasps (the bow's diagonals) cross at the same midpoint
    mids = [((c.grasp.u[0] + c.grasp.v[0]) / 2, (c.grasp.u[1] + c.grasp.v[1]) / 2) for c in key.minimal_cages]
    assert len(set(mids)) < len(mids)
    root = _parse(render_svg(key))
    spots = [(float(t.get("x", "nan")), float(t.get("y", "nan"))) for t in _by_class(root, "label")]
    assert len(set(spots)) == len(spots)


def test_polygons_are_the_analysed_object(key: solver.Analysis) -> None:
    root = _parse(render_svg(key))
    paths = _by_class(root, "polygon")
    assert len(paths) == key.object.n_polygons
    for i, p in enumerate(paths):
        assert p.get("data-polygon") == str(i)
        np.testing.assert_array_equal(_path_points(p.get("d", "")), key.object.polygons[i])


def test_world_transform_puts_everything_inside_the_plot(key: solver.Analysis) -> None:
    width = 600
    root = _parse(render_svg(key, width=width))
    (world,) = _by_class(root, "world")
    a, b, c, d, e, f = _matrix(world.get("transform", ""))
    assert b == c == 0 and a > 0 and d == -a  # uniform scale, y up
    assert float(root.get("data-scale", "nan")) == a
    height = float(root.get("height", "nan"))
    pts = np.concatenate([key.object.vertices] + [np.array([g.u, g.v]) for g in _grasps(key)])
    px, py = a * pts[:, 0] + e, d * pts[:, 1] + f
    assert px.min() > 0 and px.max() < width and py.min() > 0 and py.max() < height
    # the object's surroundings (where default caging regions lie) fill the plot width less the margins,
    # up to the 2 % padding
    x0, y0, x1, y1 = default_bounds(key)
    assert a * max(x1 - x0, y1 - y0) == pytest.approx((width - 32) / 1.02, rel=1e-9)


def _grasps(a: solver.Analysis) -> list[solver.Grasp]:
    return [c.grasp for c in a.maximal_cages] + [c.grasp for c in a.minimal_cages]


def test_queries_coloured_by_their_result(key: solver.Analysis) -> None:
    case = load_case("key")
    inside = [[[0.1, 0.6], [2.0, 2.0]]]  # u in the bow's wall
    configs = np.concatenate([case.configurations, inside])
    q = key.query(configs)
    flags = zip(q.in_collision, q.squeeze_caged, q.stretch_caged, strict=True)
    expected = [query_outcome(bool(c), bool(s), bool(t)) for c, s, t in flags]
    assert {"free", "squeeze", "stretch", "collision"} <= set(expected)
    root = _parse(render_svg(key, queries=configs))
    groups = _by_class(root, "query")
    assert [g.get("data-result") for g in groups] == expected
    assert [int(g.get("data-index", -1)) for g in groups] == list(range(len(configs)))
    for g, (u, v) in zip(groups, configs, strict=True):
        assert expected[int(g.get("data-index", -1))] in (g.get("class") or "").split()
        (line,) = g.iter(f"{SVG}line")
        assert _ends(line) == (tuple(u), tuple(v))
    legend = {e.get("data-key"): e for e in _by_class(root, "legend-entry")}
    for res in set(expected):
        text = "".join(legend[res].itertext())
        assert text.endswith(f": {expected.count(res)}")


def test_legend_counts_cages(key: solver.Analysis) -> None:
    root = _parse(render_svg(key))
    legend = {e.get("data-key"): "".join(e.itertext()) for e in _by_class(root, "legend-entry")}
    assert legend["maximal"].endswith(f": {key.counts['maximal_cages']}")
    assert legend["minimal"].endswith(f": {key.counts['minimal_cages']}")
    assert "squeeze" not in legend and "u" not in legend  # no region, no queries: no entries for them


def test_switches_and_escaping(key: solver.Analysis) -> None:
    root = _parse(render_svg(key, maximal=False, labels=False, title='cages <of> "key" & co'))
    assert _by_class(root, "maximal-cage") == []
    assert len(_by_class(root, "minimal-cage")) == key.counts["minimal_cages"]
    assert _by_class(root, "label") == []
    title = root.find(f"{SVG}title")
    assert title is not None and title.text == 'cages <of> "key" & co'


def test_caging_region_drawn_with_its_pieces(key: solver.Analysis) -> None:
    region = caging_region(key, (0.3, 0.3), resolution=48)
    assert region.exact_squeeze and region.stretch
    root = _parse(render_svg(key, region=region))
    (g,) = _by_class(root, "caging-region")
    assert _pair(g.get("data-u")) == region.u and g.get("data-exact-squeeze") == "true"
    squeeze = _by_class(g, "squeeze-region")
    stretch = _by_class(g, "stretch-region")
    assert [(int(p.get("data-cage-id", -1)), float(p.get("data-d-plus", "nan"))) for p in squeeze] == [
        (p.cage_id, p.value) for p in region.exact_squeeze
    ]
    assert [(int(p.get("data-cage-id", -1)), float(p.get("data-d-minus", "nan"))) for p in stretch] == [
        (p.cage_id, p.value) for p in region.stretch
    ]
    for path, piece in zip(squeeze, region.exact_squeeze, strict=True):
        n = sum(len(ring) - 1 for poly in piece.polygons() for ring in poly)
        assert len(_path_points(path.get("d", ""))) == n
    (u,) = _by_class(root, "first-finger")
    assert (float(u.get("cx", "nan")), float(u.get("cy", "nan"))) == region.u


def test_disc_fingers_and_no_cages() -> None:
    a = solver.analyze([[[0, 0], [1, 0], [1, 1], [0, 1]]], finger_radius=0.1)
    assert a.counts == {"maximal_cages": 0, "minimal_cages": 0}
    root = _parse(render_svg(a))
    assert root.get("data-finger-radius") == "0.1"
    assert _by_class(root, "maximal-cage") == [] and _by_class(root, "minimal-cage") == []
    legend = {e.get("data-key"): "".join(e.itertext()) for e in _by_class(root, "legend-entry")}
    assert "finger radius 0.1" in legend["object"]
    (poly,) = _by_class(root, "polygon")
    pts = _path_points(poly.get("d", ""))
    assert len(pts) == len(a.object.polygons[0]) > 4  # the grown square has rounded corners
    assert math.isclose(pts[:, 0].max(), 1.1, rel_tol=1e-12)


def test_bad_queries_are_a_configuration_error(key: solver.Analysis) -> None:
    with pytest.raises(solver.InvalidConfigurationError):
        render_svg(key, queries=[[0, 0], [1, 1]])


# --- cage-rich objects: the top K, the "more" note, bounded size ----------------------------------------


@pytest.fixture(scope="module")
def star() -> solver.Analysis:
    """The cage-rich family at n = 1,000: 124,250 maximal cages."""
    return solver.analyze([spiky_star(1000)])


def _label_boxes(root: ET.Element) -> list[tuple[float, float, float, float]]:
    return [
        label_box(float(t.get("x", "nan")), float(t.get("y", "nan")), t.text or "") for t in _by_class(root, "label")
    ]


def test_a_cage_rich_picture_is_bounded_and_draws_the_strongest(star: solver.Analysis) -> None:
    n = len(star.maximal_cages)
    assert n > 100_000
    for top, width, bound in ((DEFAULT_TOP, 720, 200_000), (MAX_TOP, MAX_WIDTH, 1_000_000)):
        svg = render_svg(star, top=top, width=width)
        assert len(svg.encode()) < bound
        root = _parse(svg)
        groups = _by_class(root, "maximal-cage")
        assert [int(g.get("data-cage-id", -1)) for g in groups] == list(range(top))  # the strongest, in rank order
        table = star.maximal_cages[:top]
        assert [float(g.get("data-d-plus", "nan")) for g in groups] == table.d_plus.tolist()
        assert [_pair(g.get("data-u")) for g in groups] == [tuple(p) for p in table.grasp_u.tolist()]
        assert root.get("data-maximal-total") == str(n) and root.get("data-maximal-shown") == str(top)
        (note,) = _by_class(root, "more-note")
        assert note.get("data-kind") == "maximal"
        assert (note.get("data-shown"), note.get("data-total"), note.get("data-more")) == (
            str(top),
            str(n),
            str(n - top),
        )
        assert "".join(note.itertext()) == f"{top:,} strongest shown, {n - top:,} more"
        legend = {e.get("data-key"): "".join(e.itertext()) for e in _by_class(root, "legend-entry")}
        assert legend["maximal"].endswith(f": {n:,}")


def test_labels_never_overlap_and_stay_in_the_plot(star: solver.Analysis, key: solver.Analysis) -> None:
    for a, top in ((star, 60), (key, DEFAULT_TOP)):
        root = _parse(render_svg(a, top=top, width=500))
        boxes = _label_boxes(root)
        assert 0 < len(boxes) <= top * 2
        height = float(root.get("height", "nan"))
        for i, b in enumerate(boxes):
            assert b[0] >= 0 and b[2] <= 500 and b[1] >= 0 and b[3] <= height
            for c in boxes[:i]:
                assert not (b[0] < c[2] and c[0] < b[2] and b[1] < c[3] and c[1] < b[3]), (b, c)
        # every label belongs to a drawn cage, one at most per cage
        ids = [(t.get("class"), t.get("data-cage-id")) for t in _by_class(root, "label")]
        drawn = {
            (f"label {k}-label", g.get("data-cage-id"))
            for k in ("maximal", "minimal")
            for g in _by_class(root, f"{k}-cage")
        }
        assert len(set(ids)) == len(ids) and set(ids) <= drawn
    # the key's few cages all fit: every one labelled, and no note
    root = _parse(render_svg(key))
    assert len(_by_class(root, "label")) == key.counts["maximal_cages"] + key.counts["minimal_cages"]
    assert _by_class(root, "more-note") == []


def test_top_zero_and_switched_off_kinds(star: solver.Analysis) -> None:
    root = _parse(render_svg(star, top=0))
    assert _by_class(root, "maximal-cage") == [] and _by_class(root, "label") == []
    (note,) = _by_class(root, "more-note")
    assert note.get("data-more") == str(len(star.maximal_cages))
    root = _parse(render_svg(star, maximal=False))
    assert _by_class(root, "more-note") == [] and root.get("data-maximal-total") is None
    legend = {e.get("data-key") for e in _by_class(root, "legend-entry")}
    assert "maximal" not in legend and "minimal" in legend


def test_the_frame_does_not_depend_on_top(star: solver.Analysis) -> None:
    frames = {_parse(render_svg(star, top=k)).find(f"{SVG}g[@class='world']").get("transform") for k in (0, 5, 100)}  # type: ignore[union-attr]
    assert len(frames) == 1


@pytest.mark.parametrize(
    "params",
    [
        {"top": -1},
        {"top": MAX_TOP + 1},
        {"top": 2.5},
        {"top": True},
        {"width": MIN_WIDTH - 1},
        {"width": MAX_WIDTH + 1},
    ],
)
def test_render_parameters_are_bounded(key: solver.Analysis, params: dict[str, object]) -> None:
    (name,) = params
    with pytest.raises(solver.InvalidConfigurationError, match=name):
        render_svg(key, **params)  # type: ignore[arg-type]
