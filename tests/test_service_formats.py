"""Uploads as GeoJSON and WKT, and SDK uploads of shapely geometries: the object id of the JSON form, the
finger radius from the body or the ``finger_radius`` parameter (a conflict is a 422), 415 for other types, a
422 naming the feature, polygon, ring and position of what is wrong, and the JSON limits."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import httpx
import numpy as np
import pytest
import shapely
from _service_server import CUPS, U_SHAPE, Server, star

from service.client import AsyncCagingClient, CagingAPIError, CagingClient
from solver.trace import trace_mask

LIMITS = {"CAGING_MAX_VERTICES": "400", "CAGING_MAX_OBJECT_BYTES": "65536"}
RADIUS = 0.05


def closed(ring: list[list[float]]) -> list[list[float]]:
    return [*ring, ring[0]]


def wkt(polygons: list[list[list[float]]]) -> str:
    rings = ["((" + ", ".join(f"{x!r} {y!r}" for x, y in closed(p)) + "))" for p in polygons]
    return f"MULTIPOLYGON ({', '.join(rings)})"


def multipolygon(polygons: list[list[list[float]]]) -> dict[str, Any]:
    return {"type": "MultiPolygon", "coordinates": [[closed(p)] for p in polygons]}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("formats"), LIMITS).start()
    yield srv
    srv.stop()


def post(server: Server, body: bytes | str, content_type: str, **params: Any) -> httpx.Response:
    data = body.encode() if isinstance(body, str) else body
    headers = {"Content-Type": content_type}
    return httpx.post(f"{server.url}/v1/objects", content=data, headers=headers, params=params, timeout=30)


def accepted(response: httpx.Response) -> str:
    assert response.status_code in (200, 202), response.text
    return str(response.json()["object_id"])


def error(response: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    body = response.json()["error"]
    assert body["code"] == code, body
    return dict(body)


@pytest.mark.parametrize("polygons", [U_SHAPE, CUPS], ids=["u", "cups"])
def test_geojson_and_wkt_have_the_id_and_answers_of_the_json_form(server: Server, polygons: Any) -> None:
    doc = {"polygons": polygons, "finger_radius": RADIUS}
    oid = accepted(post(server, json.dumps(doc), "application/json"))
    geo = multipolygon(polygons)
    feature = {"type": "Feature", "properties": {"finger_radius": RADIUS}, "geometry": geo}
    collection = {"type": "FeatureCollection", "features": [feature]}
    forms = [
        post(server, json.dumps(feature), "application/geo+json"),
        post(server, json.dumps(collection), "application/geo+json; charset=utf-8"),
        post(server, json.dumps(geo), "application/geo+json", finger_radius=RADIUS),
        post(server, json.dumps(feature), "application/geo+json", finger_radius=RADIUS),  # equal: no conflict
        post(server, wkt(polygons), "text/wkt", finger_radius=RADIUS),
        post(server, wkt(polygons), "application/wkt", finger_radius=RADIUS),
        post(server, json.dumps({"polygons": polygons}), "application/json", finger_radius=RADIUS),
    ]
    assert [accepted(r) for r in forms] == [oid] * len(forms)
    with CagingClient(server.url) as client:
        status = client.wait_ready(oid, timeout=60)
        assert status.finger_radius == RADIUS and status.n_polygons == len(polygons)
        answers = client.query(oid, [[[0.9, -0.2], [0.9, 0.7]]])
        assert len(answers) == 1


def test_a_conflicting_radius_is_a_422_naming_both(server: Server) -> None:
    feature = {"type": "Feature", "properties": {"finger_radius": RADIUS}, "geometry": multipolygon(U_SHAPE)}
    err = error(post(server, json.dumps(feature), "application/geo+json", finger_radius=0.1), 422, "invalid_object")
    assert "conflicting finger radii" in err["message"] and "0.1" in err["message"] and "0.05" in err["message"]
    doc = {"polygons": U_SHAPE, "finger_radius": RADIUS}
    err = error(post(server, json.dumps(doc), "application/json", finger_radius=0.1), 422, "invalid_object")
    assert "the body's finger_radius is 0.05" in err["message"], err
    err = error(post(server, wkt(U_SHAPE), "text/wkt", finger_radius=-1), 422, "invalid_request")
    assert err["errors"][0]["loc"] == ["query", "finger_radius"]
    mesh = {
        "mesh": {
            "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
            "faces": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }
    err = error(post(server, json.dumps(mesh), "application/json", finger_radius=0.1), 422, "invalid_request")
    assert "for polygons" in err["message"]


def test_other_content_types_are_a_415_naming_the_accepted(server: Server) -> None:
    for content_type in ("text/plain", "application/xml", "image/png"):
        err = error(post(server, wkt(U_SHAPE), content_type), 415, "unsupported_media_type")
        assert {"application/geo+json", "text/wkt", "application/json"} <= set(err["accepted"])


@pytest.mark.parametrize(
    ("body", "content_type", "message", "where"),
    [
        ('{"type": "Point", "coordinates": [0, 0]}', "application/geo+json", "got type 'Point'", {}),
        ("{not json", "application/geo+json", "not valid JSON", {}),
        (
            json.dumps(
                {
                    "type": "FeatureCollection",
                    "features": [
                        {
                            "type": "Feature",
                            "properties": {},
                            "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]},
                        }
                    ],
                }
            ),
            "application/geo+json",
            "a LineString",
            {"feature": 0},
        ),
        (
            json.dumps({"type": "Polygon", "coordinates": [[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0]]]}),
            "application/geo+json",
            "3D coordinates",
            {"polygon": 0, "ring": 0, "vertex": 0},
        ),
        ("POINT (1 2)", "text/wkt", "a Point, not a Polygon", {}),
        ("POLYGON ((0 0, 1 0", "text/wkt", "not valid WKT", {}),
        ("POLYGON ((0 0, 2 2, 2 0, 0 2, 0 0))", "text/wkt", "", {"polygon": 0}),  # self-intersecting: make_object
    ],
)
def test_bad_bodies_are_a_422_naming_the_problem(
    server: Server, body: str, content_type: str, message: str, where: dict[str, Any]
) -> None:
    err = error(post(server, body, content_type), 422, "invalid_object")
    assert message in err["message"]
    for key, value in where.items():
        assert err[key] == value, err


def test_the_json_limits_hold_for_every_format(server: Server) -> None:
    big = star(500)  # more than CAGING_MAX_VERTICES
    err = error(post(server, wkt(big), "text/wkt"), 422, "limit_exceeded")
    assert err["limit"] == "vertices" and err["value"] == 500
    err = error(post(server, json.dumps(multipolygon(big)), "application/geo+json"), 422, "limit_exceeded")
    assert err["limit"] == "vertices"
    padded = json.dumps({"type": "Feature", "properties": {"note": "x" * 70000}, "geometry": multipolygon(U_SHAPE)})
    error(post(server, padded, "application/geo+json"), 413, "body_too_large")
    error(post(server, wkt(U_SHAPE) + " " * 70000, "text/wkt"), 413, "body_too_large")


def test_the_sdk_uploads_shapely_geometries_and_geojson(server: Server) -> None:
    shapes = shapely.MultiPolygon([shapely.Polygon(p) for p in CUPS])
    with CagingClient(server.url) as client:
        oid = client.upload(CUPS, RADIUS).object_id
        assert client.upload(shapes, finger_radius=RADIUS).object_id == oid
        assert client.upload(shapely.geometry.mapping(shapes), RADIUS).object_id == oid
        assert client.upload({"polygons": CUPS}, RADIUS).object_id == oid
        assert client.upload(shapely.Polygon(U_SHAPE[0])).object_id == client.upload(U_SHAPE).object_id
        with pytest.raises(CagingAPIError, match="conflicting finger radii"):
            client.upload({"polygons": CUPS, "finger_radius": 0.2}, RADIUS)
        mask = np.zeros((12, 20), bool)
        mask[2:9, 2:8] = mask[3:10, 11:18] = True
        traced = trace_mask(mask, 0.5, finger_radius=0.5)  # a mask's object, uploaded as its document
        assert client.upload(traced).object_id == client.upload(traced["polygons"], 0.5).object_id

    async def run() -> list[str]:
        async with AsyncCagingClient(server.url) as aclient:
            return [(await aclient.upload(shapes, finger_radius=RADIUS)).object_id]

    assert asyncio.run(run()) == [oid]


def test_a_washer_in_any_format_has_the_id_of_its_json_form(server: Server) -> None:
    outer, hole = [[0, 0], [10, 0], [10, 10], [0, 10]], [[3, 3], [3, 7], [7, 7], [7, 3]]
    oid = accepted(post(server, json.dumps({"polygons": [outer], "holes": [[hole]]}), "application/json"))
    geo = {"type": "Polygon", "coordinates": [closed(outer), closed(hole)]}
    assert accepted(post(server, json.dumps(geo), "application/geo+json")) == oid
    text = "POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0), (3 3, 3 7, 7 7, 7 3, 3 3))"
    assert accepted(post(server, text, "text/wkt")) == oid
    with CagingClient(server.url) as client:
        assert client.upload(shapely.from_wkt(text)).object_id == oid


def test_the_spec_documents_the_formats_and_the_radius_parameter() -> None:
    from _service_server import REPO

    upload = json.loads((REPO / "openapi" / "openapi.json").read_text())["paths"]["/v1/objects"]["post"]
    content = upload["requestBody"]["content"]
    assert content["application/geo+json"]["schema"]["type"] == "object"
    assert content["text/wkt"]["schema"]["type"] == content["application/wkt"]["schema"]["type"] == "string"
    (param,) = [p for p in upload["parameters"] if p["name"] == "finger_radius"]
    assert param["in"] == "query" and not param["required"]
