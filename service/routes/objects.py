"""``/v1/objects``: upload an object, follow its job, read its cages, query configurations, delete it."""

from __future__ import annotations

from typing import Annotated, Any, Literal
from urllib.parse import urlencode

from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from service.catalog import DEFAULT_PAGE, GEO_TYPES, MESH_TYPES, CageQuery, Catalog
from service.columnar import ARROW_STREAM
from service.deps import JSON, CatalogDep, SettingsDep, read_body, require_api_key
from service.errors import ApiError, validation_error
from service.schemas import (
    ErrorOut,
    MaximalCages,
    MeshIn,
    MeshQueryIn,
    MinimalCages,
    MultiQueryIn,
    MultiQueryOut,
    ObjectAccepted,
    ObjectIn,
    ObjectStatus,
    PathsIn,
    PathsOut,
    PlanIn,
    PlanOut,
    QueryIn,
    QueryOut,
)
from service.serialize import NDJSON
from service.store import ObjectRecord

_AUTH: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorOut, "description": "Missing or invalid X-API-Key"},
    422: {"model": ErrorOut, "description": "Invalid input (what, and where, is in the body)"},
}
router = APIRouter(
    prefix="/v1/objects",
    tags=["objects"],
    dependencies=[Depends(require_api_key)],
    strict_content_type=False,
    responses=_AUTH,
)
# The query route alone, included first (routes are matched in order): it checks the key itself.
hot_router = APIRouter(prefix="/v1/objects", tags=["objects"])
# Calls about several objects at once.
fleet_router = APIRouter(
    prefix="/v1", tags=["objects"], dependencies=[Depends(require_api_key)], strict_content_type=False,
    responses=_AUTH,
)  # fmt: skip

_JSON = JSON
_Responses = dict[int | str, dict[str, Any]]
_ERR: dict[str, Any] = {"model": ErrorOut}
_NOT_FOUND: _Responses = {404: {**_ERR, "description": "Unknown object id"}}
_NOT_READY: _Responses = {409: {**_ERR, "description": "The object is not ready (its status is in the body)"}}
_BAD_BODY: _Responses = {
    408: {**_ERR, "description": "The body did not arrive in time (the connection is closed)"},
    413: {**_ERR, "description": "The body is over the size limit (the limit is named)"},
    415: {**_ERR, "description": "The body's Content-Type is not accepted (the types accepted are named)"},
    422: {**_ERR, "description": "Invalid input, or over a limit (what, and where, is named in the body)"},
}
_UNAVAILABLE: _Responses = {
    503: {**_ERR, "description": "The store or the queue is unavailable (named in the body); see Retry-After"}
}
# Bodies this large are validated off the event loop.
_INLINE_BODY_BYTES = 64 * 1024


_ON_COLLISION = ("report", "reject")


def _flat_schema(model: type[Any]) -> dict[str, Any]:
    """A model's JSON schema with its ``$defs`` inlined (the spec declares the bodies routes read themselves)."""
    schema = model.model_json_schema()
    defs = schema.pop("$defs", {})

    def inline(node: Any) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref", "")
            if ref.startswith("#/$defs/"):
                return inline(defs[ref.removeprefix("#/$defs/")])
            return {k: inline(v) for k, v in node.items()}
        if isinstance(node, list):
            return [inline(v) for v in node]
        return node

    return dict(inline(schema))


def _body_openapi(*models: type[Any], files: tuple[str, ...] = ()) -> dict[str, Any]:
    """The spec of a JSON body that a route reads and validates itself (one of ``models``), and of the binary
    file types it also takes."""
    schemas = [_flat_schema(m) for m in models]
    content: dict[str, Any] = {_JSON: {"schema": schemas[0] if len(schemas) == 1 else {"oneOf": schemas}}}
    for media_type in files:
        content[media_type] = {"schema": {"type": "string", "format": "binary"}}
    return {"required": True, "content": content}


def _upload_openapi() -> dict[str, Any]:
    """The upload's body: JSON, GeoJSON, WKT or a mesh file."""
    body = _body_openapi(ObjectIn, MeshIn, files=tuple(MESH_TYPES))
    geojson = "a Polygon, MultiPolygon, Feature or FeatureCollection of those (RFC 7946); each polygon's first ring "
    geojson += "is its exterior, the others its holes; the radius from a finger_radius property or parameter"
    wkt = "POLYGON or MULTIPOLYGON (x y coordinates); the radius from the finger_radius parameter"
    for media_type, fmt in GEO_TYPES.items():
        if fmt == "geojson":
            schema = {"type": "object", "required": ["type"], "description": geojson}
        else:
            schema = {"type": "string", "description": wkt, "example": "POLYGON ((0 0, 3 0, 3 1, 0 1, 0 0))"}
        body["content"][media_type] = {"schema": schema}
    return {"requestBody": body}


def _query_openapi() -> dict[str, Any]:
    """The query route reads its request itself (the hot path: no dependency or parameter machinery per
    request), so its parameters, security and body are declared here for the spec."""
    on_collision = "report: in_collision=true with null d values; reject: 422 listing the indices"
    binary = {"schema": {"type": "string", "format": "binary"}}
    body = _body_openapi(QueryIn, MeshQueryIn)
    body["content"][ARROW_STREAM] = binary
    return {
        "parameters": [
            {"in": "path", "name": "object_id", "required": True, "schema": {"type": "string", "title": "Object Id"}},
            {
                "in": "query",
                "name": "on_collision",
                "required": False,
                "description": on_collision,
                "schema": {"type": "string", "enum": list(_ON_COLLISION), "default": "report"},
            },
        ],
        "security": [{"APIKeyHeader": []}],
        "requestBody": body,
        "responses": {"200": {"content": {ARROW_STREAM: binary}}},
    }


def _location(object_id: str) -> str:
    return f"/v1/objects/{object_id}"


def _status(record: ObjectRecord) -> ObjectStatus:
    return ObjectStatus.model_validate(
        {
            "object_id": record.object_id,
            "status": record.state,
            "progress": record.progress,
            "stage": record.stage,
            "kind": record.kind,
            "n_vertices": record.n_vertices,
            "n_polygons": record.n_polygons if record.kind == "polygons" else None,
            "n_holes": record.n_holes if record.kind == "polygons" else None,
            "n_faces": record.n_faces if record.kind == "mesh" else None,
            "n_bodies": record.n_bodies if record.kind == "mesh" else None,
            "finger_radius": record.finger_radius,
            "attempts": record.attempts,
            "error": record.error,
            "counts": record.counts or {},
            "timings": record.timings or {},
        }
    )


#: The types of the columnar routes' bodies and answers (JSON first: the default).
_COLUMNAR = (JSON, ARROW_STREAM)
_NOT_ACCEPTABLE: _Responses = {
    406: {**_ERR, "description": "The Accept header names no type this route answers (the types are named)"}
}


def _answer_type(accept: str | None, default: str) -> str:
    """The answer type of a columnar route for an ``Accept`` header: the acceptable type of highest q (JSON or
    Arrow; ``*/*`` and ``application/*`` are ``default``, the request body's type); a 406 when none is."""
    if not accept:
        return default
    best, best_q = None, 0.0
    for item in accept.split(","):
        media_type, *params = (x.strip() for x in item.split(";"))
        media_type = media_type.lower()
        q = 1.0
        for param in params:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        chosen = default if media_type in ("*/*", "application/*") else media_type
        if chosen in _COLUMNAR and q > best_q:
            best, best_q = chosen, q
    if best is None:
        raise ApiError(
            406,
            "not_acceptable",
            f"Accept {accept!r}: this route answers {' or '.join(_COLUMNAR)}",
            accept=accept,
            available=list(_COLUMNAR),
        )
    return best


def _columnar_openapi(model: type[Any], answer: type[Any]) -> dict[str, Any]:
    """The spec of a route that takes and answers JSON or an Arrow IPC stream (docs/service.md: the schemas)."""
    binary = {"schema": {"type": "string", "format": "binary"}}
    return {
        "requestBody": {
            "required": True,
            "content": {_JSON: {"schema": _flat_schema(model)}, ARROW_STREAM: binary},
        },
        "responses": {
            "200": {
                "description": "The answers: JSON, or an Arrow IPC stream (by Accept; default the body's type)",
                "content": {_JSON: {"schema": _flat_schema(answer)}, ARROW_STREAM: binary},
            }
        },
    }


@hot_router.post(
    "/{object_id}/queries",
    response_model=QueryOut,
    responses={**_AUTH, **_NOT_FOUND, **_NOT_READY, **_BAD_BODY, **_NOT_ACCEPTABLE, **_UNAVAILABLE},
    openapi_extra=_query_openapi(),
)
async def query_object(request: Request) -> Response:
    """d+ / d- and cage membership for a batch of configurations ``[[ux, uy], [vx, vy]]`` (a mesh:
    ``[[ux, uy, uz], [vx, vy, vz]]``; points of the other dimension are a 422 naming them), in request order.
    For a mesh, stretch is not computed: ``d_minus`` and ``minimal_cage_id`` are null, ``stretch_caged`` false.

    The body and the answer are JSON or Arrow IPC streams (``Content-Type``, ``Accept``; docs/service.md gives
    the columns): a column ``configurations`` in, the answer's fields as columns out (NaN and -1 for null)."""
    await require_api_key(request, request.headers.get("x-api-key"))
    on_collision = request.query_params.get("on_collision", "report")
    if on_collision not in _ON_COLLISION:
        raise validation_error(
            [{"loc": ["query", "on_collision"], "msg": "Input should be 'report' or 'reject'", "type": "enum"}]
        )
    catalog: Catalog = request.app.state.catalog
    object_id = request.path_params["object_id"]
    media_type, body = await read_body(request, _COLUMNAR)
    answer = _answer_type(request.headers.get("accept"), ARROW_STREAM if media_type == ARROW_STREAM else _JSON)
    reject = on_collision == "reject"
    if len(body) <= _INLINE_BODY_BYTES:
        result = catalog.query(object_id, body, reject, media_type, answer)
    else:
        result = await run_in_threadpool(catalog.query, object_id, body, reject, media_type, answer)
    return Response(result, media_type=answer)


@router.post(
    "/{object_id}/paths",
    response_model=PathsOut,
    responses={**_NOT_FOUND, **_NOT_READY, **_BAD_BODY, **_NOT_ACCEPTABLE, **_UNAVAILABLE},
    openapi_extra=_columnar_openapi(PathsIn, PathsOut),
)
async def check_paths(object_id: str, request: Request, catalog: CatalogDep) -> Response:
    """Exact caging verdicts along paths of waypoints ``[[ux, uy], [vx, vy]]`` (both fingers move linearly
    between consecutive waypoints): ``collision_free`` and, per problem, ``caged_throughout`` in the start's
    cage, the ``first_violation`` (segment, t, u, v, reason) and the least margin (``min_margin``,
    ``min_margin_at``); not sampled. JSON or Arrow IPC streams (docs/service.md). Polygons only: a mesh is a
    422 ``unsupported``. Limits: ``CAGING_MAX_PATHS`` paths, ``CAGING_MAX_PATH_WAYPOINTS`` waypoints."""
    media_type, body = await read_body(request, _COLUMNAR)
    answer = _answer_type(request.headers.get("accept"), ARROW_STREAM if media_type == ARROW_STREAM else _JSON)
    result = await run_in_threadpool(catalog.check_paths, object_id, body, media_type, answer)
    return Response(result, media_type=answer)


@router.post(
    "/{object_id}/plans",
    response_model=PlanOut,
    responses={**_NOT_FOUND, **_NOT_READY, **_BAD_BODY, **_UNAVAILABLE},
    openapi_extra={"requestBody": _body_openapi(PlanIn)},
)
async def plan_path(object_id: str, request: Request, catalog: CatalogDep) -> Response:
    """A caged motion from ``start`` to ``goal`` in ``problem``'s cage (``squeeze``: maximal cages,
    ``stretch``: minimal), the largest margin first, checked exactly before it is returned; or why there is
    none (``reason``: start or goal in collision or not caged, different cages, ...). Polygons only."""
    _, body = await read_body(request)
    return Response(await run_in_threadpool(catalog.plan, object_id, body), media_type=_JSON)


@fleet_router.post(
    "/queries",
    response_model=MultiQueryOut,
    responses={**_BAD_BODY, **_UNAVAILABLE},
    openapi_extra={"requestBody": _body_openapi(MultiQueryIn)},
)
async def query_objects(request: Request, catalog: CatalogDep) -> Response:
    """Queries of several objects in one request (a coordinator tracking many): ``{"objects": [{"object_id",
    "configurations"}, ...]}`` answered per object in request order, each with its ``results`` or its
    ``error`` (not found, not ready, invalid: what a single query would answer), which does not fail the
    others. ``CAGING_MAX_OBJECTS`` objects, ``CAGING_MAX_BATCH`` configurations in all."""
    _, body = await read_body(request)
    if len(body) <= _INLINE_BODY_BYTES:
        result = catalog.query_objects(body)
    else:
        result = await run_in_threadpool(catalog.query_objects, body)
    return Response(result, media_type=_JSON)


@router.post(
    "",
    status_code=202,
    response_model=ObjectAccepted,
    responses={
        200: {"model": ObjectAccepted, "description": "Already computed: status is ready"},
        202: {"description": "Accepted: queued or running; Location names the object"},
        **_BAD_BODY,
        **_UNAVAILABLE,
    },
    openapi_extra=_upload_openapi(),
)
async def create_object(
    request: Request,
    response: Response,
    catalog: CatalogDep,
    settings: SettingsDep,
    finger_radius: Annotated[
        float | None,
        Query(
            ge=0.0,
            allow_inf_nan=False,
            description="The finger radius of a GeoJSON, WKT or JSON polygon upload; a radius the body states "
            "(GeoJSON's finger_radius property, JSON's finger_radius) must be equal. Default: the body's, else 0",
        ),
    ] = None,
) -> ObjectAccepted:
    """Upload an object; its id is the hash of its canonical geometry, radius and the solver's format version.

    JSON: polygons ``{"polygons", "finger_radius"}`` or a mesh ``{"mesh": {"vertices", "faces"},
    "finger_radius"}``; or a mesh file (``model/stl``, ``model/obj``, ``model/x-ply``, ``model/gltf-binary``,
    ``model/gltf+json`` with embedded buffers): the same mesh in any form has the same id. Polygons also as
    GeoJSON (``application/geo+json``) or WKT (``text/wkt``, alias ``application/wkt``), with the radius
    in ``finger_radius``: the same object has the id of its JSON form. A body larger than
    any valid object can be (``object_body_limit``, ``mesh_body_limit`` for files) is refused before it is
    parsed; invalid meshes are a 422 naming the face, edge or vertex."""
    header = (request.headers.get("content-type") or _JSON).split(";", 1)[0].strip().lower()
    limit = settings.mesh_body_limit if header in MESH_TYPES else settings.object_body_limit
    media_type, body = await read_body(request, accepted=(_JSON, *GEO_TYPES, *MESH_TYPES), max_bytes=limit)
    # Parsing, validating and hashing a large object takes a while: never on the event loop.
    record = await run_in_threadpool(catalog.submit_upload, media_type, body, finger_radius)
    response.headers["Location"] = _location(record.object_id)
    if record.state == "ready":
        response.status_code = 200
    return ObjectAccepted(object_id=record.object_id, status=record.state)  # type: ignore[arg-type]


@router.get("/{object_id}", response_model=ObjectStatus, responses={**_NOT_FOUND, **_UNAVAILABLE})
async def get_object(object_id: str, response: Response, catalog: CatalogDep, settings: SettingsDep) -> ObjectStatus:
    """The object's job: status, progress, sizes, error, cage counts and timings; Retry-After while not ready.

    A queued job waiting for a worker service that is still compiling the solver's kernels says so in its
    stage."""
    record = catalog.status(object_id)
    if record.state in ("queued", "running"):
        response.headers["Retry-After"] = str(settings.retry_after)
    return _status(record)


@router.delete("/{object_id}", status_code=204, response_class=Response, responses=_NOT_FOUND)
def delete_object(object_id: str, catalog: CatalogDep) -> Response:
    """Forget the object: its record, geometry and artifact (a running job is cancelled)."""
    catalog.delete(object_id)
    return Response(status_code=204)


_EXPORTS = (ARROW_STREAM, NDJSON)
_CAGE_ITEM = {"maximal": "MaximalCage", "minimal": "MinimalCage"}


def _export_type(accept: str | None) -> str | None:
    """The export media type an ``Accept`` header asks for (Arrow first, then NDJSON), or None for a page."""
    if not accept:
        return None
    asked = {part.split(";")[0].strip().lower() for part in accept.split(",")}
    return next((t for t in _EXPORTS if t in asked), None)


LimitQuery = Annotated[
    int | None,
    Query(ge=1, description=f"cages per page (default {DEFAULT_PAGE}, at most CAGING_MAX_PAGE); an export: at most"),
]
CursorQuery = Annotated[str | None, Query(description="continue after the page that gave this `next_cursor`")]
OffsetQuery = Annotated[int | None, Query(ge=0, description="start at this position of the list (not with cursor)")]
MinMarginQuery = Annotated[
    float | None, Query(allow_inf_nan=False, description="only cages whose margin is at least this (object units)")
]
PiecesQuery = Annotated[bool, Query(description="include each cage's pieces")]


def _cages_route(kind: Literal["maximal", "minimal"], model: type) -> None:
    async def read_cages(
        object_id: str,
        request: Request,
        catalog: CatalogDep,
        limit: LimitQuery = None,
        cursor: CursorQuery = None,
        offset: OffsetQuery = None,
        min_margin: MinMarginQuery = None,
        pieces: PiecesQuery = True,
    ) -> Response:
        q = CageQuery(limit=limit, cursor=cursor, offset=offset, min_margin=min_margin, pieces=pieces)
        export = _export_type(request.headers.get("accept"))
        if export is not None:
            # validate and select before the first byte is sent (errors are then still a 4xx)
            chunks = await run_in_threadpool(catalog.cage_export, object_id, kind, q, export)
            return StreamingResponse(chunks, media_type=export)

        def link(next_cursor: str) -> str:
            params = {"limit": limit, "cursor": next_cursor, "min_margin": min_margin}
            query = {k: v for k, v in params.items() if v is not None}
            if not pieces:
                query["pieces"] = "false"
            return f"{request.url.path}?{urlencode(query)}"

        body, url = await run_in_threadpool(catalog.cage_page, object_id, kind, q, link)
        headers = {"Link": f'<{url}>; rel="next"'} if url else None
        return Response(body, media_type=_JSON, headers=headers)

    critical = "d_plus" if kind == "maximal" else "d_minus"
    read_cages.__doc__ = (
        f"The {kind} cages of a ready object, strongest first (by margin): cage id (its rank), {critical}, "
        "margin, the grasp (u, v, separation) and its pieces. A page (JSON) carries `total`, `has_more`, "
        "`next_cursor` and `next` (also a `Link` header); `Accept: application/x-ndjson` or "
        f"`{ARROW_STREAM}` streams every matching cage instead (docs/service.md gives the Arrow schema)."
    )
    item = {"$ref": f"#/components/schemas/{_CAGE_ITEM[kind]}"}
    router.add_api_route(
        f"/{{object_id}}/{kind}-cages",
        read_cages,
        methods=["GET"],
        response_model=model,
        responses={
            200: {
                "description": "A page of cages (JSON), or every matching cage (NDJSON or an Arrow IPC stream)",
                "content": {
                    NDJSON: {"schema": item},
                    ARROW_STREAM: {"schema": {"type": "string", "format": "binary"}},
                },
            },
            **_NOT_FOUND,
            **_NOT_READY,
        },
        name=f"{kind}_cages",
    )


_cages_route("maximal", MaximalCages)
_cages_route("minimal", MinimalCages)
