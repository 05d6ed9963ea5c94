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
    InvalidFormatError,
    InvalidMeshError,
    InvalidObjectError,
    LimitExceededError,
    MeshLimitExceededError,
    MissingDependencyError,
    OutOfRangeError,
    TetrahedralizationError,
    UnsupportedError,
)
from .geometry import DEFAULT_MAX_VERTICES, CagingObject, make_object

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
    "InvalidFormatError",
    "LimitExceededError",
    "OutOfRangeError",
    "InvalidMeshError",
    "MeshLimitExceededError",
    "MissingDependencyError",
    "UnsupportedError",
    "TetrahedralizationError",
    # other formats (solver.formats) and binary masks (solver.trace, the [trace] extra), loaded on first use
    "from_geojson",
    "from_wkt",
    "from_shapely",
    "trace_mask",
    # 3D meshes (loaded on first use: `import solver` does not import trimesh, tetgen or the 3D kernels)
    "Mesh",
    "make_mesh",
    "load_mesh",
    "mesh_from_json",
    "analyze_mesh",
    "load_analysis",
    "MeshAnalysis",
    "MeshCagingRegion",
    "check_tetrahedralization",
    "render_gltf",
    "mesh_file",
    "MESH_FORMAT_VERSION",
    "MESH_FILE_TYPES",
    "DEFAULT_MAX_FACES",
    "DEFAULT_MAX_MESH_VERTICES",
]

_LAZY = {
    "from_geojson": "solver.formats",
    "from_wkt": "solver.formats",
    "from_shapely": "solver.formats",
    "trace_mask": "solver.trace",
    # caging regions and pictures (shapely geometry): loaded on first use too, so that a solve imports neither
    "CagingRegion": "solver.region",
    "RegionPiece": "solver.region",
    "caging_region": "solver.region",
    "default_bounds": "solver.region",
    "render_svg": "solver.render",
    "Mesh": "solver.mesh",
    "make_mesh": "solver.mesh",
    "load_mesh": "solver.mesh",
    "mesh_from_json": "solver.mesh",
    "MESH_FILE_TYPES": "solver.mesh",
    "DEFAULT_MAX_FACES": "solver.mesh",
    "DEFAULT_MAX_MESH_VERTICES": "solver.mesh",
    "analyze_mesh": "solver.analysis3d",
    "load_analysis": "solver.analysis3d",
    "MeshAnalysis": "solver.analysis3d",
    "MESH_FORMAT_VERSION": "solver.analysis3d",
    "MeshCagingRegion": "solver.region3d",
    "check_tetrahedralization": "solver.cells3d",
    "render_gltf": "solver.scene3d",
    "mesh_file": "solver.scene3d",
}


def __getattr__(name: str):
    """The 3D API, imported on first use."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'solver' has no attribute {name!r}")
