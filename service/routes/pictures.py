"""Pictures: ``GET /v1/objects/{id}/render.svg``, ``GET /v1/objects/{id}/caging-region``, and the viewer at ``/``.

The two API routes read a ready object's analysis from the catalog and call the solver's ``render`` and
``region`` modules; the viewer is the static page in ``service/static`` (no build step), which talks to the
API like any other client.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

import solver
from service.deps import CatalogDep, SettingsDep, require_api_key
from service.errors import ApiError, solver_error
from service.schemas import ErrorOut
from service.serialize import dumps
from solver.region import DEFAULT_RESOLUTION, MAX_RESOLUTION, caging_region
from solver.render import render_svg

__all__ = ["router", "STATIC_DIR"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
_STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".json": "application/json"}
_SVG = "image/svg+xml"
_DEFAULT_SVG = "render.svg"  # the key of the default picture in the loaded object's cache

router = APIRouter()

_ERR: dict[str, Any] = {"model": ErrorOut}
_RESPONSES: dict[int | str, dict[str, Any]] = {
    401: {**_ERR, "description": "Missing or invalid X-API-Key"},
    404: {**_ERR, "description": "Unknown object id"},
    409: {**_ERR, "description": "The object is not ready (its status is in the body)"},
    422: {**_ERR, "description": "Invalid parameters: u inside the object, bad u, or a raster over the limit"},
}
_Auth = [Depends(require_api_key)]

UQuery = Annotated[
    str,
    Query(
        description="the first finger, as `x,y`",
        pattern=r"^\s*[-+0-9.eE]+\s*,\s*[-+0-9.eE]+\s*$",
        examples=["0.9,0.5"],
    ),
]
ResolutionQuery = Annotated[
    int,
    Query(ge=2, le=MAX_RESOLUTION, description="raster cells along the longer side (resolution² ≤ max_batch)"),
]


def _point(text: str) -> tuple[float, float]:
    """``"x,y"`` as a finite point; a 422 naming ``u`` otherwise."""
    try:
        x, y = (float(t) for t in text.split(","))
    except ValueError:
        x = y = math.nan
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ApiError(422, "invalid_configuration", f"u must be two finite numbers x,y, got {text!r}", index=None)
    return x, y


def _region(analysis: Any, u: tuple[float, float], resolution: int, max_points: int, exact: bool) -> Any:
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
    labels: Annotated[bool, Query(description="label each grasp with its d⁺ / d⁻")] = True,
    width: Annotated[int, Query(ge=100, le=4000, description="pixels across the plot's longer side")] = 720,
    u: Annotated[str | None, Query(description="also draw the caging region of finger 1 at `x,y`")] = None,
    resolution: ResolutionQuery = DEFAULT_RESOLUTION,
) -> Response:
    """An SVG picture of a ready object: its polygons, each maximal cage as its squeeze grasp labelled with
    d⁺, each minimal cage as its stretch grasp labelled with d⁻, and optionally the caging region of the
    second finger for a first finger at ``u``. Elements carry ids, classes and data- attributes."""
    loaded = catalog.ready(object_id)
    default = maximal and minimal and labels and width == 720 and u is None
    if default and _DEFAULT_SVG in loaded.rendered:
        return Response(loaded.rendered[_DEFAULT_SVG], media_type=_SVG)

    def draw() -> bytes:
        region = None
        if u is not None:
            region = _region(loaded.analysis, _point(u), resolution, settings.max_batch, exact=True)
        svg = render_svg(
            loaded.analysis, region=region, maximal=maximal, minimal=minimal, labels=labels, width=width,
            title=f"object {object_id}",
        )  # fmt: skip
        return svg.encode()

    data = await run_in_threadpool(draw)
    if default:
        loaded.rendered[_DEFAULT_SVG] = data
    return Response(data, media_type=_SVG)


@router.get("/v1/objects/{object_id}/caging-region", tags=["pictures"], dependencies=_Auth, responses=_RESPONSES)
async def object_caging_region(
    object_id: str,
    u: UQuery,
    catalog: CatalogDep,
    settings: SettingsDep,
    resolution: ResolutionQuery = DEFAULT_RESOLUTION,
    raster: Annotated[bool, Query(description="include the per-point raster arrays")] = True,
    exact: Annotated[bool, Query(description="include the exact squeeze region (convex method)")] = True,
) -> Response:
    """The caging region of the second finger for the first finger at ``u``: a raster of exact per-point
    answers over the object's surroundings (``grid``, ``raster``), the squeeze- and stretch-caged cells
    traced into polygons with their d⁺ / d⁻ and cage (``squeeze``, ``stretch``), and, for the convex
    method, the exact squeeze region (``exact_squeeze``, arcs within ``arc_tolerance``)."""
    point = _point(u)
    loaded = catalog.ready(object_id)

    def compute() -> bytes:
        region = _region(loaded.analysis, point, resolution, settings.max_batch, exact)
        return dumps(region.to_dict(raster=raster))

    return Response(await run_in_threadpool(compute), media_type="application/json")


# --- the viewer ----------------------------------------------------------------------------------------


@router.get("/", include_in_schema=False)
async def viewer() -> FileResponse:
    """The viewer page."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


@router.get("/static/{name}", include_in_schema=False)
async def static_file(name: str) -> FileResponse:
    """The viewer's files: only those in ``service/static`` with a known type, by name."""
    path = STATIC_DIR / name
    kind = _STATIC_TYPES.get(path.suffix)
    if kind is None or "/" in name or name.startswith(".") or not path.is_file():
        raise ApiError(404, "not_found", f"no file {name!r}")
    return FileResponse(path, media_type=kind)
