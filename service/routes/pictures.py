"""Pictures: ``GET /v1/objects/{id}/render.svg``, ``/caging-region``, ``/scene.glb``, and the viewers at ``/``
and ``/mesh.html``.

The API routes read a ready object's analysis from the catalog and call the solver's ``render`` and ``region``
modules (2D) or ``scene3d`` and ``region3d`` (meshes); the viewers are the static pages in ``service/static``
(no build step; the 3D one runs three.js, vendored under ``static/vendor/three``), which talk to the API like
any other client. Every picture is cached per loaded object under a key of all its (bounded) parameters: the
default SVG for as long as the object stays loaded, at most ``_CACHED_PICTURES`` others.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import orjson
from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

import solver
from service.deps import CatalogDep, SettingsDep, require_api_key
from service.errors import ApiError, solver_error
from service.schemas import ErrorOut
from service.serialize import dumps
from solver.region import DEFAULT_RESOLUTION, MAX_RESOLUTION, caging_region
from solver.render import DEFAULT_TOP, DEFAULT_WIDTH, MAX_TOP, MAX_WIDTH, MIN_WIDTH, render_svg

__all__ = ["router", "STATIC_DIR", "svg_key"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
VENDOR_DIR = STATIC_DIR / "vendor"
_STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".json": "application/json"}
_SVG = "image/svg+xml"
_GLB = "model/gltf-binary"
_STL = "model/stl"
_JSON = "application/json"
_DEFAULT_SVG = "render.svg"  # the key of the default picture in the loaded object's cache
_CACHED_PICTURES = 16  # other pictures kept per loaded object (the oldest dropped first)
#: Ball tessellation of exported caging regions, relative to the mesh's bounding-box diagonal.
DEFAULT_TOLERANCE, MIN_TOLERANCE, MAX_TOLERANCE = 1e-3, 1e-3, 0.1
MAX_SCENE_TOP = 100

router = APIRouter()

_ERR: dict[str, Any] = {"model": ErrorOut}
_RESPONSES: dict[int | str, dict[str, Any]] = {
    401: {**_ERR, "description": "Missing or invalid X-API-Key"},
    404: {**_ERR, "description": "Unknown object id"},
    409: {**_ERR, "description": "The object is not ready (its status is in the body)"},
    422: {**_ERR, "description": "Invalid parameters: u inside the object, bad u, or a raster over the limit"},
}
_Auth = [Depends(require_api_key)]

_NUMBER = r"\s*[-+0-9.eE]+\s*"
UQuery = Annotated[
    str,
    Query(
        description="the first finger, as `x,y` (a mesh: `x,y,z`)",
        pattern=rf"^{_NUMBER},{_NUMBER}(,{_NUMBER})?$",
        examples=["0.9,0.5"],
    ),
]
U3Query = Annotated[
    str | None,
    Query(
        description="also the caging region of the second finger for the first at `x,y,z`",
        pattern=rf"^{_NUMBER},{_NUMBER},{_NUMBER}$",
        examples=["0,0,0.3"],
    ),
]
ToleranceQuery = Annotated[
    float,
    Query(
        ge=MIN_TOLERANCE,
        le=MAX_TOLERANCE,
        description="meshes: the balls' surfaces lie within this fraction of the mesh's diagonal of the exact balls",
    ),
]
ResolutionQuery = Annotated[
    int,
    Query(ge=2, le=MAX_RESOLUTION, description="raster cells along the longer side (resolution² ≤ max_batch)"),
]


def _point(text: str, dim: int = 2) -> tuple[float, ...]:
    """``"x,y"`` (``"x,y,z"`` for ``dim`` 3) as a finite point; a 422 naming ``u`` otherwise."""
    try:
        p = tuple(float(t) for t in text.split(","))
    except ValueError:
        p = ()
    if len(p) != dim or not all(math.isfinite(x) for x in p):
        shape = "x,y" if dim == 2 else "x,y,z"
        what = "a mesh" if dim == 3 else "polygons"
        raise ApiError(
            422, "invalid_configuration", f"u must be {dim} finite numbers {shape} for {what}, got {text!r}", index=None
        )
    return p


def _remember(loaded: Any, key: str, make: Any) -> bytes:
    """A picture from the loaded object's cache, or ``make()`` kept there (at most ``_CACHED_PICTURES``)."""
    data = loaded.rendered.get(key)
    if data is None:
        data = make()
        kept = [k for k in loaded.rendered if k != _DEFAULT_SVG]
        for old in kept[: max(0, len(kept) + 1 - _CACHED_PICTURES)]:
            loaded.rendered.pop(old, None)
        loaded.rendered[key] = data
    return bytes(data)


def _unsupported(message: str) -> ApiError:
    return ApiError(422, "unsupported", message)


def _region_type(accept: str | None) -> str:
    """The media type of a mesh's caging region: the first of GLB, STL and JSON that ``Accept`` names (GLB
    when it names none)."""
    for part in (accept or "").split(","):
        t = part.split(";")[0].strip().lower()
        if t in (_GLB, _STL, _JSON):
            return t
    return _GLB


def _region(analysis: Any, u: tuple[float, ...], resolution: int, max_points: int, exact: bool) -> Any:
    if resolution * resolution > max_points:
        raise ApiError(
            422,
            "limit_exceeded",
            f"a raster of resolution {resolution} has up to {resolution**2} points, more than the limit of "
            f"{max_points} (max_batch)",
            limit="raster_points",
            value=resolution * resolution,
            maximum=max_points,
        )
    try:
        return caging_region(analysis, u, resolution, exact=exact)
    except solver.InvalidConfigurationError as exc:
        raise solver_error(exc) from None


def svg_key(
    maximal: bool, minimal: bool, labels: bool, top: int, width: int, u: tuple[float, ...] | None, resolution: int
) -> str:
    """The cache key of a ``render.svg``: ``_DEFAULT_SVG`` for the default picture, else one naming every
    parameter that changes it (``resolution`` only with a region)."""
    if (maximal, minimal, labels, top, width, u) == (True, True, True, DEFAULT_TOP, DEFAULT_WIDTH, None):
        return _DEFAULT_SVG
    region = "" if u is None else f":u={u!r}:resolution={resolution}"
    return f"{_DEFAULT_SVG}:{int(maximal)}{int(minimal)}{int(labels)}:top={top}:width={width}{region}"


@router.get(
    "/v1/objects/{object_id}/render.svg",
    tags=["pictures"],
    dependencies=_Auth,
    response_class=Response,
    responses={200: {"content": {_SVG: {}}, "description": "The picture (SVG)"}, **_RESPONSES},
)
async def render_object(
    object_id: str,
    catalog: CatalogDep,
    settings: SettingsDep,
    maximal: Annotated[bool, Query(description="draw the maximal cages (squeeze grasps, d⁺)")] = True,
    minimal: Annotated[bool, Query(description="draw the minimal cages (stretch grasps, d⁻)")] = True,
    labels: Annotated[bool, Query(description="label the drawn grasps with their d⁺ / d⁻ (where labels fit)")] = True,
    top: Annotated[
        int,
        Query(
            ge=0, le=MAX_TOP, description="draw the strongest `top` cages of each kind (the picture says how many more)"
        ),
    ] = DEFAULT_TOP,
    width: Annotated[
        int, Query(ge=MIN_WIDTH, le=MAX_WIDTH, description="pixels across the plot's longer side")
    ] = DEFAULT_WIDTH,
    u: Annotated[str | None, Query(description="also draw the caging region of finger 1 at `x,y`")] = None,
    resolution: ResolutionQuery = DEFAULT_RESOLUTION,
) -> Response:
    """An SVG picture of a ready object: its polygons, its ``top`` strongest maximal cages as their squeeze
    grasps labelled with d⁺ and minimal cages as their stretch grasps labelled with d⁻ (labels that would
    overlap are left out; the legend says how many cages there are and how many more were not drawn), and
    optionally the caging region of the second finger for a first finger at ``u``. Size and time are bounded
    whatever the number of cages. Elements carry ids, classes and data- attributes (docs/pictures.md)."""
    loaded = catalog.ready(object_id)
    if loaded.analysis.dim == 3:
        raise _unsupported("render.svg draws planar objects: the picture of a mesh is its scene.glb")
    point = _point(u) if u is not None else None
    key = svg_key(maximal, minimal, labels, top, width, point, resolution)

    def draw() -> bytes:
        region = None
        if point is not None:
            region = _region(loaded.analysis, point, resolution, settings.max_batch, exact=True)
        svg = render_svg(
            loaded.analysis, region=region, maximal=maximal, minimal=minimal, labels=labels, top=top, width=width,
            title=f"object {object_id}",
        )  # fmt: skip
        return svg.encode()

    return Response(await run_in_threadpool(_remember, loaded, key, draw), media_type=_SVG)


_REGION_CONTENT = {
    _JSON: {"description": "polygons: the raster and traced regions; a mesh: the cells, their d⁺ and the mesh"},
    _GLB: {"schema": {"type": "string", "format": "binary"}, "description": "a mesh's region as binary glTF"},
    _STL: {"schema": {"type": "string", "format": "binary"}, "description": "a mesh's region as binary STL"},
}


@router.get(
    "/v1/objects/{object_id}/caging-region",
    tags=["pictures"],
    dependencies=_Auth,
    responses={200: {"content": _REGION_CONTENT, "description": "The caging region"}, **_RESPONSES},
)
async def object_caging_region(
    object_id: str,
    u: UQuery,
    request: Request,
    catalog: CatalogDep,
    settings: SettingsDep,
    resolution: ResolutionQuery = DEFAULT_RESOLUTION,
    raster: Annotated[bool, Query(description="include the per-point raster arrays")] = True,
    exact: Annotated[bool, Query(description="include the exact squeeze region (convex method)")] = True,
    tolerance: ToleranceQuery = DEFAULT_TOLERANCE,
) -> Response:
    """The caging region of the second finger for the first finger at ``u``.

    Polygons (``u=x,y``, JSON): a raster of exact per-point answers over the object's surroundings (``grid``,
    ``raster``), the squeeze- and stretch-caged cells traced into polygons with their d⁺ / d⁻ and cage
    (``squeeze``, ``stretch``), and, for the convex method, the exact squeeze region (``exact_squeeze``, arcs
    within ``arc_tolerance``).

    A mesh (``u=x,y,z``): the exact squeeze region, the union over convex cells B of B ∩ ball(u, d⁺_B), as a
    closed triangle mesh (balls within ``tolerance`` × the diagonal): ``model/gltf-binary`` (the default) or
    ``model/stl`` by ``Accept``; ``application/json`` gives ``{"u", "first_cell", "cells": [{"cell", "d_plus",
    "cage_id"}], "tolerance", "mesh": {"vertices", "faces"}}``. An empty region is a mesh without faces."""
    loaded = catalog.ready(object_id)
    analysis = loaded.analysis
    if analysis.dim == 2:
        point = _point(u)

        def compute() -> bytes:
            region = _region(analysis, point, resolution, settings.max_batch, exact)
            return dumps(region.to_dict(raster=raster))

        return Response(await run_in_threadpool(compute), media_type=_JSON)
    point = _point(u, 3)
    media_type = _region_type(request.headers.get("accept"))
    json_key = f"caging-region:{_JSON}:{point!r}:{tolerance!r}"

    def region_json() -> bytes:
        try:
            region = analysis.caging_region(point)
        except solver.InvalidConfigurationError as exc:
            raise solver_error(exc) from None
        V, F = region.to_mesh(tolerance=tolerance * analysis.mesh.scale)
        cells = [
            {"cell": c, "d_plus": d, "cage_id": i}
            for c, d, i in zip(region.cells.tolist(), region.d_plus.tolist(), region.cage_id.tolist(), strict=True)
        ]
        doc = {
            "u": list(point), "first_cell": region.first_cell, "cells": cells, "tolerance": tolerance,
            "mesh": {"vertices": V, "faces": F},
        }  # fmt: skip
        return dumps(doc)

    def mesh_file() -> bytes:
        # the region is computed once per point and tolerance (its JSON kept); the files are encoded from it
        mesh = orjson.loads(_remember(loaded, json_key, region_json))["mesh"]
        V = np.asarray(mesh["vertices"], dtype=np.float64).reshape(-1, 3)
        F = np.asarray(mesh["faces"], dtype=np.int64).reshape(-1, 3)
        return solver.mesh_file(V, F, "stl" if media_type == _STL else "glb")

    if media_type == _JSON:
        data = await run_in_threadpool(_remember, loaded, json_key, region_json)
    else:
        key = f"caging-region:{media_type}:{point!r}:{tolerance!r}"
        data = await run_in_threadpool(_remember, loaded, key, mesh_file)
    return Response(data, media_type=media_type)


@router.get(
    "/v1/objects/{object_id}/scene.glb",
    tags=["pictures"],
    dependencies=_Auth,
    response_class=Response,
    responses={
        200: {"content": {_GLB: {"schema": {"type": "string", "format": "binary"}}}, "description": "glTF binary"},
        **_RESPONSES,
    },
)
async def object_scene(
    object_id: str,
    catalog: CatalogDep,
    top: Annotated[int, Query(ge=0, le=MAX_SCENE_TOP, description="draw the grasps of this many strongest cages")] = 10,
    u: U3Query = None,
    tolerance: ToleranceQuery = DEFAULT_TOLERANCE,
) -> Response:
    """A glTF 2.0 scene (GLB) of a ready mesh: the mesh (node ``object``), each of the ``top`` strongest
    maximal cages' grasp as a segment and two points (nodes ``cage {id} grasp`` / ``cage {id} fingers``, their
    ``extras`` holding ``cage_id``, ``d_plus``, ``margin``, ``separation``, ``u``, ``v``) and, with ``u``, the
    caging region of the second finger for the first at ``u`` as a translucent mesh (node ``caging region``)."""
    loaded = catalog.ready(object_id)
    analysis = loaded.analysis
    if analysis.dim == 2:
        raise _unsupported("scene.glb draws meshes: the picture of polygons is their render.svg")
    point = _point(u, 3) if u is not None else None
    key = f"scene.glb:{top}:{point!r}:{tolerance!r}"

    def scene() -> bytes:
        try:
            return solver.render_gltf(analysis, top=top, u=point, tolerance=tolerance * analysis.mesh.scale)
        except solver.InvalidConfigurationError as exc:
            raise solver_error(exc) from None

    return Response(await run_in_threadpool(_remember, loaded, key, scene), media_type=_GLB)


# --- the viewer ----------------------------------------------------------------------------------------


@router.get("/", include_in_schema=False)
async def viewer() -> FileResponse:
    """The viewer page."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


@router.get("/mesh.html", include_in_schema=False)
async def mesh_viewer() -> FileResponse:
    """The 3D viewer page."""
    return FileResponse(STATIC_DIR / "mesh.html", media_type="text/html")


@router.get("/static/{name}", include_in_schema=False)
async def static_file(name: str) -> FileResponse:
    """The viewer's files: only those in ``service/static`` with a known type, by name."""
    path = STATIC_DIR / name
    kind = _STATIC_TYPES.get(path.suffix)
    if kind is None or "/" in name or name.startswith(".") or not path.is_file():
        raise ApiError(404, "not_found", f"no file {name!r}")
    return FileResponse(path, media_type=kind)


@router.get("/static/vendor/{path:path}", include_in_schema=False)
async def vendor_file(path: str) -> FileResponse:
    """Vendored libraries (three.js): files below ``service/static/vendor`` with a known type, nothing outside."""
    target = (VENDOR_DIR / path).resolve()
    kind = _STATIC_TYPES.get(target.suffix)
    if kind is None or not target.is_relative_to(VENDOR_DIR) or not target.is_file():
        raise ApiError(404, "not_found", f"no file {path!r}")
    return FileResponse(target, media_type=kind, headers={"Cache-Control": "public, max-age=86400"})
