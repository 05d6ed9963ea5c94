"""The job queue: the only module that imports huey.

huey carries one JSON message per job (the object id) and runs the compute in worker *processes*. huey
delivers at most once, so the service keeps its own job record per object (state, attempts, heartbeat,
progress) in the store's index; a worker claims a job by a conditional update of that record, beats a
heartbeat while it computes, and the reaper re-enqueues jobs whose worker has gone silent (SIGKILL, OOM) or
whose message was lost, until ``max_attempts`` claims have been made — then the job ends ``failed``.

Embedded mode: ``SqliteHuey`` on ``<data_dir>/queue.sqlite3``. Scale-out mode: ``RedisHuey`` named after
``CAGING_REDIS_PREFIX``. Messages are serialised as JSON, never pickle.
"""

from __future__ import annotations

import datetime as dt
import logging
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable
from typing import Any

import orjson
from huey import RedisHuey, SqliteHuey
from huey.api import Huey
from huey.consumer import Consumer, ConsumerStopped
from huey.registry import Message
from huey.serializer import Serializer

from service.settings import Settings
from service.store import ACTIVE_STATES, ObjectRecord, Store

__all__ = ["JsonSerializer", "JobCancelled", "JobQueue", "run_worker"]

log = logging.getLogger("caging.jobs")
_MAX_ERROR_CHARS = 2000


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


def _make_huey(settings: Settings) -> Huey:
    common: dict[str, Any] = {"results": False, "serializer": JsonSerializer(), "utc": True}
    if settings.redis_url is None:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        return SqliteHuey("caging", filename=str(settings.data_dir / "queue.sqlite3"), **common)
    return RedisHuey(settings.redis_prefix, url=settings.redis_url, blocking=True, read_timeout=1, **common)


class JobCancelled(Exception):
    """The job's record was deleted or handed to another worker while this one computed."""


class JobQueue:
    """Enqueue, execute and reap precompute jobs for objects in a ``Store``."""

    def __init__(self, settings: Settings, store: Store) -> None:
        self.settings = settings
        self.store = store
        self.huey = _make_huey(settings)
        self._compute = self.huey.task(name="compute")(self.execute)
        self.huey.on_startup(name="import-solver")(_import_solver)

    # -- producer side -------------------------------------------------------------------------------------
    def enqueue(self, object_id: str, delay: float = 0.0) -> None:
        """Send the job for ``object_id``; its record must already be committed as ``queued``."""
        if delay > 0:
            self._compute.schedule(args=(object_id,), delay=delay)
        else:
            self._compute(object_id)

    def depth(self) -> int:
        """Messages waiting: queued now plus scheduled for a retry."""
        return int(self.huey.pending_count()) + int(self.huey.scheduled_count())

    def ping(self) -> None:
        self.huey.pending_count()

    def _waiting_ids(self) -> set[str]:
        tasks = list(self.huey.pending()) + list(self.huey.scheduled())
        return {str(t.args[0]) for t in tasks if t.args}

    # -- reaper --------------------------------------------------------------------------------------------
    def reap(self, dead_before: float | None = None) -> list[str]:
        """Re-enqueue jobs whose worker died or whose message was lost; the ids re-enqueued.

        A running job is dead when its heartbeat is older than ``dead_before`` (default: now minus
        ``heartbeat_timeout``); a queued job is lost when it was enqueued before that and no message for it
        waits in the queue. A job that has already been claimed ``max_attempts`` times ends ``failed``.
        """
        cutoff = time.time() - self.settings.heartbeat_timeout if dead_before is None else dead_before
        waiting: set[str] | None = None
        requeued = []
        for rec in self.store.index.in_states(ACTIVE_STATES):
            if rec.state == "running":
                if rec.heartbeat >= cutoff:
                    continue
            else:
                if rec.enqueued_at >= cutoff:
                    continue
                if waiting is None:
                    waiting = self._waiting_ids()
                if rec.object_id in waiting:
                    continue
            seen = {"state": rec.state, "token": rec.token, "heartbeat": rec.heartbeat, "enqueued_at": rec.enqueued_at}
            if rec.attempts >= self.settings.max_attempts:
                error = f"gave up after {rec.attempts} attempts: the worker was lost (last {rec.worker or 'none'})"
                if self.store.index.update(rec.object_id, {"state": "failed", "error": error, "token": ""}, seen):
                    log.warning("job %s failed: %s", rec.object_id, error)
                continue
            if self._requeue(rec.object_id, seen):
                log.warning("job %s re-enqueued (%s, attempts %d)", rec.object_id, rec.state, rec.attempts)
                requeued.append(rec.object_id)
        return requeued

    def _requeue(self, object_id: str, where: dict[str, Any], delay: float = 0.0) -> bool:
        changes = {"state": "queued", "token": "", "progress": 0.0, "stage": "", "enqueued_at": time.time()}
        if self.store.index.update(object_id, changes, where) is None:
            return False
        self.enqueue(object_id, delay)
        return True

    # -- worker side ---------------------------------------------------------------------------------------
    def _claim(self, object_id: str) -> ObjectRecord | None:
        rec = self.store.index.get(object_id)
        if rec is None or rec.state not in ACTIVE_STATES:
            return None
        if rec.state == "running" and time.time() - rec.heartbeat < self.settings.heartbeat_timeout:
            return None  # a duplicate message: a live worker has it
        changes = {
            "state": "running",
            "token": uuid.uuid4().hex,
            "attempts": rec.attempts + 1,
            "heartbeat": time.time(),
            "worker": f"{socket.gethostname()}:{os.getpid()}",
            "progress": 0.0,
            "stage": "starting",
            "error": None,
        }
        return self.store.index.update(object_id, changes, {"state": rec.state, "token": rec.token})

    def execute(self, object_id: str) -> None:
        """The task body: claim the job, compute the analysis with progress reports, store it, mark it ready."""
        rec = self._claim(object_id)
        if rec is None:
            return
        started = time.time()
        run = _Attempt(self.store, rec, self.settings.heartbeat_interval)
        try:
            import solver

            polygons, finger_radius = self.store.get_geometry(object_id)
            analysis = solver.analyze(
                polygons,
                finger_radius,
                method=self.settings.method,
                max_vertices=self.settings.max_vertices,
                progress=run.progress,
            )
            t_store = time.perf_counter()
            self.store.put_artifact(object_id, analysis.to_bytes())
            timings = {k: float(v) for k, v in analysis.timings.items()}
            timings.update(
                queued=max(0.0, started - rec.enqueued_at),
                store=time.perf_counter() - t_store,
                total=time.time() - started,
            )
            done = {
                "state": "ready",
                "progress": 1.0,
                "stage": "done",
                "token": "",
                "error": None,
                "counts": {k: int(v) for k, v in analysis.counts.items()},
                "timings": timings,
            }
            if self.store.index.update(object_id, done) is None:  # deleted meanwhile
                self.store.delete(object_id)
            log.info("job %s ready in %.2fs", object_id, timings["total"])
        except JobCancelled:
            log.info("job %s cancelled", object_id)
        except Exception as exc:
            self._failed(rec, exc)
        finally:
            run.stop()

    def _failed(self, rec: ObjectRecord, exc: Exception) -> None:
        import solver

        message = (str(exc) or type(exc).__name__)[:_MAX_ERROR_CHARS]
        mine = {"token": rec.token}
        if isinstance(exc, solver.CagingError) or rec.attempts >= self.settings.max_attempts:
            log.warning("job %s failed: %s", rec.object_id, message)
            self.store.index.update(rec.object_id, {"state": "failed", "error": message, "token": ""}, mine)
            return
        delay = self.settings.retry_delay * 2 ** (rec.attempts - 1)
        log.warning("job %s attempt %d failed (%s); retrying in %.1fs", rec.object_id, rec.attempts, message, delay)
        self._requeue(rec.object_id, mine, delay)


def _import_solver() -> None:
    """Worker start-up hook: pay the solver's import (and JIT) cost before the first job."""
    import solver  # noqa: F401


class _Attempt:
    """One claim of a job: progress reports and a heartbeat thread, both tied to the claim's token."""

    def __init__(self, store: Store, record: ObjectRecord, interval: float) -> None:
        self.store = store
        self.object_id = record.object_id
        self.token = record.token
        self.cancelled = False
        self._last = 0.0
        self._best = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, args=(interval,), name="heartbeat", daemon=True)
        self._thread.start()

    def _touch(self, changes: dict[str, Any]) -> None:
        changes["heartbeat"] = time.time()
        if self.store.index.update(self.object_id, changes, {"token": self.token}) is None:
            self.cancelled = True

    def _beat(self, interval: float) -> None:
        while not self._stop.wait(interval) and not self.cancelled:
            try:
                self._touch({})
            except Exception:
                log.exception("heartbeat of job %s failed", self.object_id)

    def progress(self, fraction: float, stage: str) -> None:
        """The solver's progress callback: record it (at most 5 times a second); stop if cancelled."""
        if self.cancelled:
            raise JobCancelled(self.object_id)
        now = time.monotonic()
        if now - self._last >= 0.2:
            self._last = now
            self._best = max(self._best, min(1.0, max(0.0, float(fraction))))
            self._touch({"progress": self._best, "stage": str(stage)})

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


class _Consumer(Consumer):
    """huey's consumer with a periodic tick (reaper, parent watch) in its main loop, between health checks."""

    def __init__(self, huey: Huey, tick: Callable[[], bool], tick_interval: float, **options: Any) -> None:
        super().__init__(huey, **options)
        self._tick = tick
        self._tick_interval = tick_interval
        self._next_tick = 0.0

    def loop(self, health_check_ts: float | None = None) -> float | None:
        ts = super().loop(health_check_ts)
        now = time.monotonic()
        if now >= self._next_tick:
            self._next_tick = now + self._tick_interval
            if not self._tick():
                self.stop(graceful=False)
                raise ConsumerStopped()
        return ts


def run_worker(settings: Settings, *, startup_reap: bool = False, parent_pid: int | None = None) -> None:
    """Run a huey consumer with ``settings.workers`` worker processes and the reaper, until signalled.

    ``startup_reap`` (the embedded mode, where this is the only worker) first re-enqueues every job that
    was queued or running before this start; ``parent_pid`` makes the consumer exit when that process dies.
    """
    store = Store.from_settings(settings)
    queue = JobQueue(settings, store)
    if startup_reap:
        requeued = queue.reap(dead_before=time.time())
        log.info("start-up: re-enqueued %d unfinished job(s)", len(requeued))

    def tick() -> bool:
        try:
            queue.reap()
        except Exception:
            log.exception("reaper failed")
        finally:
            # The consumer forks replacement workers from this process: hold no open connections here.
            store.close()
            queue.huey.storage.close()
        return parent_pid is None or os.getppid() == parent_pid

    store.close()
    consumer = _Consumer(
        queue.huey,
        tick,
        settings.reaper_interval,
        workers=settings.workers,
        worker_type="process",
        periodic=False,
        initial_delay=0.05,
        backoff=1.3,
        max_delay=settings.poll_interval,
        check_worker_health=True,
        health_check_interval=1.0,
    )
    consumer.run()
