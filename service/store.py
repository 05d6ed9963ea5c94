"""The store: the record index, the blob store and the cache of loaded analyses, put together.

``Store.from_settings`` builds the embedded store (``SqliteIndex`` + ``DirectoryBlobs``) or, with a Redis
URL, the scale-out one (``RedisIndex`` + ``DirectoryBlobs`` or ``RedisBlobs``) sharing one Redis client with
short timeouts and one ``Guard``. The parts live in ``service.records``, ``service.blobs`` and
``service.cache``; this module names the blobs of an object and loads its artifact. Nothing here uses
pickle: records are JSON, artifacts are the solver's own pickle-free container.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import orjson

from service.availability import Guard, redis_errors
from service.blobs import Blobs, DirectoryBlobs, RedisBlobs
from service.cache import AnalysisCache, Loaded
from service.records import ACTIVE_STATES, STATES, Index, ObjectRecord, RedisIndex, SqliteIndex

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


def redis_client(url: str, timeout: float = 1.0, *, read_timeout: float = 0.0) -> redis.Redis:
    """A Redis client for ``url`` that gives up after ``timeout`` seconds, without retrying.

    Connecting and every command wait at most ``timeout`` (plus ``read_timeout`` for blocking reads), so a
    Redis that refuses or never answers costs a bounded time; the guards retry later, not the client.
    redis-py resets its pool in forked children.
    """
    import redis as redis_lib
    from redis.backoff import NoBackoff
    from redis.retry import Retry

    return redis_lib.Redis.from_url(
        url,
        socket_timeout=timeout + read_timeout,
        socket_connect_timeout=timeout,
        retry=Retry(NoBackoff(), 0),
        health_check_interval=30,
    )


class Store:
    """Records, geometry and artifacts of objects, and an in-process LRU of loaded analyses."""

    def __init__(self, index: Index, blobs: Blobs, cache_size: int = 32) -> None:
        self.index = index
        self.blobs = blobs
        self.cache = AnalysisCache(cache_size)

    @classmethod
    def from_settings(cls, settings: Settings) -> Store:
        """The embedded store (SQLite + directory) or, with a Redis URL, the scale-out one."""
        blobs: Blobs
        index: Index
        if settings.redis_url is None:
            index = SqliteIndex(settings.data_dir / "index.sqlite3")
            blobs = DirectoryBlobs(settings.data_dir / "blobs")
        else:
            client = redis_client(settings.redis_url, settings.redis_timeout)
            guard = Guard("store", "Redis", redis_errors(), cooldown=settings.retry_after)
            index = RedisIndex(client, settings.redis_prefix, guard)
            if settings.artifacts == "redis":
                blobs = RedisBlobs(client, settings.redis_prefix, guard)
            else:
                blobs = DirectoryBlobs(settings.data_dir / "blobs")
        return cls(index, blobs, settings.cache_size)

    @property
    def cache_hits(self) -> int:
        return self.cache.hits

    @property
    def cache_misses(self) -> int:
        return self.cache.misses

    @staticmethod
    def _geometry_key(object_id: str) -> str:
        return f"{object_id}.geometry.json"

    @staticmethod
    def _artifact_key(object_id: str) -> str:
        return f"{object_id}.analysis"

    def put_geometry(
        self, object_id: str, polygons: list[list[list[float]]], finger_radius: float, holes: list | None = None
    ) -> None:
        """Store the canonical geometry of an object (JSON) before its job is enqueued; ``holes`` only when the
        object has some."""
        doc: dict = {"polygons": polygons, "finger_radius": finger_radius}
        if holes and any(holes):
            doc["holes"] = holes
        self.blobs.put(self._geometry_key(object_id), orjson.dumps(doc))

    def put_mesh(self, object_id: str, canonical: dict) -> None:
        """Store the canonical mesh of an object (``{"mesh": {"vertices", "faces"}, "finger_radius"}``, JSON)."""
        self.blobs.put(self._geometry_key(object_id), orjson.dumps(canonical))

    def get_object(self, object_id: str) -> dict:
        """The stored geometry document: ``{"polygons", "finger_radius"}`` (and ``"holes"`` when the object has
        some) or ``{"mesh", "finger_radius"}``."""
        data = self.blobs.open(self._geometry_key(object_id))
        if data is None:
            raise FileNotFoundError(f"no geometry stored for object {object_id}")
        doc: dict = orjson.loads(bytes(data))
        return doc

    def get_geometry(self, object_id: str) -> tuple[list[list[list[float]]], float]:
        doc = self.get_object(object_id)
        return doc["polygons"], float(doc["finger_radius"])

    def put_artifact(self, object_id: str, data: bytes) -> None:
        self.blobs.put(self._artifact_key(object_id), data)

    def cached(self, object_id: str) -> Loaded | None:
        """The loaded analysis from the LRU (a hit), or None."""
        return self.cache.get(object_id)

    def load(self, object_id: str) -> Loaded:
        """Load (memory-mapped) the artifact of an object into the LRU (a miss)."""
        buffer = self.blobs.open(self._artifact_key(object_id))
        if buffer is None:
            raise FileNotFoundError(f"no artifact stored for object {object_id}")
        import solver

        return self.cache.add(object_id, Loaded(solver.load_analysis(buffer), buffer))  # 2D or 3D, by its kind

    def evict(self, object_id: str) -> None:
        self.cache.evict(object_id)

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
