"""The JSON vocabulary shared by the HTTP API and the CLI: cages, query results, configuration batches.

Duck-typed over the solver's result objects (docs/architecture.md), so importing it costs no solver import.

Cages are written from the table's numpy columns, never from per-cage dicts: orjson turns each whole column
into JSON text at once, the text of every row's value is located in it with numpy, and the rows are
assembled by one vectorized gather of byte ranges (:func:`json_rows`). Large lists are written in chunks
of ``CHUNK_ROWS`` cages, so memory stays bounded whatever the number of cages. Query answers and path
verdicts are written the same way (a null is a row pointed at the text ``null``; a nested object is a part
whose rows are themselves gathered rows), and request bodies of numbers are read by orjson and numpy
(:func:`parse_configurations`, :func:`parse_paths`), their models naming what is wrong otherwise.
"""

from __future__ import annotations

import contextlib
import gc
import itertools
import threading
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import orjson

from service.errors import ApiError, validation_error

__all__ = [
    "CHUNK_ROWS",
    "NDJSON",
    "json_rows",
    "json_row_ranges",
    "nullable",
    "column_texts",
    "query_rows",
    "query_json",
    "query_columns",
    "path_rows",
    "paths_json",
    "path_columns",
    "parse_object_queries",
    "parse_paths",
    "check_batch_size",
    "check_path_arrays",
    "paused_gc",
    "cage_rows",
    "cages_json_array",
    "cages_ndjson",
    "cages_arrow",
    "results_json",
    "parse_configurations",
    "dumps",
]

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY
NDJSON = "application/x-ndjson"
#: Cages per chunk of a streamed JSON list (a few MB of working memory per chunk).
CHUNK_ROWS = 4096
#: Cages per record batch of an Arrow export.
ARROW_ROWS = 65536
#: Answers of at most this many rows are written from records (quicker for a few rows than the columns).
SMALL_ROWS = 32
#: The fields of a query answer, in the order of the API.
QUERY_FIELDS = (
    "separation", "in_collision", "d_plus", "squeeze_caged", "maximal_cage_id", "d_minus", "stretch_caged",
    "minimal_cage_id", "trapped",
)  # fmt: skip
#: The violation reasons of a path check by code (``solver.paths.REASONS``: the service need not import it).
REASON_NAMES = {
    "squeeze": ("collision", "separation reached d_plus", "not caged"),
    "stretch": ("collision", "separation reached d_minus", "not caged"),
}
#: Below this many bytes of output rows are gathered with numpy, above it with a compiled loop.
_NUMPY_GATHER_BYTES = 1 << 16

Part = bytes | tuple[bytes, np.ndarray, np.ndarray]
"""A piece of every row: constant text, or a text with each row's ``[start, end)`` in it."""


def dumps(doc: Any) -> bytes:
    """orjson with numpy scalars and arrays allowed (NaN becomes null)."""
    return orjson.dumps(doc, option=_OPTIONS)


def _row_texts(a: np.ndarray) -> tuple[bytes, np.ndarray, np.ndarray]:
    """The JSON text of an array (m,) or (m, ...), and the ``[start, end)`` of each row's value in it."""
    text = orjson.dumps(np.ascontiguousarray(a), option=_OPTIONS)
    if len(a) == 0:
        z = np.zeros(0, dtype=np.int64)
        return text, z, z
    b = np.frombuffer(text, dtype=np.uint8)
    if a.ndim == 1:  # "[x,y,...]": values are numbers or null, separated by commas
        commas = np.flatnonzero(b == ord(","))
        return text, np.r_[1, commas + 1], np.r_[commas, len(b) - 1]
    opens, closes = b == ord("["), b == ord("]")
    depth = np.cumsum(opens.astype(np.int8) - closes.astype(np.int8), dtype=np.int8)
    starts = np.flatnonzero(opens & (depth == 2))
    ends = np.flatnonzero(closes & (depth == 1)) + 1
    return text, starts, ends


def _ragged_texts(offsets: np.ndarray, values: np.ndarray) -> tuple[bytes, np.ndarray, np.ndarray]:
    """Per row of a ragged column, the comma-separated JSON text of its values (without brackets)."""
    text, vs, ve = _row_texts(values)
    lo = np.asarray(offsets[:-1], dtype=np.int64) - int(offsets[0])
    hi = np.asarray(offsets[1:], dtype=np.int64) - int(offsets[0])
    filled = hi > lo
    starts = np.zeros(len(lo), dtype=np.int64)
    ends = np.zeros(len(lo), dtype=np.int64)
    starts[filled] = vs[lo[filled]]
    ends[filled] = ve[hi[filled] - 1]
    return text, starts, ends


def json_row_ranges(
    parts: Sequence[Part], m: int, *, head: bytes = b"", tail: bytes = b"", trim: int = 0
) -> tuple[bytes, np.ndarray, np.ndarray]:
    """``m`` rows of text, row k the concatenation of every part's row-k text, in one gather; and each row's
    ``[start, end)`` in the text (so that rows can be parts of outer rows). ``head`` and ``tail`` enclose the
    rows, after the last ``trim`` bytes of the last row are dropped (a trailing comma)."""
    if m == 0:
        z = np.zeros(0, dtype=np.int64)
        return head + tail, z, z
    starts = np.empty((len(parts), m), dtype=np.int64)
    lengths = np.empty((len(parts), m), dtype=np.int64)
    sources = []
    base = 0
    for j, part in enumerate(parts):
        if isinstance(part, bytes):
            starts[j], lengths[j] = base, len(part)
            text = part
        else:
            text, s, e = part
            starts[j], lengths[j] = base + s, e - s
        sources.append(text)
        base += len(text)
    source = np.frombuffer(b"".join(sources), dtype=np.uint8)
    row_len = lengths.sum(axis=0)
    row_end = np.cumsum(row_len) + len(head)
    size = int(row_end[-1])
    out = np.empty(size + len(tail), dtype=np.uint8)
    out[: len(head)] = np.frombuffer(head, dtype=np.uint8)
    if size - len(head) < _NUMPY_GATHER_BYTES:
        flat = lengths.T.ravel()
        out_start = np.cumsum(flat) - flat
        index = np.arange(size - len(head), dtype=np.int64) + np.repeat(starts.T.ravel() - out_start, flat)
        out[len(head) : size] = source[index]
    else:
        from service._gather import gather

        gather(source, starts, lengths, out, len(head))
    out[size - trim : size - trim + len(tail)] = np.frombuffer(tail, dtype=np.uint8)
    out = out[: size - trim + len(tail)]
    return out.tobytes(), row_end - row_len, row_end


def json_rows(parts: Sequence[Part], m: int) -> bytes:
    """``m`` rows of text, row k the concatenation of every part's row-k text (see :func:`json_row_ranges`)."""
    return json_row_ranges(parts, m)[0]


def nullable(part: tuple[bytes, np.ndarray, np.ndarray], null: np.ndarray) -> tuple[bytes, np.ndarray, np.ndarray]:
    """``part`` with the rows where ``null`` is true written as ``null``."""
    text, s, e = part
    n = len(text)
    return text + b"null", np.where(null, n, s), np.where(null, n + 4, e)


def column_texts(a: np.ndarray, null: np.ndarray | None = None) -> tuple[bytes, np.ndarray, np.ndarray]:
    """Each row's JSON text of a column (NaN is null; rows where ``null`` is true are null too)."""
    part = _row_texts(a)
    return part if null is None or not null.any() else nullable(part, null)


def cage_rows(table: Any, *, pieces: bool = True, end: bytes = b",") -> bytes:
    """The cages of a (small) table as JSON objects, each followed by ``end``: ``{"cage_id", "d_plus" |
    "d_minus", "margin", "grasp": {"u", "v", "separation"}, "pieces"}`` (without ``pieces`` if False)."""
    m = len(table)
    parts: list[Part] = [
        b'{"cage_id":',
        _row_texts(table.cage_id),
        b',"' + table.critical_name.encode() + b'":',
        _row_texts(table.critical),
        b',"margin":',
        _row_texts(table.margin),
        b',"grasp":{"u":',
        _row_texts(table.grasp_u),
        b',"v":',
        _row_texts(table.grasp_v),
        b',"separation":',
        _row_texts(table.separation),
    ]
    if pieces:
        parts += [b'},"pieces":[', _ragged_texts(table.piece_offsets, table.pieces), b"]}" + end]
    else:
        parts.append(b"}}" + end)
    return json_rows(parts, m)


def _chunks(table: Any, chunk: int) -> Iterator[Any]:
    for a in range(0, len(table), chunk):
        yield table[a : a + chunk]


def cages_json_array(table: Any, *, pieces: bool = True, chunk: int = CHUNK_ROWS) -> Iterator[bytes]:
    """A JSON array of the table's cages, in chunks (``b"[" ... b"]"``)."""
    yield b"["
    n = len(table)
    for a in range(0, n, chunk):
        rows = cage_rows(table[a : a + chunk], pieces=pieces)
        yield rows[:-1] if a + chunk >= n else rows
    yield b"]"


def cages_ndjson(table: Any, *, pieces: bool = True, chunk: int = CHUNK_ROWS) -> Iterator[bytes]:
    """The table's cages as NDJSON (one JSON object per line, as in a page), in chunks."""
    for part in _chunks(table, chunk):
        yield cage_rows(part, pieces=pieces, end=b"\n")


def results_json(result: Any) -> list[dict[str, Any]]:
    """A ``QueryResult`` as records in request order (``nan`` and ``-1`` become null)."""
    records: list[dict[str, Any]] = result.to_records()
    return records


def query_rows(result: Any, head: bytes = b"[", tail: bytes = b"]") -> bytes:
    """The answers of a ``QueryResult`` as a JSON array (between ``head`` and ``tail``) of ``QueryResult``
    objects of the API (NaN and cage id -1 are null), written from its columns (a few rows: from its records,
    which is quicker)."""
    m = len(result)
    if m <= SMALL_ROWS:
        return head + dumps(result.to_records())[1:-1] + tail
    parts: list[Part] = []
    for k, name in enumerate(QUERY_FIELDS):
        col = getattr(result, name)
        parts.append((b'{"' if k == 0 else b',"') + name.encode() + b'":')
        parts.append(column_texts(col, col < 0 if name.endswith("_cage_id") else None))
    parts.append(b"},")
    return json_row_ranges(parts, m, head=head, tail=tail, trim=1)[0]


def query_json(result: Any) -> bytes:
    """``{"results": [...]}`` of a ``QueryResult`` (see :func:`query_rows`)."""
    return query_rows(result, b'{"results":[', b"]}")


def query_columns(result: Any) -> dict[str, np.ndarray]:
    """The Arrow columns of a ``QueryResult`` (docs/service.md): its fields, NaN and -1 where they do not apply."""
    return {name: np.asarray(getattr(result, name)) for name in QUERY_FIELDS}


def _choice(texts: Sequence[bytes], index: np.ndarray) -> tuple[bytes, np.ndarray, np.ndarray]:
    """A part whose row k is ``texts[index[k]]``."""
    ends = np.cumsum([len(t) for t in texts])
    starts = ends - [len(t) for t in texts]
    i = np.clip(index, 0, len(texts) - 1)
    return b"".join(texts), starts[i], ends[i]


def _verdict_part(v: Any) -> tuple[bytes, np.ndarray, np.ndarray]:
    """Per path, the JSON object of one problem's verdict (``PathVerdicts.to_records`` rows), as a part."""
    m = len(v)
    no_violation = v.violation_segment < 0
    reasons = _choice([orjson.dumps(r) for r in v.reasons], v.violation_reason.astype(np.int64))
    violation = json_row_ranges(
        [b'{"segment":', column_texts(v.violation_segment), b',"t":', column_texts(v.violation_t),
         b',"u":', column_texts(v.violation_u), b',"v":', column_texts(v.violation_v), b',"reason":', reasons, b"}"],
        m,
    )  # fmt: skip
    where = json_row_ranges(
        [b'{"segment":', column_texts(v.min_margin_segment), b',"t":', column_texts(v.min_margin_t),
         b',"u":', column_texts(v.min_margin_u), b',"v":', column_texts(v.min_margin_v), b"}"],
        m,
    )  # fmt: skip
    return json_row_ranges(
        [b'{"caged_throughout":', column_texts(v.caged_throughout),
         b',"' + v.cage_key.encode() + b'":', column_texts(v.cage_id, v.cage_id < 0),
         b',"first_violation":', nullable(violation, no_violation),
         b',"min_margin":', column_texts(v.min_margin),
         b',"min_margin_at":', nullable(where, v.min_margin_segment < 0), b"}"],
        m,
    )  # fmt: skip


def path_rows(result: Any, head: bytes = b"[", tail: bytes = b"]") -> bytes:
    """The verdicts of a ``PathCheckResult`` as a JSON array (between ``head`` and ``tail``) of objects
    ``{"collision_free", "squeeze", "stretch"}`` (the rows of ``PathCheckResult.to_records``), written from its
    columns."""
    m = len(result)
    if m <= SMALL_ROWS:
        return head + dumps(result.to_records())[1:-1] + tail
    parts: list[Part] = [b'{"collision_free":', column_texts(result.collision_free)]
    for name in ("squeeze", "stretch"):
        v = getattr(result, name)
        parts += [b',"' + name.encode() + b'":', _verdict_part(v) if v is not None else b"null"]
    parts.append(b"},")
    return json_row_ranges(parts, m, head=head, tail=tail, trim=1)[0]


def paths_json(result: Any) -> bytes:
    """``{"results": [...]}`` of a ``PathCheckResult`` (see :func:`path_rows`)."""
    return path_rows(result, b'{"results":[', b"]}")


def path_columns(result: Any) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The Arrow columns of a ``PathCheckResult`` (``PathCheckResult.columns()``: flat, points as ``_x``/``_y``,
    NaN and -1 where they do not apply) and the schema metadata naming the reason codes."""
    meta = {f"{name}_reasons": ",".join(REASON_NAMES[name]) for name in ("squeeze", "stretch")}
    return dict(result.columns()), meta


# ----------------------------------------------------------------------------------------------- parsing
_gc_lock = threading.Lock()
_gc_pauses = 0
_gc_was_enabled = True


@contextlib.contextmanager
def paused_gc() -> Iterator[None]:
    """Python's cyclic garbage collector off while a large JSON document becomes Python objects (and back
    on after, unless it was off before): parsing 100,000 configurations makes 300,000 lists, whose
    allocations start collections that walk the whole heap again and again (bench/bench_service.py: 70 ms for
    ``orjson.loads`` with it paused, 130-380 ms without). Nested and concurrent pauses are counted."""
    global _gc_pauses, _gc_was_enabled
    with _gc_lock:
        if _gc_pauses == 0:
            _gc_was_enabled = gc.isenabled()
            gc.disable()
        _gc_pauses += 1
    try:
        yield
    finally:
        with _gc_lock:
            _gc_pauses -= 1
            if _gc_pauses == 0 and _gc_was_enabled:
                gc.enable()


_NUMBERS = b"0123456789.,-+eE[] \n\t\r"  # the bytes of JSON numbers, of arrays and of whitespace


def _fast_doc(body: bytes, key: str | None) -> Any:
    """The parsed JSON of a body ``{key: <nested arrays of numbers>}``, or None when it is anything else (then
    the body is validated by its model, which names what is wrong). With ``key`` None, any body without
    booleans and nulls (its strings are checked by the caller)."""
    if key is not None:
        if body.translate(None, _NUMBERS) != ('{"' + key + '":}').encode().translate(None, _NUMBERS):
            return None
    elif b"true" in body or b"false" in body or b"null" in body:
        return None
    try:
        return orjson.loads(body)
    except orjson.JSONDecodeError:
        return None


def _large(body: bytes) -> contextlib.AbstractContextManager[None]:
    """``paused_gc()`` for a large body (parsing a small one makes too few objects to matter)."""
    return paused_gc() if len(body) > 1 << 16 else contextlib.nullcontext()


def _fast_array(value: Any, shape: tuple[int, int]) -> np.ndarray | None:
    """``value`` (nested lists of numbers, checked free of strings, booleans and nulls) as a float64 array of
    ``(n, *shape)``, n >= 1, finite; None when it is anything else. The lengths are checked level by level and
    the numbers read by one ``np.fromiter`` over the flattened lists (2-3 times quicker than ``np.array`` on
    the nested lists, which discovers the shape element by element)."""
    a, b = shape
    if not isinstance(value, list) or not value:
        return None
    try:
        if set(map(len, value)) != {a}:
            return None
        points = list(itertools.chain.from_iterable(value))
        if set(map(len, points)) != {b}:
            return None
        flat = np.fromiter(itertools.chain.from_iterable(points), dtype=np.float64, count=len(points) * b)
    except (TypeError, ValueError):
        return None
    arr = flat.reshape(len(value), a, b)
    return arr if np.isfinite(arr).all() else None


def _validated(model: Any, body: bytes) -> Any:
    from pydantic import ValidationError  # here, not at the top: `caging solve` writes cages without pydantic

    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None


def check_batch_size(n: int, max_batch: int) -> None:
    """A 422 ``limit_exceeded`` (``batch_size``) for a batch of more than ``max_batch`` configurations."""
    if n > max_batch:
        raise ApiError(
            422,
            "limit_exceeded",
            f"batch size is {n}, more than the limit of {max_batch}",
            limit="batch_size",
            value=n,
            maximum=max_batch,
        )


def parse_configurations(body: bytes, max_batch: int, dim: int = 2) -> np.ndarray:
    """Validate a ``QueryIn`` body (``MeshQueryIn`` for ``dim`` 3) and return its configurations as a
    ``(N, 2, dim)`` float64 array.

    Raises ``ApiError`` (422) naming the offending position for malformed JSON, wrong types (points of another
    dimension: ``configurations[i][j]``), non-finite numbers, and a batch larger than ``max_batch`` (the limit
    is named in the body). A body of numbers only is read by orjson and numpy; anything else by its model.
    """
    with _large(body):
        doc = _fast_doc(body, "configurations")
        arr = None
        if isinstance(doc, dict) and list(doc) == ["configurations"]:
            arr = _fast_array(doc["configurations"], (2, dim))
        del doc
    if arr is None:
        from service.schemas import MeshQueryIn, QueryIn  # the models only where a body is not plain numbers

        batch = _validated(MeshQueryIn if dim == 3 else QueryIn, body)
        arr = np.asarray(batch.configurations, dtype=np.float64).reshape(-1, 2, dim)
    check_batch_size(len(arr), max_batch)
    return arr


def parse_object_queries(body: bytes, max_batch: int, max_objects: int) -> list[tuple[str, Any]]:
    """See :func:`_parse_object_queries` (with the garbage collector paused for a large body)."""
    with _large(body):
        return _parse_object_queries(body, max_batch, max_objects)


def _parse_object_queries(body: bytes, max_batch: int, max_objects: int) -> list[tuple[str, Any]]:
    """The ``(object_id, configurations)`` of a ``MultiQueryIn`` body, in request order: configurations as an
    (N, 2, D) float64 array, D = 2 or 3 (checked against each object's dimension later), or the ``ApiError``
    of that object's batch when its points mix dimensions. The batch limit is
    on all the configurations together; ``max_objects`` on the objects."""
    doc = _fast_doc(body, None)  # the quotes are counted below, when the number of objects is known
    items = doc.get("objects") if isinstance(doc, dict) and list(doc) == ["objects"] else None
    out: list[tuple[str, Any]] | None = None
    if isinstance(items, list) and body.count(b'"') == 2 + 6 * len(items):
        out = []
        for item in items:
            if not (isinstance(item, dict) and set(item) == {"object_id", "configurations"}):
                out = None
                break
            configs = item["configurations"]
            arr = _fast_array(configs, (2, 2))
            arr = _fast_array(configs, (2, 3)) if arr is None else arr
            if arr is None or not isinstance(item["object_id"], str):
                out = None
                break
            out.append((item["object_id"], arr))
    if out is None:
        from service.schemas import MultiQueryIn

        parsed = _validated(MultiQueryIn, body)
        out = [(o.object_id, _same_dimension(o.configurations)) for o in parsed.objects]
    if len(out) > max_objects:
        raise ApiError(
            422,
            "limit_exceeded",
            f"objects is {len(out)}, more than the limit of {max_objects}",
            limit="objects",
            value=len(out),
            maximum=max_objects,
        )
    check_batch_size(sum(len(a) for _, a in out if isinstance(a, np.ndarray)), max_batch)
    return out


def _same_dimension(configurations: list[Any]) -> Any:
    """Validated configurations as an (N, 2, D) array, or the 422 (an ``ApiError``, answered for that object
    alone) when their points do not all have the same number of coordinates."""
    dims = {len(p) for c in configurations for p in c}
    if len(dims) > 1:
        first = len(configurations[0][0])
        i = next(i for i, c in enumerate(configurations) if len(c[0]) != first or len(c[1]) != first)
        return ApiError(
            422,
            "invalid_request",
            f"configurations[{i}]: points of {first} and of other numbers of coordinates in one object's batch",
            index=i,
        )
    return np.asarray(configurations, dtype=np.float64)


def _paths_limits(n_paths: int, n_waypoints: int, max_paths: int, max_waypoints: int) -> None:
    for limit, value, maximum in (("paths", n_paths, max_paths), ("path_waypoints", n_waypoints, max_waypoints)):
        if value > maximum:
            raise ApiError(
                422,
                "limit_exceeded",
                f"{limit} is {value}, more than the limit of {maximum}",
                limit=limit,
                value=value,
                maximum=maximum,
            )


def parse_paths(body: bytes, max_paths: int, max_waypoints: int) -> tuple[np.ndarray, np.ndarray]:
    """See :func:`_parse_paths` (with the garbage collector paused for a large body)."""
    with _large(body):
        return _parse_paths(body, max_paths, max_waypoints)


def _parse_paths(body: bytes, max_paths: int, max_waypoints: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate a ``PathsIn`` body: the waypoints of every path as one (S, 2, 2) float64 array and the path
    offsets (P + 1,) (path i owns waypoints ``offsets[i]:offsets[i + 1]``). A 422 names the path and the
    waypoint (``paths[i][k]``) of what is wrong, or the limit (``paths``, ``path_waypoints``) exceeded."""
    doc = _fast_doc(body, "paths")
    paths = doc.get("paths") if isinstance(doc, dict) and list(doc) == ["paths"] else None
    W = None
    if isinstance(paths, list) and paths and all(isinstance(p, list) and p for p in paths):
        sizes = np.fromiter(map(len, paths), dtype=np.int64, count=len(paths))
        _paths_limits(len(paths), int(sizes.sum()), max_paths, max_waypoints)
        W = _fast_array(list(itertools.chain.from_iterable(paths)), (2, 2))
    if W is None:
        from service.schemas import PathsIn

        parsed = _validated(PathsIn, body)
        sizes = np.array([len(p) for p in parsed.paths], dtype=np.int64)
        _paths_limits(len(sizes), int(sizes.sum()), max_paths, max_waypoints)
        W = np.asarray([w for p in parsed.paths for w in p], dtype=np.float64).reshape(-1, 2, 2)
    return np.ascontiguousarray(W), np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


def check_path_arrays(W: np.ndarray, offsets: np.ndarray, max_paths: int, max_waypoints: int) -> None:
    """The limits and the values of paths given as arrays (the Arrow body): a 422 naming the limit, or the
    path and the waypoint of a non-finite coordinate."""
    _paths_limits(len(offsets) - 1, len(W), max_paths, max_waypoints)
    bad = np.flatnonzero(~np.isfinite(W).all(axis=(1, 2)))
    if len(bad):
        path = int(np.searchsorted(offsets, bad[0], side="right") - 1)
        waypoint = int(bad[0] - offsets[path])
        raise ApiError(
            422,
            "invalid_configuration",
            f"paths[{path}][{waypoint}]: coordinates must be finite (no NaN or inf)",
            path=path,
            waypoint=waypoint,
        )


def cage_columns(table: Any, *, pieces: bool = True) -> dict[str, Any]:
    """The Arrow columns of a table (see docs/service.md): ``cage_id``, ``d_plus`` | ``d_minus``, ``margin``,
    ``grasp_u``, ``grasp_v``, ``separation`` and, with ``pieces``, ``pieces`` as a list column."""
    from service.columnar import Ragged

    cols: dict[str, Any] = table.columns(pieces=False)
    if pieces:
        cols["pieces"] = Ragged(table.piece_offsets, table.pieces)
    return cols


def cages_arrow(
    table: Any, *, pieces: bool = True, chunk: int = ARROW_ROWS, metadata: dict[str, str] | None = None
) -> Iterator[bytes]:
    """The table's cages as an Arrow IPC stream, one record batch per ``chunk`` cages; the schema's metadata
    has ``kind`` (``maximal`` / ``minimal``) and ``total`` (the number of cages) besides ``metadata``."""
    from service.columnar import write_stream

    meta = {"kind": str(table.kind), "total": str(len(table)), **(metadata or {})}
    batches = (cage_columns(table[a : a + chunk], pieces=pieces) for a in range(0, max(len(table), 1), chunk))
    return write_stream(batches, meta)
