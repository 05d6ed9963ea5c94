"""Meshes over HTTP against a real ``caging serve``: uploads in every file format (one object, one id), invalid
meshes (422 naming the face or edge), content types (415), limits, 3D queries, paged cage lists and their
exports, caging regions and glTF scenes (parsed as meshes by trimesh, compared with the solver in the test
process), the SDK (sync and async), and a service without the [3d] extra.
"""

from __future__ import annotations

import asyncio
import io
import json
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import orjson
import pytest
from _service_server import REPO, Server

import solver
from service.catalog import GEO_TYPES, mesh_object_id
from service.client import AsyncCagingClient, CagingAPIError, CagingClient
from service.columnar import Ragged, read_stream
from tests.bruteforce3d import inside_mesh

trimesh = pytest.importorskip("trimesh")
from trimesh.exchange.gltf import export_gltf  # noqa: E402

EXAMPLES = json.loads((REPO / "service" / "static" / "mesh-examples.json").read_text())
DISC = EXAMPLES[0]  # 256 faces, one cage, d+ = 1 (coordinates multiples of 1/256: exact in every format)
PAIR = EXAMPLES[2]  # two bodies, two cages
MAX_FACES = 300
MAX_MESH_BYTES = 200_000
U_TOP = [0.1, 0.05, 0.2]  # finger 1 in the disc's upper dimple


def _doc(example: dict[str, Any]) -> dict[str, Any]:
    return {"mesh": example["mesh"], "finger_radius": 0.0}


def _analysis(example: dict[str, Any]) -> Any:
    """The analysis the service computes: of the canonical mesh (its cells, hence the pieces' cell ids, are
    those of the canonical face and vertex order; every other column is the same for any order)."""
    return solver.analyze(solver.mesh_from_json(solver.mesh_from_json(_doc(example)).canonical_dict()))


def _trimesh(example: dict[str, Any]) -> Any:
    m = example["mesh"]
    return trimesh.Trimesh(np.array(m["vertices"]), np.array(m["faces"]), process=False)


def _files(example: dict[str, Any]) -> dict[str, tuple[bytes, str]]:
    """The mesh written by trimesh in every format the API takes: name -> (body, Content-Type)."""
    m = _trimesh(example)

    def raw(ft: str) -> bytes:
        data = m.export(file_type=ft)
        return data.encode() if isinstance(data, str) else data

    gltf = export_gltf(m.scene(), embed_buffers=True)["model.gltf"]
    return {
        "stl": (raw("stl"), "model/stl"),
        "stl_ascii": (raw("stl_ascii"), "model/stl"),
        "obj": (raw("obj"), "model/obj"),
        "ply": (raw("ply"), "model/x-ply"),
        "glb": (raw("glb"), "model/gltf-binary"),
        "gltf": (gltf, "model/gltf+json"),
        "json": (orjson.dumps(_doc(example)), "application/json"),
    }


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    env = {"CAGING_WORKERS": "1", "CAGING_MAX_FACES": str(MAX_FACES), "CAGING_MAX_MESH_BYTES": str(MAX_MESH_BYTES),
           "CAGING_WARMUP_3D": "true"}  # fmt: skip
    srv = Server(tmp_path_factory.mktemp("mesh"), env).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def client(server: Server):
    with CagingClient(server.url, timeout=60) as c:
        yield c


@pytest.fixture(scope="module")
def disc(client: CagingClient) -> tuple[str, Any]:
    """The disc uploaded and ready, and its analysis computed in this process."""
    oid = client.upload_mesh(_doc(DISC)).object_id
    client.wait_ready(oid, timeout=120)
    return oid, _analysis(DISC)


@pytest.fixture(scope="module")
def pair(client: CagingClient) -> tuple[str, Any]:
    oid = client.upload_mesh(_doc(PAIR)).object_id
    client.wait_ready(oid, timeout=120)
    return oid, _analysis(PAIR)


def _post(server: Server, body: bytes, content_type: str) -> httpx.Response:
    return httpx.post(f"{server.url}/v1/objects", content=body, headers={"Content-Type": content_type}, timeout=60)


def _error(r: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    error: dict[str, Any] = r.json()["error"]
    assert error["code"] == code, error
    return error


# --- uploads -------------------------------------------------------------------------------------------


def test_every_file_format_is_one_object(server: Server, disc: tuple[str, Any]) -> None:
    oid, res = disc
    assert oid == mesh_object_id(res.mesh.canonical_bytes(), solver.MESH_FORMAT_VERSION)
    for name, (body, content_type) in _files(DISC).items():
        r = _post(server, body, content_type)
        assert r.status_code == 200, (name, r.text)  # computed already: the same object
        assert r.json() == {"object_id": oid, "status": "ready"}, name
    # the same mesh written down differently: vertices permuted, faces shuffled and rotated
    V, F = np.array(DISC["mesh"]["vertices"]), np.array(DISC["mesh"]["faces"])
    rng = np.random.default_rng(0)
    perm = rng.permutation(len(V))
    F2 = np.argsort(perm)[F][rng.permutation(len(F))]
    F2 = np.take_along_axis(F2, (rng.integers(0, 3, len(F2))[:, None] + np.arange(3)) % 3, axis=1)
    doc = {"mesh": {"vertices": V[perm].tolist(), "faces": F2.tolist()}}
    assert _post(server, orjson.dumps(doc), "application/json").json()["object_id"] == oid
    status = httpx.get(f"{server.url}/v1/objects/{oid}").json()
    assert status["kind"] == "mesh" and status["n_polygons"] is None
    assert (status["n_vertices"], status["n_faces"], status["n_bodies"]) == (130, 256, 1)
    assert status["counts"] == {"maximal_cages": 1, "minimal_cages": None}


def test_invalid_meshes_are_422_naming_the_face_or_edge(server: Server) -> None:
    V, F = DISC["mesh"]["vertices"], DISC["mesh"]["faces"]
    holed = {"mesh": {"vertices": V, "faces": F[1:]}}
    err = _error(_post(server, orjson.dumps(holed), "application/json"), 422, "invalid_object")
    assert "not closed" in err["message"] and err["edge"] is not None and err["face"] is not None
    # the same hole in an STL file: named by the file's own vertex indices
    m = _trimesh(DISC)
    stl = trimesh.Trimesh(m.vertices, m.faces[1:], process=False).export(file_type="stl")
    err = _error(_post(server, stl, "model/stl"), 422, "invalid_object")
    assert "not closed" in err["message"] and len(err["edge"]) == 2
    flipped = [list(f) for f in F]
    flipped[7] = flipped[7][::-1]
    err = _error(_post(server, orjson.dumps({"mesh": {"vertices": V, "faces": flipped}}), "application/json"), 422,
                 "invalid_object")  # fmt: skip
    assert "inconsistently oriented" in err["message"] and 7 in (err["face"], err["other_face"])
    PV, PF = EXAMPLES[1]["mesh"]["vertices"], EXAMPLES[1]["mesh"]["faces"]  # the plate, 124 faces
    moved = np.array(PV) + [0.5, 0.0, 0.0]  # a second copy overlapping the first: two bodies meet
    both = {"mesh": {"vertices": PV + moved.tolist(), "faces": PF + (np.array(PF) + len(PV)).tolist()}}
    err = _error(_post(server, orjson.dumps(both), "application/json"), 422, "invalid_object")
    assert "touch or overlap" in err["message"] and err["face"] is not None and err["other_face"] is not None
    out_of_range = {"mesh": {"vertices": V, "faces": F[:-1] + [[0, 1, len(V)]]}}
    err = _error(_post(server, orjson.dumps(out_of_range), "application/json"), 422, "invalid_object")
    assert err["face"] == len(F) - 1
    err = _error(_post(server, orjson.dumps({**_doc(DISC), "finger_radius": 0.1}), "application/json"), 422,
                 "invalid_object")  # fmt: skip
    assert "ball fingers" in err["message"]
    bad = _error(_post(server, orjson.dumps({"mesh": {"vertices": V, "faces": [[0, 1]] + F}}), "application/json"),
                 422, "invalid_request")  # fmt: skip
    assert bad["errors"][0]["loc"][:3] == ["mesh", "faces", 0]
    _error(_post(server, b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n", "model/stl"), 422, "invalid_object")
    _error(_post(server, b"glTF\x02\x00\x00\x00garbage", "model/gltf-binary"), 422, "invalid_object")
    external = {"asset": {"version": "2.0"}, "buffers": [{"uri": "file:///etc/passwd", "byteLength": 12}]}
    err = _error(_post(server, orjson.dumps(external), "model/gltf+json"), 422, "invalid_object")
    assert "could not be read" in err["message"]


def test_content_types_and_limits(server: Server) -> None:
    err = _error(_post(server, b"\x89PNG", "image/png"), 415, "unsupported_media_type")
    assert {"application/json", "model/stl", "model/obj", "model/gltf-binary", "model/gltf+json"} <= set(
        err["accepted"]
    )
    _error(_post(server, b"#VRML V2.0", "model/vrml"), 415, "unsupported_media_type")
    big = solver.make_mesh(*_fine_disc())  # 576 faces, over the server's limit of 300
    doc = {"mesh": {"vertices": big.vertices.tolist(), "faces": big.faces.tolist()}}
    err = _error(_post(server, orjson.dumps(doc), "application/json"), 422, "limit_exceeded")
    assert (err["limit"], err["value"], err["maximum"]) == ("faces", 576, MAX_FACES)
    stl = trimesh.Trimesh(big.vertices, big.faces, process=False).export(file_type="stl")
    _error(_post(server, stl, "model/stl"), 422, "limit_exceeded")
    huge = _trimesh(DISC).export(file_type="stl_ascii").encode() * 5  # over CAGING_MAX_MESH_BYTES
    assert len(huge) > MAX_MESH_BYTES
    err = _error(_post(server, huge, "model/stl"), 413, "body_too_large")
    assert (err["limit"], err["maximum"]) == ("body_bytes", MAX_MESH_BYTES)


def _fine_disc() -> tuple[np.ndarray, np.ndarray]:
    from tests.shapes3d import biconcave_disc

    return biconcave_disc(24, 5)


# --- queries, cages, exports -----------------------------------------------------------------------------


def _configs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    dimples = np.stack([np.c_[rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(0.15, 0.45, n)],
                        np.c_[rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(-0.45, -0.15, n)]], axis=1)  # fmt: skip
    return np.concatenate([dimples, rng.uniform(-2.5, 2.5, (n, 2, 3))])


def test_queries_are_the_solver_answers(server: Server, client: CagingClient, disc: tuple[str, Any]) -> None:
    oid, res = disc
    C = _configs(500)
    expected = res.query(C)
    r = httpx.post(f"{server.url}/v1/objects/{oid}/queries", content=orjson.dumps({"configurations": C.tolist()}))
    assert r.status_code == 200, r.text
    rows = r.json()["results"]
    assert rows == expected.to_records()
    assert all(row["d_minus"] is None and row["minimal_cage_id"] is None and not row["stretch_caged"] for row in rows)
    assert expected.squeeze_caged.sum() > 100 and expected.in_collision.sum() > 10
    answers = client.query(oid, C)  # numpy in, numpy out
    np.testing.assert_array_equal(answers.squeeze_caged, expected.squeeze_caged)
    np.testing.assert_array_equal(answers.maximal_cage_id, expected.maximal_cage_id)
    np.testing.assert_array_equal(np.nan_to_num(answers.d_plus, nan=-1), np.nan_to_num(expected.d_plus, nan=-1))
    assert np.isnan(answers.d_minus).all() and (answers.minimal_cage_id == -1).all()
    # planar configurations for a mesh: a 422 naming the first point that lacks its z
    flat = {"configurations": [[[0, 0, 0.2], [0, 0, -0.2]], [[0, 0], [1, 1]]]}
    err = _error(httpx.post(f"{server.url}/v1/objects/{oid}/queries", json=flat), 422, "invalid_request")
    assert err["errors"][0]["loc"] == ["configurations", 1, 0, 2]
    inside = {"configurations": [[[0, 0, 0.2], [1.8, 0, 0]]]}
    r = httpx.post(f"{server.url}/v1/objects/{oid}/queries?on_collision=reject", json=inside)
    assert _error(r, 422, "configuration_in_collision")["indices"] == [0]


def test_cage_pages_and_exports_round_trip(server: Server, client: CagingClient, pair: tuple[str, Any]) -> None:
    import pyarrow as pa
    import pyarrow.ipc

    oid, res = pair
    table = res.maximal_cages
    assert len(table) == 2 and table.dim == 3
    expected = [c.to_dict() for c in table]
    page = httpx.get(f"{server.url}/v1/objects/{oid}/maximal-cages", params={"limit": 1}).json()
    assert page["total"] == 2 and page["has_more"] and page["cages"] == expected[:1]
    rest = httpx.get(f"{server.url}{page['next']}").json()
    assert rest["cages"] == expected[1:] and not rest["has_more"]
    lines = httpx.get(f"{server.url}/v1/objects/{oid}/maximal-cages", headers={"Accept": "application/x-ndjson"})
    assert [orjson.loads(x) for x in lines.content.splitlines()] == expected
    arrow = httpx.get(
        f"{server.url}/v1/objects/{oid}/maximal-cages", headers={"Accept": "application/vnd.apache.arrow.stream"}
    ).content
    t = pyarrow.ipc.open_stream(io.BytesIO(arrow)).read_all()
    for name in ("grasp_u", "grasp_v"):  # fixed-size lists of 3
        kind = t.schema.field(name).type
        assert pa.types.is_fixed_size_list(kind) and kind.list_size == 3 and kind.value_type == pa.float64()
    columns, meta = read_stream(arrow)
    pieces = columns.pop("pieces")
    assert isinstance(pieces, Ragged)
    columns.update(piece_offsets=pieces.offsets, pieces=pieces.values)
    for name, col in table.columns().items():
        np.testing.assert_array_equal(columns[name], col, err_msg=name)
    assert meta["kind"] == "maximal" and meta["total"] == "2"
    arrays = client.cage_arrays(oid, "maximal")
    np.testing.assert_array_equal(arrays["grasp_v"], table.grasp_v)
    assert [c.model_dump(mode="json") for c in client.iter_cages(oid, "maximal")] == expected
    # minimal cages of a mesh are not computed: a clear 422, for a page, an export and the SDK
    err = _error(httpx.get(f"{server.url}/v1/objects/{oid}/minimal-cages"), 422, "unsupported")
    assert "not computed for 3D meshes" in err["message"]
    _error(httpx.get(f"{server.url}/v1/objects/{oid}/minimal-cages", headers={"Accept": "application/x-ndjson"}),
           422, "unsupported")  # fmt: skip
    with pytest.raises(CagingAPIError) as info:
        client.minimal_cages(oid)
    assert info.value.code == "unsupported"


# --- pictures ----------------------------------------------------------------------------------------------


def test_caging_region_downloads_are_the_exact_region(server: Server, disc: tuple[str, Any]) -> None:
    oid, res = disc
    url = f"{server.url}/v1/objects/{oid}/caging-region"
    u = ",".join(map(repr, U_TOP))
    doc = httpx.get(url, params={"u": u}, headers={"Accept": "application/json"}, timeout=60).json()
    region = res.caging_region(U_TOP)
    assert [c["cell"] for c in doc["cells"]] == region.cells.tolist()
    assert [c["d_plus"] for c in doc["cells"]] == region.d_plus.tolist() == pytest.approx([1.0] * len(region))
    tol = 1e-3 * res.mesh.scale
    rng = np.random.default_rng(4)
    P = np.c_[rng.uniform(-1.2, 1.2, (2000, 2)), rng.uniform(-1.0, 0.4, 2000)]
    caged = res.query(np.repeat([U_TOP], len(P), axis=0), P).squeeze_caged
    assert caged.sum() > 100
    sure = np.linalg.norm(P - U_TOP, axis=1) < 1.0 - 2 * tol  # away from the tessellated balls' surfaces
    volumes = []
    for accept in ("model/gltf-binary", "model/stl"):
        r = httpx.get(url, params={"u": u}, headers={"Accept": accept}, timeout=60)
        assert r.status_code == 200 and r.headers["content-type"] == accept
        loaded = trimesh.load(io.BytesIO(r.content), file_type="glb" if accept.endswith("binary") else "stl",
                              process=False)  # fmt: skip
        m = loaded.to_geometry() if isinstance(loaded, trimesh.Scene) else loaded
        # closed by its indices (GLB); an STL has none, and the region may touch itself at a point or an edge
        assert m.is_watertight or accept == "model/stl"
        volumes.append(m.volume)
        inside = inside_mesh(np.asarray(m.vertices), np.asarray(m.faces), P)
        np.testing.assert_array_equal(inside[sure], caged[sure])  # the region holds exactly the caged points
        assert not inside[np.linalg.norm(P - U_TOP, axis=1) > 1.0].any()
    assert volumes[0] > 0.1 and volumes[1] == pytest.approx(volumes[0], rel=1e-6)
    # bounded parameters and the point's dimension
    _error(httpx.get(url, params={"u": "0.1,0.2"}), 422, "invalid_configuration")
    assert httpx.get(url, params={"u": u, "tolerance": 1e-5}).status_code == 422
    err = _error(httpx.get(url, params={"u": "1.8,0,0"}), 422, "invalid_configuration")  # inside the disc
    assert "inside the object" in err["message"]


def test_scene_and_pictures_of_the_wrong_kind(server: Server, client: CagingClient, disc: tuple[str, Any]) -> None:
    oid, res = disc
    glb = httpx.get(f"{server.url}/v1/objects/{oid}/scene.glb", params={"u": ",".join(map(repr, U_TOP))})
    assert glb.status_code == 200 and glb.headers["content-type"] == "model/gltf-binary"
    scene = trimesh.load(io.BytesIO(glb.content), file_type="glb")
    assert {"object", "cage 0 grasp", "cage 0 fingers", "caging region", "finger 1"} <= set(scene.geometry)
    obj = scene.geometry["object"]
    assert len(obj.faces) == res.mesh.n_faces and obj.metadata["faces"] == res.mesh.n_faces
    grasp = scene.geometry["cage 0 grasp"]
    cage = res.maximal_cages[0]
    assert grasp.metadata["d_plus"] == cage.d_plus and grasp.metadata["u"] == list(cage.grasp.u)
    np.testing.assert_allclose(grasp.vertices, [cage.grasp.u, cage.grasp.v], atol=1e-6)  # float32 in glTF
    assert client.scene(oid, top=0)[:4] == b"glTF"
    assert httpx.get(f"{server.url}/v1/objects/{oid}/scene.glb", params={"top": 101}).status_code == 422
    _error(httpx.get(f"{server.url}/v1/objects/{oid}/render.svg"), 422, "unsupported")
    planar = client.upload([[[0, 0], [3, 0], [3, 1], [2, 1], [2, 0.4], [1, 0.4], [1, 1], [0, 1]]]).object_id
    client.wait_ready(planar, timeout=60)
    _error(httpx.get(f"{server.url}/v1/objects/{planar}/scene.glb"), 422, "unsupported")
    assert client.status(planar).kind == "polygons" and client.status(planar).n_faces is None


# --- the SDK -------------------------------------------------------------------------------------------------


def test_sdk_uploads_every_form_of_a_mesh(tmp_path: Path, server: Server, disc: tuple[str, Any]) -> None:
    oid, res = disc
    path = tmp_path / "disc.stl"
    path.write_bytes(_files(DISC)["stl"][0])
    obj_bytes = _files(DISC)["obj"][0]
    m = _trimesh(DISC)
    V, F = np.array(DISC["mesh"]["vertices"]), np.array(DISC["mesh"]["faces"])
    with CagingClient(server.url) as c:
        ids = {
            c.upload_mesh(path).object_id,
            c.upload_mesh(obj_bytes, file_type="obj").object_id,
            c.upload_mesh(m).object_id,
            c.upload_mesh(V, F).object_id,
        }
        region = c.caging_region(oid, U_TOP, format="stl")
    assert ids == {oid}
    assert len(trimesh.load(io.BytesIO(region), file_type="stl").faces) > 100

    async def run() -> tuple[str, Any, dict[str, Any]]:
        async with AsyncCagingClient(server.url) as ac:
            accepted = await ac.upload_mesh(path)
            await ac.wait_ready(accepted.object_id, timeout=60)
            answers = await ac.query(accepted.object_id, _configs(20))
            doc = await ac.caging_region(accepted.object_id, U_TOP)
            return accepted.object_id, answers, doc  # type: ignore[return-value]

    aid, answers, doc = asyncio.run(run())
    assert aid == oid
    np.testing.assert_array_equal(answers.maximal_cage_id, res.query(_configs(20)).maximal_cage_id)
    assert doc["u"] == U_TOP and len(doc["cells"]) == len(res.caging_region(U_TOP))
    with CagingClient(server.url) as c, pytest.raises(ValueError, match="file_type"):
        c.upload_mesh(b"solid", file_type="3mf")


# --- without the [3d] extra -------------------------------------------------------------------------------

_NO_3D = """import sys
for name in ("trimesh", "tetgen", "manifold3d"):
    sys.modules[name] = None  # as if the [3d] extra were not installed
"""


def test_a_service_without_the_3d_extra_names_it(tmp_path: Path) -> None:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(_NO_3D)
    srv = Server(tmp_path / "data", {"PYTHONPATH": str(site)}, extra=["--no-worker"]).start()
    try:
        err = _error(_post(srv, _files(DISC)["stl"][0], "model/stl"), 415, "unsupported_media_type")
        assert err["extra"] == "3d" and "[3d]" in err["message"] and err["accepted"] == ["application/json", *GEO_TYPES]
        err = _error(_post(srv, orjson.dumps(_doc(DISC)), "application/json"), 422, "missing_dependency")
        assert err["extra"] == "3d" and err["package"] == "tetgen"
        planar = {"polygons": [[[0, 0], [1, 0], [1, 1], [0, 1]]]}
        assert _post(srv, orjson.dumps(planar), "application/json").status_code == 202  # polygons still work
    finally:
        srv.stop()
