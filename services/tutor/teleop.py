"""`alex teleop`: drive the rover by hand from a terminal, as a human tutor.

Arrow keys choose one of a few discrete wheel commands, held until the next key
(a terminal cannot tell a held key from repeats); space stops; `o` / `c` open and
close the door; `q` quits. The command is published on `alex/tutor/<effector>` at
10 Hz with `source="human"`: with learners attached, these override ALEX and are
demonstrations; without, the effectors apply them directly. Run the virtual tutor
in `silent` mode (or not at all) while a person teaches.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import tty

from schemas.actions import TutorAction
from schemas.keyspace import key
from services.common.bus import Bus
from services.common.messaging import publish

KEYS: dict[str, tuple[float, float] | str] = {
    "\x1b[A": (100.0, 100.0),   # up: forward
    "\x1b[B": (-50.0, -50.0),   # down: back
    "\x1b[D": (-50.0, 50.0),    # left: spin left
    "\x1b[C": (50.0, -50.0),    # right: spin right
    "w": (100.0, 100.0), "s": (-50.0, -50.0), "a": (-50.0, 50.0), "d": (50.0, -50.0),
    "e": (100.0, 50.0), "z": (50.0, 100.0),  # arcs: right, left
    " ": (0.0, 0.0),
    "o": "open", "c": "close", "q": "quit",
}
HELP = ("arrows/wasd: drive   z/e: arc left/right   space: stop   o/c: open/close door   "
        "q: quit")


class Teleop:
    """Key presses to tutor commands; `publish` sends the current one."""

    def __init__(self, bus: Bus, prefix: str = "alex") -> None:
        self.bus, self.prefix = bus, prefix
        self.wheels = (0.0, 0.0)
        self.door: float | None = None
        self.running = True

    def press(self, keys: str) -> None:
        action = KEYS.get(keys)
        if action == "quit":
            self.running = False
        elif action in ("open", "close"):
            self.door = 1.0 if action == "open" else 0.0
        elif isinstance(action, tuple):
            self.wheels = action

    def publish(self) -> None:
        values = {"left-wheel": self.wheels[0], "right-wheel": self.wheels[1], "door": self.door}
        for effector, value in values.items():
            if value is not None:
                publish(self.bus, key("tutor/{effector}", self.prefix, effector=effector),
                        TutorAction(value=value, source="human"))


def _read_keys(fd: int, timeout: float) -> str:
    ready, _, _ = select.select([fd], [], [], timeout)
    if not ready:
        return ""
    data = os.read(fd, 3).decode(errors="ignore")
    return data


def run(bus: Bus, prefix: str, rate_hz: float = 10.0) -> int:
    teleop = Teleop(bus, prefix)
    fd = sys.stdin.fileno()
    if not os.isatty(fd):
        print("alex teleop needs a terminal", file=sys.stderr)
        return 2
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        print(HELP, flush=True)  # after cbreak: a key pressed from now on is seen at once
        while teleop.running:
            keys = _read_keys(fd, 1.0 / rate_hz)
            if keys:
                teleop.press(keys)
                print(f"\rwheels {teleop.wheels[0]:+5.0f} {teleop.wheels[1]:+5.0f}   door "
                      f"{'-' if teleop.door is None else teleop.door}   ", end="", flush=True)
            teleop.publish()
    finally:
        teleop.wheels = (0.0, 0.0)
        teleop.publish()
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        print()
    return 0
