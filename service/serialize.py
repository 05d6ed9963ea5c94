"""The JSON vocabulary shared by the HTTP API and the CLI: cages, query results, configuration batches.

Duck-typed over the solver's result objects (docs/architecture.md), so importing it costs no solver import.

Cages are written from the table's numpy columns, never from per-cage dicts: orjson turns each whole column
into JSON text at once, the text of every row's value is located in it with numpy, and the rows are
assembled by one vectorized gather of byte ranges (:func:`json_rows`). Large lists are written in chunks
of ``CHUNK_ROWS`` cages, so memory stays bounded whatever the number of cages.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import orjson

from service.errors import ApiError, validation_error

__all__ = [
    "CHUNK_ROWS",
    "NDJSON",
    "json_rows",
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


def json_rows(parts: Sequence[Part], m: int) -> bytes:
    """``m`` rows of text, row k the concatenation of every part's row-k text, in one vectorized gather."""
    if m == 0:
        return b""
    starts = np.empty((m, len(parts)), dtype=np.int64)
    lengths = np.empty((m, len(parts)), dtype=np.int64)
    sources = []
    base = 0
    for j, part in enumerate(parts):
        if isinstance(part, bytes):
            starts[:, j], lengths[:, j] = base, len(part)
            text = part
        else:
            text, s, e = part
            starts[:, j], lengths[:, j] = base + s, e - s
        sources.append(text)
        base += len(text)
    source = np.frombuffer(b"".join(sources), dtype=np.uint8)
    flat = lengths.ravel()
    out_start = np.cumsum(flat) - flat
    index = np.arange(int(flat.sum()), dtype=np.int64) + np.repeat(starts.ravel() - out_start, flat)
    return source[index].tobytes()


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


def parse_configurations(body: bytes, max_batch: int, dim: int = 2) -> np.ndarray:
    """Validate a ``QueryIn`` body (``MeshQueryIn`` for ``dim`` 3) and return its configurations as a
    ``(N, 2, dim)`` float64 array.

    Raises ``ApiError`` (422) naming the offending position for malformed JSON, wrong types (points of another
    dimension: ``configurations[i][j]``), non-finite numbers, and a batch larger than ``max_batch`` (the limit
    is named in the body).
    """
    from pydantic import ValidationError  # here, not at the top: `caging solve` writes cages without pydantic

    from service.schemas import MeshQueryIn, QueryIn

    model = MeshQueryIn if dim == 3 else QueryIn
    try:
        batch = model.model_validate_json(body)
    except ValidationError as exc:
        raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None
    n = len(batch.configurations)
    if n > max_batch:
        raise ApiError(
            422,
            "limit_exceeded",
            f"batch size is {n}, more than the limit of {max_batch}",
            limit="batch_size",
            value=n,
            maximum=max_batch,
        )
    return np.asarray(batch.configurations, dtype=np.float64).reshape(n, 2, dim)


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
