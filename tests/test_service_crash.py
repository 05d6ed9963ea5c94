"""Crash and restart: a worker SIGKILLed mid-job, a job that keeps dying, a service stopped and started,
failures that are retried and failures that are final.

The embedded mode with one worker process. The heartbeat timeout is long (60 s): a killed worker must be
noticed by its consumer within seconds, not by the heartbeat backstop. Nothing that was accepted or
computed may be lost.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from _service_server import U_SHAPE, Server, configurations, star, wait_for

import solver
from service.client import CagingClient, ObjectFailed
from service.errors import Unavailable
from service.jobs import is_transient
from service.records import ObjectRecord, SqliteIndex

FAST_REAPER = {
    "CAGING_WORKERS": "1",
    "CAGING_HEARTBEAT_INTERVAL": "0.5",
    "CAGING_HEARTBEAT_TIMEOUT": "60",
    "CAGING_REAPER_INTERVAL": "0.5",
    "CAGING_MAX_ATTEMPTS": "2",
    "CAGING_RETRY_DELAY": "0.5",
}
BIG = star(1200, seed=21)  # a few seconds of compute


def _record(data_dir: Path, oid: str) -> ObjectRecord | None:
    index = SqliteIndex(data_dir / "index.sqlite3")
    try:
        return index.get(oid)
    finally:
        index.close()


def _running(data_dir: Path, oid: str, attempt: int) -> ObjectRecord:
    def check() -> ObjectRecord | None:
        rec = _record(data_dir, oid)
        return rec if rec and rec.state == "running" and rec.attempts == attempt and rec.worker else None

    return wait_for(check, 60, 0.05, f"attempt {attempt} of {oid} to run")


def _kill_worker(rec: ObjectRecord) -> int:
    pid = int(rec.worker.rsplit(":", 1)[1])
    os.kill(pid, signal.SIGKILL)
    return pid


def _same_answers(client: CagingClient, oid: str, polygons: list) -> None:
    ref = solver.analyze(solver.make_object(polygons).canonical_polygons())
    configs = configurations(polygons, 300, seed=4)
    got = client.query(oid, configs)
    want = ref.query(configs)
    np.testing.assert_array_equal(got.d_plus, want.d_plus)
    np.testing.assert_array_equal(got.d_minus, want.d_minus)
    np.testing.assert_array_equal(got.maximal_cage_id, want.maximal_cage_id)
    assert client.status(oid).counts.model_dump() == ref.counts


def test_killed_worker_job_completes_and_survives_a_restart(tmp_path: Path) -> None:
    server = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(server.url) as client:
            oid = client.upload(BIG).object_id
            first = _running(tmp_path, oid, 1)
            wait_for(lambda: client.status(oid).progress > 0, 30, 0.05, "progress")
            killed = _kill_worker(first)
            t_kill = time.monotonic()
            _running(tmp_path, oid, 2)
            assert time.monotonic() - t_kill < 5.0  # the consumer saw its worker die
            status = client.wait_ready(oid, timeout=120)
            assert status.attempts == 2 and status.error is None
            assert str(killed) not in _record(tmp_path, oid).worker  # a replacement worker finished it
            assert f"job {oid} re-enqueued (running, attempts 1): its worker" in server.log()
            _same_answers(client, oid, BIG)
    finally:
        server.stop()

    restarted = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(restarted.url) as client:
            status = client.status(oid)
            assert status.status == "ready" and status.attempts == 2
            _same_answers(client, oid, BIG)
            again = httpx.post(f"{restarted.url}/v1/objects", json={"polygons": BIG})
            assert again.status_code == 200 and again.json()["status"] == "ready"
    finally:
        restarted.stop()


def test_a_job_that_keeps_dying_fails_after_bounded_attempts(tmp_path: Path) -> None:
    polygons = star(1000, seed=8)
    server = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(server.url) as client:
            oid = client.upload(polygons).object_id
            _kill_worker(_running(tmp_path, oid, 1))
            _kill_worker(_running(tmp_path, oid, 2))
            with pytest.raises(ObjectFailed) as failed:
                client.wait_ready(oid, timeout=60)
            assert failed.value.status.status == "failed"
            assert "gave up after 2 attempts" in (failed.value.status.error or "")
            r = httpx.get(f"{server.url}/v1/objects/{oid}/maximal-cages")
            assert r.status_code == 409 and r.json()["error"]["status"] == "failed"
            # Uploading a failed object again queues it afresh.
            assert client.upload(polygons).status in ("queued", "running")
            status = client.wait_ready(oid, timeout=120)
            assert status.attempts == 1 and status.error is None
    finally:
        server.stop()


def test_accepted_and_interrupted_uploads_survive_a_restart(tmp_path: Path) -> None:
    api_only = Server(tmp_path, FAST_REAPER, extra=["--no-worker"]).start()
    try:
        with CagingClient(api_only.url) as client:
            queued = client.upload(U_SHAPE)
            assert queued.status == "queued"
            assert client.status(queued.object_id).status == "queued"
    finally:
        api_only.stop()

    server = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(server.url) as client:
            assert client.wait_ready(queued.object_id, timeout=60).attempts == 1
            interrupted = client.upload(BIG).object_id
            _running(tmp_path, interrupted, 1)
    finally:
        server.stop()  # SIGTERM to the service, its worker and the job
    assert _record(tmp_path, interrupted).state == "running"

    server = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(server.url) as client:
            status = client.wait_ready(interrupted, timeout=120)
            assert status.attempts == 2
            assert "start-up: re-enqueued 1 unfinished job(s)" in server.log()
            assert client.status(queued.object_id).status == "ready"
    finally:
        server.stop()


def test_a_failing_job_is_retried_then_ends_failed_with_its_error(tmp_path: Path) -> None:
    api_only = Server(tmp_path, FAST_REAPER, extra=["--no-worker"]).start()
    try:
        with CagingClient(api_only.url) as client:
            oid = client.upload(U_SHAPE).object_id
    finally:
        api_only.stop()
    (lost,) = (tmp_path / "blobs").rglob(f"{oid}.geometry.json")
    lost.unlink()  # the job's input is gone: every attempt raises

    server = Server(tmp_path, FAST_REAPER).start()
    try:
        with CagingClient(server.url) as client:
            with pytest.raises(ObjectFailed) as failed:
                client.wait_ready(oid, timeout=60)
            status = failed.value.status
            assert status.attempts == 2 and status.error == f"no geometry stored for object {oid}"
            assert f"job {oid} attempt 1 failed" in server.log() and "retrying in 0.5s" in server.log()
    finally:
        server.stop()


def test_a_deterministic_failure_is_final_and_not_retried(tmp_path: Path) -> None:
    """A stored geometry the solver rejects (here written behind the upload's validation: a bow tie)
    fails the job at its first attempt; retrying the same input would fail the same way."""
    api_only = Server(tmp_path, FAST_REAPER, extra=["--no-worker"]).start()
    try:
        with CagingClient(api_only.url) as client:
            oid = client.upload(U_SHAPE).object_id
    finally:
        api_only.stop()
    (geometry,) = (tmp_path / "blobs").rglob(f"{oid}.geometry.json")
    geometry.write_text(json.dumps({"polygons": [[[0, 0], [1, 1], [1, 0], [0, 1]]], "finger_radius": 0.0}))

    server = Server(tmp_path, {**FAST_REAPER, "CAGING_MAX_ATTEMPTS": "3"}).start()
    try:
        with CagingClient(server.url) as client:
            with pytest.raises(ObjectFailed) as failed:
                client.wait_ready(oid, timeout=60)
            status = failed.value.status
            assert status.attempts == 1 and "self-intersect" in (status.error or "")
            assert f"job {oid} failed (final, not retried: InvalidObjectError)" in server.log()
    finally:
        server.stop()


@pytest.mark.parametrize(
    ("exc", "computing", "transient"),
    [
        (solver.InvalidObjectError("bad"), True, False),
        (solver.CagingError("triangulating the free space failed"), True, False),
        (ValueError("a bug, for this input"), True, False),
        (IndexError("a bug, for this input"), True, False),
        (MemoryError(), True, True),
        (OSError("disk"), False, True),
        (FileNotFoundError("no geometry stored"), False, True),
        (ValueError("corrupt blob"), False, True),
    ],
)
def test_which_failures_are_retried(exc: BaseException, computing: bool, transient: bool) -> None:
    assert is_transient(exc, computing=computing) is transient
    assert is_transient(Unavailable("store", "Redis", "connection refused"), computing=True)
