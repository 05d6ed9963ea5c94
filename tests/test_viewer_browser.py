"""The viewer end to end in real headless Chromium (Debian's ``/usr/bin/chromium``, driven by Playwright)
against a real ``caging serve``: load an example, upload it, wait for the analysis, check the cages drawn,
click to place finger 1, check the caging region drawn, hover for d⁺ / d⁻. Every number on the page is
compared with the solver run in the test process. On failure a screenshot and the page's DOM are saved in
``test-artifacts/``.

Install the browser with ``scripts/ensure_chromium.sh`` (never ``playwright install``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlparse

import httpx
import numpy as np
import pytest
from _service_server import REPO, Server
from oracle import load_case
from shapes import spiky_arc

import solver
from service.client import CagingClient
from solver.region import caging_region
from solver.render import DEFAULT_TOP

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
ARTIFACTS = REPO / "test-artifacts"
RESOLUTION = 96  # the viewer's default raster
U_BOW = (0.3, 0.3)  # in a corner of the key's bow: squeeze and stretch regions
V_STRETCH = (0.9, 0.9)  # the far corner of the bow: stretch-caged with U_BOW


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(tmp_path_factory.mktemp("viewer"), {"CAGING_WORKERS": "1"}).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"{CHROMIUM} is missing: run scripts/ensure_chromium.sh")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Any, server: Server, request: pytest.FixtureRequest) -> Iterator[Any]:
    """A fresh page on the viewer; page errors are collected, and a failed test leaves its screenshot, DOM
    and server log in test-artifacts/."""
    context = browser.new_context(viewport={"width": 1280, "height": 880})
    pg = context.new_page()
    pg.set_default_timeout(20_000)
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    pg.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    pg.errors = errors
    failed_before = request.session.testsfailed
    pg.goto(f"{server.url}/")
    yield pg
    if request.session.testsfailed > failed_before:  # the call phase's report is in by teardown
        ARTIFACTS.mkdir(exist_ok=True)
        stem = ARTIFACTS / request.node.name.replace("/", "_")
        pg.screenshot(path=f"{stem}.png", full_page=True)
        Path(f"{stem}.html").write_text(pg.content())
        Path(f"{stem}.server.log").write_text(server.log())
    context.close()


def _screen(page: Any, x: float, y: float) -> tuple[float, float]:
    """Page coordinates of the object point (x, y) in the picture's world group."""
    pt = page.evaluate(
        """([x, y]) => {
            const svg = document.querySelector('#picture svg');
            const m = svg.querySelector('g.world').getScreenCTM();
            return [m.a * x + m.c * y + m.e, m.b * x + m.d * y + m.f];
        }""",
        [x, y],
    )
    return float(pt[0]), float(pt[1])


def _floats(text: str) -> tuple[float, float]:
    a, b = text.split(",")
    return float(a), float(b)


def test_upload_cages_region_and_hover(page: Any) -> None:
    case = load_case("key")
    reference = solver.analyze(case.polygons)

    page.wait_for_selector("#example option", state="attached")
    page.select_option("#example", label="Key")
    page.click("#load-example")
    assert json.loads(page.input_value("#object-json")) == case.polygons
    assert page.locator("#picture svg .polygon").count() == 1  # the preview

    page.click("#upload")
    page.wait_for_selector('#job-status[data-status="ready"]', timeout=45_000)

    # the cages drawn are the solver's: ids, values and grasps
    for kind, cages, attr in (
        ("maximal", reference.maximal_cages, "data-d-plus"),
        ("minimal", reference.minimal_cages, "data-d-minus"),
    ):
        drawn = page.eval_on_selector_all(
            f"#picture svg .{kind}-cage",
            f"els => els.map(e => [+e.dataset.cageId, +e.getAttribute('{attr}'), e.dataset.u, e.dataset.v])",
        )
        expected = [[c.cage_id, c.d_plus if kind == "maximal" else c.d_minus, c.grasp.u, c.grasp.v] for c in cages]
        assert [[i, d, _floats(u), _floats(v)] for i, d, u, v in drawn] == expected
        assert page.locator(f"#cage-list .{kind}").count() == len(cages)
    assert len(reference.maximal_cages) > 0 and len(reference.minimal_cages) > 0

    # click: finger 1 placed, the caging region of finger 2 appears, as the solver computes it at that u
    page.mouse.click(*_screen(page, *U_BOW))
    page.wait_for_selector('#region-info[data-state="ready"]')
    u = (
        float(page.get_attribute("#finger-u", "cx") or "nan"),
        float(page.get_attribute("#finger-u", "cy") or "nan"),
    )
    assert abs(u[0] - U_BOW[0]) < 0.01 and abs(u[1] - U_BOW[1]) < 0.01
    region = caging_region(reference, u, RESOLUTION)
    assert region.exact_squeeze and region.stretch
    drawn_squeeze = page.eval_on_selector_all("#viewer-region .squeeze-region", "els => els.map(e => +e.dataset.value)")
    drawn_stretch = page.eval_on_selector_all("#viewer-region .stretch-region", "els => els.map(e => +e.dataset.value)")
    assert drawn_squeeze == [p.value for p in region.exact_squeeze]
    assert drawn_stretch == [p.value for p in region.stretch]
    box = page.locator("#viewer-region .stretch-region").first.bounding_box()
    assert box is not None and box["width"] > 2 and box["height"] > 2  # visible, not a degenerate path

    # hover: the readout shows the solver's d⁺ / d⁻ for (u, v) at the pointer
    page.mouse.move(*_screen(page, *V_STRETCH))
    page.wait_for_function("document.querySelector('#readout').dataset.v !== undefined")
    v = _floats(page.get_attribute("#readout", "data-v") or "")
    q = reference.query([u], [v])
    assert bool(q.stretch_caged[0])
    assert float(page.get_attribute("#readout", "data-d-minus") or "nan") == q.d_minus[0]
    assert float(page.get_attribute("#readout", "data-d-plus") or "nan") == q.d_plus[0]
    assert "stretch-caged" in page.inner_text("#readout")

    # a click inside the object is refused by the API, and the page says so
    page.mouse.click(*_screen(page, 0.1, 0.6))
    page.wait_for_selector('#region-info[data-state="error"]')
    assert "inside the object" in page.inner_text("#region-info")
    assert page.errors == [] or all("422" in e for e in page.errors), page.errors


@pytest.fixture(scope="module")
def rich(server: Server) -> tuple[list[list[list[float]]], str]:
    """A 2,000-vertex object with 102,376 maximal cages, analysed once per module (the viewer's upload of the
    same object then finds it ready: object ids are content hashes)."""
    polygons = [spiky_arc(2000, 900)]
    with CagingClient(server.url) as client:
        oid = client.upload(polygons).object_id
        client.wait_ready(oid, timeout=120)
    return polygons, oid


def test_a_cage_rich_object_stays_responsive(page: Any, server: Server, rich: tuple[Any, str]) -> None:
    """10⁵ cages: the picture draws the strongest few and says how many more; the list holds one page per kind
    (pieces left out) and pages on; hovering a row not drawn shows its grasp; the number drawn can change;
    nothing fetches all cages."""
    polygons, oid = rich
    first = httpx.get(f"{server.url}/v1/objects/{oid}/maximal-cages", params={"limit": 200, "pieces": "false"}).json()
    total = first["total"]
    assert total > 100_000
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.fill("#object-json", json.dumps(polygons))
    page.click("#upload")
    page.wait_for_selector('#job-status[data-status="ready"]', timeout=60_000)
    assert f"{total} maximal" in page.inner_text("#job-status")

    # the picture: the 20 strongest, and a note of the others
    drawn = page.eval_on_selector_all(
        "#picture svg .maximal-cage", "els => els.map(e => [+e.dataset.cageId, +e.dataset.dPlus])"
    )
    assert drawn == [[c["cage_id"], c["d_plus"]] for c in first["cages"][:DEFAULT_TOP]]
    more = page.get_attribute("#picture svg .more-note[data-kind=maximal]", "data-more")
    assert more == str(total - DEFAULT_TOP)
    assert page.locator("#picture svg .label").count() <= DEFAULT_TOP
    assert page.evaluate("document.getElementsByTagName('*').length") < 3_000  # the page stays small

    # the list: one page, strongest first, the drawn ones marked; then the next page
    rows = "#cage-list .cage-kind[data-kind=maximal] .maximal"
    assert page.locator(rows).count() == 100
    assert page.get_attribute("#cage-list .cage-kind[data-kind=maximal]", "data-total") == str(total)
    page.click("#cage-list .cage-kind[data-kind=maximal] .cage-more")
    page.wait_for_selector("#cage-list .cage-kind[data-kind=maximal][data-loaded='200']")
    ids = page.eval_on_selector_all(rows, "els => els.map(e => +e.dataset.cageId)")
    assert ids == [c["cage_id"] for c in first["cages"]] == list(range(200))
    assert page.eval_on_selector_all(f"{rows}.drawn", "els => els.map(e => +e.dataset.cageId)") == list(
        range(DEFAULT_TOP)
    )

    # hover a row the picture does not draw: its grasp appears in the overlay
    c = first["cages"][150]
    page.locator(rows).nth(150).hover()
    line = page.locator("#viewer-overlay .cage-hover[data-cage-id='150'] line")
    ends = [float(line.get_attribute(k) or "nan") for k in ("x1", "y1", "x2", "y2")]
    assert ends == [*c["grasp"]["u"], *c["grasp"]["v"]]

    # draw 50: the picture again, the list kept and its drawn rows updated
    page.select_option("#top", "50")
    page.wait_for_function("document.querySelectorAll('#picture svg .maximal-cage').length === 50")
    assert page.get_attribute("#picture svg .more-note[data-kind=maximal]", "data-more") == str(total - 50)
    assert page.locator(rows).count() == 200
    assert page.eval_on_selector_all(f"{rows}.drawn", "els => els.map(e => +e.dataset.cageId)") == list(range(50))

    # nothing fetched all cages: pages of 100 without pieces, one picture per number drawn
    cage_calls = [u for u in requests if "-cages" in u]
    assert len(cage_calls) == 3  # the first page of each kind, then the next maximal page
    for u in cage_calls:
        q = parse_qs(urlparse(u).query)
        assert q["limit"] == ["100"] and q["pieces"] == ["false"], u
    pictures = [parse_qs(urlparse(u).query)["top"] for u in requests if "render.svg" in u]
    assert pictures == [[str(DEFAULT_TOP)], ["50"]]
    assert page.errors == [], page.errors


def test_draw_a_polygon(page: Any) -> None:
    page.click("#draw")
    corners = [(1.0, 1.0), (4.0, 1.0), (4.0, 4.0), (1.0, 4.0)]
    pts = [_screen(page, x, y) for x, y in corners]  # the drawing view is fixed while drawing
    for p in pts:
        page.mouse.click(*p)
    assert page.locator("#picture svg .draft-vertex").count() == 4
    page.keyboard.press("Enter")
    (drawn,) = json.loads(page.input_value("#object-json"))
    assert len(drawn) == 4
    for (x, y), (ex, ey) in zip(drawn, corners, strict=True):
        assert abs(x - ex) < 0.05 and abs(y - ey) < 0.05
    assert page.locator("#picture svg .polygon").count() == 1
    assert page.errors == []


def test_api_docs_work_without_a_network(browser: Any, server: Server) -> None:
    """Swagger UI (``/docs``) loads its assets from the service itself: every other request is refused, and
    the page still shows every operation of the API."""
    context = browser.new_context(viewport={"width": 1280, "height": 880})
    refused: list[str] = []

    def only_the_service(route: Any) -> None:
        if route.request.url.startswith(server.url):
            route.continue_()
        else:
            refused.append(route.request.url)
            route.abort()

    context.route("**/*", only_the_service)
    page = context.new_page()
    try:
        page.goto(f"{server.url}/docs")
        page.wait_for_selector(".opblock", timeout=20_000)
        assert page.locator(".opblock").count() >= 8
        assert "/v1/objects/{object_id}/queries" in page.content()
        assert refused == []
    finally:
        context.close()


def test_mesh_viewer_shows_grasps_and_the_caging_region(browser: Any, server: Server) -> None:
    """The 3D viewer (``/mesh.html``, three.js from the service): upload the biconcave disc, see its grasp drawn
    and labelled with d⁺, click on the mesh in the upper dimple, see the caging region in the lower one — as the
    solver computes them for the canonical mesh the service stores."""
    example = json.loads((REPO / "service" / "static" / "mesh-examples.json").read_text())[0]
    reference = solver.analyze(solver.mesh_from_json(solver.mesh_from_json({"mesh": example["mesh"]}).canonical_dict()))
    context = browser.new_context(viewport={"width": 1280, "height": 880})
    pg = context.new_page()
    pg.set_default_timeout(20_000)
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    try:
        pg.goto(f"{server.url}/mesh.html")
        pg.wait_for_selector("body[data-ready=true]")
        pg.select_option("#example", label=example["name"])
        pg.click("#load-example")
        pg.click("#upload")
        pg.wait_for_selector('#job-status[data-status="ready"]', timeout=60_000)
        pg.wait_for_selector(".cage-label", state="attached")
        labels = pg.eval_on_selector_all(
            ".cage-label", "els => els.map(e => [+e.dataset.cageId, +e.dataset.dPlus, e.dataset.u, e.dataset.v])"
        )
        table = reference.maximal_cages
        expected = [[c.cage_id, c.d_plus, list(c.grasp.u), list(c.grasp.v)] for c in table]
        drawn = [[i, d, [float(x) for x in u.split(",")], [float(x) for x in v.split(",")]] for i, d, u, v in labels]
        assert drawn == expected
        assert pg.locator("#cage-list .maximal").count() == len(table) == 1
        # click on the upper dimple's centre (the grasp's upper finger): finger 1 just above the surface
        x, y, _ = pg.evaluate("p => window.meshViewer.project(p)", table.grasp_v[0].tolist())
        pg.mouse.click(x, y)
        pg.wait_for_selector('#region-info[data-state="ready"]')
        u = [float(t) for t in (pg.get_attribute("#region-info", "data-u") or "").split(",")]
        assert abs(u[0]) < 0.05 and abs(u[1]) < 0.05 and 0.1 < u[2] < 0.15
        region = reference.caging_region(u)
        assert len(region) > 0 and int(pg.get_attribute("#region-info", "data-cells") or -1) == len(region)
        assert pg.get_attribute("#region-info", "data-cage-ids") == "0"
        assert int(pg.get_attribute("#region-info", "data-faces") or 0) > 100
        assert errors == []
    except BaseException:
        ARTIFACTS.mkdir(exist_ok=True)
        pg.screenshot(path=str(ARTIFACTS / "mesh_viewer.png"), full_page=True)
        Path(ARTIFACTS / "mesh_viewer.server.log").write_text(server.log())
        raise
    finally:
        context.close()


def test_draw_a_path_and_see_where_it_breaks(page: Any) -> None:
    """paths.js: click waypoints (finger 1, then finger 2, each); the path is checked by POST /paths and drawn
    caged up to its first violation and broken after it, as the solver says for the points clicked."""
    case = load_case("key")
    reference = solver.analyze(case.polygons)
    pts = np.concatenate([np.asarray(p, dtype=float) for p in case.polygons])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    grid = np.random.default_rng(0).uniform(lo, hi, size=(20_000, 2, 2))
    q = reference.query(grid)
    margin = np.where(q.squeeze_caged, q.d_plus - q.separation, -np.inf)
    start = grid[int(np.argmax(margin))]  # the most robustly caged of the samples: a pixel does not matter
    assert margin.max() > 0.02 * float(np.max(hi - lo))
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    far = corners[int(np.argmax(np.hypot(*(corners - start[1]).T)))]
    clicks = [start, np.array([start[0], far])]  # finger 2 moves off to the farthest corner of the box

    page.wait_for_selector("#example option", state="attached")
    page.select_option("#example", label="Key")
    page.click("#load-example")
    page.click("#upload")
    page.wait_for_selector('#job-status[data-status="ready"]', timeout=45_000)
    assert page.is_enabled("#path-draw")
    page.click("#path-draw")
    for waypoint in clicks:
        for finger in waypoint:
            page.mouse.click(*_screen(page, *finger))
        page.wait_for_selector('#path-info[data-state="ready"]')
    assert page.locator("#finger-u").count() == 0  # in path mode a click is a waypoint, not finger 1
    drawn = page.eval_on_selector_all("#viewer-path .path-waypoint", "els => els.map(e => [+e.getAttribute('cx'), "
                                      "+e.getAttribute('cy')])")  # fmt: skip
    W = np.asarray(drawn, dtype=float).reshape(-1, 2, 2)
    assert W.shape == (2, 2, 2) and np.allclose(W, np.asarray(clicks), atol=0.02 * float(np.max(hi - lo)))
    want = reference.check_paths([W]).squeeze
    info = page.get_attribute("#path-info", "data-caged"), page.get_attribute("#path-info", "data-segment")
    assert want.violation_segment[0] >= 0, "the path was meant to break"
    assert info == ("false", str(want.violation_segment[0]))
    assert page.get_attribute("#path-info", "data-reason") == want.reason_names()[0]
    for cls in ("path-caged", "path-broken"):
        assert page.locator(f"#viewer-path .{cls}").count() > 0, cls
    assert page.locator("#viewer-path .path-violation").count() == 2
    # the first waypoint alone is caged throughout, in the cage the solver names
    page.click("#path-clear")
    for finger in W[0]:
        page.mouse.click(*_screen(page, *finger))
    page.wait_for_selector('#path-info[data-state="ready"]')
    assert page.get_attribute("#path-info", "data-caged") == "true"
    assert f"cage {int(reference.query(W[:1]).maximal_cage_id[0])}" in page.inner_text("#path-info")
    assert not page.errors, page.errors
