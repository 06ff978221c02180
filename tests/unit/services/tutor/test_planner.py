"""The virtual tutor: success over seeds, keyboard-style commands, door handling, determinism."""

import math

import pytest

from services.tutor.planner import TutorCommand, VirtualTutor
from services.tutor.pursuit import KEYS, MIN_HOLD
from services.tutor.reference_run import run_reference

SEEDS = range(1000, 1020)


def drive(w, seed, *, door_motor=True, max_ticks=1200, start=None):
    w.set_door_motor(door_motor)
    s = w.reset(seed)
    if start is not None:
        s = w.place_rover(*start)
    tutor = VirtualTutor(w.layout)
    cmds: list[TutorCommand] = []
    while s.tick < max_ticks:
        c = tutor.act(s.truth)
        cmds.append(c)
        if tutor.finished:
            break
        s = w.step(
            {
                "left-wheel": c.left,
                "right-wheel": c.right,
                **({} if c.door is None else {"door": c.door}),
            }
        )
    return tutor, cmds, s


def test_completes_over_20_seeds_mostly_without_collisions(world):
    results = [run_reference(seed, max_time_s=60.0, world=world) for seed in SEEDS]
    complete = sum(r["complete"] for r in results)
    clean = sum(r["complete"] and r["collisions"] == 0 for r in results)
    assert complete >= 19, results
    assert clean >= 18, results
    assert all(r["door_reached"] for r in results)
    assert all(5.0 < r["sim_time"] < 60.0 and r["path_length"] > 1.0 for r in results)


def test_commands_are_discrete_held_and_end_at_completion(world):
    tutor, cmds, s = drive(world, 1003)
    assert s.truth.complete and tutor.done and cmds[-1].done
    assert cmds[-1].left == 0.0 and cmds[-1].right == 0.0
    wheel = [(c.left, c.right) for c in cmds[:-1]]
    assert set(wheel) <= set(KEYS)
    runs, k = [], 0
    while k < len(wheel):  # lengths of runs of the same key
        j = k
        while j < len(wheel) and wheel[j] == wheel[k]:
            j += 1
        runs.append(j - k)
        k = j
    assert min(runs[:-1]) >= MIN_HOLD
    stops = sum(w == (0.0, 0.0) for w in wheel)
    assert stops <= 0.05 * len(wheel)  # no idling (the stop trap)
    doors = [c.door for c in cmds]
    assert doors[0] == 0.0 and 1.0 in doors and doors[-1] == 0.0
    first_open = doors.index(1.0)
    assert all(d == 1.0 for d in doors[first_open : doors.index(0.0, first_open)])


def test_without_motor_stops_at_the_shut_door(world):
    tutor, cmds, s = drive(world, 1004, door_motor=False)
    lay = world.layout
    assert tutor.finished and not tutor.done
    assert all(c.door is None for c in cmds)
    assert s.truth.door_reached and not s.truth.complete and s.truth.area == "A"
    assert math.hypot(s.truth.x - lay.wall_x, s.truth.y - lay.door_y) < 0.6
    assert abs(s.truth.yaw) < 0.3 and s.truth.collisions == 0
    assert cmds[-1].phase == "at_door" and (cmds[-1].left, cmds[-1].right) == (0.0, 0.0)


def test_takes_over_from_any_pose(world):
    # e.g. corrective takeover: start facing away from the door, near a wall corner
    tutor, _, s = drive(world, 1005, start=(0.35, 3.6, math.pi * 0.75))
    assert s.truth.complete and s.truth.collisions == 0


def test_deterministic(world):
    a = run_reference(1007, world=world, trajectory=True)
    b = run_reference(1007, world=world, trajectory=True)
    assert a == b and a["complete"]
    assert set(a) >= {
        "seed",
        "complete",
        "sim_time",
        "collisions",
        "path_length",
        "door_reached",
        "trajectory",
        "detour_s",
    }


def test_detour_time_is_the_time_spent_off_the_straight_way_to_the_door(world):
    # 3001: the door is in reach in a straight line from the start; 3015: an obstacle
    # is in the way, and the tutor follows its A* path for seconds
    straight, detour = run_reference(3001, world=world), run_reference(3015, world=world)
    assert straight["complete"] and detour["complete"]
    assert straight["detour_s"] == 0.0
    assert 2.0 < detour["detour_s"] < detour["sim_time"]


@pytest.mark.parametrize(
    "seed,pose",
    [(2051, (0.25, 2.79, -0.64)), (2009, (3.78, 1.34, -1.99)), (2032, (3.7, 2.62, 0.2))],
)
def test_takes_over_from_tight_spots(world, seed, pose):
    # squeezed between a wall and an obstacle, or beside the door off its centre line
    tutor, cmds, s = drive(world, seed, start=pose)
    assert s.truth.complete and s.truth.collisions == 0
    assert {(c.left, c.right) for c in cmds} <= set(KEYS)
