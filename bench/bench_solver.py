"""Solver benchmark: full analysis time and peak memory against n, query throughput, artifact loading.

Each measurement runs in a fresh subprocess (after a warm-up run that compiles the numba kernels), so the
peak RSS is that of one analysis. Objects are seeded random star-shaped polygons with strong concavity
(``tests/shapes.random_polygon(n, seed, concavity=0.8)``), or with ``--family spiky`` the cage-rich stars
(``tests/shapes.spiky_star(n)``: n² / 8 maximal cages). Prints markdown tables. Per-stage times and the cage
table's serialization: ``bench/bench_cages.py``.

    python bench/bench_solver.py                 # n = 250 .. 5000, every method
    python bench/bench_solver.py --sizes 1000    # a quick look
    python bench/bench_solver.py --family spiky --sizes 500 1000 2000
"""

from __future__ import annotations

import argparse
import math
import os
import platform
from pathlib import Path

from _child import run_child

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {tests!r})
import numpy as np
import solver
from shapes import random_polygon, spiky_star
n, method, maximal, minimal = {n}, {method!r}, {maximal}, {minimal}
solver.analyze([random_polygon(40, 99, concavity=0.8)], method=method, maximal=maximal, minimal=minimal)
P = [spiky_star(n)] if {family!r} == "spiky" else [random_polygon(n, 1, concavity=0.8)]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t, c = time.perf_counter(), time.process_time()
res = solver.analyze(P, method=method, maximal=maximal, minimal=minimal)
elapsed, cpu = time.perf_counter() - t, time.process_time() - c
out = dict(seconds=elapsed, cpu_s=cpu, rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           maximal=len(res.maximal_cages), minimal=len(res.minimal_cages))
if {queries}:
    C = np.random.default_rng(2).uniform(-1.1, 1.1, (1_000_000, 2, 2))
    res.query(C[:100])
    t = time.perf_counter(); res.query(C); out["query_per_s"] = 1e6 / (time.perf_counter() - t)
    blob = res.to_bytes()
    t = time.perf_counter()
    back = solver.Analysis.from_bytes(blob)
    back.query(C[:1])
    out["load_s"] = time.perf_counter() - t
    out["artifact_mb"] = len(blob) / 2**20
print(json.dumps(out))
"""


def run(n: int, method: str, maximal: bool, minimal: bool, queries: bool = False, family: str = "random") -> dict:
    code = _CHILD.format(
        tests=str(ROOT / "tests"), n=n, method=method, maximal=maximal, minimal=minimal, queries=queries,
        family=family,
    )  # fmt: skip
    return run_child(code, timeout=1800)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 5000])
    ap.add_argument("--skip", nargs="*", default=[], help="skip some of: convex edges stretch both")
    ap.add_argument("--family", choices=("random", "spiky"), default="random", help="random polygons or spiky stars")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"objects: {'spiky_star(n)' if args.family == 'spiky' else 'random_polygon(n, 1, concavity=0.8)'}")
    runs = {
        "convex": ("convex", True, False),
        "edges": ("edges", True, False),
        "stretch": ("convex", False, True),
        "both": ("convex", True, True),
    }
    # CPU seconds (all threads) beside the wall time: on a shared machine they compare better between runs
    print("\n| n | work | seconds | CPU s | growth per doubling of n | peak RSS MB | maximal cages | minimal cages |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for label, (method, mx, mn) in runs.items():
        if label in args.skip:
            continue
        prev = prev_n = None
        for n in args.sizes:
            r = run(n, method, mx, mn, family=args.family)
            if "error" in r:
                print(f"| {n} | {label} | error: {r['error']} | | | | | |")
                continue
            growth = f"{(r['seconds'] / prev) ** (1 / math.log2(n / prev_n)):.2f}x" if prev else ""
            prev, prev_n = max(r["seconds"], 1e-3), n
            print(
                f"| {n} | {label} | {r['seconds']:.2f} | {r['cpu_s']:.2f} | {growth} | {r['rss_mb']:.0f} "
                f"| {r['maximal']} | {r['minimal']} |",
                flush=True,
            )
    print("\n| n | work | queries/s (batch of 1e6) | artifact MB | load + first query s |")
    print("|---:|---|---:|---:|---:|")
    for label, (method, mx, mn) in runs.items():
        if label in args.skip:
            continue
        r = run(1000, method, mx, mn, queries=True, family=args.family)
        if "error" in r:
            print(f"| 1000 | {label} | error: {r['error']} | | |")
            continue
        print(f"| 1000 | {label} | {r['query_per_s']:,.0f} | {r['artifact_mb']:.1f} | {r['load_s']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
