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
    "JobStatus",
    "ObjectIn",
    "ObjectAccepted",
    "Counts",
    "ObjectStatus",
    "Grasp",
    "MaximalCage",
    "MinimalCage",
    "MaximalCages",
    "MinimalCages",
    "QueryIn",
    "QueryResult",
    "QueryOut",
    "ErrorDetail",
    "ErrorOut",
    "Health",
    "Readiness",
]

Coordinate = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A finite JSON number (booleans and numeric strings are rejected)."""
Point = tuple[Coordinate, Coordinate]
Configuration = tuple[Point, Point]
JobStatus = Literal["queued", "running", "ready", "failed"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObjectIn(_Model):
    """An object to analyse: k >= 1 disjoint simple polygons (vertex lists, not closed) and a finger radius."""

    polygons: list[Annotated[list[Point], Field(min_length=3)]] = Field(min_length=1)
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
    n_vertices: int
    n_polygons: int
    finger_radius: float
    attempts: int = 0
    error: str | None = None
    counts: Counts = Counts()
    timings: dict[str, float] = {}


class Grasp(_Model):
    u: tuple[float, float]
    v: tuple[float, float]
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


class QueryResult(_Model):
    """One configuration's answer; d values and cage ids are null when they do not apply."""

    separation: float
    in_collision: bool
    d_plus: float | None
    squeeze_caged: bool
    maximal_cage_id: int | None
    d_minus: float | None
    stretch_caged: bool
    minimal_cage_id: int | None


class QueryOut(_Model):
    results: list[QueryResult]


class ErrorDetail(BaseModel):
    """What went wrong, and where: ``code`` is stable, the other fields depend on it."""

    model_config = ConfigDict(extra="allow")

    code: str
    message: str
    limit: str | None = None
    value: int | None = None
    maximum: int | None = None
    polygon: int | None = None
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
