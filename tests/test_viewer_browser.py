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

import pytest
from _service_server import REPO, Server
from oracle import load_case

import solver
from solver.region import caging_region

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
