"""Objects with holes over HTTP and the SDK: upload, status, ids, queries (trapped), artifacts and the CLI.

The answers are the library's (tests/test_holes.py checks those against the brute force); here the service
must carry the holes from the upload to the worker's analysis and back, and keep ids of objects without holes.
"""

from __future__ import annotations

import json
import subprocess
import sys

import httpx
import numpy as np
import pytest
from _service_server import REPO, Server

import solver
from service.catalog import object_id
from service.client import CagingClient

MUG = [[[0, 0], [4, 0], [4, 1], [6, 1], [6, 4], [4, 4], [4, 5], [0, 5]]]
MUG_HOLES = [[[[4.5, 1.6], [5.4, 1.6], [5.4, 3.4], [4.5, 3.4]]]]
CONFIGS = np.array([
    [[5.0, 2.5], [-1.0, -1.0]],  # one finger in the handle's hole: trapped
    [[4.7, 2.0], [5.2, 3.0]],  # both in the hole
    [[4.3, 2.0], [5.0, 2.5]],  # one in the material: in collision
    [[-1.0, 2.5], [7.0, 2.5]],  # both outside: the filled mug's answer
    [[4.5, 2.5], [7.0, 7.0]],  # on the hole's boundary: free, trapped
])  # fmt: skip


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("holes")).start()
    yield srv
    srv.stop()


def test_upload_status_and_queries_with_holes(server: Server) -> None:
    with CagingClient(server.url) as client:
        accepted = client.upload(MUG, holes=MUG_HOLES)
        obj = solver.make_object(MUG, holes=MUG_HOLES)
        oid = object_id(obj.canonical_polygons(), 0.0, solver.FORMAT_VERSION, obj.canonical_holes())
        assert accepted.object_id == oid
        status = client.wait_ready(oid, timeout=60)
        assert (status.n_polygons, status.n_holes, status.n_vertices) == (1, 1, 12)
        answers = client.query(oid, CONFIGS)
    ref = solver.analyze(MUG, holes=MUG_HOLES).query(CONFIGS)
    assert answers.trapped.tolist() == ref.trapped.tolist() == [True, True, False, False, True]
    for name in ("in_collision", "d_plus", "squeeze_caged", "maximal_cage_id", "d_minus", "stretch_caged"):
        np.testing.assert_array_equal(getattr(answers, name), getattr(ref, name), err_msg=name)
    filled = solver.analyze(MUG).query(CONFIGS[3:4])
    assert answers.d_plus[3] == filled.d_plus[0] and answers.d_minus[3] == filled.d_minus[0]

    rows = httpx.post(f"{server.url}/v1/objects/{oid}/queries", json={"configurations": CONFIGS.tolist()}).json()
    first = rows["results"][0]
    assert first["trapped"] is True and first["squeeze_caged"] is True and first["stretch_caged"] is True
    assert first["d_plus"] is None and first["d_minus"] is None and first["maximal_cage_id"] is None
    assert first["separation"] == pytest.approx(np.hypot(6, 3.5))
    assert all(row["trapped"] is False for row in rows["results"][2:4])


def test_holes_change_the_id_and_empty_holes_do_not(server: Server) -> None:
    plain = httpx.post(f"{server.url}/v1/objects", json={"polygons": MUG})
    assert plain.status_code in (200, 202)
    oid = plain.json()["object_id"]
    assert oid == object_id(solver.make_object(MUG).canonical_polygons(), 0.0, solver.FORMAT_VERSION)
    for holes in ([[]], None):
        r = httpx.post(f"{server.url}/v1/objects", json={"polygons": MUG, "holes": holes})
        assert r.json()["object_id"] == oid
    reversed_hole = [[MUG_HOLES[0][0][::-1]]]
    a = httpx.post(f"{server.url}/v1/objects", json={"polygons": MUG, "holes": MUG_HOLES}).json()["object_id"]
    b = httpx.post(f"{server.url}/v1/objects", json={"polygons": MUG, "holes": reversed_hole}).json()["object_id"]
    assert a == b != oid
    status = httpx.get(f"{server.url}/v1/objects/{oid}").json()
    assert status["n_holes"] == 0


def test_cli_query_reads_holes(tmp_path) -> None:
    path = tmp_path / "mug.json"
    path.write_text(json.dumps({"polygons": MUG, "holes": MUG_HOLES}))
    configs = tmp_path / "configs.json"
    configs.write_text(json.dumps({"configurations": CONFIGS[:2].tolist()}))
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "query", str(path), str(configs)],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    rows = rows["results"] if isinstance(rows, dict) else rows
    assert [r["trapped"] for r in rows] == [True, True]
