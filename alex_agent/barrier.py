"""Which tick an ALEX instance may act on: the lock-step barrier, without any bus.

Samples arrive one signal at a time, tagged with the world tick. Tick N is ready
when every expected signal (those of live, described sensors) has delivered tick N
and, if a tutor is present, the tutor's tick-N message has arrived; or when
`deadline_s` has passed since tick N's first sample. Older ticks are dropped once a
newer one is acted on, so a learner never goes back in time; a tick more than
`RESTART_GAP` behind the last one acted on means the clock restarted (a new world),
and the barrier follows it. At most `MAX_PENDING` ticks wait at once.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class _Pending:
    first_seen: float
    signals: set[str] = field(default_factory=set)
    tutor: bool = False
    tutor_value: float | None = None


RESTART_GAP = 100
MAX_PENDING = 64


class TickBarrier:
    def __init__(self, deadline_s: float = 0.5) -> None:
        self.deadline_s = deadline_s
        self.expected: set[str] = set()
        self.tutor_present = False
        self.done = -1
        self._pending: dict[int, _Pending] = {}

    def _entry(self, tick: int) -> _Pending | None:
        if tick < self.done - RESTART_GAP:
            # far behind what we acted on: the world restarted its clock (or a bogus
            # future tick was acted on): follow the new clock instead of ignoring it
            self._pending.clear()
            self.done = tick - 1
        if tick <= self.done:
            return None
        if tick not in self._pending and len(self._pending) >= MAX_PENDING:
            del self._pending[min(self._pending)]
        entry = self._pending.get(tick)
        if entry is None:
            entry = self._pending[tick] = _Pending(time.monotonic())
        return entry

    def sample(self, signal_id: str, tick: int) -> None:
        entry = self._entry(tick)
        if entry is not None:
            entry.signals.add(signal_id)

    def tutor(self, tick: int, value: float | None) -> None:
        entry = self._entry(tick)
        if entry is not None:
            entry.tutor, entry.tutor_value = True, value

    def next_ready(self) -> tuple[int, float | None] | None:
        """(tick, tutor value) of the oldest tick that may be acted on now, else None."""
        if not self._pending:
            return None
        tick = min(self._pending)
        entry = self._pending[tick]
        complete = self.expected <= entry.signals and (entry.tutor or not self.tutor_present)
        late = time.monotonic() - entry.first_seen >= self.deadline_s
        if not (complete or late):
            return None
        self.done = tick
        for old in [t for t in self._pending if t <= tick]:
            del self._pending[old]
        return tick, entry.tutor_value

    def wait_hint(self) -> float:
        """Seconds until the oldest pending tick's deadline (a cap for condition waits)."""
        if not self._pending:
            return self.deadline_s
        first = self._pending[min(self._pending)].first_seen
        return max(0.0, first + self.deadline_s - time.monotonic())
