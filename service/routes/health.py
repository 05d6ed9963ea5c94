"""Liveness, readiness (store and queue reachable) and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool

from service.deps import CatalogDep, MetricsDep, SettingsDep
from service.metrics import CONTENT_TYPE_LATEST
from service.schemas import Health, Readiness

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz() -> Health:
    """The process is up."""
    return Health(status="ok")


@router.get("/readyz", response_model=Readiness, responses={503: {"model": Readiness}})
async def readyz(catalog: CatalogDep, settings: SettingsDep, response: Response) -> Readiness:
    """The store (index and blobs) and the queue answer; 503 naming the failing check otherwise."""

    def check() -> dict[str, str]:
        checks = {}
        for name, ping in (("store", catalog.store.ping), ("queue", catalog.queue.ping)):
            try:
                ping()
                checks[name] = "ok"
            except Exception as exc:
                checks[name] = f"error: {type(exc).__name__}: {exc}"
        return checks

    checks = await run_in_threadpool(check)
    ok = all(v == "ok" for v in checks.values())
    if not ok:
        response.status_code = 503
        response.headers["Retry-After"] = str(settings.retry_after)
    return Readiness(status="ok" if ok else "unavailable", checks=checks)


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {"schema": {"type": "string"}}}}},
)
async def metrics(metrics: MetricsDep) -> Response:
    """Prometheus text exposition: request latencies, queue depth, jobs by state, cache hits and misses."""
    body = await run_in_threadpool(metrics.render)
    return Response(body, media_type=CONTENT_TYPE_LATEST)
