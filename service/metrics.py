"""Prometheus metrics of one API process: request latencies, queue depth, jobs by state, cache hits.

Latencies are observed by a pure ASGI middleware (labelled by route template, not raw path); the other
figures are read at scrape time from the store and the queue by a custom collector.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector

if TYPE_CHECKING:
    from service.jobs import JobQueue
    from service.store import Store

__all__ = ["Metrics", "MetricsMiddleware", "CONTENT_TYPE_LATEST"]

log = logging.getLogger("caging.metrics")

_BUCKETS = (0.0005, 0.001, 0.002, 0.003, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)


class _RuntimeCollector(Collector):
    def __init__(self, store: Store, queue: JobQueue) -> None:
        self.store = store
        self.queue = queue

    def collect(self) -> Iterator[Metric]:
        try:
            depth = GaugeMetricFamily("caging_queue_depth", "Jobs waiting in the queue (queued and scheduled).")
            depth.add_metric([], self.queue.depth())
            yield depth
        except Exception as exc:  # the queue being down must not break the scrape
            log.warning("queue depth unavailable: %s", exc)
        try:
            jobs = GaugeMetricFamily("caging_jobs", "Objects by job state.", labels=["state"])
            for state, n in self.store.index.count_by_state().items():
                jobs.add_metric([state], n)
            yield jobs
        except Exception as exc:
            log.warning("job counts unavailable: %s", exc)
        hits = CounterMetricFamily("caging_cache_hits", "Loaded-analysis LRU hits in this process.")
        hits.add_metric([], self.store.cache_hits)
        yield hits
        misses = CounterMetricFamily("caging_cache_misses", "Loaded-analysis LRU misses (artifact loads).")
        misses.add_metric([], self.store.cache_misses)
        yield misses


class Metrics:
    """A registry of its own per app (several apps may live in one process, e.g. in tests)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.latency = Histogram(
            "caging_http_request_duration_seconds",
            "HTTP request latency by method, route template and status.",
            ["method", "route", "status"],
            buckets=_BUCKETS,
            registry=self.registry,
        )
        self._runtime: _RuntimeCollector | None = None
        self._children: dict[tuple[str, str, str], Any] = {}

    def observe(self, method: str, route: str, status: int, seconds: float) -> None:
        """Record one request (the labelled child is looked up once per label set, not per request)."""
        key = (method, route, str(status))
        child = self._children.get(key)
        if child is None:
            child = self._children[key] = self.latency.labels(*key)
        child.observe(seconds)

    def attach(self, store: Store, queue: JobQueue) -> None:
        """Report the figures of ``store`` and ``queue`` (replacing any attached before)."""
        if self._runtime is not None:
            self.registry.unregister(self._runtime)
        self._runtime = _RuntimeCollector(store, queue)
        self.registry.register(self._runtime)

    def render(self) -> bytes:
        return generate_latest(self.registry)


class MetricsMiddleware:
    """Times every HTTP request and observes it under its route template (``unmatched`` when none)."""

    def __init__(self, app: Any, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        status = 500

        async def send_wrapper(message: Any) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            await send(message)

        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            template = getattr(scope.get("route"), "path", None) or "unmatched"
            self.metrics.observe(scope["method"], template, status, time.perf_counter() - start)
