"""Exact two-finger caging of planar objects made of disjoint simple polygons.

>>> import solver
>>> res = solver.analyze([[[0, 0], [3, 0], [3, 1], [2, 1], [2, 0.4], [1, 0.4], [1, 1], [0, 1]]])
>>> [round(c.d_plus, 6) for c in res.maximal_cages]  # doctest: +SKIP
"""

from .analysis import FORMAT_VERSION, METHODS, Analysis, QueryResult, analyze
from .cages import Grasp, MaximalCage, MinimalCage
from .errors import (
    ArtifactError,
    CagingError,
    InvalidConfigurationError,
    InvalidObjectError,
    LimitExceededError,
)
from .geometry import DEFAULT_MAX_VERTICES, CagingObject, make_object
from .region import CagingRegion, RegionPiece, caging_region, default_bounds
from .render import render_svg

__all__ = [
    "FORMAT_VERSION",
    "METHODS",
    "DEFAULT_MAX_VERTICES",
    "Analysis",
    "QueryResult",
    "analyze",
    "Grasp",
    "MaximalCage",
    "MinimalCage",
    "CagingObject",
    "make_object",
    "render_svg",
    "caging_region",
    "default_bounds",
    "CagingRegion",
    "RegionPiece",
    "ArtifactError",
    "CagingError",
    "InvalidConfigurationError",
    "InvalidObjectError",
    "LimitExceededError",
]
