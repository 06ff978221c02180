"""Nudges: short pushes off the tutor's course while it demonstrates (or watches, in a
corrected run, ready to take over).

A tutor that only ever shows the clean run shows the learners none of the states their
own small errors lead to, and with the wheel encoders among their signals they learn
"keep doing what you did" (docs/experiment.md, "What limits it"). Injecting noise into the
demonstrator's actions while it keeps teaching its own is the remedy of DART (Laskey et
al., "DART: Noise Injection for Robust Imitation Learning", CoRL 2017). Here the world
does it: with nudges on (a reset's `nudges`, the chance per control tick that one
starts), it drives the wheels with one random key for 4 to 12 ticks instead of their
commands (at 0.05 about 30 % of the ticks: a mean of 8 nudged per 19 free), while the
tutor goes on teaching what it would do (in a corrected run: the learners go on driving,
and the tutor takes over when they go wrong). The learners see the rover off its course and
the tutor's way back, and the encoders read the nudge, not the tutor's key. The world
draws the nudges from the episode's seed: the same seed and commands give the same
trajectory.
"""

from __future__ import annotations

import random

NUDGE_TICKS = (4, 12)  # control ticks a nudge lasts, drawn uniformly (both included)
# the tutor's forward, arc and spin keys (left, right), in the wheels' command scale; not
# its BACK, which it drives only to get clear of something too close
NUDGE_KEYS = ((100.0, 100.0), (50.0, 100.0), (100.0, 50.0), (-50.0, 50.0), (50.0, -50.0))


def check_rate(rate: float) -> float:
    """A nudge rate is a chance per tick, a number in [0, 1)."""
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not 0.0 <= rate < 1.0:
        raise ValueError(f"nudges: a chance per tick in [0, 1), got {rate!r}")
    return float(rate)


class Nudger:
    """Nudges of one episode: `wheels(left, right)` per control tick gives what drives
    the wheels, the commands or the nudge under way."""

    def __init__(self, rate: float, seed: int) -> None:
        self.rate = check_rate(rate)
        self.rng = random.Random(f"nudges {seed}")
        self.left = 0
        self.key = (0.0, 0.0)
        self.nudging = False  # the last tick was driven by a nudge
        self.count = 0  # nudges started this episode

    def wheels(self, left: float, right: float) -> tuple[float, float]:
        if self.rate > 0.0 and self.left == 0 and self.rng.random() < self.rate:
            self.left = self.rng.randint(*NUDGE_TICKS)
            self.key = self.rng.choice(NUDGE_KEYS)
            self.count += 1
        self.nudging = self.left > 0
        if self.nudging:
            self.left -= 1
            return self.key
        return left, right
