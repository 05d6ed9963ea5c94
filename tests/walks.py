"""Test and benchmark paths: collision-free random walks that start inside cages, and uniform random paths.

A fleet plans collision-free motions near a grasp; :func:`caged_walks` imitates that. Each walk starts next to
a cage's grasp (squeeze: the fingers moved apart by ``spread`` of the grasp separation, stretch: moved
together, at most by a quarter of the cage's margin) and takes random steps of about ``step`` times the
object's size; a step that would enter the object is halved until it does not (or dropped after ``tries``
halvings), so the walks stay collision-free.
"""

from __future__ import annotations

import numpy as np

from solver import Analysis
from solver.predicates import first_entry, strictly_inside

__all__ = ["caged_walks", "uniform_paths"]


def _free(analysis: Analysis, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Per row: do both fingers move from A (m, 2, 2) to B without entering the object?"""
    ok = np.ones(len(A), dtype=bool)
    for f in range(2):
        d = B[:, f] - A[:, f]
        length = np.hypot(d[:, 0], d[:, 1])
        mv = np.flatnonzero(length > 0)
        if len(mv):
            e, _ = first_entry(analysis.grid, A[mv, f], d[mv], tmax=length[mv])
            ok[mv[e >= 0]] = False
    return ok


def caged_walks(
    analysis: Analysis,
    problem: str,
    n_paths: int,
    n_waypoints: int,
    seed: int = 0,
    *,
    step: float = 0.01,
    spread: float = 0.02,
    tries: int = 12,
) -> np.ndarray:
    """(n_paths, n_waypoints, 2, 2) collision-free random walks from next to random cages' grasps."""
    rng = np.random.default_rng(seed)
    cages = analysis.maximal_cages if problem == "squeeze" else analysis.minimal_cages
    if len(cages) == 0:
        return uniform_paths(analysis, n_paths, n_waypoints, seed)
    pick = rng.integers(len(cages), size=n_paths)
    G = np.stack([cages.grasp_u[pick], cages.grasp_v[pick]], axis=1)
    d = G[:, 0] - G[:, 1]
    # move the fingers apart (squeeze) or together (stretch) by at most a quarter of the cage's margin
    sep, crit = cages.separation[pick], cages.critical[pick]
    s = np.minimum(spread, np.abs(crit - sep) / (8 * np.maximum(sep, 1e-300)))
    s = s if problem == "squeeze" else -s
    W = np.empty((n_paths, n_waypoints, 2, 2))
    for _ in range(tries):  # a start strictly inside the object: move it back towards the grasp
        W[:, 0, 0] = G[:, 0] + s[:, None] * d
        W[:, 0, 1] = G[:, 1] - s[:, None] * d
        bad = strictly_inside(analysis.grid, W[:, 0, 0]) | strictly_inside(analysis.grid, W[:, 0, 1])
        if not bad.any():
            break
        s[bad] *= 0.5
    W[bad, 0] = G[bad]
    size = step * analysis.object.scale
    for k in range(1, n_waypoints):
        cur = W[:, k - 1]
        move = rng.normal(0.0, size, (n_paths, 2, 2))
        nxt = cur.copy()
        todo = np.arange(n_paths)
        for _ in range(tries):
            cand = cur[todo] + move[todo]
            ok = _free(analysis, cur[todo], cand)
            nxt[todo[ok]] = cand[ok]
            todo = todo[~ok]
            if len(todo) == 0:
                break
            move[todo] *= 0.5
        W[:, k] = nxt
    return W


def uniform_paths(analysis: Analysis, n_paths: int, n_waypoints: int, seed: int = 0) -> np.ndarray:
    """(n_paths, n_waypoints, 2, 2) waypoints uniform in the object's bounding box grown by 30 %."""
    rng = np.random.default_rng(seed)
    lo = analysis.object.vertices.min(axis=0)
    hi = analysis.object.vertices.max(axis=0)
    pad = 0.3 * (hi - lo)
    return rng.uniform(lo - pad, hi + pad, (n_paths, n_waypoints, 2, 2))
