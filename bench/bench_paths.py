"""Path-check benchmark (issue 10): 10,000 paths of 10 segments checked exactly, per method and per problem.

Objects (n = 1,000): ``random_polygon(1000, 1, concavity=0.8)`` as in ``bench_solver.py``, the cage-rich
``spiky_star(1000)`` (n²/8 maximal cages) and ``facing_combs(1000)`` (15,376 minimal cages: the stretch
check's stress case; neither other object has a minimal cage). Paths (``tests/walks.py``): *walks* start next
to a random cage's grasp of the problem and take collision-free random steps of 1 % of the object's size (what
a fleet's planned motions look like: most stay caged, some leave the cage); *uniform* have waypoints uniform in
the object's box grown by 30 % (most start uncaged or in collision). An object without cages of a problem gets
uniform paths for its walks. Each row is the best wall time of ``Analysis.check_paths`` in process (after a
warm-up call that loads the kernels), with only that problem analysed ("both": both problems, the default of
an analysis; its paths are the squeeze walks); every object and method runs in a fresh interpreter. Prints a
markdown table.

    python bench/bench_paths.py                  # the full table
    python bench/bench_paths.py --paths 2000     # a quick look
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from _child import run_child

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
sys.path.insert(0, {tests!r})
import numpy as np
import solver
from shapes import facing_combs, random_polygon, spiky_star
from walks import caged_walks, uniform_paths
obj = {{"random": lambda: [random_polygon(1000, 1, concavity=0.8)], "star": lambda: [spiky_star(1000)],
       "combs": lambda: facing_combs(1000)}}[{obj!r}]()
full = solver.analyze(obj, method={method!r})
only = {{
    "squeeze": solver.Analysis(full.object, full.grid, full.method, full.squeeze, None),
    "stretch": solver.Analysis(full.object, full.grid, full.method, None, full.stretch),
    "both": full,
}}
out = []
for problem in ("squeeze", "stretch", "both"):
    a = only[problem]
    for family in ("walks", "uniform"):
        gen = "squeeze" if problem == "both" else problem
        cages = full.maximal_cages if gen == "squeeze" else full.minimal_cages
        if family == "walks":
            P = caged_walks(full, gen, {paths}, 11, 0, step=0.01)
        else:
            P = uniform_paths(full, {paths}, 11, 0)
        a.check_paths(P[:20])
        best = float("inf")
        for _ in range({repeat}):
            t = time.perf_counter()
            r = a.check_paths(P)
            best = min(best, time.perf_counter() - t)
        rows = [getattr(r, p) for p in ("squeeze", "stretch") if getattr(r, p) is not None]
        caged = [int(v.caged_throughout.sum()) for v in rows]
        reasons = [np.bincount(v.violation_reason[v.violation_reason >= 0], minlength=3).tolist() for v in rows]
        label = family if (family == "uniform" or len(cages)) else "uniform (no cages)"
        out.append(dict(problem=problem, family=label, seconds=best, caged=caged, reasons=reasons,
                        free=int(r.collision_free.sum())))
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"\n{args.paths:,} paths of 10 segments each (n = 1,000); seconds = best of {args.repeat}, in process\n")
    print("| object | method | problem | paths | seconds | segments/s | collision-free | caged throughout | "
          "violations: collision / separation / not caged |")  # fmt: skip
    print("|---|---|---|---|---:|---:|---:|---:|---|")
    for obj in ("random", "star", "combs"):
        for method in ("convex", "edges"):
            code = _CHILD.format(tests=str(ROOT / "tests"), obj=obj, method=method, paths=args.paths,
                                 repeat=args.repeat)  # fmt: skip
            res = run_child(code, timeout=3600)
            if isinstance(res, dict) and "error" in res:
                print(f"| {obj} | {method} | error: {res['error']} | | | | | | |", flush=True)
                continue
            for r in res:
                caged = " + ".join(str(c) for c in r["caged"])
                reasons = " ; ".join(" / ".join(str(x) for x in v) for v in r["reasons"])
                print(
                    f"| {obj} | {method} | {r['problem']} | {r['family']} | {r['seconds']:.3f} "
                    f"| {10 * args.paths / r['seconds']:,.0f} | {r['free']} | {caged} | {reasons} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
