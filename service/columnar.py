"""Dicts of numpy columns as Arrow IPC streams (``application/vnd.apache.arrow.stream``), written and read.

The columnar wire form of the API: numpy, pandas, polars and pyarrow users read it directly (for example
``pyarrow.ipc.open_stream(data).read_all()`` or ``polars.read_ipc_stream(data)``). Column conventions, both
ways:

- a 1-D array (numbers, booleans or strings) is a primitive column;
- an (m, d₁, …) array is a fixed-size list column (nested for more dimensions): ``grasp_u`` (m, 2) is
  ``fixed_size_list<float64>[2]``;
- a :class:`Ragged` column (``offsets`` (m+1,) into ``values``) is a list column whose items are the values'
  rows: the cages' pieces are ``list<fixed_size_list<int16>[2]>``.

:func:`write_stream` yields the stream in chunks, one record batch at a time, so an export never holds more
than a batch in memory. Built on arro3 (arro3-core, arro3-io: the Arrow C data interface in a few MB and a few
milliseconds of import; the solver does not depend on it). arro3 writes whole streams only, so each batch is
written as a one-batch stream and the pieces are spliced (the schema message once, every batch message, one
end-of-stream marker), checked against the schema message.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ARROW_STREAM", "Ragged", "Column", "write_stream", "to_stream", "read_stream"]

ARROW_STREAM = "application/vnd.apache.arrow.stream"
_EOS = b"\xff\xff\xff\xff\x00\x00\x00\x00"  # the end-of-stream marker of the IPC stream format


@dataclass(frozen=True, eq=False)
class Ragged:
    """A ragged column: row i is ``values[offsets[i]:offsets[i+1]]`` (``offsets`` has m + 1 entries)."""

    offsets: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return int(len(self.offsets) - 1)


Column = np.ndarray | Ragged


def _array(col: Column) -> Any:
    """An arro3 Array for one column (see the module's conventions); list items are non-null ``item`` fields."""
    from arro3.core import Array, DataType, Field, fixed_size_list_array, list_array

    if isinstance(col, Ragged):
        off = np.asarray(col.offsets)
        lo, hi = (int(off[0]), int(off[-1])) if len(off) else (0, 0)
        values = _array(col.values[lo:hi])
        off = off - lo if lo else off
        item = Field("item", values.type, nullable=False)
        if len(off) == 0 or off[-1] < 2**31:
            offsets, dtype = np.ascontiguousarray(off, dtype=np.int32), DataType.list(item)
        else:
            offsets, dtype = np.ascontiguousarray(off, dtype=np.int64), DataType.large_list(item)
        return list_array(Array.from_numpy(offsets), values, type=dtype)
    a = np.asarray(col)
    if a.ndim <= 1:
        return Array.from_numpy(np.ascontiguousarray(a))
    values = Array.from_numpy(np.ascontiguousarray(a).reshape(-1))
    for size in reversed(a.shape[1:]):
        item = Field("item", values.type, nullable=False)
        values = fixed_size_list_array(values, int(size), type=DataType.list(item, int(size)))
    return values


def _numpy(arr: Any) -> Column:
    """The numpy form of an arro3 Array (inverse of :func:`_array`)."""
    from arro3.core import list_flatten, list_offsets

    t = arr.type
    if t.is_fixed_size_list(t):
        shape = []
        while t.is_fixed_size_list(t):
            shape.append(int(t.list_size))
            arr = list_flatten(arr)
            t = arr.type
        flat = np.asarray(arr)
        return flat.reshape(-1, *shape)
    if t.is_list(t) or t.is_large_list(t):
        offsets = np.asarray(list_offsets(arr)).astype(np.int64)
        values = _numpy(list_flatten(arr))
        assert isinstance(values, np.ndarray), "nested ragged columns are not supported"
        return Ragged(offsets - offsets[0], values)
    return np.asarray(arr)


def _empty(t: Any) -> Column:
    """A zero-row column of Arrow type ``t``."""
    from arro3.core import Array

    if t.is_fixed_size_list(t):
        inner = _empty(t.value_type)
        assert isinstance(inner, np.ndarray), "nested ragged columns are not supported"
        return inner.reshape(0, int(t.list_size), *inner.shape[1:])
    if t.is_list(t) or t.is_large_list(t):
        inner = _empty(t.value_type)
        assert isinstance(inner, np.ndarray), "nested ragged columns are not supported"
        return Ragged(np.zeros(1, dtype=np.int64), inner)
    return np.asarray(Array([], type=t))


def _batch(columns: Mapping[str, Column], metadata: Mapping[str, str] | None) -> Any:
    from arro3.core import RecordBatch

    lengths = {name: len(col) for name, col in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"columns of one batch must have equal lengths, got {lengths}")
    return RecordBatch.from_pydict({k: _array(v) for k, v in columns.items()}, metadata=dict(metadata or {}))


def _one_batch_stream(batch: Any) -> bytes:
    from arro3.io import write_ipc_stream

    sink = io.BytesIO()
    write_ipc_stream(batch, sink, compression=None)
    return sink.getvalue()


def write_stream(batches: Iterable[Mapping[str, Column]], metadata: Mapping[str, str] | None = None) -> Iterator[bytes]:
    """Yield one Arrow IPC stream of the batches (dicts of columns with the same names and types), in chunks.

    There must be at least one batch (it may have zero rows: it gives the schema). ``metadata`` goes into the
    schema (string keys and values).
    """
    from arro3.core import RecordBatchReader

    schema_message: bytes | None = None
    for columns in batches:
        batch = _batch(columns, metadata)
        data = _one_batch_stream(batch)
        if schema_message is None:
            empty = _one_batch_stream(RecordBatchReader.from_batches(batch.schema, []))
            schema_message = empty[: -len(_EOS)]
            if not data.startswith(schema_message) or not data.endswith(_EOS):
                raise RuntimeError("unexpected Arrow IPC stream layout")
            yield data[: -len(_EOS)]
            continue
        if not data.startswith(schema_message):
            raise ValueError("every batch of a stream must have the schema of the first")
        yield data[len(schema_message) : -len(_EOS)]
    if schema_message is None:
        raise ValueError("an Arrow stream needs at least one batch (a zero-row batch gives its schema)")
    yield _EOS


def to_stream(columns: Mapping[str, Column], metadata: Mapping[str, str] | None = None) -> bytes:
    """One batch of columns as a whole Arrow IPC stream."""
    return b"".join(write_stream([columns], metadata))


def read_stream(data: Any) -> tuple[dict[str, Column], dict[str, str]]:
    """The columns of an Arrow IPC stream (its batches concatenated) and the schema's metadata.

    Accepts bytes, a memoryview or a binary file-like object.
    """
    from arro3.io import read_ipc_stream

    if isinstance(data, bytes | bytearray | memoryview):
        data = io.BytesIO(bytes(data))
    reader = read_ipc_stream(data)
    schema = reader.schema
    names = list(schema.names)
    meta = {
        (k.decode() if isinstance(k, bytes) else str(k)): (v.decode() if isinstance(v, bytes) else str(v))
        for k, v in dict(schema.metadata).items()
    }
    parts: dict[str, list[Column]] = {name: [] for name in names}
    for batch in reader:
        for name in names:
            parts[name].append(_numpy(batch[name]))
    if not any(parts.values()) and names:  # a stream without batches: empty columns of the schema's types
        return {name: _empty(schema.field(name).type) for name in names}, meta
    out: dict[str, Column] = {}
    for name in names:
        chunks = parts[name]
        if isinstance(chunks[0], Ragged):
            out[name] = _concat_ragged(chunks)  # type: ignore[arg-type]
        else:
            out[name] = np.concatenate(chunks) if len(chunks) > 1 else chunks[0]  # type: ignore[arg-type]
    return out, meta


def _concat_ragged(chunks: list[Ragged]) -> Ragged:
    if len(chunks) == 1:
        return chunks[0]
    sizes = np.cumsum([0] + [int(c.offsets[-1]) for c in chunks[:-1]])
    offsets = np.concatenate([chunks[0].offsets[:1]] + [c.offsets[1:] + s for c, s in zip(chunks, sizes, strict=True)])
    return Ragged(offsets, np.concatenate([c.values for c in chunks]))
