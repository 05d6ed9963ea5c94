"""Caged paths between two placements: plan a motion that keeps the object caged, with the largest margin.

Squeeze (maximal cages), on the convex partition (thesis Ch. VII; the "why the pieces work" note, point 5).
All pieces of a cage share its d⁺ = δ. A straight move of both fingers inside one closed piece R_A × R_B stays
in it (the cells are convex) and its separation never exceeds the larger of its ends (w is convex along a
linear motion). A transition (A, C) → (B, C) across the shared boundary s of A and B can be made at the
closest pair (x ∈ s, y ∈ C), at exactly the transition's cost |x − y|, and every motion between the two pieces
crosses s at a separation at least that. So the largest-margin plan is a bottleneck (min–max) path over the
cage's pieces — ordered pairs (cell of u, cell of v), the fingers keep their identities — from the start's
piece to the goal's, with waypoints at the transitions' closest pairs; its margin is
δ − max(w_start, w_goal, the costs on the way). Among equally good paths the one with the fewest transitions
is taken. The pieces and transitions of the cage are recomputed on demand from the partition (cell adjacency,
the cage of each piece, the distance kernels of :mod:`solver.convex`). With the edge-pair method a convex
partition is built once for planning (the methods agree); the plan is then checked with the analysis's own
method.

Stretch (minimal cages) planning is not implemented: :func:`plan_path` answers ``"stretch planning is not
implemented"`` for caged, collision-free placements in one minimal cage (see the report of issue 10).

Every plan is checked by :func:`solver.paths.check_paths` before it is returned: it must be collision-free and
caged throughout in the start's cage.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .convex import ConvexSqueeze, _element_distance, _project_on_element
from .errors import InvalidConfigurationError
from .paths import PathCheckResult, check_paths
from .triangulate import RAY

__all__ = ["PathPlan", "plan_path", "PLAN_REASONS"]

#: why a plan may not be found (``PathPlan.reason``)
PLAN_REASONS = (
    "start in collision",
    "goal in collision",
    "start not caged",
    "goal not caged",
    "different cages",
    "fingers exchanged",
    "no caged path within the tolerance",
    "stretch planning is not implemented",
)


@dataclass(frozen=True, eq=False)
class PathPlan:
    """A planned motion from ``start`` to ``goal`` (or why there is none).

    ``found``: a path was found and passed the exact check. ``waypoints`` (K, 2, 2) runs from the start to the
    goal (empty when not found); ``margin`` is the least d⁺ − w along it (what the plan guarantees), ``cage_id``
    the start's cage and ``goal_cage_id`` the goal's (-1: none). ``check`` is the check of the returned path.
    """

    found: bool
    problem: str
    reason: str | None
    cage_id: int
    goal_cage_id: int
    waypoints: np.ndarray
    margin: float
    check: PathCheckResult | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON: ``{"found", "problem", "reason", "cage_id", "goal_cage_id", "waypoints", "margin"}``."""
        return {
            "found": self.found,
            "problem": self.problem,
            "reason": self.reason,
            "cage_id": self.cage_id if self.cage_id >= 0 else None,
            "goal_cage_id": self.goal_cage_id if self.goal_cage_id >= 0 else None,
            "waypoints": self.waypoints.tolist(),
            "margin": None if math.isnan(self.margin) else self.margin,
        }


def _placement(x: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidConfigurationError(f"{name} must be numbers [[ux, uy], [vx, vy]]") from None
    if a.shape != (2, 2):
        raise InvalidConfigurationError(f"{name} must have shape (2, 2) as [[ux, uy], [vx, vy]], got {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidConfigurationError(f"{name} coordinates must be finite (no NaN or inf)")
    return a


def plan_path(analysis: Any, start: Any, goal: Any, problem: str = "squeeze") -> PathPlan:
    """See :meth:`solver.Analysis.plan_path`."""
    if problem not in ("squeeze", "stretch"):
        raise ValueError(f"problem must be 'squeeze' or 'stretch', got {problem!r}")
    s = _placement(start, "start")
    g = _placement(goal, "goal")
    model = analysis.squeeze if problem == "squeeze" else analysis.stretch
    if model is None:
        raise ValueError(f"the {problem} problem was not analysed ({'maximal' if problem == 'squeeze' else 'minimal'}"
                         "=False)")  # fmt: skip
    q = analysis.query(np.stack([s, g]))
    ids = q.maximal_cage_id if problem == "squeeze" else q.minimal_cage_id
    cs, cg = int(ids[0]), int(ids[1])

    def fail(reason: str) -> PathPlan:
        return PathPlan(False, problem, reason, cs, cg, np.zeros((0, 2, 2)), math.nan)

    if q.in_collision[0]:
        return fail("start in collision")
    if q.in_collision[1]:
        return fail("goal in collision")
    if cs < 0:
        return fail("start not caged")
    if cg < 0:
        return fail("goal not caged")
    if cs != cg:
        return fail("different cages")
    if problem == "stretch":
        return fail("stretch planning is not implemented")
    cx = analysis.squeeze if analysis.method == "convex" else _convex_model(analysis)
    W, margin, reason = _plan_squeeze(cx, analysis.object.tol, s, g)
    if W is None:
        return fail(reason)
    res = check_paths(analysis, [W])
    v = res.squeeze
    assert v is not None
    if not (res.collision_free[0] and v.caged_throughout[0] and v.cage_id[0] == cs):
        return PathPlan(False, problem, "no caged path within the tolerance", cs, cg, np.zeros((0, 2, 2)), math.nan,
                        res)  # fmt: skip
    return PathPlan(True, problem, None, cs, cg, W, float(v.min_margin[0]), res)


def _convex_model(analysis: Any) -> ConvexSqueeze:
    """A convex partition for planning when the analysis used the edge-pair method (built once)."""
    cx = getattr(analysis, "_plan_convex", None)
    if cx is None:
        cx = ConvexSqueeze.build(analysis.object, analysis.grid)
        analysis._plan_convex = cx
    return cx  # type: ignore[no-any-return]


# ============================================================================================ squeeze
def _piece(i: int, j: int, r: int) -> int:
    """Index of the unordered cell pair {i, j} among r(r+1)/2 pieces (as in :mod:`solver.convex`)."""
    i, j = min(i, j), max(i, j)
    return i * r - (i * (i - 1)) // 2 + (j - i)


def _adjacency(cx: ConvexSqueeze) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cell, its shared boundaries (CSR): (start, boundary index, the cell across)."""
    tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None = getattr(cx, "_plan_adjacency", None)
    if tables is not None:
        return tables
    bc = cx.part.boundary_cells
    r = cx.n_cells
    cell = np.concatenate([bc[:, 0], bc[:, 1]])
    other = np.concatenate([bc[:, 1], bc[:, 0]])
    bnd = np.concatenate([np.arange(len(bc)), np.arange(len(bc))])
    order = np.argsort(cell, kind="stable")
    start = np.zeros(r + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=r), out=start[1:])
    tables = (start, bnd[order].astype(np.int64), other[order].astype(np.int64))
    cx._plan_adjacency = tables  # type: ignore[attr-defined]
    return tables


def _plan_squeeze(cx: ConvexSqueeze, tol: float, s: np.ndarray, g: np.ndarray):
    """Bottleneck path over the ordered pieces of the start's cage. Returns (waypoints, margin, reason)."""
    r = cx.n_cells
    cells = cx.locate(np.concatenate([s, g]))
    A0, B0, A1, B1 = (int(c) for c in cells)
    cage = int(cx.cage_of[_piece(A0, B0, r)])
    if cage < 0 or int(cx.cage_of[_piece(A1, B1, r)]) != cage:
        return None, math.nan, "no caged path within the tolerance"
    delta = float(cx.delta[_piece(A0, B0, r)])
    start, bnd, other = _adjacency(cx)
    part = cx.part
    ws, wg = float(np.hypot(*(s[0] - s[1]))), float(np.hypot(*(g[0] - g[1])))
    base = max(ws, wg)
    # Dijkstra on (bottleneck, transitions); states are ordered pairs (cell of u, cell of v)
    best: dict[tuple[int, int], tuple[float, int]] = {(A0, B0): (base, 0)}
    prev: dict[tuple[int, int], tuple[tuple[int, int], int, int]] = {}
    heap = [(base, 0, A0, B0)]
    goal = (A1, B1)
    while heap:
        b, hops, a, c = heapq.heappop(heap)
        if best.get((a, c)) != (b, hops):
            continue
        if (a, c) == goal:
            break
        for finger, here, there in ((0, a, c), (1, c, a)):
            for m in range(start[here], start[here + 1]):
                nb_ = int(other[m])
                piece = _piece(nb_, there, r)
                if int(cx.cage_of[piece]) != cage:
                    continue
                cost = _boundary_cell_distance(part.boundaries[bnd[m]], part.elements, part.cell_start, there)
                if not cost < delta:
                    continue
                key = (max(b, cost), hops + 1)
                state = (nb_, c) if finger == 0 else (a, nb_)
                old = best.get(state)
                if old is None or key < old:
                    best[state] = key
                    prev[state] = ((a, c), finger, int(bnd[m]))
                    heapq.heappush(heap, (key[0], key[1], state[0], state[1]))
    if goal not in best:
        if (B1, A1) in best or _reachable(cx, cage, r, start, other, (A0, B0), (B1, A1)):
            return None, math.nan, "fingers exchanged"
        return None, math.nan, "no caged path within the tolerance"
    # waypoints: start, the closest pair of every transition on the way, goal
    steps = []
    state = goal
    while state != (A0, B0):
        p, finger, m = prev[state]
        steps.append((finger, m, state[1] if finger == 0 else state[0]))
        state = p
    W = [s]
    for finger, m, there in reversed(steps):
        x, y = _boundary_cell_closest(part.boundaries[m], part.elements, part.cell_start, there)
        W.append(np.array([x, y]) if finger == 0 else np.array([y, x]))
    W.append(g)
    out = [W[0]]
    for w in W[1:]:
        if not np.array_equal(w, out[-1]):
            out.append(w)
    if len(out) == 1:
        out.append(out[0])
    return np.array(out), delta - best[goal][0], None


def _reachable(cx, cage, r, start, other, s0, target) -> bool:
    """Ordered pieces of the cage reachable from s0 through any transition of the cage (whatever its cost)."""
    seen = {s0}
    stack = [s0]
    while stack:
        a, c = stack.pop()
        if (a, c) == target:
            return True
        for finger, here, there in ((0, a, c), (1, c, a)):
            for m in range(start[here], start[here + 1]):
                nb_ = int(other[m])
                if int(cx.cage_of[_piece(nb_, there, r)]) != cage:
                    continue
                st = (nb_, c) if finger == 0 else (a, nb_)
                if st not in seen:
                    seen.add(st)
                    stack.append(st)
    return False


@nb.njit(cache=True)
def _boundary_cell_distance(s, elements, cell_start, c):
    """dist(s, C): the least distance from boundary element s to cell c (the transition's cost)."""
    d = math.inf
    for m in range(cell_start[c], cell_start[c + 1]):
        d = min(d, _element_distance(s, elements[m]))
    return d


@nb.njit(cache=True)
def _closest_between(e, f):
    """Closest points (x on e, y on f) of two boundary elements (segments or rays) and their distance."""
    # proper crossing: the intersection point
    ex, ey = (e[2], e[3]) if e[4] == RAY else (e[2] - e[0], e[3] - e[1])
    fx, fy = (f[2], f[3]) if f[4] == RAY else (f[2] - f[0], f[3] - f[1])
    den = ex * fy - ey * fx
    if den != 0.0:
        t = ((f[0] - e[0]) * fy - (f[1] - e[1]) * fx) / den
        u = ((f[0] - e[0]) * ey - (f[1] - e[1]) * ex) / den
        if t > 0.0 and u > 0.0 and (e[4] == RAY or t < 1.0) and (f[4] == RAY or u < 1.0):
            x, y = e[0] + t * ex, e[1] + t * ey
            return x, y, x, y, 0.0
    best = math.inf
    bx = by = cx = cy = 0.0
    for side in range(2):
        g, o = (e, f) if side == 0 else (f, e)
        for end in range(2):
            if end == 1 and g[4] == RAY:
                continue
            px, py = g[2 * end], g[2 * end + 1]
            qx, qy = _project_on_element(px, py, o)
            d = math.hypot(px - qx, py - qy)
            if d < best:
                best = d
                if side == 0:
                    bx, by, cx, cy = px, py, qx, qy
                else:
                    bx, by, cx, cy = qx, qy, px, py
    return bx, by, cx, cy, best


@nb.njit(cache=True)
def _boundary_cell_closest(s, elements, cell_start, c):
    best = math.inf
    bx = by = cx = cy = 0.0
    for m in range(cell_start[c], cell_start[c + 1]):
        x0, y0, x1, y1, d = _closest_between(s, elements[m])
        if d < best:
            best, bx, by, cx, cy = d, x0, y0, x1, y1
    return (bx, by), (cx, cy)
