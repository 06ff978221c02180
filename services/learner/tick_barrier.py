"""Which tick an ALEX instance may act on, and what it saw then: the lock-step barrier.

Samples arrive one device at a time (a sensor's every signal of a tick in one message),
tagged with the world tick; the barrier keeps each tick's values apart, so the learner
observes exactly what the sensors read at tick N, not whatever arrived last. Tick N is
ready when every expected device (the live, described sensors, each from the first tick
that starts after it was described: a sensor that joins in the middle of a tick is not
waited for on that tick) has delivered its tick-N sample and, if a tutor is present, the
tutor's tick-N message has arrived. A device's sample counts whole, with whichever
signals it carries. A missing sample is waited for `deadline_s`, a missing tutor message
`tutor_deadline_s` (longer: a tutor that is present promises one message per tick, and a
demonstration tick acted on without it would be an autonomous tick), both counted from
tick N's first message. Older ticks are dropped once a newer one is acted on, so a
learner never goes back in time; a tick more than `RESTART_GAP` behind the last one
acted on means the clock restarted (a new world), and the barrier follows it. At most
`MAX_PENDING` ticks wait at once. Deadlines are read on `clock` (monotonic seconds): the
live learner's own, or a recording's log time when `alex relearn` replays one offline.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class _Pending:
    first_seen: float
    values: dict[str, float] = field(default_factory=dict)  # signal id -> value
    devices: set[str] = field(default_factory=set)  # whose sample of this tick arrived
    tutor: bool = False
    tutor_value: float | None = None


@dataclass(frozen=True)
class Ready:
    """A tick to act on: its tutor value, the values read at that tick (by signal id),
    the devices whose sample of that tick arrived, and what was late."""

    tick: int
    tutor_value: float | None
    values: dict[str, float]
    devices: frozenset[str] = frozenset()
    signals_late: bool = False  # released by the deadline with expected devices missing
    tutor_late: bool = False  # released with the present tutor's message missing


RESTART_GAP = 100
MAX_PENDING = 64


class TickBarrier:
    def __init__(
        self,
        deadline_s: float = 0.5,
        tutor_deadline_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.clock = clock
        self.deadline_s = deadline_s
        self.tutor_deadline_s = max(deadline_s, tutor_deadline_s or deadline_s)
        self._since: dict[str, int] = {}  # expected device -> the first tick it binds
        self._newest = -1  # the newest tick any message named
        self.tutor_present = False
        self.done = -1
        self._pending: dict[int, _Pending] = {}

    @property
    def expected(self) -> set[str]:
        return set(self._since)

    def expect(self, devices) -> None:
        """Wait for these devices from the first tick that starts after this call: a
        sensor described in the middle of tick N joins at N + 1, one described while the
        world waits between ticks joins at the next tick."""
        for device in devices:
            self._since.setdefault(device, self._newest + 1)

    def forget(self, devices) -> None:
        for device in devices:
            self._since.pop(device, None)

    def _entry(self, tick: int) -> _Pending | None:
        if tick < self.done - RESTART_GAP:
            # far behind what we acted on: the world restarted its clock (or a bogus
            # future tick was acted on): follow the new clock instead of ignoring it
            self._pending.clear()
            self.done = self._newest = tick - 1
            self._since = dict.fromkeys(self._since, tick)  # bound again by the new clock
        self._newest = max(self._newest, tick)
        if tick <= self.done:
            return None
        if tick not in self._pending and len(self._pending) >= MAX_PENDING:
            del self._pending[min(self._pending)]
        entry = self._pending.get(tick)
        if entry is None:
            entry = self._pending[tick] = _Pending(self.clock())
        return entry

    def sample(self, device: str, tick: int, values: dict[str, float] | None = None) -> None:
        """Device `device`'s sample of tick `tick`: its values by signal id."""
        entry = self._entry(tick)
        if entry is not None:
            entry.devices.add(device)
            entry.values.update(values or {})

    def tutor(self, tick: int, value: float | None) -> None:
        entry = self._entry(tick)
        if entry is not None:
            entry.tutor, entry.tutor_value = True, value

    def _missing(self, tick: int, entry: _Pending) -> tuple[bool, bool]:
        """Whether tick `tick` still lacks an expected device, and the present tutor."""
        signals = any(since <= tick and d not in entry.devices for d, since in self._since.items())
        return signals, self.tutor_present and not entry.tutor

    def due(self) -> bool:
        """Whether `next_ready` would release the oldest pending tick now, before any
        deadline: it holds every expected device and the present tutor's message."""
        if not self._pending:
            return False
        tick = min(self._pending)
        return not any(self._missing(tick, self._pending[tick]))

    def next_ready(self) -> Ready | None:
        """The oldest tick that may be acted on now, else None."""
        if not self._pending:
            return None
        tick = min(self._pending)
        entry = self._pending[tick]
        age = self.clock() - entry.first_seen
        signals_missing, tutor_missing = self._missing(tick, entry)
        if signals_missing and age < self.deadline_s:
            return None
        if tutor_missing and age < self.tutor_deadline_s:
            return None
        self.done = tick
        for old in [t for t in self._pending if t <= tick]:
            del self._pending[old]
        return Ready(
            tick,
            entry.tutor_value,
            entry.values,
            frozenset(entry.devices),
            signals_missing,
            tutor_missing,
        )

    def wait_hint(self) -> float:
        """Seconds until the oldest pending tick's next deadline (a cap for condition waits)."""
        if not self._pending:
            return self.deadline_s
        first = self._pending[min(self._pending)].first_seen
        remaining = first + self.deadline_s - self.clock()
        if remaining <= 0:
            remaining = first + self.tutor_deadline_s - self.clock()
        return max(0.0, remaining)
