"""The solver's exception hierarchy: every bad input raises one of these, never a bare ValueError."""

from __future__ import annotations

__all__ = [
    "CagingError",
    "InvalidArgumentError",
    "InvalidObjectError",
    "LimitExceededError",
    "InvalidFormatError",
    "OutOfRangeError",
    "InvalidConfigurationError",
    "ArtifactError",
    "InvalidMeshError",
    "MeshLimitExceededError",
    "MissingDependencyError",
    "UnsupportedError",
    "TetrahedralizationError",
]


class CagingError(Exception):
    """Base class of all errors raised by the solver."""


class InvalidArgumentError(CagingError, ValueError):
    """An argument of a solver call that is not one of its allowed values (a method, kind or problem name, an
    array of the wrong shape), or a request the analysis at hand was not built for."""


class InvalidObjectError(CagingError, ValueError):
    """The object is not k >= 1 disjoint simple polygons, each with disjoint simple holes strictly inside it.

    ``polygon``, ``hole`` and ``vertex`` are indices into the input as given (before normalization): the
    polygon, the hole of that polygon (``vertex`` is then a vertex of the hole's ring), or None when the
    problem is not tied to one of them.
    """

    #: defaults for the subclasses that name other places (a format's ring, a mesh's face) and set their own
    polygon: int | None = None
    hole: int | None = None

    def __init__(
        self, reason: str, polygon: int | None = None, vertex: int | None = None, *, hole: int | None = None
    ) -> None:
        self.reason = reason
        self.polygon = polygon
        self.hole = hole
        self.vertex = vertex
        where = [f"{k} {v}" for k, v in (("polygon", polygon), ("hole", hole), ("vertex", vertex)) if v is not None]
        super().__init__(f"{', '.join(where)}: {reason}" if where else reason)

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"reason": self.reason, "polygon": self.polygon, "vertex": self.vertex}
        if self.hole is not None:
            d["hole"] = self.hole
        d["message"] = str(self)
        return d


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


class InvalidFormatError(InvalidObjectError):
    """A GeoJSON, WKT or shapely object, or a mask, that does not describe polygons (:mod:`solver.formats`,
    :mod:`solver.trace`): wrong geometry type, empty, bad or 3D coordinates, a conflicting finger radius.

    ``format`` names the input format; ``feature`` is the index of a GeoJSON feature, ``polygon`` the index of
    the polygon in the document produced (polygons in reading order), ``ring`` the ring in that polygon (0: the
    exterior, 1...: the holes), ``vertex`` the position in that ring as given; each is None when the problem
    is not tied to one.
    """

    def __init__(
        self,
        reason: str,
        format: str,
        *,
        feature: int | None = None,
        polygon: int | None = None,
        ring: int | None = None,
        vertex: int | None = None,
    ) -> None:
        self.format = format
        self.feature = feature
        self.ring = ring
        parts = (("feature", feature), ("polygon", polygon), ("ring", ring), ("position", vertex))
        where = [f"{k} {v}" for k, v in parts if v is not None]
        CagingError.__init__(self, f"{format}: {', '.join(where)}: {reason}" if where else f"{format}: {reason}")
        self.reason = reason
        self.polygon = polygon
        self.vertex = vertex

    def to_dict(self) -> dict[str, object]:
        d = super().to_dict()
        d.update(format=self.format, feature=self.feature, ring=self.ring)
        return d


class OutOfRangeError(InvalidObjectError):
    """The object lies outside the input range in which the solver's answers are exact (see
    :mod:`solver.geometry`, "Input range"). ``cause`` names the bound: ``overflow`` (a coordinate or the finger
    radius too large), ``underflow`` (the object too small), ``radius_too_large`` (the finger radius too large
    for the object), ``feature_too_small`` (an edge, or a gap between edges, too small for the object's size or
    for the precision of its coordinates). ``value`` and ``bound`` quantify it."""

    def __init__(
        self, cause: str, reason: str, value: float, bound: float, polygon: int | None = None, vertex: int | None = None
    ) -> None:
        self.cause = cause
        self.value = value
        self.bound = bound
        super().__init__(reason, polygon, vertex)

    def to_dict(self) -> dict[str, object]:
        d = super().to_dict()
        d.update(cause=self.cause, value=self.value, bound=self.bound)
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


class InvalidMeshError(InvalidObjectError):
    """A triangle mesh that is not one or more disjoint, closed, consistently outward-oriented, non-self-
    intersecting bodies (3D objects, :mod:`solver.mesh`).

    ``face`` and ``vertex`` are indices into the input as given; ``edge`` is a pair of input vertex indices;
    ``body`` the index of a connected component (bodies numbered by their lowest face index); each is None
    when the problem is not tied to one.
    """

    def __init__(
        self,
        reason: str,
        *,
        face: int | None = None,
        edge: tuple[int, int] | None = None,
        vertex: int | None = None,
        body: int | None = None,
        other_face: int | None = None,
    ) -> None:
        self.face = face
        self.edge = edge
        self.body = body
        self.other_face = other_face
        where = []
        if body is not None:
            where.append(f"body {body}")
        if face is not None:
            where.append(f"face {face}")
        if edge is not None:
            where.append(f"edge ({edge[0]}, {edge[1]})")
        if vertex is not None and edge is None:
            where.append(f"vertex {vertex}")
        CagingError.__init__(self, f"{', '.join(where)}: {reason}" if where else reason)
        self.reason = reason
        self.vertex = vertex

    def to_dict(self) -> dict[str, object]:
        return {
            "reason": self.reason,
            "face": self.face,
            "edge": list(self.edge) if self.edge is not None else None,
            "vertex": self.vertex,
            "body": self.body,
            "other_face": self.other_face,
            "message": str(self),
        }


class MeshLimitExceededError(InvalidMeshError, LimitExceededError):
    """The mesh exceeds a configured limit (``limit`` names it: faces or vertices)."""

    def __init__(self, limit: str, value: int, maximum: int) -> None:
        self.limit = limit
        self.value = value
        self.maximum = maximum
        InvalidMeshError.__init__(self, f"{limit} is {value}, more than the limit of {maximum}")

    def to_dict(self) -> dict[str, object]:
        d = InvalidMeshError.to_dict(self)
        d.update(limit=self.limit, value=self.value, maximum=self.maximum)
        return d


class MissingDependencyError(CagingError, ImportError):
    """An optional dependency is not installed; ``extra`` names the pip extra that brings it."""

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{purpose} needs the optional package {package!r}: install the solver with its [{extra}] extra "
            f"(pip install 'two-finger-caging[{extra}]')"
        )


class UnsupportedError(CagingError, NotImplementedError):
    """A request the solver does not implement for this kind of object (e.g. minimal cages of 3D meshes)."""


class TetrahedralizationError(UnsupportedError):
    """A valid mesh whose free space the solver cannot decompose: TetGen's constrained tetrahedralisation
    without Steiner points on the mesh's faces failed, or its output did not pass the exact checks of
    :mod:`solver.cells3d` (``reason`` says which). The mesh is not wrong, but this method cannot analyse it
    as given: a small perturbation or a remeshing of the surface usually helps. ``face`` names a mesh face
    when the failure is tied to one (input index), else None."""

    def __init__(self, reason: str, face: int | None = None) -> None:
        self.reason = reason
        self.face = face
        where = f"face {face}: " if face is not None else ""
        super().__init__(f"{where}the constrained tetrahedralisation of the free space failed: {reason}")

    def to_dict(self) -> dict[str, object]:
        return {"reason": self.reason, "face": self.face, "message": str(self)}
