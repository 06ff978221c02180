"""World dynamics: determinism, commands, the distance ray, the door."""

import hashlib
import math
import struct

import pytest

from services.world.arena import generate_layout
from services.world.core import World, WorldConfig
from services.world.layout import DOOR_OPEN, ROVER_RADIUS, WALL_T, wall_boxes
from services.world.rover import CHASSIS_HALF, RAY_RANGE, RAY_START

PUSH = {"left-wheel": 100.0, "right-wheel": 100.0}


def trajectory_hash(w: World, seed: int, ticks: int = 200) -> str:
    w.set_door_motor(False)
    w.reset(seed)
    h = hashlib.sha256()
    for k in range(ticks):
        cmd = (
            {"left-wheel": 80.0, "right-wheel": 40.0}
            if (k // 50) % 2
            else {"left-wheel": -30.0, "right-wheel": 60.0}
        )
        t = w.step(cmd).truth
        h.update(struct.pack("<4d", t.x, t.y, t.yaw, t.door_opening))
    return h.hexdigest()


def test_same_seed_same_trajectory_and_seeds_differ(world):
    a = trajectory_hash(world, 7)
    other = World(WorldConfig())  # a second world in the same process
    try:
        assert trajectory_hash(other, 7) == a
        assert trajectory_hash(other, 8) != a
    finally:
        other.close()
    assert trajectory_hash(world, 7) == a


def test_layouts_are_seeded_feasible_and_start_in_area_a():
    for seed in range(30):
        lay = generate_layout(seed)
        assert lay == generate_layout.__wrapped__(seed)  # drawn again, not the cached one
        assert 3 <= len(lay.obstacles) <= 5
        assert lay.area(lay.start[0]) == "A"
    assert generate_layout(1) != generate_layout(2)


def test_reset_state_and_tick_clock(world):
    s = world.reset(3)
    assert (s.tick, s.sim_time) == (0, 0.0)
    assert s.truth.area == "A" and s.truth.door_opening == pytest.approx(0.0, abs=1e-3)
    assert (s.truth.x, s.truth.y) == pytest.approx(world.layout.start[:2], abs=1e-3)
    assert not s.truth.complete and s.truth.collisions == 0
    s = world.step({})
    assert (s.tick, s.sim_time) == (1, pytest.approx(0.05))


def test_commands_are_clamped_and_latched(world):
    world.reset(3)
    lay = world.layout
    world.place_rover(lay.start[0], lay.start[1], lay.start[2])
    for _ in range(10):
        s = world.step({"left-wheel": 500.0, "right-wheel": -500.0})
    assert s.readings.wheel_left == pytest.approx(100.0, abs=2.0)
    assert s.readings.wheel_right == pytest.approx(-100.0, abs=2.0)
    assert world.commands["left-wheel"] == 100.0 and world.commands["right-wheel"] == -100.0
    s = world.step({"left-wheel": 0.0})  # right wheel keeps its last command
    assert world.commands == {"left-wheel": 0.0, "right-wheel": -100.0, "door": 0.0}
    world.step({"door": 7.0})
    assert world.commands["door"] == 1.0


def _ray_box(ox, oy, dx, dy, box):
    cx, cy, hx, hy = box
    t0, t1 = -math.inf, math.inf
    for o, d, lo, hi in ((ox, dx, cx - hx, cx + hx), (oy, dy, cy - hy, cy + hy)):
        if abs(d) < 1e-12:
            if not lo <= o <= hi:
                return math.inf
            continue
        a, b = (lo - o) / d, (hi - o) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 if t1 >= t0 >= 0 else math.inf


def test_distance_ray_matches_geometry(world):
    world.reset(5)
    lay = world.layout
    boxes = [b for _, b, _ in wall_boxes(lay)] + list(lay.obstacles)
    boxes.append((lay.wall_x, lay.door_y, WALL_T / 2, lay.door_width / 2 - 0.01))  # the closed door
    poses = [
        (1.0, 3.0, math.pi),
        (1.0, 3.5, math.pi / 2),
        (2.0, 0.6, -math.pi / 2),
        (3.4, 2.0, 0.0),
    ]
    poses += [(0.3 + 0.35 * k, 0.4 + 0.3 * k, 0.7 * k) for k in range(10)]
    checked = 0
    for x, y, yaw in poses:
        if any(abs(x - cx) < hx + 0.2 and abs(y - cy) < hy + 0.2 for cx, cy, hx, hy in boxes):
            continue
        s = world.place_rover(x, y, yaw)
        fx, fy = x + CHASSIS_HALF[0] * math.cos(yaw), y + CHASSIS_HALF[0] * math.sin(yaw)
        expect = min(
            RAY_RANGE, min(_ray_box(fx, fy, math.cos(yaw), math.sin(yaw), b) for b in boxes)
        )
        assert s.readings.distance == pytest.approx(expect, abs=0.01), (x, y, yaw)
        checked += 1
    assert checked >= 8
    # known poses, by hand: facing the west wall 1 m away, and facing a long free stretch
    assert world.place_rover(1.0, 3.0, math.pi).readings.distance == pytest.approx(
        1.0 - 0.12 - WALL_T, abs=0.01
    )
    assert world.place_rover(4.3, 2.0, 0.0).readings.distance == pytest.approx(
        5.95 - 4.3 - 0.12, abs=0.01
    )


def test_distance_ray_while_driving_never_sees_the_rover(world):
    world.reset(5)
    world.place_rover(1.0, 3.0, math.pi)
    for k in range(15):
        s = world.step({"left-wheel": 60.0, "right-wheel": 60.0})
        assert 0.05 < s.readings.distance < 0.85, k


def _beam_reading(x, y, yaw, boxes, half_deg, rays):
    """What a beam of `rays` rays over +-half_deg from RAY_START should read."""
    half = math.radians(half_deg)
    sx, sy = x + RAY_START * math.cos(yaw), y + RAY_START * math.sin(yaw)
    nearest = min(
        _ray_box(sx, sy, math.cos(yaw + a), math.sin(yaw + a), b)
        for a in (half * (2 * k / (rays - 1) - 1) for k in range(rays))
        for b in boxes
    )
    return min(RAY_RANGE, nearest - (CHASSIS_HALF[0] - RAY_START))


@pytest.fixture(scope="module")
def beam_world():
    w = World(WorldConfig(beam_deg=20.0, beam_rays=5))
    yield w
    w.close()


def test_beam_reads_the_nearest_hit_of_its_rays(beam_world):
    beam_world.reset(5)
    lay = beam_world.layout
    boxes = [b for _, b, _ in wall_boxes(lay)] + list(lay.obstacles)
    boxes.append((lay.wall_x, lay.door_y, WALL_T / 2, lay.door_width / 2 - 0.01))
    checked = 0
    for k in range(16):
        x, y, yaw = 0.3 + 0.22 * k, 0.4 + 0.21 * k, 0.9 * k
        if any(abs(x - cx) < hx + 0.2 and abs(y - cy) < hy + 0.2 for cx, cy, hx, hy in boxes):
            continue
        got = beam_world.place_rover(x, y, yaw).readings.distance
        assert got == pytest.approx(_beam_reading(x, y, yaw, boxes, 20.0, 5), abs=0.01), k
        checked += 1
    assert checked >= 8


def test_beam_sees_an_obstacle_edge_the_thin_ray_misses(world, beam_world):
    # seed 5's obstacle at (3.097, 3.228), half 0.202 x 0.112: drive east just south of it
    world.reset(5)
    beam_world.reset(5)
    cx, cy, hx, hy = world.layout.obstacles[4]
    pose = (cx - hx - 0.6, cy - hy - 0.12, 0.0)
    ray = world.place_rover(*pose).readings.distance
    beam = beam_world.place_rover(*pose).readings.distance
    assert ray == pytest.approx(
        world.layout.wall_x - WALL_T / 2 - pose[0] - CHASSIS_HALF[0], abs=0.01
    )  # past the obstacle, to the dividing wall
    assert beam == pytest.approx(
        (cx - hx - pose[0] - RAY_START) / math.cos(math.radians(20))
        - (CHASSIS_HALF[0] - RAY_START),
        abs=0.01,
    )  # the +20 deg ray
    assert beam < ray - 0.8


@pytest.mark.parametrize(
    "deg, rays", [(0.0, 0), (20.0, 1), (0.0, 5), (90.0, 5), (-5.0, 3), (20.0, 4), (float("nan"), 3)]
)
def test_world_config_refuses_a_beam_that_cannot_be(deg, rays):
    with pytest.raises(ValueError, match="beam"):
        WorldConfig(beam_deg=deg, beam_rays=rays)


def test_door_stays_shut_without_motor(world):
    world.set_door_motor(False)
    world.reset(2)
    lay = world.layout
    world.place_rover(lay.wall_x - 0.4, lay.door_y, 0.0)
    peak = 0.0
    for _ in range(100):  # 5 s at full power
        s = world.step(PUSH)
        peak = max(peak, abs(s.truth.door_opening))
    assert peak < 0.01
    assert s.truth.area == "A" and s.truth.x < lay.wall_x
    assert s.truth.in_collision and s.truth.collisions >= 1
    assert s.truth.door_reached and not s.truth.door_motor


def test_door_opens_and_closes_with_motor(world):
    world.set_door_motor(False)
    world.reset(2)
    world.set_door_motor(True)
    ticks = 0
    while ticks < 40 and world.state().truth.door_opening <= 0.95 * DOOR_OPEN:
        s = world.step({"door": 1.0})
        ticks += 1
    assert ticks * 0.05 < 2.0, "door took 2 s or more to open"
    assert s.truth.door_motor
    for _ in range(40):
        s = world.step({"door": 0.0})
    assert s.truth.door_opening < 0.01
    world.step({"door": 1.0})
    for _ in range(30):
        world.step({})
    world.set_door_motor(False)  # unplugging the motor shuts the door
    for _ in range(40):
        s = world.step({})
    assert s.truth.door_opening < 0.01


def open_door(world, seed=2):
    world.set_door_motor(False)
    world.reset(seed)
    world.set_door_motor(True)
    for _ in range(40):
        s = world.step({"door": 1.0})
    assert s.truth.door_opening > 0.95 * DOOR_OPEN
    return world.layout


def test_open_door_leaves_the_way_into_b_free(world):
    """The panel slides along the wall: a rover crossing the doorway off the centre line,
    heading north-east as failed learners did (pressed against a hinged panel that lay
    there), drives on into B touching nothing."""
    lay = open_door(world)
    world.place_rover(lay.wall_x + 0.1, lay.door_y + 0.1, math.radians(35))
    for _ in range(30):  # 1.5 s at full speed: about 0.55 m
        s = world.step({"door": 1.0, **PUSH})
    assert s.truth.collisions == 0 and s.truth.area == "B"
    assert s.truth.x > lay.wall_x + 0.35 and s.truth.y > lay.door_y + lay.door_width / 2


def test_door_shuts_once_the_rover_is_wholly_past_the_wall(world):
    lay = open_door(world)
    world.place_rover(lay.wall_x + WALL_T / 2 + ROVER_RADIUS + 0.02, lay.door_y, 0.0)
    for _ in range(30):
        s = world.step({"door": 0.0})
    assert s.truth.door_opening < 0.01 and s.truth.complete
    assert s.truth.collisions == 0


def test_drives_forward_at_top_speed(world):
    world.reset(5)
    world.place_rover(1.0, 3.0, 0.0)
    s0 = world.state()
    for _ in range(20):
        s = world.step(PUSH)
    assert s.truth.x - s0.truth.x == pytest.approx(0.35, abs=0.05)  # 0.4 m/s after a short ramp
    assert abs(s.truth.y - s0.truth.y) < 0.01 and abs(s.truth.yaw) < 0.02


def test_walls_stop_the_rover_and_count_one_collision_onset(world):
    world.reset(5)
    world.place_rover(0.6, 3.0, math.pi)
    for _ in range(60):
        s = world.step(PUSH)
    assert s.truth.x > WALL_T + CHASSIS_HALF[0] - 0.01
    assert s.truth.in_collision and s.truth.collisions == 1
    for _ in range(20):
        s = world.step({"left-wheel": -100.0, "right-wheel": -100.0})
    assert not s.truth.in_collision and s.truth.collisions == 1
