"""A memo of results of a pure, costly computation, keyed by a digest of its inputs.

:func:`digest` hashes numbers and arrays exactly (their bytes: two inputs share a key only when
every bit agrees) with BLAKE2b; :class:`Memo` keeps the results of the last ``size`` keys used,
thread-safe (a campaign's threads share one process's memo).  What is kept must be what
computing afresh gives, bit for bit: the memo changes the time, never a number.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

__all__ = ["Memo", "digest"]


def digest(*items) -> bytes:
    """A 32-byte BLAKE2b digest of ``items``: arrays (and lists of numbers) by their float64
    bytes, anything else by its ``repr`` (exact for floats, strings, tuples, booleans, None)."""
    h = hashlib.blake2b(digest_size=32)
    for item in items:
        h.update(b"|")
        if isinstance(item, (np.ndarray, list)):
            a = np.ascontiguousarray(item, dtype=float)
            h.update(repr(a.shape).encode())
            h.update(a.tobytes())
        else:
            h.update(repr(item).encode())
    return h.digest()


class Memo:
    """The results of the last ``size`` keys (least recently used out)."""

    def __init__(self, size: int):
        self.size = int(size)
        self._items: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: bytes) -> Any | None:
        """The result kept under ``key`` (now the most recently used), or None."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def put(self, key: bytes, value: Any) -> None:
        """Keep ``value`` under ``key``."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
