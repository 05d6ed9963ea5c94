"""Exact predicates and compiled distances in three dimensions, built on :func:`solver.predicates.orient3d`.

Exact decisions (the sign of ``orient3d`` / ``orient2d`` is exact for any finite doubles):

- :func:`point_in_tetrahedron` — is a point in a closed tetrahedron;
- :func:`segment_meets_triangle`, :func:`triangles_meet` — do closed segments and triangles intersect
  (coplanar cases decided in a coordinate projection chosen where the exact 2D orientation is non-zero);
- :func:`collinear3` — are three points collinear (a degenerate, zero-area triangle).

Distances (floating point, compiled with numba; used only for costs, never for a topological decision):

- :func:`point_triangle_sq` and :func:`segment_segment_sq` (Ericson, *Real-Time Collision Detection*, 5.1.5
  and 5.1.9), the feature pairs of polytope distances;
- :func:`hull_distance` — the distance between the convex hulls of two point sets (GJK with the closest point
  of the simplex found region by region), with its closest points, *certified*: the pair is accepted only when
  the plane through it perpendicular to the connecting segment separates the two sets (so the value is the
  least distance up to ``slack``); otherwise the caller falls back to exhaustive feature pairs
  (:func:`feature_distance`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .predicates import orient2d, orient3d

__all__ = [
    "o3",
    "point_in_tetrahedron",
    "collinear3",
    "segment_meets_triangle",
    "triangles_meet",
    "point_triangle_sq",
    "segment_segment_sq",
    "hull_distance",
    "feature_distance",
]

_jit = nb.njit(cache=True, nogil=True)


@_jit
def _sgn(x: float) -> int:
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@_jit
def o3(a, b, c, d) -> int:
    """Exact sign of orient3d(a, b, c, d) for 3-vectors (Shewchuk's convention: > 0 when d is below abc)."""
    return _sgn(orient3d(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], d[0], d[1], d[2]))


@_jit
def _o2(a, b, c, i, j) -> int:
    """Exact sign of orient2d of a, b, c projected on coordinates (i, j)."""
    return _sgn(orient2d(a[i], a[j], b[i], b[j], c[i], c[j]))


@_jit
def collinear3(a, b, c) -> bool:
    """Exactly: are a, b, c collinear (all three coordinate projections have zero orientation)?"""
    return _o2(a, b, c, 0, 1) == 0 and _o2(a, b, c, 1, 2) == 0 and _o2(a, b, c, 2, 0) == 0


@_jit
def point_in_tetrahedron(p, a, b, c, d) -> bool:
    """Exactly: is p in the closed tetrahedron abcd (either orientation; abcd must not be flat)?"""
    s = o3(a, b, c, d)
    s1 = o3(p, b, c, d)
    if s1 != 0 and s1 != s:
        return False
    s2 = o3(a, p, c, d)
    if s2 != 0 and s2 != s:
        return False
    s3 = o3(a, b, p, d)
    if s3 != 0 and s3 != s:
        return False
    s4 = o3(a, b, c, p)
    return s4 == 0 or s4 == s


@_jit
def _projection(a, b, c):
    """Coordinates (i, j) in which the non-degenerate triangle abc projects with non-zero exact orientation."""
    if _o2(a, b, c, 0, 1) != 0:
        return 0, 1
    if _o2(a, b, c, 1, 2) != 0:
        return 1, 2
    return 2, 0


@_jit
def _on_segment_2d(p, a, b, i, j) -> bool:
    """p known collinear with ab (projected): is it within the closed segment's bounding box?"""
    return min(a[i], b[i]) <= p[i] <= max(a[i], b[i]) and min(a[j], b[j]) <= p[j] <= max(a[j], b[j])


@_jit
def _segments_meet_2d(p, q, a, b, i, j) -> bool:
    """Closed segments pq and ab meet (projected on (i, j)), exactly."""
    d1 = _o2(a, b, p, i, j)
    d2 = _o2(a, b, q, i, j)
    d3 = _o2(p, q, a, i, j)
    d4 = _o2(p, q, b, i, j)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    if d1 == 0 and _on_segment_2d(p, a, b, i, j):
        return True
    if d2 == 0 and _on_segment_2d(q, a, b, i, j):
        return True
    if d3 == 0 and _on_segment_2d(a, p, q, i, j):
        return True
    return d4 == 0 and _on_segment_2d(b, p, q, i, j)


@_jit
def _point_in_triangle_2d(p, a, b, c, i, j) -> bool:
    s1 = _o2(a, b, p, i, j)
    s2 = _o2(b, c, p, i, j)
    s3 = _o2(c, a, p, i, j)
    has_neg = s1 < 0 or s2 < 0 or s3 < 0
    has_pos = s1 > 0 or s2 > 0 or s3 > 0
    return not (has_neg and has_pos)


@_jit
def _segment_meets_triangle_2d(p, q, a, b, c, i, j) -> bool:
    if _point_in_triangle_2d(p, a, b, c, i, j) or _point_in_triangle_2d(q, a, b, c, i, j):
        return True
    return (
        _segments_meet_2d(p, q, a, b, i, j)
        or _segments_meet_2d(p, q, b, c, i, j)
        or _segments_meet_2d(p, q, c, a, i, j)
    )


@_jit
def segment_meets_triangle(p, q, a, b, c) -> bool:
    """Exactly: does the closed segment pq meet the closed, non-degenerate triangle abc?"""
    sp = o3(a, b, c, p)
    sq = o3(a, b, c, q)
    if sp == sq and sp != 0:
        return False
    if sp == 0 and sq == 0:
        i, j = _projection(a, b, c)
        return _segment_meets_triangle_2d(p, q, a, b, c, i, j)
    s1 = o3(p, q, a, b)
    s2 = o3(p, q, b, c)
    s3 = o3(p, q, c, a)
    has_neg = s1 < 0 or s2 < 0 or s3 < 0
    has_pos = s1 > 0 or s2 > 0 or s3 > 0
    return not (has_neg and has_pos)


@_jit
def triangles_meet(a, b, c, d, e, f) -> bool:
    """Exactly: do the closed, non-degenerate triangles abc and def intersect?

    Non-coplanar triangles meet exactly when an edge of one meets the other (the ends of the overlap of the
    two chords on the planes' common line lie on edges); coplanar ones are decided in a projection.
    """
    sd = o3(a, b, c, d)
    se = o3(a, b, c, e)
    sf = o3(a, b, c, f)
    if sd == se and se == sf and sd != 0:
        return False
    if sd == 0 and se == 0 and sf == 0:
        i, j = _projection(a, b, c)
        if _point_in_triangle_2d(d, a, b, c, i, j) or _point_in_triangle_2d(a, d, e, f, i, j):
            return True
        return (
            _segment_meets_triangle_2d(a, b, d, e, f, i, j)
            or _segment_meets_triangle_2d(b, c, d, e, f, i, j)
            or _segment_meets_triangle_2d(c, a, d, e, f, i, j)
        )
    sa = o3(d, e, f, a)
    sb = o3(d, e, f, b)
    sc = o3(d, e, f, c)
    if sa == sb and sb == sc and sa != 0:
        return False
    return (
        segment_meets_triangle(a, b, d, e, f)
        or segment_meets_triangle(b, c, d, e, f)
        or segment_meets_triangle(c, a, d, e, f)
        or segment_meets_triangle(d, e, a, b, c)
        or segment_meets_triangle(e, f, a, b, c)
        or segment_meets_triangle(f, d, a, b, c)
    )


# ------------------------------------------------------------------------------------------------ distances
@_jit
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@_jit
def point_triangle_sq(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz) -> float:
    """Squared distance from p to the closed triangle abc (Ericson 5.1.5, closest point by Voronoi region)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    if d1 <= 0.0 and d2 <= 0.0:
        return apx * apx + apy * apy + apz * apz
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
    d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
    if d3 >= 0.0 and d4 <= d3:
        return bpx * bpx + bpy * bpy + bpz * bpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        qx, qy, qz = ax + v * abx - px, ay + v * aby - py, az + v * abz - pz
        return qx * qx + qy * qy + qz * qz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
    d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
    if d6 >= 0.0 and d5 <= d6:
        return cpx * cpx + cpy * cpy + cpz * cpz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        qx, qy, qz = ax + w * acx - px, ay + w * acy - py, az + w * acz - pz
        return qx * qx + qy * qy + qz * qz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx, qy, qz = bx + w * (cx - bx) - px, by + w * (cy - by) - py, bz + w * (cz - bz) - pz
        return qx * qx + qy * qy + qz * qz
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    qx = ax + abx * v + acx * w - px
    qy = ay + aby * v + acy * w - py
    qz = az + abz * v + acz * w - pz
    return qx * qx + qy * qy + qz * qz


@_jit
def segment_segment_sq(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z) -> float:
    """Squared distance between the closed segments p1q1 and p2q2 (Ericson 5.1.9)."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = _dot(d1x, d1y, d1z, d1x, d1y, d1z)
    e = _dot(d2x, d2y, d2z, d2x, d2y, d2z)
    f = _dot(d2x, d2y, d2z, rx, ry, rz)
    if a <= 0.0 and e <= 0.0:
        return rx * rx + ry * ry + rz * rz
    if a <= 0.0:
        s = 0.0
        t = min(1.0, max(0.0, f / e))
    else:
        c = _dot(d1x, d1y, d1z, rx, ry, rz)
        if e <= 0.0:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        else:
            b = _dot(d1x, d1y, d1z, d2x, d2y, d2z)
            denom = a * e - b * b
            s = min(1.0, max(0.0, (b * f - c * e) / denom)) if denom > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (b - c) / a))
    x = p1x + d1x * s - (p2x + d2x * t)
    y = p1y + d1y * s - (p2y + d2y * t)
    z = p1z + d1z * s - (p2z + d2z * t)
    return x * x + y * y + z * z


@_jit
def feature_distance(P, PT, PE, Q, QT, QE) -> float:
    """Least distance between two convex polytopes (or polygons) given by their vertices, boundary triangles
    and edges (index arrays into P and Q): min over vertex–triangle, triangle–vertex and edge–edge pairs,
    which is exact for convex sets whose interiors are disjoint."""
    best = math.inf
    for i in range(P.shape[0]):
        for t in range(QT.shape[0]):
            a, b, c = QT[t, 0], QT[t, 1], QT[t, 2]
            d = point_triangle_sq(
                P[i, 0], P[i, 1], P[i, 2], Q[a, 0], Q[a, 1], Q[a, 2], Q[b, 0], Q[b, 1], Q[b, 2],
                Q[c, 0], Q[c, 1], Q[c, 2],
            )  # fmt: skip
            if d < best:
                best = d
    for i in range(Q.shape[0]):
        for t in range(PT.shape[0]):
            a, b, c = PT[t, 0], PT[t, 1], PT[t, 2]
            d = point_triangle_sq(
                Q[i, 0], Q[i, 1], Q[i, 2], P[a, 0], P[a, 1], P[a, 2], P[b, 0], P[b, 1], P[b, 2],
                P[c, 0], P[c, 1], P[c, 2],
            )  # fmt: skip
            if d < best:
                best = d
    for e in range(PE.shape[0]):
        a, b = PE[e, 0], PE[e, 1]
        for f in range(QE.shape[0]):
            c, d_ = QE[f, 0], QE[f, 1]
            d = segment_segment_sq(
                P[a, 0], P[a, 1], P[a, 2], P[b, 0], P[b, 1], P[b, 2], Q[c, 0], Q[c, 1], Q[c, 2],
                Q[d_, 0], Q[d_, 1], Q[d_, 2],
            )  # fmt: skip
            if d < best:
                best = d
    return math.sqrt(best)


# ------------------------------------------------------------------------------------------ GJK distance
@_jit
def _closest_on_simplex(W, k, lam):
    """Closest point to the origin of the simplex W[:k] (k = 1..4 points of the Minkowski difference).

    Writes barycentric weights to lam[:k] and returns (vx, vy, vz, k_new) after compacting W, lam (and the
    caller's parallel arrays are compacted through the returned ``keep`` mask in lam: zero weights drop).
    """
    if k == 1:
        lam[0] = 1.0
        return W[0, 0], W[0, 1], W[0, 2]
    if k == 2:
        ax, ay, az = W[0, 0], W[0, 1], W[0, 2]
        bx, by, bz = W[1, 0], W[1, 1], W[1, 2]
        ex, ey, ez = bx - ax, by - ay, bz - az
        ee = _dot(ex, ey, ez, ex, ey, ez)
        t = 0.0 if ee <= 0.0 else -_dot(ax, ay, az, ex, ey, ez) / ee
        t = min(1.0, max(0.0, t))
        lam[0] = 1.0 - t
        lam[1] = t
        return ax + t * ex, ay + t * ey, az + t * ez
    if k == 3:
        return _closest_on_triangle(W, 0, 1, 2, lam)
    # tetrahedron: origin inside -> distance 0; else the best face (a flat one: give up, NaN)
    if o3(W[0], W[1], W[2], W[3]) == 0:
        return math.nan, math.nan, math.nan
    o = np.zeros(3)
    best = math.inf
    bx_, by_, bz_ = 0.0, 0.0, 0.0
    tmp = np.zeros(4)
    faces = ((0, 1, 2, 3), (0, 1, 3, 2), (0, 2, 3, 1), (1, 2, 3, 0))
    outside_any = False
    for fi in range(4):
        i, j, m, opp = faces[fi]
        s_opp = o3(W[i], W[j], W[m], W[opp])
        s_o = o3(W[i], W[j], W[m], o)
        if s_opp == 0:
            continue
        if s_o != 0 and s_o != s_opp:
            outside_any = True
            tmp[:] = 0.0
            px, py, pz = _closest_on_triangle(W, i, j, m, tmp)
            dd = px * px + py * py + pz * pz
            if dd < best:
                best = dd
                bx_, by_, bz_ = px, py, pz
                lam[:] = tmp
    if not outside_any:
        # inside or on the boundary: the origin is in the hull (weights not needed: distance 0)
        lam[:] = 0.25
        return 0.0, 0.0, 0.0
    return bx_, by_, bz_


@_jit
def _closest_on_triangle(W, i, j, m, lam):
    """Closest point to the origin of triangle (W[i], W[j], W[m]); weights into lam[i], lam[j], lam[m]."""
    ax, ay, az = W[i, 0], W[i, 1], W[i, 2]
    bx, by, bz = W[j, 0], W[j, 1], W[j, 2]
    cx, cy, cz = W[m, 0], W[m, 1], W[m, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = -ax, -ay, -az
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    lam[i] = 0.0
    lam[j] = 0.0
    lam[m] = 0.0
    if d1 <= 0.0 and d2 <= 0.0:
        lam[i] = 1.0
        return ax, ay, az
    bpx, bpy, bpz = -bx, -by, -bz
    d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
    d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
    if d3 >= 0.0 and d4 <= d3:
        lam[j] = 1.0
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        lam[i] = 1.0 - v
        lam[j] = v
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = -cx, -cy, -cz
    d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
    d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
    if d6 >= 0.0 and d5 <= d6:
        lam[m] = 1.0
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        lam[i] = 1.0 - w
        lam[m] = w
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        lam[j] = 1.0 - w
        lam[m] = w
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    lam[i] = 1.0 - v - w
    lam[j] = v
    lam[m] = w
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@_jit
def hull_distance(P, Q, slack, out):
    """Distance between conv(P) and conv(Q) (point sets (n, 3), (m, 3)) by GJK, certified.

    Returns the distance, or -1.0 when the result could not be certified (the caller then uses
    :func:`feature_distance`). Certified means: with x ∈ conv(P), y ∈ conv(Q) the closest pair found and
    u = (y − x)/|y − x|, every vertex of P projects on u at most ``slack`` beyond x and every vertex of Q at most
    ``slack`` before y, so the least distance lies in [|y − x| − 2·slack, |y − x|]. A distance of at most
    ``slack`` is returned as found (the hulls touch up to the slack). ``out[:6]`` receives x and y.
    """
    W = np.empty((4, 3))
    WP = np.empty((4, 3))
    WQ = np.empty((4, 3))
    lam = np.zeros(4)
    WP[0] = P[0]
    WQ[0] = Q[0]
    W[0] = P[0] - Q[0]
    k = 1
    vx, vy, vz = W[0, 0], W[0, 1], W[0, 2]
    lam[0] = 1.0
    for _ in range(64):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= slack * slack:
            break
        # support of P in direction -v, of Q in direction v
        ip, bp = 0, math.inf
        for i in range(P.shape[0]):
            s = P[i, 0] * vx + P[i, 1] * vy + P[i, 2] * vz
            if s < bp:
                bp, ip = s, i
        iq, bq = 0, -math.inf
        for i in range(Q.shape[0]):
            s = Q[i, 0] * vx + Q[i, 1] * vy + Q[i, 2] * vz
            if s > bq:
                bq, iq = s, i
        wv = bp - bq  # w · v with w = P[ip] - Q[iq]
        if vv - wv <= 1e-13 * vv:
            break
        dup = False
        for t in range(k):
            same_p = WP[t, 0] == P[ip, 0] and WP[t, 1] == P[ip, 1] and WP[t, 2] == P[ip, 2]
            if same_p and WQ[t, 0] == Q[iq, 0] and WQ[t, 1] == Q[iq, 1] and WQ[t, 2] == Q[iq, 2]:
                dup = True
        if dup:
            break
        WP[k] = P[ip]
        WQ[k] = Q[iq]
        W[k] = P[ip] - Q[iq]
        k += 1
        lam[:] = 0.0
        nx_, ny_, nz_ = _closest_on_simplex(W, k, lam)
        nvv = nx_ * nx_ + ny_ * ny_ + nz_ * nz_
        if not math.isfinite(nvv):
            return -1.0
        if nvv == 0.0:  # the origin is in the simplex: the hulls touch
            for t in range(3):
                out[t] = WP[0, t]
                out[3 + t] = WP[0, t]
            return 0.0
        # compact the simplex to the points with positive weight
        m = 0
        for t in range(k):
            if lam[t] > 0.0:
                W[m] = W[t]
                WP[m] = WP[t]
                WQ[m] = WQ[t]
                lam[m] = lam[t]
                m += 1
        if m == 0:
            break
        k = m
        if nvv >= vv:  # no progress (rounding): stop with the previous v
            vx, vy, vz = nx_, ny_, nz_
            break
        vx, vy, vz = nx_, ny_, nz_
        if k == 4:
            break
    # closest points from the weights
    xs = np.zeros(3)
    ys = np.zeros(3)
    tot = 0.0
    for t in range(k):
        tot += lam[t]
    if tot <= 0.0:
        return -1.0
    for t in range(k):
        xs += (lam[t] / tot) * WP[t]
        ys += (lam[t] / tot) * WQ[t]
    out[0], out[1], out[2] = xs[0], xs[1], xs[2]
    out[3], out[4], out[5] = ys[0], ys[1], ys[2]
    dx, dy, dz = ys[0] - xs[0], ys[1] - xs[1], ys[2] - xs[2]
    D = math.sqrt(dx * dx + dy * dy + dz * dz)
    if slack >= D:
        return D
    ux, uy, uz = dx / D, dy / D, dz / D
    hx = xs[0] * ux + xs[1] * uy + xs[2] * uz
    for i in range(P.shape[0]):
        if P[i, 0] * ux + P[i, 1] * uy + P[i, 2] * uz > hx + slack:
            return -1.0
    hy = ys[0] * ux + ys[1] * uy + ys[2] * uz
    for i in range(Q.shape[0]):
        if Q[i, 0] * ux + Q[i, 1] * uy + Q[i, 2] * uz < hy - slack:
            return -1.0
    return D
