"""Read-only views of a learner's tables: what the store, the diagnostics, tools and tests
read instead of the learner's privates (``Alex.signal_table``, ``Alex.agent_table``,
``Alex.demo_window``).

Arrays are non-writeable numpy views of the learner's own buffers (no copy): they show the
learner as it is until its next change, and a view taken before a signal or an agent row
was added may no longer follow the learner (take a new one after each step). Attribute
names are the tables' own (``AgentTable``, ``SignalTable``, ``DemoWindow``), so code that
reads a table reads its view the same way.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .agents import AgentTable
    from .signals import SignalTable
    from .window import DemoWindow


def read_only(a: np.ndarray) -> np.ndarray:
    """A non-writeable view of ``a`` (no copy)."""
    v = a.view()
    v.flags.writeable = False
    return v


@dataclass(frozen=True, slots=True)
class SignalTableView:
    """The signals in column order. ``lo`` / ``hi``: the declared range widened by every
    value seen (+inf / -inf before any); ``span``: ``max(hi - lo, span_floor)``; ``x`` /
    ``present``: the last observation read (NaN / False where absent)."""

    ids: tuple[str, ...]
    index: Mapping[str, int]
    declared_min: tuple[float | None, ...]
    declared_max: tuple[float | None, ...]
    lo: np.ndarray
    hi: np.ndarray
    span: np.ndarray
    x: np.ndarray
    present: np.ndarray

    @property
    def m(self) -> int:
        """Number of signals (columns)."""
        return len(self.ids)

    @classmethod
    def of(cls, sig: SignalTable) -> SignalTableView:
        return cls(
            tuple(sig.ids),
            MappingProxyType(sig.index),
            tuple(sig.declared_min),
            tuple(sig.declared_max),
            read_only(sig.lo),
            read_only(sig.hi),
            read_only(sig.span),
            read_only(sig.x),
            read_only(sig.present),
        )


@dataclass(frozen=True, slots=True)
class AgentTableView:
    """The living context agents, one row each (rows are not in id order: a removal moves
    the last row into the gap; ``row_of`` maps an id to its row). Per row (length ``n``):
    ``ids``, ``action``, ``utility``, ``n_valid``, ``n_right``, ``n_wrong``. Per signal and
    row (shape ``[m, n]``): bounds ``lo`` / ``hi`` (-inf / +inf when unbounded), AVT steps
    ``dlo`` / ``dhi`` and the last AVT feedback ``flo`` / ``fhi`` (``alex_agent.avt``),
    ``bounded`` (a finite side); ``n_bounded`` per row counts those signals.
    ``next_id``: the id the next new agent gets (ids are never reused)."""

    n: int
    m: int
    next_id: int
    row_of: Mapping[int, int]
    ids: np.ndarray
    action: np.ndarray
    utility: np.ndarray
    n_valid: np.ndarray
    n_right: np.ndarray
    n_wrong: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    dlo: np.ndarray
    dhi: np.ndarray
    flo: np.ndarray
    fhi: np.ndarray
    bounded: np.ndarray
    n_bounded: np.ndarray

    @classmethod
    def of(cls, ag: AgentTable) -> AgentTableView:
        n = ag.n
        rows = {
            f: read_only(getattr(ag, f)[:n])
            for f in ("ids", "action", "utility", "n_valid", "n_right", "n_wrong", "n_bounded")
        }
        bounds = {
            f: read_only(getattr(ag, f)[:, :n])
            for f in ("lo", "hi", "dlo", "dhi", "flo", "fhi", "bounded")
        }
        return cls(
            n=n, m=ag.m, next_id=ag.next_id, row_of=MappingProxyType(ag.row_of), **rows, **bounds
        )


@dataclass(frozen=True, slots=True)
class DemoWindowView:
    """The ring buffer of the last ``size`` demonstrations: per slot ``x[slot, m]`` (NaN =
    absent), ``present[slot, m]`` and ``action[slot]``. ``seq`` counts every demonstration
    pushed; ``count`` = min(seq, size) slots are filled; the last one went to slot
    ``(seq - 1) % size``."""

    size: int
    seq: int
    x: np.ndarray
    present: np.ndarray
    action: np.ndarray

    @property
    def count(self) -> int:
        return min(self.seq, self.size)

    def recent(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, present, action)`` of the last ``k`` demonstrations (ring order)."""
        if self.count <= k:
            c = self.count
            return self.x[:c], self.present[:c], self.action[:c]
        slots = np.sort((self.seq - 1 - np.arange(k)) % self.size)
        return self.x[slots], self.present[slots], self.action[slots]

    @classmethod
    def of(cls, win: DemoWindow) -> DemoWindowView:
        return cls(
            win.size, win.seq, read_only(win.x), read_only(win.present), read_only(win.action)
        )
