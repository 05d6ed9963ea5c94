"""The ``caging`` command on meshes: ``solve MESH.stl`` (JSON, NDJSON, Arrow), ``query MESH.obj CONFIGS.json`` with
3D configurations, ``render MESH.stl -o scene.glb``; bad input is one line on stderr, exit status 2.

One run is a real ``caging`` process; the others call the command's ``main`` in this process (the same code,
without paying the solver's start-up a dozen times).
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _service_server import REPO

import solver
from service.cli import main
from service.columnar import read_stream

trimesh = pytest.importorskip("trimesh")

DISC = json.loads((REPO / "service" / "static" / "mesh-examples.json").read_text())[0]


def caging_process(*args: str) -> subprocess.CompletedProcess[bytes]:
    cmd = [sys.executable, "-m", "service.cli", *args]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, timeout=120)


@pytest.fixture
def caging(capsysbinary: pytest.CaptureFixture[bytes]):
    """``caging ARGS`` run by the command's ``main``: (exit status, stdout, stderr)."""

    def run(*args: str) -> tuple[int, bytes, str]:
        status = main(list(args))
        out, err = capsysbinary.readouterr()
        return status, out, err.decode()

    return run


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cli3d")
    m = trimesh.Trimesh(np.array(DISC["mesh"]["vertices"]), np.array(DISC["mesh"]["faces"]), process=False)
    out = {"stl": d / "disc.stl", "obj": d / "disc.obj", "json": d / "disc.json", "open": d / "open.stl"}
    m.export(out["stl"])
    m.export(out["obj"])
    out["json"].write_text(json.dumps({"mesh": DISC["mesh"], "finger_radius": 0}))
    trimesh.Trimesh(m.vertices, m.faces[1:], process=False).export(out["open"])
    configs = [[[0.1, 0.0, 0.2], [0.0, 0.1, -0.2]], [[0.0, 0.0, 0.3], [0.0, 0.0, 1.5]], [[1.8, 0, 0], [0, 0, 0.3]]]
    out["configs"] = d / "configs.json"
    out["configs"].write_text(json.dumps({"configurations": configs}))
    out["flat"] = d / "flat.json"
    out["flat"].write_text(json.dumps({"configurations": [[[0, 0], [1, 1]]]}))
    return out


def test_solve_a_mesh_file(files: dict[str, Path], tmp_path: Path, caging) -> None:
    ref = solver.analyze(solver.load_mesh(files["stl"]))
    out = caging_process("solve", str(files["stl"]))  # the installed command, in a process of its own
    assert out.returncode == 0 and out.stderr == b""
    doc = json.loads(out.stdout)
    assert doc == json.loads(json.dumps({"maximal_cages": [c.to_dict() for c in ref.maximal_cages],
                                         "minimal_cages": None}))  # fmt: skip
    assert len(doc["maximal_cages"][0]["grasp"]["u"]) == 3
    status, out_, _ = caging("solve", str(files["json"]), "--format", "ndjson", "--no-pieces")
    assert status == 0 and [json.loads(x)["d_plus"] for x in out_.splitlines()] == pytest.approx([1.0])
    arrow = tmp_path / "cages.arrow"
    assert caging("solve", str(files["obj"]), "--format", "arrow", "-o", str(arrow))[0] == 0
    columns, meta = read_stream(arrow.read_bytes())
    assert meta == {"maximal_cages": "1"} and columns["grasp_u"].shape == (1, 3)
    assert list(columns["kind"]) == ["maximal"] and np.isnan(columns["d_minus"]).all()


def test_query_and_render_a_mesh(files: dict[str, Path], tmp_path: Path, caging) -> None:
    ref = solver.analyze(solver.load_mesh(files["obj"]))
    status, out, err = caging("query", str(files["obj"]), str(files["configs"]))
    assert status == 0, err
    rows = json.loads(out)["results"]
    configs = np.array(json.loads(files["configs"].read_text())["configurations"])
    assert rows == json.loads(json.dumps(ref.query(configs).to_records()))
    assert [r["squeeze_caged"] for r in rows] == [True, False, False] and rows[2]["in_collision"]
    scene = tmp_path / "scene.glb"
    status, _, err = caging("render", str(files["stl"]), "-o", str(scene), "--u", "0.1,0.05,0.2", "--top", "3")
    assert status == 0, err
    loaded = trimesh.load(io.BytesIO(scene.read_bytes()), file_type="glb")
    assert {"object", "cage 0 grasp", "caging region", "finger 1"} <= set(loaded.geometry)


@pytest.mark.parametrize(
    "args, message",
    [
        (("solve", "{open}"), "not closed"),
        (("query", "{stl}", "{flat}"), "configurations[0][0]"),
        (("render", "{stl}", "-o", "{tmp}/scene.svg"), "glTF scene"),
        (("render", "{stl}", "--u", "0,0"), "x,y,z"),
        (("solve", "{stl}", "--method", "edges"), "convex cells"),
        (("solve", "{tmp}/missing.stl"), "cannot read"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(files: dict[str, Path], tmp_path: Path, args: tuple, message: str,
                                          caging) -> None:  # fmt: skip
    names = {k: str(v) for k, v in files.items()} | {"tmp": str(tmp_path)}
    status, _, err = caging(*(a.format(**names) for a in args))
    assert status == 2 and err.count("\n") == 1 and message in err, err
