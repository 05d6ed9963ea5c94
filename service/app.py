"""Builds the FastAPI app: routers, error handlers, body limits, metrics, docs, and the store/queue lifespan.

``create_app(settings)`` is what ``caging serve`` runs under uvicorn; ``service.export_openapi`` calls it
to dump the spec (building the app touches no store: that happens at start-up). ``/docs`` (Swagger UI) is
served with its assets from the ``fastapi-offline`` package, so it works without a network.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from service.catalog import Catalog
from service.deps import body_too_large
from service.errors import ApiError, validation_error
from service.jobs import JobQueue
from service.metrics import Metrics, MetricsMiddleware
from service.routes import health, objects, pictures
from service.settings import Settings
from service.store import Store

__all__ = ["create_app", "API_VERSION"]

API_VERSION = "1.0.0"
log = logging.getLogger("caging.app")

_HTTP_CODES = {401: "unauthorized", 404: "not_found", 405: "method_not_allowed", 413: "body_too_large"}


class _BodyRejected(StarletteHTTPException):
    """Raised from ``receive`` mid-stream; an HTTPException so FastAPI's body parsing passes it through."""

    def __init__(self, error: ApiError) -> None:
        super().__init__(error.http_status, error.message)
        self.api_error = error


class BodyLimitMiddleware:
    """Bounds request bodies: 413 (naming the limit) for a body over ``max_bytes``, by Content-Length or
    while streaming, and 408 for a body that has not arrived in full ``timeout`` seconds after the request
    started — the connection is then closed, so a client trickling its body cannot hold it open."""

    def __init__(self, app: Any, max_bytes: int, timeout: float = 30.0) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.timeout = timeout

    def _timed_out(self) -> ApiError:
        return ApiError(
            408,
            "body_timeout",
            f"the request body did not arrive within {self.timeout:g} s",
            headers={"Connection": "close"},
            limit="body_seconds",
            maximum=self.timeout,
        )

    def _reject(self, size: int | None) -> ApiError:
        return body_too_large(self.max_bytes, size)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    size = int(value)
                except ValueError:
                    size = 0
                if size > self.max_bytes:
                    await _send_error(self._reject(size), scope, receive, send)
                    return
        seen = 0
        started = False
        deadline = asyncio.get_running_loop().time() + self.timeout

        async def limited_receive() -> Any:
            nonlocal seen
            try:
                async with asyncio.timeout_at(deadline):  # a timer handle, no task: cheap on the hot path
                    message = await receive()
            except TimeoutError:
                raise _BodyRejected(self._timed_out()) from None
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise _BodyRejected(self._reject(None))
            return message

        async def tracking_send(message: Any) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _BodyRejected as exc:
            if not started:
                await _send_error(exc.api_error, scope, receive, send)


async def _send_error(error: ApiError, scope: Any, receive: Any, send: Any) -> None:
    await _error_response(error)(scope, receive, send)


def _error_response(error: ApiError) -> JSONResponse:
    return JSONResponse(error.body(), status_code=error.http_status, headers=error.headers)


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return _error_response(exc)


async def _request_validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return _error_response(validation_error(exc.errors()))


_METHODS = ("DELETE", "GET", "HEAD", "PATCH", "POST", "PUT")


def _allowed_methods(request: Request) -> str:
    """Every method some route accepts at this path (Starlette names only the first route's)."""
    routes = request.app.router.routes
    allowed = [
        method
        for method in _METHODS
        if any(route.matches({**request.scope, "method": method})[0] is Match.FULL for route in routes)
    ]
    return ", ".join(allowed)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    error = getattr(exc, "api_error", None)
    if exc.status_code == 400:  # the framework could not decode the body (e.g. not UTF-8)
        error = ApiError(422, "malformed_json", f"the body is not valid JSON: {exc.detail}")
    if not isinstance(error, ApiError):
        code = _HTTP_CODES.get(exc.status_code, "http_error")
        headers = dict(exc.headers or {})
        if exc.status_code == 405:
            headers["Allow"] = _allowed_methods(request)
        error = ApiError(exc.status_code, code, str(exc.detail), headers=headers)
    return _error_response(error)


async def _unexpected_error(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return _error_response(ApiError(500, "internal_error", "internal server error"))


def create_app(settings: Settings | None = None) -> FastAPI:
    """The caging API for ``settings`` (default: from the environment)."""
    settings = settings or Settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store.from_settings(settings)
        queue = JobQueue(settings, store)
        app.state.catalog = Catalog(settings, store, queue)
        metrics.attach(store, queue)
        threading.Thread(target=_compile_kernels, args=(app,), name="compile-kernels", daemon=True).start()
        try:
            yield
        finally:
            store.close()

    app = FastAPIOffline(
        redoc_url=None,  # ReDoc would still fetch its logo from a CDN
        title="Two-finger caging service",
        version=API_VERSION,
        description=(
            "Upload a polygonal object once; a worker precomputes its caging graph; then ask fast questions: "
            "maximal (squeeze) and minimal (stretch) cages, and d+ / d- for batches of finger configurations."
        ),
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.kernels = "compiling: the solver's kernels"
    app.include_router(objects.hot_router)  # first: the query route is the hot path, matched in order
    app.include_router(objects.router)
    app.include_router(objects.fleet_router)
    app.include_router(health.router)
    app.include_router(pictures.router)
    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(RequestValidationError, _request_validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected_error)
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes, timeout=settings.body_timeout)
    app.add_middleware(MetricsMiddleware, metrics=metrics)
    return app


def _compile_kernels(app: FastAPI) -> None:
    """Load (or, with a cold cache, compile) the solver's kernels before ``/readyz`` says ok."""
    from service.warmup import compile_kernels

    try:
        seconds = compile_kernels(meshes=app.state.settings.warmup_3d)
        log.info("solver kernels ready in %.2fs", seconds)
        app.state.kernels = "ok"
    except Exception as exc:  # the kernels then compile on first use
        log.exception("compiling the solver's kernels failed")
        app.state.kernels = f"error: {type(exc).__name__}"
