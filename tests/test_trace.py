"""``solver.trace``: a binary mask becomes a valid object with its holes, within the stated distance of the
mask's pixel squares, with the mask's topology."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np
import pytest
import shapely

import solver
from solver.trace import read_mask, trace_mask

pytest.importorskip("skimage")
Image = pytest.importorskip("PIL.Image")

#: The marching-squares outline cuts each pixel corner at its edge midpoints: within √2/4 px of the squares.
CORNER_CUT = math.sqrt(2) / 4


def pixels(mask: np.ndarray, y_down: bool = False) -> Any:
    """The union of the mask's pixel squares in the coordinates ``trace_mask`` states."""
    h = mask.shape[0]
    boxes = [
        shapely.box(c, r, c + 1, r + 1) if y_down else shapely.box(c, h - r - 1, c + 1, h - r)
        for r, c in np.argwhere(mask)
    ]
    return shapely.union_all(boxes)


def shape(doc: dict[str, Any]) -> Any:
    holes = doc.get("holes", [[] for _ in doc["polygons"]])
    return shapely.MultiPolygon([shapely.Polygon(p, h) for p, h in zip(doc["polygons"], holes, strict=True)])


def disc(h: int, w: int, cx: float, cy: float, r: float) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w]
    return np.hypot(xx + 0.5 - cx, yy + 0.5 - cy) <= r


def washer() -> np.ndarray:
    return disc(48, 48, 24, 24, 18) & ~disc(48, 48, 24, 24, 7)


def check_outline(doc: dict[str, Any], mask: np.ndarray, tolerance: float, y_down: bool = False) -> Any:
    """The traced object is valid, and its boundary within ``tolerance`` + √2/4 px of the pixel squares'."""
    traced, truth = shape(doc), pixels(mask, y_down)
    assert traced.is_valid, shapely.is_valid_reason(traced)
    assert shapely.hausdorff_distance(traced.boundary, truth.boundary, densify=0.05) <= tolerance + CORNER_CUT + 1e-9
    assert abs(traced.area - mask.sum()) <= (tolerance + CORNER_CUT) * truth.length
    return traced


@pytest.mark.parametrize("tolerance", [0.0, 0.5, 1.5])
def test_a_washer_is_one_polygon_with_one_hole(tolerance: float) -> None:
    mask = washer()
    doc = trace_mask(mask, tolerance)
    assert len(doc["polygons"]) == 1 and [len(h) for h in doc["holes"]] == [1]
    check_outline(doc, mask, tolerance)
    assert doc["finger_radius"] == 0.0
    if tolerance >= 0.5:
        assert len(doc["polygons"][0]) < 0.5 * pixels(mask).exterior.length  # simplified well below a staircase


def test_two_blobs_are_two_polygons_and_a_valid_object() -> None:
    mask = disc(40, 60, 15, 20, 10) | disc(40, 60, 45, 20, 8)
    doc = trace_mask(mask, 1.0, finger_radius=0.5)
    assert len(doc["polygons"]) == 2 and "holes" not in doc and doc["finger_radius"] == 0.5
    traced = check_outline(doc, mask, 1.0)
    obj = solver.make_object(doc["polygons"], doc["finger_radius"])
    assert len(obj.polygons) == 2
    assert [round(g.centroid.x) for g in sorted(traced.geoms, key=lambda g: g.centroid.x)] == [15, 45]


def test_an_island_in_a_hole_is_a_polygon_of_its_own() -> None:
    mask = washer() | disc(48, 48, 24, 24, 3)
    doc = trace_mask(mask, 0.5)
    assert len(doc["polygons"]) == 2
    assert sorted(len(h) for h in doc["holes"]) == [0, 1]
    check_outline(doc, mask, 0.5)


def test_a_square_ring_is_traced_to_its_eight_corner_cuts_and_y_is_up() -> None:
    mask = np.zeros((8, 10), bool)
    mask[1:6, 2:9] = True  # rows 1..5, columns 2..8: x in [2, 9], y up in [8-6, 8-1] = [2, 7]
    mask[3, 4:7] = False  # a hole: row 3, columns 4..6 -> y in [4, 5]
    doc = trace_mask(mask, 0.0)
    outer = shapely.Polygon(doc["polygons"][0])
    assert outer.bounds == (2.0, 2.0, 9.0, 7.0)
    assert len(doc["polygons"][0]) == 8  # the four corners cut at the pixel edges' midpoints
    assert outer.area == 7 * 5 - 4 * 0.125
    hole = shapely.Polygon(doc["holes"][0][0])
    assert hole.bounds == (4.0, 4.0, 7.0, 5.0)
    down = trace_mask(mask, 0.0, y_down=True)
    assert shapely.Polygon(down["polygons"][0]).bounds == (2.0, 1.0, 9.0, 6.0)
    check_outline(down, mask, 0.0, y_down=True)


def test_diagonal_neighbours_are_one_component() -> None:
    mask = np.zeros((6, 6), bool)
    mask[1:3, 1:3] = mask[3:5, 3:5] = True
    doc = trace_mask(mask, 0.0)
    assert len(doc["polygons"]) == 1
    check_outline(doc, mask, 0.0)


def test_images_are_read_as_white_on_black_and_transparent_is_background(tmp_path: Any) -> None:
    mask = washer()
    gray = Image.fromarray(np.where(mask, 255, 0).astype(np.uint8))
    path = tmp_path / "washer.png"
    gray.save(path)
    assert np.array_equal(read_mask(path), mask)
    assert trace_mask(str(path), 0.5) == trace_mask(mask, 0.5)
    rgba = np.zeros((*mask.shape, 4), np.uint8)
    rgba[..., :3] = 255
    rgba[..., 3] = np.where(mask, 255, 0)  # white everywhere, opaque only on the object
    buffer = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buffer, format="PNG")
    assert np.array_equal(read_mask(buffer.getvalue()), mask)


@pytest.mark.parametrize(
    ("image", "tolerance", "match"),
    [
        (np.zeros((5, 5)), 1.0, "no object pixels"),
        (np.ones((2, 2, 2)), 1.0, "a 2D array"),
        (np.ones((3, 3)), -1.0, "tolerance must be a finite number >= 0"),
        (np.ones((3, 3)), math.nan, "tolerance must be a finite number >= 0"),
        (b"not an image", 1.0, "cannot read the image"),
    ],
)
def test_bad_masks_are_named(image: Any, tolerance: float, match: str) -> None:
    with pytest.raises(solver.InvalidFormatError, match=match) as info:
        trace_mask(image, tolerance)
    assert info.value.format == "mask"


@pytest.mark.parametrize("seed", range(4))
def test_random_sparse_masks_trace_to_valid_objects(seed: int) -> None:
    """Speckle masks (many blobs, diagonal contacts, pixel-wide necks): every traced outline is an object that
    ``make_object`` accepts, within the stated distance of the pixels."""
    rng = np.random.default_rng(seed)
    traced = 0
    for _ in range(10):
        mask = rng.random((16, 16)) < 0.12
        if not mask.any():
            continue
        for tolerance in (0.0, 1.0, 3.0):
            doc = trace_mask(mask, tolerance)
            check_outline(doc, mask, tolerance)
            if "holes" not in doc:
                solver.make_object(doc["polygons"], 0.0)
                traced += 1
    assert traced >= 10


def test_without_the_extra_the_error_names_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import sys

    from service.cli import EXIT_MISSING_EXTRA, main

    monkeypatch.setitem(sys.modules, "skimage.measure", None)  # an import of it raises ImportError
    with pytest.raises(solver.MissingDependencyError, match=r"scikit-image.*\[trace\]") as info:
        trace_mask(washer(), 1.0)
    assert info.value.extra == "trace"
    monkeypatch.setitem(sys.modules, "PIL", None)
    with pytest.raises(solver.MissingDependencyError, match=r"pillow.*\[trace\]"):
        read_mask(b"\x89PNG")
    assert main(["trace", "mask.png"]) == EXIT_MISSING_EXTRA
    assert "[trace]" in capsys.readouterr().err


@pytest.mark.parametrize("tolerance", [0.0, 1.0])
def test_a_traced_washer_is_a_valid_object_and_an_island_in_its_hole_is_refused_by_name(tolerance: float) -> None:
    washer_doc = trace_mask(washer(), tolerance)
    solver.make_object(washer_doc["polygons"], 0.0, holes=washer_doc["holes"])  # valid: no error
    doc = trace_mask(washer() | disc(48, 48, 24, 24, 3), tolerance)
    assert sorted(len(h) for h in doc["holes"]) == [0, 1]
    with pytest.raises(solver.InvalidObjectError, match="island") as info:  # not supported by the solver
        solver.make_object(doc["polygons"], 0.0, holes=doc["holes"])
    assert info.value.polygon is not None
