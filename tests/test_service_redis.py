"""The scale-out mode against the real Redis at 127.0.0.1:6379: two API replicas, two worker services.

Index, queue (RedisHuey) and artifacts all live in Redis under a key prefix of this test's own, and every
process has a data directory of its own, so nothing is shared but Redis. The keys are deleted afterwards.
"""

from __future__ import annotations

import concurrent.futures
import os
import signal
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import redis
from _service_server import BOTTLE, CUPS, REDIS_URL, Process, Server, configurations, redis_cleanup, star, wait_for

import solver
from service.client import CagingClient
from service.records import ObjectRecord, RedisIndex

pytestmark = pytest.mark.redis


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory):
    try:
        redis.Redis.from_url(REDIS_URL, socket_connect_timeout=2).ping()
    except redis.RedisError as exc:  # not a skip: `make test` runs these, and CI starts Redis
        pytest.fail(f"Redis at {REDIS_URL} is not reachable: {exc}")
    prefix = f"cagingtest{uuid.uuid4().hex[:12]}"
    env = {
        "CAGING_REDIS_URL": REDIS_URL,
        "CAGING_REDIS_PREFIX": prefix,
        "CAGING_ARTIFACTS": "redis",
        "CAGING_WORKERS": "1",
        "CAGING_HEARTBEAT_INTERVAL": "0.5",
        "CAGING_HEARTBEAT_TIMEOUT": "60",  # the backstop: dead workers must be found sooner
        "CAGING_LEASE_TIMEOUT": "2",
        "CAGING_REAPER_INTERVAL": "0.5",
    }
    root = tmp_path_factory.mktemp("redis")
    workers = [Process(["worker"], root / f"worker{i}", env).start() for i in range(2)]
    apis = [Server(root / f"api{i}", env) for i in range(2)]
    try:
        for api in apis:
            api.start()
        yield {"prefix": prefix, "apis": apis, "workers": workers}
    finally:
        for p in [*apis, *workers]:
            p.stop()
        assert redis_cleanup(prefix) > 0
        assert redis_cleanup(prefix) == 0


def _index(prefix: str) -> RedisIndex:
    return RedisIndex(redis.Redis.from_url(REDIS_URL), prefix)


def test_replicas_and_workers_share_only_redis(cluster: dict) -> None:
    a, b = cluster["apis"]
    with CagingClient(a.url) as ca, CagingClient(b.url) as cb:
        assert ca.ready().checks == {"store": "ok", "queue": "ok", "workers": "ok", "kernels": "ok"}
        oid = ca.upload(BOTTLE).object_id
        status = cb.wait_ready(oid, timeout=60)
        ref = solver.analyze(solver.make_object(BOTTLE).canonical_polygons())
        assert status.counts.model_dump() == ref.counts
        assert [c.d_plus for c in cb.maximal_cages(oid)] == [c.d_plus for c in ref.maximal_cages]
        assert [c.d_minus for c in ca.minimal_cages(oid)] == [c.d_minus for c in ref.minimal_cages]
        configs = configurations(BOTTLE, 1000, seed=9)
        got, want = cb.query(oid, configs), ref.query(configs)
        np.testing.assert_array_equal(got.d_plus, want.d_plus)
        np.testing.assert_array_equal(got.d_minus, want.d_minus)
        np.testing.assert_array_equal(got.minimal_cage_id, want.minimal_cage_id)
    for process in [a, b, *cluster["workers"]]:  # no artifact or index on any local disk
        assert not list(Path(process.data_dir).rglob("*.analysis"))
        assert not (Path(process.data_dir) / "index.sqlite3").exists()


def test_concurrent_uploads_through_both_replicas_compute_once(cluster: dict) -> None:
    urls = [api.url for api in cluster["apis"]]
    clients = [CagingClient(url) for url in urls]
    try:
        with concurrent.futures.ThreadPoolExecutor(8) as pool:
            ids = set(pool.map(lambda i: clients[i % 2].upload(CUPS).object_id, range(16)))
        (oid,) = ids
        assert clients[1].wait_ready(oid, timeout=60).attempts == 1
        logs = "".join(w.log() for w in cluster["workers"])
        assert logs.count(f"job {oid} ready") == 1
    finally:
        for c in clients:
            c.close()


def test_a_killed_worker_service_is_taken_over(cluster: dict) -> None:
    a, _ = cluster["apis"]
    index = _index(cluster["prefix"])
    polygons = star(1200, seed=33)
    with CagingClient(a.url) as client:
        oid = client.upload(polygons).object_id

        def running() -> ObjectRecord | None:
            rec = index.get(oid)
            return rec if rec is not None and rec.state == "running" and rec.progress > 0 else None

        rec = wait_for(running, 60, 0.05, "the job to run")
        pid = int(rec.worker.rsplit(":", 1)[1])
        victim = next(w for w in cluster["workers"] if _in_group(pid, w.pid))
        victim.stop(signal.SIGKILL)  # the whole worker service: consumer and its worker process
        t_kill = time.monotonic()
        wait_for(lambda: (r := index.get(oid)) is not None and r.attempts == 2, 30, 0.05, "the takeover")
        assert time.monotonic() - t_kill < 8.0  # its lease (2 s) expired: no waiting for the heartbeat
        status = client.wait_ready(oid, timeout=120)
        assert status.attempts == 2
        survivor = next(w for w in cluster["workers"] if w is not victim)
        assert f"job {oid} re-enqueued (running, attempts 1): its worker service stopped" in survivor.log()
        assert f"job {oid} ready" in survivor.log()
        ref = solver.analyze(solver.make_object(polygons).canonical_polygons())
        configs = configurations(polygons, 200, seed=2)
        np.testing.assert_array_equal(client.query(oid, configs).d_plus, ref.query(configs).d_plus)
    counts = index.count_by_state()
    assert counts["ready"] == 3 and counts["queued"] == counts["running"] == 0


def test_a_killed_worker_process_is_replaced_by_its_consumer(cluster: dict) -> None:
    a, _ = cluster["apis"]
    index = _index(cluster["prefix"])
    polygons = star(1200, seed=34)
    with CagingClient(a.url) as client:
        oid = client.upload(polygons).object_id
        rec = wait_for(lambda: (r := index.get(oid)) and r.state == "running" and r.progress > 0 and r, 60, 0.05)
        os.kill(int(rec.worker.rsplit(":", 1)[1]), signal.SIGKILL)  # one worker process, not its service
        t_kill = time.monotonic()
        wait_for(lambda: (r := index.get(oid)) is not None and r.attempts == 2, 30, 0.05, "the re-enqueue")
        assert time.monotonic() - t_kill < 5.0
        assert client.wait_ready(oid, timeout=120).attempts == 2
    assert f"job {oid} re-enqueued (running, attempts 1): its worker" in "".join(w.log() for w in cluster["workers"])


def _in_group(pid: int, leader: int) -> bool:
    try:
        return os.getpgid(pid) == leader
    except ProcessLookupError:
        return False
