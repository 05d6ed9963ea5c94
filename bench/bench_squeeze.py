"""Benchmark of the edge-pair squeeze build (solver.squeeze) on random star-shaped polygons.

Usage: ``python bench/bench_squeeze.py [--sizes 250 500 1000 2000 5000] [--transitions basic|complete] [--seed 0]``.
Each size runs in a fresh subprocess so that its peak RSS is its own; numba kernels are compiled (or loaded
from the cache) on a tiny object first and that time is not counted.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np
from _child import run_child

ROOT = Path(__file__).resolve().parents[1]


def star_polygon(n: int, seed: int = 0, r_min: float = 0.25) -> np.ndarray:
    """Random star-shaped polygon with strong concavity: n vertices at jittered even angles, radii uniform in
    [r_min, 1] independently per vertex (deep spikes)."""
    rng = np.random.default_rng(seed)
    ang = (np.arange(n) + rng.uniform(0.1, 0.9, n)) * (2 * np.pi / n)
    rad = rng.uniform(r_min, 1.0, n)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


def run_one(n: int, transitions: str, seed: int) -> dict[str, object]:
    sys.path.insert(0, str(ROOT))
    from solver.geometry import make_object
    from solver.predicates import build_edge_grid
    from solver.squeeze import EdgePairSqueeze

    warm = make_object([star_polygon(12, seed=1)])
    wgrid = build_edge_grid(warm.vertices, warm.nxt, warm.prv, warm.tol)
    EdgePairSqueeze.build(warm, wgrid, None, transitions=transitions)  # type: ignore[arg-type]
    obj = make_object([star_polygon(n, seed=seed)])
    t0 = time.perf_counter()
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    model = EdgePairSqueeze.build(obj, grid, None, transitions=transitions)  # type: ignore[arg-type]
    total = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    U = rng.uniform(-1.1, 1.1, (100_000, 2))
    V = rng.uniform(-1.1, 1.1, (100_000, 2))
    t1 = time.perf_counter()
    model.query(grid, U, V)
    q = time.perf_counter() - t1
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2  # KiB -> GiB
    return {
        "n": obj.n_vertices,
        "transitions": transitions,
        "seconds": round(total, 3),
        "peak_rss_gib": round(rss, 3),
        "states": model.stats["pieces"],
        "graph_transitions": model.stats["transitions"],
        "complete_flights": model.stats["complete_flights"],
        "cages": len(model.cages),
        "query_100k_s": round(q, 3),
        **{k: round(v, 3) for k, v in model.timings.items()},
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 5000])
    ap.add_argument("--transitions", default="basic", choices=["basic", "complete"])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rows = []
    for n in args.sizes:
        code = (
            f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); from bench_squeeze import run_one; "
            f"print(json.dumps(run_one({n}, {args.transitions!r}, {args.seed})))"
        )
        row = run_child(code)
        if "error" in row:
            raise SystemExit(f"n = {n}: {row['error']}")
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| n | seconds | peak RSS GiB | states | transitions | growth per doubling |")
    print("|---|---|---|---|---|---|")
    prev = None
    for r in rows:
        growth = (
            ""
            if prev is None
            else f"{(r['seconds'] / prev['seconds']) ** (math.log(2) / math.log(r['n'] / prev['n'])):.2f}"
        )
        print(
            f"| {r['n']} | {r['seconds']} | {r['peak_rss_gib']} | {r['states']} | {r['graph_transitions']} | {growth} |"
        )
        prev = r


if __name__ == "__main__":
    main()
