"""When the tutor speaks: the mode logic shared by the tutor service and offline runs.

`demonstrate`: always; `silent`: never; `corrective`: silent until the learners'
actions disagree with the planner's for `takeover_after` ticks in a row, or the rover
collides; then it takes over for `takeover_ticks`. Never once the planner is
finished (a demonstration ends the moment the task is done: no idling, no stop trap).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from schemas.run import TutorMode
from services.tutor.planner import TutorCommand

TOLERANCE = {"left-wheel": 10.0, "right-wheel": 10.0, "door": 0.05}  # 5 % of each range
WATCHED = ("left-wheel", "right-wheel")  # the effectors whose disagreement counts


@dataclass
class Coach:
    mode: TutorMode = "demonstrate"
    takeover_after: int = 5
    takeover_ticks: int = 20
    disagreements: int = 0
    takeover_left: int = 0
    takeovers: int = 0
    demonstrated: int = 0
    last: TutorCommand | None = None
    compared: bool = False  # whether the last decision compared the learners' actions

    def new_episode(self) -> None:
        self.disagreements = self.takeover_left = 0
        self.last = None

    def decide(
        self,
        command: TutorCommand,
        finished: bool,
        in_collision: bool,
        learned: Mapping[str, float | None],
    ) -> bool:
        """Whether to teach `command` this tick, given the learners' last actions."""
        previous, self.last = self.last, command
        self.compared = False
        teach = self._decide(previous, finished, in_collision, learned)
        self.demonstrated += teach
        return teach

    def _decide(
        self,
        previous: TutorCommand | None,
        finished: bool,
        in_collision: bool,
        learned: Mapping[str, float | None],
    ) -> bool:
        if finished or self.mode == "silent":
            return False
        if self.mode == "demonstrate":
            return True
        if self.takeover_left > 0:
            self.takeover_left -= 1
            return True
        self.compared = previous is not None
        self.disagreements = self.disagreements + 1 if disagrees(previous, learned) else 0
        if in_collision or self.disagreements >= self.takeover_after:
            self.takeovers += 1
            self.takeover_left, self.disagreements = self.takeover_ticks - 1, 0
            return True
        return False


def disagrees(previous: TutorCommand | None, learned: Mapping[str, float | None]) -> bool:
    """The learners' last wheel actions against what the planner wanted then."""
    if previous is None:
        return False
    commanded = {"left-wheel": previous.left, "right-wheel": previous.right}
    for effector in WATCHED:
        wanted, got = commanded[effector], learned.get(effector)
        if wanted is not None and (got is None or abs(got - wanted) > TOLERANCE[effector]):
            return True
    return False
