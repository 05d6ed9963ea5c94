"""Cage lists over the wire: ranked pages, filters, the NDJSON and Arrow exports, the SDK's iterator and arrays.

The serializers are checked against the solver's tables directly (JSON text built from columns must equal the
rows' ``to_dict``), then a real ``caging serve`` (with a small page maximum, so that the SDK's fallback runs)
is paged through, exported and compared with the table computed in the test process.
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
import pyarrow as pa
import pyarrow.ipc
import pytest
from _service_server import BOTTLE, Server
from shapes import SHAPES, spiky_star

import solver
from service.catalog import decode_cursor, encode_cursor
from service.client import AsyncCagingClient, CagingClient
from service.columnar import Ragged, read_stream, to_stream, write_stream
from service.serialize import cage_rows, cages_arrow, cages_json_array, cages_ndjson
from solver.cages import CageTable

STAR = [spiky_star(60)]  # 405 maximal cages
MAX_PAGE = 50


def _rows(table: CageTable, pieces: bool = True) -> list[dict[str, Any]]:
    rows = [c.to_dict() for c in table]
    if not pieces:
        for r in rows:
            del r["pieces"]
    return rows


def _assert_columns(columns: dict[str, Any], table: CageTable, pieces: bool = True) -> None:
    expected = table.columns(pieces=pieces)
    assert list(columns) == list(expected)
    for name, col in expected.items():
        np.testing.assert_array_equal(columns[name], col, err_msg=name)
        assert columns[name].dtype == col.dtype, name


def _tables() -> list[CageTable]:
    out = []
    for name in ("c_ring", "mug", "u_shape", "triangle"):
        res = solver.analyze(SHAPES[name]())
        out += [res.maximal_cages, res.minimal_cages]
    out.append(solver.analyze(STAR, minimal=False).maximal_cages)
    return out


# --- serializers, without a server --------------------------------------------------------------------


@pytest.mark.parametrize("pieces", [True, False])
def test_json_and_ndjson_are_the_rows(pieces: bool) -> None:
    for table in _tables():
        expected = _rows(table, pieces)
        assert orjson.loads(b"".join(cages_json_array(table, pieces=pieces, chunk=7))) == expected
        lines = b"".join(cages_ndjson(table, pieces=pieces, chunk=5)).splitlines()
        assert [orjson.loads(line) for line in lines] == expected
        assert orjson.loads(b"[" + cage_rows(table[3:9], pieces=pieces)[:-1] + b"]") == expected[3:9]


def test_arrow_export_round_trips_and_is_standard() -> None:
    for table in _tables():
        data = b"".join(cages_arrow(table, chunk=64))
        columns, meta = read_stream(data)
        _assert_columns({k: v for k, v in columns.items() if k != "pieces"}, table, pieces=False)
        assert isinstance(columns["pieces"], Ragged)
        np.testing.assert_array_equal(columns["pieces"].offsets, table.piece_offsets)
        np.testing.assert_array_equal(columns["pieces"].values, table.pieces)
        assert meta == {"kind": table.kind, "total": str(len(table))}
        # the standard reader sees the documented schema
        read = pa.ipc.open_stream(data).read_all()
        assert read.num_rows == len(table)
        assert read.schema.field(table.critical_name).type == pa.float64()
        assert read.schema.field("grasp_u").type == pa.list_(pa.field("item", pa.float64(), nullable=False), 2)
        assert pa.types.is_list(read.schema.field("pieces").type)
        if len(table):
            assert read.column("pieces")[len(table) - 1].as_py() == table.pieces_of(-1).tolist()
            assert read.column("cage_id").to_pylist() == table.cage_id.tolist()


def test_columnar_streams_of_any_columns() -> None:
    cols = {
        "x": np.arange(5, dtype=np.uint8),
        "configurations": np.arange(40, dtype=np.float64).reshape(5, 2, 2, 2),
        "flag": np.array([True, False, True, True, False]),
        "name": np.array(["a", "bb", "", "d", "e"]),
        "ragged": Ragged(np.array([3, 3, 5, 6, 6, 9]), np.arange(18, dtype=np.int32).reshape(9, 2)),
    }
    back, meta = read_stream(to_stream(cols, {"k": "v"}))
    assert meta == {"k": "v"}
    for name in ("x", "configurations", "flag"):
        np.testing.assert_array_equal(back[name], cols[name])
        assert back[name].dtype == cols[name].dtype
    assert back["name"].tolist() == cols["name"].tolist()
    np.testing.assert_array_equal(back["ragged"].offsets, [0, 0, 2, 3, 3, 6])
    np.testing.assert_array_equal(back["ragged"].values, np.arange(6, 18, dtype=np.int32).reshape(6, 2))
    # several batches concatenate; a zero-row batch is valid; the stream is read as a file too
    parts = list(write_stream([{"a": np.arange(3)}, {"a": np.arange(0)}, {"a": np.arange(2)}]))
    assert read_stream(io.BytesIO(b"".join(parts)))[0]["a"].tolist() == [0, 1, 2, 0, 1]
    with pytest.raises(ValueError, match="schema"):
        list(write_stream([{"a": np.arange(3)}, {"a": np.arange(3.0)}]))
    with pytest.raises(ValueError, match="at least one batch"):
        list(write_stream([]))


def test_cursor_is_opaque_and_checked() -> None:
    assert decode_cursor(encode_cursor(12345)) == 12345
    for bad in ("", "x", encode_cursor(3)[:-1] + "!", "YWZ0ZXI6LTE"):  # "after:-1" is not a cursor either
        with pytest.raises(Exception, match="cursor"):
            decode_cursor(bad)


# --- over HTTP ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("cages"), {"CAGING_MAX_PAGE": str(MAX_PAGE), "CAGING_WORKERS": "1"}).start()
    try:
        with CagingClient(srv.url, retries=2) as client:
            ids = {}
            for name, polygons in (("star", STAR), ("bottle", BOTTLE)):
                ids[name] = client.upload(polygons).object_id
            for oid in ids.values():
                client.wait_ready(oid, timeout=120)
        yield srv, ids
    finally:
        srv.stop()


def _reference(polygons: list) -> solver.Analysis:
    return solver.analyze(solver.make_object(polygons).canonical_polygons())


@pytest.fixture(scope="module")
def star_table() -> CageTable:
    return _reference(STAR).maximal_cages


def _walk(url: str, params: dict[str, Any]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Every page from ``url`` following ``next`` links: the cages, and the pages without them."""
    base = url.split("/v1/")[0]
    cages: list[dict[str, Any]] = []
    pages = []
    r = httpx.get(url, params=params)
    while True:
        assert r.status_code == 200, r.text
        doc = r.json()
        cages += doc.pop("cages")
        pages.append(doc)
        if doc["next"] is None:
            assert not doc["has_more"] and doc["next_cursor"] is None and "link" not in r.headers
            return cages, pages
        assert doc["has_more"] and r.headers["link"] == f'<{doc["next"]}>; rel="next"'
        r = httpx.get(base + doc["next"])


def test_paging_returns_every_cage_once_in_order(served, star_table: CageTable) -> None:
    srv, ids = served
    url = f"{srv.url}/v1/objects/{ids['star']}/maximal-cages"
    expected = _rows(star_table)
    cages, pages = _walk(url, {"limit": 37})
    assert cages == expected and [c["cage_id"] for c in cages] == list(range(len(star_table)))
    assert all(p["total"] == len(star_table) == 405 for p in pages) and len(pages) == -(-405 // 37)

    x = float(np.median(star_table.margin))
    strong = star_table.filter(x)
    assert 0 < len(strong) < len(star_table)
    cages, pages = _walk(url, {"limit": 40, "min_margin": x, "pieces": "false"})
    assert cages == _rows(strong, pieces=False) and all(p["total"] == len(strong) for p in pages)
    assert "pieces=false" in pages[0]["next"] and "min_margin=" in pages[0]["next"]

    page = httpx.get(url).json()  # the default page
    assert len(page["cages"]) == min(100, MAX_PAGE) and page["cages"] == expected[:MAX_PAGE]
    assert httpx.get(url, params={"offset": 400, "limit": 10}).json()["cages"] == expected[400:]
    assert httpx.get(url, params={"offset": 500}).json() == {
        "cages": [], "total": 405, "has_more": False, "next_cursor": None, "next": None,
    }  # fmt: skip


def test_page_limits_and_bad_parameters(served) -> None:
    srv, ids = served
    url = f"{srv.url}/v1/objects/{ids['star']}/maximal-cages"
    r = httpx.get(url, params={"limit": MAX_PAGE + 1})
    assert r.status_code == 422
    assert r.json()["error"] | {"message": ""} == {
        "code": "limit_exceeded", "message": "", "limit": "page_size", "value": MAX_PAGE + 1, "maximum": MAX_PAGE,
    }  # fmt: skip
    for params in ({"cursor": "nope"}, {"cursor": encode_cursor(3), "offset": 2}, {"limit": 0}, {"min_margin": "inf"}):
        r = httpx.get(url, params=params)
        assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_request", params
    assert httpx.get(f"{srv.url}/v1/objects/{'0' * 64}/maximal-cages").status_code == 404


def test_exports_stream_every_cage(served, star_table: CageTable) -> None:
    srv, ids = served
    url = f"{srv.url}/v1/objects/{ids['star']}/maximal-cages"
    r = httpx.get(url, headers={"Accept": "application/x-ndjson"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/x-ndjson")
    assert [json.loads(line) for line in r.text.splitlines()] == _rows(star_table)
    x = float(np.median(star_table.margin))
    r = httpx.get(url, params={"min_margin": x, "pieces": "false"}, headers={"Accept": "application/x-ndjson"})
    assert [json.loads(line) for line in r.text.splitlines()] == _rows(star_table.filter(x), pieces=False)

    r = httpx.get(url, params={"offset": 5, "limit": 20}, headers={"Accept": "application/vnd.apache.arrow.stream"})
    assert r.status_code == 200 and r.headers["content-type"] == "application/vnd.apache.arrow.stream"
    read = pa.ipc.open_stream(r.content).read_all()
    assert read.column("cage_id").to_pylist() == list(range(5, 25))
    assert read.column("d_plus").to_pylist() == star_table.critical[5:25].tolist()
    assert read.schema.metadata[b"object_id"] == ids["star"].encode()


def test_sdk_pages_and_arrays(served, star_table: CageTable) -> None:
    srv, ids = served
    bottle = _reference(BOTTLE)
    with CagingClient(srv.url) as client:
        cages = [c.model_dump(mode="json") for c in client.iter_cages(ids["star"])]  # falls back to 50 a page
        assert cages == _rows(star_table)
        x = float(np.median(star_table.margin))
        some = client.maximal_cages(ids["star"], min_margin=x, pieces=False)
        assert [c.model_dump(mode="json", exclude_none=True) for c in some] == _rows(star_table.filter(x), False)
        assert [c.model_dump(mode="json") for c in client.minimal_cages(ids["bottle"])] == _rows(bottle.minimal_cages)
        page = client.cage_page(ids["star"], "maximal", limit=10, offset=395)
        assert page.total == 405 and not page.has_more and [c.cage_id for c in page.cages] == list(range(395, 405))
        _assert_columns(client.cage_arrays(ids["star"]), star_table)
        _assert_columns(client.cage_arrays(ids["star"], min_margin=x, pieces=False), star_table.filter(x), False)
        _assert_columns(client.cage_arrays(ids["bottle"], "minimal"), bottle.minimal_cages)

    async def go() -> tuple[list[Any], dict[str, np.ndarray]]:
        async with AsyncCagingClient(srv.url) as ac:
            got = [c.model_dump(mode="json") async for c in ac.iter_cages(ids["bottle"], "maximal")]
            return got, await ac.cage_arrays(ids["star"], "maximal", pieces=False)

    got, arrays = asyncio.run(go())
    assert got == _rows(bottle.maximal_cages)
    _assert_columns(arrays, star_table, pieces=False)


def test_cli_solve_top_and_formats(tmp_path: Path, star_table: CageTable) -> None:
    import subprocess
    import sys

    from _service_server import REPO

    obj = tmp_path / "star.json"
    obj.write_text(json.dumps({"polygons": solver.make_object(STAR).canonical_polygons()}))

    def solve(*args: str) -> bytes:
        cmd = [sys.executable, "-m", "service.cli", "solve", str(obj), *args]
        out = subprocess.run(cmd, cwd=REPO, capture_output=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout

    doc = json.loads(solve("--top", "7"))
    assert doc == {"maximal_cages": _rows(star_table[:7]), "minimal_cages": []}
    lines = solve("--format", "ndjson", "--top", "3", "--no-pieces").splitlines()
    assert [json.loads(line) for line in lines] == _rows(star_table[:3], pieces=False)
    x = float(np.median(star_table.margin))
    lines = solve("--format", "ndjson", "--min-margin", str(x)).splitlines()
    assert [json.loads(line) for line in lines] == _rows(star_table.filter(x))

    out = tmp_path / "cages.arrow"
    assert solve("--format", "arrow", "-o", str(out)) == b""
    columns, meta = read_stream(out.read_bytes())
    assert meta == {"maximal_cages": "405", "minimal_cages": "0"}
    assert set(columns["kind"].tolist()) == {"maximal"} and np.isnan(columns["d_minus"]).all()
    np.testing.assert_array_equal(columns["d_plus"], star_table.critical)
    np.testing.assert_array_equal(columns["pieces"].values, star_table.pieces)
    both = pa.ipc.open_stream(solve("--format", "arrow", "--top", "2")).read_all()  # a table with both kinds
    assert both.column("kind").to_pylist() == ["maximal", "maximal"]

    bottle = tmp_path / "bottle.json"
    bottle.write_text(json.dumps({"polygons": BOTTLE}))
    cmd = [sys.executable, "-m", "service.cli", "solve", str(bottle), "--format", "arrow"]
    data = subprocess.run(cmd, cwd=REPO, capture_output=True, timeout=120).stdout
    columns, _ = read_stream(data)
    ref = solver.analyze(BOTTLE)
    assert columns["kind"].tolist() == ["maximal"] * 5 + ["minimal"] * 2
    np.testing.assert_array_equal(columns["d_minus"][5:], ref.minimal_cages.critical)
    assert columns["cage_id"].tolist() == [0, 1, 2, 3, 4, 0, 1]
    bad = subprocess.run([*cmd[:-2], "--top", "0"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--top" in bad.stderr
