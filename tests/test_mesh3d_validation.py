"""Validation of 3D meshes: one test per kind of bad input, each naming the face, edge, vertex or body."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import solver
from solver.errors import InvalidMeshError, MeshLimitExceededError
from tests.shapes3d import box, combine, icosphere, pocket_plate, transform

V0, F0 = icosphere(1)


def _err(V, F, **kw) -> InvalidMeshError:
    with pytest.raises(InvalidMeshError) as info:
        solver.make_mesh(V, F, **kw)
    return info.value


def test_a_valid_mesh_passes_and_keeps_its_faces():
    m = solver.make_mesh(V0, F0)
    assert m.n_faces == len(F0) and m.n_vertices == len(V0) and m.n_bodies == 1
    assert m.volumes[0] > 0
    np.testing.assert_array_equal(m.vertices[m.faces], V0[F0])  # faces kept in input order, nothing repaired


def test_not_closed_names_the_edge():
    e = _err(V0, F0[1:])
    assert "not closed" in e.reason and e.edge is not None and e.face is not None
    a, b = e.edge
    assert {a, b} <= set(F0[0].tolist())


def test_edge_shared_by_three_faces():
    V, F = combine((V0, F0), (V0, F0[:1]))  # a face duplicated on other vertex ids: same coordinates
    F = np.concatenate([F0, F0[:1][:, [0, 2, 1]][:, [0, 2, 1]]])
    e = _err(V0, F)
    assert e.face is not None


def test_inconsistent_orientation_names_faces_and_edge():
    F = F0.copy()
    F[3] = F[3, ::-1]
    e = _err(V0, F)
    assert "inconsistently oriented" in e.reason and e.edge is not None and 3 in (e.face, e.other_face)


def test_repeated_vertex_is_a_degenerate_face():
    F = F0.copy()
    F[5, 1] = F[5, 0]
    e = _err(V0, F)
    assert "degenerate" in e.reason and e.face == 5 and e.vertex == F0[5, 0]


def test_coincident_vertex_coordinates_are_one_vertex():
    V = np.concatenate([V0, V0[F0[7, :1]]])
    F = F0.copy()
    F[7, 1] = len(V0)  # an index whose coordinates equal F[7, 0]'s
    e = _err(V, F)
    assert "degenerate" in e.reason and e.face == 7


def test_zero_area_face():
    # a tetrahedron with one vertex on an opposite edge's line: flat faces
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    F = np.array([[0, 1, 3], [1, 2, 3], [0, 3, 4], [0, 4, 2], [2, 4, 3], [0, 2, 1]])
    e = _err(V, F)
    assert "collinear" in e.reason and e.face == 5


def test_duplicate_face():
    F = np.concatenate([F0, F0[2:3]])
    e = _err(V0, F)
    assert e.face is not None


def test_non_manifold_vertex_where_bodies_touch():
    V, F = combine((V0, F0), (transform(V0, t=(2.0, 0.0, 0.0)), F0))
    vx = V0[:, 0].argmax()
    assert V0[vx, 0] == pytest.approx(1.0)
    e = _err(V, F)
    assert "non-manifold vertex" in e.reason and e.vertex is not None


def test_self_intersection():
    V = V0.copy()
    top = int(np.argmax(V[:, 2]))
    V[top] = [0.0, 0.0, -1.5]  # pull the north pole through the south pole
    e = _err(V, F0)
    assert ("self-intersection" in e.reason or "inverted" in e.reason) and e.face is not None


def test_self_intersection_of_two_folds():
    V, F = box()
    V = V.copy()
    V[np.argmax(V.sum(axis=1))] = [0.1, 0.05, -0.8]  # a corner pushed through the bottom face
    e = _err(V, F)
    assert "self-intersection" in e.reason and e.face is not None and e.other_face is not None


def test_a_corner_pushed_around_the_opposite_corner_is_embedded_but_inverted():
    V, F = box()
    V = V.copy()
    V[np.argmax(V.sum(axis=1))] = [-0.9, -0.9, -0.9]
    e = _err(V, F)
    assert "inverted" in e.reason


def test_bodies_that_overlap():
    V, F = combine((V0, F0), (transform(V0, t=(1.2, 0.0, 0.0)), F0))
    e = _err(V, F)
    assert "bodies 0 and 1" in e.reason and e.face is not None and e.other_face is not None


def test_nested_bodies():
    V, F = combine((V0, F0), (transform(V0, s=0.3), F0))
    e = _err(V, F)
    assert "inside" in e.reason and e.body == 1


def test_inverted_body():
    e = _err(V0, F0[:, ::-1])
    assert "inverted" in e.reason and e.body == 0


def test_cavity_is_an_inverted_shell():
    V, F = combine((V0, F0), (transform(V0, s=0.3), F0[:, ::-1]))
    e = _err(V, F)
    assert "inverted" in e.reason and e.body == 1


def test_limits():
    with pytest.raises(MeshLimitExceededError) as info:
        solver.make_mesh(V0, F0, max_faces=10)
    assert info.value.limit == "faces" and info.value.maximum == 10 and info.value.value == len(F0)
    with pytest.raises(MeshLimitExceededError) as info:
        solver.make_mesh(V0, F0, max_vertices=10)
    assert info.value.limit == "vertices"


def test_ball_fingers_are_refused_for_now():
    e = _err(V0, F0, finger_radius=0.1)
    assert "finger_radius" in e.reason


@pytest.mark.parametrize(
    "V, F, word",
    [
        (np.full((4, 3), np.nan), [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]], "finite"),
        (V0, F0[:, :2], "rows"),
        (V0, F0 + 1000, "outside"),
        ([["a", 0, 0]], [[0, 0, 0]], "numbers"),
        (V0, F0 + 0.5, "integers"),
        (V0, F0[:3], "at least 4 faces"),
    ],
)
def test_malformed_input(V, F, word):
    e = _err(V, F)
    assert word in str(e)


def test_json_form_and_file_formats(tmp_path):
    V, F = pocket_plate()
    obj = {"mesh": {"vertices": V.tolist(), "faces": F.tolist()}, "finger_radius": 0}
    m = solver.load_mesh(obj)
    assert m.n_faces == len(F)
    assert solver.load_mesh(json.dumps(obj).encode(), "json").n_faces == len(F)
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.Trimesh(V, F, process=False)
    for ft in ("stl", "obj", "ply", "glb"):
        data = tm.export(file_type=ft)
        data = data.encode() if isinstance(data, str) else data
        got = solver.load_mesh(io.BytesIO(data), ft)
        assert got.n_faces == len(F) and got.n_vertices == len(V), ft
        assert np.array_equal(got.canonical()[1], m.canonical()[1]), ft  # same faces, in any order
        np.testing.assert_allclose(got.canonical()[0], m.canonical()[0], atol=1e-6)  # STL/GLB store float32
        path = tmp_path / f"plate.{ft}"
        path.write_bytes(data)
        assert solver.load_mesh(path).digest() == got.digest(), ft


def test_bad_files():
    with pytest.raises(InvalidMeshError):
        solver.load_mesh(b"solid nothing\nendsolid\n", "stl")
    with pytest.raises(InvalidMeshError, match="unknown mesh file type"):
        solver.load_mesh(b"", "step")
    with pytest.raises(InvalidMeshError, match="does not parse"):
        solver.load_mesh(b"{", "json")
    with pytest.raises(InvalidMeshError):
        solver.load_mesh({"mesh": {"vertices": []}})


def test_missing_extra_names_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "trimesh", None)  # as if the [3d] extra were not installed
    with pytest.raises(solver.MissingDependencyError) as info:
        solver.load_mesh(b"solid x\nendsolid x\n", "stl")
    assert info.value.extra == "3d" and "[3d]" in str(info.value)
    monkeypatch.setitem(sys.modules, "tetgen", None)
    with pytest.raises(solver.MissingDependencyError, match="tetgen"):
        solver.analyze_mesh(pocket_plate())
