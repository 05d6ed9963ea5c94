"""The cache of loaded analyses: an in-process LRU of memory-mapped artifacts and their rendered answers.

An API process answers queries from the solver's ``Analysis`` read straight from its artifact buffer
(memory-mapped where the blob store allows); ``AnalysisCache`` keeps the most recently used ones, with the
responses already serialised for them (cage lists, the default picture), and counts hits and misses for
``/metrics``.
"""

from __future__ import annotations

import dataclasses
import math
import mmap
import threading
from collections import OrderedDict
from typing import Any

__all__ = ["Loaded", "AnalysisCache"]


@dataclasses.dataclass
class Loaded:
    """A loaded analysis, the buffer it reads from, and responses already serialised for it."""

    analysis: Any
    buffer: bytes | mmap.mmap
    rendered: dict[str, bytes] = dataclasses.field(default_factory=dict)
    checked_at: float = -math.inf  # time.monotonic() when its record was last seen ready


class AnalysisCache:
    """At most ``size`` loaded analyses by object id, least recently used evicted first (thread-safe)."""

    def __init__(self, size: int = 32) -> None:
        self.size = size
        self.hits = 0
        self.misses = 0
        self._entries: OrderedDict[str, Loaded] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, object_id: str) -> Loaded | None:
        """The cached entry (a hit), or None."""
        with self._lock:
            entry = self._entries.get(object_id)
            if entry is not None:
                self._entries.move_to_end(object_id)
                self.hits += 1
            return entry

    def add(self, object_id: str, entry: Loaded) -> Loaded:
        """Keep ``entry`` (a miss); the entry kept, which is an earlier one when another thread won."""
        with self._lock:
            self.misses += 1
            entry = self._entries.setdefault(object_id, entry)
            self._entries.move_to_end(object_id)
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        return entry

    def evict(self, object_id: str) -> None:
        with self._lock:
            self._entries.pop(object_id, None)
