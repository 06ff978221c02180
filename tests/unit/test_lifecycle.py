"""The shutdown deadline: a clean-up that hangs still ends the process, promptly."""

from __future__ import annotations

import subprocess
import sys
import time

HANGING_CLEANUP = """
import logging, time
from services.common.lifecycle import shutdown_deadline
shutdown_deadline(0.3, logging.getLogger("t"))
time.sleep(30)  # a close() that never returns
"""


def test_a_hanging_cleanup_is_cut_short():
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-c", HANGING_CLEANUP], capture_output=True,
                          text=True, timeout=20)
    assert done.returncode == 0
    assert time.monotonic() - start < 10
    assert "shutdown did not finish in 0.3 s" in done.stderr


def test_a_cancelled_deadline_lets_the_process_finish_normally():
    code = ("import logging\nfrom services.common.lifecycle import shutdown_deadline\n"
            "shutdown_deadline(0.3, logging.getLogger('t')).cancel()\n"
            "import time; time.sleep(0.6); print('finished')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=20)
    assert (done.returncode, done.stdout.strip()) == (0, "finished")
