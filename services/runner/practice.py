"""Door practice: corrected runs that start in front of the door, where stage 3 failed.

Traced on the replica before this existed: most stage-3 failures on straight-way seeds
ended in the last metre, the rover through the opening at an angle the tutor never
shows (it comes in along the centre line) and then against the open panel or past the
goal. The learners saw that metre only in stage 3's few runs. A person teaching would
put the rover in front of the door and let it try, taking over when it goes wrong: each
practice run starts PRACTICE_BACK m before the wall, up to PRACTICE_OFF m off the door's
centre line and PRACTICE_YAW rad off its heading (drawn from the run's seed), and runs
with corrective takeover like any corrected run. Off by default (`--door-practice N`):
measured, it did not help (README, "What limits it"; services/runner/paper.py).
"""

from __future__ import annotations

import random

from services.world.arena import DOOR_APPROACH, generate_layout, min_gap
from services.world.layout import ROVER_RADIUS

PRACTICE_BACK = 0.8  # m before the wall
PRACTICE_OFF = 0.25  # m either side of the door's centre line, at most
PRACTICE_YAW = 0.6  # rad either side of facing the door, at most
CLEARANCE = ROVER_RADIUS + 0.1  # from every wall and obstacle, as a seed's own start


def practice_start(seed: int) -> tuple[float, float, float]:
    """The start pose (x, y, yaw) of the practice run on `seed`'s arena: in front of the
    door with room around it (redrawn while an obstacle is too near; the door approach
    point, facing the door, if no draw has room, which generate_layout keeps clear)."""
    layout = generate_layout(seed)
    rng = random.Random(seed)
    for _ in range(50):
        x = layout.wall_x - PRACTICE_BACK
        y = layout.door_y + rng.uniform(-PRACTICE_OFF, PRACTICE_OFF)
        if min_gap(layout, x, y) >= CLEARANCE:
            return (x, y, rng.uniform(-PRACTICE_YAW, PRACTICE_YAW))
    return (DOOR_APPROACH[0], DOOR_APPROACH[1], 0.0)
