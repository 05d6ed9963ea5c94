"""Pictures of a 3D analysis: a glTF scene of the mesh, its strongest cages and a caging region; mesh files.

:func:`render_gltf` is the 3D counterpart of :func:`solver.render_svg`: one binary glTF 2.0 file (GLB) that any
glTF viewer (three.js, Blender, ...) opens, with named nodes whose ``extras`` carry the numbers:

- ``object``: the mesh (opaque grey; extras ``kind: "object"``, ``faces``, ``vertices``, ``bodies``);
- per cage of the ``top`` strongest, ``cage {id} grasp``: the segment from u to v (extras ``kind: "grasp"``,
  ``cage_id``, ``d_plus``, ``margin``, ``separation``, ``u``, ``v`` — exact values, the vertex positions being
  float32 as glTF requires) and ``cage {id} fingers``: the two points;
- with ``u``: ``caging region``, the exact caging region of the second finger (:mod:`solver.region3d`: cells ∩
  balls, balls tessellated within ``tolerance``) as a translucent mesh (extras ``kind: "caging_region"``,
  ``u``, ``cells``, ``cage_ids``) and ``finger 1``, the point u. The scene's extras say ``top``, ``cages``
  (their total), ``u`` and, when the region is empty, ``caging_region_empty: true``.

:func:`mesh_file` writes a triangle mesh (a caging region's :meth:`~solver.region3d.MeshCagingRegion.to_mesh`)
as binary STL or GLB. Both use trimesh's exporters (the ``[3d]`` extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidConfigurationError, MissingDependencyError, UnsupportedError

__all__ = ["render_gltf", "mesh_file", "MESH_EXPORT_TYPES", "MAX_TOP"]

#: File types of :func:`mesh_file`.
MESH_EXPORT_TYPES = ("glb", "stl")
#: The most cages a scene draws.
MAX_TOP = 1000

_OBJECT_RGBA = [200, 200, 210, 255]
_REGION_RGBA = [60, 150, 255, 96]
_GRASP_RGBA = [230, 120, 20, 255]
_U_RGBA = [220, 30, 30, 255]
_V_RGBA = [30, 60, 220, 255]


def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise MissingDependencyError("trimesh", "3d", "writing glTF scenes and mesh files") from None
    return trimesh


def _material(trimesh: Any, rgba: list[int], *, blend: bool = False) -> Any:
    from trimesh.visual.material import PBRMaterial

    kw: dict[str, Any] = {"alphaMode": "BLEND", "doubleSided": True} if blend else {}
    return PBRMaterial(baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=0.9, **kw)


def _surface(trimesh: Any, V: np.ndarray, F: np.ndarray, rgba: list[int], meta: dict, blend: bool = False) -> Any:
    m = trimesh.Trimesh(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64), process=False, metadata=meta)
    m.visual = trimesh.visual.TextureVisuals(material=_material(trimesh, rgba, blend=blend))
    return m


def _points(trimesh: Any, P: np.ndarray, colors: list[list[int]]) -> Any:
    return trimesh.PointCloud(np.asarray(P, dtype=np.float64), colors=np.asarray(colors, dtype=np.uint8))


def render_gltf(analysis: Any, *, top: int = 10, u: Any = None, tolerance: float | None = None) -> bytes:
    """A GLB scene of a :class:`solver.MeshAnalysis` (see the module doc): the mesh, the ``top`` strongest
    maximal cages' grasps and, for a first finger at ``u``, the caging region of the second finger (ball
    tessellation within ``tolerance``, absolute; default 10⁻³ × the mesh diagonal). Raises
    InvalidConfigurationError for a ``top`` outside 0..MAX_TOP or a u strictly inside the object."""
    trimesh = _trimesh()
    if not 0 <= int(top) <= MAX_TOP:
        raise InvalidConfigurationError(f"top must be between 0 and {MAX_TOP}, got {top}")
    mesh = analysis.mesh
    scene = trimesh.Scene()
    meta = {"kind": "object", "faces": mesh.n_faces, "vertices": mesh.n_vertices, "bodies": mesh.n_bodies}
    scene.add_geometry(_surface(trimesh, mesh.vertices, mesh.faces, _OBJECT_RGBA, meta), node_name="object",
                       geom_name="object")  # fmt: skip
    cages = analysis.maximal_cages[: int(top)]
    for i in range(len(cages)):
        cid = int(cages.cage_id[i])
        gu, gv = cages.grasp_u[i], cages.grasp_v[i]
        path = trimesh.load_path(np.array([[gu, gv]], dtype=np.float64))
        path.colors = np.array([_GRASP_RGBA], dtype=np.uint8)
        path.metadata.update(
            kind="grasp", cage_id=cid, d_plus=float(cages.critical[i]), margin=float(cages.margin[i]),
            separation=float(cages.separation[i]), u=gu.tolist(), v=gv.tolist(),
        )  # fmt: skip
        name = f"cage {cid} grasp"
        scene.add_geometry(path, node_name=name, geom_name=name)
        name = f"cage {cid} fingers"
        scene.add_geometry(_points(trimesh, np.stack([gu, gv]), [_U_RGBA, _V_RGBA]), node_name=name, geom_name=name)
    extras: dict[str, Any] = {"top": len(cages), "cages": len(analysis.maximal_cages)}
    if u is not None:
        region = analysis.caging_region(u)
        V, F = region.to_mesh(tolerance=tolerance)
        extras["u"] = region.u.tolist()
        if len(F):
            meta = {
                "kind": "caging_region", "u": region.u.tolist(), "cells": int(len(region)),
                "cage_ids": sorted({int(c) for c in region.cage_id.tolist()}),
            }  # fmt: skip
            scene.add_geometry(_surface(trimesh, V, F, _REGION_RGBA, meta, blend=True), node_name="caging region",
                               geom_name="caging region")  # fmt: skip
        else:
            extras["caging_region_empty"] = True
        scene.add_geometry(_points(trimesh, region.u[None, :], [_U_RGBA]), node_name="finger 1", geom_name="finger 1")
    scene.metadata.update(extras)
    data: bytes = scene.export(file_type="glb")
    return data


def mesh_file(vertices: np.ndarray, faces: np.ndarray, file_type: str = "glb") -> bytes:
    """A triangle mesh as a binary STL or a GLB file (one mesh named ``mesh``)."""
    trimesh = _trimesh()
    if file_type not in MESH_EXPORT_TYPES:
        raise UnsupportedError(f"mesh files are written as {' or '.join(MESH_EXPORT_TYPES)}, not {file_type!r}")
    m = trimesh.Trimesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64), process=False)
    if file_type == "stl":
        data: bytes = m.export(file_type="stl")
        return data
    m.visual = trimesh.visual.TextureVisuals(material=_material(trimesh, _REGION_RGBA, blend=True))
    scene = trimesh.Scene()
    scene.add_geometry(m, node_name="mesh", geom_name="mesh")
    data = scene.export(file_type="glb")
    return data
