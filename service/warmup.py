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

__all__ = ["compile_kernels", "compile_in_subprocess", "main"]

# A U shape: both kinds of cages, so every stage of both methods and of the stretch runs.
_U = [[[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [2.0, 1.0], [2.0, 0.4], [1.0, 0.4], [1.0, 1.0], [0.0, 1.0]]]


def compile_kernels() -> float:
    """Run every kernel once — analysis with both maximal-cage methods, the artifact, queries — and return
    the seconds it took (mostly compilation when numba's cache is cold)."""
    import numpy as np

    import solver

    started = time.perf_counter()
    configs = np.array([[[1.5, 0.2], [1.5, 0.9]], [[-1.0, -1.0], [4.0, 2.0]]])
    for method in solver.METHODS:
        analysis = solver.analyze(_U, method=method)
        analysis.query(configs)
        solver.Analysis.from_bytes(analysis.to_bytes()).query(configs)
    return time.perf_counter() - started


def compile_in_subprocess(beat: Callable[[], None], interval: float) -> int:
    """Run ``compile_kernels`` in a child process, calling ``beat`` every ``interval`` seconds until it ends.

    A child, so that the caller (a consumer about to fork its workers) starts no threading layer of its
    own. Returns the child's exit status (a failure is logged by the child and only costs the cache).
    """
    child = subprocess.Popen([sys.executable, "-m", "service.warmup", "--quiet", "--parent-pid", str(os.getpid())])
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
    args = parser.parse_args(argv)
    if args.parent_pid is not None:
        from service.taskqueue import die_with_parent

        die_with_parent(signal.SIGKILL, args.parent_pid)
    seconds = compile_kernels()
    if not args.quiet:
        print(f"solver kernels ready in {seconds:.1f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
