"""``solver.formats``: GeoJSON, WKT and shapely objects become the object document, exactly; bad input is a typed
error naming the feature, polygon, ring and position."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
import shapely
from _service_server import CUPS, U_SHAPE
from hypothesis import given, settings
from hypothesis import strategies as st

import solver
from service.catalog import object_id
from solver.formats import from_geojson, from_shapely, from_wkt, object_document

# Awkward decimals: the formats must carry float64 coordinates exactly (WKT and JSON text alike).
ODD = [[[0.1, 1 / 3], [2.7000000000000006, 0.2], [2.5, 1.9], [1e-7, 5.123456789012345]]]
SQUARE = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
HOLE = [[3.0, 3.0], [3.0, 7.0], [7.0, 7.0], [7.0, 3.0]]
ISLAND = [[20.0, 0.0], [22.0, 0.0], [21.0, 2.0]]


def closed(ring: list[list[float]]) -> list[list[float]]:
    return [*ring, ring[0]]


def poly_geojson(*rings: list[list[float]]) -> dict[str, Any]:
    return {"type": "Polygon", "coordinates": [closed(r) for r in rings]}


def feature(geometry: Any, **properties: Any) -> dict[str, Any]:
    return {"type": "Feature", "properties": properties or None, "geometry": geometry}


def oid(doc: dict[str, Any]) -> str:
    """The service's object id of a document without holes."""
    assert "holes" not in doc
    canonical = solver.make_object(doc["polygons"], 0.0).canonical_polygons()
    return object_id(canonical, doc["finger_radius"], solver.FORMAT_VERSION)


def wkt_of(polygons: list[list[list[float]]]) -> str:
    """MULTIPOLYGON text with shortest round-trip digits (shapely's writer keeps only 16 significant digits)."""
    rings = ["((" + ", ".join(f"{float(x)!r} {float(y)!r}" for x, y in closed(p)) + "))" for p in polygons]
    return f"MULTIPOLYGON ({', '.join(rings)})"


@pytest.mark.parametrize("polygons", [U_SHAPE, CUPS, ODD], ids=["u", "cups", "odd"])
def test_every_format_gives_the_json_document(polygons: list[list[list[float]]]) -> None:
    doc = {"polygons": [[[float(x), float(y)] for x, y in p] for p in polygons], "finger_radius": 0.05}
    multi = {"type": "MultiPolygon", "coordinates": [[closed(p)] for p in doc["polygons"]]}
    features = {"type": "FeatureCollection", "features": [feature(poly_geojson(p)) for p in doc["polygons"]]}
    shapes = shapely.MultiPolygon([shapely.Polygon(p) for p in polygons])
    forms = [
        from_geojson(multi, 0.05),
        from_geojson(json.dumps(multi).encode(), 0.05),
        from_geojson(feature(multi, finger_radius=0.05)),
        from_geojson(features, finger_radius=0.05),
        from_wkt(wkt_of(polygons), 0.05),
        from_wkt(wkt_of(polygons).encode(), 0.05),
        from_shapely(shapes, 0.05),
    ]
    if len(polygons) == 1:
        forms += [from_geojson(poly_geojson(doc["polygons"][0]), 0.05), from_shapely(shapes.geoms[0], 0.05)]
    for form in forms:
        assert form == doc
        assert oid(form) == oid(doc)


def test_open_geojson_rings_are_taken_as_they_are() -> None:
    assert from_geojson({"type": "Polygon", "coordinates": [SQUARE]})["polygons"] == [SQUARE]


def test_holes_go_into_the_document_parallel_to_the_polygons() -> None:
    want = {"polygons": [SQUARE, ISLAND], "holes": [[HOLE], []], "finger_radius": 0.0}
    multi = {"type": "MultiPolygon", "coordinates": [[closed(SQUARE), closed(HOLE)], [closed(ISLAND)]]}
    assert from_geojson(multi) == want
    collection = {
        "type": "FeatureCollection",
        "features": [feature(poly_geojson(SQUARE, HOLE)), feature(poly_geojson(ISLAND))],
    }
    assert from_geojson(collection) == want
    wkt = "MULTIPOLYGON (((0 0, 10 0, 10 10, 0 10, 0 0), (3 3, 3 7, 7 7, 7 3, 3 3)), ((20 0, 22 0, 21 2, 20 0)))"
    assert from_wkt(wkt) == want
    assert from_shapely(shapely.from_wkt(wkt)) == want
    assert object_document([[SQUARE, HOLE], [ISLAND]]) == want


def test_a_holed_document_makes_the_object_of_its_json_form() -> None:
    doc = from_wkt("POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0), (3 3, 3 7, 7 7, 7 3, 3 3))")
    obj = solver.make_object(doc["polygons"], doc["finger_radius"], holes=doc["holes"])  # type: ignore[call-arg]
    same = solver.make_object([SQUARE], 0.0, holes=[[HOLE]])  # type: ignore[call-arg]
    assert obj.canonical_polygons() == same.canonical_polygons()


def test_the_finger_radius_comes_from_the_property_or_the_argument_and_a_conflict_is_refused() -> None:
    f = feature(poly_geojson(SQUARE), finger_radius=0.25)
    assert from_geojson(f)["finger_radius"] == 0.25
    assert from_geojson(f, 0.25)["finger_radius"] == 0.25
    assert from_geojson(poly_geojson(SQUARE))["finger_radius"] == 0.0
    with pytest.raises(solver.InvalidFormatError, match="conflicting finger radii.*argument is 0.5.*property is 0.25"):
        from_geojson(f, 0.5)
    two = {"type": "FeatureCollection", "features": [f, feature(poly_geojson(ISLAND), finger_radius=0.3)]}
    with pytest.raises(solver.InvalidFormatError, match="feature 0's .* 0.25, feature 1's .* 0.3"):
        from_geojson(two)
    with pytest.raises(solver.InvalidFormatError, match="finite number >= 0"):
        from_geojson(feature(poly_geojson(SQUARE), finger_radius="1"))
    with pytest.raises(solver.InvalidFormatError, match="finite number >= 0"):
        from_wkt(wkt_of([SQUARE]), -1.0)


def _fails(call: Any, match: str, **where: Any) -> None:
    with pytest.raises(solver.InvalidFormatError, match=match) as info:
        call()
    err = info.value
    assert isinstance(err, solver.InvalidObjectError)
    for key, value in where.items():
        assert getattr(err, key) == value, (key, err.to_dict())
    assert err.to_dict()["message"] == str(err)


@pytest.mark.parametrize(
    ("geojson", "match", "where"),
    [
        ({"type": "Point", "coordinates": [0, 0]}, "got type 'Point'", {}),
        ({"type": "GeometryCollection", "geometries": []}, "got type 'GeometryCollection'", {}),
        ([1, 2], "JSON object with a type", {}),
        ("{not json", "not valid JSON", {}),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [1, NaN], [1, 1]]]}', "NaN is not a JSON number", {}),
        ({"type": "Polygon", "coordinates": []}, "the Polygon is empty", {}),
        ('{"type": "Polygon", "coordinates": ' + "[" * 100_000, "nested too deeply", {}),
        ({"type": "MultiPolygon", "coordinates": [[]]}, "no exterior ring", {"polygon": 0}),
        ({"type": "FeatureCollection", "features": []}, "no features", {}),
        (
            {"type": "FeatureCollection", "features": [feature(poly_geojson(SQUARE)), feature(None)]},
            "got none",
            {"feature": 1},
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [feature({"type": "LineString", "coordinates": [[0, 0], [1, 1]]})],
            },
            "a LineString, not a Polygon",
            {"feature": 0},
        ),
        (poly_geojson([[0, 0, 1], [1, 0, 1], [1, 1, 1]]), "3D coordinates", {"polygon": 0, "ring": 0, "vertex": 0}),
        (poly_geojson(SQUARE, [[3, 3], [3, "7"], [7, 7]]), "finite numbers, got '7'", {"ring": 1, "vertex": 1}),
        (poly_geojson([[0, 0], [1, True], [1, 1]]), "finite numbers, got True", {"vertex": 1}),
        (poly_geojson([[0, 0], [1e400, 0], [1, 1]]), "finite numbers, got inf", {"vertex": 1}),
        (poly_geojson([[0, 0], [1], [1, 1]]), r"\[x, y\], got 1 coordinates", {"vertex": 1}),
        (
            {"type": "MultiPolygon", "coordinates": [[closed(SQUARE)], [[[0, 0], [1, 1], [0, 0]]]]},
            "at least 3",
            {"polygon": 1},
        ),
    ],
)
def test_bad_geojson_is_named(geojson: Any, match: str, where: dict[str, Any]) -> None:
    _fails(lambda: from_geojson(geojson), match, format="GeoJSON", **where)


@pytest.mark.parametrize(
    ("wkt", "match"),
    [
        ("POINT (1 2)", "a Point, not a Polygon"),
        ("LINESTRING (0 0, 1 1)", "a LineString, not a Polygon"),
        ("POLYGON EMPTY", "the Polygon is empty"),
        ("POLYGON Z ((0 0 1, 1 0 1, 1 1 1, 0 0 1))", "3D"),
        ("POLYGON ((0 0, 1 0, 1 1))", "not valid WKT"),
        ("garbage", "not valid WKT"),
        (b"\xff\xfe", "not UTF-8"),
    ],
)
def test_bad_wkt_is_named(wkt: Any, match: str) -> None:
    _fails(lambda: from_wkt(wkt), match, format="WKT")


def test_bad_shapely_geometry_is_named() -> None:
    _fails(lambda: from_shapely(shapely.Point(0, 0)), "a Point, not a Polygon", format="shapely")
    _fails(lambda: from_shapely(shapely.Polygon([(0, 0, 0), (1, 0, 0), (1, 1, 0)])), "3D", format="shapely")
    _fails(lambda: from_shapely([[0, 0], [1, 0], [1, 1]]), "a list, not a Polygon", format="shapely")
    with np.errstate(invalid="ignore"):
        nan = shapely.Polygon([(0, 0), (1, np.nan), (1, 1)])
    _fails(lambda: from_shapely(nan), "finite", polygon=0, ring=0, vertex=1)


coordinate = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=12, unique=True), st.booleans())
def test_wkt_geojson_and_shapely_carry_every_float_exactly(points: list[tuple[float, float]], reverse: bool) -> None:
    ring = [[x + 0.0, y + 0.0] for x, y in (points[::-1] if reverse else points)]
    polygon = shapely.Polygon(ring)
    doc = {"polygons": [ring], "finger_radius": 0.0}
    assert from_shapely(polygon) == doc
    assert from_wkt(wkt_of([ring]).replace("MULTIPOLYGON ((", "POLYGON (").removesuffix(")")) == doc
    assert from_wkt(wkt_of([ring])) == doc
    assert from_geojson(json.dumps(shapely.geometry.mapping(polygon))) == doc
