"""When an episode ends before completion: at the door, or with the rover stuck.

One rule for the world, which pauses itself on the very tick it holds (so nothing runs,
and no tutor teaches, past the end), and for the runner, which records why it ended.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol


class Pose(Protocol):
    x: float
    y: float
    door_reached: bool


@dataclass(frozen=True)
class EndRule:
    """`at_door`: end once the door is reached; `stuck_ticks`: end once the rover moved
    less than `stuck_m` over the last `stuck_ticks` truths (None: never)."""

    at_door: bool = False
    stuck_ticks: int | None = None
    stuck_m: float = 0.03

    def moved(self, truths: Sequence[Pose]) -> float:
        if not self.stuck_ticks or len(truths) < self.stuck_ticks:
            return math.inf
        a, b = truths[-self.stuck_ticks], truths[-1]
        return math.hypot(a.x - b.x, a.y - b.y)

    def reason(self, truths: Sequence[Pose]) -> str | None:
        """'door', 'stuck' or None (the episode goes on), from the episode's truths so far."""
        if not truths:
            return None
        if self.at_door and truths[-1].door_reached:
            return "door"
        if self.moved(truths) < self.stuck_m:
            return "stuck"
        return None
