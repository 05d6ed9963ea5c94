"""The job lifecycle: claim, heartbeat, recovery of jobs whose worker died, retry, and the worker service.

The queue (``service.taskqueue``, the only huey import) delivers at most once, so the service keeps its own
job record per object (state, attempts, heartbeat, progress) in the record index. A worker *claims* a job by
a conditional update of that record, beats a heartbeat while it computes, and stores the artifact before
the record says ``ready``. A job whose worker died is re-enqueued, found in three ways, fastest first:

1. the worker's consumer sees its process die (within a second) and re-enqueues the job it held;
2. a worker service that died whole (consumer and workers, SIGKILL or a lost host) stops renewing its
   *lease*; any other worker service's reaper re-enqueues its jobs once the lease is ``lease_timeout`` old;
3. the backstop: a running job whose heartbeat is ``heartbeat_timeout`` old (a hung worker), and a queued
   job whose message is lost, are re-enqueued by the reaper.

After ``max_attempts`` claims the job ends ``failed``. A job that raises is retried only when the failure
may pass (the store or the disk, memory); the solver's answer to the same input does not change, so
anything the computation itself raises fails the job at once.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import threading
import time
import uuid
from collections.abc import Iterable
from typing import Any

from service.errors import Unavailable
from service.records import ACTIVE_STATES, ObjectRecord
from service.settings import Settings
from service.store import Store
from service.taskqueue import TaskQueue, die_with_parent

__all__ = ["JobCancelled", "JobQueue", "WorkerStatus", "run_worker", "is_transient"]

log = logging.getLogger("caging.jobs")
_MAX_ERROR_CHARS = 2000
_STALE_LEASES = 3600.0  # leases this old are dropped by the reaper
_HOST = socket.gethostname()


class JobCancelled(Exception):
    """The job's record was deleted or handed to another worker while this one computed."""


def is_transient(exc: BaseException, *, computing: bool) -> bool:
    """Whether a failure may pass, so that the job is worth another attempt.

    The store or the disk being unavailable, and memory, may pass; anything else the computation raises
    (``computing``: inside ``solver.analyze``) is the solver's deterministic answer to this input — its
    ``CagingError`` types (invalid object, a limit, a failed triangulation) or a bug — and would be raised
    again. Outside the computation (reading the geometry, writing the artifact) every failure is I/O.
    """
    import solver

    if isinstance(exc, solver.CagingError):
        return False
    if isinstance(exc, Unavailable | OSError | MemoryError):
        return True
    return not computing


class WorkerStatus:
    """The worker services alive now, from their leases: how many, and how many are still compiling."""

    def __init__(self, leases: Iterable[dict[str, Any]], now: float, timeout: float) -> None:
        live = [lease for lease in leases if now - float(lease.get("beat", 0.0)) <= timeout]
        self.alive = len(live)
        self.compiling = sum(1 for lease in live if lease.get("state") == "compiling")
        self.ready = self.alive - self.compiling
        self.ids = {str(lease.get("id")) for lease in live}

    def check(self) -> str:
        """``/readyz``'s check: ``ok`` when a worker service is ready to compute."""
        if self.ready:
            return "ok"
        if self.compiling:
            return "compiling: a worker is compiling the solver's kernels"
        return "error: no worker is alive"


class JobQueue:
    """Enqueue, execute and recover precompute jobs for objects in a ``Store``."""

    def __init__(self, settings: Settings, store: Store, *, consumer: bool = False) -> None:
        self.settings = settings
        self.store = store
        self.tasks = TaskQueue(settings, self.execute, on_start=_import_solver, consumer=consumer)
        self.consumer_id = ""  # the worker service's id, set before it forks its workers

    # -- producer side -------------------------------------------------------------------------------------
    def enqueue(self, object_id: str, delay: float = 0.0) -> None:
        """Send the job for ``object_id``; its record must already be committed as ``queued``."""
        self.tasks.send(object_id, delay)

    def depth(self) -> int:
        """Messages waiting: queued now plus scheduled for a retry."""
        return self.tasks.depth()

    def ping(self) -> None:
        self.tasks.ping()

    def workers(self) -> WorkerStatus:
        """The worker services alive, from their leases."""
        return WorkerStatus(self.store.index.leases(), time.time(), self.settings.lease_timeout)

    # -- recovery ------------------------------------------------------------------------------------------
    def reap(self, dead_before: float | None = None, *, leases: bool = True) -> list[str]:
        """Re-enqueue jobs whose worker died or whose message was lost; the ids re-enqueued.

        A running job is dead when its heartbeat is older than ``dead_before`` (default: now minus
        ``heartbeat_timeout``), or — with ``leases`` — when the lease of its worker service has expired. A
        queued job is lost when it was enqueued before the cutoff and no message for it waits.
        """
        now = time.time()
        cutoff = now - self.settings.heartbeat_timeout if dead_before is None else dead_before
        live = self.workers().ids if leases else None
        waiting: set[str] | None = None
        requeued = []
        for rec in self.store.index.in_states(ACTIVE_STATES):
            if rec.state == "running":
                orphaned = (
                    live is not None
                    and rec.consumer
                    and rec.consumer not in live
                    and now - rec.heartbeat > self.settings.lease_timeout
                )
                if rec.heartbeat >= cutoff and not orphaned:
                    continue
                why = "its worker service stopped" if orphaned and rec.heartbeat >= cutoff else "no heartbeat"
            else:
                if rec.enqueued_at >= cutoff:
                    continue
                if waiting is None:
                    waiting = self.tasks.waiting()
                if rec.object_id in waiting:
                    continue
                why = "its message was lost"
            if self._recover(rec, why):
                requeued.append(rec.object_id)
        return requeued

    def recover_workers(self, pids: Iterable[int]) -> list[str]:
        """Re-enqueue the jobs held by these worker processes of this host, which died; the ids."""
        names = {f"{_HOST}:{pid}" for pid in pids}
        return [
            rec.object_id
            for rec in self.store.index.in_states(["running"])
            if rec.worker in names and self._recover(rec, f"its worker {rec.worker} died")
        ]

    def drop_stale_leases(self) -> None:
        now = time.time()
        for lease in self.store.index.leases():
            if now - float(lease.get("beat", 0.0)) > _STALE_LEASES:
                self.store.index.drop_lease(str(lease.get("id")))

    def _recover(self, rec: ObjectRecord, why: str) -> bool:
        """Re-enqueue (or, after ``max_attempts`` claims, fail) a job found dead, if nobody changed it since."""
        seen = {"state": rec.state, "token": rec.token, "heartbeat": rec.heartbeat, "enqueued_at": rec.enqueued_at}
        if rec.attempts >= self.settings.max_attempts:
            error = f"gave up after {rec.attempts} attempts: the worker was lost (last {rec.worker or 'none'})"
            if self.store.index.update(rec.object_id, {"state": "failed", "error": error, "token": ""}, seen):
                log.warning("job %s failed: %s", rec.object_id, error)
            return False
        if self._requeue(rec.object_id, seen):
            log.warning("job %s re-enqueued (%s, attempts %d): %s", rec.object_id, rec.state, rec.attempts, why)
            return True
        return False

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
            "worker": f"{_HOST}:{os.getpid()}",
            "consumer": self.consumer_id,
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
        computing = False
        try:
            import solver

            doc = self.store.get_object(object_id)
            computing = True
            analysis = self._analyze(solver, doc, run.progress)
            computing = False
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
                "counts": _counts(analysis),
                "timings": timings,
            }
            if self.store.index.update(object_id, done) is None:  # deleted meanwhile
                self.store.delete(object_id)
            log.info("job %s ready in %.2fs", object_id, timings["total"])
        except JobCancelled:
            log.info("job %s cancelled", object_id)
        except Exception as exc:
            self._failed(rec, exc, transient=is_transient(exc, computing=computing))
        finally:
            run.stop()

    def _analyze(self, solver: Any, doc: dict[str, Any], progress: Any) -> Any:
        """``solver.analyze`` of a stored object: polygons (with the workers' method), or a mesh (convex cells;
        maximal cages only), within the settings' limits."""
        s = self.settings
        if "mesh" in doc:
            mesh = solver.mesh_from_json(doc, max_faces=s.max_faces, max_vertices=s.max_mesh_vertices)
            return solver.analyze(mesh, progress=progress)
        return solver.analyze(
            doc["polygons"], float(doc["finger_radius"]), holes=doc.get("holes"), method=s.method,
            max_vertices=s.max_vertices, progress=progress,
        )  # fmt: skip

    def _failed(self, rec: ObjectRecord, exc: Exception, *, transient: bool) -> None:
        message = (str(exc) or type(exc).__name__)[:_MAX_ERROR_CHARS]
        mine = {"token": rec.token}
        if not transient or rec.attempts >= self.settings.max_attempts:
            if transient:
                log.warning("job %s failed after %d attempts: %s", rec.object_id, rec.attempts, message)
            else:
                log.warning("job %s failed (final, not retried: %s): %s", rec.object_id, type(exc).__name__, message)
            self.store.index.update(rec.object_id, {"state": "failed", "error": message, "token": ""}, mine)
            return
        delay = self.settings.retry_delay * 2 ** (rec.attempts - 1)
        log.warning("job %s attempt %d failed (%s); retrying in %.1fs", rec.object_id, rec.attempts, message, delay)
        self._requeue(rec.object_id, mine, delay)


def _counts(analysis: Any) -> dict[str, int | None]:
    """The record's cage counts: a mesh's minimal cages are not computed (null), not zero."""
    counts: dict[str, int | None] = {"maximal_cages": len(analysis.maximal_cages), "minimal_cages": None}
    if analysis.dim == 2:
        counts["minimal_cages"] = len(analysis.minimal_cages)
    return counts


def _import_solver() -> None:
    """Worker start-up hook: pay the solver's import before the first job."""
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
        """The solver's progress callback: record it (at most 5 times a second); stop if cancelled.

        A store that is unavailable for a moment does not stop the computation (the heartbeat goes on
        trying; the reaper is the backstop).
        """
        if self.cancelled:
            raise JobCancelled(self.object_id)
        now = time.monotonic()
        if now - self._last >= 0.2:
            self._last = now
            self._best = max(self._best, min(1.0, max(0.0, float(fraction))))
            with contextlib.suppress(Unavailable):
                self._touch({"progress": self._best, "stage": str(stage)})

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


class _Lease:
    """The lease of this worker service, renewed from the consumer's main loop."""

    def __init__(self, jobs: JobQueue, workers: int) -> None:
        self.jobs = jobs
        self.id = jobs.consumer_id
        self.doc = {"id": self.id, "host": _HOST, "pid": os.getpid(), "workers": workers, "started": time.time()}
        self.state = "compiling"
        self.renewed_since: float | None = None  # start of the current run of successful renewals

    def renew(self, state: str | None = None) -> None:
        self.state = state or self.state
        try:
            self.jobs.store.index.put_lease(self.id, {**self.doc, "state": self.state, "beat": time.time()})
        except Exception as exc:
            self.renewed_since = None
            log.warning("renewing the lease of worker service %s failed: %s", self.id, exc)
        else:
            self.renewed_since = self.renewed_since or time.monotonic()

    def trusted(self) -> bool:
        """Whether this service has reached the index for a whole lease period: only then are the others'
        leases current enough to declare a worker service dead (after an outage every lease is stale)."""
        since = self.renewed_since
        return since is not None and time.monotonic() - since > self.jobs.settings.lease_timeout

    def drop(self) -> None:
        try:
            self.jobs.store.index.drop_lease(self.id)
        except Exception as exc:
            log.warning("dropping the lease of worker service %s failed: %s", self.id, exc)


def run_worker(settings: Settings, *, startup_reap: bool = False, parent_pid: int | None = None) -> None:
    """Run a worker service: a huey consumer with ``settings.workers`` processes, its lease and the reaper.

    The solver's kernels are compiled first (in a child process, into numba's on-disk cache: the workers
    are forked and must not inherit a started threading layer), while the lease says ``compiling``.
    ``startup_reap`` (the embedded mode, where this is the only worker service) then re-enqueues every job
    that was queued or running before this start; ``parent_pid`` makes this service exit with that process.
    """
    from service.warmup import compile_in_subprocess

    if parent_pid is not None:
        die_with_parent(signal.SIGTERM, parent_pid)
    store = Store.from_settings(settings)
    jobs = JobQueue(settings, store, consumer=True)
    jobs.consumer_id = f"{_HOST}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
    lease = _Lease(jobs, settings.workers)
    interval = min(1.0, settings.lease_timeout / 4)
    compile_in_subprocess(lambda: lease.renew("compiling"), interval, meshes=settings.warmup_3d)
    if startup_reap:
        requeued = jobs.reap(dead_before=time.time(), leases=False)
        log.info("start-up: re-enqueued %d unfinished job(s)", len(requeued))
    lease.renew("ready")
    next_reap = time.monotonic() + settings.reaper_interval

    def release() -> None:
        # The consumer forks replacement workers from this process: hold no open connections here.
        store.close()
        jobs.tasks.close()

    def tick() -> bool:
        nonlocal next_reap
        lease.renew()
        if time.monotonic() >= next_reap:
            next_reap = time.monotonic() + settings.reaper_interval
            try:
                jobs.reap(leases=lease.trusted())
                jobs.drop_stale_leases()
            except Exception:
                log.exception("reaper failed")
        release()
        return parent_pid is None or os.getppid() == parent_pid

    def dead_workers(pids: list[int]) -> None:
        try:
            jobs.recover_workers(pids)
        finally:
            release()

    release()
    try:
        jobs.tasks.consume(settings.workers, tick, interval, dead_workers)
    finally:
        lease.drop()
        release()
