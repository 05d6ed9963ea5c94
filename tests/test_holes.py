"""Objects with holes: validation, trapped fingers, brute force, the filled object, artifacts, regions, pictures.

A finger inside a hole (its boundary included) is trapped: the object cannot escape whatever the other finger
does. The brute force (tests/bruteforce.py) decides trapping from the grid graph alone (a node not connected
to the grid's frame), d⁺ and d⁻ from the definitions, on the object with its holes.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import shapely
from bruteforce import brute_force_with_tolerance

import solver
from solver import InvalidObjectError, make_object


def _circle(cx: float, cy: float, r: float, n: int = 16, phase: float = 0.1) -> list[list[float]]:
    t = phase + 2 * np.pi * np.arange(n) / n
    return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1).tolist()


#: name -> (polygons, holes): a washer, a mug's side silhouette (the handle encloses a hole), an L bracket with
#: two bolt holes, the glyph 'A', and a washer beside a square (two components, one with a hole).
HOLED = {
    "washer": ([_circle(0, 0, 3)], [[_circle(0, 0, 1.5, 12)]]),
    "mug": (
        [[[0, 0], [4, 0], [4, 1], [6, 1], [6, 4], [4, 4], [4, 5], [0, 5]]],
        [[[[4.5, 1.6], [5.4, 1.6], [5.4, 3.4], [4.5, 3.4]]]],
    ),
    "bracket": (
        [[[0, 0], [6, 0], [6, 1.8], [1.8, 1.8], [1.8, 6], [0, 6]]],
        [[_circle(4.6, 0.9, 0.6, 8), _circle(0.9, 4.6, 0.6, 8)[::-1]]],
    ),
    "glyph_A": (
        [[[0, 0], [1, 0], [1.5, 1.5], [3.5, 1.5], [4, 0], [5, 0], [3, 6], [2, 6]]],
        [[[[1.9, 2.5], [3.1, 2.5], [2.5, 4.5]]]],
    ),
    "washer_and_square": (
        [_circle(0, 0, 3), [[4, -1], [6, -1], [6, 1], [4, 1]]],
        [[_circle(0, 0, 1.5, 12)], []],
    ),
}


#: disc fingers: (shape, radius); the bracket's bolt holes (radius 0.6) close at 0.6, the washer's shrinks
DISCS = {"washer_disc": ("washer", 0.4), "bracket_disc": ("bracket", 0.62), "glyph_A_disc": ("glyph_A", 0.15)}


def _shape(name: str) -> tuple[list, list, float]:
    base, radius = DISCS.get(name, (name, 0.0))
    return (*HOLED[base], radius)


@functools.cache
def _analysis(name: str, method: str = "convex") -> solver.Analysis:
    polygons, holes, radius = _shape(name)
    return solver.analyze(polygons, radius, holes=holes, method=method)


@functools.cache
def _filled(name: str, method: str = "convex") -> solver.Analysis:
    polygons, _, radius = _shape(name)
    return solver.analyze(polygons, radius, method=method)


def _sample(rng: np.random.Generator, geom: shapely.Geometry, n: int, clear: float) -> np.ndarray:
    """n random points of ``geom`` farther than ``clear`` from its boundary."""
    x0, y0, x1, y1 = geom.bounds
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < n:
        P = rng.uniform([x0, y0], [x1, y1], (4 * n, 2))
        keep = shapely.contains_xy(geom, P[:, 0], P[:, 1])
        keep &= shapely.distance(geom.boundary, shapely.points(P)) > clear
        out.append(P[keep])
    return np.concatenate(out)[:n]


def _configs(name: str) -> dict[str, np.ndarray]:
    """Configurations by family: both fingers in one hole, in two holes, one in and one out, both outside."""
    obj = _analysis(name).object
    rng = np.random.default_rng(len(name))
    holes = [shapely.Polygon(r) for r in obj.hole_rings()]
    x0, y0, x1, y1 = obj.bounds
    pad = 0.3 * max(x1 - x0, y1 - y0)
    box = shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    outside = box.difference(obj.filled())
    clear = 0.02 * obj.scale
    ins = [_sample(rng, h, 30, clear) for h in holes] or [np.zeros((0, 2))]
    out = _sample(rng, outside, 200, clear)
    fam = {"one hole": np.stack([ins[0][:15], ins[0][15:30]], axis=1)}
    if len(ins) > 1:
        fam["two holes"] = np.stack([ins[0], ins[1]], axis=1)
    both = np.concatenate(ins)[:50]
    fam["in and out"] = np.stack([both, out[: len(both)]], axis=1)
    fam["out and in"] = fam["in and out"][:, ::-1]
    fam["outside"] = np.stack([out[50:125], out[125:200]], axis=1)
    # grasps of the filled object's cages (caged configurations well represented), nudged inward
    for cage in [*_filled(name).maximal_cages[:10], *_filled(name).minimal_cages[:10]]:
        u, v = np.array(cage.grasp.u), np.array(cage.grasp.v)
        d = (u - v) / max(cage.grasp.separation, 1e-12)
        step = 0.05 * obj.scale * (1 if isinstance(cage, solver.MaximalCage) else -1)
        fam["outside"] = np.concatenate([fam["outside"], [[u + step * d, v - step * d]]])
    return fam


@functools.cache
def _reference(name: str):
    fam = _configs(name)
    C = np.concatenate(list(fam.values()))
    polygons, holes, radius = _shape(name)
    if radius:  # the brute force's own growth: shapely's buffer (coarser arcs than the solver's, within tolerance)
        parts = shapely.Polygon(polygons[0], holes[0]).buffer(radius, quad_segs=8)
        polygons = [np.asarray(parts.exterior.coords)[:-1]]
        holes = [[np.asarray(r.coords)[:-1] for r in parts.interiors]]
    fine, _, tol_plus, tol_minus = brute_force_with_tolerance(polygons, C, R=36.0, holes=holes)
    labels = np.concatenate([[k] * len(v) for k, v in fam.items()])
    return C, labels, fine, tol_plus, tol_minus


@pytest.mark.parametrize("name", [*sorted(HOLED), *DISCS])
def test_against_brute_force_with_holes(name: str) -> None:
    """Trapped exactly where the brute force finds no way out; elsewhere d⁺ and d⁻ within its tolerance."""
    C, labels, ref, tol_plus, tol_minus = _reference(name)
    q = _analysis(name).query(C)
    np.testing.assert_array_equal(q.in_collision, ~ref.valid)
    snapped = (ref.snap >= 0).all(axis=1)
    assert snapped.mean() > 0.95
    np.testing.assert_array_equal(q.trapped[snapped], ref.trapped[snapped])
    for family in ("one hole", "two holes", "in and out", "out and in"):
        sel = labels == family
        if sel.any():
            assert q.trapped[sel].all(), family
    t = q.trapped
    assert q.squeeze_caged[t].all() and q.stretch_caged[t].all()
    assert np.isnan(q.d_plus[t]).all() and np.isnan(q.d_minus[t]).all()
    assert (q.maximal_cage_id[t] < 0).all() and (q.minimal_cage_id[t] < 0).all()
    np.testing.assert_allclose(q.separation, np.hypot(*(C[:, 0] - C[:, 1]).T))
    free = ref.valid & ~ref.trapped & snapped
    assert free.sum() >= 60
    for value, expect, tol, caged, sign in (
        (q.d_plus, ref.d_plus, tol_plus, q.squeeze_caged, 1),
        (q.d_minus, ref.d_minus, tol_minus, q.stretch_caged, -1),
    ):
        for k in np.flatnonzero(free & np.isfinite(expect)):
            assert abs(value[k] - expect[k]) <= tol[k], (name, k, C[k].tolist(), value[k], expect[k])
            if sign * (expect[k] - q.separation[k]) > tol[k]:
                assert caged[k], (name, k, C[k].tolist())


@pytest.mark.parametrize("name", [*sorted(HOLED), "washer_disc"])
@pytest.mark.parametrize("method", ["convex", "edges"])
def test_fingers_outside_get_the_filled_objects_answers(name: str, method: str) -> None:
    C = _configs(name)["outside"]
    C = np.concatenate([C, _configs(name)["in and out"]])  # and the collision-free / trapped mix
    q, f = _analysis(name, method).query(C), _filled(name, method).query(C)
    out = ~q.trapped
    assert out.sum() >= 75
    for column in ("separation", "in_collision", "d_plus", "squeeze_caged", "maximal_cage_id", "d_minus",
                   "stretch_caged", "minimal_cage_id"):  # fmt: skip
        np.testing.assert_array_equal(getattr(q, column)[out], getattr(f, column)[out], err_msg=column)
    assert not f.trapped.any()
    assert _analysis(name, method).counts == _filled(name, method).counts


def test_boundary_of_a_hole_is_free_and_trapped_and_the_material_collides() -> None:
    a = _analysis("mug")
    q = a.query([
        [[4.5, 2.0], [-1, -1]],  # on the hole's boundary
        [[4.95, 1.6], [-1, -1]],  # on the hole's bottom edge
        [[4.3, 2.0], [-1, -1]],  # in the material between body and hole
        [[5.0, 2.5], [4.3, 2.0]],  # in the hole, the other in the material: in collision, not trapped
        [[5.0, 2.5], [5.2, 3.0]],  # both in the hole
        [[4.0, 4.5], [-1, -1]],  # on the outer boundary: free, not trapped
    ])  # fmt: skip
    assert q.trapped.tolist() == [True, True, False, False, True, False]
    assert q.in_collision.tolist() == [False, False, True, True, False, False]
    rec = q.to_records()[0]
    assert rec["trapped"] and rec["d_plus"] is None and rec["maximal_cage_id"] is None and rec["squeeze_caged"]


def test_disc_fingers_shrink_holes_and_fill_the_small_ones() -> None:
    polygons, holes = HOLED["bracket"]
    big = [_circle(3.5, 3.5, 1.2, 10)]
    outer = [[0, 0], [7, 0], [7, 7], [0, 7]]
    rings = [_circle(1.2, 1.2, 0.5, 8), big[0]]
    obj = make_object([outer], 0.6, holes=[rings])  # the bolt hole (radius 0.5 < 0.6) closes
    assert obj.n_holes == 1
    exact = shapely.Polygon(big[0]).buffer(-0.6)
    assert abs(shapely.Polygon(obj.holes[0][0]).area - exact.area) < 1e-2 * exact.area
    a = solver.analyze([outer], 0.6, holes=[rings], minimal=False)
    q = a.query([[[1.2, 1.2], [-2, -2]], [[3.5, 3.5], [-2, -2]], [[3.5, 3.9], [-2, -2]], [[3.5, 4.4], [-2, -2]]])
    assert q.in_collision.tolist() == [True, False, False, True]  # the closed hole is material now
    assert q.trapped.tolist() == [False, True, True, False]


def test_merged_components_enclosing_a_region_make_a_hole() -> None:
    cup = [[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]]
    lid = [[0, 3.2], [3, 3.2], [3, 4], [0, 4]]
    a = solver.analyze([cup, lid], 0.2, minimal=False)
    assert a.n_polygons == 1 and a.n_holes == 1
    q = a.query([[[1.5, 1.5], [-1, -1]], [[1.5, 3.1], [-1, -1]]])
    assert q.trapped.tolist() == [True, False] and q.in_collision.tolist() == [False, True]


def _err(polygons, holes, **kw) -> InvalidObjectError:
    with pytest.raises(InvalidObjectError) as info:
        make_object(polygons, holes=holes, **kw)
    return info.value


SQ = [[0, 0], [10, 0], [10, 10], [0, 10]]


def test_invalid_holes_name_the_polygon_the_hole_and_the_vertex() -> None:
    inner = [[2, 2], [4, 2], [4, 4], [2, 4]]
    e = _err([SQ], [[inner, [[6, 6], [12, 6], [8, 8]]]])  # vertex 1 of hole 1 outside
    assert (e.polygon, e.hole, e.vertex) == (0, 1, 1) and "strictly inside" in e.reason and "outside" in e.reason
    assert "polygon 0, hole 1, vertex 1" in str(e) and e.to_dict()["hole"] == 1
    e = _err([SQ], [[[[0, 2], [4, 2], [4, 4]]]])  # a vertex on the polygon's boundary
    assert (e.polygon, e.hole, e.vertex) == (0, 0, 0) and "boundary" in e.reason
    e = _err([SQ], [[[[1, 1], [9, 1], [11, 5], [9, 9], [1, 9]]]])
    assert e.vertex == 2
    e = _err([SQ], [[[[1, 1], [5, 5], [5, 1], [1, 5]]]])  # a bow tie
    assert (e.polygon, e.hole) == (0, 0) and "self-intersection" in e.reason
    e = _err([SQ], [[inner, [[3, 3], [6, 3], [6, 6], [3, 6]]]])
    assert (e.polygon, e.hole) == (0, 0) and "overlaps hole 1" in e.reason
    e = _err([SQ], [[inner, [[4, 4], [6, 4], [6, 6]]]])
    assert "touches" in e.reason
    e = _err([SQ], [[[[1, 1], [9, 1], [9, 9], [1, 9]], inner]])
    assert "contains" in e.reason
    e = _err([SQ, [[2.5, 2.5], [3.5, 2.5], [3.5, 3.5]]], [[inner], []])
    assert e.polygon == 1 and "inside hole 0 of polygon 0" in e.reason and "island" in e.reason
    assert "one entry" in _err([SQ], [[inner], []]).reason
    assert _err([SQ], [[[[1, 1], [2, 2]]]]).reason.startswith("a hole needs at least 3 vertices")
    e = _err([SQ], [[[[1, 1], [2, math.nan], [2, 2]]]])
    assert (e.polygon, e.hole, e.vertex) == (0, 0, 1)
    e = _err([SQ], [[[[1, 1], [2, 1], [3, 1]]]])
    assert e.hole == 0 and "area" in e.reason
    with pytest.raises(solver.LimitExceededError):
        make_object([SQ], holes=[[inner, inner]], max_vertices=10)


def test_canonical_form_and_no_holes() -> None:
    inner = [[2, 2], [4, 2], [4, 4], [2, 4]]
    plain = make_object([SQ])
    for holes in (None, [[]], [()]):
        o = make_object([SQ], holes=holes)
        assert o.n_holes == 0 and o.canonical_polygons() == plain.canonical_polygons()
        assert o.canonical_holes() == [[]]
    a = make_object([SQ, [[20, 0], [21, 0], [21, 1]]], holes=[[inner], []])
    b = make_object([[[21, 1], [21, 0], [20, 0]], SQ[::-1]], holes=[[], [np.roll(inner[::-1], 1, axis=0)]])
    assert a.canonical_polygons() == b.canonical_polygons()
    assert a.canonical_holes() == b.canonical_holes() == [[[[2.0, 2.0], [4.0, 2.0], [4.0, 4.0], [2.0, 4.0]]], []]
    # stored CW (the material on the left), whatever the input orientation
    ring = a.holes[0][0]
    assert shapely.LinearRing(ring).is_ccw is False


def test_artifact_round_trip_keeps_the_holes() -> None:
    a = _analysis("bracket")
    b = solver.Analysis.from_bytes(a.to_bytes())
    assert b.n_holes == 2 and b.object.canonical_holes() == a.object.canonical_holes()
    C = np.concatenate(list(_configs("bracket").values()))
    qa, qb = a.query(C), b.query(C)
    for f in ("trapped", "in_collision", "d_plus", "d_minus", "maximal_cage_id"):
        np.testing.assert_array_equal(getattr(qa, f), getattr(qb, f))
    assert solver.FORMAT_VERSION >= 4


def test_caging_regions_with_holes() -> None:
    from solver.region import caging_region

    a = _analysis("washer_and_square")
    inside = caging_region(a, (0.0, 0.3), resolution=48)  # u in the washer's hole
    free = ~inside.in_collision
    assert inside.trapped[free].all() and inside.squeeze_caged[free].all() and inside.stretch_caged[free].all()
    whole = shapely.box(*inside.bounds).difference(a.object.shapely())
    exact = [p for p in inside.exact_squeeze if p.trapped]
    assert len(exact) == 1 and abs(exact[0].area - whole.area) < 1e-9 * whole.area
    assert all(p.trapped for p in inside.exact_squeeze) and all(p.trapped for p in inside.squeeze)
    d = exact[0].to_dict()
    assert d["trapped"] and d["d_plus"] is None and d["maximal_cage_id"] is None
    outside = caging_region(a, (-3.5, 0.0), resolution=48)
    hole = shapely.Polygon(a.object.holes[0][0])
    pts = outside.points()
    in_hole = shapely.contains_xy(hole, pts[:, 0], pts[:, 1]).reshape(outside.shape)
    assert outside.trapped[in_hole].all() and outside.squeeze_caged[in_hole].all()
    assert not outside.trapped[~in_hole].any()
    trapped = [p for p in outside.exact_squeeze if p.trapped]
    assert len(trapped) == 1 and abs(trapped[0].area - hole.area) < 1e-9
    traced = [p for p in outside.squeeze if p.trapped]
    assert len(traced) == 1 and traced[0].geometry.within(hole.buffer(outside.cell))


def test_picture_draws_the_holes() -> None:
    from solver.render import render_svg

    svg = render_svg(_analysis("bracket"), queries=[[[4.6, 0.9], [-1, -1]]])
    path = [line for line in svg.splitlines() if 'class="polygon"' in line]
    assert len(path) == 1 and 'fill-rule="evenodd"' in path[0] and path[0].count("M") == 3
    assert 'data-holes="2"' in path[0]
    assert 'data-result="both" data-trapped="true"' in svg and "2 holes" in svg
    from solver.region import caging_region

    region = caging_region(_analysis("bracket"), (-0.5, -0.5), resolution=32)
    svg = render_svg(_analysis("bracket"), region=region)
    assert svg.count('data-trapped="true"') >= 2  # the two bolt holes: raster and exact squeeze pieces


def test_paths_with_a_finger_in_a_hole_are_trapped_until_a_collision() -> None:
    a = _analysis("mug")
    filled = _filled("mug")
    paths = [
        [[[4.7, 2.0], [-1, 2]], [[5.2, 3.2], [-1, 6]], [[4.6, 1.7], [8, 8]]],  # in the hole, the other roams
        [[[5.0, 2.5], [-1, 2]], [[3.0, 2.5], [-1, 2]]],  # leaves the hole into the material at x = 4.5
        [[[4.3, 2.0], [-1, 2]], [[5.0, 2.5], [-1, 2]]],  # starts in the material
        [[[-1, 2.5], [7, 2.5]], [[-1, 3.0], [7, 3.0]]],  # both outside: as for the filled mug
        [[[-1, 2.5], [5.0, 2.5]], [[-1, 2.5], [5.0, 2.6]]],  # v stays in the hole: trapped throughout
        [[[-1, -1], [7, 0.5]], [[-1, -1], [5.0, 2.5]]],  # goes into the hole from outside: a collision
    ]  # fmt: skip
    res = a.check_paths(paths)
    ref = filled.check_paths(paths[3:4])
    assert res.collision_free.tolist() == [True, False, False, True, True, False]
    sq, st = res.squeeze, res.stretch
    assert sq is not None and st is not None
    for v in (sq, st):
        assert v.caged_throughout.tolist()[:3] == [True, False, False]
        assert v.caged_throughout[4]
        assert v.cage_id[0] == -1 and math.isnan(v.min_margin[0]) and v.min_margin_segment[0] == -1
        assert v.reason_names()[1] == v.reasons[0] and v.violation_segment[1] == 0
        assert v.violation_t[1] == pytest.approx(0.25, abs=1e-9)  # x from 5 to 3 enters the material at 4.5
        rec = v.to_records()[0]
        assert rec["caged_throughout"] and rec["first_violation"] is None and rec["min_margin"] is None
    for name in ("squeeze", "stretch"):
        got, want = getattr(res, name), getattr(ref, name)
        assert got.caged_throughout[3] == want.caged_throughout[0] and got.cage_id[3] == want.cage_id[0]
        assert got.min_margin[3] == want.min_margin[0]


def test_plans_with_a_finger_in_a_hole_are_unsupported() -> None:
    a = _analysis("mug")
    with pytest.raises(solver.UnsupportedError, match="hole"):
        a.plan_path([[5.0, 2.5], [-1, 2]], [[5.1, 2.6], [-1, 2]])
    with pytest.raises(solver.UnsupportedError, match="goal"):
        a.plan_path([[-1, 2.5], [7, 2.5]], [[5.1, 2.6], [-1, 2]])
    plan = a.plan_path([[-1, 2.5], [7, 2.5]], [[-1, 3.0], [7, 3.0]])
    ref = _filled("mug").plan_path([[-1, 2.5], [7, 2.5]], [[-1, 3.0], [7, 3.0]])
    assert plan.found == ref.found and plan.reason == ref.reason


def test_the_readme_holes_example_says_what_it_does() -> None:
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme[readme.index("**Objects with holes**") :]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None
    scope: dict[str, object] = {"solver": solver}
    exec(compile(match.group(1), "README.md", "exec"), scope)  # noqa: S102 - our own documentation
    q = scope["q"]
    assert q.trapped.tolist() == [True, False] and q.squeeze_caged[0] and q.stretch_caged[0]  # type: ignore[attr-defined]
    assert math.isnan(q.d_plus[0]) and q.maximal_cage_id[0] == -1  # type: ignore[attr-defined]
