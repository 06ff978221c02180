"""Held keys in a browser to human tutor messages, as `alex teleop` does from a terminal.

A browser sees a key go down and up, so a command lasts only while its key is held:
the page repeats a held key every REPEAT_S and sends `release` on key-up, and a key not
repeated within HOLD_S counts as released too (a closed tab or a lost network cannot
leave the rover driving). While a key is held the current command goes out on
`alex/tutor/<effector>` (`source: "human"`) at `rate_hz`; with nothing held, nothing is
sent and the learners act on their own (the tutor's silence is the hand-over).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from alex_platform.bus import Bus
from services.tutor.human import COMMANDS, effector_values, publish_human

log = logging.getLogger(__name__)

HOLD_S = 0.6  # a key not repeated for this long is released
REPEAT_S = 0.2  # how often the page repeats a held key (it reads this from /api/config)


class UnknownCommand(ValueError):
    """A command name the page should never send."""


class HandTutor:
    """The commands held right now, and a thread publishing them."""

    def __init__(
        self,
        bus: Bus,
        prefix: str = "alex",
        rate_hz: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.bus, self.prefix, self.period, self.clock = bus, prefix, 1.0 / rate_hz, clock
        self._held: dict[str, tuple[tuple[float, ...], float]] = {}  # group -> values, last seen
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sent = 0

    def press(self, command: str) -> None:
        """`command` is held (again): one of COMMANDS."""
        if command not in COMMANDS:
            raise UnknownCommand(f"unknown command {command!r}; one of {', '.join(COMMANDS)}")
        group, values = COMMANDS[command]
        with self._lock:
            self._held[group] = (values, self.clock())

    def release(self, group: str | None = None) -> None:
        """Let go of the wheels, the door, or (None) both."""
        with self._lock:
            for g in [group] if group else list(self._held):
                self._held.pop(g, None)

    def held(self) -> dict[str, float]:
        """Per effector, the value held now (expired keys dropped)."""
        now = self.clock()
        with self._lock:
            for group in [g for g, (_, seen) in self._held.items() if now - seen > HOLD_S]:
                del self._held[group]
            out: dict[str, float] = {}
            for group, (values, _) in self._held.items():
                out.update(effector_values(group, values))
            return out

    def publish_once(self) -> int:
        """Send what is held now; returns how many messages went out."""
        values = self.held()
        publish_human(self.bus, self.prefix, values)
        self.sent += len(values)
        return len(values)

    def start(self) -> HandTutor:
        self._thread = threading.Thread(target=self._run, name="hand-tutor", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            try:
                self.publish_once()
            except Exception:  # a bus hiccup must not end teaching
                log.exception("publishing the held command failed")

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
