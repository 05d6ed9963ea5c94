"""The service end to end in the embedded mode (SQLite index, SqliteHuey): a real ``caging serve`` over HTTP.

Upload -> poll -> cages -> queries, with the SDK and with raw HTTP; every answer is compared with the solver
run in the test process on the same canonical geometry.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
from pathlib import Path

import httpx
import numpy as np
import pytest
from _service_server import BOTTLE, CUPS, U_SHAPE, Server, configurations, near_grasps, star

import solver
from service.catalog import object_id
from service.client import AsyncCagingClient, CagingClient


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("api"), {"CAGING_WORKERS": "2"}).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def client(server: Server):
    with CagingClient(server.url, retries=2) as c:
        yield c


def _canonical(polygons: list) -> list:
    return solver.make_object(polygons).canonical_polygons()


def _reference(polygons: list, radius: float = 0.0) -> solver.Analysis:
    return solver.analyze(_canonical(polygons), radius)


def _assert_answers_equal(answers, expected) -> None:
    for name in (
        "separation", "in_collision", "d_plus", "squeeze_caged", "maximal_cage_id",
        "d_minus", "stretch_caged", "minimal_cage_id",
    ):  # fmt: skip
        np.testing.assert_array_equal(getattr(answers, name), getattr(expected, name), err_msg=name)


def test_upload_poll_cages_and_queries_match_the_solver(client: CagingClient, server: Server) -> None:
    accepted = client.upload(BOTTLE)
    assert accepted.status in ("queued", "running", "ready")
    assert accepted.object_id == object_id(_canonical(BOTTLE), 0.0, solver.FORMAT_VERSION)
    status = client.wait_ready(accepted.object_id, timeout=60)
    ref = _reference(BOTTLE)
    assert status.status == "ready" and status.progress == 1.0 and status.error is None
    assert (status.n_vertices, status.n_polygons, status.finger_radius) == (16, 1, 0.0)
    assert status.counts.model_dump() == ref.counts == {"maximal_cages": 5, "minimal_cages": 2}
    assert {"maximal", "minimal", "total", "queued"} <= set(status.timings)

    maximal = [c.model_dump() for c in client.maximal_cages(accepted.object_id)]
    minimal = [c.model_dump() for c in client.minimal_cages(accepted.object_id)]
    as_tuples = [c.to_dict() for c in ref.maximal_cages], [c.to_dict() for c in ref.minimal_cages]
    for got, want in zip((maximal, minimal), as_tuples, strict=True):
        assert len(got) == len(want)
        for g, w in zip(got, want, strict=True):
            assert g["grasp"]["u"] == tuple(w["grasp"]["u"]) and g["grasp"]["v"] == tuple(w["grasp"]["v"])
            g["grasp"]["u"], g["grasp"]["v"] = w["grasp"]["u"], w["grasp"]["v"]
            assert g == w

    caged = near_grasps(ref)
    configs = np.concatenate([caged, configurations(BOTTLE, 2000)])
    answers = client.query(accepted.object_id, configs)
    _assert_answers_equal(answers, ref.query(configs))
    k = len(caged)
    assert answers.squeeze_caged[:k].sum() == 10 and answers.stretch_caged[:k].sum() == 4
    assert set(answers.maximal_cage_id[:10]) <= {c.cage_id for c in ref.maximal_cages}
    assert np.all(answers.d_plus[:10] > answers.separation[:10])
    assert answers.in_collision[k:].any() and np.isnan(answers.d_plus[k:][answers.in_collision[k:]]).all()


def test_raw_http_vocabulary_and_collisions(server: Server, client: CagingClient) -> None:
    oid = client.upload(U_SHAPE).object_id
    client.wait_ready(oid, timeout=60)
    inside, pocket, free = [[0.2, 0.2], [1.0, 1.0]], [[0.9, 0.8], [0.9, 1.2]], [[-1.0, -1.0], [3.0, 3.0]]
    r = httpx.post(f"{server.url}/v1/objects/{oid}/queries", json={"configurations": [inside, pocket, free]})
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    rows = r.json()["results"]
    assert [list(row) for row in rows] == [
        ["separation", "in_collision", "d_plus", "squeeze_caged", "maximal_cage_id",
         "d_minus", "stretch_caged", "minimal_cage_id", "trapped"]
    ] * 3  # fmt: skip
    expected = _reference(U_SHAPE).query(np.array([inside, pocket, free])).to_records()
    assert rows == expected
    assert rows[0]["in_collision"] is True and rows[0]["d_plus"] is None and rows[0]["d_minus"] is None
    assert rows[2]["d_plus"] == pytest.approx(np.hypot(4, 4)) and rows[2]["squeeze_caged"] is False

    rejected = httpx.post(
        f"{server.url}/v1/objects/{oid}/queries", params={"on_collision": "reject"},
        json={"configurations": [free, inside, pocket, inside]},
    )  # fmt: skip
    assert rejected.status_code == 422
    error = rejected.json()["error"]
    assert error["code"] == "configuration_in_collision" and error["indices"] == [1, 3]
    assert error["message"].startswith("configuration 1:")


def test_same_geometry_same_id_and_computed_once(server: Server, client: CagingClient) -> None:
    first = client.upload(CUPS)
    client.wait_ready(first.object_id, timeout=60)
    variants = [
        [CUPS[1], CUPS[0]],  # polygon order
        [p[::-1] for p in CUPS],  # orientation
        [p[3:] + p[:3] for p in CUPS],  # start vertex
    ]
    for variant in variants:
        r = httpx.post(f"{server.url}/v1/objects", json={"polygons": variant, "finger_radius": 0.0})
        assert r.status_code == 200, r.text
        assert r.json() == {"object_id": first.object_id, "status": "ready"}
        assert r.headers["location"] == f"/v1/objects/{first.object_id}"
    assert client.upload(CUPS, finger_radius=0.01).object_id != first.object_id
    moved = [[[x + 1e-9, y] for x, y in p] for p in CUPS]  # coordinates are hashed exactly
    assert client.upload(moved).object_id != first.object_id

    polygons = star(400, seed=11)
    with concurrent.futures.ThreadPoolExecutor(8) as pool:
        ids = set(pool.map(lambda _: client.upload(polygons).object_id, range(16)))
    assert len(ids) == 1
    (oid,) = ids
    status = client.wait_ready(oid, timeout=90)
    assert status.attempts == 1
    assert server.log().count(f"job {oid} ready") == 1


def test_not_ready_object_is_409_with_retry_after(server: Server, client: CagingClient) -> None:
    oid = client.upload(star(1500, seed=3)).object_id
    r = httpx.get(f"{server.url}/v1/objects/{oid}")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] in ("queued", "running") and 0.0 <= body["progress"] <= 1.0
    assert r.headers["retry-after"] == "1"
    for method, path, doc in [
        ("GET", "maximal-cages", None),
        ("GET", "minimal-cages", None),
        ("POST", "queries", {"configurations": [[[5, 5], [6, 6]]]}),
        ("GET", "render.svg", None),
        ("GET", "caging-region?u=0,0", None),
    ]:
        r = httpx.request(method, f"{server.url}/v1/objects/{oid}/{path}", json=doc)
        assert r.status_code == 409, r.text
        assert r.headers["retry-after"] == "1", path
        assert r.json()["error"]["code"] == "not_ready"
        assert r.json()["error"]["status"] in ("queued", "running")
    client.delete(oid)  # cancels the job


def test_delete_then_unknown(server: Server, client: CagingClient) -> None:
    oid = client.upload(U_SHAPE, finger_radius=0.02).object_id
    client.wait_ready(oid, timeout=60)
    assert httpx.delete(f"{server.url}/v1/objects/{oid}").status_code == 204
    for method, path in [("GET", ""), ("GET", "/maximal-cages"), ("DELETE", "")]:
        r = httpx.request(method, f"{server.url}/v1/objects/{oid}{path}")
        assert r.status_code == 404 and r.json()["error"]["code"] == "not_found"
    r = httpx.post(f"{server.url}/v1/objects/{oid}/queries", json={"configurations": [[[5, 5], [6, 6]]]})
    assert r.status_code == 404
    again = client.upload(U_SHAPE, finger_radius=0.02)  # deleted objects can come back
    assert again.object_id == oid and again.status in ("queued", "running")
    assert client.wait_ready(oid, timeout=60).counts.maximal_cages == _reference(U_SHAPE, 0.02).counts["maximal_cages"]


def test_health_readiness_and_metrics(server: Server, client: CagingClient) -> None:
    assert httpx.get(f"{server.url}/healthz").json() == {"status": "ok"}
    ready = client.ready()
    assert ready.status == "ok" and ready.checks == {"store": "ok", "queue": "ok", "workers": "ok", "kernels": "ok"}
    oid = client.upload(U_SHAPE).object_id
    client.wait_ready(oid, timeout=60)
    for _ in range(3):
        client.query(oid, [[[-1.0, -1.0], [3.0, 3.0]]])
    text = httpx.get(f"{server.url}/metrics").text
    route = 'route="/v1/objects/{object_id}/queries"'
    assert f'caging_http_request_duration_seconds_count{{method="POST",{route},status="200"}}' in text
    metrics = {}
    for line in text.splitlines():
        if line and not line.startswith("#"):
            name, value = line.rsplit(" ", 1)
            metrics[name] = float(value)
    assert metrics['caging_jobs{state="ready"}'] >= 1
    assert metrics["caging_queue_depth"] >= 0
    assert metrics["caging_cache_hits_total"] >= 2 and metrics["caging_cache_misses_total"] >= 1


def test_async_client_matches_sync(server: Server, client: CagingClient) -> None:
    configs = configurations(CUPS, 300, seed=7)

    async def go() -> tuple:
        async with AsyncCagingClient(server.url) as ac:
            oid = (await ac.upload(CUPS)).object_id
            await ac.wait_ready(oid, timeout=60)
            return oid, await ac.query(oid, configs), await ac.minimal_cages(oid)

    oid, answers, minimal = asyncio.run(go())
    _assert_answers_equal(answers, client.query(oid, configs))
    assert [c.cage_id for c in minimal] == [c.cage_id for c in client.minimal_cages(oid)]


def test_data_dir_layout(server: Server) -> None:
    data = Path(server.data_dir)
    assert (data / "index.sqlite3").exists() and (data / "queue.sqlite3").exists()
    blobs = list((data / "blobs").rglob("*.analysis"))
    assert blobs and not list((data / "blobs").rglob(".tmp-*"))
