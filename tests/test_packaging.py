"""``pip install .`` gives the solver alone: numpy, numba, shapely and triangle, and no web stack.

The wheel is built from the checkout; its metadata must require those four packages and nothing else
outside an extra. It is then installed without dependencies into a fresh virtual environment, beside the
four (linked from this environment: nothing is downloaded), and that environment imports ``solver`` and
analyses an object, with FastAPI, uvicorn, huey, pydantic and httpx absent. The kernels run uncompiled
there (``NUMBA_DISABLE_JIT``): a fresh environment's numba cache is cold, and compiling would take a minute.
``-m slow`` runs the real thing: ``pip install .`` from the package index into a fresh environment, JIT on.
"""

from __future__ import annotations

import email
import importlib.metadata
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from _service_server import REPO

SOLVER_DEPS = {"numpy", "numba", "shapely", "triangle"}
WEB_STACK = ("fastapi", "uvicorn", "huey", "pydantic", "httpx", "starlette", "orjson")
ANALYSE = f"""
import importlib.util, sys
import numpy as np
import solver
res = solver.analyze([[[0, 0], [1.8, 0], [1.8, 1.6], [1.35, 1.6], [1.35, 0.45], [0.45, 0.45], [0.45, 1.6], [0, 1.6]]])
q = res.query(np.array([[[0.9, -0.05], [0.9, 0.5]]]))  # under the floor and in the pocket
assert res.counts["maximal_cages"] >= 1 and bool(q.squeeze_caged[0]), (res.counts, q.to_records())
missing = [m for m in {WEB_STACK!r} if importlib.util.find_spec(m) is None]
assert missing == list({WEB_STACK!r}), ("installed", sorted(set({WEB_STACK!r}) - set(missing)))
assert solver.__file__.startswith(sys.prefix), solver.__file__
print("ok", res.counts)
"""


def _name(requirement: str) -> str:
    for stop in "<>=!~;[ ":
        requirement = requirement.split(stop, 1)[0]
    return requirement.strip().lower()


def _source_copy(root: Path) -> Path:
    """The files a build reads, copied (a build in the checkout would leave build/ and *.egg-info there)."""
    source = root / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, source / name)
    for package in ("solver", "service"):
        shutil.copytree(REPO / package, source / package, ignore=shutil.ignore_patterns("__pycache__"))
    return source


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("wheel")
    out = root / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(_source_copy(root))],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (built,) = out.glob("two_finger_caging-*.whl")
    return built


def test_the_wheel_requires_only_the_solvers_dependencies(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as z:
        metadata = email.message_from_bytes(z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))))
    requires = metadata.get_all("Requires-Dist") or []
    plain = {_name(r) for r in requires if "extra ==" not in r}
    assert plain == SOLVER_DEPS
    service = {_name(r) for r in requires if 'extra == "service"' in r}
    assert {"fastapi", "uvicorn", "huey", "pydantic", "httpx"} <= service


def _link_distribution(name: str, site: Path) -> None:
    """Make the installed distribution ``name`` (and its files' top-level folders) visible in ``site``."""
    dist = importlib.metadata.distribution(name)
    roots = {Path(str(f)).parts[0] for f in dist.files or () if not str(f).startswith("..")}
    base = Path(str(dist.locate_file("")))
    for root in roots:
        target = site / root
        if not target.exists() and (base / root).exists():
            target.symlink_to(base / root)


def test_pip_install_without_extras_runs_the_solver_without_the_web_stack(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=60)
    python = venv / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    site = Path(
        subprocess.check_output(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], text=True
        ).strip()
    )
    for name in ("numpy", "numba", "llvmlite", "shapely", "triangle"):
        _link_distribution(name, site)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "NUMBA"))}
    run = subprocess.run(
        [str(python), "-I", "-c", ANALYSE],
        env={**env, "NUMBA_DISABLE_JIT": "1"},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("ok")
    caging = subprocess.run([str(venv / "bin" / "caging"), "solve", "x.json"], capture_output=True, text=True)
    assert caging.returncode == 1 and "needs the service extra" in caging.stderr, caging.stderr


@pytest.mark.slow
def test_pip_install_from_the_index_into_a_fresh_venv(tmp_path: Path) -> None:
    """The real install: a fresh virtualenv, ``pip install .`` (dependencies from the index), JIT on."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(_source_copy(tmp_path))]
    subprocess.run(pip, check=True, timeout=1800)
    run = subprocess.run(
        [str(venv / "bin" / "python"), "-I", "-c", ANALYSE], cwd=tmp_path, capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, run.stderr
    assert sysconfig.get_python_version()
