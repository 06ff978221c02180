"""The learners' panel, kept between queries so that a slow learner is shown stale, not gone.

Each round asks every learner for its stats, relevance and ambiguity
(`LearnerQueries.learners`). A learner that answers has its row replaced (a part that
timed out, relevance or ambiguity, keeps its last value); one that does not (its query
timed out under load, or it is gone) keeps its last row, marked `stale` with its `age`,
while its liveliness token says it is alive, and for DROP_S otherwise. The page greys a
stale row instead of emptying the panel.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from services.dashboard.queries import LearnerQueries

log = logging.getLogger(__name__)
EVERY_S = 2.0  # seconds between rounds of learner queries while a page is watching
TIMEOUT_S = 0.5  # per query of a round
DROP_S = 20.0  # a row with no answer and no token this long is dropped


class LearnerPanel:
    """The rows of the latest rounds, a round every EVERY_S while anyone watches."""

    def __init__(
        self,
        queries: LearnerQueries,
        alive: Callable[[], list[str]],
        clock: Callable[[], float] = time.monotonic,
        every: float = EVERY_S,
        timeout: float = TIMEOUT_S,
    ) -> None:
        """`alive()`: the learners whose liveliness token is up."""
        self.queries, self.alive = queries, alive
        self.clock, self.every, self.timeout = clock, every, timeout
        self._rows: dict[str, tuple[dict, float]] = {}  # effector -> its row, when answered
        self._round: float | None = None  # when the latest round started
        self._lock = threading.Lock()
        self.rounds = 0  # rounds done: the page is told when it changes
        self._watchers = 0
        self._wake = threading.Condition(self._lock)
        self._stop = False
        self._thread: threading.Thread | None = None

    def refresh(self) -> None:
        """One round: ask every learner, keep what did not answer."""
        started = self.clock()
        answered = self.queries.learners(self.timeout)
        now = self.clock()
        alive = set(self.alive())
        with self._lock:
            for row in answered:
                before = self._rows.get(row["effector"], ({}, now))[0]
                for part in ("relevance", "ambiguity"):  # a part that timed out: the last
                    if part not in row and part in before:
                        row[part] = before[part]
                self._rows[row["effector"]] = (row, now)
            for effector, (_, at) in list(self._rows.items()):
                if effector not in alive and now - at > DROP_S:
                    del self._rows[effector]
            self._round = started
            self.rounds += 1

    def view(self) -> dict:
        """The rows, each with `age` (seconds since it answered) and `stale` (it did not
        answer the latest round); `age` of the round itself (None before any)."""
        now = self.clock()
        with self._lock:
            latest = self._round
            rows = [
                {**row, "age": round(now - at, 1), "stale": latest is not None and at < latest}
                for _, (row, at) in sorted(self._rows.items())
            ]
            age = None if self._round is None else round(now - self._round, 1)
            return {"learners": rows, "age": age, "rounds": self.rounds}

    # --- a round every `every` seconds while at least one page watches -------------
    def watch(self) -> None:
        with self._lock:
            self._watchers += 1
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._run, name="dashboard-learners", daemon=True
                )
                self._thread.start()
            self._wake.notify_all()

    def unwatch(self) -> None:
        with self._lock:
            self._watchers -= 1

    def _run(self) -> None:
        while True:
            with self._lock:
                while self._watchers <= 0 and not self._stop:
                    self._wake.wait()
                if self._stop:
                    return
            try:
                self.refresh()
            except Exception:  # a bus hiccup must not end the panel
                log.exception("asking the learners failed")
            with self._lock:
                if self._wake.wait_for(lambda: self._stop, self.every):
                    return

    def close(self) -> None:
        with self._lock:
            self._stop = True
            self._wake.notify_all()
        if self._thread is not None:
            self._thread.join(2.0)
