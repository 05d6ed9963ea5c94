"""The byte gather behind :func:`service.serialize.json_row_ranges`: row k of the output is the concatenation
of the byte ranges ``[starts[j, k], starts[j, k] + lengths[j, k])`` of one buffer over the parts j. A loop of
small copies numpy cannot express without a per-byte index array: for 100,000 query answers (19.5 MB) that
took 150-170 ms, this loop 45-70 ms (the same loaded 2-core machine). Imported on first use, so the CLI's start-up does
not pay for numba."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def gather(source: np.ndarray, starts: np.ndarray, lengths: np.ndarray, out: np.ndarray, at: int) -> None:
    o = at
    for k in range(starts.shape[1]):
        for j in range(starts.shape[0]):
            s = starts[j, k]
            for i in range(lengths[j, k]):
                out[o + i] = source[s + i]
            o += lengths[j, k]
