"""Nudges: the world drives the wheels for a moment instead of their commands."""

import math

import pytest

from services.world.core import World, WorldConfig
from services.world.nudge import NUDGE_KEYS, NUDGE_TICKS, Nudger, check_rate

STILL = {"left-wheel": 0.0, "right-wheel": 0.0}


@pytest.fixture(scope="module")
def world():
    w = World(WorldConfig())
    yield w
    w.close()


def nudges(rate: float, seed: int, ticks: int) -> list[tuple[float, float] | None]:
    """What drives the wheels each tick under commands (0, 0): a key, or None for them."""
    nudger = Nudger(rate, seed)
    out = []
    for _ in range(ticks):
        wheels = nudger.wheels(0.0, 0.0)
        out.append(wheels if nudger.nudging else None)
    return out


def runs(ticks: list) -> list[tuple[tuple[float, float], int]]:
    """Consecutive nudged ticks as (key, length); a run ends with a None or another key."""
    out: list = []
    for t in ticks:
        if t is not None and out and out[-1][0] == t and out[-1][2]:
            out[-1][1] += 1
        elif t is not None:
            out.append([t, 1, True])
        elif out:
            out[-1][2] = False
    return [(k, n) for k, n, _ in out]


def test_a_rate_of_zero_leaves_the_commands_alone():
    nudger = Nudger(0.0, 3)
    assert all(nudger.wheels(40.0, -20.0) == (40.0, -20.0) for _ in range(2000))
    assert nudger.count == 0 and not nudger.nudging


def test_nudges_are_moving_keys_for_4_to_12_ticks_at_about_their_rate():
    ticks = nudges(0.05, 11, 20000)
    nudged = [t for t in ticks if t is not None]
    assert set(nudged) <= set(NUDGE_KEYS) and len(set(nudged)) == len(NUDGE_KEYS)
    lengths = [n for _, n in runs(ticks)]
    # back-to-back nudges of one key read as one run, so a run may be longer than one nudge
    assert min(lengths) >= NUDGE_TICKS[0] and NUDGE_TICKS[1] in lengths
    # a nudge starts on a free tick at 0.05: a mean of 8 nudged ticks per 20 + 8
    assert 0.2 < len(nudged) / len(ticks) < 0.37


def test_nudges_follow_the_seed():
    assert nudges(0.05, 4, 3000) == nudges(0.05, 4, 3000)
    assert nudges(0.05, 4, 3000) != nudges(0.05, 5, 3000)


@pytest.mark.parametrize("rate", [-0.01, 1.0, 2.0, math.nan, math.inf])
def test_a_rate_outside_0_to_1_is_refused(rate):
    with pytest.raises(ValueError, match="chance per tick"):
        check_rate(rate)


def test_a_nudged_world_drives_a_rover_its_commands_hold_still(world):
    world.reset(5)
    x0, y0 = world.state().truth.x, world.state().truth.y
    for _ in range(100):
        state = world.step(STILL)
    assert math.hypot(state.truth.x - x0, state.truth.y - y0) < 0.005  # no nudges: still

    world.reset(5, nudges=0.2)
    states = [world.step(STILL) for _ in range(100)]
    flagged = [s for s in states if s.truth.nudging]
    assert 10 < len(flagged) < 100 and world.nudger.count >= 2
    # the encoders read the nudge, not the commands, and the rover goes off its start
    assert max(abs(s.readings.wheel_left) + abs(s.readings.wheel_right) for s in flagged) > 40
    last = states[-1].truth
    assert math.hypot(last.x - x0, last.y - y0) > 0.05 or abs(last.yaw - states[0].truth.yaw) > 0.2


def test_the_same_seed_and_rate_give_the_same_nudged_trajectory(world):
    def path(seed):
        world.reset(seed, nudges=0.1)
        return [(round(s.truth.x, 9), round(s.truth.y, 9), s.truth.nudging)
                for s in (world.step(STILL) for _ in range(80))]

    assert path(9) == path(9)
    world.reset(9)  # a reset without nudges has none, after one with them
    assert not any(world.step(STILL).truth.nudging for _ in range(80))
