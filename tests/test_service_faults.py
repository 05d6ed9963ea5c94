"""Faults, against real processes: a Redis where nothing listens, a Redis that never answers, a killed
worker service under ``caging serve``, a killed server, bodies that trickle in, and big uploads.

Each answer is bounded in time: a dependency that is down is a 503 naming it (with ``Retry-After``) within
two seconds, a body that does not arrive is a 408 and a closed connection, and no child process of the
service outlives it. Timeouts are short here (settings), so the waits are short.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from _service_server import U_SHAPE, Server, alive, children, descendants, free_port, star, wait_for

from service.client import CagingAPIError, CagingClient
from service.settings import Settings

QUERY = {"configurations": [[[0.0, 0.0], [1.0, 1.0]]]}
SOME_ID = "ab" * 32
BIG = star(1200, seed=29)  # a few seconds of compute


def _timed(method: str, url: str, **kwargs: object) -> tuple[httpx.Response, float]:
    t0 = time.monotonic()
    response = httpx.request(method, url, timeout=30, **kwargs)  # type: ignore[arg-type]
    return response, time.monotonic() - t0


def _unavailable(response: httpx.Response, dependency: str) -> None:
    assert response.status_code == 503, response.text
    assert response.headers["retry-after"] == "1"
    error = response.json()["error"]
    assert error["code"] == "unavailable" and error["dependency"] == dependency
    assert dependency in error["message"] and "Redis" in error["message"]


def test_a_redis_where_nothing_listens_is_a_fast_503_naming_it(tmp_path: Path) -> None:
    port = free_port()
    server = Server(tmp_path, {"CAGING_REDIS_URL": f"redis://127.0.0.1:{port}/0"}).start()
    try:
        for method, path, doc in [
            ("POST", "/v1/objects", {"polygons": U_SHAPE}),
            ("GET", f"/v1/objects/{SOME_ID}", None),
            ("POST", f"/v1/objects/{SOME_ID}/queries", QUERY),
            ("GET", f"/v1/objects/{SOME_ID}/maximal-cages", None),
        ]:
            response, seconds = _timed(method, f"{server.url}{path}", json=doc)
            _unavailable(response, "store")
            assert seconds < 2.0
        ready, seconds = _timed("GET", f"{server.url}/readyz")
        assert ready.status_code == 503 and seconds < 2.0
        checks = ready.json()["checks"]
        assert checks["store"].startswith("error: the store (Redis) is unavailable")
        assert checks["queue"].startswith("error: the queue (Redis) is unavailable")
        assert str(port) not in ready.text and "127.0.0.1" not in ready.text  # open without a key
        with CagingClient(server.url, retries=1, backoff=0.01) as client, pytest.raises(CagingAPIError) as err:
            t0 = time.monotonic()
            client.upload(U_SHAPE)
        assert err.value.status == 503 and err.value.details["dependency"] == "store"
        assert time.monotonic() - t0 >= 1.0  # the SDK waited Retry-After once, not its 10 ms backoff
    finally:
        server.stop()


@pytest.fixture
def silent_redis() -> Iterator[int]:
    """A port that accepts connections (the kernel's backlog) and never answers a byte."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(128)
    try:
        yield listener.getsockname()[1]
    finally:
        listener.close()


def test_a_redis_that_never_answers_costs_at_most_the_timeout(tmp_path: Path, silent_redis: int) -> None:
    env = {"CAGING_REDIS_URL": f"redis://127.0.0.1:{silent_redis}/0", "CAGING_REDIS_TIMEOUT": "0.5"}
    server = Server(tmp_path, env).start()
    try:
        upload, seconds = _timed("POST", f"{server.url}/v1/objects", json={"polygons": U_SHAPE})
        _unavailable(upload, "store")
        assert 0.4 < seconds < 2.0  # it did wait for Redis, and no longer than the timeout

        def query(_: int) -> tuple[int, float]:
            time.sleep(0.05 * (_ % 4))
            response, took = _timed("POST", f"{server.url}/v1/objects/{SOME_ID}/queries", json=QUERY)
            return response.status_code, took

        time.sleep(1.1)  # past the cooldown: the next call tries Redis again
        with concurrent.futures.ThreadPoolExecutor(12) as pool:
            answers = list(pool.map(query, range(24)))
        assert {status for status, _ in answers} == {503}
        assert max(took for _, took in answers) < 2.0  # one call waits out the timeout; the others fail fast
        health, seconds = _timed("GET", f"{server.url}/healthz")
        assert health.status_code == 200 and seconds < 1.0
        ready, seconds = _timed("GET", f"{server.url}/readyz")
        assert ready.status_code == 503 and seconds < 2.0
        assert "no answer within the timeout" in ready.json()["checks"]["store"]
        assert str(silent_redis) not in ready.text
    finally:
        server.stop()


SUPERVISED = {
    "CAGING_WORKERS": "1",
    "CAGING_LEASE_TIMEOUT": "2",
    "CAGING_REAPER_INTERVAL": "0.5",
    "CAGING_HEARTBEAT_INTERVAL": "0.5",
    "CAGING_HEARTBEAT_TIMEOUT": "60",  # the backstop: nothing below may wait for it
}


def _consumer(server: Server) -> int:
    """The embedded worker service: the server's child running ``caging worker``."""

    def find() -> int | None:
        for pid in children(server.pid):
            try:
                if b"worker" in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0"):
                    return pid
            except OSError:
                continue
        return None

    return int(wait_for(find, 30, 0.05, "the embedded worker service"))


def _ready(server: Server, timeout: float = 30) -> None:
    wait_for(lambda: httpx.get(f"{server.url}/readyz").status_code == 200, timeout, 0.1, "/readyz to say ok")


def test_the_embedded_worker_service_is_supervised(tmp_path: Path) -> None:
    server = Server(tmp_path, SUPERVISED).start()
    try:
        _ready(server)
        first = _consumer(server)
        first_workers = children(first)
        assert first_workers
        os.kill(first, signal.SIGKILL)
        second = wait_for(lambda: (c := _consumer(server)) != first and c, 10, 0.05, "a new worker service")
        assert not alive(first)  # reaped: no zombie
        wait_for(lambda: not any(alive(p) for p in first_workers), 5, 0.05, "its workers to exit with it")
        _ready(server)
        with CagingClient(server.url) as client:
            assert client.wait_ready(client.upload(U_SHAPE).object_id, timeout=30).attempts == 1

            # The worker service and its worker killed together, mid-job: the job is run again.
            oid = client.upload(BIG).object_id
            wait_for(lambda: client.status(oid).status == "running", 30, 0.05, "the job to run")
            victims = [second, *children(second)]
            for pid in victims:
                os.kill(pid, signal.SIGKILL)
            status = client.wait_ready(oid, timeout=120)
            assert status.attempts == 2
            assert "start-up: re-enqueued 1 unfinished job(s)" in server.log()

        # /readyz from the leases: a worker service that stops renewing its lease is not alive.
        third = _consumer(server)
        os.kill(third, signal.SIGSTOP)
        try:
            wait_for(lambda: httpx.get(f"{server.url}/readyz").status_code == 503, 10, 0.1, "readyz to fail")
            assert httpx.get(f"{server.url}/readyz").json()["checks"]["workers"] == "error: no worker is alive"
        finally:
            os.kill(third, signal.SIGCONT)
        _ready(server, 10)

        # SIGTERM to the server's process group: every child exits with it.
        everyone = descendants(server.pid)
        assert len(everyone) >= 3  # the worker service, its worker and its scheduler
        assert server.proc is not None
        os.killpg(server.pid, signal.SIGTERM)
        server.proc.wait(timeout=30)
        wait_for(lambda: not any(alive(p) for p in everyone), 10, 0.1, "every child to exit")
    finally:
        server.stop()


def test_no_child_outlives_a_killed_server(tmp_path: Path) -> None:
    server = Server(tmp_path, SUPERVISED).start()
    try:
        _ready(server)
        everyone = descendants(server.pid)
        assert len(everyone) >= 3
        os.kill(server.pid, signal.SIGKILL)  # the server alone: its children are told by the kernel
        wait_for(lambda: not any(alive(p) for p in everyone), 20, 0.1, "every child to exit")
    finally:
        server.stop()


@pytest.fixture(scope="module")
def strict(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    env = {"CAGING_BODY_TIMEOUT": "1", "CAGING_MAX_CONNECTIONS": "12"}
    server = Server(tmp_path_factory.mktemp("strict"), env, extra=["--no-worker"]).start()
    yield server
    server.stop()


def _trickle(server: Server) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    s.sendall(
        b"POST /v1/objects HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        b'Content-Length: 100000\r\n\r\n{"polygons": ['
    )
    return s


def _read_all(s: socket.socket) -> bytes:
    data = b""
    while chunk := s.recv(65536):
        data += chunk
    return data


def test_a_trickling_body_is_408_and_connections_are_bounded(strict: Server) -> None:
    slow = [_trickle(strict) for _ in range(11)]  # with the probe below: the limit of 12 connections
    try:
        t0 = time.monotonic()
        for s in slow:
            s.sendall(b"[")  # a byte now and then: the deadline is for the whole body
        wait_for(lambda: httpx.get(f"{strict.url}/healthz").status_code == 503, 5, 0.05, "the connection limit")
        answers = [_read_all(s) for s in slow]  # the server closes each connection after its answer
        took = time.monotonic() - t0
        assert all(a.startswith(b"HTTP/1.1 408") for a in answers), b"|".join(a[9:12] for a in answers)
        assert b'"code":"body_timeout"' in answers[0] and b"connection: close" in answers[0].lower()
        assert took < 5.0
    finally:
        for s in slow:
            s.close()
    wait_for(lambda: httpx.get(f"{strict.url}/healthz").status_code == 200, 5, 0.05, "the limit to free up")


_POLL_HEALTHZ = """
import json, sys, time, httpx
url, seconds = sys.argv[1], float(sys.argv[2])
latencies, end = [], time.monotonic() + seconds
with httpx.Client() as client:
    while time.monotonic() < end:
        t0 = time.monotonic()
        client.get(url + "/healthz").raise_for_status()
        latencies.append(time.monotonic() - t0)
        time.sleep(0.01)
print(json.dumps(latencies))
"""


def _polygon_body(n: int) -> bytes:
    return b'{"polygons": [[' + b",".join(b"[%d.123456789, %d.987654321]" % (i, i % 7) for i in range(n)) + b"]]}"


def test_big_uploads_are_refused_or_parsed_off_the_event_loop(strict: Server) -> None:
    """Eight parallel uploads while /healthz is polled: four of 7 MB, larger than any valid object can be
    (413 before parsing), and four just under that limit with too many vertices (422 after parsing and
    validating them in worker threads). The event loop keeps answering."""
    limit = 128 * Settings.model_fields["max_vertices"].default + 65536  # object_body_limit by default
    huge, big = _polygon_body(240_000), _polygon_body(limit // 32)
    assert len(huge) > 7_000_000 and 0.9 * limit < len(big) < limit

    def upload(body: bytes) -> httpx.Response:
        return httpx.post(f"{strict.url}/v1/objects", content=body, headers={"Content-Type": "application/json"})

    # /healthz is timed from a process of its own: in this one the upload threads would hold the GIL.
    poller = subprocess.Popen([sys.executable, "-c", _POLL_HEALTHZ, strict.url, "2.5"], stdout=subprocess.PIPE)
    time.sleep(0.5)
    with concurrent.futures.ThreadPoolExecutor(8) as pool:
        uploads = [pool.submit(upload, body) for body in [huge, big] * 4]
    out, _ = poller.communicate(timeout=30)
    latencies = json.loads(out)
    for f, body in zip(uploads, [huge, big] * 4, strict=True):
        response = f.result()
        if body is huge:
            assert response.status_code == 413 and response.json()["error"]["maximum"] == limit
        else:
            assert response.status_code == 422 and response.json()["error"]["limit"] == "vertices"
    assert len(latencies) > 20 and max(latencies) < 0.3, sorted(latencies)[-5:]
