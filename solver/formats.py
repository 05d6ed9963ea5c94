"""Objects in the formats users have — GeoJSON, WKT, shapely geometries — as the solver's object document.

The object document is ``{"polygons": [outer rings], "holes": [[rings of polygon 0], ...], "finger_radius":
r}``: rings are vertex lists ``[[x, y], ...]``, not closed; ``holes`` is parallel to ``polygons`` and present
only when some polygon has interior rings (so an object without holes reads exactly as the plain JSON form
``{"polygons", "finger_radius"}`` and has the same object id). Polygons, rings and vertices keep the input's
order (the object id canonicalises orientation and order itself); the closing vertex that GeoJSON and WKT
repeat is dropped. Coordinates are kept exactly (float64).

The finger radius comes from the argument ``finger_radius`` or, in GeoJSON, from a ``finger_radius`` property
of the features; when both are given they must be equal (neither wins: a conflict is an error), and with
neither it is 0.

Every problem is an :class:`~solver.errors.InvalidFormatError` naming the feature, polygon, ring and position
and what is wrong. Whether the polygons are simple and disjoint is checked later, by ``make_object``.

>>> from_wkt("POLYGON ((0 0, 3 0, 3 1, 0 1, 0 0))", finger_radius=0.1)
{'polygons': [[[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [0.0, 1.0]]], 'finger_radius': 0.1}
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from .errors import InvalidFormatError

__all__ = ["from_geojson", "from_wkt", "from_shapely", "object_document", "resolve_finger_radius"]

Ring = list[list[float]]
_POLYGONAL = ("Polygon", "MultiPolygon")


def object_document(polygons: Sequence[Sequence[Ring]], finger_radius: float = 0.0) -> dict[str, Any]:
    """The object document of ``polygons``, each a list of rings (the exterior first, then its holes)."""
    doc: dict[str, Any] = {"polygons": [rings[0] for rings in polygons]}
    if any(len(rings) > 1 for rings in polygons):
        doc["holes"] = [list(rings[1:]) for rings in polygons]
    doc["finger_radius"] = float(finger_radius)
    return doc


def _radius(value: Any, fmt: str, where: str, feature: int | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise InvalidFormatError(f"{where} must be a finite number >= 0, got {value!r}", fmt, feature=feature)
    return float(value)


def resolve_finger_radius(argument: float | None, stated: Sequence[tuple[str, float]], fmt: str) -> float:
    """The finger radius of an object given ``argument`` (None: not given) and the radii its input states, as
    ``(where, radius)`` pairs: all that are given must be equal (a conflict is an error, neither wins); 0 when
    none is given."""
    given = [("the finger_radius argument", _radius(argument, fmt, "finger_radius"))] if argument is not None else []
    given += list(stated)
    if not given:
        return 0.0
    first, radius = given[0]
    for other, r in given[1:]:
        if r != radius:
            raise InvalidFormatError(
                f"conflicting finger radii: {first} is {radius!r}, {other} is {r!r} (give one, or make them equal)",
                fmt,
            )
    return radius


# -- GeoJSON -------------------------------------------------------------------------------------------------


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number")


def _geojson_ring(ring: Any, feature: int | None, polygon: int, r: int) -> Ring:
    fmt = "GeoJSON"
    if not isinstance(ring, list):
        raise InvalidFormatError("a ring is a list of positions", fmt, feature=feature, polygon=polygon, ring=r)
    out: Ring = []
    for i, pos in enumerate(ring):
        if not isinstance(pos, list) or len(pos) < 2:
            got = f"{len(pos)} coordinates" if isinstance(pos, list) else type(pos).__name__
            raise InvalidFormatError(
                f"a position is [x, y], got {got}", fmt, feature=feature, polygon=polygon, ring=r, vertex=i
            )
        if len(pos) > 2:
            raise InvalidFormatError(
                f"3D coordinates ({len(pos)} values): the object is planar, give [x, y]",
                fmt, feature=feature, polygon=polygon, ring=r, vertex=i,
            )  # fmt: skip
        for c in pos:
            if isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c):
                raise InvalidFormatError(
                    f"coordinates must be finite numbers, got {c!r}",
                    fmt, feature=feature, polygon=polygon, ring=r, vertex=i,
                )  # fmt: skip
        out.append([float(pos[0]), float(pos[1])])
    return _opened(out, fmt, feature, polygon, r)


def _opened(ring: Ring, fmt: str, feature: int | None, polygon: int, r: int) -> Ring:
    """``ring`` without its closing vertex (the repeat of the first), with at least 3 vertices."""
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]
    if not ring:
        raise InvalidFormatError("the ring is empty", fmt, feature=feature, polygon=polygon, ring=r)
    if len(ring) < 3:
        raise InvalidFormatError(
            f"a ring needs at least 3 distinct vertices, got {len(ring)}", fmt, feature=feature, polygon=polygon, ring=r
        )
    return ring


def _geojson_polygons(geometry: Any, feature: int | None, first: int) -> list[list[Ring]]:
    """The rings of each polygon of a Polygon or MultiPolygon; ``first`` is the index of its first polygon."""
    fmt = "GeoJSON"
    if not isinstance(geometry, dict):
        raise InvalidFormatError(
            "a feature's geometry must be a Polygon or MultiPolygon, got none", fmt, feature=feature
        )
    kind = geometry.get("type")
    if kind not in _POLYGONAL:
        raise InvalidFormatError(
            f"the geometry is a {kind}, not a Polygon or MultiPolygon (only areas can be caged)", fmt, feature=feature
        )
    coords = geometry.get("coordinates")
    if not isinstance(coords, list):
        raise InvalidFormatError(f"the {kind} has no coordinates list", fmt, feature=feature)
    parts = [coords] if kind == "Polygon" else coords
    if not coords:
        raise InvalidFormatError(f"the {kind} is empty", fmt, feature=feature)
    polygons = []
    for k, rings in enumerate(parts):
        if not isinstance(rings, list) or not rings:
            raise InvalidFormatError("the polygon is empty (no exterior ring)", fmt, feature=feature, polygon=first + k)
        polygons.append([_geojson_ring(ring, feature, first + k, r) for r, ring in enumerate(rings)])
    return polygons


def _features(doc: dict[str, Any]) -> Iterator[tuple[int | None, dict[str, Any]]]:
    """``(feature index, feature or geometry)`` of a GeoJSON object (index None for a bare geometry)."""
    kind = doc.get("type")
    if kind == "FeatureCollection":
        features = doc.get("features")
        if not isinstance(features, list) or not features:
            raise InvalidFormatError("the FeatureCollection has no features", "GeoJSON")
        for i, feature in enumerate(features):
            if not isinstance(feature, dict) or feature.get("type") != "Feature":
                raise InvalidFormatError("a FeatureCollection's members must be Features", "GeoJSON", feature=i)
            yield i, feature
    elif kind == "Feature" or kind in _POLYGONAL:
        yield None, doc
    else:
        raise InvalidFormatError(
            f"expected a Polygon, MultiPolygon, Feature or FeatureCollection, got type {kind!r}", "GeoJSON"
        )


def from_geojson(geojson: dict[str, Any] | str | bytes, finger_radius: float | None = None) -> dict[str, Any]:
    """The object document of a GeoJSON Polygon, MultiPolygon, Feature or FeatureCollection of those (a dict, or
    its JSON text).

    Polygons are read in order (features in order, a MultiPolygon's polygons in order); each polygon's first
    ring is its exterior, the others its holes. The radius is ``finger_radius`` or the features'
    ``finger_radius`` property; given more than once, the values must be equal.

    Raises
    ------
    InvalidFormatError
        naming the feature, polygon, ring and position: not JSON, a geometry that is not polygonal (Point,
        LineString, GeometryCollection, ...), empty, coordinates that are not finite numbers, 3D coordinates,
        rings of fewer than 3 vertices, conflicting radii.
    """
    fmt = "GeoJSON"
    if isinstance(geojson, str | bytes | bytearray):
        try:
            geojson = json.loads(geojson, parse_constant=_refuse_constant)
        except (ValueError, UnicodeDecodeError) as exc:
            raise InvalidFormatError(f"not valid JSON: {exc}", fmt) from None
        except RecursionError:
            raise InvalidFormatError("not valid GeoJSON: arrays or objects nested too deeply", fmt) from None
    if not isinstance(geojson, dict):
        raise InvalidFormatError("a GeoJSON object is a JSON object with a type", fmt)
    polygons: list[list[Ring]] = []
    radii: list[tuple[str, float]] = []
    for i, item in _features(geojson):
        geometry: Any = item
        if item.get("type") == "Feature":
            properties = item.get("properties") or {}
            if not isinstance(properties, dict):
                raise InvalidFormatError("a feature's properties must be an object or null", fmt, feature=i)
            if "finger_radius" in properties:
                where = "the finger_radius property" if i is None else f"feature {i}'s finger_radius property"
                radii.append((where, _radius(properties["finger_radius"], fmt, where, i)))
            geometry = item.get("geometry")
        polygons += _geojson_polygons(geometry, i, len(polygons))
    return object_document(polygons, resolve_finger_radius(finger_radius, radii, fmt))


# -- shapely and WKT -----------------------------------------------------------------------------------------


def _shapely_polygons(geometry: Any, fmt: str) -> list[list[Ring]]:
    import shapely

    kind = getattr(geometry, "geom_type", None)
    if kind not in _POLYGONAL:
        raise InvalidFormatError(
            f"the geometry is a {kind or type(geometry).__name__}, not a Polygon or MultiPolygon", fmt
        )
    if geometry.is_empty:
        raise InvalidFormatError(f"the {kind} is empty", fmt)
    if geometry.has_z or getattr(geometry, "has_m", False):
        raise InvalidFormatError("3D (Z) or measured (M) coordinates: the object is planar, give x y only", fmt)
    parts = [geometry] if kind == "Polygon" else list(geometry.geoms)
    polygons = []
    for k, part in enumerate(parts):
        if part.is_empty:
            raise InvalidFormatError("the polygon is empty", fmt, polygon=k)
        rings = []
        for r, ring in enumerate([part.exterior, *part.interiors]):
            xy = shapely.get_coordinates(ring)
            bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
            if bad.size:
                raise InvalidFormatError(
                    "coordinates must be finite numbers", fmt, polygon=k, ring=r, vertex=int(bad[0])
                )
            rings.append(_opened(xy.tolist(), fmt, None, k, r))
        polygons.append(rings)
    return polygons


def from_shapely(geometry: Any, finger_radius: float | None = None) -> dict[str, Any]:
    """The object document of a shapely ``Polygon`` or ``MultiPolygon`` (exterior first, then the holes of each
    polygon, in order; coordinates exactly as stored); the radius is ``finger_radius`` (default 0).

    Raises
    ------
    InvalidFormatError
        for another geometry type, an empty geometry, Z or M coordinates, non-finite coordinates.
    """
    return object_document(_shapely_polygons(geometry, "shapely"), resolve_finger_radius(finger_radius, [], "shapely"))


def from_wkt(wkt: str | bytes, finger_radius: float | None = None) -> dict[str, Any]:
    """The object document of a WKT ``POLYGON`` or ``MULTIPOLYGON`` (read by ``shapely.wkt``); the radius is
    ``finger_radius`` (default 0: WKT has no properties).

    Raises
    ------
    InvalidFormatError
        for text that is not WKT, another geometry type, ``EMPTY``, Z or M coordinates.
    """
    import shapely
    import shapely.wkt

    if isinstance(wkt, bytes | bytearray):
        try:
            wkt = bytes(wkt).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidFormatError(f"not UTF-8 text: {exc}", "WKT") from None
    try:
        geometry = shapely.wkt.loads(wkt)
    except (shapely.errors.ShapelyError, ValueError, TypeError) as exc:
        raise InvalidFormatError(f"not valid WKT: {exc}", "WKT") from None
    return object_document(_shapely_polygons(geometry, "WKT"), resolve_finger_radius(finger_radius, [], "WKT"))
