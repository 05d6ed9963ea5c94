"""Every reported cage is real: free configurations next to its grasp are caged, in that cage, at its value.

A cage made only of boundary contacts that no free configuration reaches would be an artefact of a missing
transition (a δ too high, or a δ⁻ too low); this test finds such cages for every method.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from shapes import SHAPES, random_object

import solver

OBJECTS = {**{name: f() for name, f in SHAPES.items()}, **{f"random{s}": random_object(s) for s in range(40)}}


@functools.cache
def _analysis(name: str, method: str) -> solver.Analysis:
    return solver.analyze(OBJECTS[name], method=method)


def _near(cage, scale: float, rng: np.random.Generator, squeeze: bool) -> np.ndarray:
    u, v = np.array(cage.grasp.u), np.array(cage.grasp.v)
    crit = cage.d_plus if squeeze else cage.d_minus
    eps = min(1e-6 * scale, abs(crit - cage.grasp.separation) / 8)
    return np.stack([u + eps * rng.normal(size=(64, 2)), v + eps * rng.normal(size=(64, 2))], axis=1)


def _check(name: str, method: str) -> None:
    res = _analysis(name, method)
    rng = np.random.default_rng(0)
    bad = []
    for family, cages in (("maximal", res.maximal_cages), ("minimal", res.minimal_cages)):
        squeeze = family == "maximal"
        for cage in cages:
            q = res.query(_near(cage, res.object.scale, rng, squeeze))
            ids = q.maximal_cage_id if squeeze else q.minimal_cage_id
            vals = q.d_plus if squeeze else q.d_minus
            crit = cage.d_plus if squeeze else cage.d_minus
            hit = (~q.in_collision) & (ids == cage.cage_id) & np.isclose(vals, crit, rtol=1e-12, atol=0)
            if not hit.any():
                bad.append(f"{family} cage {cage.cage_id} (value {crit:.9g}, grasp {cage.grasp})")
    assert not bad, f"{name}/{method}: cages no free configuration is caged in: " + "; ".join(bad[:5])


@pytest.mark.parametrize("name", sorted(OBJECTS))
@pytest.mark.parametrize("method", ["convex", "edges"])
def test_every_cage_is_realised(name: str, method: str) -> None:
    _check(name, method)
