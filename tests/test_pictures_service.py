"""Pictures over HTTP and on the command line: ``GET /v1/objects/{id}/render.svg``, ``GET .../caging-region``,
the viewer's files, and ``caging render``. Every answer is compared with the solver run in the test process."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import httpx
import pytest
from _service_server import REPO, U_SHAPE, Server
from shapes import spiky_star

import solver
from service.client import CagingClient
from service.routes.pictures import svg_key
from solver.region import caging_region
from solver.render import DEFAULT_TOP, DEFAULT_WIDTH, MAX_TOP, MAX_WIDTH, MIN_WIDTH, render_svg

API_KEY = "pictures-key"
U = (0.9, 0.5)  # on the U's floor: a squeeze region under the bottom wall
HEADERS = {"X-API-Key": API_KEY}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("pictures"), {"CAGING_API_KEYS": API_KEY, "CAGING_MAX_BATCH": "5000"})
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def ready_id(server: Server) -> str:
    with CagingClient(server.url, api_key=API_KEY) as client:
        oid = client.upload(U_SHAPE).object_id
        client.wait_ready(oid, timeout=60)
    return oid


@pytest.fixture(scope="module")
def reference() -> solver.Analysis:
    return solver.analyze(solver.make_object(U_SHAPE).canonical_polygons())


def _get(server: Server, path: str, **params: Any) -> httpx.Response:
    return httpx.get(f"{server.url}{path}", params=params, headers=HEADERS, timeout=30)


def _error(response: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["code"] == code, error
    return error


def test_render_svg_is_the_solvers_picture(server: Server, ready_id: str, reference: solver.Analysis) -> None:
    r = _get(server, f"/v1/objects/{ready_id}/render.svg")
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert r.text == render_svg(reference, title=f"object {ready_id}")
    again = _get(server, f"/v1/objects/{ready_id}/render.svg")
    assert again.content == r.content  # the cached copy
    plain = _get(server, f"/v1/objects/{ready_id}/render.svg", labels="false", minimal="false", width=300)
    assert plain.text == render_svg(reference, labels=False, minimal=False, width=300, title=f"object {ready_id}")
    with_region = _get(server, f"/v1/objects/{ready_id}/render.svg", u="0.9,0.5", resolution=32)
    root = ET.fromstring(with_region.text)
    paths = [e for e in root.iter() if "squeeze-region" in (e.get("class") or "")]
    region = caging_region(reference, U, 32)
    assert region.exact_squeeze is not None
    assert [float(p.get("data-d-plus", "nan")) for p in paths] == [p.value for p in region.exact_squeeze]


@pytest.fixture(scope="module")
def star(server: Server) -> tuple[str, solver.Analysis]:
    """A small cage-rich object (spiky_star(60): hundreds of cages) on the server, and its analysis here."""
    polygons = [spiky_star(60)]
    with CagingClient(server.url, api_key=API_KEY) as client:
        oid = client.upload(polygons).object_id
        client.wait_ready(oid, timeout=60)
    return oid, solver.analyze(solver.make_object(polygons).canonical_polygons())


def test_render_svg_top_and_width_are_bounded_and_each_picture_its_own(
    server: Server, star: tuple[str, solver.Analysis]
) -> None:
    oid, reference = star
    assert len(reference.maximal_cages) > MAX_TOP // 2
    path = f"/v1/objects/{oid}/render.svg"
    seen: set[bytes] = set()
    for params in (
        {},
        {"top": 0},
        {"top": 3},
        {"top": MAX_TOP},
        {"top": 3, "width": 500},
        {"top": 3, "labels": "false"},
    ):
        r = _get(server, path, **params)
        assert r.status_code == 200, r.text
        kwargs = {k: (v == "true" if isinstance(v, str) else v) for k, v in params.items()}
        assert r.text == render_svg(reference, title=f"object {oid}", **kwargs)  # type: ignore[arg-type]
        assert _get(server, path, **params).content == r.content  # the cached copy
        seen.add(r.content)
        shown = min(int(params.get("top", DEFAULT_TOP)), len(reference.maximal_cages))
        assert r.text.count('class="maximal-cage"') == shown
    assert len(seen) == 6  # no variant is served another's picture
    for name, value in (("top", -1), ("top", MAX_TOP + 1), ("width", MIN_WIDTH - 1), ("width", MAX_WIDTH + 1)):
        err = _error(_get(server, path, **{name: value}), 422, "invalid_request")
        assert name in json.dumps(err)


def test_every_render_parameter_is_in_the_cache_key() -> None:
    base = dict(maximal=True, minimal=True, labels=True, top=DEFAULT_TOP, width=DEFAULT_WIDTH, u=None, resolution=96)
    assert svg_key(**base) == "render.svg"  # type: ignore[arg-type]
    variants = [
        {"maximal": False}, {"minimal": False}, {"labels": False}, {"top": 5}, {"width": 721}, {"u": (0.5, 0.5)},
        {"u": (0.5, 0.25)}, {"u": (0.5, 0.5), "resolution": 64},
    ]  # fmt: skip
    keys = [svg_key(**{**base, **v}) for v in variants]  # type: ignore[arg-type]
    assert len(set(keys)) == len(keys) and "render.svg" not in keys
    assert svg_key(**{**base, "resolution": 64}) == "render.svg"  # type: ignore[arg-type]  # no region: unused


def test_caging_region_is_the_solvers_region(server: Server, ready_id: str, reference: solver.Analysis) -> None:
    r = _get(server, f"/v1/objects/{ready_id}/caging-region", u="0.9,0.5", resolution=48)
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    expected = json.loads(json.dumps(caging_region(reference, U, 48).to_dict()))
    assert r.json() == expected
    assert expected["counts"]["squeeze_caged"] > 0 and expected["exact_squeeze"]
    slim = _get(server, f"/v1/objects/{ready_id}/caging-region", u="0.9,0.5", resolution=48, raster="false")
    assert "raster" not in slim.json() and slim.json()["squeeze"] == expected["squeeze"]
    no_exact = _get(server, f"/v1/objects/{ready_id}/caging-region", u="0.9,0.5", resolution=8, exact="false")
    assert no_exact.json()["exact_squeeze"] is None


def test_caging_region_errors(server: Server, ready_id: str) -> None:
    path = f"/v1/objects/{ready_id}/caging-region"
    error = _error(_get(server, path, u="0.2,0.2", resolution=16), 422, "invalid_configuration")
    assert "inside the object" in error["message"]
    _error(_get(server, path, u="0.2", resolution=16), 422, "invalid_request")
    _error(_get(server, path, resolution=16), 422, "invalid_request")
    _error(_get(server, path, u="1e999,0", resolution=16), 422, "invalid_configuration")
    _error(_get(server, path, u="1,0", resolution=1), 422, "invalid_request")
    limit = _error(_get(server, path, u="1,0", resolution=100), 422, "limit_exceeded")
    assert (limit["limit"], limit["value"], limit["maximum"]) == ("raster_points", 10_000, 5000)
    _error(_get(server, "/v1/objects/" + "0" * 64 + "/caging-region", u="1,0"), 404, "not_found")
    _error(_get(server, "/v1/objects/" + "0" * 64 + "/render.svg"), 404, "not_found")
    unauthorized = httpx.get(f"{server.url}{path}", params={"u": "1,0"})
    _error(unauthorized, 401, "unauthorized")
    _error(httpx.get(f"{server.url}/v1/objects/{ready_id}/render.svg"), 401, "unauthorized")


def test_not_ready_is_409(server: Server) -> None:
    with CagingClient(server.url, api_key=API_KEY) as client:
        oid = client.upload([[[0, 0], [5, 0], [5, 1], [4, 1], [4, 0.5], [1, 0.5], [1, 1], [0, 1]]]).object_id
        r = _get(server, f"/v1/objects/{oid}/render.svg")
        if r.status_code == 409:  # the job may already be done on a fast machine
            _error(r, 409, "not_ready")
        else:
            assert r.status_code == 200
        client.wait_ready(oid, timeout=60)


def test_viewer_files_need_no_key(server: Server) -> None:
    page = httpx.get(f"{server.url}/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert 'src="static/viewer.js"' in page.text
    for name, kind in (("viewer.js", "text/javascript"), ("viewer.css", "text/css"), ("examples.json", "json")):
        r = httpx.get(f"{server.url}/static/{name}")
        assert r.status_code == 200 and kind in r.headers["content-type"]
        assert r.content == (REPO / "service" / "static" / name).read_bytes()
    examples = httpx.get(f"{server.url}/static/examples.json").json()
    assert {e["name"] for e in examples} >= {"u_shape", "key"}
    for bad in ("nothing.js", ".hidden.js", "%2e%2e%2fapp.py", "..%2Froutes%2Fpictures.py"):
        assert httpx.get(f"{server.url}/static/{bad}").status_code == 404


def _caging(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "service.cli", *args]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)


def test_cli_render(tmp_path: Path, reference: solver.Analysis) -> None:
    obj = tmp_path / "u.json"
    obj.write_text(json.dumps({"polygons": solver.make_object(U_SHAPE).canonical_polygons()}))
    configs = [[[0.9, 0.5], [0.9, -0.05]], [[0.9, 0.5], [3.0, 3.0]]]
    queries = tmp_path / "q.json"
    queries.write_text(json.dumps({"configurations": configs}))
    out, region_json = tmp_path / "cages.svg", tmp_path / "region.json"
    done = _caging(
        "render", str(obj), "-o", str(out), "--queries", str(queries), "--u", "0.9,0.5", "--resolution", "40",
        "--region-json", str(region_json),
    )  # fmt: skip
    assert done.returncode == 0 and done.stdout == "", done.stderr
    region = caging_region(reference, U, 40)
    assert out.read_text() == render_svg(reference, queries=configs, region=region, title=str(obj))
    assert json.loads(region_json.read_text()) == json.loads(json.dumps(region.to_dict()))
    results = [e.get("data-result") for e in ET.parse(out).getroot().iter() if e.get("data-result")]
    assert results == ["squeeze", "free"]

    stdout = _caging("render", str(obj), "--no-labels")
    assert stdout.returncode == 0 and stdout.stdout == render_svg(reference, labels=False, title=str(obj))

    inside = _caging("render", str(obj), "--u", "0.2,0.2")
    assert inside.returncode == 2 and "inside the object" in inside.stderr and inside.stdout == ""
    assert _caging("render", str(obj), "--region-json", str(region_json)).returncode == 2
    assert _caging("render", str(obj), "--u", "1").returncode == 2


def test_cli_render_top(tmp_path: Path, star: tuple[str, solver.Analysis]) -> None:
    _, reference = star
    obj = tmp_path / "star.json"
    obj.write_text(json.dumps({"polygons": solver.make_object([spiky_star(60)]).canonical_polygons()}))
    top3 = _caging("render", str(obj), "--top", "3", "--width", "400")
    assert top3.returncode == 0, top3.stderr
    assert top3.stdout == render_svg(reference, top=3, width=400, title=str(obj))
    assert 'data-more="' + str(len(reference.maximal_cages) - 3) + '"' in top3.stdout
    for bad in (["--top", str(MAX_TOP + 1)], ["--width", "99"], ["--top", "0"]):
        done = _caging("render", str(obj), *bad)
        assert done.returncode == 2 and done.stdout == "", done.stderr
