"""The solver's exception hierarchy: every bad input raises one of these, never a bare ValueError."""

from __future__ import annotations

__all__ = [
    "CagingError",
    "InvalidObjectError",
    "LimitExceededError",
    "InvalidConfigurationError",
    "ArtifactError",
]


class CagingError(Exception):
    """Base class of all errors raised by the solver."""


class InvalidObjectError(CagingError, ValueError):
    """The object is not k >= 1 disjoint simple polygons without holes.

    ``polygon`` and ``vertex`` are indices into the input as given (before normalization), or None when the
    problem is not tied to one polygon or vertex.
    """

    def __init__(self, reason: str, polygon: int | None = None, vertex: int | None = None) -> None:
        self.reason = reason
        self.polygon = polygon
        self.vertex = vertex
        where = []
        if polygon is not None:
            where.append(f"polygon {polygon}")
        if vertex is not None:
            where.append(f"vertex {vertex}")
        super().__init__(f"{', '.join(where)}: {reason}" if where else reason)

    def to_dict(self) -> dict[str, object]:
        return {"reason": self.reason, "polygon": self.polygon, "vertex": self.vertex, "message": str(self)}


class LimitExceededError(InvalidObjectError):
    """The object exceeds a configured limit (``limit`` names it, ``value`` and ``maximum`` quantify it)."""

    def __init__(self, limit: str, value: int, maximum: int) -> None:
        self.limit = limit
        self.value = value
        self.maximum = maximum
        super().__init__(f"{limit} is {value}, more than the limit of {maximum}")

    def to_dict(self) -> dict[str, object]:
        d = super().to_dict()
        d.update(limit=self.limit, value=self.value, maximum=self.maximum)
        return d


class InvalidConfigurationError(CagingError, ValueError):
    """Query configurations or paths are malformed (wrong shape, NaN or infinite coordinates).

    ``index`` is the configuration's index in a query; for paths, ``path`` and ``waypoint`` say where.
    """

    def __init__(
        self, reason: str, index: int | None = None, *, path: int | None = None, waypoint: int | None = None
    ) -> None:
        self.reason = reason
        self.index = index
        self.path = path
        self.waypoint = waypoint
        parts = (("configuration", index), ("path", path), ("waypoint", waypoint))
        where = [f"{k} {v}" for k, v in parts if v is not None]
        super().__init__(f"{', '.join(where)}: {reason}" if where else reason)


class ArtifactError(CagingError, ValueError):
    """Bytes that do not hold a valid serialized analysis (bad magic, version or layout)."""
