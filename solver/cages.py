"""Cages from a propagated piece graph: which pieces hold a caging set, and how they group (thesis V.4, VI.6).

A piece P holds a non-empty caging set when its extreme separation is strictly inside its critical value:
for squeeze, the least separation in P is below δ_P; for stretch, the greatest separation is above δ⁻_P. Pieces
that share a disjoint-set root form one cage. Cages are numbered in a canonical order (strongest first, then by
grasp) so that ids do not depend on how a method numbers its pieces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Grasp", "MaximalCage", "MinimalCage", "form_cages", "make_cages", "cages_to_arrays", "cages_from_arrays"]


@dataclass(frozen=True)
class Grasp:
    """A configuration of a cage where squeezing (or stretching) ends: fingers at u and v."""

    u: tuple[float, float]
    v: tuple[float, float]
    separation: float

    def to_dict(self) -> dict[str, object]:
        return {"u": list(self.u), "v": list(self.v), "separation": self.separation}


@dataclass(frozen=True, eq=False)
class MaximalCage:
    """A maximal (squeezing) cage: caged while the separation stays below ``d_plus``."""

    cage_id: int
    d_plus: float
    grasp: Grasp
    pieces: np.ndarray  # (m, 2) element indices of the member pieces

    def to_dict(self) -> dict[str, object]:
        return {
            "cage_id": self.cage_id,
            "d_plus": self.d_plus,
            "grasp": self.grasp.to_dict(),
            "pieces": self.pieces.tolist(),
        }


@dataclass(frozen=True, eq=False)
class MinimalCage:
    """A minimal (stretching) cage: caged while the separation stays above ``d_minus``."""

    cage_id: int
    d_minus: float
    grasp: Grasp
    pieces: np.ndarray

    def to_dict(self) -> dict[str, object]:
        return {
            "cage_id": self.cage_id,
            "d_minus": self.d_minus,
            "grasp": self.grasp.to_dict(),
            "pieces": self.pieces.tolist(),
        }


def form_cages(
    delta: np.ndarray,
    root: np.ndarray,
    extreme: np.ndarray,
    squeeze: bool,
    tol: float = 0.0,
) -> tuple[np.ndarray, list[tuple[float, np.ndarray, int]]]:
    """Group caging pieces into cages.

    Parameters
    ----------
    delta, root
        per piece: the critical value and the disjoint-set root from :func:`solver.propagate.bottleneck`
        (for stretch, ``delta`` is d⁻ itself, not its negation).
    extreme
        per piece: its least separation (squeeze) or greatest separation (stretch).
    squeeze
        True for maximal cages, False for minimal cages.
    tol
        a piece cages only when its extreme separation is inside its critical value by more than ``tol``
        (the object's tolerance): δ and the extreme come from different rounding paths, and a margin of a few
        ulps is not a cage.

    Returns
    -------
    cage_of : per piece, the cage id or -1.
    cages : per cage id, ``(critical value, member piece indices, index of the grasp piece)``, where the grasp
        piece is the member of least (squeeze) or greatest (stretch) extreme separation.
    """
    caging = (extreme < delta - tol) if squeeze else (extreme > delta + tol)
    caging &= np.isfinite(delta)
    members = np.flatnonzero(caging)
    cage_of = np.full(len(delta), -1, dtype=np.int64)
    if len(members) == 0:
        return cage_of, []
    ext = extreme[members] if squeeze else -extreme[members]
    order = np.lexsort((members, ext, root[members]))  # by root, then best extreme first
    members = members[order]
    r = root[members]
    first = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    bounds = np.r_[first, len(members)]
    best = members[first]
    crit = delta[best]
    margin = (crit - extreme[best]) if squeeze else (extreme[best] - crit)
    # strongest first: the largest margin between critical value and grasp separation, then the value itself
    rank = np.lexsort((np.round(-crit if squeeze else crit, 9), np.round(-margin, 9)))
    cid_of_group = np.empty(len(rank), dtype=np.int64)
    cid_of_group[rank] = np.arange(len(rank))
    cage_of[members] = np.repeat(cid_of_group, np.diff(bounds))
    lo, hi = bounds[rank].tolist(), bounds[rank + 1].tolist()
    crit_l, best_l = crit[rank].tolist(), best[rank].tolist()
    groups = [(crit_l[k], members[lo[k] : hi[k]], best_l[k]) for k in range(len(rank))]
    return cage_of, groups


def make_cages(
    groups: list[tuple[float, np.ndarray, int]],
    pieces: np.ndarray,
    grasps: list[Grasp],
    squeeze: bool,
) -> list[Any]:
    """Cage records from :func:`form_cages` groups; ``pieces`` maps a piece index to its element pair."""
    cls = MaximalCage if squeeze else MinimalCage
    return [
        cls(cid, crit, grasp, pieces[idx])
        for cid, ((crit, idx, _), grasp) in enumerate(zip(groups, grasps, strict=True))
    ]


def cages_to_arrays(prefix: str, cages: list) -> dict[str, np.ndarray]:
    """Flat arrays of a cage list, for the artifact (see :func:`cages_from_arrays`)."""
    m = len(cages)
    sizes = np.array([len(c.pieces) for c in cages], dtype=np.int64)
    return {
        f"{prefix}critical": np.array([c.d_plus if isinstance(c, MaximalCage) else c.d_minus for c in cages]),
        f"{prefix}grasp": np.array([[*c.grasp.u, *c.grasp.v, c.grasp.separation] for c in cages]).reshape(m, 5),
        f"{prefix}offsets": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        f"{prefix}pieces": (
            np.concatenate([c.pieces for c in cages]).astype(np.int64) if m else np.zeros((0, 2), np.int64)
        ),
    }


def cages_from_arrays(prefix: str, a: dict[str, np.ndarray], squeeze: bool) -> list:
    cls = MaximalCage if squeeze else MinimalCage
    crit, grasp, off, pcs = (a[f"{prefix}{k}"] for k in ("critical", "grasp", "offsets", "pieces"))
    return [
        cls(
            i,
            float(crit[i]),
            Grasp(
                (float(grasp[i, 0]), float(grasp[i, 1])), (float(grasp[i, 2]), float(grasp[i, 3])), float(grasp[i, 4])
            ),
            pcs[off[i] : off[i + 1]],
        )
        for i in range(len(crit))
    ]
