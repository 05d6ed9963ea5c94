"""3D meshes through the service on loopback: upload, job, cage pages, 100,000-configuration queries, pictures.

Starts its own embedded service (``caging serve``, see ``bench_service.py``: loopback only, stopped at the end)
with ``CAGING_MAX_BATCH=100000``, then for each mesh (``tests/shapes3d.py``: biconcave discs of 500 and 2,000
faces, a pocket plate of 1,984 faces, a blob of 1,280 faces) measures:

- ``upload s``: ``POST /v1/objects`` of the JSON mesh (parsing, exact validation, TetGen's tetrahedralisation
  checked at upload, storing), and ``ready s``: from the upload's start until the status says ready (the job);
- ``page ms``: the median of 20 ``GET /v1/objects/{id}/maximal-cages`` (a page of 100, with pieces);
- ``100k JSON s``: one ``POST /v1/objects/{id}/queries`` with 100,000 configurations in JSON (best of 3, the
  request's body made beforehand), and the configurations per second it gives; ``SDK 100k s``: the same batch
  through ``CagingClient.query`` (numpy (N, 2, 3) in, numpy out). The binary (Arrow) query body is not on main
  yet: JSON only;
- ``region s`` / ``scene s``: ``GET /caging-region`` as GLB and ``GET /scene.glb`` with a region, each for a new
  u (not cached): finger 1 in the upper dimple or pocket (above the blob, where no cage is).

    python bench/bench_mesh3d_service.py
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import orjson

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_service import _service  # noqa: E402

from service.client import CagingClient  # noqa: E402
from tests.shapes3d import biconcave_disc, icosphere, pocket_plate  # noqa: E402

BATCH = 100_000


def _blob(sub: int) -> tuple[np.ndarray, np.ndarray]:
    V, F = icosphere(sub)
    rng = np.random.default_rng(7)
    c = rng.normal(size=(12, 3))
    c /= np.linalg.norm(c, axis=1)[:, None]
    r = 1.0 + 0.25 * np.sin(4.0 * V @ c.T).sum(axis=1) / 4
    return V * r[:, None], F


DIMPLE = (0.1, 0.05, 0.2)  # finger 1 in the upper dimple / pocket: its region fills the lower one
#: name -> (the mesh, finger 1 of the region and scene rows)
MESHES = {
    "disc 500": (lambda: biconcave_disc(25, 4), DIMPLE),
    "disc 2000": (lambda: biconcave_disc(50, 9), DIMPLE),
    "plate 1984": (lambda: pocket_plate(k=4), DIMPLE),
    "blob 1280": (lambda: _blob(3), (0.0, 0.0, 1.5)),  # above the blob: its one cage is elsewhere
}


def _best(f, n: int = 3) -> float:
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def measure(base: str, client: CagingClient, http: httpx.Client, name: str) -> str:
    make, u = MESHES[name]
    V, F = make()
    doc = orjson.dumps({"mesh": {"vertices": V, "faces": F}}, option=orjson.OPT_SERIALIZE_NUMPY)
    t0 = time.perf_counter()
    r = http.post(f"{base}/v1/objects", content=doc, headers={"Content-Type": "application/json"})
    upload = time.perf_counter() - t0
    assert r.status_code == 202, r.text
    oid = r.json()["object_id"]
    status = client.wait_ready(oid, timeout=1800)
    ready = time.perf_counter() - t0
    url = f"{base}/v1/objects/{oid}"
    http.get(f"{url}/maximal-cages")  # loads the artifact
    pages = []
    for _ in range(20):
        t = time.perf_counter()
        assert http.get(f"{url}/maximal-cages").status_code == 200
        pages.append(time.perf_counter() - t)
    lo, hi = V.min(axis=0) - 0.2, V.max(axis=0) + 0.2
    C = np.random.default_rng(1).uniform(lo, hi, (BATCH, 2, 3))
    body = orjson.dumps({"configurations": C}, option=orjson.OPT_SERIALIZE_NUMPY)

    def post() -> None:
        q = http.post(f"{url}/queries", content=body, headers={"Content-Type": "application/json"})
        assert q.status_code == 200, q.text[:300]

    http_s = _best(post)
    sdk_s = _best(lambda: client.query(oid, C))
    def picture(path: str, p: np.ndarray, accept: str = "*/*") -> float:
        t = time.perf_counter()
        r = http.get(f"{url}/{path}", params={"u": ",".join(map(repr, p.tolist()))}, headers={"Accept": accept})
        assert r.status_code == 200, r.text[:300]
        return time.perf_counter() - t

    region_s = picture("caging-region", np.array(u), "model/gltf-binary")
    scene_s = picture("scene.glb", np.array(u) + 1e-3)  # another u: not the region cached just now
    return (
        f"| {name} | {status.n_faces} | {status.counts.maximal_cages} | {upload:.3f} | {ready:.2f} "
        f"| {1e3 * statistics.median(pages):.1f} | {http_s:.2f} | {BATCH / http_s:,.0f} | {sdk_s:.2f} "
        f"| {region_s:.2f} | {scene_s:.2f} |"
    )


def main() -> None:
    print(f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}\n")
    print("| mesh | faces | cages | upload s | ready s | page ms | 100k JSON s | configurations/s | SDK 100k s "
          "| region s | scene s |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    with (
        _service(None, {"CAGING_MAX_BATCH": str(BATCH)}) as base,
        CagingClient(base, timeout=600, poll_interval=0.05) as client,
        httpx.Client(timeout=600) as http,
    ):
        for name in MESHES:
            print(measure(base, client, http, name), flush=True)


if __name__ == "__main__":
    main()
