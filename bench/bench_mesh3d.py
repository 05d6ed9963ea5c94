"""3D mesh benchmark: analysis time per stage, sizes, peak memory and query throughput.

Each row runs in a fresh subprocess after a warm-up analysis of a small mesh (numba kernels compiled and
cached), so its peak RSS is that of one analysis. Meshes (tests/shapes3d.py):

- ``disc``: biconcave discs (the caging test object) with 500 and 2,000 faces;
- ``plate``: pocket plates with 496 and 1,984 faces (large coplanar faces: few cells);
- ``blob``: an icosphere with a seeded radial bump field (convex-and-concave everywhere: about one cell per
  face, the hardest case per face) with 320, 1,280 and 5,120 faces.

Stages: ``tet`` = TetGen + exact checks and free-space classification; ``merge`` = convex merge + cell
geometry; ``minima`` = least separation of every piece (GJK, certified); ``propagation`` = the min–max
propagation with its lazily costed transitions; ``cages`` = the cage table. ``transitions`` is the number of
transitions of the piece graph (interfaces × cells), ``costed`` how many of them the lazy propagation computed.
Queries: 10⁶ random configurations in the mesh's box, in process.

    python bench/bench_mesh3d.py                    # every row
    python bench/bench_mesh3d.py --families disc    # a quick look
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from _child import run_child

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
import numpy as np
import solver
from tests.shapes3d import biconcave_disc, pocket_plate, icosphere

def blob(sub):
    V, F = icosphere(sub)
    rng = np.random.default_rng(7)
    c = rng.normal(size=(12, 3)); c /= np.linalg.norm(c, axis=1)[:, None]
    r = 1.0 + 0.25 * np.sin(4.0 * V @ c.T).sum(axis=1) / 4
    return V * r[:, None], F

family, size = {family!r}, {size}
make = {{"disc": lambda s: biconcave_disc(*s), "plate": lambda s: pocket_plate(k=s), "blob": blob}}[family]
solver.analyze_mesh(biconcave_disc(8, 2))
mesh = solver.make_mesh(*make(size), max_faces=100_000, max_vertices=100_000)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
res = solver.analyze_mesh(mesh)
elapsed = time.perf_counter() - t
tm = res.timings
c = res.counts
out = dict(faces=mesh.n_faces, seconds=elapsed, rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           tet=tm["tetrahedralize"] + tm["classify"], merge=tm["merge"] + tm["cells"], minima=tm["piece_minima"],
           propagation=tm["propagation"], cages_s=tm["cages"], tets=c["tetrahedra"], cells=c["cells"],
           pieces=c["pieces"], transitions=c["transitions"], costed=c["transitions_costed"],
           fallbacks=c["distance_fallbacks"], cages=c["maximal_cages"])
lo, hi = mesh.bounds
C = np.random.default_rng(2).uniform(lo - 0.2, hi + 0.2, (1_000_000, 2, 3))
res.query(C[:100])
best = 0.0
for _ in range(3):
    t = time.perf_counter(); res.query(C); best = max(best, 1e6 / (time.perf_counter() - t))
out["query_per_s"] = best
blob_ = res.to_bytes()
out["artifact_mb"] = len(blob_) / 2**20
print(json.dumps(out))
"""

ROWS = {
    "disc": [(25, 4), (50, 9)],
    "plate": [2, 4],
    "blob": [2, 3, 4],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", nargs="*", default=list(ROWS))
    args = ap.parse_args()
    print(f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}\n")
    print("| mesh | faces | total s | tet s | merge s | minima s | propagation s | cages s | tetrahedra | cells "
          "| pieces | transitions | costed | cages | peak RSS MB | queries/s | artifact MB |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for fam in args.families:
        for size in ROWS[fam]:
            r = run_child(_CHILD.format(root=str(ROOT), family=fam, size=repr(size)))
            if "error" in r:
                print(f"| {fam} {size} | error: {r['error']} |")
                continue
            print(
                f"| {fam} | {r['faces']} | {r['seconds']:.2f} | {r['tet']:.2f} | {r['merge']:.2f} | {r['minima']:.2f} "
                f"| {r['propagation']:.2f} | {r['cages_s']:.3f} | {r['tets']:,} | {r['cells']:,} | {r['pieces']:,} "
                f"| {r['transitions']:,} | {r['costed']:,} | {r['cages']} | {r['rss_mb']:.0f} "
                f"| {r['query_per_s']:,.0f} | {r['artifact_mb']:.1f} |",
                flush=True,
            )
    print("\nTargets: 500 faces in <= 3 s; 2,000 faces in <= 30 s and <= 4 GB; queries >= 500,000/s.")


if __name__ == "__main__":
    main()
