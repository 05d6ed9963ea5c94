"""The blob store: immutable byte strings by key — an object's canonical geometry and its solver artifact.

``DirectoryBlobs`` writes files atomically (temp file + fsync + rename) and memory-maps them on load (the
embedded mode, or a directory shared by the scale-out services); ``RedisBlobs`` keeps them in Redis
(nothing shared but Redis). Every call runs under the store's ``Guard``: an unreachable backend is
``Unavailable`` (503).
"""

from __future__ import annotations

import mmap
import os
import re
import tempfile
from abc import ABC, abstractmethod
from pathlib import Path
from typing import TYPE_CHECKING

from service.availability import Guard, guarded, redis_errors

if TYPE_CHECKING:
    import redis

__all__ = ["Blobs", "DirectoryBlobs", "RedisBlobs"]

_BLOB_KEY = re.compile(r"[0-9a-f]{64}\.[a-z]+(\.[a-z]+)?")


class Blobs(ABC):
    """Immutable byte strings by key; ``open`` returns a buffer (memory-mapped where the backend can)."""

    guard: Guard

    @abstractmethod
    def put(self, key: str, data: bytes) -> None: ...

    @abstractmethod
    def open(self, key: str) -> bytes | mmap.mmap | None: ...

    @abstractmethod
    def delete(self, key: str) -> None: ...

    @abstractmethod
    def ping(self) -> None: ...


class DirectoryBlobs(Blobs):
    """Files under ``root/<2 hex>/<key>``, written to a temp file, fsynced and renamed into place."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.guard = Guard("store", "data directory", (OSError,), cooldown=0.0)
        root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        if not _BLOB_KEY.fullmatch(key):
            raise ValueError(f"not a blob key: {key!r}")
        return self.root / key[:2] / key

    @guarded
    def put(self, key: str, data: bytes) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)

    @guarded
    def open(self, key: str) -> bytes | mmap.mmap | None:
        try:
            with open(self._path(key), "rb") as f:
                if os.fstat(f.fileno()).st_size == 0:
                    return b""
                return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except FileNotFoundError:
            return None

    @guarded
    def delete(self, key: str) -> None:
        self._path(key).unlink(missing_ok=True)

    @guarded
    def ping(self) -> None:
        if not os.access(self.root, os.R_OK | os.W_OK | os.X_OK):
            raise PermissionError(f"data directory {self.root} is not writable")


class RedisBlobs(Blobs):
    """Blobs as Redis strings under ``{prefix}:blob:{key}`` (no shared filesystem needed)."""

    def __init__(self, client: redis.Redis, prefix: str, guard: Guard | None = None) -> None:
        self.redis = client
        self.prefix = prefix
        self.guard = guard or Guard("store", "Redis", redis_errors())

    @guarded
    def put(self, key: str, data: bytes) -> None:
        self.redis.set(f"{self.prefix}:blob:{key}", data)

    @guarded
    def open(self, key: str) -> bytes | None:
        data = self.redis.get(f"{self.prefix}:blob:{key}")
        return data.encode() if isinstance(data, str) else data

    @guarded
    def delete(self, key: str) -> None:
        self.redis.delete(f"{self.prefix}:blob:{key}")

    @guarded
    def ping(self) -> None:
        self.redis.ping()
