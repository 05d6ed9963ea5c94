"""The byte gather behind :func:`service.serialize.json_rows`: copy many ``[start, start + length)`` ranges of
one buffer, in order, into another (a loop of memcpys numpy cannot express without a per-byte index array:
bench/bench_service.py measured 150 ms for 100,000 query answers that way, 10 ms here). Imported on first use,
so the CLI's start-up does not pay for numba."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def gather(source: np.ndarray, starts: np.ndarray, lengths: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    o = 0
    for k in range(starts.shape[0]):
        s = starts[k]
        n = lengths[k]
        out[o : o + n] = source[s : s + n]
        o += n
