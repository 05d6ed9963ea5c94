"""The contract of a cage model, and the registry of the models an analysis can use.

A *cage model* computes the cages of one problem — maximal (squeeze) or minimal (stretch) — for one object and
answers per-configuration queries about them: :class:`CageModel` declares what :class:`solver.Analysis` needs
from it. The planar models are ``EdgePairSqueeze`` (edge pairs, thesis Ch. IV–V), ``ConvexSqueeze`` (convex-cell
pairs, Ch. VII) and ``VertexPairStretch`` (vertex pairs, Ch. VI).

The registry maps a model's name to a loader that imports its module on first use (a model module costs
milliseconds to import and the command line only needs the models it runs); the loaders are plain imports,
so mypy checks every registered class against the protocol.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Protocol, Self, runtime_checkable

import numpy as np

from .cages import CageTable, Kind
from .errors import InvalidArgumentError

if TYPE_CHECKING:
    from .geometry import CagingObject
    from .predicates import EdgeGrid

__all__ = ["CageModel", "ModelEntry", "MODELS", "SQUEEZE_METHODS", "STRETCH_METHOD", "register", "model_class"]

Progress = Callable[[float, str], None] | None


@runtime_checkable
class CageModel(Protocol):
    """What an analysis needs from a model of one caging problem.

    ``kind`` says which problem it solves (``"maximal"``: squeezing, d⁺; ``"minimal"``: stretching, d⁻);
    ``prefix`` is the prefix of its keys in an artifact (``"cx_"``, ``"sq_"``, ``"st_"``).
    """

    kind: ClassVar[Kind]
    prefix: ClassVar[str]
    cages: CageTable
    timings: dict[str, float]

    @classmethod
    def build(cls, obj: CagingObject, grid: EdgeGrid, progress: Progress = None) -> Self:
        """Compute the model of ``obj`` (the shared edge grid is given); ``progress(fraction, stage)``."""
        ...

    def pieces(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (N, 2) configurations known not to be in collision: the critical value of the piece each is in,
        whatever its separation, and the piece's cage id or -1 (path checks need δ where w has not reached
        it yet). Squeeze: caged iff id >= 0 and w < critical; stretch: iff id >= 0 and w > critical + tol."""
        ...

    def query(self, grid: EdgeGrid, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (N, 2) configurations known not to be in collision: the critical value per row (d⁺ or d⁻) and
        the cage id or -1. The value equals the separation w exactly where the id is -1 (built on
        :meth:`pieces`)."""
        ...

    def arrays(self) -> dict[str, np.ndarray]:
        """Named arrays for the artifact (keys start with ``prefix``; the cages via ``CageTable.to_arrays``)."""
        ...

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> Self:
        """The model of :meth:`arrays` (views of the arrays, nothing rebuilt per cage)."""
        ...


@dataclass(frozen=True)
class ModelEntry:
    """A registered model: its name (the ``method`` of an analysis), the problem it solves, and its loader."""

    name: str
    kind: Kind
    load: Callable[[], type[CageModel]]
    description: str = ""


def _convex() -> type[CageModel]:
    from .convex import ConvexSqueeze

    return ConvexSqueeze


def _edges() -> type[CageModel]:
    from .squeeze import EdgePairSqueeze

    return EdgePairSqueeze


def _stretch() -> type[CageModel]:
    from .stretch import VertexPairStretch

    return VertexPairStretch


MODELS: dict[str, ModelEntry] = {}


def register(entry: ModelEntry) -> ModelEntry:
    """Add a model to the registry (its name must be new)."""
    if entry.name in MODELS:
        raise InvalidArgumentError(f"a model named {entry.name!r} is registered already")
    MODELS[entry.name] = entry
    return entry


register(ModelEntry("convex", "maximal", _convex, "maximal cages over convex-cell pairs (Ch. VII)"))
register(ModelEntry("edges", "maximal", _edges, "maximal cages over edge pairs (Ch. IV–V)"))
register(ModelEntry("stretch", "minimal", _stretch, "minimal cages over vertex pairs (Ch. VI)"))

#: The squeeze methods an analysis can be asked for (``analyze(method=...)``), the default first.
SQUEEZE_METHODS: tuple[str, ...] = ("convex", "edges")
#: The stretch model every planar analysis uses.
STRETCH_METHOD = "stretch"


def model_class(name: str) -> type[CageModel]:
    """The class of a registered model (importing its module on first use)."""
    try:
        entry = MODELS[name]
    except KeyError:
        raise InvalidArgumentError(f"no model named {name!r}; registered: {sorted(MODELS)}") from None
    return entry.load()
