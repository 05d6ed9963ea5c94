"""Request and response models of the HTTP API, shared by the server and the SDK.

This module must not import FastAPI (nor the solver): ``service.client`` builds on it with httpx alone.
Field names are the product's vocabulary (docs/architecture.md) and are used verbatim.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "Coordinate",
    "Point",
    "Configuration",
    "Point3",
    "Configuration3",
    "JobStatus",
    "ObjectKind",
    "ObjectIn",
    "MeshData",
    "MeshIn",
    "ObjectAccepted",
    "Counts",
    "ObjectStatus",
    "Grasp",
    "MaximalCage",
    "MinimalCage",
    "MaximalCages",
    "MinimalCages",
    "QueryIn",
    "MeshQueryIn",
    "QueryResult",
    "QueryOut",
    "ObjectQueryIn",
    "MultiQueryIn",
    "ObjectQueryOut",
    "MultiQueryOut",
    "PathsIn",
    "PathPoint",
    "Violation",
    "SqueezeVerdict",
    "StretchVerdict",
    "PathResult",
    "PathsOut",
    "PlanIn",
    "PlanOut",
    "ErrorDetail",
    "ErrorOut",
    "Health",
    "Readiness",
]

Coordinate = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A finite JSON number (booleans and numeric strings are rejected)."""
Point = tuple[Coordinate, Coordinate]
Configuration = tuple[Point, Point]
Point3 = tuple[Coordinate, Coordinate, Coordinate]
Configuration3 = tuple[Point3, Point3]
FaceIndex = Annotated[int, Field(strict=True, ge=0)]
JobStatus = Literal["queued", "running", "ready", "failed"]
ObjectKind = Literal["polygons", "mesh"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObjectIn(_Model):
    """An object to analyse: k >= 1 disjoint simple polygons (vertex lists, not closed), optionally their
    holes, and a finger radius."""

    polygons: list[Annotated[list[Point], Field(min_length=3)]] = Field(min_length=1)
    holes: list[list[Annotated[list[Point], Field(min_length=3)]]] | None = Field(
        None,
        description="per polygon (parallel to `polygons`) a list of hole rings (vertex lists, not closed, either "
        "orientation), each simple and strictly inside its polygon, the holes of a polygon disjoint; no polygon "
        "may lie inside a hole. A finger inside a hole is trapped. Absent or all empty: the same object (and "
        "object id) as without the key",
    )
    finger_radius: Coordinate = Field(0.0, ge=0.0)


class MeshData(_Model):
    """A closed triangle mesh: vertices and faces (vertex indices, counter-clockwise seen from outside)."""

    vertices: list[Point3] = Field(min_length=4)
    faces: list[tuple[FaceIndex, FaceIndex, FaceIndex]] = Field(min_length=4)


class MeshIn(_Model):
    """A 3D object: one or more disjoint closed bodies as one triangle mesh, and the finger radius (0: point
    fingers; ball fingers are not supported for meshes yet)."""

    mesh: MeshData
    finger_radius: Coordinate = Field(0.0, ge=0.0)


class ObjectAccepted(_Model):
    object_id: str = Field(pattern=r"^[0-9a-f]{64}$")
    status: JobStatus


class Counts(_Model):
    maximal_cages: int | None = None
    minimal_cages: int | None = None


class ObjectStatus(_Model):
    object_id: str
    status: JobStatus
    progress: float = Field(ge=0.0, le=1.0)
    stage: str = ""
    kind: ObjectKind = Field("polygons", description="polygons (2D) or mesh (3D)")
    n_vertices: int
    n_polygons: int | None = Field(None, description="polygons of a 2D object (null for a mesh)")
    n_holes: int | None = Field(None, description="holes of a 2D object's polygons (null for a mesh)")
    n_faces: int | None = Field(None, description="faces of a mesh (null for polygons)")
    n_bodies: int | None = Field(None, description="bodies of a mesh (null for polygons)")
    finger_radius: float
    attempts: int = 0
    error: str | None = None
    counts: Counts = Counts()
    timings: dict[str, float] = {}


class Grasp(_Model):
    """A cage's grasp: fingers at u and v (x, y for polygons; x, y, z for a mesh), u before v."""

    u: tuple[float, float] | tuple[float, float, float]
    v: tuple[float, float] | tuple[float, float, float]
    separation: float


_PIECES = "member pieces as element index pairs (absent with `pieces=false`)"
_MARGIN = "the cage's strength, by which the list is ranked"


class MaximalCage(_Model):
    """A maximal (squeeze) cage: caged while the separation stays below ``d_plus``; ``cage_id`` is its rank."""

    cage_id: int
    d_plus: float
    margin: float = Field(description=f"d_plus - grasp.separation: {_MARGIN}")
    grasp: Grasp
    pieces: list[list[int]] | None = Field(None, description=_PIECES)


class MinimalCage(_Model):
    """A minimal (stretch) cage: caged while the separation stays above ``d_minus``; ``cage_id`` is its rank."""

    cage_id: int
    d_minus: float
    margin: float = Field(description=f"grasp.separation - d_minus: {_MARGIN}")
    grasp: Grasp
    pieces: list[list[int]] | None = Field(None, description=_PIECES)


class _CagePage(_Model):
    total: int = Field(description="the number of cages that match the filter (all pages)")
    has_more: bool = Field(description="whether a next page follows")
    next_cursor: str | None = Field(None, description="pass as `cursor` for the next page (null on the last)")
    next: str | None = Field(None, description="the URL of the next page (null on the last), also in `Link`")


class MaximalCages(_CagePage):
    """A page of maximal cages, strongest first."""

    cages: list[MaximalCage]


class MinimalCages(_CagePage):
    """A page of minimal cages, strongest first."""

    cages: list[MinimalCage]


class QueryIn(_Model):
    """A batch of finger configurations ``[[ux, uy], [vx, vy]]``, answered in request order."""

    configurations: list[Configuration] = Field(min_length=1)


class MeshQueryIn(_Model):
    """A batch of finger configurations ``[[ux, uy, uz], [vx, vy, vz]]`` for a mesh, answered in request order."""

    configurations: list[Configuration3] = Field(min_length=1)


_TRAPPED_NULL = "; null when in collision or trapped"


class QueryResult(_Model):
    """One configuration's answer; d values and cage ids are null when they do not apply. For a mesh, stretch
    is not computed: ``d_minus`` and ``minimal_cage_id`` are null and ``stretch_caged`` is false."""

    separation: float = Field(description="the distance of the two fingers (always given)")
    in_collision: bool = Field(description="a finger is strictly inside the object (touching is allowed)")
    d_plus: float | None = Field(description="d⁺: the largest separation the squeeze cage allows" + _TRAPPED_NULL)
    squeeze_caged: bool = Field(description="caged by squeezing (separation < d⁺), or trapped")
    maximal_cage_id: int | None = Field(description="the maximal cage holding it" + _TRAPPED_NULL)
    d_minus: float | None = Field(description="d⁻: the least separation the stretch cage allows" + _TRAPPED_NULL)
    stretch_caged: bool = Field(description="caged by stretching (separation > d⁻), or trapped")
    minimal_cage_id: int | None = Field(description="the minimal cage holding it" + _TRAPPED_NULL)
    trapped: bool = Field(
        False,
        description="a finger is inside a hole of the object (its boundary included) and neither is in collision: "
        "the object cannot escape whatever the other finger does, so the configuration is squeeze- and "
        "stretch-caged with d_plus, d_minus and the cage ids null (always false for a mesh)",
    )


class QueryOut(_Model):
    results: list[QueryResult]


class ObjectQueryIn(_Model):
    """One object's configurations in a query of several objects (points of 2 or 3 coordinates)."""

    object_id: str
    configurations: list[Configuration | Configuration3] = Field(min_length=1)


class MultiQueryIn(_Model):
    """Configurations of several objects at once (``POST /v1/queries``), answered per object in request order."""

    objects: list[ObjectQueryIn] = Field(min_length=1)


class ObjectQueryOut(_Model):
    """One object's answers (``results``), or why it has none (``error``: not found, not ready, invalid)."""

    object_id: str
    results: list[QueryResult] | None = None
    error: ErrorDetail | None = None


class MultiQueryOut(_Model):
    objects: list[ObjectQueryOut]


class PathsIn(_Model):
    """Paths of waypoints ``[[ux, uy], [vx, vy]]``: between consecutive waypoints both fingers move linearly
    with the same parameter t in [0, 1]. A path of one waypoint is a placement."""

    paths: list[Annotated[list[Configuration], Field(min_length=1)]] = Field(min_length=1)


class PathPoint(_Model):
    """Where on a path: segment k (from waypoint k to k + 1), its parameter t, and the fingers there."""

    segment: int
    t: float
    u: Point
    v: Point


class Violation(PathPoint):
    """The first violation: the fingers enter the object (``collision``), the separation reaches the critical
    value (``separation reached d_plus`` / ``d_minus``), or the configuration leaves the cage (``not caged``)."""

    reason: Literal["collision", "separation reached d_plus", "separation reached d_minus", "not caged"]


class SqueezeVerdict(_Model):
    """A path against the maximal cages: in one cage all the way (w < d+), the cage, the first violation, and
    the least margin d+ - w up to it (null when the path starts in collision), and where."""

    caged_throughout: bool
    maximal_cage_id: int | None
    first_violation: Violation | None
    min_margin: float | None
    min_margin_at: PathPoint | None


class StretchVerdict(_Model):
    """A path against the minimal cages (w > d-); as ``SqueezeVerdict`` with the margin w - d-."""

    caged_throughout: bool
    minimal_cage_id: int | None
    first_violation: Violation | None
    min_margin: float | None
    min_margin_at: PathPoint | None


class PathResult(_Model):
    """One path's verdicts: collision-free (neither finger enters the object's interior), squeeze, stretch."""

    collision_free: bool
    squeeze: SqueezeVerdict | None
    stretch: StretchVerdict | None


class PathsOut(_Model):
    results: list[PathResult]


class PlanIn(_Model):
    """Plan a caged motion from ``start`` to ``goal`` (placements ``[[ux, uy], [vx, vy]]``) in ``problem``'s cage."""

    start: Configuration
    goal: Configuration
    problem: Literal["squeeze", "stretch"] = "squeeze"


class PlanOut(_Model):
    """A planned path (``found``; ``waypoints`` from start to goal, checked caged throughout, with the least
    ``margin`` it keeps) or why there is none (``reason``); the cages of the start and of the goal."""

    found: bool
    problem: Literal["squeeze", "stretch"]
    reason: str | None
    cage_id: int | None
    goal_cage_id: int | None
    waypoints: list[Configuration]
    margin: float | None


class ErrorDetail(BaseModel):
    """What went wrong, and where: ``code`` is stable, the other fields depend on it."""

    model_config = ConfigDict(extra="allow")

    code: str
    message: str
    limit: str | None = None
    value: int | None = None
    maximum: int | None = None
    polygon: int | None = None
    hole: int | None = None
    vertex: int | None = None
    status: JobStatus | None = None
    errors: list[dict[str, object]] | None = None


class ErrorOut(BaseModel):
    error: ErrorDetail


class Health(_Model):
    status: Literal["ok"]


class Readiness(_Model):
    status: Literal["ok", "unavailable"]
    checks: dict[str, str]
