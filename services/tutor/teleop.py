"""`alex teleop`: drive the rover by hand from a terminal, as a human tutor.

Arrow keys choose one of a few discrete wheel commands, held until the next key
(a terminal cannot tell a held key from repeats); space stops; `o` / `c` open and
close the door; `l` lets go (sends nothing until the next key, so the learners drive);
`q` quits. The command is published on `alex/tutor/<effector>` at 10 Hz with
`source="human"`: with learners attached, these override ALEX and are
demonstrations; without, the effectors apply them directly. Run the virtual tutor
in `silent` mode (or not at all) while a person teaches.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import tty

from alex_platform.bus import Bus
from services.tutor.human import COMMANDS, effector_values, publish_human

# terminal keys -> command names (services/tutor/human.py), or what the key does
KEYS: dict[str, str] = {
    "\x1b[A": "forward",
    "\x1b[B": "back",
    "\x1b[D": "spin_left",
    "\x1b[C": "spin_right",
    "w": "forward",
    "s": "back",
    "a": "spin_left",
    "d": "spin_right",
    "z": "arc_left",
    "e": "arc_right",
    " ": "stop",
    "o": "door_open",
    "c": "door_close",
    "l": "let_go",
    "q": "quit",
}
HELP = (
    "arrows/wasd: drive   z/e: arc left/right   space: stop   o/c: open/close door   "
    "l: let go (the learners drive)   q: quit"
)


class Teleop:
    """Key presses to tutor commands; `publish` sends the current one."""

    def __init__(self, bus: Bus, prefix: str = "alex") -> None:
        self.bus, self.prefix = bus, prefix
        self.wheels = (0.0, 0.0)
        self.door: float | None = None
        self.holding = True  # False once let go: nothing is sent until the next command
        self.running = True

    def press(self, keys: str) -> None:
        name = KEYS.get(keys)
        if name == "quit":
            self.running = False
        elif name == "let_go":
            self.holding = False
            self.wheels, self.door = (0.0, 0.0), None
        elif name in COMMANDS:
            self.holding = True
            group, values = COMMANDS[name]
            if group == "door":
                self.door = values[0]
            else:
                self.wheels = (values[0], values[1])

    def publish(self) -> None:
        if not self.holding:
            return
        values = effector_values("wheels", self.wheels)
        if self.door is not None:
            values["door"] = self.door
        publish_human(self.bus, self.prefix, values)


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
                state = (
                    f"wheels {teleop.wheels[0]:+5.0f} {teleop.wheels[1]:+5.0f}   door "
                    f"{'-' if teleop.door is None else teleop.door}"
                    if teleop.holding
                    else "let go: the learners drive"
                )
                print(f"\r{state:<40}", end="", flush=True)
            teleop.publish()
    finally:
        teleop.wheels = (0.0, 0.0)
        teleop.publish()  # a last stop, unless it had let go
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        print()
    return 0
