"""Write ``service/static/mesh-examples.json``: the 3D viewer's example meshes (and the warm-up's).

Each is a closed mesh from ``tests/shapes3d.py`` with its coordinates rounded to multiples of 1/256, so that
every file format holds them exactly (STL and glTF store float32, OBJ writers print 8 decimals) and the JSON
is short; each is validated and its cages are computed here, so the file says what the viewer will show.

    python scripts/make_mesh_examples.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import solver  # noqa: E402
from tests.shapes3d import biconcave_disc, combine, pocket_plate, transform  # noqa: E402

GRID = 256.0


def _snap(V: np.ndarray) -> np.ndarray:
    return np.round(V * GRID) / GRID


def main() -> None:
    disc = biconcave_disc(16, 3)
    plate = pocket_plate(T=1.0, t=0.2, a=1.0, b=3.0)
    small = pocket_plate(T=0.75, t=0.25, a=1.0, b=2.0)
    pair = combine(biconcave_disc(12, 2), (transform(small[0], t=(8.0, 0.0, 0.0)), small[1]))
    examples = []
    for name, (V, F), note in (
        ("Biconcave disc", disc, "fingers in the two dimples are caged up to the rim thickness, d+ = 1"),
        ("Pocket plate", plate, "fingers in the two pockets are caged up to the plate's thickness, d+ = 1"),
        ("Disc and plate", pair, "two bodies, a cage each: d+ = 1 and 0.75"),
    ):
        mesh = solver.make_mesh(_snap(V), F)
        cages = solver.analyze_mesh(mesh).maximal_cages
        doc = {"mesh": {"vertices": mesh.vertices.tolist(), "faces": mesh.faces.tolist()}, "finger_radius": 0.0}
        examples.append({"name": name, "note": note, "d_plus": cages.d_plus.tolist(), **doc})
        print(f"{name}: {mesh.n_faces} faces, d+ {cages.d_plus.tolist()}")
    out = ROOT / "service" / "static" / "mesh-examples.json"
    out.write_text(json.dumps(examples, separators=(",", ":")) + "\n")
    print(f"wrote {out} ({out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
