"""The queue adapter: the only module that imports huey.

huey carries one JSON message per job — the object id — to a handler that runs in worker *processes*
forked by a consumer. ``TaskQueue`` is all the rest of the service sees: ``send`` a message (now or after
a delay), the ``depth`` and the ids ``waiting``, ``ping``, and ``consume`` — run the consumer with a
periodic ``tick``, a callback for worker processes that died (the consumer notices within a second and
starts a replacement), and worker processes that die with their consumer (``PR_SET_PDEATHSIG`` on Linux),
so none is left behind as an orphan taking jobs.

Embedded mode: ``SqliteHuey`` on ``<data_dir>/queue.sqlite3``. Scale-out mode: ``RedisHuey`` named after
``CAGING_REDIS_PREFIX``, on a Redis client with short timeouts. Messages are JSON, never pickle. Every
producer-side call runs under the queue's ``Guard``: an unreachable queue is ``Unavailable`` (503).
"""

from __future__ import annotations

import ctypes
import datetime as dt
import logging
import os
import signal
import sqlite3
import sys
import time
from collections.abc import Callable
from typing import Any

import orjson
from huey import RedisHuey, SqliteHuey
from huey.api import Huey
from huey.consumer import Consumer, ConsumerStopped, ProcessEnvironment
from huey.registry import Message
from huey.serializer import Serializer

from service.availability import Guard, guarded, redis_errors
from service.settings import Settings

__all__ = ["JsonSerializer", "TaskQueue", "die_with_parent"]

log = logging.getLogger("caging.queue")
_PR_SET_PDEATHSIG = 1
_BLOCKING_READ = 1.0  # seconds a Redis worker waits for a message per poll (BRPOP)


class JsonSerializer(Serializer):
    """huey messages as JSON: a message is a dict of its fields, datetimes tagged; anything else is refused."""

    def _serialize(self, data: Any) -> bytes:
        return orjson.dumps(_encode(data))

    def _deserialize(self, data: bytes) -> Any:
        return _decode(orjson.loads(data))


def _encode(value: Any) -> Any:
    if isinstance(value, Message):
        return {"$message": {k: _encode(v) for k, v in value._asdict().items()}}
    if isinstance(value, dt.datetime):
        return {"$datetime": value.isoformat()}
    if isinstance(value, tuple | list):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if value is None or isinstance(value, str | int | float | bool):
        return value
    raise TypeError(f"cannot put a {type(value).__name__} into a job message")


def _decode(value: Any) -> Any:
    if isinstance(value, list):
        return [_decode(v) for v in value]
    if isinstance(value, dict):
        if set(value) == {"$message"}:
            fields = value["$message"]
            return Message(**{k: _decode(fields.get(k)) for k in Message._fields})
        if set(value) == {"$datetime"}:
            return dt.datetime.fromisoformat(value["$datetime"])
        return {k: _decode(v) for k, v in value.items()}
    return value


def die_with_parent(sig: int = signal.SIGKILL, parent_pid: int | None = None) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent exits (Linux; elsewhere a no-op).

    ``parent_pid``: the parent expected; if it is already gone (it died before the request), exit now.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl in this libc
            log.warning("cannot ask to be signalled when the parent exits")
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(1)


def _make_huey(settings: Settings, *, consumer: bool) -> tuple[Huey, Guard]:
    common: dict[str, Any] = {"results": False, "serializer": JsonSerializer(), "utc": True}
    if settings.redis_url is None:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        huey = SqliteHuey("caging", filename=str(settings.data_dir / "queue.sqlite3"), **common)
        return huey, Guard("queue", "SQLite", (sqlite3.OperationalError, sqlite3.DatabaseError), cooldown=0.0)
    from service.store import redis_client

    # A consumer's workers block in BRPOP for up to _BLOCKING_READ seconds: their socket waits that longer.
    client = redis_client(settings.redis_url, settings.redis_timeout, read_timeout=_BLOCKING_READ if consumer else 0)
    huey = RedisHuey(
        settings.redis_prefix,
        connection_pool=client.connection_pool,
        blocking=True,
        read_timeout=_BLOCKING_READ,
        **common,
    )
    return huey, Guard("queue", "Redis", redis_errors(), cooldown=settings.retry_after)


class TaskQueue:
    """Messages naming an object id, delivered to ``handler`` in a worker process.

    ``on_start`` runs in every worker process as it starts (before it takes a message).
    """

    def __init__(
        self,
        settings: Settings,
        handler: Callable[[str], None],
        *,
        on_start: Callable[[], None] | None = None,
        consumer: bool = False,
    ) -> None:
        self.settings = settings
        self.huey, self.guard = _make_huey(settings, consumer=consumer)
        self._task = self.huey.task(name="compute")(handler)
        if on_start is not None:
            self.huey.on_startup(name="on-start")(on_start)

    @guarded
    def send(self, object_id: str, delay: float = 0.0) -> None:
        """Deliver ``object_id`` to the handler, now or after ``delay`` seconds."""
        if delay > 0:
            self._task.schedule(args=(object_id,), delay=delay)
        else:
            self._task(object_id)

    @guarded
    def depth(self) -> int:
        """Messages waiting: queued now plus scheduled for later."""
        return int(self.huey.pending_count()) + int(self.huey.scheduled_count())

    @guarded
    def waiting(self) -> set[str]:
        """The object ids of every message waiting, now or scheduled."""
        tasks = list(self.huey.pending()) + list(self.huey.scheduled())
        return {str(t.args[0]) for t in tasks if t.args}

    @guarded
    def ping(self) -> None:
        self.huey.pending_count()

    def close(self) -> None:
        """Drop this process's connections (before forking)."""
        self.huey.storage.close()

    def consume(
        self,
        workers: int,
        tick: Callable[[], bool],
        tick_interval: float,
        on_dead_workers: Callable[[list[int]], None],
    ) -> None:
        """Run the consumer with ``workers`` processes until it is signalled or ``tick`` returns False.

        ``tick`` runs in the consumer's main loop every ``tick_interval`` seconds; ``on_dead_workers`` gets
        the process ids of workers that died, before their replacements start. Both run in the process
        that forks the workers: they must leave no connection open.
        """
        consumer = _Consumer(
            self.huey,
            tick,
            tick_interval,
            on_dead_workers,
            workers=workers,
            worker_type="process",
            periodic=False,
            initial_delay=0.05,
            backoff=1.3,
            max_delay=self.settings.poll_interval,
            check_worker_health=True,
            health_check_interval=1.0,
        )
        consumer.run()


class _ChildrenDieWithConsumer(ProcessEnvironment):
    """huey's process environment, with every child (workers, scheduler) killed when the consumer dies."""

    def init_child(self, process: Any) -> None:
        die_with_parent(signal.SIGKILL, self.consumer_pid)
        super().init_child(process)

    consumer_pid: int | None = None


class _Consumer(Consumer):
    """huey's consumer with a periodic tick in its main loop and a hook for worker processes that died."""

    def __init__(
        self,
        huey: Huey,
        tick: Callable[[], bool],
        tick_interval: float,
        on_dead_workers: Callable[[list[int]], None],
        **options: Any,
    ) -> None:
        super().__init__(huey, **options)
        self._tick = tick
        self._tick_interval = tick_interval
        self._next_tick = 0.0
        self._on_dead_workers = on_dead_workers

    def get_environment(self, worker_type: str) -> Any:
        environment = _ChildrenDieWithConsumer(self._graceful_sig, self._interrupt_sig)
        environment.consumer_pid = os.getpid()
        return environment

    def check_worker_health(self) -> bool:
        dead = [p.pid for _, p in self.worker_threads if not self.environment.is_alive(p)]
        if dead:
            try:
                self._on_dead_workers(dead)
            except Exception:
                log.exception("handling the death of worker(s) %s failed", dead)
        return bool(super().check_worker_health())

    def loop(self, health_check_ts: float | None = None) -> float | None:
        ts = super().loop(health_check_ts)
        now = time.monotonic()
        if now >= self._next_tick:
            self._next_tick = now + self._tick_interval
            if not self._tick():
                self.stop(graceful=False)
                raise ConsumerStopped()
        return ts
