"""The input range over HTTP (issue 9): objects and configurations outside it are a 422 at upload or query
naming the real cause and where, never a 500, a failed job, or an answer with null fields."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
import pytest
from _service_server import U_SHAPE, Server

import solver
from service.client import CagingClient


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("range")).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def ready_id(server: Server) -> str:
    with CagingClient(server.url) as client:
        oid = client.upload(U_SHAPE).object_id
        client.wait_ready(oid, timeout=60)
    return oid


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
