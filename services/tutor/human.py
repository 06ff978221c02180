"""A person's commands, shared by `alex teleop` (terminal) and the dashboard (browser).

The named commands are the virtual tutor's keyboard keys (`pursuit.py`); `publish_human`
sends values on `alex/tutor/<effector>` with `source: "human"`, which a learner takes as
a demonstration that overrides both ALEX and the virtual tutor.
"""

from __future__ import annotations

from alex_platform.bus import Bus
from alex_platform.messaging import publish
from schemas.actions import TutorAction
from schemas.keyspace import key
from services.tutor.pursuit import ARC_LEFT, ARC_RIGHT, BACK, FORWARD, SPIN_LEFT, SPIN_RIGHT, STOP

# name -> (what it holds: "wheels" or "door", its values: (left, right) or (door,))
COMMANDS: dict[str, tuple[str, tuple[float, ...]]] = {
    "forward": ("wheels", FORWARD),
    "back": ("wheels", BACK),
    "spin_left": ("wheels", SPIN_LEFT),
    "spin_right": ("wheels", SPIN_RIGHT),
    "arc_left": ("wheels", ARC_LEFT),
    "arc_right": ("wheels", ARC_RIGHT),
    "stop": ("wheels", STOP),
    "door_open": ("door", (1.0,)),
    "door_close": ("door", (0.0,)),
}


def effector_values(group: str, values: tuple[float, ...]) -> dict[str, float]:
    """A command's values by effector."""
    if group == "wheels":
        return {"left-wheel": values[0], "right-wheel": values[1]}
    return {"door": values[0]}


def publish_human(bus: Bus, prefix: str, values: dict[str, float]) -> None:
    """One human tutor message per effector."""
    for effector, value in values.items():
        publish(
            bus,
            key("tutor/{effector}", prefix, effector=effector),
            TutorAction(value=value, source="human"),
        )
