"""Compile the solver's numba kernels ahead of the first job: ``python -m service.warmup``.

The kernels are compiled on first use and cached on disk by numba (next to the solver's modules, or in
``NUMBA_CACHE_DIR``); a cold cache costs tens of seconds, a warm one well under a second. ``make install``
and the container build run this once; every worker service runs it again (in a child process) before it
starts its workers and says it is ready, so that no job pays the compilation — and ``/readyz`` and the
status of a waiting job say "compiling" while it happens.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["compile_kernels", "compile_in_subprocess", "main"]

# A U shape: both kinds of cages, so every stage of both methods and of the stretch runs.
_U = [[[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [2.0, 1.0], [2.0, 0.4], [1.0, 0.4], [1.0, 1.0], [0.0, 1.0]]]


def compile_kernels(meshes: bool = True) -> float:
    """Run every kernel once — analysis with both maximal-cage methods, the artifact, queries, path checks, the
    JSON writer's gather; and, with the
    [3d] extra, the analysis of a small mesh (the first example of the 3D viewer), its queries and a caging
    region (unless ``meshes`` is False: ``CAGING_WARMUP_3D=false``) — and return the seconds it took (mostly
    compilation when numba's cache is cold; loading the 3D kernels from a warm cache takes about 1.5 s)."""
    import numpy as np

    import solver

    started = time.perf_counter()
    configs = np.array([[[1.5, 0.2], [1.5, 0.9]], [[-1.0, -1.0], [4.0, 2.0]]])
    for method in solver.METHODS:
        analysis = solver.analyze(_U, method=method)
        analysis.query(configs)
        solver.Analysis.from_bytes(analysis.to_bytes()).query(configs)
        assert isinstance(analysis, solver.Analysis)  # polygons (analyze answers a MeshAnalysis for a mesh)
        analysis.check_paths([configs])  # the path checks of /paths
    from service._gather import gather  # the JSON writer's gather

    gather(np.zeros(1, np.uint8), np.zeros((1, 1), np.int64), np.ones((1, 1), np.int64), np.zeros(1, np.uint8), 0)
    if meshes:
        _compile_3d()
    return time.perf_counter() - started


def _compile_3d() -> None:
    """The 3D kernels, when the [3d] extra is installed (without it a service takes no meshes)."""
    import json

    import numpy as np

    import solver

    try:  # without the extra, compiling the mesh validation's kernels would be time lost
        import manifold3d  # noqa: F401
        import tetgen  # noqa: F401
        import trimesh  # noqa: F401
    except ImportError:
        return
    example = json.loads((Path(__file__).parent / "static" / "mesh-examples.json").read_text())[0]
    analysis = solver.analyze_mesh(solver.mesh_from_json(example))
    configs = np.array([[[0.0, 0.0, 0.2], [0.0, 0.0, -0.2]], [[-3.0, 0.0, 0.0], [3.0, 0.0, 0.0]]])
    analysis.query(configs)
    solver.load_analysis(analysis.to_bytes()).query(configs)
    analysis.caging_region([0.0, 0.0, 0.2])


def compile_in_subprocess(beat: Callable[[], None], interval: float, meshes: bool = True) -> int:
    """Run ``compile_kernels(meshes)`` in a child process, calling ``beat`` every ``interval`` seconds until it
    ends.

    A child, so that the caller (a consumer about to fork its workers) starts no threading layer of its
    own. Returns the child's exit status (a failure is logged by the child and only costs the cache).
    """
    cmd = [sys.executable, "-m", "service.warmup", "--quiet", "--parent-pid", str(os.getpid())]
    child = subprocess.Popen(cmd if meshes else [*cmd, "--no-meshes"])
    while True:
        beat()
        try:
            return child.wait(timeout=interval)
        except subprocess.TimeoutExpired:
            continue


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m service.warmup", description=__doc__.split("\n")[0])
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    parser.add_argument("--parent-pid", type=int, help="exit when this process exits")
    parser.add_argument("--no-meshes", action="store_true", help="leave the 3D kernels to their first use")
    args = parser.parse_args(argv)
    if args.parent_pid is not None:
        from service.taskqueue import die_with_parent

        die_with_parent(signal.SIGKILL, args.parent_pid)
    seconds = compile_kernels(meshes=not args.no_meshes)
    if not args.quiet:
        print(f"solver kernels ready in {seconds:.1f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
