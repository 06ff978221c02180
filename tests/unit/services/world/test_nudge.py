"""Nudges: the world drives the wheels for a moment instead of their commands."""

import math

import pytest

from services.tutor.pursuit import BACK, KEYS
from services.world.nudge import NUDGE_KEYS, NUDGE_TICKS, Nudger, check_rate

STILL = {"left-wheel": 0.0, "right-wheel": 0.0}


def nudges(rate: float, seed: int, ticks: int) -> list[tuple[float, float] | None]:
    """What drives the wheels each tick under commands (0, 0): a key, or None for them."""
    nudger = Nudger(rate, seed)
    out = []
    for _ in range(ticks):
        wheels = nudger.wheels(0.0, 0.0)
        out.append(wheels if nudger.nudging else None)
    return out


def each_nudge(rate: float, seed: int, ticks: int) -> list[tuple[tuple[float, float], int]]:
    """Every nudge as (key, ticks it drove), told apart by the nudger's count."""
    nudger, out = Nudger(rate, seed), []
    for _ in range(ticks):
        wheels = nudger.wheels(0.0, 0.0)
        if nudger.nudging:
            if nudger.count > len(out):
                out.append([wheels, 0])
            assert wheels == out[-1][0]  # one key for the whole nudge
            out[-1][1] += 1
    return [(k, n) for k, n in out[:-1]]  # the last may be cut short by the end


def test_a_rate_of_zero_leaves_the_commands_alone():
    nudger = Nudger(0.0, 3)
    assert all(nudger.wheels(40.0, -20.0) == (40.0, -20.0) for _ in range(2000))
    assert nudger.count == 0 and not nudger.nudging


def test_nudges_are_moving_keys_for_4_to_12_ticks_at_about_their_rate():
    every = each_nudge(0.05, 11, 20000)
    assert {n for _, n in every} == set(range(NUDGE_TICKS[0], NUDGE_TICKS[1] + 1))
    assert {k for k, _ in every} == set(NUDGE_KEYS)
    # the tutor's own keys, but never its BACK
    assert set(NUDGE_KEYS) <= set(KEYS) and BACK not in NUDGE_KEYS
    ticks = nudges(0.05, 11, 20000)
    # a nudge starts on a free tick at 0.05: a mean of 8 nudged ticks per 19 + 8
    assert 0.2 < sum(t is not None for t in ticks) / len(ticks) < 0.37


def test_nudges_follow_the_seed():
    first = nudges(0.05, 4, 3000)
    assert any(first) and nudges(0.05, 5, 3000) != first and nudges(0.05, 4, 3000) == first


@pytest.mark.parametrize("rate", [-0.01, 1.0, 2.0, math.nan, math.inf, "0.1", None, True])
def test_a_rate_that_is_no_chance_per_tick_is_refused(rate):
    with pytest.raises(ValueError, match="chance per tick"):
        check_rate(rate)


def test_a_nudged_world_drives_a_rover_its_commands_hold_still(world):
    world.reset(5)
    x0, y0 = world.state().truth.x, world.state().truth.y
    for _ in range(100):
        state = world.step(STILL)
    assert math.hypot(state.truth.x - x0, state.truth.y - y0) < 0.005  # no nudges: still

    world.reset(5, nudges=0.2)
    nudger = world.nudger
    states, keys = [], []
    for _ in range(100):
        states.append(world.step(STILL))
        keys.append(nudger.key if nudger.nudging else None)
    flagged = [s for s in states if s.truth.nudging]
    assert 10 < len(flagged) < 100 and nudger.count >= 2
    # the flag is the tick's own: set exactly on the ticks a nudge drove the wheels
    assert [s.truth.nudging for s in states] == [k is not None for k in keys]
    # the encoders read the nudge, not the commands, and the rover goes off its start
    assert max(abs(s.readings.wheel_left) + abs(s.readings.wheel_right) for s in flagged) > 40
    last = states[-1].truth
    assert math.hypot(last.x - x0, last.y - y0) > 0.05 or abs(last.yaw - states[0].truth.yaw) > 0.2


def test_a_reset_with_a_bad_rate_leaves_the_world_as_it_was(world):
    world.reset(5, nudges=0.2)
    for _ in range(5):
        world.step(STILL)
    with pytest.raises(ValueError, match="chance per tick"):
        world.reset(6, nudges=1.0)
    assert world.tick == 5 and world.layout.seed == 5 and world.nudger.rate == 0.2
    assert world.step(STILL).tick == 6  # and it steps on in the same episode


def test_the_same_seed_and_rate_give_the_same_nudged_trajectory(world):
    def path(seed):
        world.reset(seed, nudges=0.1)
        return [
            (round(s.truth.x, 9), round(s.truth.y, 9), s.truth.nudging)
            for s in (world.step(STILL) for _ in range(80))
        ]

    first = path(9)
    assert any(nudged for *_, nudged in first)
    assert path(4) != first and path(9) == first  # another seed in between changes nothing
    world.reset(9)  # a reset without nudges has none, after one with them
    assert not any(world.step(STILL).truth.nudging for _ in range(80))
