"""Objects from binary masks: the outline of a silhouette, with its holes, as the solver's object document.

Contours are scikit-image's marching squares at level 0.5 (``skimage.measure.find_contours``) on the mask
padded with background, so every contour is closed; diagonal neighbours belong to one component (the
object is 8-connected, ``fully_connected="high"``). Each contour vertex is the midpoint of a pixel edge
between an object and a background pixel, so the outline is within √2/4 px of the union of the object's
pixel squares. The contours are nested by containment (even depth: an outer ring, odd depth: a hole of its
parent; an island inside a hole is a polygon of its own) and simplified together by GEOS's topology-
preserving Douglas–Peucker (``shapely.simplify(..., preserve_topology=True)``, which moves the outline by at
most ``tolerance`` and keeps rings from crossing), then checked for validity.

Coordinates are in pixels: pixel (row r, column c) is the square ``[c, c+1] × [H-r-1, H-r]`` for an image
of H rows — x to the right, **y up** (the image's bottom-left corner is the origin), so the object is drawn
as the picture shows it. ``y_down=True`` keeps the image convention instead (pixel (r, c) is
``[c, c+1] × [r, r+1]``; a mirror image of the first, which caging does not mind).

Needs the ``[trace]`` extra (scikit-image, Pillow); without it, a :class:`~solver.errors.MissingDependencyError`.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from .errors import InvalidFormatError, MissingDependencyError
from .formats import from_shapely

__all__ = ["trace_mask", "read_mask"]

_FMT = "mask"


def read_mask(image: Any, threshold: int = 128) -> np.ndarray:
    """A boolean (H, W) mask: an array as it is (nonzero is the object), or an image file (a path, or
    bytes) read by Pillow as grayscale with the object where the gray value is >= ``threshold`` (white on
    black); an image with transparency is composed on black first, so transparent pixels are background."""
    if isinstance(image, str | os.PathLike | bytes | bytearray):
        try:
            from PIL import Image, UnidentifiedImageError
        except ImportError:
            raise MissingDependencyError("pillow", "trace", "reading mask images") from None
        import io

        source = io.BytesIO(bytes(image)) if isinstance(image, bytes | bytearray) else image
        try:
            with Image.open(source) as opened:
                img: Any = opened
                if img.mode in ("RGBA", "LA", "PA") or "transparency" in img.info:
                    rgba = img.convert("RGBA")
                    black = Image.new("RGBA", rgba.size, (0, 0, 0, 255))
                    img = Image.alpha_composite(black, rgba)
                gray = np.asarray(img.convert("L"))
        except (UnidentifiedImageError, OSError) as exc:
            raise InvalidFormatError(f"cannot read the image: {exc}", _FMT) from None
        return gray >= threshold
    mask = np.asarray(image)
    if mask.ndim != 2:
        raise InvalidFormatError(f"a mask is a 2D array (rows, columns), got shape {mask.shape}", _FMT)
    return mask != 0


def _rings(mask: np.ndarray, y_down: bool) -> list[np.ndarray]:
    """The closed contours of ``mask`` at level 0.5, as (n, 2) arrays of (x, y) in pixel units (open)."""
    try:
        from skimage.measure import find_contours
    except ImportError:
        raise MissingDependencyError("scikit-image", "trace", "tracing masks") from None
    padded = np.pad(mask.astype(np.float64), 1)
    rings = []
    h = mask.shape[0]
    for contour in find_contours(padded, 0.5, fully_connected="high"):
        # padded index (row, col) -> pixel-corner coordinates: x = col - 1/2, y_down = row - 1/2
        x = contour[:-1, 1] - 0.5
        y = contour[:-1, 0] - 0.5
        rings.append(np.column_stack([x, y if y_down else h - y]))
    return rings


def _nested(rings: list[np.ndarray]) -> Any:
    """The MultiPolygon of disjoint closed ``rings``: even nesting depth an exterior, odd a hole of its parent."""
    import shapely

    shells = [shapely.Polygon(r) for r in rings]
    tree = shapely.STRtree(shells)
    points = shapely.points([r[0] for r in rings])
    # a ring's first vertex lies inside exactly the rings that enclose it (the contours are disjoint)
    inside, outer = tree.query(points, predicate="within")
    depth = np.bincount(inside, minlength=len(rings))
    parent = np.full(len(rings), -1)
    for i, j in zip(inside.tolist(), outer.tolist(), strict=True):
        if depth[j] == depth[i] - 1:
            parent[i] = j
    holes: dict[int, list[np.ndarray]] = {}
    for i in np.flatnonzero(depth % 2 == 1).tolist():
        holes.setdefault(int(parent[i]), []).append(rings[i])
    exteriors = np.flatnonzero(depth % 2 == 0).tolist()
    return shapely.MultiPolygon([shapely.Polygon(rings[i], holes.get(i, [])) for i in exteriors])


def trace_mask(
    image: Any, tolerance: float = 0.5, *, finger_radius: float | None = None, threshold: int = 128,
    y_down: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """The object document (``solver.formats``) of a binary silhouette: its outline and holes, simplified by
    at most ``tolerance`` pixels with topology preserved.

    Parameters
    ----------
    image
        a 2D array (nonzero: the object) or an image file (path or bytes; gray >= ``threshold``: the object).
    tolerance
        the simplification's distance bound in pixels (0: only collinear vertices are removed).
    finger_radius
        the document's finger radius, in pixels (default 0).
    y_down
        image coordinates (y down) instead of y up; see the module docstring.

    Raises
    ------
    InvalidFormatError
        an unreadable image, an empty mask, a negative tolerance, or an outline that is not valid after the
        simplification (a smaller tolerance helps).
    MissingDependencyError
        without the ``[trace]`` extra.
    """
    import shapely

    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance >= 0):
        raise InvalidFormatError(f"the tolerance must be a finite number >= 0, got {tolerance!r}", _FMT)
    mask = read_mask(image, threshold)
    if not mask.any():
        raise InvalidFormatError("the mask has no object pixels", _FMT)
    outline = shapely.simplify(_nested(_rings(mask, y_down)), float(tolerance), preserve_topology=True)
    if not outline.is_valid:
        raise InvalidFormatError(
            f"the outline simplified by {tolerance} px is not valid ({shapely.is_valid_reason(outline)}): "
            "use a smaller tolerance",
            _FMT,
        )
    parts = list(getattr(outline, "geoms", [outline]))  # GEOS gives a Polygon for a single component
    a, b = shapely.STRtree(parts).query(parts, predicate="intersects")
    touching = [(int(i), int(j)) for i, j in zip(a, b, strict=True) if i < j]
    if touching:
        i, j = touching[0]
        raise InvalidFormatError(
            f"polygons {i} and {j} touch after the simplification by {tolerance} px: use a smaller tolerance", _FMT
        )
    return from_shapely(outline, finger_radius)
