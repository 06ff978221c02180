"""The end rule the world and the runner share: at the door, or stuck."""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.world.ending import EndRule


@dataclass
class P:
    x: float
    y: float
    door_reached: bool = False


def test_no_rule_never_ends():
    assert EndRule().reason([P(0, 0)] * 500) is None
    assert EndRule().reason([]) is None


def test_door_only_when_asked():
    at = [P(1, 1), P(3.5, 2, door_reached=True)]
    assert EndRule(at_door=True).reason(at) == "door"
    assert EndRule(at_door=False).reason(at) is None


def test_stuck_over_exactly_the_window():
    rule = EndRule(stuck_ticks=5, stuck_m=0.03)
    still = [P(1.0, 1.0)] * 4
    assert rule.moved(still) == math.inf and rule.reason(still) is None  # too short yet
    assert rule.reason(still + [P(1.0, 1.02)]) == "stuck"
    assert rule.reason(still + [P(1.0, 1.03)]) is None  # 3 cm is moving
    # what happened before the window does not count
    assert rule.reason([P(0, 0)] * 3 + [P(2, 2)] * 5) == "stuck"
