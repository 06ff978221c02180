"""The window of recent demonstrations shared by reduction evidence and the diagnostics."""

from __future__ import annotations

import numpy as np

_BLOCK = 2048  # rows x signals left below which the rest is checked at once


class DemoWindow:
    """Ring buffer of the last ``size`` demonstrations: values ``x[k, m]`` (NaN exactly where
    a signal was absent: the learner takes finite values only),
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
        self.x[slot] = np.where(present, x, np.nan)  # the row filters below rely on it
        self.present[slot] = present
        self.action[slot] = action
        self.seq += 1
        self.changed.add(slot)

    def view(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, present, action)`` of the filled slots (ring order, not time order)."""
        k = self.count
        return self.x[:k], self.present[:k], self.action[:k]

    def recent_slots(self, k: int) -> np.ndarray:
        """The slots of the last ``k`` demonstrations, ascending (the rows :meth:`recent`
        gives, without copying them)."""
        if self.count <= k:
            return np.arange(self.count)
        return np.sort((self.seq - 1 - np.arange(k)) % self.size)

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


def rows_within(
    x: np.ndarray, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, signals: np.ndarray
) -> np.ndarray:
    """The ``rows`` of ``x`` within ``[lo, hi]`` on each of ``signals``, a signal absent
    (NaN) failing it: one signal at a time, on the rows still left, so that a narrow box
    costs a few passes over ever fewer rows (give the most selective signals first); the
    last rows on the remaining signals at once."""
    return _filter(x, rows, lo, hi, signals, absent_passes=False)


def rows_inside(
    x: np.ndarray, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, signals: np.ndarray
) -> np.ndarray:
    """As :func:`rows_within`, an absent signal passing (as :func:`inside` has it)."""
    return _filter(x, rows, lo, hi, signals, absent_passes=True)


def _filter(
    x: np.ndarray,
    rows: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    signals: np.ndarray,
    absent_passes: bool,
) -> np.ndarray:
    def keep(v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ok: np.ndarray = ~((v < a) | (v > b)) if absent_passes else (v >= a) & (v <= b)
        return ok

    left = signals.size
    for i, s in enumerate(signals.tolist()):
        if rows.size * (left - i) <= _BLOCK:
            rest = signals[i:]
            v = x[rows][:, rest]  # rows, then columns: cheaper than np.ix_
            kept: np.ndarray = rows[keep(v, lo[rest], hi[rest]).all(axis=1)]
            return kept
        v = x[:, s][rows]  # a column view, then one gather: cheaper than x[rows, s]
        rows = rows[keep(v, lo[s], hi[s])]
    return rows
