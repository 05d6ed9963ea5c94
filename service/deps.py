"""Dependencies injected into the routes, as ``Annotated`` aliases.

All are ``async def``: they never block, and FastAPI would run a plain ``def`` in its thread pool (a
thread hop per dependency per request, which dominated the single-query path).
"""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Request, Security
from fastapi.security import APIKeyHeader

from service.catalog import Catalog
from service.errors import ApiError
from service.metrics import Metrics
from service.settings import Settings

__all__ = ["CatalogDep", "SettingsDep", "MetricsDep", "require_api_key", "read_body", "body_too_large", "JSON"]

JSON = "application/json"


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_catalog(request: Request) -> Catalog:
    catalog: Catalog = request.app.state.catalog
    return catalog


async def get_metrics(request: Request) -> Metrics:
    metrics: Metrics = request.app.state.metrics
    return metrics


SettingsDep = Annotated[Settings, Depends(get_settings)]
CatalogDep = Annotated[Catalog, Depends(get_catalog)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]

_api_key_header = APIKeyHeader(
    name="X-API-Key",
    auto_error=False,
    description="Required on every /v1 call when the service has API keys configured (CAGING_API_KEYS).",
)


async def require_api_key(request: Request, key: Annotated[str | None, Security(_api_key_header)]) -> None:
    """401 unless no keys are configured or ``X-API-Key`` equals one of them (constant-time, all compared)."""
    keys = request.app.state.settings.api_key_bytes
    if not keys:
        return
    given = (key or "").encode()
    ok = False
    for candidate in keys:
        ok |= hmac.compare_digest(given, candidate)
    if not ok:
        raise ApiError(
            401, "unauthorized", "a valid X-API-Key header is required", headers={"WWW-Authenticate": "ApiKey"}
        )


def _accepts(accepted: tuple[str, ...], media_type: str) -> bool:
    return media_type in accepted or (
        JSON in accepted and media_type.startswith("application/") and media_type.endswith("+json")
    )


async def read_body(
    request: Request, accepted: tuple[str, ...] = (JSON,), max_bytes: int | None = None
) -> tuple[str, bytes]:
    """The body of a request and its media type, one of ``accepted`` (the first when no Content-Type is sent).

    A body of any other type is a 415 naming the type sent and the types accepted. JSON also accepts the
    ``application/*+json`` types. Routes that take more than one format pass them all and dispatch on the
    media type returned. ``max_bytes``: a limit of the route below the app's ``max_body_bytes`` (a 413
    naming it, by Content-Length or while the body streams in).
    """
    header = request.headers.get("content-type")
    media_type = header.split(";", 1)[0].strip().lower() if header else accepted[0]
    if not _accepts(accepted, media_type):
        raise ApiError(
            415,
            "unsupported_media_type",
            f"Content-Type {header!r} is not accepted here: send {' or '.join(accepted)}",
            content_type=header,
            accepted=list(accepted),
        )
    if max_bytes is None:
        return media_type, await request.body()
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > max_bytes:
        raise body_too_large(max_bytes, int(declared))
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > max_bytes:
            raise body_too_large(max_bytes, None)
        chunks.append(chunk)
    return media_type, b"".join(chunks)


def body_too_large(maximum: int, size: int | None) -> ApiError:
    """The 413 for a body over ``maximum`` bytes (``size`` when Content-Length said it)."""
    said = f"{size} bytes" if size is not None else "larger"
    return ApiError(
        413,
        "body_too_large",
        f"the body is {said}, more than the limit of {maximum} bytes",
        limit="body_bytes",
        value=size,
        maximum=maximum,
    )
