"""Cages from a propagated piece graph, and the columnar table that holds them (thesis V.4, VI.6).

A piece P holds a non-empty caging set when its extreme separation is strictly inside its critical value:
for squeeze, the least separation in P is below δ_P; for stretch, the greatest separation is above δ⁻_P. Pieces
that share a disjoint-set root form one cage (:func:`form_cages`).

Every cage list is one :class:`CageTable`: numpy columns for the critical value (d⁺ or d⁻), the grasp (u, v,
separation), the margin, and the member pieces as a ragged column (``piece_offsets`` into ``pieces``). A row is
a cage; its row number is its id. Rows are ranked strongest first — by margin (d⁺ − separation for maximal
cages, separation − d⁻ for minimal ones), then by the critical value, then by the grasp's coordinates — where
values closer than the object's tolerance count as equal (:func:`tie_ranks`), so the order does not depend on
rounding, on the scale of the object, or on which method computed the cages (the grasp's fingers are ordered
too: u before v). ``table[i]`` gives one light row
(:class:`MaximalCage` / :class:`MinimalCage`); slicing and filtering give tables again, never per-cage objects.
The table is dimension-agnostic: grasp points have D coordinates (D = 2 for planar objects).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numba as nb
import numpy as np

from .errors import CagingError, InvalidArgumentError

__all__ = [
    "Kind",
    "Grasp",
    "MaximalCage",
    "MinimalCage",
    "CageTable",
    "CageGroups",
    "form_cages",
    "tie_ranks",
    "index_dtype",
    "ragged_take",
    "canonical_grasps",
    "offer_grasp",
    "offer_grasp3",
]

Kind = Literal["maximal", "minimal"]
_CRITICAL = {"maximal": "d_plus", "minimal": "d_minus"}
_COLUMNS = ("critical", "grasp_u", "grasp_v", "separation", "margin", "piece_offsets", "pieces")


@dataclass(frozen=True)
class Grasp:
    """A configuration of a cage where squeezing (or stretching) ends: fingers at u and v."""

    u: tuple[float, ...]
    v: tuple[float, ...]
    separation: float

    def to_dict(self) -> dict[str, object]:
        return {"u": list(self.u), "v": list(self.v), "separation": self.separation}


@dataclass(frozen=True, eq=False)
class MaximalCage:
    """One row of a maximal (squeezing) cage table: caged while the separation stays below ``d_plus``."""

    cage_id: int
    d_plus: float
    grasp: Grasp
    pieces: np.ndarray  # (m, 2) element indices of the member pieces

    @property
    def margin(self) -> float:
        """d⁺ − the grasp's separation: how far the fingers may open from the grasp and stay caged."""
        return self.d_plus - self.grasp.separation

    def to_dict(self) -> dict[str, object]:
        return {
            "cage_id": self.cage_id,
            "d_plus": self.d_plus,
            "margin": self.margin,
            "grasp": self.grasp.to_dict(),
            "pieces": self.pieces.tolist(),
        }


@dataclass(frozen=True, eq=False)
class MinimalCage:
    """One row of a minimal (stretching) cage table: caged while the separation stays above ``d_minus``."""

    cage_id: int
    d_minus: float
    grasp: Grasp
    pieces: np.ndarray

    @property
    def margin(self) -> float:
        """The grasp's separation − d⁻: how far the fingers may close from the grasp and stay caged."""
        return self.grasp.separation - self.d_minus

    def to_dict(self) -> dict[str, object]:
        return {
            "cage_id": self.cage_id,
            "d_minus": self.d_minus,
            "margin": self.margin,
            "grasp": self.grasp.to_dict(),
            "pieces": self.pieces.tolist(),
        }


# --- small vectorized helpers ---------------------------------------------------------------------------


def index_dtype(bound: int) -> np.dtype:
    """The smallest signed integer dtype that holds every index in ``[0, bound)``."""
    for dt in (np.int8, np.int16, np.int32):
        if bound - 1 <= np.iinfo(dt).max:
            return np.dtype(dt)
    return np.dtype(np.int64)


def ragged_take(offsets: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gather rows of a ragged column: the new offsets (from 0) and the element index of each gathered value.

    Row ``rows[k]`` of the ragged column (``offsets`` into some values array) becomes row k; the values to
    take are ``values[index]``. No loop over rows.
    """
    rows = np.asarray(rows, dtype=np.int64)
    start = offsets[rows].astype(np.int64, copy=False)
    lens = offsets[rows + 1].astype(np.int64, copy=False) - start
    new = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(lens, out=new[1:])
    index = np.arange(int(new[-1]), dtype=np.int64) + np.repeat(start - new[:-1], lens)
    return new, index


def tie_ranks(x: np.ndarray, eps: float) -> np.ndarray:
    """Dense ranks of ``x`` (ascending) in which values that chain within ``eps`` of each other share a rank.

    Sorted values whose gap is at most ``eps`` fall into one class. Used to order cages so that values equal up
    to the object's tolerance are ties broken by the next key, whatever rounding path produced them.
    """
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x)  # the ranks depend on the sorted values only: no need for a stable sort
    xs = x[order]
    new = np.empty(len(xs), dtype=np.bool_)
    if len(xs):
        new[0] = True
        np.greater(np.diff(xs), eps, out=new[1:])
    rank = np.empty(len(xs), dtype=np.int64)
    rank[order] = np.cumsum(new) - 1
    return rank


# --- the table --------------------------------------------------------------------------------------------


class CageTable:
    """The cages of one problem as columns; row i is the cage with id ``cage_id[i]`` (its rank, 0 = strongest).

    Columns (m cages, D the dimension of grasp points, P the pieces of all cages together):

    ``critical``       (m,) float64: d⁺ of a maximal cage, d⁻ of a minimal one (also as ``d_plus`` / ``d_minus``)
    ``grasp_u``        (m, D) float64: finger 1 of the grasp (where squeezing or stretching ends)
    ``grasp_v``        (m, D) float64: finger 2 of the grasp
    ``separation``     (m,) float64: |u − v| of the grasp
    ``margin``         (m,) float64: d⁺ − separation (maximal) or separation − d⁻ (minimal), > the tolerance
    ``piece_offsets``  (m+1,) int64: cage i's pieces are ``pieces[piece_offsets[i]:piece_offsets[i+1]]``
    ``pieces``         (P, 2) the smallest signed integer dtype that holds the element indices: the member
                       pieces as element pairs (cells, edges or vertices, depending on the method)
    ``cage_id``        (m,) int64: the row's id, ``arange(m)`` for a whole table (implied, never stored)

    ``len(t)``; ``t[i]`` one row (:class:`MaximalCage` / :class:`MinimalCage`); ``t[a:b]`` a table view of
    those rows (ids kept); ``t[idx]`` / ``t.take(idx)`` the rows at an integer array (or boolean mask);
    ``t.filter(min_margin=x)`` the cages whose margin is at least x; ``t.pieces_of(i)``; iteration yields
    rows. ``to_arrays(prefix)`` / ``from_arrays(prefix, arrays, kind)`` (de)serialise it without copies.
    """

    __slots__ = ("kind", *_COLUMNS, "_ids", "_first")

    kind: Kind
    critical: np.ndarray
    grasp_u: np.ndarray
    grasp_v: np.ndarray
    separation: np.ndarray
    margin: np.ndarray
    piece_offsets: np.ndarray
    pieces: np.ndarray

    def __init__(
        self,
        kind: Kind,
        critical: np.ndarray,
        grasp_u: np.ndarray,
        grasp_v: np.ndarray,
        separation: np.ndarray,
        margin: np.ndarray,
        piece_offsets: np.ndarray,
        pieces: np.ndarray,
        *,
        cage_id: np.ndarray | None = None,
        first: int = 0,
    ) -> None:
        if kind not in _CRITICAL:
            raise InvalidArgumentError(f"kind must be 'maximal' or 'minimal', got {kind!r}")
        m = len(critical)
        if grasp_u.ndim != 2 or grasp_u.shape != grasp_v.shape or len(grasp_u) != m:
            raise InvalidArgumentError(
                f"grasp_u and grasp_v must both have shape ({m}, D), got {grasp_u.shape}, {grasp_v.shape}"
            )
        if len(separation) != m or len(margin) != m or len(piece_offsets) != m + 1:
            raise InvalidArgumentError("separation, margin (m,) and piece_offsets (m+1,) must match critical (m,)")
        if pieces.ndim != 2:
            raise InvalidArgumentError(f"pieces must have shape (P, k), got {pieces.shape}")
        if cage_id is not None and len(cage_id) != m:
            raise InvalidArgumentError("cage_id must have one entry per cage")
        self.kind = kind
        self.critical = critical
        self.grasp_u = grasp_u
        self.grasp_v = grasp_v
        self.separation = separation
        self.margin = margin
        self.piece_offsets = piece_offsets
        self.pieces = pieces
        self._ids = cage_id
        self._first = int(first)

    @classmethod
    def empty(cls, kind: Kind, dim: int = 2, piece_dtype: Any = np.int8) -> CageTable:
        """A table without cages (grasp points of dimension ``dim``)."""
        f = np.zeros(0, dtype=np.float64)
        g = np.zeros((0, dim), dtype=np.float64)
        return cls(kind, f, g, g, f, f, np.zeros(1, dtype=np.int64), np.zeros((0, 2), dtype=piece_dtype))

    # --- shape and ids ---------------------------------------------------------------------------------

    def __len__(self) -> int:
        return int(self.critical.shape[0])

    @property
    def dim(self) -> int:
        """The dimension D of the grasp points."""
        return int(self.grasp_u.shape[1])

    @property
    def cage_id(self) -> np.ndarray:
        """(m,) int64 ids of the rows (the rank of each cage in its whole table)."""
        if self._ids is not None:
            return self._ids
        return np.arange(self._first, self._first + len(self), dtype=np.int64)

    @property
    def critical_name(self) -> str:
        """``"d_plus"`` for maximal cages, ``"d_minus"`` for minimal ones (the product's field names)."""
        return _CRITICAL[self.kind]

    @property
    def d_plus(self) -> np.ndarray:
        if self.kind != "maximal":
            raise AttributeError("minimal cages have d_minus, not d_plus")
        return self.critical

    @property
    def d_minus(self) -> np.ndarray:
        if self.kind != "minimal":
            raise AttributeError("maximal cages have d_plus, not d_minus")
        return self.critical

    def __repr__(self) -> str:
        return f"CageTable({self.kind}, {len(self)} cages, D={self.dim})"

    # --- rows and views --------------------------------------------------------------------------------

    def pieces_of(self, i: int) -> np.ndarray:
        """The member pieces of row i as a (k, 2) view."""
        i = self._row(i)
        return self.pieces[int(self.piece_offsets[i]) : int(self.piece_offsets[i + 1])]

    def _row(self, i: int) -> int:
        m = len(self)
        j = int(i) + m if int(i) < 0 else int(i)
        if not 0 <= j < m:
            raise IndexError(f"cage row {i} out of range for {m} cages")
        return j

    def row(self, i: int) -> MaximalCage | MinimalCage:
        """Row i as a light record (its own Python objects; use the columns for many rows)."""
        i = self._row(i)
        cid = self._first + i if self._ids is None else int(self._ids[i])
        grasp = Grasp(
            tuple(float(x) for x in self.grasp_u[i]),
            tuple(float(x) for x in self.grasp_v[i]),
            float(self.separation[i]),
        )
        cls = MaximalCage if self.kind == "maximal" else MinimalCage
        return cls(cid, float(self.critical[i]), grasp, self.pieces_of(i))

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, int | np.integer):
            return self.row(int(key))
        if isinstance(key, slice):
            start, stop, step = key.indices(len(self))
            if step != 1:
                return self.take(np.arange(start, stop, step))
            return self._slice(start, max(start, stop))
        return self.take(key)

    def __iter__(self) -> Iterator[Any]:
        for i in range(len(self)):
            yield self.row(i)

    def _slice(self, a: int, b: int) -> CageTable:
        off = self.piece_offsets
        lo, hi = int(off[a]), int(off[b])
        return CageTable(
            self.kind,
            self.critical[a:b],
            self.grasp_u[a:b],
            self.grasp_v[a:b],
            self.separation[a:b],
            self.margin[a:b],
            off[a : b + 1] - lo if lo else off[a : b + 1],
            self.pieces[lo:hi],
            cage_id=None if self._ids is None else self._ids[a:b],
            first=self._first + a,
        )

    def take(self, rows: Any) -> CageTable:
        """The rows at ``rows`` (an integer array, or a boolean mask of length m), in that order, ids kept."""
        idx = np.asarray(rows)
        if idx.dtype == np.bool_:
            if idx.shape != (len(self),):
                raise IndexError(f"a boolean mask must have shape ({len(self)},), got {idx.shape}")
            idx = np.flatnonzero(idx)
        idx = idx.astype(np.int64, copy=False).ravel()
        m = len(self)
        if len(idx) and (idx.min() < -m or idx.max() >= m):
            raise IndexError(f"cage rows out of range for {m} cages")
        idx = np.where(idx < 0, idx + m, idx)
        # a run of consecutive rows stays a view (and keeps implied ids)
        if len(idx) and int(idx[-1]) - int(idx[0]) == len(idx) - 1 and np.all(np.diff(idx) == 1):
            return self._slice(int(idx[0]), int(idx[-1]) + 1)
        offsets, elements = ragged_take(self.piece_offsets, idx)
        return CageTable(
            self.kind,
            self.critical[idx],
            self.grasp_u[idx],
            self.grasp_v[idx],
            self.separation[idx],
            self.margin[idx],
            offsets,
            self.pieces[elements],
            cage_id=self.cage_id[idx],
        )

    def filter(self, min_margin: float | None = None) -> CageTable:
        """The cages whose margin is at least ``min_margin`` (all of them for None), in rank order."""
        if min_margin is None:
            return self
        return self.take(self.margin >= float(min_margin))

    # --- columns for serialisation ---------------------------------------------------------------------

    def columns(self, pieces: bool = True) -> dict[str, np.ndarray]:
        """The columns under the product's names: ``cage_id``, ``d_plus`` or ``d_minus``, ``margin``,
        ``grasp_u``, ``grasp_v``, ``separation`` and (unless ``pieces=False``) ``piece_offsets``, ``pieces``."""
        out = {
            "cage_id": self.cage_id,
            self.critical_name: self.critical,
            "margin": self.margin,
            "grasp_u": self.grasp_u,
            "grasp_v": self.grasp_v,
            "separation": self.separation,
        }
        if pieces:
            out["piece_offsets"] = self.piece_offsets
            out["pieces"] = self.pieces
        return out

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The columns as named arrays for an artifact (``prefix`` + column name); ids only when not implied."""
        out = {f"{prefix}{name}": getattr(self, name) for name in _COLUMNS}
        if self._ids is not None or self._first:
            out[f"{prefix}cage_id"] = self.cage_id
        return out

    @classmethod
    def from_arrays(cls, prefix: str, arrays: Mapping[str, np.ndarray], kind: Kind) -> CageTable:
        """The table of :meth:`to_arrays` (views of the arrays: nothing is copied, no per-cage object made)."""
        cols = [arrays[f"{prefix}{name}"] for name in _COLUMNS]
        return cls(kind, *cols, cage_id=arrays.get(f"{prefix}cage_id"))


# --- forming cages ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CageGroups:
    """The caging pieces grouped into cages (not yet ranked): per group its critical value, its grasp piece
    (the member of least, for squeeze, or greatest, for stretch, extreme separation) and its members."""

    squeeze: bool
    n_pieces: int
    critical: np.ndarray  # (g,) float64
    best: np.ndarray  # (g,) int64 piece index of the grasp piece
    offsets: np.ndarray  # (g+1,) int64 into members
    members: np.ndarray  # int64 piece indices, grouped

    def __len__(self) -> int:
        return int(self.critical.shape[0])

    def near_best(self, extreme: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
        """The members whose extreme separation is within ``tol`` of their cage's best (``extreme`` per piece):
        (group of each, piece index of each). Together they hold every grasp of least (greatest) separation."""
        sizes = np.diff(self.offsets)
        group = np.repeat(np.arange(len(self), dtype=np.int64), sizes)
        ext = extreme[self.members]
        best = np.repeat(extreme[self.best], sizes)
        near = (ext <= best + tol) if self.squeeze else (ext >= best - tol)
        return group[near], self.members[near]

    def table(
        self,
        grasp_u: np.ndarray,
        grasp_v: np.ndarray,
        separation: np.ndarray,
        pieces: np.ndarray,
        n_elements: int,
        tol: float,
    ) -> tuple[CageTable, np.ndarray]:
        """Rank the groups strongest first and lay them out as a :class:`CageTable` (grasp fingers ordered).

        ``grasp_u``, ``grasp_v``, ``separation`` are the grasps of the groups' grasp pieces (in group order);
        ``pieces`` (len(members), 2) are the element pairs of ``members`` (the elements are < ``n_elements``).
        Returns the table and, per piece, its cage id (-1 for pieces in no cage).
        """
        g = len(self)
        kind: Kind = "maximal" if self.squeeze else "minimal"
        cage_of = np.full(self.n_pieces, -1, dtype=np.int64)
        dt = index_dtype(n_elements)
        if g == 0:
            return CageTable.empty(kind, grasp_u.shape[1] if grasp_u.ndim == 2 else 2, dt), cage_of
        crit = self.critical
        margin = (crit - separation) if self.squeeze else (separation - crit)
        grasp_u, grasp_v, ranks_u, ranks_v = _canonical(np.asarray(grasp_u), np.asarray(grasp_v), tol)
        order = _rank(crit, margin, ranks_u, ranks_v, self.best, self.squeeze, tol)
        offsets, elements = ragged_take(self.offsets, order)
        members = self.members[elements]
        cage_of[members] = np.repeat(np.arange(g, dtype=np.int64), np.diff(offsets))
        table = CageTable(
            kind,
            np.ascontiguousarray(crit[order], dtype=np.float64),
            np.ascontiguousarray(grasp_u[order], dtype=np.float64),
            np.ascontiguousarray(grasp_v[order], dtype=np.float64),
            np.ascontiguousarray(separation[order], dtype=np.float64),
            np.ascontiguousarray(margin[order], dtype=np.float64),
            offsets,
            np.ascontiguousarray(pieces[elements], dtype=dt),
        )
        return table, cage_of


def _canonical(
    grasp_u: np.ndarray, grasp_v: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Grasps with their fingers ordered (u before v lexicographically, coordinates equal within ``tol`` tied),
    and the tie ranks of u's and v's coordinates after that ordering (the fingers are interchangeable)."""
    g, dim = grasp_u.shape
    ranks = np.stack([tie_ranks(np.r_[grasp_u[:, k], grasp_v[:, k]], tol) for k in range(dim)], axis=1)
    ru, rv = ranks[:g], ranks[g:]
    sign = np.zeros(g, dtype=np.int64)
    for k in range(dim):  # the first coordinate whose ranks differ decides
        d = np.sign(ru[:, k] - rv[:, k])
        sign = np.where(sign == 0, d, sign)
    swap = (sign > 0)[:, None]
    return (
        np.where(swap, grasp_v, grasp_u),
        np.where(swap, grasp_u, grasp_v),
        np.where(swap, rv, ru),
        np.where(swap, ru, rv),
    )


@nb.njit(cache=True)
def _before(a0, a1, a2, a3, b0, b1, b2, b3, tol):  # pragma: no cover - numba
    """(a0, a1, a2, a3) < (b0, b1, b2, b3) lexicographically, coordinates within tol equal."""
    for x, y in ((a0, b0), (a1, b1), (a2, b2), (a3, b3)):
        if abs(x - y) > tol:
            return x < y
    return False


@nb.njit(cache=True)
def offer_grasp(out, k, ux, uy, vx, vy, tol):  # pragma: no cover - numba
    """Offer the planar grasp candidate (u, v) for row k of ``out`` (k, 5): its fingers ordered (u before v),
    it replaces the row's grasp if it is lexicographically less (coordinates within tol equal); ``out[k, 4]``
    is 0 until a candidate has been kept. The kernels' half of :func:`canonical_grasps`, per piece."""
    if _before(vx, vy, 0.0, 0.0, ux, uy, 0.0, 0.0, tol):
        ux, uy, vx, vy = vx, vy, ux, uy
    if out[k, 4] == 0.0 or _before(ux, uy, vx, vy, out[k, 0], out[k, 1], out[k, 2], out[k, 3], tol):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = ux, uy, vx, vy, 1.0


@nb.njit(cache=True)
def _before6(a, b, tol):  # pragma: no cover - numba
    """a < b lexicographically (sequences of equal length), coordinates within tol equal."""
    for i in range(len(a)):
        if abs(a[i] - b[i]) > tol:
            return a[i] < b[i]
    return False


@nb.njit(cache=True)
def offer_grasp3(out, k, ux, uy, uz, vx, vy, vz, tol):  # pragma: no cover - numba
    """:func:`offer_grasp` for grasps in space: rows of ``out`` are (k, 7) = (u, v, kept flag); the fingers are
    ordered (u before v), and the candidate replaces the row's grasp if it is lexicographically less."""
    if _before6((vx, vy, vz), (ux, uy, uz), tol):
        ux, uy, uz, vx, vy, vz = vx, vy, vz, ux, uy, uz
    cand = (ux, uy, uz, vx, vy, vz)
    kept = (out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4], out[k, 5])
    if out[k, 6] == 0.0 or _before6(cand, kept, tol):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4], out[k, 5], out[k, 6] = ux, uy, uz, vx, vy, vz, 1.0


def canonical_grasps(
    group: np.ndarray, grasp_u: np.ndarray, grasp_v: np.ndarray, n_groups: int, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per group, the least of its candidate grasps: fingers ordered, then (u, v) lexicographically least, with
    coordinates within ``tol`` equal. ``group`` (k,) says whose candidate each (u, v) row is; every group needs
    one. Where a cage's least separation is reached along a family of configurations (parallel edges), every
    method reports the same end of it, so grasps — and the order of tied cages — do not depend on the method."""
    if len(group) == n_groups and np.array_equal(group, np.arange(n_groups)):
        return grasp_u, grasp_v  # one candidate per cage (the usual case): nothing to choose
    u, v, ru, rv = _canonical(np.asarray(grasp_u, dtype=np.float64), np.asarray(grasp_v, dtype=np.float64), tol)
    keys = [rv[:, k] for k in reversed(range(rv.shape[1]))] + [ru[:, k] for k in reversed(range(ru.shape[1]))]
    order = _lexsort([*keys, group])
    g = group[order]
    first = order[np.r_[True, g[1:] != g[:-1]]] if len(g) else order
    if len(first) != n_groups:
        raise CagingError(f"internal error: {n_groups - len(first)} cages have no candidate grasp")
    return u[first], v[first]


def _rank(
    crit: np.ndarray,
    margin: np.ndarray,
    ranks_u: np.ndarray,
    ranks_v: np.ndarray,
    best: np.ndarray,
    squeeze: bool,
    tol: float,
) -> np.ndarray:
    """The strongest-first order of cages: margin (descending), then d⁺ descending / d⁻ ascending, then the
    grasp's first and second finger coordinate by coordinate (``ranks_u``, ``ranks_v``: tie ranks); values
    within ``tol`` tie (scale-invariant: tol is the object's tolerance), and the method's grasp piece index
    settles what is still tied."""
    keys = [best]
    for k in reversed(range(ranks_v.shape[1])):
        keys.append(ranks_v[:, k])
    for k in reversed(range(ranks_u.shape[1])):
        keys.append(ranks_u[:, k])
    keys.append(tie_ranks(-crit if squeeze else crit, tol))
    keys.append(tie_ranks(-margin, tol))
    return _lexsort(keys)


def _lexsort(keys: list[np.ndarray]) -> np.ndarray:
    """``np.lexsort(keys)`` for non-negative integer keys (the last the primary), by uint64 sorts: neighbouring
    keys merged where their bits fit beside the row index, then one sort per merged key from the least
    significant (each stable: the index in the low bits breaks ties), as ``np.sort`` is far faster than a
    stable argsort. The same order, ties included."""
    n = len(keys[0]) if keys else 0
    ib = max(1, int(n - 1).bit_length())
    room = 64 - ib
    merged = _packed(keys, room)
    if any(_bits(k) > room for k in merged):
        return np.lexsort(merged)
    order = np.arange(n, dtype=np.int64)
    index = np.arange(n, dtype=np.uint64)
    mask = np.uint64((1 << ib) - 1)
    for k in merged:  # least significant first
        kk = k[order].astype(np.uint64) << np.uint64(ib)
        kk |= index
        kk.sort()
        order = order[(kk & mask).astype(np.int64)]
    return order


def _bits(k: np.ndarray) -> int:
    return int(k.max()).bit_length() if len(k) else 0


def _packed(keys: list[np.ndarray], room: int = 62) -> list[np.ndarray]:
    """``np.lexsort`` keys (non-negative integers, the last the primary) with neighbours merged into one int64
    where their bits fit in ``room`` (the order of the rows is the same; each key fewer is one pass fewer)."""
    out: list[np.ndarray] = []
    acc, used = None, 0
    for k in reversed(keys):  # from the primary key down
        k = np.asarray(k, dtype=np.int64)
        bits = _bits(k)
        if acc is not None and used + bits <= room:
            acc = (acc << bits) | k
            used += bits
        else:
            if acc is not None:
                out.append(acc)
            acc, used = k.copy(), bits
    if acc is not None:
        out.append(acc)
    return out[::-1]


def form_cages(
    delta: np.ndarray,
    root: np.ndarray,
    extreme: np.ndarray,
    squeeze: bool,
    tol: float = 0.0,
) -> CageGroups:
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
    The groups (one per cage, unranked); :meth:`CageGroups.table` ranks them once the method has computed the
    grasps of their grasp pieces (``groups.best``).
    """
    caging = (extreme < delta - tol) if squeeze else (extreme > delta + tol)
    caging &= np.isfinite(delta)
    members = np.flatnonzero(caging)
    if len(members) == 0:
        z = np.zeros(0, dtype=np.int64)
        return CageGroups(squeeze, len(delta), np.zeros(0), z, np.zeros(1, dtype=np.int64), z)
    ext = extreme[members] if squeeze else -extreme[members]
    # by root, then best extreme first (its exact dense rank), then index (members ascend)
    order = _lexsort([tie_ranks(ext, 0.0), root[members]])
    members = members[order]
    r = root[members]
    first = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    offsets = np.r_[first, len(members)].astype(np.int64)
    best = members[first]
    return CageGroups(squeeze, len(delta), np.asarray(delta[best], dtype=np.float64), best, offsets, members)
