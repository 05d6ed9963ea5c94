"""Picture benchmark on the cage-rich family: ``render_svg``, ``caging render`` and ``GET …/render.svg``.

Objects: ``tests/shapes.spiky_star(n)`` (about n² / 8 maximal cages: 30,875 at n = 500, 124,250 at 1,000,
497k at 2,000). The picture draws the ``top`` strongest cages of each kind, so its size and time should not
grow with the number of cages (target: ≤ 1 MB and ≤ 1 s for the 124k-cage star). Measured:

* library, in a fresh process after a warm-up: ``solver.analyze`` (for scale), then ``render_svg`` with the
  defaults (top 20, width 720) and at the bounds (top 500, width 4000): best of 3, bytes;
* ``caging render OBJECT.json -o OUT.svg`` as a whole process (it analyses the object first), beside
  ``caging solve OBJECT.json --top 1`` (the same analysis without a picture);
* over HTTP (an embedded ``caging serve`` on loopback started by the script): ``render.svg`` first request
  (artifact loaded, picture drawn), the cached default, a non-default width (drawn, then cached), the bounds.

``python bench/bench_pictures.py [--n 500 1000 2000] [--skip-cli] [--skip-http]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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
import solver
from shapes import spiky_star
from solver.render import MAX_TOP, MAX_WIDTH, render_svg

solver.analyze([spiky_star(40)])
t = time.perf_counter()
a = solver.analyze([spiky_star({n})])
out = dict(analyze_s=time.perf_counter() - t, cages=len(a.maximal_cages) + len(a.minimal_cages))
for name, kw in (("default", {{}}), ("bounds", dict(top=MAX_TOP, width=MAX_WIDTH))):
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter(); svg = render_svg(a, **kw); best = min(best, time.perf_counter() - t)
    out[name + "_s"], out[name + "_kb"] = best, len(svg.encode()) / 1e3
print(json.dumps(out))
"""


def polygons(n: int) -> list:
    sys.path.insert(0, str(ROOT / "tests"))
    from shapes import spiky_star

    return [spiky_star(n)]


def library(n: int) -> dict:
    r = run_child(_CHILD.format(tests=str(ROOT / "tests"), n=n), timeout=1800)
    if "error" in r:
        raise SystemExit(f"n = {n}: {r['error']}")
    return r


def cli(n: int) -> tuple[float, float, float]:
    """Whole-process seconds of ``caging render`` and of ``caging solve --top 1`` (the same analysis without
    the picture), and the SVG's kB."""
    with tempfile.TemporaryDirectory() as tmp:
        obj, svg, doc = Path(tmp) / "star.json", Path(tmp) / "star.svg", Path(tmp) / "star.out.json"
        obj.write_text(json.dumps({"polygons": polygons(n)}))
        seconds = []
        for cmd in (["render", str(obj), "-o", str(svg)], ["solve", str(obj), "--top", "1", "-o", str(doc)]):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "service.cli", *cmd], cwd=ROOT, check=True, capture_output=True)
            seconds.append(time.perf_counter() - t)
        return seconds[0], seconds[1], svg.stat().st_size / 1e3


def http(base: str, n: int) -> list[tuple[str, float, float]]:
    """(request, seconds, kB) for the render.svg variants of one uploaded star."""
    import httpx

    from service.client import CagingClient

    with CagingClient(base, timeout=1800) as client:
        oid = client.upload(polygons(n)).object_id
        client.wait_ready(oid, timeout=1800)
    url = f"{base}/v1/objects/{oid}/render.svg"
    rows = []
    with httpx.Client(timeout=600) as h:
        for label, params in (
            ("first request (default)", {}),
            ("default again (cached)", {}),
            ("width=1000 (drawn)", {"width": 1000}),
            ("width=1000 again (cached)", {"width": 1000}),
            ("top=500, width=4000 (the bounds)", {"top": 500, "width": 4000}),
        ):
            t = time.perf_counter()
            r = h.get(url, params=params)
            r.raise_for_status()
            rows.append((label, time.perf_counter() - t, len(r.content) / 1e3))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[500, 1000, 2000])
    ap.add_argument("--skip-cli", action="store_true")
    ap.add_argument("--skip-http", action="store_true")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, load {load:.1f}")
    print("object: spiky_star(n)\n")

    print("| n | cages | analyze (s) | render_svg default (s) | kB | top=500, width=4000 (s) | kB |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    lib = {}
    for n in args.n:
        r = lib[n] = library(n)
        print(
            f"| {n} | {r['cages']:,} | {r['analyze_s']:.2f} | {r['default_s']:.4f} | {r['default_kb']:.0f} | "
            f"{r['bounds_s']:.4f} | {r['bounds_kb']:.0f} |",
            flush=True,
        )
    print()
    if not args.skip_cli:
        print("| n | `caging render OBJECT.json -o OUT.svg` (s) | `caging solve OBJECT.json --top 1` (s) | kB |")
        print("|---:|---:|---:|---:|")
        for n in args.n:
            render, solve, kb = cli(n)
            print(f"| {n} | {render:.2f} | {solve:.2f} | {kb:.0f} |", flush=True)
        print()
    if not args.skip_http:
        from bench_service import _service

        print("| n | GET render.svg (embedded service on loopback) | seconds | kB |")
        print("|---:|---|---:|---:|")
        with _service(None) as base:
            for n in args.n:
                for label, seconds, kb in http(base, n):
                    print(f"| {n} | {label} | {seconds:.3f} | {kb:.0f} |", flush=True)


if __name__ == "__main__":
    main()
