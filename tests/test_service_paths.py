"""Issue 10 in the service: ``/paths``, ``/plans``, Arrow IPC bodies and answers, content negotiation, and
queries of several objects — over HTTP, through the SDK (sync and async) and the CLI, every answer compared
with the solver run in the test process on the same canonical geometry."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest
from _service_server import BOTTLE, REPO, U_SHAPE, Server, configurations
from walks import caged_walks

import solver
from service.client import AsyncCagingClient, CagingAPIError, CagingClient
from service.columnar import ARROW_STREAM, Ragged, read_stream, to_stream
from service.errors import ApiError
from service.serialize import parse_configurations, parse_paths, paths_json, query_json

pa = pytest.importorskip("pyarrow")

_ARROW = {"Content-Type": ARROW_STREAM, "Accept": ARROW_STREAM}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    env = {"CAGING_WORKERS": "1", "CAGING_MAX_PATHS": "2000", "CAGING_MAX_PATH_WAYPOINTS": "20000",
           "CAGING_MAX_OBJECTS": "4", "CAGING_WARMUP_3D": "false"}  # fmt: skip
    srv = Server(tmp_path_factory.mktemp("paths"), env).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def client(server: Server):
    with CagingClient(server.url, retries=2) as c:
        yield c


@pytest.fixture(scope="module")
def bottle(client: CagingClient) -> tuple[str, solver.Analysis]:
    oid = client.upload(BOTTLE).object_id
    client.wait_ready(oid, timeout=120)
    return oid, solver.analyze(solver.make_object(BOTTLE).canonical_polygons())


def _walks(ref: solver.Analysis, n: int = 300) -> np.ndarray:
    """Caged walks of both problems and uniform ones: every kind of verdict (caged, broken, in collision)."""
    sq = caged_walks(ref, "squeeze", n, 6, seed=1, step=0.05)
    st = caged_walks(ref, "stretch", n, 6, seed=2, step=0.05)
    wide = configurations(BOTTLE, n * 6, seed=3).reshape(n, 6, 2, 2)
    return np.concatenate([sq, st, wide])


def _assert_columns_equal(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert set(got) == set(want)
    for name, col in want.items():
        np.testing.assert_array_equal(got[name], col, err_msg=name)


def test_paths_json_arrow_and_sdk_match_the_solver(server: Server, client: CagingClient, bottle) -> None:
    oid, ref = bottle
    paths = _walks(ref)
    expected = ref.check_paths(paths)
    caged = expected.squeeze.caged_throughout
    assert 0 < caged.sum() < len(caged) and not expected.collision_free.all()  # every kind of verdict
    url = f"{server.url}/v1/objects/{oid}/paths"
    r = httpx.post(url, json={"paths": paths.tolist()}, timeout=60)
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    assert r.json()["results"] == expected.to_records()
    # Arrow both ways, read by pyarrow (what a C++/Rust/JS coordinator reads): the solver's columns
    W, off = paths.reshape(-1, 2, 2), np.arange(len(paths) + 1) * paths.shape[1]
    r = httpx.post(url, content=to_stream({"paths": Ragged(off, W)}), headers=_ARROW, timeout=60)
    assert r.status_code == 200 and r.headers["content-type"] == ARROW_STREAM
    table = pa.ipc.open_stream(r.content).read_all()
    assert table.schema.metadata[b"squeeze_reasons"] == b"collision,separation reached d_plus,not caged"
    _assert_columns_equal({k: table[k].to_numpy() for k in table.column_names}, expected.columns())
    # the SDK, both formats, ragged paths
    ragged = [paths[0][:2], paths[1], paths[2][:1]]
    _assert_columns_equal(client.check_paths(oid, paths), expected.columns())
    _assert_columns_equal(client.check_paths(oid, ragged, format="json"), ref.check_paths(ragged).columns())
    _assert_columns_equal(client.check_paths(oid, ragged), ref.check_paths(ragged).columns())


def test_queries_arrow_equal_json_and_negotiation(server: Server, client: CagingClient, bottle) -> None:
    oid, ref = bottle
    configs = configurations(BOTTLE, 3000, seed=5)
    expected = ref.query(configs)
    url = f"{server.url}/v1/objects/{oid}/queries"
    as_json = httpx.post(url, json={"configurations": configs.tolist()}).json()["results"]
    assert as_json == expected.to_records()  # the vectorized writer writes what the records say
    r = httpx.post(url, content=to_stream({"configurations": configs}), headers=_ARROW)
    assert r.status_code == 200 and r.headers["content-type"] == ARROW_STREAM
    columns, meta = read_stream(r.content)
    assert meta["object_id"] == oid
    for name, col in columns.items():
        np.testing.assert_array_equal(col, getattr(expected, name), err_msg=name)
        nulls = [row[name] is None for row in as_json]
        missing = np.isnan(col) if col.dtype.kind == "f" else (col < 0 if name.endswith("cage_id") else col * False)
        assert list(missing) == nulls, name  # NaN and -1 in Arrow exactly where JSON has null
    for answers in (client.query(oid, configs), client.query(oid, configs, format="json")):
        for name in columns:
            np.testing.assert_array_equal(getattr(answers, name), getattr(expected, name), err_msg=name)
    body = {"configurations": configs[:3].tolist()}
    # the answer follows Accept (q-values), else the body's type; other types are a 406 / 415 naming them
    assert httpx.post(url, content=to_stream({"configurations": configs[:3]}),
                      headers={"Content-Type": ARROW_STREAM}).headers["content-type"] == ARROW_STREAM  # fmt: skip
    r = httpx.post(url, json=body, headers={"Accept": f"application/json;q=0.5, {ARROW_STREAM}"})
    assert r.headers["content-type"] == ARROW_STREAM
    assert httpx.post(url, json=body, headers={"Accept": "*/*"}).headers["content-type"] == "application/json"
    r = httpx.post(url, json=body, headers={"Accept": "text/csv"})
    assert r.status_code == 406 and r.json()["error"]["code"] == "not_acceptable"
    assert r.json()["error"]["available"] == ["application/json", ARROW_STREAM]
    r = httpx.post(url, content=b"1,2", headers={"Content-Type": "text/csv"})
    assert r.status_code == 415 and ARROW_STREAM in r.json()["error"]["accepted"]
    r = httpx.post(f"{server.url}/v1/objects/{oid}/paths", json={"paths": [configs[:2].tolist()]},
                   headers={"Accept": "text/html"})  # fmt: skip
    assert r.status_code == 406
    # bad Arrow bodies: not a stream, the wrong column, a non-finite row
    r = httpx.post(url, content=b"not arrow", headers=_ARROW)
    assert r.status_code == 422 and r.json()["error"]["code"] == "malformed_arrow"
    r = httpx.post(url, content=to_stream({"configs": configs[:2]}), headers=_ARROW)
    assert r.status_code == 422 and r.json()["error"]["column"] == "configurations"
    bad = configs[:4].copy()
    bad[2, 1, 0] = np.nan
    r = httpx.post(url, content=to_stream({"configurations": bad}), headers=_ARROW)
    assert r.status_code == 422 and r.json()["error"]["index"] == 2


def test_paths_bad_input_names_the_path_and_the_waypoint(server: Server, bottle) -> None:
    oid, _ = bottle
    url = f"{server.url}/v1/objects/{oid}/paths"
    ok = [[[0.5, 1.0], [1.2, 1.0]]]
    for doc, loc in (
        ({"paths": [ok, [[[0, 0], [1, "x"]]]]}, ["paths", 1, 0, 1, 1]),
        ({"paths": [ok, ok, []]}, ["paths", 2]),
        ({"paths": [ok, [[[0, 0], [1, True]]]]}, ["paths", 1, 0, 1, 1]),
        ({"paths": [ok, [[[0, 0]]]]}, ["paths", 1, 0, 1]),
        ({"paths": []}, ["paths"]),
    ):
        r = httpx.post(url, json=doc)
        assert r.status_code == 422, doc
        assert r.json()["error"]["errors"][0]["loc"] == loc, doc
    r = httpx.post(url, content=b'{"paths": [[[[0, 0], [1, 1e999]]]]}', headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["error"]["errors"][0]["loc"][:3] == ["paths", 0, 0]
    W = np.zeros((5, 2, 2))
    W[3, 0, 1] = np.inf
    r = httpx.post(url, content=to_stream({"paths": Ragged(np.array([0, 2, 5]), W)}), headers=_ARROW)
    assert r.status_code == 422 and (r.json()["error"]["path"], r.json()["error"]["waypoint"]) == (1, 1)
    empty = to_stream({"paths": Ragged(np.array([0, 2, 2, 5]), np.zeros((5, 2, 2)))})
    r = httpx.post(url, content=empty, headers=_ARROW)
    assert r.status_code == 422 and r.json()["error"]["path"] == 1
    r = httpx.post(url, json={"paths": [ok] * 2001})
    assert r.status_code == 422 and r.json()["error"]["limit"] == "paths" and r.json()["error"]["maximum"] == 2000
    r = httpx.post(url, json={"paths": [ok * 20_000, ok]})
    assert r.status_code == 422 and r.json()["error"]["limit"] == "path_waypoints"


def test_plans_http_and_sdk(server: Server, client: CagingClient, bottle) -> None:
    oid, ref = bottle
    cages = ref.maximal_cages
    g = np.stack([cages.grasp_u[0], cages.grasp_v[0]])
    mid = g.mean(axis=0)
    start, goal = mid + (g - mid) * 1.01, mid + (g - mid) * 1.02  # fingers a little apart from the grasp
    want = ref.plan_path(start, goal, "squeeze")
    assert want.found
    r = httpx.post(f"{server.url}/v1/objects/{oid}/plans", json={"start": start.tolist(), "goal": goal.tolist()})
    assert r.status_code == 200 and r.json() == want.to_dict()
    plan = client.plan_path(oid, start, goal)
    assert plan.found and plan.cage_id == want.cage_id and plan.margin == want.margin
    check = ref.check_paths([plan.waypoints])
    assert check.collision_free[0] and check.squeeze.caged_throughout[0]
    outside = np.array([[-5.0, -5.0], [5.0, 5.0]])
    miss = client.plan_path(oid, outside, goal)
    assert (miss.found, miss.reason, miss.cage_id, miss.waypoints.shape) == (False, "start not caged", -1, (0, 2, 2))
    for doc, loc in (
        ({"start": start.tolist()}, ["goal"]),
        ({"start": start.tolist(), "goal": goal.tolist(), "problem": "twist"}, ["problem"]),
        ({"start": [[0, 0]], "goal": goal.tolist()}, ["start", 1]),
    ):
        r = httpx.post(f"{server.url}/v1/objects/{oid}/plans", json=doc)
        assert r.status_code == 422 and r.json()["error"]["errors"][0]["loc"] == loc, doc


def test_several_objects_in_one_request(server: Server, client: CagingClient, bottle) -> None:
    oid, ref = bottle
    uid = client.upload(U_SHAPE).object_id
    client.wait_ready(uid, timeout=120)
    u_ref = solver.analyze(solver.make_object(U_SHAPE).canonical_polygons())
    a, b = configurations(BOTTLE, 50, seed=7), configurations(U_SHAPE, 40, seed=8)
    missing = "0" * 64
    out = client.query_objects([(oid, a), (missing, a[:2]), (uid, b)])
    assert isinstance(out[1], CagingAPIError) and (out[1].status, out[1].code) == (404, "not_found")
    for answers, want in ((out[0], ref.query(a)), (out[2], u_ref.query(b))):
        np.testing.assert_array_equal(answers.d_plus, want.d_plus)
        np.testing.assert_array_equal(answers.minimal_cage_id, want.minimal_cage_id)
    doc = {"objects": [{"object_id": uid, "configurations": [[[0, 0, 0], [1, 1, 1]]]},
                       {"object_id": "nope", "configurations": b.tolist()},
                       {"object_id": oid, "configurations": a.tolist()}]}  # fmt: skip
    r = httpx.post(f"{server.url}/v1/queries", json=doc)
    assert r.status_code == 200
    items = r.json()["objects"]
    assert [i["object_id"] for i in items] == [uid, "nope", oid]
    assert items[0]["error"]["code"] == "invalid_request" and items[1]["error"]["code"] == "not_found"
    assert items[2]["results"] == ref.query(a).to_records()
    mixed = {"objects": [{"object_id": oid, "configurations": [[[0, 0], [1, 1]], [[0, 0, 0], [1, 1, 1]]]},
                         {"object_id": "ë\U0001f600", "configurations": a[:1].tolist()}]}  # fmt: skip
    items = httpx.post(f"{server.url}/v1/queries", content=json.dumps(mixed)).json()["objects"]
    assert items[0]["error"]["index"] == 1 and items[1]["error"]["code"] == "not_found"
    assert items[1]["object_id"] == "ë\U0001f600"  # echoed (escaped)
    r = httpx.post(f"{server.url}/v1/queries", json={"objects": [{"object_id": oid, "configurations": [[[0, True],
                                                                                                        [1, 1]]]}]})
    assert r.status_code == 422 and r.json()["error"]["errors"][0]["loc"][:2] == ["objects", 0]
    five = {"objects": [{"object_id": oid, "configurations": a[:1].tolist()}] * 5}
    r = httpx.post(f"{server.url}/v1/queries", json=five)
    assert r.status_code == 422 and r.json()["error"]["limit"] == "objects"


def test_async_client_paths_plans_and_objects(server: Server, bottle) -> None:
    oid, ref = bottle
    paths = _walks(ref, 20)

    async def run():
        async with AsyncCagingClient(server.url, retries=2) as c:
            return await c.check_paths(oid, paths), await c.query_objects({oid: paths[:, 0]})

    cols, (answers,) = asyncio.run(run())
    _assert_columns_equal(cols, ref.check_paths(paths).columns())
    np.testing.assert_array_equal(answers.maximal_cage_id, ref.query(paths[:, 0]).maximal_cage_id)


def test_mesh_has_no_paths_or_plans(server: Server, client: CagingClient) -> None:
    pytest.importorskip("trimesh")
    from shapes3d import box

    V, F = box()
    mid = client.upload_mesh(V, F).object_id
    client.wait_ready(mid, timeout=180)
    for route, doc in (("paths", {"paths": [[[[0, 0], [1, 1]]]]}),
                       ("plans", {"start": [[0, 0], [1, 1]], "goal": [[0, 0], [1, 1]]})):  # fmt: skip
        r = httpx.post(f"{server.url}/v1/objects/{mid}/{route}", json=doc)
        assert r.status_code == 422 and r.json()["error"]["code"] == "unsupported", route


def test_parsers_fast_path_agrees_with_the_models() -> None:
    rng = np.random.default_rng(0)
    C = rng.uniform(-1, 1, (100, 2, 2))
    body = json.dumps({"configurations": C.tolist()}).encode()
    np.testing.assert_array_equal(parse_configurations(body, 1000), C)
    spaced = json.dumps({"configurations": C.tolist()}, indent=1).encode()
    np.testing.assert_array_equal(parse_configurations(spaced, 1000), C)
    for bad in (b'{"configurations": [[[0, 1], [1, false]]]}', b'{"configurations": [[[0, 1], [1, "1"]]]}',
                b'{"configurations": [[[0, 1], [1, null]]]}', b'{"configurations": [[0, 1], [1, 2]]}',
                b'{"configurations": [[[0, 1], [1, 2]]], "x": 1}', b'{"configurations": [[[0, 1], [1, [2]]]]}',
                b'{"configurations": [[[0, 1, 2], [1, 2]]]}', b'{"configurations": [[[0, 1], [1, 2], [3, 4]]]}',
                b'{"configurations": []}', b'{"configurations": [[[0, 1], [1, 1e999]]]}'):  # fmt: skip
        with pytest.raises(ApiError) as err:
            parse_configurations(bad, 1000)
        assert err.value.http_status == 422
    P = rng.uniform(-1, 1, (7, 3, 2, 2))
    W, off = parse_paths(json.dumps({"paths": [p.tolist() for p in P] + [P[0, :1].tolist()]}).encode(), 10, 100)
    np.testing.assert_array_equal(W, np.concatenate([P.reshape(-1, 2, 2), P[0, :1]]))
    np.testing.assert_array_equal(off, [0, 3, 6, 9, 12, 15, 18, 21, 22])


def test_json_writers_equal_the_records_at_every_size() -> None:
    ref = solver.analyze(U_SHAPE)
    for n in (1, 32, 33, 700):
        C = configurations(U_SHAPE, n, seed=n)
        assert json.loads(query_json(ref.query(C)))["results"] == ref.query(C).to_records()
        P = np.concatenate([caged_walks(ref, "squeeze", n, 4, seed=n), C[:, None].repeat(4, axis=1)])
        res = ref.check_paths(P)
        assert json.loads(paths_json(res))["results"] == res.to_records()
    only = solver.analyze(U_SHAPE, minimal=False).check_paths(P)
    assert json.loads(paths_json(only))["results"] == only.to_records()


def _caging(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "service.cli", *args]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)


def test_cli_path_and_plan(tmp_path: Path) -> None:
    obj = tmp_path / "u.json"
    obj.write_text(json.dumps({"polygons": U_SHAPE}))
    ref = solver.analyze(U_SHAPE)
    paths = caged_walks(ref, "squeeze", 30, 5, seed=4)
    (tmp_path / "paths.json").write_text(json.dumps({"paths": paths.tolist()}))
    out = tmp_path / "out.json"
    done = _caging("path", str(obj), str(tmp_path / "paths.json"), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["results"] == ref.check_paths(paths).to_records()
    done = _caging("plan", str(obj), "--start", "0.9,-0.05,0.9,0.5", "--goal", "0.6,-0.05,0.6,0.5")
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)
    want = ref.plan_path([[0.9, -0.05], [0.9, 0.5]], [[0.6, -0.05], [0.6, 0.5]])
    assert plan == want.to_dict() and plan["found"]
    (tmp_path / "bad.json").write_text(json.dumps({"paths": [paths[0].tolist(), [[[0, 0], [1, "x"]]]]}))
    done = _caging("path", str(obj), str(tmp_path / "bad.json"))
    assert done.returncode == 2 and "paths[1][0][1][1]" in done.stderr
    done = _caging("plan", str(obj), "--start", "0,0,1", "--goal", "0,0,1,1")
    assert done.returncode == 2 and "ux,uy,vx,vy" in done.stderr
