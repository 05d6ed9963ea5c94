"""Exact checks of finger motions: does a path of waypoints keep the object caged the whole way?

A path is a list of waypoints (u_k, v_k); between consecutive waypoints both fingers move linearly with the
same parameter t ∈ [0, 1] (segment k runs from waypoint k to waypoint k + 1). For every path this module
answers, without sampling:

* ``collision_free``: neither finger's motion goes into the object's interior (touching its boundary is
  allowed): first-entry ray shooting along each finger's segment and the strictly-inside test at the start
  (:mod:`solver.predicates`).
* holes: the collision test is the object's with its holes. A finger in a hole stays in it along any
  collision-free motion (the hole is surrounded by material), so a path starting with a finger in a hole is
  trapped: caged throughout up to its first collision, with no cage (id -1) and no margin (NaN). A path
  starting with both fingers outside never reaches a hole: it is checked on the filled object.
* for each analysed problem, whether the path stays in one cage all the way (squeeze: w(t) < d⁺(t); stretch:
  w(t) > d⁻(t)), the cage, the first violation (segment, t, u, v, reason) and the least margin d⁺ − w
  (or w − d⁻) with where it occurs.

The method (the "why the pieces work" note). Along a segment the piece a configuration belongs to changes only
at finitely many events; between two events the piece is fixed, so is its critical value δ, and the
configuration is caged exactly while w(t) < δ (squeeze) or w(t) > δ⁻ + tol (stretch), with
w(t)² = |u(t) − v(t)|² a quadratic in t: the first t where w reaches δ is a root, the least squeeze margin on
an interval is at one of its ends (w is convex), the least stretch margin at the clamped vertex of the
parabola. A violation is therefore either w reaching δ inside a piece, or a piece of another cage (or of none)
after an event — the latter only at a margin within the tolerance: crossing from a piece of a cage into
another while w < δ − tol keeps you in the same cage (the transition's cost is at most w, so both pieces have
the same δ and were merged).

The events, per model:

* **Convex cells** (Ch. VII): u(t) or v(t) crosses the boundary of its cell. Each finger walks its cells along
  its segment: the chord of the segment in a convex cell is an intersection of half-planes, decided by
  :func:`solver.predicates.orient2d` (exact sign) with the parameters computed in floating point; the next
  cell is the neighbour across the exit boundary, verified by its own chord, and point location at a probe
  where that fails (a finger passing exactly through a cell corner). Object edges are left out of the chords
  (a finger within the tolerance inside the object stays with its cell).
* **Edge pairs** (Ch. IV–V, V.5): the squeezed pair (e_i, e_j) changes only where the segment u(t)v(t) sweeps
  over a vertex z inside one of its visible parts [u, x] or [y, v] (which includes x or y passing an end of
  its edge): the roots of orient(u(t), v(t), z) = 0, a quadratic in t.
* **Vertex pairs** (Ch. VI, VI.3): the stretch (e_u, e_w, p, q) changes only where an outward ray's visible
  part [x, u] or [v, y] sweeps over a vertex (the same quadratic), where the first slide's direction flips
  ((u − v)·e_u = 0, linear in t), or where y passes the foot of v_p on e_w (the line through the foot: the
  same quadratic with the foot for z).

For the two ray-shooting models the events depend on the state, so each segment is swept by probing: the state
S at a probe t_p (two ray shots, exactly as :meth:`Analysis.query`) is valid on the open interval around t_p
bounded by the nearest of S's events (its event set contains every change of S, in both directions of time);
the probe moves towards t_a until no event of S lies between. Events closer than the tie threshold τ (a finger
displacement of the object's tolerance) count as simultaneous; a state that lasts less than τ is not looked
for (an uncaged state found right after t_a is a violation at t_a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .convex import ConvexSqueeze, _locate_one
from .errors import CagingError, InvalidConfigurationError
from .geometry import COORDINATE_LIMIT, check_coordinates
from .predicates import EdgeGrid, first_entry, orient2d, strictly_inside
from .squeeze import squeeze_piece
from .stretch import stretch_piece

__all__ = ["PathVerdicts", "PathCheckResult", "check_paths", "as_paths", "REASONS", "MAX_STEPS_PER_SEGMENT"]

#: violation reason codes (``PathVerdicts.violation_reason``); -1 is no violation
COLLISION, REACHED, NOT_CAGED = 0, 1, 2
REASONS = {
    "squeeze": ("collision", "separation reached d_plus", "not caged"),
    "stretch": ("collision", "separation reached d_minus", "not caged"),
}
#: safety limit on the events of one segment (a segment never has more than a few per vertex)
MAX_STEPS_PER_SEGMENT = 1_000_000

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)


# ============================================================================================ results
@dataclass(frozen=True, eq=False)
class PathVerdicts:
    """One problem's answers for P paths, one array entry per path (columns; :meth:`to_records` for JSON).

    ``cage_id`` is the cage the path starts in and stays in up to its first violation (the whole path when
    ``caged_throughout``), -1 when the start is not caged. ``violation_*`` describe the first violation
    (``violation_segment`` -1 and NaN elsewhere when there is none; ``violation_reason`` indexes
    :attr:`reasons`). ``min_margin`` is the least d⁺ − w (squeeze) or w − d⁻ (stretch) along the path up to its
    first violation — 0 at a violation other than a collision, where the configuration is not caged — and
    ``min_margin_*`` say where; NaN when the path starts in collision.
    """

    problem: str
    caged_throughout: np.ndarray  # (P,) bool
    cage_id: np.ndarray  # (P,) int64
    violation_segment: np.ndarray  # (P,) int64
    violation_t: np.ndarray  # (P,) float64
    violation_u: np.ndarray  # (P, 2)
    violation_v: np.ndarray  # (P, 2)
    violation_reason: np.ndarray  # (P,) int8
    min_margin: np.ndarray  # (P,) float64
    min_margin_segment: np.ndarray  # (P,) int64
    min_margin_t: np.ndarray  # (P,) float64
    min_margin_u: np.ndarray  # (P, 2)
    min_margin_v: np.ndarray  # (P, 2)

    @property
    def reasons(self) -> tuple[str, str, str]:
        return REASONS[self.problem]

    @property
    def cage_key(self) -> str:
        return "maximal_cage_id" if self.problem == "squeeze" else "minimal_cage_id"

    def __len__(self) -> int:
        return int(self.caged_throughout.shape[0])

    def reason_names(self) -> np.ndarray:
        """The violation reasons as strings (None where there is no violation)."""
        names = np.array([*self.reasons, None], dtype=object)
        return names[np.where(self.violation_reason < 0, 3, self.violation_reason)]

    def columns(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Flat numpy columns (2-D points as ``_x``/``_y``), named after the JSON fields."""
        out: dict[str, np.ndarray] = {
            f"{prefix}caged_throughout": self.caged_throughout,
            f"{prefix}{self.cage_key}": self.cage_id,
            f"{prefix}first_violation_segment": self.violation_segment,
            f"{prefix}first_violation_t": self.violation_t,
            f"{prefix}first_violation_reason": self.violation_reason,
            f"{prefix}min_margin": self.min_margin,
            f"{prefix}min_margin_segment": self.min_margin_segment,
            f"{prefix}min_margin_t": self.min_margin_t,
        }
        for name, pts in (
            ("first_violation_u", self.violation_u), ("first_violation_v", self.violation_v),
            ("min_margin_u", self.min_margin_u), ("min_margin_v", self.min_margin_v),
        ):  # fmt: skip
            out[f"{prefix}{name}_x"] = pts[:, 0]
            out[f"{prefix}{name}_y"] = pts[:, 1]
        return out

    def to_records(self) -> list[dict[str, Any]]:
        """JSON-ready rows: ``{"caged_throughout", "maximal_cage_id" | "minimal_cage_id", "first_violation":
        {"segment", "t", "u", "v", "reason"} | None, "min_margin", "min_margin_at": {"segment", "t", "u", "v"} |
        None}``; NaN becomes None, cage id -1 becomes None."""
        caged = self.caged_throughout.tolist()
        cage = self.cage_id.tolist()
        vs, vt, vu, vv = (x.tolist() for x in (self.violation_segment, self.violation_t, self.violation_u,
                                               self.violation_v))  # fmt: skip
        reason = self.reason_names().tolist()
        mm, ms, mt, mu, mv = (x.tolist() for x in (self.min_margin, self.min_margin_segment, self.min_margin_t,
                                                   self.min_margin_u, self.min_margin_v))  # fmt: skip
        rows = []
        for k in range(len(caged)):
            viol = None
            if vs[k] >= 0:
                viol = {"segment": vs[k], "t": vt[k], "u": vu[k], "v": vv[k], "reason": reason[k]}
            at = None
            if ms[k] >= 0:
                at = {"segment": ms[k], "t": mt[k], "u": mu[k], "v": mv[k]}
            rows.append(
                {
                    "caged_throughout": caged[k],
                    self.cage_key: cage[k] if cage[k] >= 0 else None,
                    "first_violation": viol,
                    "min_margin": None if math.isnan(mm[k]) else mm[k],
                    "min_margin_at": at,
                }
            )
        return rows


@dataclass(frozen=True, eq=False)
class PathCheckResult:
    """The answers of :meth:`Analysis.check_paths` for P paths: ``collision_free`` (P,) and one
    :class:`PathVerdicts` per analysed problem (None for a problem that was not analysed)."""

    collision_free: np.ndarray
    squeeze: PathVerdicts | None
    stretch: PathVerdicts | None

    def __len__(self) -> int:
        return int(self.collision_free.shape[0])

    def columns(self) -> dict[str, np.ndarray]:
        """Every answer as a flat numpy column: ``collision_free``, ``squeeze_*``, ``stretch_*``."""
        out: dict[str, np.ndarray] = {"collision_free": self.collision_free}
        for name in ("squeeze", "stretch"):
            part = getattr(self, name)
            if part is not None:
                out.update(part.columns(f"{name}_"))
        return out

    def to_records(self) -> list[dict[str, Any]]:
        """JSON rows ``{"collision_free", "squeeze": {...} | None, "stretch": {...} | None}``."""
        free = self.collision_free.tolist()
        sq = self.squeeze.to_records() if self.squeeze is not None else [None] * len(free)
        st = self.stretch.to_records() if self.stretch is not None else [None] * len(free)
        return [{"collision_free": f, "squeeze": a, "stretch": b} for f, a, b in zip(free, sq, st, strict=True)]


# ============================================================================================== input
def as_paths(paths: Any, offsets: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate paths into one flat (S, 2, 2) float64 array of waypoints and path offsets (P + 1,).

    ``paths`` is a list of (K_i, 2, 2) array-likes (waypoints [[ux, uy], [vx, vy]]), a (P, K, 2, 2) array, or,
    with ``offsets``, one flat (S, 2, 2) array in which path i owns waypoints ``offsets[i]:offsets[i + 1]``.
    Every path needs at least one waypoint. Raises :class:`InvalidConfigurationError` naming the path and the
    waypoint.
    """
    if offsets is not None:
        W = _waypoints(paths, None)
        try:
            off = np.asarray(offsets)
        except (TypeError, ValueError):
            raise InvalidConfigurationError("offsets must be integers") from None
        if off.ndim != 1 or len(off) < 1 or not np.issubdtype(off.dtype, np.integer):
            raise InvalidConfigurationError(f"offsets must be a 1-D integer array, got shape {off.shape}")
        off = off.astype(np.int64)
        if off[0] != 0 or off[-1] != len(W):
            raise InvalidConfigurationError(f"offsets must run from 0 to the number of waypoints {len(W)}")
        bad = np.flatnonzero(np.diff(off) < 1)
        if len(bad):
            raise InvalidConfigurationError("a path needs at least one waypoint", path=int(bad[0]))
        _check_finite(W, off)
        return W, off
    if isinstance(paths, np.ndarray) and paths.ndim == 4:
        if paths.shape[2:] != (2, 2) or paths.shape[1] < 1:
            raise InvalidConfigurationError(f"paths must have shape (P, K, 2, 2) with K >= 1, got {paths.shape}")
        W = _waypoints(paths.reshape(-1, 2, 2), None)
        off = np.arange(paths.shape[0] + 1, dtype=np.int64) * paths.shape[1]
        _check_finite(W, off)
        return W, off
    try:
        items = list(paths)
    except TypeError:
        raise InvalidConfigurationError("paths must be a list of (K, 2, 2) waypoint arrays") from None
    parts = [_waypoints(p, i) for i, p in enumerate(items)]
    sizes = np.array([len(p) for p in parts], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    W = np.concatenate(parts) if parts else np.zeros((0, 2, 2))
    _check_finite(W, off)
    return np.ascontiguousarray(W), off


def _waypoints(p: Any, index: int | None) -> np.ndarray:
    try:
        A = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidConfigurationError("waypoints must be numbers", path=index) from None
    if A.ndim != 3 or A.shape[1:] != (2, 2) or (index is not None and len(A) < 1):
        raise InvalidConfigurationError(
            f"a path must have shape (K, 2, 2) as [[[ux, uy], [vx, vy]], ...] with K >= 1, got {A.shape}",
            path=index,
        )
    return np.ascontiguousarray(A)


def _check_finite(W: np.ndarray, off: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(W).all(axis=(1, 2)))
    if len(bad):
        path = int(np.searchsorted(off, bad[0], side="right") - 1)
        raise InvalidConfigurationError(
            "coordinates must be finite (no NaN or inf)", path=path, waypoint=int(bad[0] - off[path])
        )
    far = check_coordinates(W)
    if far >= 0:
        path = int(np.searchsorted(off, far, side="right") - 1)
        raise InvalidConfigurationError(
            f"a finger coordinate is beyond the input range (|coordinate| <= {COORDINATE_LIMIT:g}): overflow",
            path=path, waypoint=far - int(off[path]),
        )  # fmt: skip


# ============================================================================================ closed form
@_jit
def _sep(S, t):
    """w(t) for the segment S = (u0x, u0y, v0x, v0y, dux, duy, dvx, dvy) (u(t) = u0 + t du, v(t) = v0 + t dv)."""
    return math.hypot(S[0] + t * S[4] - (S[2] + t * S[6]), S[1] + t * S[5] - (S[3] + t * S[7]))


@_jit
def _quadratic(S):
    """w(t)² = A t² + 2 B t + C."""
    d0x, d0y = S[0] - S[2], S[1] - S[3]
    ddx, ddy = S[4] - S[6], S[5] - S[7]
    return ddx * ddx + ddy * ddy, d0x * ddx + d0y * ddy, d0x * d0x + d0y * d0y


@_jit
def _first_break(stretch, S, ta, tb, thr):
    """The first t in [ta, tb] where the configuration is no longer on the caged side of ``thr`` (squeeze:
    w ≥ thr; stretch: w ≤ thr), or -1. w is convex: for squeeze the larger root of w² = thr², for stretch the
    smaller one, if the least w (at the clamped vertex of the parabola) reaches thr."""
    wa = _sep(S, ta)
    A, B, C = _quadratic(S)
    if stretch:
        if not wa > thr:
            return ta
        if A == 0.0:
            return -1.0
        tm = min(max(-B / A, ta), tb)
        if _sep(S, tm) > thr and _sep(S, tb) > thr:
            return -1.0
        c = C - thr * thr
        sq = math.sqrt(max(B * B - A * c, 0.0))
        r = (-B - sq) / A if B >= 0.0 else c / (-B + sq)
        return min(max(r, ta), tb)
    if not wa < thr:
        return ta
    wb = _sep(S, tb)
    if A == 0.0:
        return -1.0 if wb < thr else tb
    c = C - thr * thr
    sq = math.sqrt(max(B * B - A * c, 0.0))
    r = (-B + sq) / A if B <= 0.0 else c / (-B - sq)
    if r <= tb:
        return max(r, ta)
    return -1.0 if wb < thr else tb


@_jit
def _least_margin(stretch, S, ta, tb, crit):
    """(least margin, where) on [ta, tb]: squeeze δ − w at the end with the larger w; stretch w − δ⁻ at the
    clamped vertex of the parabola."""
    if stretch:
        A, B, _ = _quadratic(S)
        tm = ta if A == 0.0 else min(max(-B / A, ta), tb)
        return _sep(S, tm) - crit, tm
    wa, wb = _sep(S, ta), _sep(S, tb)
    return (crit - wa, ta) if wa >= wb else (crit - wb, tb)


@_jit
def _tie(S, tol):
    """The tie threshold τ in t: events closer than a finger displacement of ``tol`` are simultaneous."""
    speed = max(math.hypot(S[4], S[5]), math.hypot(S[6], S[7]))
    return 0.25 if speed <= tol * 4.0 else tol / speed


@_jit
def _segment(W, k):
    """Segment k as (u0x, u0y, v0x, v0y, dux, duy, dvx, dvy, u1x, u1y, v1x, v1y)."""
    return (
        W[k, 0, 0], W[k, 0, 1], W[k, 1, 0], W[k, 1, 1],
        W[k + 1, 0, 0] - W[k, 0, 0], W[k + 1, 0, 1] - W[k, 0, 1],
        W[k + 1, 1, 0] - W[k, 1, 0], W[k + 1, 1, 1] - W[k, 1, 1],
        W[k + 1, 0, 0], W[k + 1, 0, 1], W[k + 1, 1, 0], W[k + 1, 1, 1],
    )  # fmt: skip


@_jit
def _segment_span(W, off, end_seg, end_t, tol, i, k):
    """Segment k of path i: (exists, S, t_end, τ, t_stop). The sweep runs to t_end (1, or the collision on the
    path's collision segment) and stops at t_stop = t_end − τ before a collision: events within τ of it are
    simultaneous with it, and the collision decides (also when it is at the waypoint itself)."""
    S = _segment(W, min(off[i] + k, W.shape[0] - 2))
    if k + off[i] + 1 >= off[i + 1]:
        return False, S, 0.0, 0.0, 0.0
    t_end = end_t[i] if (k == end_seg[i] and end_t[i] >= 0.0) else 1.0
    tau = _tie(S, tol)
    t_stop = t_end - tau if t_end < 1.0 else t_end
    return t_stop > 0.0, S, t_end, tau, t_stop


@_jit
def _interval(stretch, S, k, ta, tb, crit, cage, cur_cage, m_now, tolm, tol, out, i):
    """Process one interval [ta, tb] of segment k with a fixed piece (crit, cage) for path i.

    ``m_now`` is the margin at ta in the previous piece. Writes a violation into ``out`` and returns
    (violated, margin at tb). ``out`` columns: 0 seg, 1 t, 2 reason, 3 min margin, 4 its seg, 5 its t.
    """
    if cage != cur_cage:
        out[i, 0], out[i, 1] = k, ta
        out[i, 2] = REACHED if m_now <= tolm else NOT_CAGED
        out[i, 3], out[i, 4], out[i, 5] = 0.0, k, ta
        return True, 0.0
    thr = crit + tol if stretch else crit
    tv = _first_break(stretch, S, ta, tb, thr)
    if tv >= 0.0:
        out[i, 0], out[i, 1], out[i, 2] = k, tv, REACHED
        out[i, 3], out[i, 4], out[i, 5] = 0.0, k, tv
        return True, 0.0
    m, tm = _least_margin(stretch, S, ta, tb, crit)
    if m < out[i, 3]:
        out[i, 3], out[i, 4], out[i, 5] = m, k, tm
    wb = _sep(S, tb)
    return False, (wb - crit) if stretch else (crit - wb)


# ============================================================================================ convex cells
@_jit
def _chord(hp, hp_start, c, S, finger):
    """The parameter interval [t_in, t_out] of the finger's segment inside cell c (object edges left out) and
    the half-plane row it leaves through at t_out (-1 when it stays to t = 1). Sides are decided exactly."""
    px, py = S[2 * finger], S[2 * finger + 1]
    qx, qy = S[8 + 2 * finger], S[9 + 2 * finger]
    t_in, t_out, k_out = 0.0, 1.0, np.int64(-1)
    for k in range(hp_start[c], hp_start[c + 1]):
        ax, ay, bx, by = hp[k, 0], hp[k, 1], hp[k, 2], hp[k, 3]
        s0 = orient2d(ax, ay, bx, by, px, py)
        s1 = orient2d(ax, ay, bx, by, qx, qy)
        if s0 >= 0.0 and s1 >= 0.0:
            continue
        if s0 < 0.0 and s1 < 0.0:
            return 1.0, 0.0, np.int64(-1)
        f0 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        f1 = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
        den = f0 - f1
        t = 0.0 if den == 0.0 else min(1.0, max(0.0, f0 / den))
        if s1 < 0.0:  # leaves the half-plane
            if s0 == 0.0:
                t = 0.0
            if t < t_out:
                t_out, k_out = t, np.int64(k)
        else:  # enters it
            if s1 == 0.0:
                t = 1.0
            t_in = max(t_in, t)
    return t_in, t_out, k_out


@_jit
def _cell_at(hp, hp_nbr, hp_start, L, S, finger, guess, ta, t_end, tau):
    """The cell the finger is in just after ta: (cell, t_out, exit row); cell -1 for a gap shorter than τ.

    Tries ``guess`` (the neighbour across the previous exit), then locates probes between ta and t_end."""
    if guess >= 0:
        t_in, t_out, k = _chord(hp, hp_start, guess, S, finger)
        if t_in <= ta + tau and t_out > ta + tau:
            return guess, t_out, k
        if t_in <= ta + tau and t_out >= ta - tau and k >= 0:  # passing a corner of guess: try across its exit
            g2 = hp_nbr[k]
            t_in, t_out, k = _chord(hp, hp_start, g2, S, finger)
            if t_in <= ta + tau and t_out > ta + tau:
                return g2, t_out, k
    tb = t_end
    while True:
        if tb - ta <= tau:
            return np.int64(-1), tb, np.int64(-1)
        tp = 0.5 * (ta + tb)
        px = S[2 * finger] + tp * S[4 + 2 * finger]
        py = S[2 * finger + 1] + tp * S[5 + 2 * finger]
        c = _locate_one(L[0], L[1], L[2], L[3], L[4], L[5], L[6], L[7], L[8], L[9], px, py)
        if c < 0:
            tb = tp
            continue
        t_in, t_out, k = _chord(hp, hp_start, c, S, finger)
        if t_in <= ta + tau and t_out > ta + tau:
            return np.int64(c), t_out, k
        tb = t_in if ta + tau < t_in < tb and t_in <= t_out else tp


@_jit
def _tri(i, j, r):
    if i > j:
        i, j = j, i
    return i * r - (i * (i - 1)) // 2 + (j - i)


@_pjit
def _check_convex(W, off, todo, end_seg, end_t, start_margin, start_cage, tol, hp, hp_nbr, hp_start, L, delta,
                  cage_of, out):  # fmt: skip
    r = hp_start.shape[0] - 1
    tolm = 4.0 * tol
    for j in nb.prange(todo.shape[0]):
        i = todo[j]
        cur = start_cage[i]
        m_now = start_margin[i]
        gu = _locate_one(L[0], L[1], L[2], L[3], L[4], L[5], L[6], L[7], L[8], L[9], W[off[i], 0, 0], W[off[i], 0, 1])
        gv = _locate_one(L[0], L[1], L[2], L[3], L[4], L[5], L[6], L[7], L[8], L[9], W[off[i], 1, 0], W[off[i], 1, 1])
        done = False
        for k in range(end_seg[i] + 1):
            ok, S, t_end, tau, t_stop = _segment_span(W, off, end_seg, end_t, tol, i, k)
            if not ok:
                break
            ta = 0.0
            cu, tu, ku = _cell_at(hp, hp_nbr, hp_start, L, S, 0, gu, ta, t_end, tau)
            cv, tv, kv = _cell_at(hp, hp_nbr, hp_start, L, S, 1, gv, ta, t_end, tau)
            steps = 0
            while ta < t_stop and not done:
                tb = min(tu, tv, t_stop)
                if cu >= 0 and cv >= 0:
                    idx = _tri(cu, cv, r)
                    done, m_now = _interval(False, S, k, ta, tb, delta[idx], cage_of[idx], cur, m_now, tolm, tol,
                                            out, i)  # fmt: skip
                if done or tb >= t_stop:
                    break
                ta = tb
                if tu <= ta:
                    g = hp_nbr[ku] if (ku >= 0 and cu >= 0) else np.int64(-1)
                    cu, tu, ku = _cell_at(hp, hp_nbr, hp_start, L, S, 0, g, ta, t_end, tau)
                if tv <= ta:
                    g = hp_nbr[kv] if (kv >= 0 and cv >= 0) else np.int64(-1)
                    cv, tv, kv = _cell_at(hp, hp_nbr, hp_start, L, S, 1, g, ta, t_end, tau)
                steps += 1
                if steps > MAX_STEPS_PER_SEGMENT:
                    out[i, 6] = 1.0
                    done = True
            if done:
                break
            gu, gv = cu, cv
        if not done and end_t[i] >= 0.0:  # reached the collision
            out[i, 0], out[i, 1], out[i, 2] = end_seg[i], end_t[i], COLLISION


def _convex_tables(model: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half-planes (a, b: interior on the left) of every cell with the cell across, object edges left out.

    Wedge k (beyond frame side k) is bounded by the frame side and by the lines from the frame's centre
    through its two corners (the locator's diagonals)."""
    part = model.part
    r = part.n_cells
    n_in = r - 4
    across: dict[tuple[float, float, float, float], list[int]] = {}
    for row, (a, b) in zip(part.boundaries[:, :4].tolist(), part.boundary_cells.tolist(), strict=True):
        key = tuple(row) if (row[0], row[1]) <= (row[2], row[3]) else (row[2], row[3], row[0], row[1])
        across.setdefault(key, []).extend((a, b))  # type: ignore[arg-type]
    rows: list[list[float]] = []
    nbr: list[int] = []
    start = [0]
    el = part.elements
    for c in range(n_in):
        for row in el[part.cell_start[c] : part.cell_start[c + 1], :4].tolist():
            key = tuple(row) if (row[0], row[1]) <= (row[2], row[3]) else (row[2], row[3], row[0], row[1])
            cells = across.get(key)  # type: ignore[arg-type]
            if cells is None:  # an object edge
                continue
            rows.append(row)
            nbr.append(cells[1] if cells[0] == c else cells[0])
        start.append(len(rows))
    cx, cy = (float(x) for x in part.center)
    corners = part.points[:4].tolist()
    for k in range(4):
        (ax, ay), (bx, by) = corners[k], corners[(k + 1) % 4]
        key = (ax, ay, bx, by) if (ax, ay) <= (bx, by) else (bx, by, ax, ay)
        inner = [c for c in across[key] if c < n_in]  # type: ignore[index]
        rows += [[bx, by, ax, ay], [cx, cy, ax, ay], [bx, by, cx, cy]]
        nbr += [inner[0], n_in + (k - 1) % 4, n_in + (k + 1) % 4]
        start.append(len(rows))
    return np.array(rows, dtype=np.float64).reshape(-1, 4), np.array(nbr, dtype=np.int64), np.array(start, np.int64)


def _locator_args(model: Any) -> tuple:
    L = model.locator
    return (
        L["tri_xy"], L["tri_cell"], L["origin"], float(L["params"][0]), int(L["params"][1]), L["cell_start"],
        L["cell_tris"], model.part.center, float(model.part.half), int(model.part.n_cells - 4),
    )  # fmt: skip


# ===================================================================================== ray-shooting models
@_jit
def _orient_roots(S, zx, zy, lo, hi):
    """The roots in (lo, hi] of orient(u(t), v(t), z) = q2 t² + q1 t + q0 (0, 1 or 2; the third value is how
    many). A double root (the line touching z) counts."""
    d0x, d0y = S[2] - S[0], S[3] - S[1]
    ddx, ddy = S[6] - S[4], S[7] - S[5]
    r0x, r0y = zx - S[0], zy - S[1]
    q2 = -(ddx * S[5] - ddy * S[4])
    q1 = (ddx * r0y - ddy * r0x) - (d0x * S[5] - d0y * S[4])
    q0 = d0x * r0y - d0y * r0x
    a, b = math.inf, math.inf
    scale = abs(q0) + abs(q1) + abs(q2)
    if scale == 0.0:
        return a, b, 0
    if abs(q2) <= 1e-14 * scale:
        if q1 != 0.0:
            a = -q0 / q1
    else:
        disc = q1 * q1 - 4.0 * q2 * q0
        if disc < 0.0:
            if disc < -1e-12 * q1 * q1:
                return a, b, 0
            disc = 0.0
        sq = math.sqrt(disc)
        qq = -0.5 * (q1 + sq) if q1 >= 0.0 else -0.5 * (q1 - sq)
        a = qq / q2
        b = q0 / qq if qq != 0.0 else a
    m = 0
    if lo < a <= hi:
        m += 1
    else:
        a = math.inf
    if lo < b <= hi:
        m += 1
    else:
        b = math.inf
    if b < a:
        a, b = b, a
    return a, b, m


@_jit
def _hit_fraction(V, nxt, e, ux, uy, dx, dy):
    """Where the line u + s d meets the line of edge e (s; ±inf when parallel)."""
    ax, ay = V[e, 0], V[e, 1]
    ex, ey = V[nxt[e], 0] - ax, V[nxt[e], 1] - ay
    den = ex * dy - ey * dx
    if den == 0.0:
        return math.inf
    return (ex * (ay - uy) - ey * (ax - ux)) / den


@_jit
def _lam(n2, n1, n0, m1, m0, t):
    return (n2 * t * t + n1 * t + n0) / (m1 * t + m0)


@_jit
def _hit_range(V, nxt, e, S, side, ta, tb):
    """The part of edge e where the line of the fingers meets it for t in [ta, tb], as the edge parameter range
    [lo, hi] ⊂ [0, 1]: λ(t) = cross(D, f − a) / cross(D, e) (f the finger, D = v − u) is a quadratic over a
    linear function; its extremes are at the ends and where (N'M − NM') = 0; [0, 1] if M changes sign."""
    ax, ay = V[e, 0], V[e, 1]
    ex, ey = V[nxt[e], 0] - ax, V[nxt[e], 1] - ay
    d0x, d0y = S[2] - S[0], S[3] - S[1]
    ddx, ddy = S[6] - S[4], S[7] - S[5]
    f0x, f0y = S[2 * side] - ax, S[2 * side + 1] - ay
    fdx, fdy = S[4 + 2 * side], S[5 + 2 * side]
    # N(t) = cross(d0 + t dd, f0 + t fd), M(t) = cross(d0 + t dd, e)
    n2 = ddx * fdy - ddy * fdx
    n1 = (d0x * fdy - d0y * fdx) + (ddx * f0y - ddy * f0x)
    n0 = d0x * f0y - d0y * f0x
    m1 = ddx * ey - ddy * ex
    m0 = d0x * ey - d0y * ex
    ma, mb = m1 * ta + m0, m1 * tb + m0
    if ma == 0.0 or mb == 0.0 or (ma > 0.0) != (mb > 0.0):
        return 0.0, 1.0
    la, lb = _lam(n2, n1, n0, m1, m0, ta), _lam(n2, n1, n0, m1, m0, tb)
    lo, hi = min(la, lb), max(la, lb)
    q2, q1, q0 = n2 * m1, 2.0 * n2 * m0, n1 * m0 - n0 * m1
    if q2 != 0.0:
        disc = q1 * q1 - 4.0 * q2 * q0
        if disc >= 0.0:
            sq = math.sqrt(disc)
            for t in ((-q1 - sq) / (2.0 * q2), (-q1 + sq) / (2.0 * q2)):
                if ta < t < tb:
                    lt = _lam(n2, n1, n0, m1, m0, t)
                    lo, hi = min(lo, lt), max(hi, lt)
    elif q1 != 0.0:
        t = -q0 / q1
        if ta < t < tb:
            lt = _lam(n2, n1, n0, m1, m0, t)
            lo, hi = min(lo, lt), max(hi, lt)
    return min(max(lo, 0.0), 1.0), min(max(hi, 0.0), 1.0)


@_jit
def _side_events(V, nxt, G, S, e1, e2, side, outward, ta, best, tau):
    """The earliest root in (ta + τ, best) of a vertex sweeping over the visible part of the ray of finger
    ``side`` (0: u, 1: v) whose first entry is on e1 (or e2 at a vertex hit): the part between the finger and
    the line of the entered edge. The ray points at the other finger (squeeze) or away from it (stretch).

    The ends of the entered edges first (the hit point leaving its edge); then candidates are the vertices in
    the grid cells over the box of the finger's motion and of the part of the edges that is hit until then."""
    lo0, lo1, h, nx, ny, cell_start, cell_edges = G
    for e in (e1, e2):
        for z in (e, nxt[e]):
            ra, rb, cnt = _orient_roots(S, V[z, 0], V[z, 1], ta + tau, best)
            for t in (ra, rb):
                if t < best and _visible_part(V, nxt, S, t, V[z, 0], V[z, 1], e1, e2, side, outward):
                    best = t
                    break
    tb = min(best, 1.0)
    fx0, fy0 = S[2 * side] + ta * S[4 + 2 * side], S[2 * side + 1] + ta * S[5 + 2 * side]
    fx1, fy1 = S[2 * side] + tb * S[4 + 2 * side], S[2 * side + 1] + tb * S[5 + 2 * side]
    x0, x1 = min(fx0, fx1), max(fx0, fx1)
    y0, y1 = min(fy0, fy1), max(fy0, fy1)
    for e in (e1, e2):
        la, lb = _hit_range(V, nxt, e, S, side, ta, tb)
        ex, ey = V[nxt[e], 0] - V[e, 0], V[nxt[e], 1] - V[e, 1]
        for lam in (la, lb):
            px, py = V[e, 0] + lam * ex, V[e, 1] + lam * ey
            x0, x1 = min(x0, px), max(x1, px)
            y0, y1 = min(y0, py), max(y1, py)
    i0 = max(0, int(math.floor((x0 - lo0) / h)))
    i1 = min(nx - 1, int(math.floor((x1 - lo0) / h)))
    j0 = max(0, int(math.floor((y0 - lo1) / h)))
    j1 = min(ny - 1, int(math.floor((y1 - lo1) / h)))
    for cj in range(j0, j1 + 1):
        for ci in range(i0, i1 + 1):
            c = cj * nx + ci
            for m in range(cell_start[c], cell_start[c + 1]):
                z = cell_edges[m]
                zx, zy = V[z, 0], V[z, 1]
                if zx < x0 or zx > x1 or zy < y0 or zy > y1:
                    continue
                if int(math.floor((zx - lo0) / h)) != ci or int(math.floor((zy - lo1) / h)) != cj:
                    continue  # each vertex once: from the cell that holds it
                ra, rb, cnt = _orient_roots(S, zx, zy, ta + tau, best)
                if cnt == 0:
                    continue
                for t in (ra, rb):
                    if t >= best:
                        break
                    if _visible_part(V, nxt, S, t, zx, zy, e1, e2, side, outward):
                        best = t
                        break
    return best


@_jit
def _visible_part(V, nxt, S, t, zx, zy, e1, e2, side, outward):
    """At time t, is z (on the line of the fingers) on the ray of finger ``side`` no farther than the line of
    its entered edge (e1, or e2 when that is farther)? Fractions s along u→v; generous by 1e-9."""
    ux, uy = S[0] + t * S[4], S[1] + t * S[5]
    dx, dy = S[2] + t * S[6] - ux, S[3] + t * S[7] - uy
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return True
    s = ((zx - ux) * dx + (zy - uy) * dy) / dd
    a = _hit_fraction(V, nxt, e1, ux, uy, dx, dy)
    b = _hit_fraction(V, nxt, e2, ux, uy, dx, dy)
    if not (math.isfinite(a) and math.isfinite(b)):  # a ray along the edge: keep every candidate
        return True
    eps = 1e-9
    if side == 0:
        if outward:  # x at a <= 0: z in [a, 0]
            far = min(a, b)
            return far - eps <= s <= eps
        far = max(a, b)  # x at a >= 0: z in [0, a]
        return -eps <= s <= far + eps
    if outward:  # y at a >= 1: z in [1, a]
        far = max(a, b)
        return 1.0 - eps <= s <= far + eps
    far = min(a, b)  # y at a <= 1: z in [a, 1]
    return far - eps <= s <= 1.0 + eps


@_jit
def _ray_events(V, nxt, G, S, stretch, e1, a1, e2, a2, p, ta, t_end, tau):
    """The earliest event of a state after ta + τ (t_end + 1 when none before t_end): vertex sweeps of both
    visible parts; for stretch also the flip of the first slide ((u − v)·e_u = 0) and y passing the foot of
    v_p on e_w."""
    best = t_end + 1.0
    best = _side_events(V, nxt, G, S, e1, a1, 0, stretch, ta, best, tau)
    best = _side_events(V, nxt, G, S, e2, a2, 1, stretch, ta, best, tau)
    if stretch:
        # (u(t) − v(t))·e_u = 0
        ex, ey = V[nxt[e1], 0] - V[e1, 0], V[nxt[e1], 1] - V[e1, 1]
        c0 = (S[0] - S[2]) * ex + (S[1] - S[3]) * ey
        c1 = (S[4] - S[6]) * ex + (S[5] - S[7]) * ey
        if c1 != 0.0:
            t = -c0 / c1
            if ta + tau < t < best:
                best = t
        # the line through the foot f of v_p on the line of e_w
        ax, ay = V[e2, 0], V[e2, 1]
        fx, fy = V[nxt[e2], 0] - ax, V[nxt[e2], 1] - ay
        s = ((V[p, 0] - ax) * fx + (V[p, 1] - ay) * fy) / (fx * fx + fy * fy)
        ra, _, cnt = _orient_roots(S, ax + s * fx, ay + s * fy, ta + tau, best)
        if cnt > 0 and ra < best:
            best = ra
    return best


@_jit
def _ray_state(stretch, Gf, sq, st, ux, uy, vx, vy):
    """(δ, cage, e1, a1, e2, a2, p) of a configuration: the model's own query (squeeze_piece / stretch_piece)."""
    V, nxt, prv, lo, h, nx, ny, cs, ce, tol = Gf
    if stretch:
        d, c, eu, ew, p, _ = stretch_piece(V, nxt, prv, lo, h, nx, ny, cs, ce, tol, st[0], st[1], st[2], ux, uy, vx,
                                           vy)  # fmt: skip
        return d, c, eu, eu, ew, ew, p
    d, c, ei, ai, ej, aj = squeeze_piece(V, nxt, prv, lo, h, nx, ny, cs, ce, tol, sq[0], sq[1], sq[2], ux, uy, vx, vy)
    return d, c, ei, ai, ej, aj, np.int64(-1)


@_pjit
def _check_rays(stretch, W, off, todo, end_seg, end_t, start_margin, start_cage, Gf, sq, st, out):
    V, nxt = Gf[0], Gf[1]
    tol = Gf[9]
    G = (Gf[3][0], Gf[3][1], Gf[4], Gf[5], Gf[6], Gf[7], Gf[8])
    tolm = 4.0 * tol
    for j in nb.prange(todo.shape[0]):
        i = todo[j]
        cur = start_cage[i]
        m_now = start_margin[i]
        done = False
        for k in range(end_seg[i] + 1):
            ok, S, t_end, tau, t_stop = _segment_span(W, off, end_seg, end_t, tol, i, k)
            if not ok:
                break
            ta = 0.0
            steps = 0
            while ta < t_stop and not done:
                tb = t_stop
                while True:
                    tp = 0.5 * (ta + tb)
                    d, c, e1, a1, e2, a2, p = _ray_state(stretch, Gf, sq, st, S[0] + tp * S[4], S[1] + tp * S[5],
                                                         S[2] + tp * S[6], S[3] + tp * S[7])  # fmt: skip
                    if c < 0:  # not caging: a violation unless a caging state comes first
                        if tp - ta <= tau:
                            break
                        tb = tp
                        continue
                    ev = _ray_events(V, nxt, G, S, stretch, e1, a1, e2, a2, p, ta, t_end, tau)
                    if ev < tp:
                        tb = ev
                        continue
                    tb = min(ev, t_stop)
                    break
                if c < 0:
                    out[i, 0], out[i, 1] = k, ta
                    out[i, 2] = REACHED if m_now <= tolm else NOT_CAGED
                    out[i, 3], out[i, 4], out[i, 5] = 0.0, k, ta
                    done = True
                    break
                done, m_now = _interval(stretch, S, k, ta, tb, d, c, cur, m_now, tolm, tol, out, i)
                ta = tb
                steps += 1
                if steps > MAX_STEPS_PER_SEGMENT:
                    out[i, 6] = 1.0
                    done = True
            if done:
                break
        if not done and end_t[i] >= 0.0:
            out[i, 0], out[i, 1], out[i, 2] = end_seg[i], end_t[i], COLLISION


# ============================================================================================ driver
def _collisions(grid: EdgeGrid, W: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per path: whether the start is in collision, and the first collision (segment, t), else (last, -1).

    A collision is a first entry into the interior (:func:`solver.predicates.first_entry`) farther than the
    tolerance from the segment's end, after which the finger does not stay within the tolerance of the edge it
    entered by (its end is farther than tol from that edge; the distance to a segment is convex, so the rest
    of the motion is then within tol of the boundary): such a finger touches the boundary, as the
    strictly-inside test of a configuration says. Segments are shot in rounds of growing length (1, 2, 4,
    ... segments per path), so that a path stops costing ray shots at its first collision."""
    P = len(off) - 1
    starts = off[:-1]
    start_hit = strictly_inside(grid, W[starts, 0]) | strictly_inside(grid, W[starts, 1])
    nseg = np.diff(off) - 1
    end_seg = np.maximum(nseg - 1, 0)
    end_t = np.full(P, -1.0)
    active = np.flatnonzero(~start_hit & (nseg > 0))
    k0, chunk = 0, 1
    while len(active):
        ks = np.arange(k0, k0 + chunk)
        path = np.repeat(active, chunk)
        k = np.tile(ks, len(active))
        keep = k < nseg[path]
        path, k = path[keep], k[keep]
        s = off[path] + k
        tc = np.full(len(s), np.inf)
        for f in range(2):
            d = W[s + 1, f] - W[s, f]
            length = np.hypot(d[:, 0], d[:, 1])
            mv = np.flatnonzero(length > grid.tol)
            if len(mv):
                # an entry within tol of the end leaves the finger on the boundary (to the tolerance): no collision
                e, t = first_entry(grid, W[s[mv], f], d[mv], tmax=length[mv] - grid.tol)
                entered = np.flatnonzero(e >= 0)
                # a finger that ends within tol of the edge it entered by stays within tol of the boundary
                end = W[s[mv[entered]] + 1, f]
                a, b = grid.vertices[e[entered]], grid.vertices[grid.nxt[e[entered]]]
                entered = entered[_segment_distances(end, a, b) > grid.tol]
                tc[mv[entered]] = np.minimum(tc[mv[entered]], np.clip(t[entered] / length[mv[entered]], 0.0, 1.0))
        rows = np.flatnonzero(np.isfinite(tc))
        if len(rows):
            # rows are ordered by (path, k): the first hit row of each path is its first collision
            first = rows[np.r_[True, path[rows][1:] != path[rows][:-1]]]
            end_seg[path[first]] = k[first]
            end_t[path[first]] = tc[first]
        k0 += chunk
        chunk *= 2
        active = active[(end_t[active] < 0) & (nseg[active] > k0)]
    return start_hit, end_seg, end_t


def _segment_distances(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Distance of each point P[k] to the segment A[k]B[k]."""
    D = B - A
    dd = np.einsum("ij,ij->i", D, D)
    s = np.clip(np.einsum("ij,ij->i", P - A, D) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.hypot(*(P - A - s[:, None] * D).T)


def check_paths(analysis: Any, paths: Any, offsets: Any = None) -> PathCheckResult:
    """Exact caging verdicts along paths of waypoints (see the module docstring and
    :meth:`solver.Analysis.check_paths`)."""
    W, off = as_paths(paths, offsets)
    P = len(off) - 1
    material = getattr(analysis, "material", None)  # an object with holes: collisions with its material
    start_hit, end_seg, end_t = _collisions(analysis.grid if material is None else material, W, off)
    q = analysis.query(W[off[:-1]])
    trapped = q.trapped & ~start_hit
    verdicts: dict[str, PathVerdicts | None] = {"squeeze": None, "stretch": None}
    for name, model in (("squeeze", analysis.squeeze), ("stretch", analysis.stretch)):
        if model is None:
            continue
        if name == "squeeze":
            cage, margin = q.maximal_cage_id.copy(), q.d_plus - q.separation
        else:
            cage, margin = q.minimal_cage_id.copy(), q.separation - q.d_minus
        # out columns: violation segment, t, reason; least margin, its segment, its t; error flag
        out = np.tile(np.array([-1.0, np.nan, -1.0, np.inf, -1.0, np.nan, 0.0]), (P, 1))
        uncaged = (cage < 0) & ~trapped
        out[uncaged, :6] = (0, 0.0, NOT_CAGED, 0.0, 0, 0.0)  # the start is not caged
        out[start_hit, :6] = (0, 0.0, COLLISION, np.nan, -1, np.nan)
        out[~uncaged, 3:6] = np.stack([margin[~uncaged], np.zeros(int(np.sum(~uncaged))),
                                       np.zeros(int(np.sum(~uncaged)))], axis=1)  # fmt: skip
        # trapped: caged up to the first collision (the violation), no margin
        out[trapped, 3:6] = (np.inf, -1, np.nan)
        hit = np.flatnonzero(trapped & (end_t >= 0))
        out[hit, :3] = np.stack([end_seg[hit], end_t[hit], np.full(len(hit), COLLISION)], axis=1)
        todo = np.flatnonzero(~uncaged & ~start_hit & ~trapped).astype(np.int64)
        if len(todo):
            _run(analysis, model, name, W, off, todo, end_seg, end_t, margin, cage, out)
        if np.any(out[:, 6] > 0):
            bad = int(np.flatnonzero(out[:, 6] > 0)[0])
            raise CagingError(f"path {bad}: the {name} check met more than {MAX_STEPS_PER_SEGMENT} events on a segment")
        verdicts[name] = _verdicts(name, W, off, cage, out)
    return PathCheckResult(~(start_hit | (end_t >= 0)), verdicts["squeeze"], verdicts["stretch"])


def _run(analysis: Any, model: Any, name: str, W, off, todo, end_seg, end_t, margin, cage, out) -> None:
    grid = analysis.grid
    start_margin = np.ascontiguousarray(margin, dtype=np.float64)
    start_cage = np.ascontiguousarray(cage, dtype=np.int64)
    if isinstance(model, ConvexSqueeze):
        tables = getattr(model, "_path_tables", None)
        if tables is None:  # derived from the partition once per model
            tables = _convex_tables(model)
            model._path_tables = tables  # type: ignore[attr-defined]
        hp, hp_nbr, hp_start = tables
        _check_convex(W, off, todo, end_seg, end_t, start_margin, start_cage, grid.tol, hp, hp_nbr, hp_start,
                      _locator_args(model), model.delta, model.cage_of, out)  # fmt: skip
        return
    Gf = (grid.vertices, grid.nxt, grid.prv, grid.origin, grid.h, grid.nx, grid.ny, grid.cell_start,
          grid.cell_edges, grid.tol)  # fmt: skip
    if name == "squeeze":
        sq = model.kernel_args(grid)[10:]
        st = _dummy_stretch(analysis)
    else:
        st = model.kernel_args(grid)[10:]
        sq = _dummy_squeeze()
    _check_rays(name == "stretch", W, off, todo, end_seg, end_t, start_margin, start_cage, Gf, sq, st, out)


def _dummy_squeeze() -> tuple:
    return (np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(1, np.float64))


def _dummy_stretch(analysis: Any) -> tuple:
    dt = analysis.stretch.node_of.dtype if analysis.stretch is not None else np.int32
    return (np.zeros(1, dt), np.zeros(1, np.float64), np.zeros(1, np.int32))


def _verdicts(name: str, W: np.ndarray, off: np.ndarray, cage: np.ndarray, out: np.ndarray) -> PathVerdicts:
    P = len(off) - 1
    vseg = out[:, 0].astype(np.int64)
    reason = out[:, 2].astype(np.int8)
    caged = vseg < 0
    mseg = out[:, 4].astype(np.int64)
    mm = out[:, 3].copy()
    mm[mm == np.inf] = np.nan

    def points(seg: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = np.full((P, 2), np.nan)
        v = np.full((P, 2), np.nan)
        ok = np.flatnonzero(seg >= 0)
        if len(ok):
            a = off[ok] + seg[ok]
            b = np.minimum(a + 1, off[ok + 1] - 1)
            tt = t[ok][:, None]
            u[ok] = W[a, 0] + tt * (W[b, 0] - W[a, 0])
            v[ok] = W[a, 1] + tt * (W[b, 1] - W[a, 1])
        return u, v

    vt = np.where(caged, np.nan, out[:, 1])
    vu, vv = points(vseg, vt)
    mt = np.where(mseg >= 0, out[:, 5], np.nan)
    mu, mv = points(mseg, mt)
    return PathVerdicts(name, caged, np.where(cage >= 0, cage, -1).astype(np.int64), vseg, vt, vu, vv, reason, mm,
                        mseg, mt, mu, mv)  # fmt: skip
