"""Process lifecycle shared by every service: logging, and a clean stop on SIGINT, SIGTERM
or SIGHUP, or when the launcher that started it in the foreground is gone."""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from types import TracebackType


def setup_logging(name: str) -> logging.Logger:
    """The service's logger. A service that cannot reach its router (`BusUnreachable`:
    none listening, or credentials refused) logs why in one line and exits with status 2,
    with no traceback; a supervisor (compose's restart policy) tries it again."""
    level = os.environ.get("ALEX_LOG_LEVEL", "INFO").upper()
    logging.basicConfig(
        level=level, stream=sys.stderr, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    log = logging.getLogger(name)
    default_hook = sys.excepthook

    def unreachable_in_one_line(
        kind: type[BaseException], value: BaseException, traceback: TracebackType | None
    ) -> None:
        from alex_platform.bus import BusUnreachable

        if not issubclass(kind, BusUnreachable):
            default_hook(kind, value, traceback)
            return
        log.error("%s", value)
        sys.exit(2)

    sys.excepthook = unreachable_in_one_line
    return log


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# Set by a launcher for the children it supervises in the foreground: the pid they must
# not outlive. A child re-parented (its launcher was SIGKILLed) stops as on SIGTERM.
PARENT_PID_ENV = "ALEX_PARENT_PID"
PARENT_POLL_S = 0.25
_stop: threading.Event | None = None
_watching_parent = False


def stop_event() -> threading.Event:
    """An event set by SIGINT, SIGTERM or SIGHUP, the same one however often it is asked
    for; also set once the pid in `ALEX_PARENT_PID` is no longer this process's parent
    (`sigterm_self_when_orphaned`).
    The main thread waits on it; Zenoh callbacks keep running on their own threads until
    the service closes its bus.

    The signal never sets the event from a Python handler. Python runs such a handler on
    the main thread between two bytecodes, which may be while that thread holds the
    event's own lock on its way into `wait()`; `set()` there would wait for that lock
    forever. Instead the interpreter's C handler writes the signal's number to a pipe
    (`signal.set_wakeup_fd`) and a watcher thread sets the event."""
    global _stop
    if _stop is not None:
        return _stop
    if threading.current_thread() is not threading.main_thread():
        raise RuntimeError("stop_event() belongs to the main thread (signals go there)")
    event = threading.Event()
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)

    def watch() -> None:
        while True:
            if any(number in _STOP_SIGNALS for number in os.read(read_fd, 64)):
                event.set()

    threading.Thread(target=watch, daemon=True, name="stop-signal").start()
    signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    for number in _STOP_SIGNALS:
        signal.signal(number, _written_to_the_wakeup_pipe)
    sigterm_self_when_orphaned()  # its SIGTERM then sets the event, like any other
    _stop = event
    return event


def supervising_parent() -> int | None:
    """The launcher's pid from `ALEX_PARENT_PID`, or None when unset or not a pid."""
    raw = os.environ.get(PARENT_PID_ENV, "")
    return int(raw) if raw.isdigit() and int(raw) > 1 else None


def sigterm_self_when_orphaned() -> None:
    """Once the pid in `ALEX_PARENT_PID` is no longer this process's parent (it ended, and
    the kernel gave this process to another), send itself SIGTERM, from one watcher thread
    however often it is asked for: a service's stop event and a command's Ctrl-C path both
    take that as their stop."""
    global _watching_parent
    parent = supervising_parent()
    if parent is None or _watching_parent:
        return
    _watching_parent = True

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        logging.getLogger(__name__).warning("launcher (pid %d) is gone; stopping", parent)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _written_to_the_wakeup_pipe(_signum: int, _frame: object) -> None:
    """Replaces the default action (exit, or KeyboardInterrupt); the watcher acts."""


def shutdown_deadline(seconds: float, log: logging.Logger) -> threading.Timer:
    """Bound the clean-up after a stop: if closing (threads, the Zenoh session) has not
    finished in `seconds`, log it and exit at once, as a supervisor's SIGKILL would.
    Only for processes whose state is safe at any instant (devices hold none)."""

    def give_up() -> None:
        # no logging here: the stuck thread may hold a handler's lock; and the exit must
        # not depend on stderr, whose reader may be gone (a broken pipe)
        try:
            os.write(
                2, f"{log.name}: shutdown did not finish in {seconds:.1f} s; exiting now\n".encode()
            )
        except OSError:
            pass
        finally:
            os._exit(0)

    timer = threading.Timer(seconds, give_up)
    timer.daemon = True
    timer.start()
    return timer
