"""Process lifecycle shared by every service: logging, and a clean stop on SIGINT/SIGTERM."""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading


def setup_logging(name: str) -> logging.Logger:
    """The service's logger. A service that cannot reach its router (`BusUnreachable`:
    none listening, or credentials refused) logs why in one line and exits with status 2,
    with no traceback; a supervisor (compose's restart policy) tries it again."""
    level = os.environ.get("ALEX_LOG_LEVEL", "INFO").upper()
    logging.basicConfig(level=level, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    log = logging.getLogger(name)
    default_hook = sys.excepthook

    def unreachable_in_one_line(kind, value, traceback) -> None:
        from services.common.zenoh_bus import BusUnreachable

        if not issubclass(kind, BusUnreachable):
            default_hook(kind, value, traceback)
            return
        log.error("%s", value)
        sys.exit(2)

    sys.excepthook = unreachable_in_one_line
    return log


def stop_event() -> threading.Event:
    """An event set by SIGINT or SIGTERM. The main thread waits on it; Zenoh callbacks
    keep running on their own threads until the service closes its bus."""
    event = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        event.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return event


def shutdown_deadline(seconds: float, log: logging.Logger) -> threading.Timer:
    """Bound the clean-up after a stop: if closing (threads, the Zenoh session) has not
    finished in `seconds`, log it and exit at once, as a supervisor's SIGKILL would.
    Only for processes whose state is safe at any instant (devices hold none)."""
    def give_up() -> None:
        # no logging here: the stuck thread may hold a handler's lock
        os.write(2, f"{log.name}: shutdown did not finish in {seconds:.1f} s; exiting now\n"
                 .encode())
        os._exit(0)

    timer = threading.Timer(seconds, give_up)
    timer.daemon = True
    timer.start()
    return timer
