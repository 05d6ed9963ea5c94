"""The JSON vocabulary shared by the HTTP API and the CLI: cages, query results, configuration batches.

Duck-typed over the solver's result objects (docs/architecture.md), so importing it costs no solver import.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import orjson
from pydantic import ValidationError

from service.errors import ApiError, validation_error
from service.schemas import QueryIn

__all__ = ["cages_json", "results_json", "parse_configurations", "dumps"]

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


def dumps(doc: Any) -> bytes:
    """orjson with numpy scalars and arrays allowed (NaN becomes null)."""
    return orjson.dumps(doc, option=_OPTIONS)


def _grasp(grasp: Any) -> dict[str, Any]:
    return {
        "u": [float(grasp.u[0]), float(grasp.u[1])],
        "v": [float(grasp.v[0]), float(grasp.v[1])],
        "separation": float(grasp.separation),
    }


def cages_json(cages: list[Any], d_field: str) -> list[dict[str, Any]]:
    """Maximal cages (``d_field="d_plus"``) or minimal cages (``"d_minus"``) as JSON-ready dicts."""
    return [
        {
            "cage_id": int(c.cage_id),
            d_field: float(getattr(c, d_field)),
            "grasp": _grasp(c.grasp),
            "pieces": np.asarray(c.pieces, dtype=np.int64).reshape(-1, 2).tolist(),
        }
        for c in cages
    ]


def results_json(result: Any) -> list[dict[str, Any]]:
    """A ``QueryResult`` as records in request order (``nan`` and ``-1`` become null)."""
    records: list[dict[str, Any]] = result.to_records()
    return records


def parse_configurations(body: bytes, max_batch: int) -> np.ndarray:
    """Validate a ``QueryIn`` body and return its configurations as a ``(N, 2, 2)`` float64 array.

    Raises ``ApiError`` (422) naming the offending position for malformed JSON, wrong types, non-finite
    numbers, and a batch larger than ``max_batch`` (the limit is named in the body).
    """
    try:
        batch = QueryIn.model_validate_json(body)
    except ValidationError as exc:
        raise validation_error(exc.errors(include_url=False, include_input=False), strip=None) from None
    n = len(batch.configurations)
    if n > max_batch:
        raise ApiError(
            422,
            "limit_exceeded",
            f"batch size is {n}, more than the limit of {max_batch}",
            limit="batch_size",
            value=n,
            maximum=max_batch,
        )
    return np.asarray(batch.configurations, dtype=np.float64).reshape(n, 2, 2)
