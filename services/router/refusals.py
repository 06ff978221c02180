"""Refused sessions, in the router's own log.

Zenoh refuses a session whose login is missing or wrong while it sets the link up, and
tells no one but its own tracing log, at debug level: no callback, no admin-space entry
(zenoh-python 1.x). So the router turns on that much of Zenoh's log (the accepted TCP
and TLS links, which name the peer, and the login check), has it written into a pipe on
its fd 1 (Zenoh logs to stdout) that a thread reads, and logs each refusal as one line of its own:

    WARNING router: refused a session from 127.0.0.1:52578: no login (1 so far)

Python's own stdout keeps the original descriptor. Zenoh's other lines are dropped
unless RUST_LOG asks for them: then Zenoh logs what RUST_LOG says (refusals show only if
it enables the targets of FILTER) and every line of it is passed on.

The peer is matched to its refusal by Zenoh's thread: the login check runs on the thread
that accepted the link, so the address named is the last one that thread accepted. With
connections accepted on one thread at once, it can name another of them (best effort).
"""

from __future__ import annotations

import logging
import os
import re
import sys
import threading

FILTER = ",".join(
    (
        "off",
        "zenoh_link_tcp::unicast=debug",
        "zenoh_link_tls::unicast=debug",
        "zenoh_transport::unicast::establishment::accept=debug",
    )
)
# what Zenoh's login check says (ext/auth/usrpwd.rs), and what it means
REASONS = {
    "Expected extension": "no login",
    "Invalid user": "a login it does not know",
    "Invalid password": "a wrong password",
}
ANSI = re.compile(r"\x1b\[[0-9;]*m")
ACCEPTED = re.compile(r"Accepted \w+ connection on \S+: (\S+)")
THREAD = re.compile(r"ThreadId\((\d+)\)")


class Refusals:
    """Reads Zenoh's log lines; logs and counts each refused session."""

    def __init__(self, log: logging.Logger) -> None:
        self.log = log
        self.count = 0
        self._peer: dict[str, str] = {}  # Zenoh's thread -> the peer it accepted last

    def feed(self, line: str) -> str | None:
        """Take one line of Zenoh's log; the refusal it reports, or None."""
        text = ANSI.sub("", line)
        found = THREAD.search(text)
        thread = found.group(1) if found else ""
        accepted = ACCEPTED.search(text)
        if accepted:  # the login check runs next, on the thread that accepted the link
            self._peer[thread] = accepted.group(1).rstrip(".")
            return None
        if "UsrPwd" not in text:
            return None
        reason = next((why for said, why in REASONS.items() if said in text), None)
        if reason is None:
            return None
        self.count += 1
        peer = self._peer.pop(thread, "an address Zenoh did not log")
        refusal = f"refused a session from {peer}: {reason}"
        self.log.warning("%s (%d so far)", refusal, self.count)
        return refusal


def watch(log: logging.Logger) -> Refusals:
    """Turn Zenoh's log of links and logins on, into a pipe on fd 1 read by a thread.
    Call before the first Zenoh session (Python's stdout moves to a copy of the
    original fd 1 here)."""
    import zenoh

    refusals = Refusals(log)
    passed_on = bool(os.environ.get("RUST_LOG"))  # the user's own filter: show it all
    sys.stdout.flush()
    original = os.dup(1)
    read, write = os.pipe()
    os.dup2(write, 1)
    os.close(write)
    sys.stdout = open(original, "w", buffering=1, errors="replace")  # noqa: SIM115
    zenoh.init_log_from_env_or(FILTER)

    def pump() -> None:
        # it must keep reading: a full pipe would block Zenoh's logging, and the router
        passing_on = passed_on
        with open(read, errors="replace") as lines:
            for line in lines:
                try:
                    refusals.feed(line)
                except Exception:  # noqa: BLE001 - a line it cannot read never stops it
                    log.exception("could not read Zenoh's log line %r", line[:200])
                if passing_on:
                    try:
                        sys.stdout.write(line)
                    except (OSError, ValueError) as err:  # stdout gone: keep draining
                        passing_on = False
                        log.warning("Zenoh's log is no longer passed on: %s", err)

    threading.Thread(target=pump, name="zenoh-log", daemon=True).start()
    return refusals
