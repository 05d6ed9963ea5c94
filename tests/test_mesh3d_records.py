"""Every reported 3D cage is realised by free configurations next to its grasp; the artifact round-trips;
caging regions are exact and export as closed meshes."""

from __future__ import annotations

import mmap

import numpy as np
import pytest

import solver
from solver.errors import ArtifactError, InvalidConfigurationError, UnsupportedError
from tests.shapes3d import biconcave_disc, combine, icosphere, pocket_plate, transform


@pytest.fixture(scope="module")
def two_bodies():
    V2, F2 = pocket_plate(T=0.8, t=0.2, a=1.0, b=2.0)
    return solver.analyze_mesh(combine(biconcave_disc(16, 3), (transform(V2, t=(8.0, 0.0, 0.0)), F2)))


def test_every_cage_is_realised_next_to_its_grasp(two_bodies):
    for res in (two_bodies, solver.analyze_mesh(pocket_plate(k=2))):
        cages = res.maximal_cages
        cx = res.squeeze.cells
        assert len(cages) >= 1
        for c in range(len(cages)):
            u, v = cages.u[c], cages.v[c]
            assert np.linalg.norm(u - v) == pytest.approx(cages.separation[c], abs=1e-9)
            pieces = cages.pieces[cages.offsets[c] : cages.offsets[c + 1]]
            found = False
            def near(p, c, cx=cx):
                X = cx.cell_vertices(c)
                return bool(np.all(p >= X.min(axis=0) - 1e-9) and np.all(p <= X.max(axis=0) + 1e-9))

            for i, j in pieces.tolist():
                for a, b in ((i, j), (j, i)):
                    if found or not (near(u, a) and near(v, b)):
                        continue
                    ca, cb = cx.cell_vertices(a).mean(axis=0), cx.cell_vertices(b).mean(axis=0)
                    for eps in (1e-3, 1e-2):
                        U = u + eps * (ca - u)
                        W = v + eps * (cb - v)
                        q = res.query(U, W)
                        if res.locate(U)[0] == a and res.locate(W)[0] == b:
                            assert not q.in_collision[0]
                            assert q.squeeze_caged[0] and q.maximal_cage_id[0] == c
                            assert q.d_plus[0] == pytest.approx(cages.critical[c], abs=1e-9)
                            found = True
            assert found, f"cage {c} has no member piece at its grasp"


def test_cells_cover_space_exactly():
    V, F = icosphere(2)
    res = solver.analyze_mesh((V, F))
    rng = np.random.default_rng(3)
    P = rng.uniform(-4, 4, (50000, 3))
    c = res.locate(P)
    r = np.linalg.norm(P, axis=1)
    assert (c[r > 1.0 + 1e-9] >= 0).all()  # outside the circumscribed sphere: always a cell
    assert (c[r < 0.9] == -1).all()  # well inside: the object
    assert c.max() == res.squeeze.cells.n_cells - 1 or c.max() < res.squeeze.cells.n_cells
    # the mesh vertices are on the boundary: free
    B = V  # exactly on the boundary (centroids and midpoints round off it)
    assert (res.locate(B) >= 0).all()


def test_artifact_round_trip(tmp_path, two_bodies):
    res = two_bodies
    blob = res.to_bytes()
    C = np.random.default_rng(0).uniform(-3, 10, (5000, 2, 3))
    C[:2] = [[[0, 0, 0.2], [0, 0, -0.2]], [[8, 0, 0.2], [8, 0, -0.2]]]
    q0 = res.query(C)
    path = tmp_path / "a.bin"
    path.write_bytes(blob)
    with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        back = solver.MeshAnalysis.from_bytes(mm)
        q1 = back.query(C)
        for name in ("separation", "in_collision", "squeeze_caged", "maximal_cage_id"):
            np.testing.assert_array_equal(getattr(q1, name), getattr(q0, name))
        np.testing.assert_array_equal(np.nan_to_num(q1.d_plus), np.nan_to_num(q0.d_plus))
        assert back.maximal_cages.to_records() == res.maximal_cages.to_records()
        assert back.mesh.digest() == res.mesh.digest()
        assert type(solver.load_analysis(mm)).__name__ == "MeshAnalysis"
        del back, q1
    assert q0.squeeze_caged[:2].all()
    with pytest.raises(ArtifactError):
        solver.Analysis.from_bytes(blob)
    blob2d = solver.analyze([[[0, 0], [3, 0], [3, 1], [0, 1]]]).to_bytes()
    with pytest.raises(ArtifactError):
        solver.MeshAnalysis.from_bytes(blob2d)
    assert isinstance(solver.load_analysis(blob2d), solver.Analysis)


def test_api_vocabulary_and_errors(two_bodies):
    res = two_bodies
    rec = res.maximal_cages.to_records(0, 1)[0]
    assert set(rec) == {"cage_id", "d_plus", "margin", "grasp", "pieces"}
    assert set(rec["grasp"]) == {"u", "v", "separation"} and len(rec["grasp"]["u"]) == 3
    q = res.query([[0, 0, 0.2]], [[0, 0, -0.2]])
    row = q.to_records()[0]
    assert row["squeeze_caged"] and row["maximal_cage_id"] == 0 and row["d_minus"] is None
    with pytest.raises(UnsupportedError):
        _ = res.minimal_cages
    with pytest.raises(UnsupportedError):
        solver.analyze_mesh(pocket_plate(), minimal=True)
    for bad in (np.zeros((3, 2, 2)), [[np.nan, 0, 0]], "x", [[1e200, 0, 0]]):
        with pytest.raises(InvalidConfigurationError):
            res.query(bad) if not isinstance(bad, list) else res.query(bad, bad)
    assert res.counts["cells"] > 6 and res.counts["pieces"] == res.counts["cells"] * (res.counts["cells"] + 1) // 2


def test_caging_region_is_exact_and_exports_a_closed_mesh(two_bodies):
    res = two_bodies
    u = np.array([0.1, 0.0, 0.25])
    reg = res.caging_region(u)
    assert len(reg) > 0 and np.allclose(reg.d_plus, 1.0)
    rng = np.random.default_rng(2)
    P = np.column_stack([rng.uniform(-1.2, 1.2, (3000, 2)), rng.uniform(-0.6, 0.6, 3000)])
    inside = reg.contains(P)
    q = res.query(np.repeat(u[None], len(P), axis=0), P)
    np.testing.assert_array_equal(inside, q.squeeze_caged)
    assert inside.sum() > 100 and (P[inside, 2] < 0).all()  # the second finger is in the other dimple
    V, F = reg.to_mesh(tolerance=1e-3)
    assert len(F) > 0
    assert (np.linalg.norm(V - u, axis=1) <= 1.0 + 1e-9).all()
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.Trimesh(V, F, process=False)
    assert tm.is_watertight and tm.volume > 0
    # the exported region's points are caged (its surface lies inside the open region up to the tolerance)
    S = tm.sample(500, seed=1) if "seed" in tm.sample.__code__.co_varnames else tm.sample(500)
    Sin = S + 2e-3 * (tm.centroid - S) / np.linalg.norm(tm.centroid - S, axis=1)[:, None]
    assert reg.contains(Sin).mean() > 0.95
    with pytest.raises(InvalidConfigurationError):
        res.caging_region([1.7, 0.0, 0.3])  # inside the disc
