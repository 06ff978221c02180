"""Door practice start poses: in front of the door, with room, seeded."""

from __future__ import annotations

import math

from services.runner.practice import (
    CLEARANCE,
    PRACTICE_BACK,
    PRACTICE_OFF,
    PRACTICE_YAW,
    practice_start,
)
from services.world.arena import generate_layout, min_gap
from services.world.core import World


def test_each_start_is_in_front_of_the_door_with_room_and_the_same_for_its_seed():
    poses = {seed: practice_start(seed) for seed in range(490, 530)}
    for seed, (x, y, yaw) in poses.items():
        lay = generate_layout(seed)
        assert math.isclose(x, lay.wall_x - PRACTICE_BACK), seed
        assert abs(y - lay.door_y) <= PRACTICE_OFF and abs(yaw) <= PRACTICE_YAW, seed
        assert min_gap(lay, x, y) >= CLEARANCE, seed
        assert practice_start(seed) == (x, y, yaw)
    assert len({p[1] for p in poses.values()}) == len(poses)  # seeds differ
    offsets = [p[1] - 2.0 for p in poses.values()]
    assert min(offsets) < -0.1 and max(offsets) > 0.1  # both sides of the centre line


def test_the_world_starts_there_and_its_layout_says_so():
    world = World()
    try:
        start = practice_start(491)
        state = world.reset(491, start)
        truth = state.truth
        assert math.hypot(truth.x - start[0], truth.y - start[1]) < 0.01
        assert abs(math.remainder(truth.yaw - start[2], 2 * math.pi)) < 0.01
        assert world.layout.start == start
        assert world.layout.obstacles == generate_layout(491).obstacles  # the seed's arena
        world.reset(491)
        assert world.layout.start == generate_layout(491).start  # and back
    finally:
        world.close()
