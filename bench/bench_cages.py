"""Cage-table benchmark on the cage-rich family: analysis stages, artifact, serialization, CLI and HTTP.

Objects: ``tests/shapes.spiky_star(n)`` (n² / 8 maximal cages: 124,250 at n = 1,000) or, with ``--family
random``, the solver bench's ``random_polygon(n, 1, concavity=0.8)``. Measured, each solver figure in a fresh
process after a warm-up run that loads the compiled kernels:

* ``solver.analyze`` (both problems, convex and edge-pair methods): seconds per stage (``Analysis.timings``);
* the artifact: size, ``to_bytes``, and ``Analysis.from_bytes`` + a first query;
* the cage table in process: ``filter``, a slice, one row; JSON of every cage, NDJSON, the Arrow stream, a page;
* ``caging solve OBJECT.json -o OUT`` as a whole process, per ``--format``;
* over HTTP (an embedded ``caging serve`` on loopback started by the script): the first and the typical page of
  100 cages (time, bytes), the full NDJSON and Arrow exports (time, bytes), the SDK's ``cage_arrays``.

``python bench/bench_cages.py [--family spiky|random] [--n 1000] [--skip-http]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _child import run_child

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
sys.path.insert(0, {tests!r})
import numpy as np
import solver
from shapes import random_polygon, spiky_star
from service.serialize import cage_rows, cages_arrow, cages_json_array, cages_ndjson

def obj(n):
    return [spiky_star(n)] if {family!r} == "spiky" else [random_polygon(n, 1, concavity=0.8)]

solver.analyze(obj(40), method={method!r})
t = time.perf_counter()
res = solver.analyze(obj({n}), method={method!r})
out = dict(seconds=time.perf_counter() - t, timings=res.timings, counts=res.counts)
if {detail}:
    table = res.maximal_cages
    def clock(f, reps=5):
        best = float("inf")
        for _ in range(reps):
            t = time.perf_counter(); r = f(); best = min(best, time.perf_counter() - t)
        return best, r
    out["filter_s"], f = clock(lambda: table.filter(float(np.median(table.margin))))
    out["slice_s"], _ = clock(lambda: table[1000:1100])
    out["row_s"], _ = clock(lambda: table[len(table) // 2])
    out["to_bytes_s"], blob = clock(res.to_bytes, 3)
    out["artifact_mb"] = len(blob) / 2**20
    origin = np.zeros((1, 2, 2))
    out["load_query_s"], _ = clock(lambda: solver.Analysis.from_bytes(blob).query(origin))
    out["json_s"], data = clock(lambda: b"".join(cages_json_array(table)), 3)
    out["json_mb"] = len(data) / 1e6
    out["ndjson_s"], data = clock(lambda: b"".join(cages_ndjson(table)), 3)
    out["ndjson_mb"] = len(data) / 1e6
    out["arrow_s"], data = clock(lambda: b"".join(cages_arrow(table)), 3)
    out["arrow_mb"] = len(data) / 1e6
    out["page_s"], data = clock(lambda: cage_rows(table[:100]))
    out["page_kb"] = len(data) / 1e3
print(json.dumps(out))
"""


def child(n: int, family: str, method: str, detail: bool) -> dict:
    code = _CHILD.format(tests=str(ROOT / "tests"), n=n, family=family, method=method, detail=detail)
    return run_child(code, timeout=3600)


def polygons(n: int, family: str) -> list:
    sys.path.insert(0, str(ROOT / "tests"))
    from shapes import random_polygon, spiky_star

    return [spiky_star(n)] if family == "spiky" else [random_polygon(n, 1, concavity=0.8)]


def cli_runs(n: int, family: str, reps: int = 3) -> list[tuple[str, float, float]]:
    """``caging solve`` wall time (best of ``reps``) and output MB per format."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / "object.json"
        obj.write_text(json.dumps({"polygons": polygons(n, family)}))
        for fmt in ("json", "ndjson", "arrow"):
            target = Path(tmp) / f"out.{fmt}"
            best = float("inf")
            for _ in range(reps):
                t = time.perf_counter()
                cmd = [sys.executable, "-m", "service.cli", "solve", str(obj), "--format", fmt, "-o", str(target)]
                subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=600)
                best = min(best, time.perf_counter() - t)
            out.append((fmt, best, target.stat().st_size / 1e6))
    return out


def http_runs(n: int, family: str) -> list[tuple[str, str]]:
    import httpx
    from bench_service import _service

    from service.client import CagingClient

    rows: list[tuple[str, str]] = []
    with _service(None) as base, CagingClient(base, timeout=600) as client:
        oid = client.upload(polygons(n, family)).object_id
        client.wait_ready(oid, timeout=1800)
        url = f"{base}/v1/objects/{oid}/maximal-cages"
        with httpx.Client(timeout=600) as http:
            t = time.perf_counter()
            first = http.get(url)
            rows.append(("page of 100, first request (loads the artifact)", f"{time.perf_counter() - t:.3f} s"))
            times = []
            for _ in range(20):
                t = time.perf_counter()
                r = http.get(url, params={"offset": 5000})
                times.append(time.perf_counter() - t)
            rows.append(
                ("page of 100, median of 20 (1 connection)", f"{statistics.median(times) * 1e3:.1f} ms, "
                 f"{len(first.content) / 1e3:.1f} kB")
            )  # fmt: skip
            r = http.get(url, params={"pieces": "false"})
            rows.append(("page of 100 without pieces", f"{len(r.content) / 1e3:.1f} kB"))
            for label, accept in (("NDJSON", "application/x-ndjson"), ("Arrow", "application/vnd.apache.arrow.stream")):
                t = time.perf_counter()
                r = http.get(url, headers={"Accept": accept})
                rows.append((f"full {label} export", f"{time.perf_counter() - t:.2f} s, {len(r.content) / 1e6:.1f} MB"))
        t = time.perf_counter()
        arrays = client.cage_arrays(oid)
        rows.append(("SDK cage_arrays (Arrow export to numpy)", f"{time.perf_counter() - t:.2f} s, "
                     f"{len(arrays['cage_id'])} cages"))  # fmt: skip
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=("spiky", "random"), default="spiky")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--skip-http", action="store_true")
    ap.add_argument("--skip-cli", action="store_true")
    args = ap.parse_args()
    n, family = args.n, args.family
    load = os.getloadavg()[0]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, load {load:.1f}")
    print(f"object: {'spiky_star' if family == 'spiky' else 'random_polygon'}({n})\n")

    results = {m: child(n, family, m, detail=m == "convex") for m in ("convex", "edges")}
    for m, r in results.items():
        if "error" in r:
            raise SystemExit(f"{m}: {r['error']}")
    stages = sorted({k for r in results.values() for k in r["timings"]}, key=lambda k: (k[:6], k))
    print("| stage (s) | convex | edges |")
    print("|---|---:|---:|")
    total = " | ".join(f"**{r['seconds']:.3f}**" for r in results.values())
    print(f"| **analyze, in process** | {total} |")
    for k in stages:
        cells = [f"{r['timings'][k]:.3f}" if k in r["timings"] else "" for r in results.values()]
        print(f"| {k} | {' | '.join(cells)} |")
    c = results["convex"]
    counts = " | ".join(f"{r['counts']['maximal_cages']} / {r['counts']['minimal_cages']}" for r in results.values())
    print(f"| maximal / minimal cages | {counts} |\n")

    print("| cage table and artifact (convex, in process, best of 3–5) | value |")
    print("|---|---:|")
    print(f"| artifact | {c['artifact_mb']:.1f} MB |")
    print(f"| Analysis.to_bytes | {c['to_bytes_s'] * 1e3:.1f} ms |")
    print(f"| Analysis.from_bytes + first query | {c['load_query_s'] * 1e3:.2f} ms |")
    print(f"| table.filter(min_margin=median) | {c['filter_s'] * 1e3:.2f} ms |")
    print(f"| table[1000:1100], table[i] | {c['slice_s'] * 1e6:.0f} µs, {c['row_s'] * 1e6:.0f} µs |")
    print(f"| JSON of every maximal cage | {c['json_s']:.3f} s, {c['json_mb']:.1f} MB |")
    print(f"| NDJSON of every maximal cage | {c['ndjson_s']:.3f} s, {c['ndjson_mb']:.1f} MB |")
    print(f"| Arrow stream of every maximal cage | {c['arrow_s']:.3f} s, {c['arrow_mb']:.1f} MB |")
    print(f"| JSON page of 100 cages | {c['page_s'] * 1e3:.2f} ms, {c['page_kb']:.1f} kB |\n")

    if not args.skip_cli:
        print("| `caging solve OBJECT.json --format F -o OUT` (whole process, best of 3) | seconds | output MB |")
        print("|---|---:|---:|")
        for fmt, seconds, mb in cli_runs(n, family):
            print(f"| {fmt} | {seconds:.2f} | {mb:.1f} |")
        print()
    if not args.skip_http:
        print("| over HTTP (embedded service on loopback) | value |")
        print("|---|---:|")
        for label, value in http_runs(n, family):
            print(f"| {label} | {value} |", flush=True)


if __name__ == "__main__":
    main()
