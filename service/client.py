"""The Python SDK of the caging service: ``CagingClient`` (sync) and ``AsyncCagingClient`` over httpx.

Both share the pydantic schemas of the server (``service.schemas``; no FastAPI import) and one definition of
every operation: an operation is a generator that yields requests and pauses and receives responses, and
each client only drives it with its own I/O. Requests are retried with exponential backoff (and jitter) on
connection errors, 429 and 503, honouring ``Retry-After``.

Cage lists are paged by the server; ``iter_cages`` follows the pages (an iterator over every cage, strongest
first), ``maximal_cages`` / ``minimal_cages`` collect them, and ``cage_arrays`` fetches the columnar export
(an Arrow IPC stream) as numpy arrays.

Queries travel as Arrow IPC streams by default (``format="json"`` for JSON), numpy in, numpy out;
``check_paths`` answers paths of waypoints with numpy columns (``solver.PathCheckResult.columns()``),
``plan_path`` plans a caged path between two placements, and ``query_objects`` asks about several objects in
one request (per-object errors do not fail the others).
``upload`` takes polygons, an object document dict, a GeoJSON dict or a shapely geometry (sent as GeoJSON):
the same object in any form has the same id.

Meshes (3D objects): ``upload_mesh`` takes a file path (STL, OBJ, PLY, GLB, glTF or JSON), bytes with their
``file_type``, a trimesh object, a ``{"mesh": ...}`` dict, or vertices and faces arrays; ``query`` takes
configurations of shape (N, 2, 3); ``caging_region`` and ``scene`` download the caging region (GLB, STL or
JSON) and the glTF scene. A mesh's minimal cages are not computed (``minimal_cages`` raises
``CagingAPIError`` with code ``unsupported``).

>>> with CagingClient("http://127.0.0.1:8000") as client:            # doctest: +SKIP
...     oid = client.upload([[[0, 0], [3, 0], [3, 1], [0, 1]]]).object_id
...     client.wait_ready(oid, timeout=60)
...     answers = client.query(oid, np.array([[[0.5, 1.5], [2.5, 1.5]]]))
...     answers.d_plus
...     strong = [c.cage_id for c in client.iter_cages(oid, "maximal", min_margin=0.1)]
...     columns = client.cage_arrays(oid, "maximal")     # {"cage_id", "d_plus", "grasp_u", ..., "pieces"}
...     mid = client.upload_mesh("part.stl").object_id     # a mesh; queries (N, 2, 3), scene(mid) -> GLB bytes
"""

from __future__ import annotations

import asyncio
import dataclasses
import email.utils
import os
import random
import time
from collections.abc import AsyncIterator, Callable, Coroutine, Generator, Iterator
from typing import Any, ClassVar, Concatenate, Literal, ParamSpec, TypeVar

import httpx
import numpy as np
import orjson
from pydantic import ValidationError

from service.schemas import (
    ErrorOut,
    MaximalCage,
    MaximalCages,
    MinimalCage,
    MinimalCages,
    ObjectAccepted,
    ObjectStatus,
    PlanOut,
    Readiness,
)
from service.serialize import paused_gc

__all__ = [
    "CagingClient", "AsyncCagingClient", "CagingAPIError", "ObjectFailed", "QueryAnswers", "PathPlanAnswer", "CagePage",
]  # fmt: skip

P = ParamSpec("P")
T = TypeVar("T")
Kind = Literal["maximal", "minimal"]
WireFormat = Literal["arrow", "json"]
CagePage = MaximalCages | MinimalCages
_PAGES: dict[str, type[MaximalCages] | type[MinimalCages]] = {"maximal": MaximalCages, "minimal": MinimalCages}
#: Cages per page when the SDK walks a whole list (lowered to the server's maximum if that is smaller).
ITER_PAGE = 1000
_ARROW_STREAM = "application/vnd.apache.arrow.stream"

#: Media types of mesh uploads by file type (the server's ``MESH_TYPES``, and JSON).
MESH_MEDIA_TYPES = {
    "stl": "model/stl",
    "obj": "model/obj",
    "ply": "model/x-ply",
    "glb": "model/gltf-binary",
    "gltf": "model/gltf+json",
    "json": "application/json",
}
GEOJSON = "application/geo+json"
_JSON = "application/json"
_REGION_TYPES = {"json": "application/json", "glb": "model/gltf-binary", "stl": "model/stl"}

_RETRY_STATUS = {429, 503}
_MAX_RETRY_AFTER = 60.0


class CagingAPIError(Exception):
    """The service answered with an error: ``status``, the stable ``code``, and the body's details."""

    def __init__(self, status: int, code: str, message: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(f"{status} {code}: {message}")
        self.status = status
        self.code = code
        self.message = message
        self.details = details or {}


class ObjectFailed(Exception):
    """``wait_ready``: the object's job ended ``failed``; ``status.error`` says why."""

    def __init__(self, status: ObjectStatus) -> None:
        super().__init__(f"object {status.object_id} failed: {status.error}")
        self.status = status


@dataclasses.dataclass(frozen=True)
class QueryAnswers:
    """Answers as numpy arrays in request order: NaN d values and cage id -1 where they do not apply."""

    separation: np.ndarray
    in_collision: np.ndarray
    d_plus: np.ndarray
    squeeze_caged: np.ndarray
    maximal_cage_id: np.ndarray
    d_minus: np.ndarray
    stretch_caged: np.ndarray
    minimal_cage_id: np.ndarray
    trapped: np.ndarray

    def __len__(self) -> int:
        return int(self.separation.shape[0])

    @classmethod
    def from_columns(cls, columns: dict[str, Any]) -> QueryAnswers:
        """From the Arrow answer's columns (the same names; NaN and -1 there already)."""
        return cls(**{f.name: np.asarray(columns[f.name]) for f in dataclasses.fields(cls)})

    @classmethod
    def from_json(cls, content: bytes) -> QueryAnswers:
        with paused_gc():
            return cls.from_rows(orjson.loads(content)["results"])

    @classmethod
    def from_rows(cls, rows: list[dict[str, Any]]) -> QueryAnswers:
        """From JSON rows (``QueryResult`` objects as dicts): null becomes NaN or -1."""
        out: dict[str, np.ndarray] = {}
        for f in dataclasses.fields(cls):
            name = f.name
            values = [r[name] for r in rows]
            if name in ("in_collision", "squeeze_caged", "stretch_caged", "trapped"):
                out[name] = np.array(values, dtype=np.bool_)
                continue
            col = np.array(values, dtype=np.float64).reshape(len(rows))  # null becomes NaN
            out[name] = np.where(np.isnan(col), -1, col).astype(np.int64) if name.endswith("_cage_id") else col
        return cls(**out)


@dataclasses.dataclass(frozen=True)
class PathPlanAnswer:
    """A planned caged path (``found``): ``waypoints`` (K, 2, 2) from start to goal and the least ``margin`` it
    keeps; else ``reason`` says why there is none (empty waypoints, NaN margin). Cage ids -1 where none."""

    found: bool
    problem: str
    reason: str | None
    cage_id: int
    goal_cage_id: int
    waypoints: np.ndarray
    margin: float


#: Path check answers as numpy columns: the names of ``solver.PathCheckResult.columns()``.
_PATH_POINTS = ("first_violation_u", "first_violation_v", "min_margin_u", "min_margin_v")
_REASON_CODES = {
    "collision": 0, "separation reached d_plus": 1, "separation reached d_minus": 1, "not caged": 2,
}  # fmt: skip


def _path_columns_from_rows(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """The columns of path verdicts given as JSON rows (``PathResult`` objects as dicts)."""
    n = len(rows)
    out: dict[str, np.ndarray] = {"collision_free": np.fromiter((r["collision_free"] for r in rows), np.bool_, n)}
    for name, cage_key in (("squeeze", "maximal_cage_id"), ("stretch", "minimal_cage_id")):
        parts = [r[name] for r in rows]
        if any(p is None for p in parts):
            continue
        none: dict[str, Any] = {"segment": -1, "t": np.nan, "u": (np.nan, np.nan), "v": (np.nan, np.nan)}
        viol = [p["first_violation"] or {**none, "reason": None} for p in parts]
        at = [p["min_margin_at"] or none for p in parts]
        pre = f"{name}_"
        out[pre + "caged_throughout"] = np.fromiter((p["caged_throughout"] for p in parts), np.bool_, n)
        out[pre + cage_key] = np.fromiter((-1 if p[cage_key] is None else p[cage_key] for p in parts), np.int64, n)
        out[pre + "first_violation_segment"] = np.fromiter((x["segment"] for x in viol), np.int64, n)
        out[pre + "first_violation_t"] = np.fromiter((x["t"] for x in viol), np.float64, n)
        out[pre + "first_violation_reason"] = np.fromiter(
            (-1 if x["reason"] is None else _REASON_CODES[x["reason"]] for x in viol), np.int8, n
        )
        out[pre + "min_margin"] = np.fromiter((np.nan if p["min_margin"] is None else p["min_margin"] for p in parts),
                                              np.float64, n)  # fmt: skip
        out[pre + "min_margin_segment"] = np.fromiter((x["segment"] for x in at), np.int64, n)
        out[pre + "min_margin_t"] = np.fromiter((x["t"] for x in at), np.float64, n)
        for key, items in (("first_violation_u", viol), ("first_violation_v", viol), ("min_margin_u", at),
                           ("min_margin_v", at)):  # fmt: skip
            pts = np.array([x[key.rsplit("_", 1)[1]] for x in items], dtype=np.float64).reshape(n, 2)
            out[f"{pre}{key}_x"], out[f"{pre}{key}_y"] = pts[:, 0], pts[:, 1]
    return out


def _paths(paths: Any, offsets: Any) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints (S, 2, 2) and offsets (P + 1,) of paths: a list of (K_i, 2, 2) array-likes, a (P, K, 2, 2)
    array, or flat waypoints with ``offsets``."""
    if offsets is not None:
        W = np.asarray(paths, dtype=np.float64).reshape(-1, 2, 2)
        return W, np.asarray(offsets, dtype=np.int64)
    if isinstance(paths, np.ndarray) and paths.ndim == 4:
        P, K = paths.shape[:2]
        return paths.reshape(-1, 2, 2).astype(np.float64), np.arange(P + 1, dtype=np.int64) * K
    parts = [np.asarray(p, dtype=np.float64).reshape(-1, 2, 2) for p in paths]
    off = np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)
    return (np.concatenate(parts) if parts else np.zeros((0, 2, 2))), off


def _is_arrow(response: httpx.Response) -> bool:
    return response.headers.get("content-type", "").split(";")[0].strip().lower() == _ARROW_STREAM


def _placement(x: Any, name: str) -> list[list[float]]:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (2, 2):
        raise ValueError(f"{name} must have shape (2, 2) as [[ux, uy], [vx, vy]], got {a.shape}")
    return a.tolist()  # type: ignore[no-any-return]


@dataclasses.dataclass(frozen=True)
class _Pause:
    seconds: float


_Step = httpx.Request | _Pause
_Op = Generator[_Step, Any, T]


def _retry_after(response: httpx.Response) -> float | None:
    """Seconds from a ``Retry-After`` header (delta-seconds or an HTTP date), capped; None when absent."""
    value = response.headers.get("retry-after")
    if not value:
        return None
    try:
        seconds = float(value)
    except ValueError:
        try:
            seconds = email.utils.parsedate_to_datetime(value).timestamp() - time.time()
        except (TypeError, ValueError):
            return None
    return min(max(seconds, 0.0), _MAX_RETRY_AFTER)


def _error(response: httpx.Response) -> CagingAPIError:
    try:
        detail = ErrorOut.model_validate_json(response.content).error
        return CagingAPIError(response.status_code, detail.code, detail.message, detail.model_dump())
    except ValidationError:
        return CagingAPIError(response.status_code, "http_error", response.text[:500] or response.reason_phrase)


def _configurations(configs: Any) -> np.ndarray:
    """(N, 2, D) configurations, D = 2 (polygons) or 3 (a mesh); one configuration (2, D) is a batch of one."""
    arr = np.asarray(configs, dtype=np.float64)
    if arr.ndim == 2 and arr.shape in ((2, 2), (2, 3)):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1] != 2 or arr.shape[2] not in (2, 3):
        raise ValueError(
            "configurations must have shape (N, 2, 2) as [[[ux, uy], [vx, vy]], ...] or, for a mesh, (N, 2, 3), "
            f"got {arr.shape}"
        )
    return np.ascontiguousarray(arr)


def _point_text(u: Any) -> str:
    """A point as the API's ``x,y`` / ``x,y,z`` parameter (exact: shortest round-trip digits)."""
    return ",".join(repr(float(x)) for x in np.asarray(u, dtype=np.float64).ravel())


def _mesh_body(source: Any, faces: Any, file_type: str | None, finger_radius: float) -> tuple[bytes, str]:
    """The upload body of a mesh and its media type (see ``upload_mesh``)."""
    if faces is not None or (hasattr(source, "vertices") and hasattr(source, "faces")):
        vertices = source if faces is not None else source.vertices
        faces = faces if faces is not None else source.faces
        doc = {
            "mesh": {"vertices": np.asarray(vertices, dtype=np.float64), "faces": np.asarray(faces, dtype=np.int64)},
            "finger_radius": float(finger_radius),
        }
        return orjson.dumps(doc, option=orjson.OPT_SERIALIZE_NUMPY), MESH_MEDIA_TYPES["json"]
    if isinstance(source, dict):
        return orjson.dumps(source, option=orjson.OPT_SERIALIZE_NUMPY), MESH_MEDIA_TYPES["json"]
    if isinstance(source, str | os.PathLike):
        path = os.fspath(source)
        file_type = file_type or os.path.splitext(path)[1].lstrip(".")
        with open(path, "rb") as fh:
            data = fh.read()
    elif isinstance(source, bytes | bytearray | memoryview):
        data = bytes(source)
    else:
        raise TypeError("a mesh is a path, bytes with file_type, a trimesh object, a dict, or vertices and faces")
    media_type = MESH_MEDIA_TYPES.get((file_type or "").lower())
    if media_type is None:
        raise ValueError(f"file_type must be one of {', '.join(MESH_MEDIA_TYPES)}, got {file_type!r}")
    return data, media_type


def _object_body(
    source: Any, finger_radius: float | None, holes: Any = None
) -> tuple[bytes, str, dict[str, Any] | None]:
    """The upload body of a polygon object, its media type and query parameters (see ``upload``)."""
    dump = orjson.OPT_SERIALIZE_NUMPY
    params = None if finger_radius is None else {"finger_radius": repr(float(finger_radius))}
    geo = getattr(source, "__geo_interface__", None)
    if geo is not None:
        return orjson.dumps(geo, option=dump), GEOJSON, params
    if isinstance(source, dict):
        return orjson.dumps(source, option=dump), GEOJSON if "type" in source else _JSON, params
    doc: dict[str, Any] = {
        "polygons": [np.asarray(p, dtype=np.float64) for p in source], "finger_radius": float(finger_radius or 0.0)
    }
    if holes is not None:
        doc["holes"] = [[np.asarray(r, dtype=np.float64) for r in rings] for rings in holes]
    return orjson.dumps(doc, option=dump), _JSON, None


class _Operations:
    """Every API call, written once as a generator over requests; subclasses drive it sync or async."""

    _http: httpx.Client | httpx.AsyncClient
    _http_class: ClassVar[type[httpx.Client] | type[httpx.AsyncClient]]

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = 30.0,
        retries: int = 5,
        backoff: float = 0.2,
        max_backoff: float = 10.0,
        poll_interval: float = 0.2,
        transport: Any = None,
    ) -> None:
        """``retries`` retries on connection errors, 429 and 503, after ``Retry-After`` or an exponential
        backoff from ``backoff`` up to ``max_backoff`` seconds; ``transport`` goes to httpx."""
        self.retries = retries
        self.backoff = backoff
        self.max_backoff = max_backoff
        self.poll_interval = poll_interval
        self._page_size = ITER_PAGE
        self._http = self._http_class(
            base_url=base_url, headers=self._headers(api_key), timeout=timeout, transport=transport
        )

    @staticmethod
    def _headers(api_key: str | None) -> dict[str, str]:
        headers = {"Accept": "application/json", "User-Agent": "caging-sdk/1"}
        if api_key:
            headers["X-API-Key"] = api_key
        return headers

    def _delay(self, attempt: int, response: httpx.Response | None = None) -> float:
        hinted = _retry_after(response) if response is not None else None
        if hinted is not None:
            return hinted
        return min(self.max_backoff, self.backoff * 2**attempt) * random.uniform(0.5, 1.0)

    def _call(
        self,
        method: str,
        path: str,
        body: bytes | None = None,
        *,
        params: dict[str, Any] | None = None,
        accept: str | None = None,
        content_type: str = "application/json",
    ) -> _Op[httpx.Response]:
        """One request with retries; raises ``CagingAPIError`` for an error status."""
        headers = {"Content-Type": content_type} if body is not None else {}
        if accept:
            headers["Accept"] = accept
        request = self._http.build_request(method, path, content=body, headers=headers or None, params=params)
        attempt = 0
        while True:
            outcome = yield request
            retryable = isinstance(outcome, httpx.TransportError) or (
                isinstance(outcome, httpx.Response) and outcome.status_code in _RETRY_STATUS
            )
            if retryable and attempt < self.retries:
                yield _Pause(self._delay(attempt, outcome if isinstance(outcome, httpx.Response) else None))
                attempt += 1
                continue
            if isinstance(outcome, BaseException):
                raise outcome
            if outcome.status_code >= 400:
                raise _error(outcome)
            return outcome

    def _op_upload(
        self, polygons: Any, finger_radius: float | None = None, *, holes: Any = None
    ) -> _Op[ObjectAccepted]:
        """Upload an object: polygons as nested lists or arrays (``holes``: per polygon a list of hole rings), an
        object document dict (``{"polygons", "holes", ...}``), a GeoJSON dict (Polygon, MultiPolygon, Feature,
        FeatureCollection), or a shapely Polygon / MultiPolygon (anything with ``__geo_interface__``; sent as
        GeoJSON, every float exactly, holes included). ``finger_radius`` defaults to the one the object states,
        else 0; a different one is a 422. Its id and status (queued, running or ready): the same object in any
        form has the same id."""
        body, media_type, params = _object_body(polygons, finger_radius, holes)
        response = yield from self._call("POST", "/v1/objects", body, params=params, content_type=media_type)
        return ObjectAccepted.model_validate_json(response.content)

    def _op_upload_mesh(
        self, mesh: Any, faces: Any = None, *, file_type: str | None = None, finger_radius: float = 0.0
    ) -> _Op[ObjectAccepted]:
        """Upload a mesh: a file path (.stl .obj .ply .glb .gltf .json, or ``file_type``), bytes with their
        ``file_type``, a trimesh object (its vertices and faces, exactly), a ``{"mesh": ...}`` dict, or vertices
        (n, 3) with ``faces`` (m, 3); its id and status. The same mesh in any form has the same id."""
        body, media_type = _mesh_body(mesh, faces, file_type, finger_radius)
        response = yield from self._call("POST", "/v1/objects", body, content_type=media_type)
        return ObjectAccepted.model_validate_json(response.content)

    def _op_status(self, object_id: str) -> _Op[ObjectStatus]:
        """The object's job: status, progress, sizes, error, cage counts, timings."""
        response = yield from self._call("GET", f"/v1/objects/{object_id}")
        return ObjectStatus.model_validate_json(response.content)

    def _op_wait_ready(self, object_id: str, timeout: float = 300.0) -> _Op[ObjectStatus]:
        """Poll until the object is ready; ``ObjectFailed`` if its job failed, ``TimeoutError`` after ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            status = yield from self._op_status(object_id)
            if status.status == "ready":
                return status
            if status.status == "failed":
                raise ObjectFailed(status)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"object {object_id} still {status.status} after {timeout:g}s")
            yield _Pause(min(self.poll_interval, remaining))

    def _op_cage_page(
        self,
        object_id: str,
        kind: Kind = "maximal",
        *,
        limit: int | None = None,
        cursor: str | None = None,
        offset: int | None = None,
        min_margin: float | None = None,
        pieces: bool = True,
    ) -> _Op[CagePage]:
        """One page of the maximal or minimal cages, strongest first (``total``, ``has_more``, ``next_cursor``)."""
        params = _cage_params(limit=limit, cursor=cursor, offset=offset, min_margin=min_margin, pieces=pieces)
        response = yield from self._call("GET", _cages_path(object_id, kind), params=params)
        return _PAGES[kind].model_validate_json(response.content)

    def _op_next_page(
        self, object_id: str, kind: Kind, cursor: str | None, min_margin: float | None, pieces: bool
    ) -> _Op[CagePage]:
        """The page after ``cursor`` while walking a list; the page size drops to the server's maximum if
        ``ITER_PAGE`` is over it."""
        limit = self._page_size
        try:
            page = yield from self._op_cage_page(
                object_id, kind, limit=limit, cursor=cursor, min_margin=min_margin, pieces=pieces
            )
            return page
        except CagingAPIError as exc:
            maximum = exc.details.get("maximum")
            if exc.code != "limit_exceeded" or exc.details.get("limit") != "page_size" or not maximum:
                raise
            self._page_size = int(maximum)
            return (yield from self._op_next_page(object_id, kind, cursor, min_margin, pieces))

    def _op_maximal_cages(
        self, object_id: str, *, min_margin: float | None = None, pieces: bool = True
    ) -> _Op[list[MaximalCage]]:
        """Every maximal (squeeze) cage of a ready object, strongest first (all pages, collected)."""
        return (yield from self._op_all_cages(object_id, "maximal", min_margin, pieces))  # type: ignore[return-value]

    def _op_minimal_cages(
        self, object_id: str, *, min_margin: float | None = None, pieces: bool = True
    ) -> _Op[list[MinimalCage]]:
        """Every minimal (stretch) cage of a ready object, strongest first (all pages, collected)."""
        return (yield from self._op_all_cages(object_id, "minimal", min_margin, pieces))  # type: ignore[return-value]

    def _op_all_cages(
        self, object_id: str, kind: Kind, min_margin: float | None, pieces: bool
    ) -> _Op[list[MaximalCage] | list[MinimalCage]]:
        out: list[Any] = []
        cursor = None
        while True:
            page = yield from self._op_next_page(object_id, kind, cursor, min_margin, pieces)
            out.extend(page.cages)
            if not page.has_more:
                return out
            cursor = page.next_cursor

    def _op_cage_arrays(
        self, object_id: str, kind: Kind = "maximal", *, min_margin: float | None = None, pieces: bool = True
    ) -> _Op[dict[str, np.ndarray]]:
        """The cages as numpy columns from the Arrow export: ``cage_id`` (m,), ``d_plus`` or ``d_minus`` (m,),
        ``margin`` (m,), ``grasp_u`` and ``grasp_v`` (m, 2), ``separation`` (m,) and, with pieces,
        ``piece_offsets`` (m+1,) and ``pieces`` (P, 2): cage i's are ``pieces[piece_offsets[i]:piece_offsets[i+1]]``."""
        from service.columnar import Ragged, read_stream

        params = _cage_params(min_margin=min_margin, pieces=pieces)
        response = yield from self._call("GET", _cages_path(object_id, kind), params=params, accept=_ARROW_STREAM)
        columns, _ = read_stream(response.content)
        out: dict[str, np.ndarray] = {}
        for name, col in columns.items():
            if isinstance(col, Ragged):
                out["piece_offsets"], out[name] = col.offsets, col.values
            else:
                out[name] = col
        return out

    def _op_query(self, object_id: str, configs: Any, *, format: WireFormat = "arrow") -> _Op[QueryAnswers]:
        """Answer configurations (array-like of shape (N, 2, 2), or (N, 2, 3) for a mesh); numpy arrays in
        request order. ``format``: the wire format both ways, an Arrow IPC stream (the default) or JSON."""
        from service.columnar import read_stream, to_stream

        arr = _configurations(configs)
        path = f"/v1/objects/{object_id}/queries"
        if format == "json":
            body = orjson.dumps({"configurations": arr}, option=orjson.OPT_SERIALIZE_NUMPY)
            response = yield from self._call("POST", path, body)
            return QueryAnswers.from_json(response.content)
        body = to_stream({"configurations": arr})
        response = yield from self._call("POST", path, body, accept=_ARROW_STREAM, content_type=_ARROW_STREAM)
        if not _is_arrow(response):  # a server (or proxy) that answers JSON whatever it is asked
            return QueryAnswers.from_json(response.content)
        return QueryAnswers.from_columns(read_stream(response.content)[0])

    def _op_query_objects(self, queries: Any) -> _Op[list[QueryAnswers | CagingAPIError]]:
        """Configurations of several objects in one request: ``queries`` maps object ids to configurations (or
        is a sequence of ``(object_id, configurations)``); per object in order, its answers or the
        ``CagingAPIError`` the service gave it (not found, not ready, invalid), which does not fail the others."""
        items = list(queries.items()) if hasattr(queries, "items") else list(queries)
        doc = {"objects": [{"object_id": oid, "configurations": _configurations(c)} for oid, c in items]}
        response = yield from self._call("POST", "/v1/queries", orjson.dumps(doc, option=orjson.OPT_SERIALIZE_NUMPY))
        out: list[QueryAnswers | CagingAPIError] = []
        with paused_gc():
            items = orjson.loads(response.content)["objects"]
        for item in items:
            if item.get("error") is not None:
                e = item["error"]
                out.append(CagingAPIError(int(e.get("http_status", 422)), e["code"], e["message"], e))
            else:
                out.append(QueryAnswers.from_rows(item["results"]))
        return out

    def _op_check_paths(
        self, object_id: str, paths: Any, offsets: Any = None, *, format: WireFormat = "arrow"
    ) -> _Op[dict[str, np.ndarray]]:
        """Exact verdicts along paths of waypoints (a list of (K_i, 2, 2) arrays, a (P, K, 2, 2) array, or flat
        (S, 2, 2) waypoints with ``offsets`` (P + 1,)); numpy columns named as ``solver.PathCheckResult.
        columns()``: ``collision_free`` and, per problem, ``{squeeze,stretch}_caged_throughout``, ``_maximal_cage_id``
        / ``_minimal_cage_id``, ``_first_violation_{segment,t,reason,u_x,u_y,v_x,v_y}``, ``_min_margin`` and
        ``_min_margin_{segment,t,u_x,...}`` (reason codes 0 collision, 1 separation reached, 2 not caged; NaN
        and -1 where they do not apply)."""
        from service.columnar import Ragged, read_stream, to_stream

        W, off = _paths(paths, offsets)
        path = f"/v1/objects/{object_id}/paths"
        if format == "json":
            doc = {"paths": [W[a:b] for a, b in zip(off[:-1], off[1:], strict=True)]}
            response = yield from self._call("POST", path, orjson.dumps(doc, option=orjson.OPT_SERIALIZE_NUMPY))
            with paused_gc():
                return _path_columns_from_rows(orjson.loads(response.content)["results"])
        body = to_stream({"paths": Ragged(off, W)})
        response = yield from self._call("POST", path, body, accept=_ARROW_STREAM, content_type=_ARROW_STREAM)
        if not _is_arrow(response):
            with paused_gc():
                return _path_columns_from_rows(orjson.loads(response.content)["results"])
        columns = read_stream(response.content)[0]
        return {k: v for k, v in columns.items() if isinstance(v, np.ndarray)}

    def _op_plan_path(
        self, object_id: str, start: Any, goal: Any, problem: Literal["squeeze", "stretch"] = "squeeze"
    ) -> _Op[PathPlanAnswer]:
        """A caged path from ``start`` to ``goal`` (placements (2, 2)) in ``problem``'s cage, checked exactly by
        the service, or why there is none."""
        doc = {"start": _placement(start, "start"), "goal": _placement(goal, "goal"), "problem": problem}
        response = yield from self._call("POST", f"/v1/objects/{object_id}/plans", orjson.dumps(doc))
        plan = PlanOut.model_validate_json(response.content)
        return PathPlanAnswer(
            found=plan.found,
            problem=plan.problem,
            reason=plan.reason,
            cage_id=-1 if plan.cage_id is None else plan.cage_id,
            goal_cage_id=-1 if plan.goal_cage_id is None else plan.goal_cage_id,
            waypoints=np.asarray(plan.waypoints, dtype=np.float64).reshape(-1, 2, 2),
            margin=np.nan if plan.margin is None else plan.margin,
        )

    def _op_caging_region(
        self,
        object_id: str,
        u: Any,
        *,
        format: Literal["json", "glb", "stl"] = "json",
        resolution: int | None = None,
        tolerance: float | None = None,
    ) -> _Op[dict[str, Any] | bytes]:
        """The caging region of the second finger for the first at ``u`` ((x, y), or (x, y, z) for a mesh):
        the JSON document as a dict, or, for a mesh, its region mesh as GLB or STL bytes (``format``);
        ``resolution`` (polygons' raster) and ``tolerance`` (a mesh's balls, relative to its diagonal)."""
        params: dict[str, Any] = {"u": _point_text(u)}
        params.update({k: v for k, v in (("resolution", resolution), ("tolerance", tolerance)) if v is not None})
        path = f"/v1/objects/{object_id}/caging-region"
        response = yield from self._call("GET", path, params=params, accept=_REGION_TYPES[format])
        if format == "json":
            doc: dict[str, Any] = orjson.loads(response.content)
            return doc
        return response.content

    def _op_scene(
        self, object_id: str, *, top: int = 10, u: Any = None, tolerance: float | None = None
    ) -> _Op[bytes]:
        """The glTF scene (GLB bytes) of a mesh: the mesh, the ``top`` strongest cages' grasps and, with ``u``,
        the caging region of the second finger for the first at ``u`` (x, y, z)."""
        params: dict[str, Any] = {"top": top}
        if u is not None:
            params["u"] = _point_text(u)
        if tolerance is not None:
            params["tolerance"] = tolerance
        response = yield from self._call("GET", f"/v1/objects/{object_id}/scene.glb", params=params, accept="*/*")
        return response.content

    def _op_delete(self, object_id: str) -> _Op[None]:
        """Delete the object (record, geometry and artifact)."""
        yield from self._call("DELETE", f"/v1/objects/{object_id}")

    def _op_ready(self) -> _Op[Readiness]:
        """``/readyz``: whether the service's store and queue answer."""
        response = yield from self._call("GET", "/readyz")
        return Readiness.model_validate_json(response.content)


def _cages_path(object_id: str, kind: str) -> str:
    if kind not in _PAGES:
        raise ValueError(f"kind must be 'maximal' or 'minimal', got {kind!r}")
    return f"/v1/objects/{object_id}/{kind}-cages"


def _cage_params(**given: Any) -> dict[str, Any]:
    """Query parameters of a cage list request: the ones given, booleans as ``true``/``false``."""
    params = {k: v for k, v in given.items() if v is not None and not (k == "pieces" and v)}
    if "pieces" in params:
        params["pieces"] = "false"
    return params


def _named(method: Any, op: Callable[..., Any]) -> None:
    method.__name__ = op.__name__.removeprefix("_op_")
    method.__qualname__ = method.__name__
    method.__doc__ = op.__doc__


def _sync(op: Callable[Concatenate[Any, P], _Op[T]]) -> Callable[Concatenate[CagingClient, P], T]:
    def method(self: CagingClient, *args: P.args, **kwargs: P.kwargs) -> T:
        return self._drive(op(self, *args, **kwargs))

    _named(method, op)
    return method


def _async(
    op: Callable[Concatenate[Any, P], _Op[T]],
) -> Callable[Concatenate[AsyncCagingClient, P], Coroutine[Any, Any, T]]:
    async def method(self: AsyncCagingClient, *args: P.args, **kwargs: P.kwargs) -> T:
        return await self._drive(op(self, *args, **kwargs))

    _named(method, op)
    return method


class CagingClient(_Operations):
    """Synchronous client (httpx.Client underneath)."""

    _http: httpx.Client
    _http_class = httpx.Client

    def _drive(self, op: _Op[T]) -> T:
        outcome: Any = None
        while True:
            try:
                step = op.send(outcome)
            except StopIteration as stop:
                return stop.value  # type: ignore[no-any-return]
            if isinstance(step, _Pause):
                time.sleep(step.seconds)
                outcome = None
                continue
            try:
                outcome = self._http.send(step)
            except httpx.TransportError as exc:
                outcome = exc

    upload = _sync(_Operations._op_upload)
    upload_mesh = _sync(_Operations._op_upload_mesh)
    status = _sync(_Operations._op_status)
    wait_ready = _sync(_Operations._op_wait_ready)
    maximal_cages = _sync(_Operations._op_maximal_cages)
    minimal_cages = _sync(_Operations._op_minimal_cages)
    cage_page = _sync(_Operations._op_cage_page)
    cage_arrays = _sync(_Operations._op_cage_arrays)
    query = _sync(_Operations._op_query)
    query_objects = _sync(_Operations._op_query_objects)
    check_paths = _sync(_Operations._op_check_paths)
    plan_path = _sync(_Operations._op_plan_path)
    caging_region = _sync(_Operations._op_caging_region)
    scene = _sync(_Operations._op_scene)
    delete = _sync(_Operations._op_delete)
    ready = _sync(_Operations._op_ready)

    def iter_cages(
        self, object_id: str, kind: Kind = "maximal", *, min_margin: float | None = None, pieces: bool = True
    ) -> Iterator[MaximalCage | MinimalCage]:
        """Every cage of the list, strongest first, fetched page by page as the iteration proceeds."""
        cursor = None
        while True:
            page = self._drive(self._op_next_page(object_id, kind, cursor, min_margin, pieces))
            yield from page.cages
            if not page.has_more:
                return
            cursor = page.next_cursor

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> CagingClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class AsyncCagingClient(_Operations):
    """Asynchronous client (asyncio); the same methods as ``CagingClient``, awaited."""

    _http: httpx.AsyncClient
    _http_class = httpx.AsyncClient

    async def _drive(self, op: _Op[T]) -> T:
        outcome: Any = None
        while True:
            try:
                step = op.send(outcome)
            except StopIteration as stop:
                return stop.value  # type: ignore[no-any-return]
            if isinstance(step, _Pause):
                await asyncio.sleep(step.seconds)
                outcome = None
                continue
            try:
                outcome = await self._http.send(step)
            except httpx.TransportError as exc:
                outcome = exc

    upload = _async(_Operations._op_upload)
    upload_mesh = _async(_Operations._op_upload_mesh)
    status = _async(_Operations._op_status)
    wait_ready = _async(_Operations._op_wait_ready)
    maximal_cages = _async(_Operations._op_maximal_cages)
    minimal_cages = _async(_Operations._op_minimal_cages)
    cage_page = _async(_Operations._op_cage_page)
    cage_arrays = _async(_Operations._op_cage_arrays)
    query = _async(_Operations._op_query)
    query_objects = _async(_Operations._op_query_objects)
    check_paths = _async(_Operations._op_check_paths)
    plan_path = _async(_Operations._op_plan_path)
    caging_region = _async(_Operations._op_caging_region)
    scene = _async(_Operations._op_scene)
    delete = _async(_Operations._op_delete)
    ready = _async(_Operations._op_ready)

    async def iter_cages(
        self, object_id: str, kind: Kind = "maximal", *, min_margin: float | None = None, pieces: bool = True
    ) -> AsyncIterator[MaximalCage | MinimalCage]:
        """Every cage of the list, strongest first, fetched page by page as the iteration proceeds."""
        cursor = None
        while True:
            page = await self._drive(self._op_next_page(object_id, kind, cursor, min_margin, pieces))
            for cage in page.cages:
                yield cage
            if not page.has_more:
                return
            cursor = page.next_cursor

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncCagingClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()
