"""The SDK's retry policy against real conditions: a server that is not up yet, a 503 with Retry-After
from a service whose Redis is down, and (over a scripted transport) 429s and non-retryable errors."""

from __future__ import annotations

import asyncio
import threading
import time
from email.utils import formatdate
from pathlib import Path

import httpx
import numpy as np
import pytest
from _service_server import U_SHAPE, Server, free_port

from service.client import AsyncCagingClient, CagingAPIError, CagingClient


def test_connection_errors_are_retried_until_the_server_is_up(tmp_path: Path) -> None:
    server = Server(tmp_path, extra=["--no-worker"])
    starter = threading.Timer(1.0, server.start)
    starter.start()
    try:
        with CagingClient(server.url, retries=40, backoff=0.1, max_backoff=0.5) as client:
            t0 = time.monotonic()
            accepted = client.upload(U_SHAPE)  # refused until the server listens
            assert time.monotonic() - t0 >= 1.0
            assert accepted.status == "queued"
            with pytest.raises(TimeoutError):  # no worker in this service: it stays queued
                client.wait_ready(accepted.object_id, timeout=0.5)
    finally:
        starter.join()
        server.stop()


def test_503_with_retry_after_from_a_service_whose_redis_is_down(tmp_path: Path) -> None:
    dead = f"redis://127.0.0.1:{free_port()}/0"
    server = Server(tmp_path, {"CAGING_REDIS_URL": dead, "CAGING_RETRY_AFTER": "1"}).start()
    try:
        r = httpx.get(f"{server.url}/readyz")
        assert r.status_code == 503 and r.headers["retry-after"] == "1"
        assert r.json()["status"] == "unavailable" and r.json()["checks"]["queue"].startswith("error")
        with CagingClient(server.url, retries=2, backoff=0.01) as client:
            t0 = time.monotonic()
            with pytest.raises(CagingAPIError) as err:
                client.ready()
            assert time.monotonic() - t0 >= 2.0  # two waits of Retry-After, not of the 10 ms backoff
        assert err.value.status == 503
    finally:
        server.stop()


def _scripted(responses: list[httpx.Response], calls: list[float]) -> httpx.MockTransport:
    def handle(request: httpx.Request) -> httpx.Response:
        calls.append(time.monotonic())
        return responses.pop(0)

    return httpx.MockTransport(handle)


def test_429_honours_retry_after_in_seconds_and_as_a_date() -> None:
    calls: list[float] = []
    ok = httpx.Response(200, json={"status": "ok", "checks": {"store": "ok", "queue": "ok"}})
    responses = [
        httpx.Response(429, headers={"Retry-After": "0.3"}),
        httpx.Response(429, headers={"Retry-After": formatdate(time.time() + 2.5, usegmt=True)}),
        ok,
    ]
    with CagingClient("http://caging.test", transport=_scripted(responses, calls), backoff=0.01) as client:
        assert client.ready().status == "ok"
    assert len(calls) == 3
    assert calls[1] - calls[0] >= 0.3
    assert calls[2] - calls[1] >= 1.0  # the date is at least 1.5 s after the first call (1 s resolution)


def test_client_errors_are_not_retried_and_carry_the_body() -> None:
    calls: list[float] = []
    body = {"error": {"code": "not_found", "message": "no object with id 'x'"}}
    transport = _scripted([httpx.Response(404, json=body)], calls)
    with CagingClient("http://caging.test", transport=transport) as c, pytest.raises(CagingAPIError) as err:
        c.status("x")
    assert len(calls) == 1
    assert (err.value.status, err.value.code, err.value.message) == (404, "not_found", "no object with id 'x'")


def test_async_client_retries_and_converts_arrays() -> None:
    calls: list[float] = []
    row = {
        "separation": 1.0, "in_collision": False, "d_plus": 2.0, "squeeze_caged": True, "maximal_cage_id": 3,
        "d_minus": None, "stretch_caged": False, "minimal_cage_id": None, "trapped": False,
    }  # fmt: skip
    responses = [httpx.Response(503, headers={"Retry-After": "0"}), httpx.Response(200, json={"results": [row]})]

    async def go() -> object:
        transport = _scripted(responses, calls)
        async with AsyncCagingClient("http://caging.test", transport=transport) as client:
            return await client.query("0" * 64, np.array([[0.0, 0.0], [1.0, 0.0]]))

    answers = asyncio.run(go())
    assert len(calls) == 2
    assert answers.d_plus.tolist() == [2.0] and np.isnan(answers.d_minus).all()  # type: ignore[attr-defined]
    assert answers.maximal_cage_id.tolist() == [3] and answers.minimal_cage_id.tolist() == [-1]  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="shape"):
        CagingClient("http://caging.test").query("0" * 64, np.zeros((3, 3)))
