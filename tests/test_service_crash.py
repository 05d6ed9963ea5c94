"""Crash and restart: a worker SIGKILLed mid-job, a job that keeps dying, a service stopped and started.

The embedded mode with one worker process and a fast reaper (heartbeat timeout 3 s). Nothing that was
accepted or computed may be lost.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import httpx
import numpy as np
import pytest
from _service_server import U_SHAPE, Server, configurations, star, wait_for

import solver
from service.client import CagingClient, ObjectFailed
from service.records import ObjectRecord, SqliteIndex

FAST_REAPER = {
    "CAGING_WORKERS": "1",
    "CAGING_HEARTBEAT_INTERVAL": "0.5",
    "CAGING_HEARTBEAT_TIMEOUT": "3",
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
            status = client.wait_ready(oid, timeout=120)
            assert status.attempts == 2 and status.error is None
            assert str(killed) not in _record(tmp_path, oid).worker  # a replacement worker finished it
            assert f"job {oid} re-enqueued (running, attempts 1)" in server.log()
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
