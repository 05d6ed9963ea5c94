"""A pickle-free container for named numpy arrays and a JSON header, laid out so it can be memory-mapped.

Layout: ``MAGIC`` (8 bytes), header length (8 bytes, little endian), the UTF-8 JSON header, then every
array's raw bytes at a 64-byte aligned offset. Loading from a ``bytes``/``mmap`` is zero-copy: arrays are
read-only views of the buffer. Only plain numeric and boolean dtypes are accepted.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from .errors import ArtifactError

__all__ = ["dump", "load", "MAGIC"]

MAGIC = b"CAGEART1"
_ALIGN = 64
_KINDS = {"b", "i", "u", "f"}


def dump(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> bytes:
    """Serialize ``meta`` (JSON-able) and ``arrays`` into one buffer."""
    entries = []
    blobs = []
    offset = 0
    for name, arr in arrays.items():
        a = np.ascontiguousarray(arr)
        if a.dtype.kind not in _KINDS:
            raise ArtifactError(f"array {name!r} has unsupported dtype {a.dtype}")
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        offset = -(-offset // _ALIGN) * _ALIGN
        entries.append({"name": name, "dtype": a.dtype.str, "shape": list(a.shape), "offset": offset})
        blobs.append((offset, a.tobytes()))
        offset += a.nbytes
    header = json.dumps({"meta": meta, "arrays": entries}, separators=(",", ":")).encode()
    start = -(-(16 + len(header)) // _ALIGN) * _ALIGN
    out = bytearray(start + offset)
    out[:8] = MAGIC
    out[8:16] = struct.pack("<Q", len(header))
    out[16 : 16 + len(header)] = header
    for off, blob in blobs:
        out[start + off : start + off + len(blob)] = blob
    return bytes(out)


def load(buf: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a buffer written by :func:`dump`; arrays are views into ``buf`` (no copy)."""
    mv = memoryview(buf)
    if len(mv) < 16 or bytes(mv[:8]) != MAGIC:
        raise ArtifactError("not a caging artifact (bad magic)")
    (hlen,) = struct.unpack("<Q", mv[8:16])
    if 16 + hlen > len(mv):
        raise ArtifactError("truncated artifact header")
    try:
        header = json.loads(bytes(mv[16 : 16 + hlen]))
    except ValueError as exc:
        raise ArtifactError(f"corrupt artifact header: {exc}") from None
    start = -(-(16 + hlen) // _ALIGN) * _ALIGN
    arrays = {}
    for e in header["arrays"]:
        dt = np.dtype(e["dtype"])
        if dt.kind not in _KINDS:
            raise ArtifactError(f"array {e['name']!r} has unsupported dtype {dt}")
        count = int(np.prod(e["shape"], dtype=np.int64))
        off = start + int(e["offset"])
        if off + count * dt.itemsize > len(mv):
            raise ArtifactError(f"array {e['name']!r} runs past the end of the artifact")
        arrays[e["name"]] = np.frombuffer(mv, dtype=dt, count=count, offset=off).reshape(e["shape"])
    return header["meta"], arrays
