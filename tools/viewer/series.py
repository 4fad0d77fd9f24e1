"""A growable, time-ordered table of float rows, looked up by time.

Both the replay (every recorded message) and the live view (the latest sample per
key, a few times a second) append into :class:`Series`; the scene then asks for
"the row at time t" or "the rows between t0 and t1".
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np


class Series:
    """Rows ``(t, c_1, ..., c_k)`` of float64 in non-decreasing ``t`` (seconds).

    :meth:`append` ignores a row older than the last one (a late sample would break
    the binary search); equal times are kept. Readers get copies-free views that stay
    valid while the writer appends (the buffer is replaced, never resized in place).
    """

    def __init__(self, width: int, *, capacity: int = 256) -> None:
        if width < 1:
            raise ValueError(f"a series needs at least one column besides t, got width={width}")
        self.width = width
        self._buf = np.empty((max(1, capacity), width + 1))
        self._n = 0
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return self._n

    def append(self, t: float, values: Sequence[float]) -> bool:
        """Add one row at time ``t`` (s); return False (and drop it) if ``t`` is older."""
        if len(values) != self.width:
            raise ValueError(f"row has {len(values)} values, the series has {self.width} columns")
        with self._lock:
            if self._n and t < self._buf[self._n - 1, 0]:
                return False
            if self._n == len(self._buf):
                grown = np.empty((2 * len(self._buf), self.width + 1))
                grown[: self._n] = self._buf[: self._n]
                self._buf = grown
            self._buf[self._n, 0] = t
            self._buf[self._n, 1:] = values
            self._n += 1
            return True

    @property
    def rows(self) -> np.ndarray:
        """All rows, shape (n, 1 + width); a view, do not modify."""
        return self._buf[: self._n]

    @property
    def t(self) -> np.ndarray:
        """The times (s), shape (n,)."""
        return self._buf[: self._n, 0]

    def index_at(self, t: float) -> int:
        """Index of the last row with time <= ``t``, or -1 if there is none."""
        return int(np.searchsorted(self.t, t, side="right")) - 1

    def at(self, t: float) -> np.ndarray | None:
        """The last row with time <= ``t`` (shape (1 + width,)), or None."""
        i = self.index_at(t)
        return None if i < 0 else self._buf[i]

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Rows with ``t0 <= time <= t1``, shape (m, 1 + width)."""
        ts = self.t
        lo = int(np.searchsorted(ts, t0, side="left"))
        hi = int(np.searchsorted(ts, t1, side="right"))
        return self._buf[lo:hi]

    @property
    def span(self) -> tuple[float, float] | None:
        """(first, last) time, or None when empty."""
        if not self._n:
            return None
        return float(self._buf[0, 0]), float(self._buf[self._n - 1, 0])


class Stamped:
    """Objects (scans, GP point sets) in non-decreasing time, looked up like :class:`Series`."""

    def __init__(self) -> None:
        self._t: list[float] = []
        self._items: list[object] = []
        self._t_arr = np.zeros(0)

    def __len__(self) -> int:
        return len(self._items)

    def append(self, t: float, item: object) -> bool:
        """Add ``item`` at ``t`` (s); an item older than the last one is dropped (False)."""
        if self._t and t < self._t[-1]:
            return False
        self._t.append(t)
        self._items.append(item)
        return True

    def at(self, t: float) -> tuple[float, object] | None:
        """(time, item) of the last item with time <= ``t``, or None."""
        if len(self._t_arr) != len(self._t):
            self._t_arr = np.asarray(self._t, dtype=np.float64)
        i = int(np.searchsorted(self._t_arr, t, side="right")) - 1
        return None if i < 0 else (self._t[i], self._items[i])

    def latest(self) -> tuple[float, object] | None:
        """(time, item) of the newest item, or None."""
        return (self._t[-1], self._items[-1]) if self._items else None

    def keep_last(self, n: int) -> None:
        """Forget all but the newest ``n`` items (the live view keeps few)."""
        if len(self._items) > n:
            del self._t[:-n]
            del self._items[:-n]
            self._t_arr = np.zeros(0)
