"""Liveness, readiness (store, queue, a live worker, compiled kernels) and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.concurrency import run_in_threadpool

from service.deps import CatalogDep, MetricsDep, SettingsDep
from service.errors import ApiError
from service.metrics import CONTENT_TYPE_LATEST
from service.schemas import Health, Readiness

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz() -> Health:
    """The process is up."""
    return Health(status="ok")


def _failure(exc: Exception) -> str:
    """A failed check, without addresses: this endpoint is open without a key."""
    return f"error: {exc.message}" if isinstance(exc, ApiError) else f"error: {type(exc).__name__}"


@router.get("/readyz", response_model=Readiness, responses={503: {"model": Readiness}})
async def readyz(request: Request, catalog: CatalogDep, settings: SettingsDep, response: Response) -> Readiness:
    """Ready to serve: the store and the queue answer, a worker service is alive and has compiled the
    solver's kernels (from the workers' leases), and so has this process; 503 naming what is not."""

    def check() -> dict[str, str]:
        checks = {}
        for name, ping in (("store", catalog.store.ping), ("queue", catalog.queue.ping)):
            try:
                ping()
                checks[name] = "ok"
            except Exception as exc:
                checks[name] = _failure(exc)
        try:
            checks["workers"] = catalog.queue.workers().check()
        except Exception as exc:
            checks["workers"] = _failure(exc)
        checks["kernels"] = request.app.state.kernels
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
