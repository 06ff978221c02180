"""The window of recent demonstrations shared by reduction evidence and the diagnostics."""

from __future__ import annotations

import numpy as np


class DemoWindow:
    """Ring buffer of the last ``size`` demonstrations: values ``x[k, m]`` (NaN = absent),
    ``present[k, m]`` and ``action[k]``. ``seq`` counts every push; ``changed`` holds the
    slots written since the store last drained it.
    """

    def __init__(self, size: int, m: int = 0) -> None:
        self.size = size
        self.seq = 0
        self.x = np.full((size, m), np.nan)
        self.present = np.zeros((size, m), bool)
        self.action = np.zeros(size)
        self.changed: set[int] = set()

    @property
    def count(self) -> int:
        return min(self.seq, self.size)

    def add_column(self) -> None:
        self.x = np.concatenate([self.x, np.full((self.size, 1), np.nan)], axis=1)
        self.present = np.concatenate([self.present, np.zeros((self.size, 1), bool)], axis=1)

    def push(self, x: np.ndarray, present: np.ndarray, action: float) -> None:
        slot = self.seq % self.size
        self.x[slot] = x
        self.present[slot] = present
        self.action[slot] = action
        self.seq += 1
        self.changed.add(slot)

    def view(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, present, action)`` of the filled slots (ring order, not time order)."""
        k = self.count
        return self.x[:k], self.present[:k], self.action[:k]

    def recent(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, present, action)`` of the last ``k`` demonstrations (ring order); the
        whole :meth:`view` when it holds no more than ``k``."""
        if self.count <= k:
            return self.view()
        slots = np.sort((self.seq - 1 - np.arange(k)) % self.size)
        return self.x[slots], self.present[slots], self.action[slots]


def inside(x: np.ndarray, present: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Bool per demonstration row of ``x``: inside box ``[lo, hi]`` on every signal it has."""
    held: np.ndarray = (((x >= lo) & (x <= hi)) | ~present).all(axis=1)
    return held
