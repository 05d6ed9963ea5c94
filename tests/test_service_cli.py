"""The ``caging`` command: ``solve`` and ``query`` print the JSON vocabulary; bad input is one line, exit 2."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from _service_server import BOTTLE, REPO, U_SHAPE, configurations

import solver


def caging(*args: str, stderr: int = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "service.cli", *args]
    return subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=stderr, text=True, timeout=120)


@pytest.fixture
def bottle(tmp_path: Path) -> Path:
    path = tmp_path / "bottle.json"
    path.write_text(json.dumps({"polygons": BOTTLE, "finger_radius": 0}))
    return path


def test_solve_prints_both_cage_lists(bottle: Path, tmp_path: Path) -> None:
    out = caging("solve", str(bottle))
    assert out.returncode == 0 and out.stderr == ""  # no progress bar: stderr is not a terminal
    doc = json.loads(out.stdout)
    ref = solver.analyze(BOTTLE)
    assert doc == json.loads(json.dumps({
        "maximal_cages": [c.to_dict() for c in ref.maximal_cages],
        "minimal_cages": [c.to_dict() for c in ref.minimal_cages],
    }))  # fmt: skip
    keys = {"cage_id", "d_plus", "margin", "grasp", "pieces"}
    assert len(doc["maximal_cages"]) == 5 and set(doc["maximal_cages"][0]) == keys
    assert set(doc["minimal_cages"][0]["grasp"]) == {"u", "v", "separation"}

    written = tmp_path / "out.json"
    only = caging("solve", str(bottle), "--no-minimal", "--method", "edges", "-o", str(written))
    assert only.returncode == 0 and only.stdout == ""
    edges = json.loads(written.read_text())
    assert edges["minimal_cages"] == []
    assert [c["d_plus"] for c in edges["maximal_cages"]] == pytest.approx([c["d_plus"] for c in doc["maximal_cages"]])


def test_query_prints_results_in_order(bottle: Path, tmp_path: Path) -> None:
    configs = configurations(BOTTLE, 50, seed=3)
    path = tmp_path / "configs.json"
    path.write_text(json.dumps({"configurations": configs.tolist()}))
    out = caging("query", str(bottle), str(path))
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["results"]
    assert rows == json.loads(json.dumps(solver.analyze(BOTTLE).query(configs).to_records()))
    assert any(r["in_collision"] for r in rows) and all(r["d_plus"] is None for r in rows if r["in_collision"])


@pytest.mark.parametrize(
    ("object_text", "words"),
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"polygons": [[[0, 0], [1, 1], [1, 0], [0, 1]]]}), "polygon 0"),
        (json.dumps({"polygons": [[[0, 0], [1, 0], [0, "x"]]]}), "polygons[0][2][1]"),
        ('{"polygons": [[[0, 0], [1, 0], [0, NaN]]]}', "finite"),
        (json.dumps({"polygons": U_SHAPE, "finger_radius": -1}), "finger_radius"),
    ],
)
def test_bad_object_is_one_line_and_exit_2(tmp_path: Path, object_text: str, words: str) -> None:
    path = tmp_path / "object.json"
    path.write_text(object_text)
    out = caging("solve", str(path))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("caging solve: error: ")
    assert words in out.stderr


def test_bad_configurations_and_missing_files(bottle: Path, tmp_path: Path) -> None:
    path = tmp_path / "configs.json"
    for doc, words in [
        ('{"configurations": [[[0, 0], [1, 1, 1]]]}', "configurations[0][1]"),
        ('{"configurations": [[[0, Infinity], [1, 1]]]}', "finite"),
        ('{"configs": []}', "configurations"),
    ]:
        path.write_text(doc)
        out = caging("query", str(bottle), str(path))
        assert out.returncode == 2 and words in out.stderr and out.stderr.count("\n") == 1, out.stderr
    missing = caging("query", str(bottle), str(tmp_path / "nope.json"))
    assert missing.returncode == 2 and "cannot read" in missing.stderr
    usage = caging("solve")
    assert usage.returncode == 2 and "OBJECT" in usage.stderr
    for command in (["solve", str(bottle)], ["render", str(bottle)]):  # an output that cannot be written
        out = caging(*command, "-o", str(tmp_path / "no-such-dir" / "out"))
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert out.stderr.startswith(f"caging {command[0]}: error: cannot write ") and "No such file" in out.stderr


def test_help_names_each_output_by_its_kind() -> None:
    from service.cli import build_parser

    subcommands = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert "-o OUT.svg" in subcommands["render"].format_help()
    assert "-o OUT.json" in subcommands["solve"].format_help()


def test_progress_bar_only_on_a_terminal(bottle: Path) -> None:
    leader, follower = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed
                return
            if not chunk:
                return
            chunks.append(chunk)

    reader = threading.Thread(target=drain)
    reader.start()
    try:
        out = caging("solve", str(bottle), stderr=follower)
    finally:
        os.close(follower)
        reader.join(timeout=10)
        os.close(leader)
    assert out.returncode == 0 and json.loads(out.stdout)["maximal_cages"]
    shown = b"".join(chunks).decode(errors="replace")
    assert "100%" in shown and "|" in shown


def test_commands_are_listed_in_one_place() -> None:
    from service.cli import COMMANDS, build_parser

    assert [c.name for c in COMMANDS][:4] == ["solve", "query", "serve", "worker"]
    help_text = build_parser().format_help()
    assert all(c.name in help_text for c in COMMANDS)


def test_solve_imports_only_what_it_needs(bottle: Path, tmp_path: Path) -> None:
    """`caging solve` starts fast: no web framework, no pydantic, no pictures or 3D, and the same answer as the
    validated path (a document that the fast check leaves alone is validated by the schema)."""
    code = (
        "import sys; from service.cli import main; rc = main(sys.argv[1:]); "
        "heavy = {'pydantic', 'fastapi', 'huey', 'httpx', 'uvicorn', 'solver.region', 'solver.render', "
        "'solver.mesh', 'trimesh'} & set(sys.modules); print(sorted(heavy)); sys.exit(rc)"
    )
    out = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, "-c", code, "solve", str(bottle), "-o", str(out)], cwd=REPO, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    doc = json.loads(out.read_text())
    assert len(doc["maximal_cages"]) == len(solver.analyze(BOTTLE).maximal_cages) > 0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"polygons": [[[0, 0], [1, 0], [0, True]]]}))
    proc = caging("solve", str(bad))
    assert proc.returncode == 2 and "polygons" in proc.stderr
