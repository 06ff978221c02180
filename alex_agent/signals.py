"""The signals a learner knows: column order, declared ranges, spans, observation parsing."""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Real
from typing import cast

import numpy as np

_INF = math.inf


MAX_MAGNITUDE = 1e12
"""Larger finite values are rejected: a span of 1e308 (or an overflowing width) would
normalise every real value of the signal to one point and poison the learner."""


class SignalTable:
    """Signal ids in column order (append-only) with their span.

    ``span(s)`` = ``max(hi - lo, floor)`` where ``[lo, hi]`` is the declared range widened by
    every value seen. ``read`` turns an observation into the per-step vectors the learner uses
    (preallocated; they are overwritten by the next call):

    - ``x``: value per column, NaN where absent;  ``present``: bool per column;
    - ``xa`` / ``xb``: x with absent columns at +inf / -inf, so that ``lo <= xa`` and
      ``xb <= hi`` hold for absent signals (an absent signal never invalidates an agent);
    - ``x0``: x with absent columns at 0; ``weight``: ``present / span``.
    """

    def __init__(self, floor: float) -> None:
        self.floor = floor
        self.ids: list[str] = []
        self.index: dict[str, int] = {}
        self.declared_min: list[float | None] = []
        self.declared_max: list[float | None] = []
        self.lo = np.empty(0)
        self.hi = np.empty(0)
        self.span = np.empty(0)
        self.changed: set[int] = set()
        self._keys: tuple[str, ...] | None = None  # the last observation's ids, for the fast path
        self._idx = np.empty(0, np.intp)
        self._alloc_vectors()

    @property
    def m(self) -> int:
        return len(self.ids)

    def _alloc_vectors(self) -> None:
        self._keys = None
        m = self.m
        self.x = np.full(m, np.nan)
        self.present = np.zeros(m, bool)
        self.xa = np.full(m, _INF)
        self.xb = np.full(m, -_INF)
        self.x0 = np.zeros(m)
        self.weight = np.zeros(m)
        self.inv_span = 1.0 / self.span if m else np.empty(0)

    def add(self, sid: str, lo: float | None = None, hi: float | None = None) -> int:
        """Append a column for ``sid`` (optional declared range) and return its index."""
        i = self.m
        self.ids.append(sid)
        self.index[sid] = i
        self.declared_min.append(lo)
        self.declared_max.append(hi)
        self.lo = np.append(self.lo, _INF if lo is None else lo)
        self.hi = np.append(self.hi, -_INF if hi is None else hi)
        self.span = np.append(self.span, self.floor)
        self._refresh_span(i)
        self._alloc_vectors()
        self.changed.add(i)
        return i

    def declare(self, i: int, lo: float, hi: float) -> None:
        """Record a declared range on column ``i`` and widen its span to cover it."""
        self.declared_min[i], self.declared_max[i] = lo, hi
        self.lo[i] = min(self.lo[i], lo)
        self.hi[i] = max(self.hi[i], hi)
        self._refresh_span(i)
        self._keys = None
        self.changed.add(i)

    def _refresh_span(self, i: int) -> None:
        width = self.hi[i] - self.lo[i]
        self.span[i] = width if math.isfinite(width) and width > self.floor else self.floor
        if i < len(self.inv_span):
            self.inv_span[i] = 1.0 / self.span[i]

    def degenerate(self) -> np.ndarray:
        """Bool per column: the span is still below the floor (seen once, no range)."""
        width = self.hi - self.lo
        return ~(np.isfinite(width) & (width >= self.floor))

    @staticmethod
    def check(observation: Mapping[str, object]) -> list[tuple[str, float]]:
        """Validate every value (finite real number, not bool) before anything changes."""
        items: list[tuple[str, float]] = []
        for sid, value in observation.items():
            t = type(value)
            v: float
            if t is float:  # (mypy does not narrow on ``t is``: the casts say what t said)
                v = cast(float, value)
            elif t is int:
                v = float(cast(int, value))
            elif (
                t is not bool
                and isinstance(value, Real | np.number)
                and not isinstance(value, np.bool_)
            ):
                v = float(value)
            else:
                raise ValueError(f"signal {sid!r}: value {value!r} is not a number")
            if v - v != 0.0 or type(sid) is not str or not -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE:
                if type(sid) is not str:
                    raise ValueError(f"signal id must be a str, got {sid!r}")
                if v - v == 0.0:
                    raise ValueError(f"signal {sid!r}: |{v!r}| exceeds {MAX_MAGNITUDE:g}")
                raise ValueError(f"signal {sid!r}: value {v!r} is not finite")
            items.append((sid, v))
        return items

    def load(self, observation: Mapping[str, object]) -> list[int]:
        """Validate ``observation`` and load it into the step vectors (ValueError, and no
        state changed, on a bad value). Returns the indices of signal columns added.

        Fast path: the same ids as the previous call (a sensor set that did not change) and
        every value a Python float: one vectorised check and scatter, no per-item work.
        """
        keys = tuple(observation)
        if keys != self._keys:
            return self._load_slow(keys, observation)
        values = list(observation.values())
        for v in values:
            if type(v) is not float:
                return self._load_slow(keys, observation)
        arr = np.array(values)
        if not np.isfinite(arr).all():
            return self._load_slow(keys, observation)  # raises with the offending id
        idx = self._idx
        lo, hi = self.lo[idx], self.hi[idx]
        out = (arr < lo) | (arr > hi)
        if out.any():
            self.lo[idx] = np.minimum(lo, arr)
            self.hi[idx] = np.maximum(hi, arr)
            for i in idx[out].tolist():
                self._refresh_span(i)
                self.changed.add(i)
            np.multiply(self.inv_span, self.present, out=self.weight)
        self.x[idx] = arr  # absent columns are those of the previous call: already set
        self.xa[idx] = arr
        self.xb[idx] = arr
        self.x0[idx] = arr
        return []

    def _load_slow(self, keys: tuple[str, ...], observation: Mapping[str, object]) -> list[int]:
        added = self.read(self.check(observation))
        self._keys = keys
        self._idx = np.array([self.index[k] for k in keys], dtype=np.intp)
        return added

    def read(self, items: list[tuple[str, float]]) -> list[int]:
        """Load checked ``items`` into the step vectors, adding unknown signals as columns.

        Returns the indices of the columns added (the caller appends agent columns).
        """
        added = [self.add(sid) for sid, _ in items if sid not in self.index]
        x, present, index = self.x, self.present, self.index
        x.fill(np.nan)
        present.fill(False)
        for sid, v in items:
            i = index[sid]
            x[i] = v
            present[i] = True
            if v < self.lo[i] or v > self.hi[i]:
                self.lo[i] = min(self.lo[i], v)
                self.hi[i] = max(self.hi[i], v)
                self._refresh_span(i)
                self.changed.add(i)
        np.copyto(self.xa, x)
        np.copyto(self.xb, x)
        np.copyto(self.x0, x)
        absent = ~present
        self.xa[absent] = _INF
        self.xb[absent] = -_INF
        self.x0[absent] = 0.0
        np.multiply(self.inv_span, present, out=self.weight)
        return added
