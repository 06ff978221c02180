"""Heartbeat files: what the healthchecks of compose.yaml read, at no cost to anyone.

A service touches `$ALEX_HEALTH_DIR/<service>` from the loop that does its work, and
only while its bus session is up; its healthcheck is a shell one-liner that passes while
the file is younger than `MAX_AGE_S`. A service that is stuck (SIGSTOP, a deadlocked
loop) or has lost its router stops touching it, and turns unhealthy; a quiet system
spends a `utime` a second per service on it, where each probe of `alex health` was a
new Python process with a Zenoh session of its own. (`alex health` stays, as the
manual check over the bus.)

`ALEX_HEALTH_DIR` defaults to `/tmp/alex-health` (inside a container: its own);
the local launcher gives each run its own under its run directory.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path

HEALTH_DIR_ENV = "ALEX_HEALTH_DIR"
DEFAULT_HEALTH_DIR = "/tmp/alex-health"
INTERVAL_S = 1.0  # a beat touches the file at most this often
MAX_AGE_S = 5  # the healthcheck's bound on the file's age (whole seconds, as `stat`)

log = logging.getLogger(__name__)


def health_dir(env: Mapping[str, str] | None = None) -> Path:
    """The folder of the heartbeat files: `ALEX_HEALTH_DIR`, else the default."""
    env = os.environ if env is None else env
    return Path(env.get(HEALTH_DIR_ENV) or DEFAULT_HEALTH_DIR)


def heartbeat_path(service: str, env: Mapping[str, str] | None = None) -> Path:
    return health_dir(env) / service


def shell_check(service: str, max_age_s: int = MAX_AGE_S) -> str:
    """The healthcheck one-liner for `service` (sh and coreutils only), as compose.yaml
    writes it without its `$$` escapes: exit 0 while the file is younger than
    `max_age_s` seconds; a missing file counts as infinitely old."""
    path = f'"${{{HEALTH_DIR_ENV}:-{DEFAULT_HEALTH_DIR}}}/{service}"'
    return f"[ $(( $(date +%s) - $(stat -c %Y {path} 2>/dev/null || echo 0) )) -lt {max_age_s} ]"


class Heartbeat:
    """Touches the heartbeat file of `service`, at most once per `interval_s` of
    `clock`, while `connected()` says the bus session is up.

    Made at start-up, it removes a file left by an earlier run, so that nothing passes
    for healthy before this process has beaten once. A file that cannot be written is
    logged once and never stops the service."""

    def __init__(
        self,
        service: str,
        directory: Path | None = None,
        connected: Callable[[], bool] = lambda: True,
        clock: Callable[[], float] = time.monotonic,
        interval_s: float = INTERVAL_S,
    ) -> None:
        self.service = service
        self.path = (directory or health_dir()) / service
        self.connected = connected
        self.clock = clock
        self.interval_s = interval_s
        self.beats = 0  # how often the file was touched
        self._last: float | None = None
        self._failed = False
        self.clear()

    def beat(self) -> bool:
        """Touch the file if `interval_s` has passed since the last touch and the session
        is up; True when it touched it now. Cheap enough for every turn of a 20 Hz loop:
        in between it reads the clock only."""
        now = self.clock()
        if self._last is not None and now - self._last < self.interval_s:
            return False
        if not self.connected():
            self._last = None  # beat again as soon as the session is back
            return False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.touch()
        except OSError as err:
            if not self._failed:
                log.warning(
                    "heartbeat %s: cannot touch it (%s); healthchecks will fail", self.path, err
                )
            self._failed = True
            return False
        self._last, self._failed = now, False
        self.beats += 1
        return True

    def clear(self) -> None:
        """Remove the file (at start-up and on a clean stop): not healthy until a beat."""
        self._last = None
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass

    def pulse(self, stop: Callable[[float], bool], interval_s: float | None = None) -> None:
        """Beat until `stop(timeout)` (an Event's `wait`) returns True: for a service
        whose work has no loop of its own (callbacks only), from its main thread."""
        while True:
            self.beat()
            if stop(self.interval_s if interval_s is None else interval_s):
                break
        self.clear()


def for_service(
    service: str,
    connected: Callable[[], bool] = lambda: True,
    env: Mapping[str, str] | None = None,
) -> Heartbeat:
    """The heartbeat of `service` in `ALEX_HEALTH_DIR` (or the default folder)."""
    return Heartbeat(service, health_dir(env), connected)
