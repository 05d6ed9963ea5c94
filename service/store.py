"""The artifact store: object records in an index, blobs by content hash, and an LRU of loaded analyses.

Two indexes hold the per-object records (state, attempts, heartbeat, progress, results summary):
``SqliteIndex`` (one local file, the embedded default) and ``RedisIndex`` (the scale-out mode). Blobs —
the canonical geometry JSON and the solver's artifact bytes — are written atomically to a directory
(temp file + fsync + rename) and memory-mapped on load, or kept in Redis. Nothing here uses pickle: records
are JSON, artifacts are the solver's own pickle-free container.
"""

from __future__ import annotations

import dataclasses
import math
import mmap
import os
import re
import sqlite3
import tempfile
import threading
import time
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson

if TYPE_CHECKING:
    import redis

    from service.settings import Settings

__all__ = [
    "STATES",
    "ACTIVE_STATES",
    "ObjectRecord",
    "Index",
    "SqliteIndex",
    "RedisIndex",
    "Blobs",
    "DirectoryBlobs",
    "RedisBlobs",
    "Loaded",
    "Store",
    "redis_client",
]

STATES = ("queued", "running", "ready", "failed")
_BLOB_KEY = re.compile(r"[0-9a-f]{64}\.[a-z]+(\.[a-z]+)?")
ACTIVE_STATES = ("queued", "running")


@dataclasses.dataclass(frozen=True)
class ObjectRecord:
    """What the service knows about one uploaded object and its precompute job."""

    object_id: str
    state: str
    n_vertices: int
    n_polygons: int
    finger_radius: float
    progress: float = 0.0
    stage: str = ""
    attempts: int = 0
    heartbeat: float = 0.0
    token: str = ""
    worker: str = ""
    error: str | None = None
    counts: dict[str, int] | None = None
    timings: dict[str, float] | None = None
    created_at: float = 0.0
    updated_at: float = 0.0
    enqueued_at: float = 0.0

    def to_json(self) -> bytes:
        return orjson.dumps(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, data: bytes | str) -> ObjectRecord:
        raw = orjson.loads(data)
        return cls(**{f.name: raw[f.name] for f in dataclasses.fields(cls) if f.name in raw})


Modifier = Callable[[ObjectRecord | None], ObjectRecord | None]


def _matches(record: ObjectRecord, where: Mapping[str, Any]) -> bool:
    return all(getattr(record, k) == v for k, v in where.items())


class Index(ABC):
    """Object records keyed by object id, with atomic read-modify-write.

    Backends implement ``_modify`` (atomic: the modifier sees the current record, or None, and returns the
    record to store, or None to leave it), ``get``, ``delete``, ``in_states``, ``count_by_state`` and
    ``ping``; the conditional helpers below are shared.
    """

    @abstractmethod
    def _modify(self, object_id: str, modifier: Modifier) -> ObjectRecord | None: ...

    @abstractmethod
    def get(self, object_id: str) -> ObjectRecord | None: ...

    @abstractmethod
    def delete(self, object_id: str) -> bool: ...

    @abstractmethod
    def in_states(self, states: Iterable[str]) -> list[ObjectRecord]: ...

    @abstractmethod
    def count_by_state(self) -> dict[str, int]: ...

    @abstractmethod
    def ping(self) -> None: ...

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release connections held by this process."""

    def create(self, record: ObjectRecord) -> bool:
        """Insert ``record`` unless its id exists; True when this call created it."""
        return self._modify(record.object_id, lambda old: record if old is None else None) is not None

    def update(
        self, object_id: str, changes: Mapping[str, Any], where: Mapping[str, Any] | None = None
    ) -> ObjectRecord | None:
        """Apply ``changes`` if the record exists and matches ``where`` (field equality); the new record or None."""
        conditions = where or {}

        def modify(old: ObjectRecord | None) -> ObjectRecord | None:
            if old is None or not _matches(old, conditions):
                return None
            return dataclasses.replace(old, **changes, updated_at=time.time())

        return self._modify(object_id, modify)


class SqliteIndex(Index):
    """Records in one SQLite file (WAL mode), one connection per process and thread."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._local = threading.local()
        path.parent.mkdir(parents=True, exist_ok=True)
        conn = self._conn()
        conn.execute(
            "create table if not exists objects (object_id text primary key, state text not null, doc blob not null)"
        )
        conn.execute("create index if not exists objects_state on objects (state)")

    def _conn(self) -> sqlite3.Connection:
        pid, conn = getattr(self._local, "conn", (None, None))
        if conn is None or pid != os.getpid():
            conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
            conn.execute("pragma journal_mode=wal")
            conn.execute("pragma synchronous=normal")
            self._local.conn = (os.getpid(), conn)
        return conn

    def _modify(self, object_id: str, modifier: Modifier) -> ObjectRecord | None:
        conn = self._conn()
        conn.execute("begin immediate")
        try:
            row = conn.execute("select doc from objects where object_id = ?", (object_id,)).fetchone()
            new = modifier(ObjectRecord.from_json(row[0]) if row else None)
            if new is not None:
                conn.execute(
                    "insert or replace into objects (object_id, state, doc) values (?, ?, ?)",
                    (object_id, new.state, new.to_json()),
                )
            conn.execute("commit")
        except BaseException:
            conn.execute("rollback")
            raise
        return new

    def get(self, object_id: str) -> ObjectRecord | None:
        row = self._conn().execute("select doc from objects where object_id = ?", (object_id,)).fetchone()
        return ObjectRecord.from_json(row[0]) if row else None

    def delete(self, object_id: str) -> bool:
        return self._conn().execute("delete from objects where object_id = ?", (object_id,)).rowcount > 0

    def in_states(self, states: Iterable[str]) -> list[ObjectRecord]:
        wanted = list(states)
        marks = ",".join("?" * len(wanted))
        rows = self._conn().execute(f"select doc from objects where state in ({marks})", wanted).fetchall()
        return [ObjectRecord.from_json(r[0]) for r in rows]

    def count_by_state(self) -> dict[str, int]:
        rows = self._conn().execute("select state, count(*) from objects group by state").fetchall()
        counts = dict.fromkeys(STATES, 0)
        counts.update({state: n for state, n in rows})
        return counts

    def ping(self) -> None:
        self._conn().execute("select 1").fetchone()

    def close(self) -> None:
        pid, conn = getattr(self._local, "conn", (None, None))
        if conn is not None and pid == os.getpid():
            conn.close()
        self._local.conn = (None, None)


def redis_client(url: str) -> redis.Redis:
    """A Redis client for ``url`` (redis-py resets its pool in forked children)."""
    import redis as redis_lib

    return redis_lib.Redis.from_url(url, socket_timeout=10, socket_connect_timeout=5, health_check_interval=30)


class RedisIndex(Index):
    """Records as JSON strings under ``{prefix}:object:{id}``, plus one set of ids per state."""

    def __init__(self, client: redis.Redis, prefix: str) -> None:
        self.redis = client
        self.prefix = prefix

    def _key(self, object_id: str) -> str:
        return f"{self.prefix}:object:{object_id}"

    def _state_key(self, state: str) -> str:
        return f"{self.prefix}:state:{state}"

    def _modify(self, object_id: str, modifier: Modifier) -> ObjectRecord | None:
        import redis as redis_lib

        key = self._key(object_id)
        with self.redis.pipeline() as pipe:
            while True:
                try:
                    pipe.watch(key)
                    raw = pipe.get(key)
                    old = ObjectRecord.from_json(raw) if raw is not None else None
                    new = modifier(old)
                    if new is None:
                        pipe.unwatch()
                        return None
                    pipe.multi()
                    pipe.set(key, new.to_json())
                    if old is not None and old.state != new.state:
                        pipe.srem(self._state_key(old.state), object_id)
                    pipe.sadd(self._state_key(new.state), object_id)
                    pipe.execute()
                    return new
                except redis_lib.WatchError:
                    continue

    def get(self, object_id: str) -> ObjectRecord | None:
        raw = self.redis.get(self._key(object_id))
        return ObjectRecord.from_json(raw) if raw is not None else None

    def delete(self, object_id: str) -> bool:
        pipe = self.redis.pipeline()
        pipe.delete(self._key(object_id))
        for state in STATES:
            pipe.srem(self._state_key(state), object_id)
        return bool(pipe.execute()[0])

    def in_states(self, states: Iterable[str]) -> list[ObjectRecord]:
        ids = sorted(set().union(*(self.redis.smembers(self._state_key(s)) for s in states)))
        if not ids:
            return []
        raws = self.redis.mget([self._key(i.decode() if isinstance(i, bytes) else i) for i in ids])
        return [ObjectRecord.from_json(r) for r in raws if r is not None]

    def count_by_state(self) -> dict[str, int]:
        pipe = self.redis.pipeline()
        for state in STATES:
            pipe.scard(self._state_key(state))
        return dict(zip(STATES, (int(n) for n in pipe.execute()), strict=True))

    def ping(self) -> None:
        self.redis.ping()


class Blobs(ABC):
    """Immutable byte strings by key; ``open`` returns a buffer (memory-mapped where the backend can)."""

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
        root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        if not _BLOB_KEY.fullmatch(key):
            raise ValueError(f"not a blob key: {key!r}")
        return self.root / key[:2] / key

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

    def open(self, key: str) -> bytes | mmap.mmap | None:
        try:
            with open(self._path(key), "rb") as f:
                if os.fstat(f.fileno()).st_size == 0:
                    return b""
                return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except FileNotFoundError:
            return None

    def delete(self, key: str) -> None:
        self._path(key).unlink(missing_ok=True)

    def ping(self) -> None:
        if not os.access(self.root, os.R_OK | os.W_OK | os.X_OK):
            raise OSError(f"data directory {self.root} is not writable")


class RedisBlobs(Blobs):
    """Blobs as Redis strings under ``{prefix}:blob:{key}`` (no shared filesystem needed)."""

    def __init__(self, client: redis.Redis, prefix: str) -> None:
        self.redis = client
        self.prefix = prefix

    def put(self, key: str, data: bytes) -> None:
        self.redis.set(f"{self.prefix}:blob:{key}", data)

    def open(self, key: str) -> bytes | None:
        data = self.redis.get(f"{self.prefix}:blob:{key}")
        return data.encode() if isinstance(data, str) else data

    def delete(self, key: str) -> None:
        self.redis.delete(f"{self.prefix}:blob:{key}")

    def ping(self) -> None:
        self.redis.ping()


@dataclasses.dataclass
class Loaded:
    """A loaded analysis, the buffer it reads from, and responses already serialised for it."""

    analysis: Any
    buffer: bytes | mmap.mmap
    rendered: dict[str, bytes] = dataclasses.field(default_factory=dict)
    checked_at: float = -math.inf  # time.monotonic() when its record was last seen ready


class Store:
    """Records, geometry and artifacts of objects, and an in-process LRU of loaded analyses."""

    def __init__(self, index: Index, blobs: Blobs, cache_size: int = 32) -> None:
        self.index = index
        self.blobs = blobs
        self.cache_size = cache_size
        self.cache_hits = 0
        self.cache_misses = 0
        self._cache: OrderedDict[str, Loaded] = OrderedDict()
        self._lock = threading.Lock()

    @classmethod
    def from_settings(cls, settings: Settings) -> Store:
        """The embedded store (SQLite + directory) or, with a Redis URL, the scale-out one."""
        blobs: Blobs
        index: Index
        if settings.redis_url is None:
            index = SqliteIndex(settings.data_dir / "index.sqlite3")
            blobs = DirectoryBlobs(settings.data_dir / "blobs")
        else:
            client = redis_client(settings.redis_url)
            index = RedisIndex(client, settings.redis_prefix)
            if settings.artifacts == "redis":
                blobs = RedisBlobs(client, settings.redis_prefix)
            else:
                blobs = DirectoryBlobs(settings.data_dir / "blobs")
        return cls(index, blobs, settings.cache_size)

    @staticmethod
    def _geometry_key(object_id: str) -> str:
        return f"{object_id}.geometry.json"

    @staticmethod
    def _artifact_key(object_id: str) -> str:
        return f"{object_id}.analysis"

    def put_geometry(self, object_id: str, polygons: list[list[list[float]]], finger_radius: float) -> None:
        """Store the canonical geometry of an object (JSON) before its job is enqueued."""
        doc = {"polygons": polygons, "finger_radius": finger_radius}
        self.blobs.put(self._geometry_key(object_id), orjson.dumps(doc))

    def get_geometry(self, object_id: str) -> tuple[list[list[list[float]]], float]:
        data = self.blobs.open(self._geometry_key(object_id))
        if data is None:
            raise FileNotFoundError(f"no geometry stored for object {object_id}")
        doc = orjson.loads(bytes(data))
        return doc["polygons"], float(doc["finger_radius"])

    def put_artifact(self, object_id: str, data: bytes) -> None:
        self.blobs.put(self._artifact_key(object_id), data)

    def cached(self, object_id: str) -> Loaded | None:
        """The loaded analysis from the LRU (a hit), or None."""
        with self._lock:
            entry = self._cache.get(object_id)
            if entry is not None:
                self._cache.move_to_end(object_id)
                self.cache_hits += 1
            return entry

    def load(self, object_id: str) -> Loaded:
        """Load (memory-mapped) the artifact of an object into the LRU (a miss)."""
        buffer = self.blobs.open(self._artifact_key(object_id))
        if buffer is None:
            raise FileNotFoundError(f"no artifact stored for object {object_id}")
        import solver

        entry = Loaded(solver.Analysis.from_bytes(buffer), buffer)
        with self._lock:
            self.cache_misses += 1
            entry = self._cache.setdefault(object_id, entry)
            self._cache.move_to_end(object_id)
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return entry

    def evict(self, object_id: str) -> None:
        with self._lock:
            self._cache.pop(object_id, None)

    def delete(self, object_id: str) -> bool:
        """Forget an object: its record, blobs and cache entry. True when a record existed."""
        existed = self.index.delete(object_id)
        self.evict(object_id)
        self.blobs.delete(self._artifact_key(object_id))
        self.blobs.delete(self._geometry_key(object_id))
        return existed

    def ping(self) -> None:
        self.index.ping()
        self.blobs.ping()

    def close(self) -> None:
        self.index.close()
