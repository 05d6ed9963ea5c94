"""Bad input over HTTP: every case is a clear 4xx naming what is wrong and where, never a 500.

One embedded server with small limits (so the limit cases are cheap), and one with API keys.
"""

from __future__ import annotations

import json
import socket
from typing import Any

import httpx
import numpy as np
import pytest
from _service_server import U_SHAPE, Server, star

import solver
from service.client import CagingClient

LIMITS = {
    "CAGING_MAX_VERTICES": "200",
    "CAGING_MAX_POLYGONS": "5",
    "CAGING_MAX_BODY_BYTES": "65536",
    "CAGING_MAX_BATCH": "1000",
}
SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]
QUERY = {"configurations": [[[5, 5], [6, 6]]]}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("errors"), LIMITS).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def ready_id(server: Server) -> str:
    with CagingClient(server.url) as client:
        oid = client.upload(U_SHAPE).object_id
        client.wait_ready(oid, timeout=60)
    return oid


def _error(response: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["code"] == code, error
    assert error["message"]
    return error


def _post_raw(server: Server, path: str, body: bytes) -> httpx.Response:
    return httpx.post(f"{server.url}{path}", content=body, headers={"Content-Type": "application/json"})


@pytest.mark.parametrize(
    ("body", "loc"),
    [
        (b'{"polygons": [[[0, 0], [1, NaN], [0, 1]]]}', ["polygons", 0, 1, 1]),
        (b'{"polygons": [[[0, 0], [1, 0], [1e999, 1]]]}', ["polygons", 0, 2, 0]),
        (b'{"polygons": [[[0, 0], [1, 0], [-Infinity, 1]]]}', ["polygons", 0, 2, 0]),
        (b'{"polygons": [[[0, 0], [1, 0], [0, 1]]], "finger_radius": NaN}', ["finger_radius"]),
    ],
)
def test_non_finite_numbers(server: Server, body: bytes, loc: list) -> None:
    error = _error(_post_raw(server, "/v1/objects", body), 422, "invalid_request")
    assert error["errors"][0]["loc"] == loc
    assert "finite" in error["errors"][0]["msg"]


@pytest.mark.parametrize(
    ("polygons", "polygon", "words"),
    [
        ([[[0, 0], [1, 1], [1, 0], [0, 1]]], 0, "self"),  # a bow tie
        ([SQUARE, [[1, 0], [2, 0], [2, 1], [1, 1]]], None, "disjoint"),  # two squares sharing an edge
        ([SQUARE, [[1, 1], [2, 1], [2, 2], [1, 2]]], None, "disjoint"),  # touching at a corner
        ([[[0, 0], [4, 0], [4, 4], [0, 4]], [[1, 1], [2, 1], [2, 2], [1, 2]]], 1, "holes"),  # a hole
        ([[[0, 0], [1, 0], [2, 0]]], 0, "area"),  # degenerate
        ([[[0, 0], [1, 0], [1, 0]]], 0, "3 distinct vertices"),
    ],
)
def test_invalid_geometry(server: Server, polygons: list, polygon: int | None, words: str) -> None:
    r = httpx.post(f"{server.url}/v1/objects", json={"polygons": polygons})
    error = _error(r, 422, "invalid_object")
    assert words in error["message"] or words in error["reason"], error
    if polygon is not None:
        assert error["polygon"] == polygon
    else:
        assert error["polygon"] is not None


def test_growth_that_encloses_a_region_makes_a_hole(server: Server) -> None:
    cup = [[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]]
    lid = [[0, 3.2], [3, 3.2], [3, 4], [0, 4]]
    r = httpx.post(f"{server.url}/v1/objects", json={"polygons": [cup, lid], "finger_radius": 0.2})
    assert r.status_code == 202, r.text  # the disc finger in the cup under the lid is trapped (tests/test_holes.py)


def test_invalid_holes_are_422_naming_polygon_hole_and_vertex(server: Server) -> None:
    outer = [[0, 0], [10, 0], [10, 10], [0, 10]]
    inner = [[2, 2], [4, 2], [4, 4], [2, 4]]
    cases = [
        ({"holes": [[inner, [[6, 6], [12, 6], [8, 8]]]]}, (0, 1, 1), "strictly inside"),
        ({"holes": [[[[1, 1], [5, 5], [5, 1], [1, 5]]]]}, (0, 0, 0), "self-intersection"),
        ({"holes": [[inner, [[3, 3], [6, 3], [6, 6], [3, 6]]]]}, (0, 0, None), "overlaps hole 1"),
        ({"holes": [[inner], []]}, (None, None, None), "one entry"),
    ]
    for extra, (polygon, hole, vertex), words in cases:
        r = httpx.post(f"{server.url}/v1/objects", json={"polygons": [outer], **extra})
        error = _error(r, 422, "invalid_object")
        assert words in error["message"], error
        assert (error["polygon"], error.get("hole"), error["vertex"]) == (polygon, hole, vertex), error
    island = {"polygons": [outer, [[2.5, 2.5], [3.5, 2.5], [3.5, 3.5]]], "holes": [[inner], []]}
    error = _error(httpx.post(f"{server.url}/v1/objects", json=island), 422, "invalid_object")
    assert "island" in error["message"] and error["polygon"] == 1
    bad = {"polygons": [outer], "holes": [[[[1, 1], [2, 1]]]]}  # a ring of two vertices: the schema says where
    error = _error(httpx.post(f"{server.url}/v1/objects", json=bad), 422, "invalid_request")
    assert error["errors"][0]["loc"][:3] == ["holes", 0, 0], error


@pytest.mark.parametrize(
    ("doc", "loc"),
    [
        ({"polygons": "square"}, ["polygons"]),
        ({"polygons": [[["0", "0"], [1, 0], [0, 1]]]}, ["polygons", 0, 0, 0]),
        ({"polygons": [[[0, 0, 0], [1, 0], [0, 1]]]}, ["polygons", 0, 0]),
        ({"polygons": [[[True, 0], [1, 0], [0, 1]]]}, ["polygons", 0, 0, 0]),
        ({"polygons": [[[0, 0], [1, 0], [0, 1]]], "finger_radius": "big"}, ["finger_radius"]),
        ({"polygons": [[[0, 0], [1, 0], [0, 1]]], "finger_radius": -1}, ["finger_radius"]),
        ({"polygons": []}, ["polygons"]),
        ({"polygons": [[[0, 0], [1, 0]]]}, ["polygons", 0]),
        ({"shape": [[[0, 0], [1, 0], [0, 1]]]}, ["polygons"]),
        ([1, 2, 3], []),
    ],
)
def test_wrong_types(server: Server, doc: Any, loc: list) -> None:
    error = _error(httpx.post(f"{server.url}/v1/objects", json=doc), 422, "invalid_request")
    assert error["errors"][0]["loc"] == loc


@pytest.mark.parametrize("body", [b'{"polygons": [[[0, 0],', b"", b"polygons", b'{"polygons": [[[0,0]]]}}'])
def test_malformed_json(server: Server, body: bytes) -> None:
    r = _post_raw(server, "/v1/objects", body)
    assert r.status_code == 422
    assert r.json()["error"]["code"] in ("malformed_json", "invalid_request")


def test_limits_are_named(server: Server) -> None:
    error = _error(httpx.post(f"{server.url}/v1/objects", json={"polygons": star(201)}), 422, "limit_exceeded")
    assert (error["limit"], error["value"], error["maximum"]) == ("vertices", 201, 200)
    squares = [[[x + 2 * i, y] for x, y in SQUARE] for i in range(6)]
    error = _error(httpx.post(f"{server.url}/v1/objects", json={"polygons": squares}), 422, "limit_exceeded")
    assert (error["limit"], error["value"], error["maximum"]) == ("polygons", 6, 5)
    growth = {"polygons": star(150), "finger_radius": 0.3}  # more than 200 vertices once grown by the radius
    error = _error(httpx.post(f"{server.url}/v1/objects", json=growth), 422, "limit_exceeded")
    assert (error["limit"], error["maximum"]) == ("vertices", 200)  # a code; the prose is in the message
    assert "after growing by the finger radius" in error["message"]


def test_huge_bodies_are_413(server: Server, ready_id: str) -> None:
    big = b'{"polygons": [[' + b"[0.000000001, 0.000000001]," * 3000 + b"[0, 1]]]}"
    assert len(big) > 65536
    error = _error(_post_raw(server, "/v1/objects", big), 413, "body_too_large")
    assert (error["limit"], error["value"], error["maximum"]) == ("body_bytes", len(big), 65536)

    def chunks():  # no Content-Length: the limit is enforced while the body streams in
        yield b'{"configurations": ['
        for _ in range(4000):
            yield b"[[1.0, 2.0], [3.0, 4.0]],"
        yield b"[[1.0, 2.0], [3.0, 4.0]]]}"

    r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", content=chunks())
    assert _error(r, 413, "body_too_large")["limit"] == "body_bytes"
    assert httpx.get(f"{server.url}/healthz").status_code == 200


def test_body_limit_on_a_raw_socket(server: Server) -> None:
    """A lying client: Content-Length says more than the limit; the answer comes before the body."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
        s.sendall(
            b"POST /v1/objects HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b"Content-Length: 99999999\r\n\r\n{"
        )
        head = s.recv(4096).decode()
    assert head.startswith("HTTP/1.1 413")


@pytest.mark.parametrize(
    ("doc", "code", "loc"),
    [
        ({"configurations": [[1, 2]]}, "invalid_request", ["configurations", 0, 0]),
        ({"configurations": [[[0, 0], [1, 1], [2, 2]]]}, "invalid_request", ["configurations", 0]),
        ({"configurations": [[[0, "1"], [1, 1]]]}, "invalid_request", ["configurations", 0, 0, 1]),
        ({"configurations": [[[0, 1], [1, False]]]}, "invalid_request", ["configurations", 0, 1, 1]),
        ({"configurations": []}, "invalid_request", ["configurations"]),
        ({"configuration": [[[0, 1], [1, 1]]]}, "invalid_request", ["configurations"]),
        ({"configurations": "all"}, "invalid_request", ["configurations"]),
    ],
)
def test_bad_configurations(server: Server, ready_id: str, doc: Any, code: str, loc: list) -> None:
    r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", json=doc)
    assert _error(r, 422, code)["errors"][0]["loc"] == loc


@pytest.mark.parametrize("literal", [b"NaN", b"Infinity", b"1e400"])
def test_non_finite_configurations(server: Server, ready_id: str, literal: bytes) -> None:
    body = b'{"configurations": [[[0, 1], [2, 3]], [[0, ' + literal + b"], [2, 3]]]}"
    r = _post_raw(server, f"/v1/objects/{ready_id}/queries", body)
    assert _error(r, 422, "invalid_request")["errors"][0]["loc"] == ["configurations", 1, 0, 1]


def test_batch_limit_and_malformed_query(server: Server, ready_id: str) -> None:
    doc = {"configurations": [[[5, 5], [6, 6]]] * 1001}
    error = _error(httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", json=doc), 422, "limit_exceeded")
    assert (error["limit"], error["value"], error["maximum"]) == ("batch_size", 1001, 1000)
    r = _post_raw(server, f"/v1/objects/{ready_id}/queries", b'{"configurations": [[[0, 1], [2, 3]')
    assert _error(r, 422, "malformed_json")
    r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", params={"on_collision": "explode"}, json=doc)
    assert r.status_code == 422


def test_configurations_inside_the_object(server: Server, ready_id: str) -> None:
    doc = {"configurations": [[[0.1, 0.1], [3, 3]], [[3, 3], [1.5, 1.0]], [[3, 3], [4, 4]]]}
    rows = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", json=doc).json()["results"]
    assert [r["in_collision"] for r in rows] == [True, True, False]
    assert [r["d_plus"] for r in rows[:2]] == [None, None] and rows[2]["d_plus"] is not None
    r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", params={"on_collision": "reject"}, json=doc)
    error = _error(r, 422, "configuration_in_collision")
    assert error["indices"] == [0, 1] and "configuration 0" in error["message"]


@pytest.mark.parametrize(
    ("method", "suffix"),
    [("GET", ""), ("GET", "/maximal-cages"), ("GET", "/minimal-cages"), ("DELETE", ""), ("POST", "/queries")],
)
def test_unknown_ids_are_404(server: Server, method: str, suffix: str) -> None:
    for oid in ("0" * 64, "not-a-hash", "%00"):
        doc = {"configurations": [[[0, 0], [1, 1]]]} if method == "POST" else None
        r = httpx.request(method, f"{server.url}/v1/objects/{oid}{suffix}", json=doc)
        _error(r, 404, "not_found")


def test_unknown_routes_and_methods(server: Server) -> None:
    _error(httpx.get(f"{server.url}/v2/objects"), 404, "not_found")
    _error(httpx.put(f"{server.url}/v1/objects"), 405, "method_not_allowed")
    options = httpx.options(f"{server.url}/v1/objects/{'0' * 64}")
    _error(options, 405, "method_not_allowed")
    assert options.headers["allow"] == "DELETE, GET"  # every route at the path, not the first one's
    assert httpx.put(f"{server.url}/v1/objects").headers["allow"] == "POST"


@pytest.mark.parametrize("content_type", ["text/plain", "application/x-www-form-urlencoded", "application/xml"])
def test_bodies_that_are_not_json_are_415(server: Server, ready_id: str, content_type: str) -> None:
    for path, doc in [("/v1/objects", {"polygons": U_SHAPE}), (f"/v1/objects/{ready_id}/queries", QUERY)]:
        r = httpx.post(f"{server.url}{path}", content=json.dumps(doc), headers={"Content-Type": content_type})
        error = _error(r, 415, "unsupported_media_type")
        assert error["content_type"] == content_type and content_type in error["message"]
        uploads = ["model/stl", "model/obj", "model/gltf-binary", "model/gltf+json", "model/x-ply"]  # meshes
        polygons = ["application/geo+json", "text/wkt", "application/wkt"]  # GeoJSON, WKT
        # uploads: polygons and meshes; queries: Arrow
        also = polygons + uploads if path == "/v1/objects" else ["application/vnd.apache.arrow.stream"]
        assert error["accepted"] == ["application/json"] + also
    for content_type in ("application/json; charset=utf-8", "application/problem+json"):  # still JSON
        r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", content=json.dumps(QUERY),
                       headers={"Content-Type": content_type})  # fmt: skip
        assert r.status_code == 200, r.text


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory):
    keys = {"CAGING_API_KEYS": "k1-secret-alpha, k2-secret-beta", "CAGING_ACCESS_LOG": "true"}
    srv = Server(tmp_path_factory.mktemp("keys"), {**keys, "CAGING_LOG_LEVEL": "debug"})
    srv.start()
    yield srv
    srv.stop()


def test_api_keys(keyed: Server) -> None:
    url = f"{keyed.url}/v1/objects"
    doc = {"polygons": U_SHAPE}
    batch = {"configurations": [[[5, 5], [6, 6]]]}
    for headers in ({}, {"X-API-Key": "wrong"}, {"X-API-Key": "k1-secret-alph"}, {"X-API-Key": ""}):
        _error(httpx.post(url, json=doc, headers=headers), 401, "unauthorized")
        _error(httpx.get(f"{url}/{'0' * 64}", headers=headers), 401, "unauthorized")
        _error(httpx.post(f"{url}/{'0' * 64}/queries", json=batch, headers=headers), 401, "unauthorized")
    r = httpx.post(url, json=doc, headers={"X-API-Key": "k2-secret-beta"})
    assert r.status_code in (200, 202)
    with CagingClient(keyed.url, api_key="k1-secret-alpha") as client:
        oid = r.json()["object_id"]
        assert client.wait_ready(oid, timeout=60).status == "ready"
        assert len(client.query(oid, batch["configurations"])) == 1
    assert httpx.get(f"{keyed.url}/healthz").status_code == 200  # probes need no key
    assert httpx.get(f"{keyed.url}/metrics").status_code == 200
    log = keyed.log()
    assert "POST /v1/objects" in log  # the access log is on, and debug logging
    assert "secret" not in log


# --- the input range (issue 9): outside it a 422 naming the real cause, never a 500, a failed job or a null


def _scaled(f: float) -> list:
    return [[[x * f, y * f] for x, y in p] for p in U_SHAPE]


def _out_of_range(r: httpx.Response, cause: str) -> dict[str, Any]:
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert (error["code"], error["cause"]) == ("out_of_range", cause), error
    assert error["message"] and error["value"] > 0 and error["bound"] > 0
    return error


@pytest.mark.parametrize(
    ("doc", "cause", "words"),
    [
        ({"polygons": U_SHAPE, "finger_radius": 1e308}, "overflow", "finger_radius"),
        ({"polygons": U_SHAPE, "finger_radius": 1e7}, "radius_too_large", "too large for the object"),
        ({"polygons": _scaled(1e100)}, "overflow", "coordinate"),
        ({"polygons": _scaled(1e155)}, "overflow", "coordinate"),  # used to say "zero area (collinear)"
        ({"polygons": _scaled(1e-100)}, "underflow", "size"),
        ({"polygons": [[[0, 0], [1, 0], [1, 1], [1 - 1e-10, 1 + 1e-10], [0, 1]]]}, "feature_too_small", "edge"),
        (
            {"polygons": [[[0, 0], [1, 0], [1, 1], [0, 1]], [[1 + 1e-10, 0], [2, 0], [2, 1], [1 + 1e-10, 1]]]},
            "feature_too_small",
            "apart",
        ),  # fmt: skip
        (
            {"polygons": [[[x + 1e9, y + 1e9] for x, y in [[0, 0], [1e-7, 0], [1e-7, 1e-7], [0, 1e-7]]]]},
            "feature_too_small",
            "nearer to the origin",
        ),  # fmt: skip
    ],
)
def test_objects_outside_the_range_are_named_at_upload(server: Server, doc: dict, cause: str, words: str) -> None:
    error = _out_of_range(httpx.post(f"{server.url}/v1/objects", json=doc), cause)
    assert words in error["message"], error


def test_the_range_bounds_are_accepted(server: Server) -> None:
    """Just inside the range the job succeeds, and the answers are the unscaled ones scaled."""
    C = np.array([[[0.9, 0.6], [0.9, -0.3]], [[0.2, 1.7], [1.6, 1.7]], [[0.9, 1.0], [2.5, 0.5]]])
    base = solver.analyze(U_SHAPE).query(C)
    with CagingClient(server.url) as client:
        for f in (1e-55, 1e55):
            oid = client.upload(_scaled(f)).object_id
            client.wait_ready(oid, timeout=120)
            got = client.query(oid, C * f)
            np.testing.assert_allclose(got.separation / f, base.separation, rtol=1e-12)
            np.testing.assert_allclose(got.d_plus / f, base.d_plus, rtol=1e-9)
            np.testing.assert_allclose(got.d_minus / f, base.d_minus, rtol=1e-9)
            np.testing.assert_array_equal(got.squeeze_caged, base.squeeze_caged)


@pytest.mark.parametrize("far", [1e308, -1e308, 1e61])
def test_fingers_outside_the_range_are_named(server: Server, ready_id: str, far: float) -> None:
    doc = {"configurations": [[[3, 3], [4, 4]], [[far, 0], [0, far]]]}
    r = httpx.post(f"{server.url}/v1/objects/{ready_id}/queries", json=doc)
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert (error["code"], error["index"]) == ("invalid_configuration", 1), error
    assert "input range" in error["message"]
