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

Stretch (minimal cages), with the explicit motions the stretch graph is made of (Ch. VI, docs/stretch.md). A
configuration is stretched to its vertex pair as in the query (both fingers out along their line, then the two
slides), which only raises the separation; every pair climbs its ascent chain (a slide along a receding edge,
or a flight then a slide: the build's successors) to the root of its node, raising it further; two nodes of the
cage are joined by an adjacent transition (one finger at v_i, the other sliding along an edge e; least
separation dist(v_i, e)), reached from a root by descending the chain of its first pair and left by climbing
the chain of its second. So the largest-margin plan is a widest (max–min) path over the cage's nodes, with the
fingers' roles tracked (a state is a node and which root vertex u is at); its margin is
min(w_start, w_goal, the costs on the way) − d⁻.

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
from .errors import CagingError, InvalidArgumentError, InvalidConfigurationError, UnsupportedError
from .geometry import check_coordinates
from .paths import PathCheckResult, check_paths
from .predicates import closest_point_on_segment, first_entry, first_entry_kernel, point_segment_distance
from .stretch import _dist, _fly, _pidx, _receding, stretch_piece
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
    if check_coordinates(a[None]) >= 0:
        raise InvalidConfigurationError(f"{name}: a finger coordinate is beyond the input range: overflow")
    return a


def plan_path(analysis: Any, start: Any, goal: Any, problem: str = "squeeze") -> PathPlan:
    """See :meth:`solver.Analysis.plan_path`."""
    if problem not in ("squeeze", "stretch"):
        raise InvalidArgumentError(f"problem must be 'squeeze' or 'stretch', got {problem!r}")
    s = _placement(start, "start")
    g = _placement(goal, "goal")
    model = analysis.squeeze if problem == "squeeze" else analysis.stretch
    if model is None:
        flag = "maximal" if problem == "squeeze" else "minimal"
        raise InvalidArgumentError(f"the {problem} problem was not analysed ({flag}=False)")
    q = analysis.query(np.stack([s, g]))
    if q.trapped.any():
        raise UnsupportedError(
            f"the {'start' if q.trapped[0] else 'goal'} has a finger in a hole of the object: it is trapped there "
            "(no collision-free motion leaves the hole), and motions inside holes are not planned"
        )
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
        W, margin, reason = _plan_stretch(analysis, cs, s, g)
    else:
        cx = analysis.squeeze if analysis.method == "convex" else _convex_model(analysis)
        W, margin, reason = _plan_squeeze(cx, analysis.object.tol, s, g)
    if W is None:
        return fail(reason)
    res = check_paths(analysis, [W])
    v = res.squeeze if problem == "squeeze" else res.stretch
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
    return _waypoint_array(W), delta - best[goal][0], None


def _waypoint_array(W: list[np.ndarray]) -> np.ndarray:
    """(K, 2, 2) waypoints without consecutive repeats (at least two: a path that stays put)."""
    out = [W[0]]
    for w in W[1:]:
        if not np.array_equal(w, out[-1]):
            out.append(w)
    if len(out) == 1:
        out.append(out[0])
    return np.array(out)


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


# ============================================================================================ stretch
@nb.njit(cache=True)
def _succ_step(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, i, j):
    """The build's upward step out of the pair {i, j}, i < j (:func:`solver.stretch._successors`), as a motion:
    (moving vertex, its end vertex (-1: a local maximum; n: v₀), and the entry point of a flight or NaN).
    A slide moves one finger along a receding edge; a flight moves it straight away from the other finger to
    the first entry, then along the entered edge away from the other's foot."""
    c = _receding(V, nxt, prv, j, V[i, 0], V[i, 1])
    if c >= 0:
        return j, c, math.nan, math.nan
    c = _receding(V, nxt, prv, i, V[j, 0], V[j, 1])
    if c >= 0:
        return i, c, math.nan, math.nan
    for a, b in ((i, j), (j, i)):
        c, _ = _fly(V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, a, b)
        if c >= 0:
            dx, dy = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1]
            ln = math.hypot(dx, dy)
            dx, dy = dx / ln, dy / ln
            e, t = first_entry_kernel(
                V, nxt, prv, lo, h, nx, ny, cell_start, cell_edges, tol, V[b, 0], V[b, 1], dx, dy, -tol, math.inf, b
            )
            if e < 0:
                return b, c, math.nan, math.nan
            return b, c, V[b, 0] + t * dx, V[b, 1] + t * dy
    return -1, -1, math.nan, math.nan


@nb.njit(cache=True)
def _cage_transitions(V, nxt, node_of, node_cage, cage, thr):
    """The adjacent transitions (VI.4(i)) between two nodes of one minimal cage whose cost exceeds ``thr``:
    rows (i, a, b, node of {i, a}, node of {i, b}, cost) — the finger at v_i stays, the other slides a → b."""
    n = V.shape[0]
    rows = []
    for i in range(n):
        for a in range(n):
            b = nxt[a]
            if a == i or b == i:
                continue
            na, nb_ = node_of[_pidx(i, a, n)], node_of[_pidx(i, b, n)]
            if na == nb_ or node_cage[na] != cage or node_cage[nb_] != cage:
                continue
            _, _, sc = closest_point_on_segment(V[i, 0], V[i, 1], V[a, 0], V[a, 1], V[b, 0], V[b, 1])
            if sc <= 0.0:
                cost = _dist(V, i, a)
            elif sc >= 1.0:
                cost = _dist(V, i, b)
            else:
                cost = point_segment_distance(V[i, 0], V[i, 1], V[a, 0], V[a, 1], V[b, 0], V[b, 1])
            if cost > thr:
                rows.append((i, a, b, np.int64(na), np.int64(nb_), cost))
    return rows


class _Chains:
    """Ascent chains of vertex pairs (memoised): from a pair up to its node's root, step by step."""

    def __init__(self, analysis: Any) -> None:
        g = analysis.grid
        self.args = (g.vertices, g.nxt, g.prv, g.origin, g.h, g.nx, g.ny, g.cell_start, g.cell_edges, g.tol)
        self.V = g.vertices
        self.n = len(g.vertices)
        self.memo: dict[tuple[int, int], tuple[int, int, float, float]] = {}

    def step(self, i: int, j: int) -> tuple[int, int, float, float]:
        key = (min(i, j), max(i, j))
        if key not in self.memo:
            m, c, x, y = _succ_step(*self.args, key[0], key[1])
            self.memo[key] = (int(m), int(c), float(x), float(y))
        return self.memo[key]

    def up(self, pu: int, pv: int) -> list[tuple[int, int, tuple[float, float] | None]]:
        """The ordered states (vertex of u, vertex of v, flight entry point before it or None) from (pu, pv) to
        the root, the first being (pu, pv) itself."""
        out: list[tuple[int, int, tuple[float, float] | None]] = [(pu, pv, None)]
        for _ in range(4 * self.n * self.n + 4):
            m, c, x, y = self.step(pu, pv)
            if m < 0 or c >= self.n or c < 0:
                return out
            via = None if math.isnan(x) else (x, y)
            pu, pv = (c, pv) if m == pu else (pu, c)
            out.append((pu, pv, via))
        raise CagingError("an ascent chain of the stretch graph does not end")

    def waypoints(self, chain: list[tuple[int, int, tuple[float, float] | None]]) -> list[np.ndarray]:
        """Configurations along a chain (flights through their entry point)."""
        V = self.V
        W: list[np.ndarray] = []
        prev: tuple[int, int] | None = None
        for pu, pv, via in chain:
            if via is not None and prev is not None:
                mu = pu != prev[0]
                W.append(np.array([via, V[prev[1]]]) if mu else np.array([V[prev[0]], via]))
            W.append(np.array([V[pu], V[pv]]))
            prev = (pu, pv)
        return W


def _stretch_motion(analysis: Any, c: np.ndarray) -> tuple[list[np.ndarray], int, int]:
    """The query's stretch of a configuration (VI.3) as waypoints: both fingers out along their line to x, y;
    u along e_u to v_p; v along e_w to v_q. Returns (waypoints after c, p, q)."""
    st = analysis.stretch
    grid = analysis.grid
    d, cage, eu, ew, p, q = stretch_piece(*st.kernel_args(grid), c[0, 0], c[0, 1], c[1, 0], c[1, 1])
    D = c[0] - c[1]
    w = float(np.hypot(*D))
    _, tu = first_entry(grid, c[0][None], D[None])
    _, tw = first_entry(grid, c[1][None], -D[None])
    x = c[0] + float(tu[0]) * D / w
    y = c[1] - float(tw[0]) * D / w
    V = grid.vertices
    return [np.array([x, y]), np.array([V[p], y]), np.array([V[p], V[q]])], int(p), int(q)


def _plan_stretch(analysis: Any, cage: int, s: np.ndarray, g: np.ndarray):
    """Widest (max–min) path over the nodes of a minimal cage, fingers tracked (Ch. VI's explicit motions):
    the start is stretched to its vertex pair and climbs its ascent chain to its node's root; between nodes,
    an adjacent transition (one finger at v_i, the other sliding along an edge) reached by descending a chain
    from the root and left by climbing one; at the goal the same in reverse. Returns (waypoints, margin,
    reason)."""
    st = analysis.stretch
    V = analysis.grid.vertices
    n = len(V)
    tol = analysis.object.tol
    delta = float(st.cages.critical[cage])
    chains = _Chains(analysis)
    Ws, ps, qs = _stretch_motion(analysis, s)
    Wg, pg, qg = _stretch_motion(analysis, g)
    up_s, up_g = chains.up(ps, qs), chains.up(pg, qg)
    root_s, root_g = up_s[-1][:2], up_g[-1][:2]
    node_s = int(st.node_of[_pair(root_s[0], root_s[1], n)])
    node_g = int(st.node_of[_pair(root_g[0], root_g[1], n)])
    # the orientation of a node's root: which vertex u is at
    rows = _cage_transitions(V, analysis.grid.nxt, st.node_of, st.node_cage, cage, delta + tol)
    adj: dict[int, list[tuple[int, int, int, int, float]]] = {}
    for i, a, b, na, nb_, cost in rows:
        adj.setdefault(int(na), []).append((int(i), int(a), int(b), int(nb_), float(cost)))
        adj.setdefault(int(nb_), []).append((int(i), int(b), int(a), int(na), float(cost)))
    ws = float(np.hypot(*(s[0] - s[1])))
    wg = float(np.hypot(*(g[0] - g[1])))
    top = min(ws, wg)
    # states: (node, vertex of u at the node's root); keys: (-bottleneck, transitions)
    start = (node_s, root_s[0])
    best: dict[tuple[int, int], tuple[float, int]] = {start: (-top, 0)}
    prev: dict[tuple[int, int], tuple[tuple[int, int], tuple[int, int, int, int]]] = {}
    heap = [(-top, 0, start)]
    target = (node_g, root_g[0])
    while heap:
        key0, hops, state = heapq.heappop(heap)
        if best.get(state) != (key0, hops):
            continue
        if state == target:
            break
        node, ru = state
        for i, a, b, nb_, cost in adj.get(node, []):
            up_a = chains.up(i, a)  # u at i, v at a: is u then at the root vertex ru?
            u_at_i = up_a[-1][0] == ru
            up_b = chains.up(i, b) if u_at_i else chains.up(b, i)
            nxt_state = (nb_, up_b[-1][0])
            k = (max(key0, -cost), hops + 1)
            old = best.get(nxt_state)
            if old is None or k < old:
                best[nxt_state] = k
                prev[nxt_state] = (state, (i, a, b, int(u_at_i)))
                heapq.heappush(heap, (k[0], k[1], nxt_state))
    if target not in best:
        if (node_g, root_g[1]) in best:
            return None, math.nan, "fingers exchanged"
        return None, math.nan, "no caged path within the tolerance"
    moves = []
    state = target
    while state != start:
        state, move = prev[state]
        moves.append(move)
    W: list[np.ndarray] = [s, *Ws, *chains.waypoints(up_s)[1:]]
    for i, a, b, ui in reversed(moves):
        down = chains.up(i, a) if ui else chains.up(a, i)
        W += chains.waypoints(down)[::-1][1:]  # from the root down to the transition's first pair
        climb = chains.up(i, b) if ui else chains.up(b, i)
        W += chains.waypoints(climb)  # the slide a → b, then up to the next root
    W += chains.waypoints(up_g)[::-1][1:]
    W += [*Wg[::-1][1:], g]
    return _waypoint_array(W), -best[target][0] - delta, None


def _pair(p: int, q: int, n: int) -> int:
    lo, hi = min(p, q), max(p, q)
    return lo * (n + 1) - (lo * (lo - 1)) // 2 + (hi - lo)
