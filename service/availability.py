"""Fail fast when a dependency is down: ``Guard`` turns its failures into ``Unavailable`` (a 503).

Every call into the store (record index, blobs) and the queue runs under the guard of its dependency. A
connection or timeout error becomes ``Unavailable`` naming the dependency, and for ``cooldown`` seconds
after it every call fails at once without touching the dependency: the API's hot path runs store calls on
the event loop, and without this each request would wait out its own socket timeout while the others queue
behind it. The first call after the cooldown tries again; a success closes the guard.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, TypeVar

from service.errors import Unavailable

__all__ = ["Guard", "guarded", "redis_errors"]

log = logging.getLogger("caging.availability")

R = TypeVar("R")


class Guard:
    """The availability of one dependency: ``with guard: ...`` raises ``Unavailable`` when it is down."""

    def __init__(
        self, dependency: str, backend: str, errors: tuple[type[BaseException], ...], cooldown: float = 1.0
    ) -> None:
        self.dependency = dependency
        self.backend = backend
        self.errors = errors
        self.cooldown = cooldown
        self._down_until = 0.0
        self._failure = ""
        self._lock = threading.Lock()

    @property
    def retry_after(self) -> int:
        return max(1, round(self.cooldown))

    def _unavailable(self) -> Unavailable:
        return Unavailable(self.dependency, self.backend, self._failure, self.retry_after)

    def __enter__(self) -> Guard:
        if self._down_until and time.monotonic() < self._down_until:
            raise self._unavailable()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if exc is None:
            self._down_until = 0.0
            return
        if isinstance(exc, self.errors) and not isinstance(exc, Unavailable):
            with self._lock:
                first = not self._down_until
                self._failure = _describe(exc)
                self._down_until = time.monotonic() + self.cooldown
            if first:  # log once per outage, with the details the client is not shown
                log.warning("%s (%s) unavailable: %s: %s", self.dependency, self.backend, type(exc).__name__, exc)
            raise self._unavailable() from exc


def guarded(method: Callable[..., R]) -> Callable[..., R]:
    """Run a backend method under ``self.guard``."""

    @functools.wraps(method)
    def call(self: Any, *args: Any, **kwargs: Any) -> R:
        with self.guard:
            return method(self, *args, **kwargs)

    return call


def _describe(exc: BaseException) -> str:
    """What kind of failure, without addresses (redis-py's messages name the host and port)."""
    name = type(exc).__name__
    lowered = str(exc).lower()
    if "timeout" in name.lower() or "timed out" in lowered:
        return "no answer within the timeout"
    if "refused" in lowered:
        return "connection refused"
    return name


def redis_errors() -> tuple[type[BaseException], ...]:
    """The Redis client's errors that mean "not reachable now" (not a bad command)."""
    import redis

    return (redis.ConnectionError, redis.TimeoutError, OSError)
