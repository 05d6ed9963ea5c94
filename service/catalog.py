"""The service layer behind the routes: submit objects, report their jobs, answer cages and queries.

Content addressing: an object's id is the SHA-256 of its canonical geometry (``CagingObject.
canonical_polygons()``: CCW, each polygon from its least vertex, polygons sorted; coordinates hashed as exact
float64 bytes; then its holes, only if it has some), its finger radius and ``solver.FORMAT_VERSION``. The
same object uploaded twice — concurrently or not — has one record, so it is computed once. A mesh's id is the
SHA-256 of its canonical form (``Mesh.canonical_bytes()``: vertices sorted, faces re-indexed, rotated and
sorted; exact float64 bytes; the finger radius) and ``solver.MESH_FORMAT_VERSION``: the same mesh in any file
format has the same id.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import hashlib
import json
import re
import struct
import time
from collections.abc import Callable, Iterator
from typing import Any, Literal

import numpy as np
import orjson
from pydantic import ValidationError

import solver
from service.cache import Loaded
from service.columnar import ARROW_STREAM, Ragged, read_stream, to_stream
from service.errors import ApiError, Unavailable, solver_error, validation_error
from service.jobs import JobQueue
from service.records import ObjectRecord
from service.schemas import MeshIn, ObjectIn, PlanIn
from service.serialize import (
    NDJSON,
    cage_rows,
    cages_arrow,
    cages_ndjson,
    check_batch_size,
    check_path_arrays,
    dumps,
    parse_configurations,
    parse_object_queries,
    parse_paths,
    path_columns,
    paths_json,
    query_columns,
    query_json,
    query_rows,
)
from service.settings import Settings
from service.store import Store

__all__ = [
    "object_id",
    "mesh_object_id",
    "Catalog",
    "CageQuery",
    "encode_cursor",
    "decode_cursor",
    "DEFAULT_PAGE",
    "MESH_TYPES",
    "GEO_TYPES",
]

JSON = "application/json"
_OBJECT_ID = re.compile(r"[0-9a-f]{64}")
DEFAULT_PAGE = 100
_CURSOR = b"after:"
CageKind = Literal["maximal", "minimal"]
#: Mesh file uploads: media type -> the solver's file type.
MESH_TYPES = {
    "model/stl": "stl",
    "model/obj": "obj",
    "model/gltf-binary": "glb",
    "model/gltf+json": "gltf",
    "model/x-ply": "ply",
}
#: Polygon uploads in other formats (``solver.formats``): media type -> format. WKT has no registered media
#: type: ``text/wkt`` is ours, ``application/wkt`` is accepted as its alias.
GEO_TYPES = {"application/geo+json": "geojson", "text/wkt": "wkt", "application/wkt": "wkt"}
_NO_3D = "this service is installed without the [3d] extra (pip install 'two-finger-caging[3d]'), so it takes no meshes"


def encode_cursor(cage_id: int) -> str:
    """The opaque cursor of the page that starts after cage ``cage_id`` (ids are ranks: the order is stable)."""
    return base64.urlsafe_b64encode(_CURSOR + str(int(cage_id)).encode()).rstrip(b"=").decode()


def decode_cursor(cursor: str) -> int:
    """The cage id a cursor of :func:`encode_cursor` continues after; a 422 naming ``cursor`` otherwise."""
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4))
        if raw.startswith(_CURSOR) and raw[len(_CURSOR) :].isdigit():
            return int(raw[len(_CURSOR) :])
    except (binascii.Error, ValueError):
        pass
    raise validation_error(
        [{"loc": ["query", "cursor"], "msg": "not a cursor of this list (use next_cursor)", "type": "value_error"}]
    )


@dataclasses.dataclass(frozen=True)
class CageQuery:
    """Which cages of a list to answer: a filter (``min_margin``), a start (``cursor`` or ``offset``), at most
    ``limit`` of them (None: the default page, or everything for an export), and whether with pieces."""

    limit: int | None = None
    cursor: str | None = None
    offset: int | None = None
    min_margin: float | None = None
    pieces: bool = True


def object_id(
    canonical: list[list[list[float]]],
    finger_radius: float,
    format_version: int,
    holes: list[list[list[list[float]]]] | None = None,
) -> str:
    """SHA-256 hex of the canonical polygons' float64 bytes, the radius and the solver's format version; then,
    only for an object with holes, the canonical holes (``CagingObject.canonical_holes()``), so an object without
    holes hashes as it always has."""
    h = hashlib.sha256(b"two-finger-caging/object/v1\0")
    h.update(struct.pack("<qdq", int(format_version), float(finger_radius) + 0.0, len(canonical)))
    for polygon in canonical:
        _hash_ring(h, polygon)
    if holes and any(holes):
        h.update(b"holes\0")
        for rings in holes:
            h.update(struct.pack("<q", len(rings)))
            for ring in rings:
                _hash_ring(h, ring)
    return h.hexdigest()


def _hash_ring(h: Any, ring: list[list[float]]) -> None:
    coords = np.ascontiguousarray(np.asarray(ring, dtype="<f8") + 0.0)  # -0.0 hashes as 0.0
    h.update(struct.pack("<q", coords.shape[0]))
    h.update(coords.tobytes())


def mesh_object_id(canonical_bytes: bytes, format_version: int) -> str:
    """SHA-256 hex of a mesh's canonical bytes (``Mesh.canonical_bytes()``) and the solver's mesh format version."""
    h = hashlib.sha256(b"two-finger-caging/mesh/v1\0")
    h.update(struct.pack("<q", int(format_version)))
    h.update(canonical_bytes)
    return h.hexdigest()


def _is_mesh_json(body: bytes) -> bool:
    """Whether a JSON upload is a mesh (``{"mesh": ...}``); anything else is read as polygons."""
    try:
        doc = orjson.loads(body)
    except orjson.JSONDecodeError:
        return False
    return isinstance(doc, dict) and "mesh" in doc and "polygons" not in doc


class Catalog:
    """Objects as the API sees them, over a ``Store`` and a ``JobQueue``."""

    def __init__(self, settings: Settings, store: Store, queue: JobQueue) -> None:
        self.settings = settings
        self.store = store
        self.queue = queue

    def submit_upload(self, media_type: str, body: bytes, finger_radius: float | None = None) -> ObjectRecord:
        """``submit`` for an upload body: JSON (polygons or a mesh), GeoJSON or WKT (a type in GEO_TYPES) or a
        mesh file (a type in MESH_TYPES). ``finger_radius`` (the query parameter) must agree with a radius the
        body states (a 422 naming both otherwise); meshes take none."""
        if finger_radius is not None and (media_type in MESH_TYPES or _is_mesh_json(body)):
            msg = "the finger_radius parameter is for polygons: a mesh states it in its JSON"
            raise validation_error([{"loc": ["query", "finger_radius"], "msg": msg, "type": "value_error"}])
        if media_type in MESH_TYPES:
            return self.submit_mesh_file(body, MESH_TYPES[media_type], media_type)
        if media_type in GEO_TYPES:
            return self.submit_geo(body, GEO_TYPES[media_type], finger_radius)
        return self.submit_json(body, finger_radius)

    def submit_geo(self, body: bytes, fmt: str, finger_radius: float | None = None) -> ObjectRecord:
        """``submit`` for a GeoJSON or WKT body (``fmt``): converted to the object document by
        ``solver.formats``, so the object has the id of its JSON form; a 422 naming the feature, polygon, ring
        and position of what is wrong."""
        from solver import formats

        convert = formats.from_geojson if fmt == "geojson" else formats.from_wkt
        try:
            doc = convert(body, finger_radius)
        except solver.InvalidObjectError as exc:
            raise solver_error(exc) from None
        try:
            parsed = ObjectIn.model_validate(doc)
        except ValidationError as exc:
            raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None
        return self.submit(parsed)

    def submit_json(self, body: bytes, finger_radius: float | None = None) -> ObjectRecord:
        """``submit`` for a JSON body (an ``ObjectIn`` or a ``MeshIn``); a 422 naming the position of what is
        invalid. ``finger_radius`` applies to polygons whose body states none, and must equal one it states."""
        model: type[ObjectIn] | type[MeshIn] = MeshIn if _is_mesh_json(body) else ObjectIn
        try:
            parsed = model.model_validate_json(body)
        except ValidationError as exc:
            raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None
        if isinstance(parsed, MeshIn):
            s = self.settings
            m = parsed.mesh
            mesh = self._mesh(
                lambda: solver.make_mesh(
                    m.vertices, m.faces, parsed.finger_radius, max_faces=s.max_faces, max_vertices=s.max_mesh_vertices
                )
            )
            return self.submit_mesh(mesh)
        if finger_radius is not None:
            from solver.formats import resolve_finger_radius

            stated = [("the body's finger_radius", parsed.finger_radius)]
            if "finger_radius" not in parsed.model_fields_set:
                stated = []
            try:
                radius = resolve_finger_radius(finger_radius, stated, "JSON")
            except solver.InvalidObjectError as exc:
                raise solver_error(exc) from None
            parsed = parsed.model_copy(update={"finger_radius": radius})
        return self.submit(parsed)

    def submit_mesh_file(self, body: bytes, file_type: str, media_type: str) -> ObjectRecord:
        """``submit_mesh`` for a mesh file (``file_type`` one of the solver's); a 422 naming the face, edge or
        vertex of what is invalid; a 415 when the service has no [3d] extra."""
        s = self.settings
        limits = {"max_faces": s.max_faces, "max_vertices": s.max_mesh_vertices}
        try:
            mesh = self._mesh(lambda: solver.load_mesh(body, file_type, **limits))
        except ApiError as exc:
            if exc.code != "missing_dependency":
                raise
            raise ApiError(
                415,
                "unsupported_media_type",
                f"Content-Type {media_type!r} is not accepted here: {_NO_3D}",
                content_type=media_type,
                accepted=["application/json", *GEO_TYPES],
                extra="3d",
            ) from None
        return self.submit_mesh(mesh)

    @staticmethod
    def _mesh(load: Callable[[], Any]) -> Any:
        """``load()``: a mesh validated, or tetrahedralised; a 422 naming what is invalid (or ``unsupported``),
        ``missing_dependency`` without the [3d] extra."""
        try:
            return load()
        except (solver.InvalidMeshError, solver.UnsupportedError) as exc:
            raise solver_error(exc) from None
        except solver.MissingDependencyError as exc:
            raise ApiError(422, "missing_dependency", f"{_NO_3D}: {exc}", extra="3d", package=exc.package) from None

    def submit_mesh(self, mesh: Any) -> ObjectRecord:
        """Register a validated mesh (a ``solver.Mesh``) like ``submit`` registers polygons. A new mesh is first
        tetrahedralised as its job will (TetGen, a fraction of a second), so that a job never fails on that:
        a mesh TetGen cannot handle is a 422 ``unsupported`` here."""
        oid = mesh_object_id(mesh.canonical_bytes(), solver.MESH_FORMAT_VERSION)

        def check() -> None:
            self._mesh(lambda: solver.check_tetrahedralization(mesh))

        fields = {
            "kind": "mesh", "n_vertices": mesh.n_vertices, "n_polygons": 0, "n_faces": mesh.n_faces,
            "n_bodies": mesh.n_bodies, "finger_radius": float(mesh.finger_radius),
        }  # fmt: skip
        return self._register(oid, fields, lambda: self.store.put_mesh(oid, mesh.canonical_dict()), check)

    def submit(self, body: ObjectIn) -> ObjectRecord:
        """Validate an object, store its geometry, and enqueue its job unless it is known already.

        A failed object uploaded again is queued again. Raises ``ApiError`` (422) for invalid geometry or
        an exceeded limit, before anything is stored or queued.
        """
        if len(body.polygons) > self.settings.max_polygons:
            n = len(body.polygons)
            raise ApiError(
                422,
                "limit_exceeded",
                f"polygons is {n}, more than the limit of {self.settings.max_polygons}",
                limit="polygons",
                value=n,
                maximum=self.settings.max_polygons,
            )
        limit = self.settings.max_vertices
        try:
            # The id and the stored geometry are the object as given (normalized); the worker grows it by
            # the radius again, so growing here only validates (merged components, closed holes, limit).
            obj = solver.make_object(body.polygons, 0.0, holes=body.holes, max_vertices=limit)
            if body.finger_radius > 0:
                solver.make_object(obj, body.finger_radius, max_vertices=limit)
        except solver.InvalidObjectError as exc:
            raise solver_error(exc) from None
        canonical = obj.canonical_polygons()
        holes = obj.canonical_holes()
        oid = object_id(canonical, body.finger_radius, solver.FORMAT_VERSION, holes)
        fields = {
            "n_vertices": sum(len(p) for p in canonical) + sum(len(r) for rs in holes for r in rs),
            "n_polygons": len(canonical),
            "n_holes": obj.n_holes,
            "finger_radius": float(body.finger_radius),
        }

        def put() -> None:
            self.store.put_geometry(oid, canonical, body.finger_radius, holes)

        return self._register(oid, fields, put)

    def _register(
        self,
        oid: str,
        fields: dict[str, Any],
        store: Callable[[], None],
        check: Callable[[], None] | None = None,
    ) -> ObjectRecord:
        """The record of ``oid``: created (``store`` the geometry, then the record, then the job) when it is
        new, queued again when it failed, else as it is. ``check`` runs first for a new or failed object."""
        index = self.store.index
        record = index.get(oid)
        if check is not None and (record is None or record.state == "failed"):
            check()
        if record is None:
            store()
            now = time.time()
            fresh = ObjectRecord(
                object_id=oid, state="queued", created_at=now, updated_at=now, enqueued_at=now, **fields
            )
            if index.create(fresh):
                self.queue.enqueue(oid)
                return fresh
            record = index.get(oid)  # a concurrent upload of the same object won the insert
            if record is None:
                raise ApiError(409, "conflict", "the object was deleted while it was being uploaded")
        if record.state == "failed":
            again = {"state": "queued", "attempts": 0, "error": None, "progress": 0.0, "enqueued_at": time.time()}
            requeued = index.update(oid, again, {"state": "failed", "updated_at": record.updated_at})
            if requeued is not None:
                self.queue.enqueue(oid)
                return requeued
        return record

    def record(self, oid: str) -> ObjectRecord:
        record = self.store.index.get(oid) if _OBJECT_ID.fullmatch(oid) else None
        if record is None:
            raise ApiError(404, "not_found", f"no object with id {oid!r}")
        return record

    def status(self, oid: str) -> ObjectRecord:
        """The record of an object, its stage saying so when it waits for workers still compiling."""
        record = self.record(oid)
        if record.state == "queued" and not record.stage:
            workers = self.queue.workers()
            if not workers.ready:
                stage = "compiling the solver's kernels" if workers.compiling else "waiting for a worker"
                record = dataclasses.replace(record, stage=stage)
        return record

    def ready(self, oid: str) -> Loaded:
        """The loaded analysis of a ready object; 404 when unknown, 409 (with its status) when not ready.

        A cached analysis is served without a look at its record for ``cache_revalidate`` seconds (a delete
        in this process evicts it at once; one through another replica is seen within that time).
        """
        entry = self.store.cached(oid)
        now = time.monotonic()
        if entry is not None and now - entry.checked_at < self.settings.cache_revalidate:
            return entry
        record = self.record(oid)
        if record.state != "ready":
            raise ApiError(
                409,
                "not_ready",
                f"object {oid} is {record.state}" + (f": {record.error}" if record.error else ""),
                status=record.state,
                headers={"Retry-After": str(self.settings.retry_after)} if record.state != "failed" else None,
            )
        if entry is None:
            try:
                entry = self.store.load(oid)
            except FileNotFoundError:
                raise ApiError(404, "not_found", f"the artifact of object {oid} is gone") from None
        entry.checked_at = now
        return entry

    def _cages(self, oid: str, kind: CageKind, q: CageQuery) -> tuple[Any, int]:
        """The matching cages of a ready object (a table view, strongest first) and where the answer starts."""
        if q.cursor is not None and q.offset is not None:
            raise validation_error(
                [{"loc": ["query", "cursor"], "msg": "give either cursor or offset, not both", "type": "value_error"}]
            )
        analysis = self.ready(oid).analysis
        try:
            table = (analysis.maximal_cages if kind == "maximal" else analysis.minimal_cages).filter(q.min_margin)
        except solver.UnsupportedError as exc:  # a mesh's minimal cages are not computed
            raise solver_error(exc) from None
        if q.cursor is not None:
            start = int(np.searchsorted(table.cage_id, decode_cursor(q.cursor), side="right"))
        else:
            start = min(int(q.offset or 0), len(table))
        return table, start

    def cage_page(self, oid: str, kind: CageKind, q: CageQuery, link: Callable[[str], str]) -> tuple[bytes, str | None]:
        """A page of the cage list, ``{"cages": [...], "total", "has_more", "next_cursor", "next"}`` as JSON, and
        the next page's URL (None on the last page); ``link(cursor)`` makes that URL.

        ``total`` counts every cage matching ``min_margin``; pages of ``limit`` (default 100 or ``max_page`` if
        smaller; at most the ``max_page`` setting: a 422 naming the limit above it) follow by ``next_cursor``.
        """
        limit = min(DEFAULT_PAGE, self.settings.max_page) if q.limit is None else q.limit
        if limit > self.settings.max_page:
            raise ApiError(
                422,
                "limit_exceeded",
                f"limit is {limit}, more than the page limit of {self.settings.max_page}",
                limit="page_size",
                value=limit,
                maximum=self.settings.max_page,
            )
        table, start = self._cages(oid, kind, q)
        page = table[start : start + limit]
        has_more = start + len(page) < len(table)
        cursor = encode_cursor(int(page.cage_id[-1])) if has_more and len(page) else None
        url = link(cursor) if cursor is not None else None
        tail = dumps({"total": len(table), "has_more": has_more, "next_cursor": cursor, "next": url})
        return b'{"cages":[' + cage_rows(page, pieces=q.pieces)[:-1] + b"]," + tail[1:], url

    def cage_export(self, oid: str, kind: CageKind, q: CageQuery, media_type: str) -> Iterator[bytes]:
        """Every matching cage (from the cursor or offset, at most ``limit`` when given) as NDJSON or an Arrow
        IPC stream, chunk by chunk: the work is done as the answer is sent and memory stays bounded."""
        table, start = self._cages(oid, kind, q)
        table = table[start : None if q.limit is None else start + q.limit]
        if media_type == NDJSON:
            return cages_ndjson(table, pieces=q.pieces)
        return cages_arrow(table, pieces=q.pieces, metadata={"object_id": oid})

    def query(
        self, oid: str, body: bytes, reject_collisions: bool = False, media_type: str = JSON, answer: str = JSON
    ) -> bytes:
        """``{"results": [...]}`` for a ``QueryIn`` body (``MeshQueryIn`` for a mesh: points of three
        coordinates), in request order; or, with ``media_type`` / ``answer`` the Arrow stream type, the
        columnar forms of both (docs/service.md).

        Configurations in collision get null d values; with ``reject_collisions`` they are a 422 that lists
        their indices instead.
        """
        loaded = self.ready(oid)
        dim = loaded.analysis.dim
        if media_type == ARROW_STREAM:
            configs = _arrow_array(body, "configurations", (2, dim))
            check_batch_size(len(configs), self.settings.max_batch)
        else:
            configs = parse_configurations(body, self.settings.max_batch, dim)
        result = _answer(loaded.analysis, configs, reject_collisions)
        if answer == ARROW_STREAM:
            return to_stream(query_columns(result), {"object_id": oid})
        return query_json(result)

    def query_objects(self, body: bytes) -> bytes:
        """``{"objects": [{"object_id", "results"} | {"object_id", "error"}, ...]}`` for a ``MultiQueryIn``
        body, in request order: an object that is unknown, not ready, of the other dimension or with
        configurations in error has its ``error`` (the body of the error a single query would answer, and its
        ``http_status``) and does not fail the others; an unavailable store fails the request (503)."""
        parts = []
        for oid, configs in parse_object_queries(body, self.settings.max_batch, self.settings.max_objects):
            try:
                if isinstance(configs, ApiError):
                    raise configs
                analysis = self.ready(oid).analysis
                if configs.shape[2] != analysis.dim:
                    raise ApiError(
                        422,
                        "invalid_request",
                        f"configurations: the object's points have {analysis.dim} coordinates, these "
                        f"{configs.shape[2]}",
                    )
                head = b'{"object_id":' + json.dumps(oid).encode() + b',"results":['
                parts.append(query_rows(_answer(analysis, configs, False), head, b"]}"))
            except Unavailable:
                raise
            except ApiError as exc:
                error = {**exc.body()["error"], "http_status": exc.http_status}
                # json (ASCII, escaping): an id that is any JSON string, lone surrogates included, is echoed
                parts.append(json.dumps({"object_id": oid, "error": error}).encode())
        return b'{"objects":[' + b",".join(parts) + b"]}"

    def _planar(self, oid: str, what: str) -> Any:
        """The analysis of a ready object of polygons; a 422 ``unsupported`` for a mesh."""
        analysis = self.ready(oid).analysis
        if analysis.dim != 2:
            raise ApiError(422, "unsupported", f"{what} are not computed for 3D meshes (polygons only)")
        return analysis

    def check_paths(self, oid: str, body: bytes, media_type: str = JSON, answer: str = JSON) -> bytes:
        """The exact verdicts of ``solver.Analysis.check_paths`` for a ``PathsIn`` body (or an Arrow stream
        with a ``paths`` list column), as ``{"results": [...]}`` or an Arrow stream of the flat columns of
        ``PathCheckResult.columns()`` (docs/service.md). A 422 names the path and the waypoint of bad input."""
        analysis = self._planar(oid, "path checks")
        s = self.settings
        if media_type == ARROW_STREAM:
            W, offsets = _arrow_paths(body)
            check_path_arrays(W, offsets, s.max_paths, s.max_path_waypoints)
        else:
            W, offsets = parse_paths(body, s.max_paths, s.max_path_waypoints)
        try:
            result = analysis.check_paths(W, offsets)
        except solver.InvalidConfigurationError as exc:
            raise _path_error(exc) from None
        except solver.CagingError as exc:  # the solver's safety limit on the events of one segment
            raise ApiError(422, "limit_exceeded", str(exc), limit="segment_events") from None
        if answer == ARROW_STREAM:
            columns, meta = path_columns(result)
            return to_stream(columns, {**meta, "object_id": oid})
        return paths_json(result)

    def plan(self, oid: str, body: bytes) -> bytes:
        """``solver.Analysis.plan_path`` for a ``PlanIn`` body, as a ``PlanOut``: a caged path from start to
        goal, checked exactly, or why there is none."""
        analysis = self._planar(oid, "plans")
        try:
            request = PlanIn.model_validate_json(body)
        except ValidationError as exc:
            raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None
        try:
            plan = analysis.plan_path(request.start, request.goal, request.problem)
        except solver.InvalidConfigurationError as exc:
            raise _path_error(exc) from None
        except ValueError as exc:  # the problem was not analysed for this object
            raise ApiError(422, "unsupported", str(exc)) from None
        return dumps(plan.to_dict())

    def delete(self, oid: str) -> None:
        if not _OBJECT_ID.fullmatch(oid) or not self.store.delete(oid):
            raise ApiError(404, "not_found", f"no object with id {oid!r}")


def _answer(analysis: Any, configs: np.ndarray, reject_collisions: bool) -> Any:
    """``analysis.query(configs)``; with ``reject_collisions`` a 422 listing the configurations in collision."""
    try:
        result = analysis.query(configs)
    except solver.InvalidConfigurationError as exc:
        raise solver_error(exc) from None
    if reject_collisions:
        bad = np.flatnonzero(np.asarray(result.in_collision))
        if bad.size:
            raise ApiError(
                422,
                "configuration_in_collision",
                f"configuration {int(bad[0])}: a finger is strictly inside the object"
                + (f" (and {bad.size - 1} more)" if bad.size > 1 else ""),
                indices=bad[:1000].tolist(),
            )
    return result


def _arrow_columns(body: bytes) -> dict[str, Any]:
    """The columns of an Arrow IPC stream body; a 422 ``malformed_arrow`` when it is not one."""
    try:
        columns, _ = read_stream(body)
    except Exception as exc:  # noqa: BLE001 - arro3 raises its own exception types for bytes that do not parse
        raise ApiError(422, "malformed_arrow", f"the body is not an Arrow IPC stream: {exc}") from None
    return columns


def _arrow_array(body: bytes, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Column ``name`` of an Arrow body as a finite float64 array (n, *shape), n >= 1; a 422 naming the column,
    or the row of a non-finite value, otherwise."""
    col = _arrow_columns(body).get(name)
    arr = np.asarray(col) if isinstance(col, np.ndarray) else None
    if arr is None or arr.ndim != 1 + len(shape) or arr.shape[1:] != shape or len(arr) == 0 or arr.dtype.kind != "f":
        arrow_type = "float64"
        for size in reversed(shape):
            arrow_type = f"fixed_size_list<{arrow_type}>[{size}]"
        raise ApiError(
            422,
            "invalid_request",
            f"{name}: the stream needs a non-empty column {name!r} of {arrow_type} (got "
            f"{'none' if col is None else _describe(col)})",
            column=name,
        )
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))
    if len(bad):
        raise ApiError(
            422, "invalid_configuration", f"{name}[{int(bad[0])}]: coordinates must be finite", index=int(bad[0])
        )
    return arr


def _describe(col: Any) -> str:
    if isinstance(col, Ragged):
        return f"a list column of {col.values.dtype} {col.values.shape[1:]}"
    return f"{col.dtype} of shape {col.shape[1:]}"


def _arrow_paths(body: bytes) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints (S, 2, 2) and path offsets (P + 1,) of an Arrow body's ``paths`` column
    (``list<fixed_size_list<fixed_size_list<float64>[2]>[2]>``); a 422 naming the column or the empty path."""
    col = _arrow_columns(body).get("paths")
    if (
        not isinstance(col, Ragged)
        or col.values.ndim != 3
        or col.values.shape[1:] != (2, 2)
        or col.values.dtype.kind != "f"
        or len(col) == 0
    ):
        raise ApiError(
            422,
            "invalid_request",
            "paths: the stream needs a non-empty column 'paths' of "
            f"list<fixed_size_list<fixed_size_list<float64>[2]>[2]> (got {'none' if col is None else _describe(col)})",
            column="paths",
        )
    offsets = np.asarray(col.offsets, dtype=np.int64)
    empty = np.flatnonzero(np.diff(offsets) < 1)
    if len(empty):
        raise ApiError(
            422, "invalid_configuration", f"paths[{int(empty[0])}]: a path needs at least one waypoint",
            path=int(empty[0]),
        )  # fmt: skip
    return np.ascontiguousarray(col.values, dtype=np.float64), offsets


def _path_error(exc: Any) -> ApiError:
    """A 422 for the solver's ``InvalidConfigurationError`` about paths or placements (``path``, ``waypoint``)."""
    fields = {k: getattr(exc, k) for k in ("path", "waypoint") if getattr(exc, k, None) is not None}
    return ApiError(422, "invalid_configuration", str(exc), **fields)
