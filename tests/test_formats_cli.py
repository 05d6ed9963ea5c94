"""The ``caging`` command reads OBJECT as .json, .geojson or .wkt by extension (the same answers for the same
object), refuses other extensions, and ``caging trace`` turns a mask image into an object."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _service_server import CUPS, U_SHAPE

from service.cli import main

RADIUS = 0.05


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def closed(ring: list[list[float]]) -> list[list[float]]:
    return [*ring, ring[0]]


@pytest.fixture
def forms(tmp_path: Path) -> dict[str, Path]:
    """CUPS as JSON (with its radius), GeoJSON (the radius as a property) and WKT (no radius: --finger-radius)."""
    paths = {k: tmp_path / f"cups.{k}" for k in ("json", "geojson", "wkt")}
    paths["json"].write_text(json.dumps({"polygons": CUPS, "finger_radius": RADIUS}))
    geometry = {"type": "MultiPolygon", "coordinates": [[closed(p)] for p in CUPS]}
    paths["geojson"].write_text(
        json.dumps({"type": "Feature", "properties": {"finger_radius": RADIUS}, "geometry": geometry})
    )
    rings = ", ".join("((" + ", ".join(f"{x!r} {y!r}" for x, y in closed(p)) + "))" for p in CUPS)
    paths["wkt"].write_text(f"MULTIPOLYGON ({rings})\n")
    return paths


def test_solve_query_and_render_read_every_format_alike(
    capsys: pytest.CaptureFixture[str], forms: dict[str, Path], tmp_path: Path
) -> None:
    configs = tmp_path / "configs.json"
    configs.write_text(json.dumps({"configurations": [[[1.0, 0.15], [1.0, 2.45]], [[1.0, 1.3], [5.0, 5.0]]]}))
    radius = {"wkt": ["--finger-radius", str(RADIUS)]}
    solved = {k: run(capsys, "solve", str(p), *radius.get(k, [])) for k, p in forms.items()}
    queried = {k: run(capsys, "query", str(p), str(configs), *radius.get(k, [])) for k, p in forms.items()}
    for outputs in (solved, queried):
        assert {code for code, _, _ in outputs.values()} == {0}, outputs
        assert len({out for _, out, _ in outputs.values()}) == 1  # byte for byte the same answers
    assert json.loads(solved["json"][1])["maximal_cages"]
    code, svg, _ = run(capsys, "render", str(forms["geojson"]), "--no-labels")
    assert code == 0 and "<svg" in svg


def test_unknown_extensions_and_conflicting_radii_are_bad_input(
    capsys: pytest.CaptureFixture[str], forms: dict[str, Path], tmp_path: Path
) -> None:
    other = tmp_path / "cups.txt"
    other.write_text(forms["json"].read_text())
    code, _, err = run(capsys, "solve", str(other))
    assert code == 2 and "unknown extension '.txt'" in err and ".geojson" in err and ".wkt" in err
    code, _, err = run(capsys, "solve", str(forms["json"]), "--finger-radius", "0.1")
    assert code == 2 and "conflicting finger radii" in err and "the file's finger_radius is 0.05" in err
    code, _, err = run(capsys, "solve", str(forms["geojson"]), "--finger-radius", "0.1")
    assert code == 2 and "the finger_radius property is 0.05" in err
    bad = tmp_path / "bad.wkt"
    bad.write_text("LINESTRING (0 0, 1 1)")
    code, _, err = run(capsys, "solve", str(bad))
    assert code == 2 and "a LineString, not a Polygon" in err
    plain, stated = tmp_path / "u.json", tmp_path / "u_radius.json"
    plain.write_text(json.dumps({"polygons": U_SHAPE}))
    stated.write_text(json.dumps({"polygons": U_SHAPE, "finger_radius": RADIUS}))
    given = run(capsys, "solve", str(plain), "--finger-radius", str(RADIUS), "--no-minimal")
    assert given[0] == 0 and given[1] == run(capsys, "solve", str(stated), "--no-minimal")[1]
    assert given[1] != run(capsys, "solve", str(plain), "--no-minimal")[1]  # the radius was applied


def _png(path: Path, mask: np.ndarray) -> Path:
    from PIL import Image

    Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(path)
    return path


def test_trace_writes_an_object_that_solve_reads(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("skimage")
    yy, xx = np.mgrid[0:40, 0:60]
    blobs = (np.hypot(xx - 15, yy - 20) <= 10) | (np.hypot(xx - 45, yy - 20) <= 8)
    out = tmp_path / "blobs.json"
    code, _, err = run(
        capsys,
        "trace",
        str(_png(tmp_path / "blobs.png", blobs)),
        "--tolerance",
        "1",
        "--finger-radius",
        "1.5",
        "-o",
        str(out),
    )
    assert code == 0, err
    doc: dict[str, Any] = json.loads(out.read_text())
    assert len(doc["polygons"]) == 2 and "holes" not in doc
    assert doc["finger_radius"] == 1.5
    code, solved, err = run(capsys, "solve", str(out), "--no-pieces")
    assert code == 0, err
    assert json.loads(solved)["maximal_cages"] is not None
    washer = (np.hypot(xx - 30, yy - 20) <= 15) & (np.hypot(xx - 30, yy - 20) >= 6)
    code, text, _ = run(capsys, "trace", str(_png(tmp_path / "washer.png", washer)), "--tolerance", "0.5")
    assert code == 0 and [len(h) for h in json.loads(text)["holes"]] == [1]
    (tmp_path / "junk.png").write_bytes(b"not a png")
    code, _, err = run(capsys, "trace", str(tmp_path / "junk.png"))
    assert code == 2 and "cannot read the image" in err
    code, _, err = run(capsys, "trace", str(tmp_path / "missing.png"))
    assert code == 2 and "missing.png" in err


def test_a_washer_solves_alike_in_every_format_and_traced(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    outer, hole = [[0, 0], [10, 0], [10, 10], [0, 10]], [[3, 3], [3, 7], [7, 7], [7, 3]]
    paths = {k: tmp_path / f"washer.{k}" for k in ("json", "geojson", "wkt")}
    paths["json"].write_text(json.dumps({"polygons": [outer], "holes": [[hole]], "finger_radius": 0.0}))
    paths["geojson"].write_text(json.dumps({"type": "Polygon", "coordinates": [closed(outer), closed(hole)]}))
    paths["wkt"].write_text("POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0), (3 3, 3 7, 7 7, 7 3, 3 3))")
    outputs = {k: run(capsys, "solve", str(p)) for k, p in paths.items()}
    assert {code for code, _, _ in outputs.values()} == {0} and len({out for _, out, _ in outputs.values()}) == 1
    yy, xx = np.mgrid[0:40, 0:40]
    r = np.hypot(xx + 0.5 - 20, yy + 0.5 - 20)
    traced = tmp_path / "traced.json"
    assert run(capsys, "trace", str(_png(tmp_path / "w.png", (r <= 15) & (r >= 6))), "-o", str(traced))[0] == 0
    code, _, err = run(capsys, "solve", str(traced), "--no-pieces")
    assert code == 0, err
