"""The stop signal and the shutdown deadline: a SIGTERM is never lost, whatever the main
thread holds when it lands, and a clean-up that hangs still ends the process, promptly."""

from __future__ import annotations

import os
import subprocess
import sys
import time

HANGING_CLEANUP = """
import logging, time
from alex_platform.lifecycle import shutdown_deadline
shutdown_deadline(0.3, logging.getLogger("t"))
time.sleep(30)  # a close() that never returns
"""


def test_a_hanging_cleanup_is_cut_short():
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", HANGING_CLEANUP], capture_output=True, text=True, timeout=20
    )
    assert done.returncode == 0
    assert time.monotonic() - start < 10
    assert "shutdown did not finish in 0.3 s" in done.stderr


def test_a_cancelled_deadline_lets_the_process_finish_normally():
    code = (
        "import logging\nfrom alex_platform.lifecycle import shutdown_deadline\n"
        "shutdown_deadline(0.3, logging.getLogger('t')).cancel()\n"
        "import time; time.sleep(0.6); print('finished')"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=20)
    assert (done.returncode, done.stdout.strip()) == (0, "finished")


# SIGTERM lands while the main thread holds the stop event's own lock, as it does for a
# few bytecodes on its way into `stop.wait()`. A handler that calls `event.set()` itself
# would wait for that lock forever (CI saw a device hang like this, 2026-12-14).
SIGNAL_INSIDE_WAIT = """
import os, signal
from alex_platform.lifecycle import stop_event
stop = stop_event()
with stop._cond:
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(1000):  # bytecodes: the Python-level handler runs here
        pass
print("stopped" if stop.wait(5.0) else "lost")
"""


def test_a_sigterm_landing_inside_wait_still_stops_the_process():
    done = subprocess.run(
        [sys.executable, "-c", SIGNAL_INSIDE_WAIT], capture_output=True, text=True, timeout=20
    )
    assert (done.returncode, done.stdout.strip()) == (0, "stopped"), done.stderr


def test_sigint_and_sigterm_both_set_the_stop_event():
    for name in ("SIGINT", "SIGTERM"):
        code = (
            "import os, signal\nfrom alex_platform.lifecycle import stop_event\n"
            f"stop = stop_event()\nos.kill(os.getpid(), signal.{name})\n"
            "print(stop.wait(5.0))"
        )
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=20
        )
        assert (done.returncode, done.stdout.strip()) == (0, "True"), (name, done.stderr)


def test_a_hanging_cleanup_is_cut_short_with_stderr_gone():
    """The failsafe's one line to stderr raising (its reader gone) must not stop the exit."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has gone: writing raises BrokenPipeError
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", HANGING_CLEANUP],
        stdout=subprocess.DEVNULL,
        stderr=write_end,
        timeout=20,
    )
    os.close(write_end)
    assert done.returncode == 0
    assert time.monotonic() - start < 10
