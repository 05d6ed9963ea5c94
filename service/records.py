"""The record index: one JSON record per uploaded object, and the leases of the running worker services.

Two backends: ``SqliteIndex`` (one local file, the embedded default) and ``RedisIndex`` (the scale-out mode).
Both offer an atomic read-modify-write of a record, the conditional helpers built on it, and the
*consumer leases* — one small document per worker service, renewed every second or so — from which the
reaper tells a dead worker service from a live one and ``/readyz`` tells whether any worker is alive.
Every call runs under the index's ``Guard``: an unreachable index is ``Unavailable`` (503), not a 500.
Records are JSON, never pickle.
"""

from __future__ import annotations

import dataclasses
import os
import sqlite3
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson

from service.availability import Guard, guarded, redis_errors

if TYPE_CHECKING:
    import redis

__all__ = ["STATES", "ACTIVE_STATES", "ObjectRecord", "Index", "SqliteIndex", "RedisIndex"]

STATES = ("queued", "running", "ready", "failed")
ACTIVE_STATES = ("queued", "running")


@dataclasses.dataclass(frozen=True)
class ObjectRecord:
    """What the service knows about one uploaded object and its precompute job.

    ``worker`` is the ``host:pid`` of the process computing it, ``consumer`` the id of the worker service
    (the huey consumer) that process belongs to, whose lease says whether it is alive.
    """

    object_id: str
    state: str
    n_vertices: int
    n_polygons: int
    finger_radius: float
    n_holes: int = 0
    progress: float = 0.0
    stage: str = ""
    attempts: int = 0
    heartbeat: float = 0.0
    token: str = ""
    worker: str = ""
    consumer: str = ""
    error: str | None = None
    counts: dict[str, int] | None = None
    timings: dict[str, float] | None = None
    created_at: float = 0.0
    updated_at: float = 0.0
    enqueued_at: float = 0.0
    kind: str = "polygons"  # or "mesh": n_vertices, n_faces and n_bodies are the mesh's (n_polygons 0)
    n_faces: int = 0
    n_bodies: int = 0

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
    """Object records keyed by object id, with atomic read-modify-write, and the consumer leases.

    Backends implement ``_modify`` (atomic: the modifier sees the current record, or None, and returns the
    record to store, or None to leave it), ``get``, ``delete``, ``in_states``, ``count_by_state``, ``ping``
    and the three lease methods; the conditional helpers below are shared.
    """

    guard: Guard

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

    @abstractmethod
    def put_lease(self, consumer_id: str, lease: Mapping[str, Any]) -> None:
        """Write (or renew) the lease of a worker service; ``lease["beat"]`` is its time.time()."""

    @abstractmethod
    def leases(self) -> list[dict[str, Any]]:
        """Every lease written and not dropped, live or stale."""

    @abstractmethod
    def drop_lease(self, consumer_id: str) -> None: ...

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
        self.guard = Guard("store", "SQLite", (sqlite3.OperationalError, sqlite3.DatabaseError), cooldown=0.0)
        self._local = threading.local()
        path.parent.mkdir(parents=True, exist_ok=True)
        conn = self._conn()
        conn.execute(
            "create table if not exists objects (object_id text primary key, state text not null, doc blob not null)"
        )
        conn.execute("create index if not exists objects_state on objects (state)")
        conn.execute("create table if not exists leases (consumer_id text primary key, doc blob not null)")

    def _conn(self) -> sqlite3.Connection:
        pid, conn = getattr(self._local, "conn", (None, None))
        if conn is None or pid != os.getpid():
            conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
            conn.execute("pragma journal_mode=wal")
            conn.execute("pragma synchronous=normal")
            self._local.conn = (os.getpid(), conn)
        return conn

    @guarded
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

    @guarded
    def get(self, object_id: str) -> ObjectRecord | None:
        row = self._conn().execute("select doc from objects where object_id = ?", (object_id,)).fetchone()
        return ObjectRecord.from_json(row[0]) if row else None

    @guarded
    def delete(self, object_id: str) -> bool:
        return self._conn().execute("delete from objects where object_id = ?", (object_id,)).rowcount > 0

    @guarded
    def in_states(self, states: Iterable[str]) -> list[ObjectRecord]:
        wanted = list(states)
        marks = ",".join("?" * len(wanted))
        rows = self._conn().execute(f"select doc from objects where state in ({marks})", wanted).fetchall()
        return [ObjectRecord.from_json(r[0]) for r in rows]

    @guarded
    def count_by_state(self) -> dict[str, int]:
        rows = self._conn().execute("select state, count(*) from objects group by state").fetchall()
        counts = dict.fromkeys(STATES, 0)
        counts.update({state: n for state, n in rows})
        return counts

    @guarded
    def ping(self) -> None:
        self._conn().execute("select 1").fetchone()

    @guarded
    def put_lease(self, consumer_id: str, lease: Mapping[str, Any]) -> None:
        self._conn().execute(
            "insert or replace into leases (consumer_id, doc) values (?, ?)", (consumer_id, orjson.dumps(lease))
        )

    @guarded
    def leases(self) -> list[dict[str, Any]]:
        return [orjson.loads(r[0]) for r in self._conn().execute("select doc from leases").fetchall()]

    @guarded
    def drop_lease(self, consumer_id: str) -> None:
        self._conn().execute("delete from leases where consumer_id = ?", (consumer_id,))

    def close(self) -> None:
        pid, conn = getattr(self._local, "conn", (None, None))
        if conn is not None and pid == os.getpid():
            conn.close()
        self._local.conn = (None, None)


class RedisIndex(Index):
    """Records as JSON strings under ``{prefix}:object:{id}``, one set of ids per state, leases in a hash."""

    def __init__(self, client: redis.Redis, prefix: str, guard: Guard | None = None) -> None:
        self.redis = client
        self.prefix = prefix
        self.guard = guard or Guard("store", "Redis", redis_errors())

    def _key(self, object_id: str) -> str:
        return f"{self.prefix}:object:{object_id}"

    def _state_key(self, state: str) -> str:
        return f"{self.prefix}:state:{state}"

    @property
    def _leases_key(self) -> str:
        return f"{self.prefix}:leases"

    @guarded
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

    @guarded
    def get(self, object_id: str) -> ObjectRecord | None:
        raw = self.redis.get(self._key(object_id))
        return ObjectRecord.from_json(raw) if raw is not None else None

    @guarded
    def delete(self, object_id: str) -> bool:
        pipe = self.redis.pipeline()
        pipe.delete(self._key(object_id))
        for state in STATES:
            pipe.srem(self._state_key(state), object_id)
        return bool(pipe.execute()[0])

    @guarded
    def in_states(self, states: Iterable[str]) -> list[ObjectRecord]:
        ids = sorted(set().union(*(self.redis.smembers(self._state_key(s)) for s in states)))
        if not ids:
            return []
        raws = self.redis.mget([self._key(i.decode() if isinstance(i, bytes) else i) for i in ids])
        return [ObjectRecord.from_json(r) for r in raws if r is not None]

    @guarded
    def count_by_state(self) -> dict[str, int]:
        pipe = self.redis.pipeline()
        for state in STATES:
            pipe.scard(self._state_key(state))
        return dict(zip(STATES, (int(n) for n in pipe.execute()), strict=True))

    @guarded
    def ping(self) -> None:
        self.redis.ping()

    @guarded
    def put_lease(self, consumer_id: str, lease: Mapping[str, Any]) -> None:
        self.redis.hset(self._leases_key, consumer_id, orjson.dumps(lease))

    @guarded
    def leases(self) -> list[dict[str, Any]]:
        return [orjson.loads(v) for v in self.redis.hgetall(self._leases_key).values()]

    @guarded
    def drop_lease(self, consumer_id: str) -> None:
        self.redis.hdel(self._leases_key, consumer_id)
