"""A few arrays kept by the bytes of what made them: the regressors a fit asks for again and
again (play outputs, creep filter states) while it varies only their weights."""
from __future__ import annotations

import numpy as np


class ArrayCache:
    """The last ``entries`` arrays (or tuples of arrays), each under a key of input arrays' bytes;
    arrays larger than ``max_cells`` are not kept. ``get`` and ``put`` hand out and store copies,
    so a caller's write never reaches the cache."""

    def __init__(self, entries: int = 4, max_cells: int = 1_000_000):
        self.entries = entries
        self.max_cells = max_cells          # 8 MB of floats
        self._store: dict = {}

    def key(self, cells: int, *arrays: np.ndarray):
        """The key of ``arrays`` (their float bytes), or None when an output of ``cells`` cells
        is too large to keep."""
        if cells > self.max_cells:
            return None
        return tuple(np.asarray(a, float).tobytes() for a in arrays)

    def get(self, key):
        hit = self._store.get(key) if key is not None else None
        return None if hit is None else _copy(hit)

    def put(self, key, value: np.ndarray) -> np.ndarray:
        """Keep a copy of ``value`` under ``key`` (the oldest entry goes when full); returns ``value``."""
        if key is not None:
            if len(self._store) >= self.entries:
                self._store.pop(next(iter(self._store)))
            self._store[key] = _copy(value)
        return value

    def clear(self) -> None:
        self._store.clear()


def _copy(value):
    return tuple(a.copy() for a in value) if isinstance(value, tuple) else value.copy()
