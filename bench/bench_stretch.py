"""Stretch benchmark: minimal cages (solver.stretch, Ch. VI) build time, stages, memory and queries against n.

Each measurement runs in a fresh subprocess after a warm-up build that compiles the numba kernels, so the peak
RSS is that of one build. Two families:

* ``star``: ``tests/shapes.random_polygon(n, 1, concavity=0.8)``, as in bench/bench_solver.py;
* ``combs``: two combs whose teeth face each other across a gap, rotated by 0.1 rad — about n/8 pockets
  facing n/8 others, so many local maxima and minimal cages.

Prints a markdown table per family with the growth factor per doubling of n.

    python bench/bench_stretch.py                     # n = 250 .. 5000
    python bench/bench_stretch.py --sizes 1000 2000   # a quick look
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from _child import run_child

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r}); sys.path.insert(0, {tests!r})
import numpy as np
import shapely
from shapes import random_polygon, rotate
from solver.geometry import make_object
from solver.predicates import build_edge_grid
from solver.stretch import VertexPairStretch

def combs(n):
    teeth = max(2, (n - 8) // 8)
    def comb(y0, up):
        rects = [shapely.box(0, y0, 0.3 * teeth + 0.1, y0 + 0.3)]
        for k in range(teeth + 1):
            x = 0.3 * k
            rects.append(shapely.box(x, y0 + 0.3, x + 0.1, y0 + 0.8) if up else shapely.box(x, y0 - 0.5, x + 0.1, y0))
        return np.asarray(shapely.union_all(rects).exterior.coords)[:-1].tolist()
    return rotate([comb(0.0, True), comb(1.6, False)], 0.1)  # tooth tips 0.3 apart

def shape(family, n):
    return [random_polygon(n, 1, concavity=0.8)] if family == "star" else combs(n)

def build(polys):
    obj = make_object(polys)
    grid = build_edge_grid(obj.vertices, obj.nxt, obj.prv, obj.tol)
    return obj, grid, VertexPairStretch.build(obj, grid)

build(shape({family!r}, 60))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
P = shape({family!r}, {n})
t = time.perf_counter()
obj, grid, m = build(P)
seconds = time.perf_counter() - t
rng = np.random.default_rng(2)
x0, y0, x1, y1 = obj.bounds
C = rng.uniform([x0, y0], [x1, y1], (200_000, 2, 2))
m.query(grid, C[:10, 0], C[:10, 1])
t = time.perf_counter()
d, cid = m.query(grid, C[:, 0], C[:, 1])
qs = len(C) / (time.perf_counter() - t)
print(json.dumps(dict(n=obj.n_vertices, seconds=seconds, stages=m.timings, nodes=len(m.node_d),
                      cages=len(m.cages), rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      query_per_s=qs)))
"""


def run(family: str, n: int) -> dict:
    code = _CHILD.format(root=str(ROOT), tests=str(ROOT / "tests"), family=family, n=n)
    return run_child(code, timeout=3600)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 5000])
    ap.add_argument("--families", nargs="+", default=["star", "combs"], choices=["star", "combs"])
    args = ap.parse_args()
    print(f"cpus: {os.cpu_count()}, python {sys.version.split()[0]}\n")
    for family in args.families:
        print(f"### {family}\n")
        print(
            "| n | build s | ascent | transitions | propagate | cages s | nodes | minimal cages | peak MB "
            "| queries/s | growth |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        prev: dict | None = None
        for n in args.sizes:
            r = run(family, n)
            if "error" in r:
                print(f"| {n} | error: {r['error']} |")
                continue
            st = r["stages"]
            growth = ""
            if prev is not None:  # per doubling of n
                ratio = r["n"] / prev["n"]
                growth = f"{(r['seconds'] / prev['seconds']) ** (1 / max(1e-9, math.log2(ratio))):.2f}x"
            print(
                f"| {r['n']} | {r['seconds']:.2f} | {st.get('stretch_ascent', 0):.2f} | "
                f"{st.get('stretch_transitions', 0):.2f} | {st.get('stretch_propagate', 0):.3f} | "
                f"{st.get('stretch_cages', 0):.2f} | {r['nodes']} | {r['cages']} | {r['rss_mb']:.0f} | "
                f"{r['query_per_s']:.3g} | {growth} |",
                flush=True,
            )
            prev = r
        print()


if __name__ == "__main__":
    main()
