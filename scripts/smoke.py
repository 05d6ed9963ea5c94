"""Check a running service end to end: upload an object through the first URL, wait for it and read its
cages and answers through the last one, and compare everything with the solver run here.

    python scripts/smoke.py URL [URL ...]        # used by `make docker-test`; exit status 1 on a mismatch

Prints one line per URL (readiness) and one with the object's counts, timings and the answers checked.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import solver
from service.client import CagingClient

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "facing_cups.json"


def _configurations(analysis: solver.Analysis, n: int = 2000) -> np.ndarray:
    """Each cage's grasp with the fingers 2 % farther apart (maximal) or closer (minimal), then ``n`` random."""
    rows = [(c.grasp, 1.02) for c in analysis.maximal_cages] + [(c.grasp, 0.98) for c in analysis.minimal_cages]
    grasps = np.array([[g.u, g.v] for g, _ in rows], dtype=float).reshape(-1, 2, 2)
    factors = np.array([f for _, f in rows]).reshape(-1, 1, 1)
    middle = grasps.mean(axis=1, keepdims=True)
    near = middle + factors * (grasps - middle)
    points = analysis.object.vertices
    lo, hi = points.min(axis=0), points.max(axis=0)
    rng = np.random.default_rng(0)
    spread = rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo), size=(n, 2, 2))
    return np.concatenate([near, spread])


def main(urls: list[str]) -> int:
    doc = json.loads(EXAMPLE.read_text())
    reference = solver.analyze(solver.make_object(doc["polygons"]).canonical_polygons(), doc["finger_radius"])
    for url in urls:
        with CagingClient(url, retries=30, backoff=0.5) as client:
            print(f"{url}: ready {client.ready().checks}")
    with CagingClient(urls[0]) as first, CagingClient(urls[-1]) as last:
        t0 = time.monotonic()
        oid = first.upload(doc["polygons"], doc["finger_radius"]).object_id
        status = last.wait_ready(oid, timeout=300)
        waited = time.monotonic() - t0
        maximal, minimal = last.maximal_cages(oid), last.minimal_cages(oid)
        configs = _configurations(reference)
        answers, expected = last.query(oid, configs), reference.query(configs)
    problems = []
    if status.counts.model_dump() != reference.counts:
        problems.append(f"counts {status.counts.model_dump()} != {reference.counts}")
    if [c.d_plus for c in maximal] != [c.d_plus for c in reference.maximal_cages]:
        problems.append("maximal cages differ")
    if [c.d_minus for c in minimal] != [c.d_minus for c in reference.minimal_cages]:
        problems.append("minimal cages differ")
    for name in ("d_plus", "d_minus", "maximal_cage_id", "minimal_cage_id", "in_collision"):
        if not np.array_equal(getattr(answers, name), getattr(expected, name), equal_nan=name.startswith("d_")):
            problems.append(f"{name} differs")
    caged = int(answers.squeeze_caged.sum() + answers.stretch_caged.sum())
    print(
        f"object {oid[:12]}: {status.counts.model_dump()} ready in {waited:.1f}s "
        f"(compute {status.timings.get('total', 0.0):.2f}s), {len(configs)} answers checked, {caged} caged"
    )
    for problem in problems:
        print(f"MISMATCH: {problem}", file=sys.stderr)
    return 1 if problems or caged == 0 else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1:]))
