"""``ApiError``: a client error with an HTTP status, a stable code and the details of what and where.

The app turns it into ``{"error": {"code", "message", ...}}`` (``schemas.ErrorOut``); the CLI prints its
message. No FastAPI here, so the CLI and the SDK-side helpers can raise and read it.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["ApiError", "Unavailable", "validation_error", "solver_error", "location", "limit_code"]


class ApiError(Exception):
    """An error answered with ``http_status``; ``fields`` go into the body beside ``code`` and ``message``."""

    def __init__(
        self,
        http_status: int,
        code: str,
        message: str,
        *,
        headers: Mapping[str, str] | None = None,
        **fields: Any,
    ) -> None:
        super().__init__(message)
        self.http_status = http_status
        self.code = code
        self.message = message
        self.headers = dict(headers or {})
        self.fields = fields

    def body(self) -> dict[str, Any]:
        return {"error": {"code": self.code, "message": self.message, **self.fields}}


class Unavailable(ApiError):
    """A dependency (``"store"`` or ``"queue"``) did not answer: a 503 naming it, with ``Retry-After``.

    The message names the dependency, its backend and the kind of failure, never an address: the body is
    also what ``/readyz`` (open without a key) reports.
    """

    def __init__(self, dependency: str, backend: str, failure: str, retry_after: int = 1) -> None:
        super().__init__(
            503,
            "unavailable",
            f"the {dependency} ({backend}) is unavailable: {failure}; retry later",
            headers={"Retry-After": str(retry_after)},
            dependency=dependency,
        )
        self.dependency = dependency


def location(loc: Sequence[str | int]) -> str:
    """A pydantic location as a path: ``("configurations", 3, 0, 1)`` -> ``configurations[3][0][1]``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "body"


def validation_error(errors: Iterable[Mapping[str, Any]], *, strip: str | None = "body") -> ApiError:
    """A 422 for pydantic/FastAPI validation errors: each error's location, message and type; no echoed input."""
    items = []
    for e in errors:
        loc = list(e.get("loc", ()))
        if strip is not None and loc[:1] == [strip]:
            loc = loc[1:]
        items.append({"loc": loc, "msg": str(e.get("msg", "")), "type": str(e.get("type", ""))})
    if any(i["type"] == "json_invalid" for i in items):
        first = next(i for i in items if i["type"] == "json_invalid")
        return ApiError(422, "malformed_json", f"the body is not valid JSON: {first['msg']}", errors=items)
    first = items[0] if items else {"loc": [], "msg": "invalid request"}
    message = f"{location(first['loc'])}: {first['msg']}"
    if len(items) > 1:
        message += f" (and {len(items) - 1} more)"
    return ApiError(422, "invalid_request", message, errors=items)


def limit_code(limit: object) -> str:
    """The code of a limit: the solver names some limits in prose (``"vertices after growing by the finger
    radius"``); the API's ``limit`` field is always the leading identifier (``"vertices"``)."""
    match = re.match(r"[a-z_]+", str(limit))
    return match.group(0) if match else "unknown"


def solver_error(exc: Exception) -> ApiError:
    """A 422 for the solver's ``InvalidObjectError`` / ``LimitExceededError`` / ``OutOfRangeError`` /
    ``InvalidConfigurationError``,
    and ``UnsupportedError`` (code ``unsupported``: a valid request this solver does not compute, such as the
    minimal cages of a mesh, or a mesh whose free space TetGen cannot tetrahedralise)."""
    to_dict = getattr(exc, "to_dict", None)
    fields: dict[str, Any] = dict(to_dict()) if callable(to_dict) else {}
    fields.pop("message", None)
    if isinstance(exc, NotImplementedError):  # solver.UnsupportedError (the service need not import the solver)
        code = "unsupported"
    elif "limit" in fields:
        code = "limit_exceeded"
        fields["limit"] = limit_code(fields["limit"])
    elif "cause" in fields:  # solver.OutOfRangeError: outside the input range (overflow, underflow, ...)
        code = "out_of_range"
    elif "index" in fields or hasattr(exc, "index"):
        code = "invalid_configuration"
        fields.setdefault("index", getattr(exc, "index", None))
    else:
        code = "invalid_object"
    return ApiError(422, code, str(exc), **fields)
