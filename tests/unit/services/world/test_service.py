"""The world service on the in-memory bus: control queries, lock-step barrier, camera gating."""

from __future__ import annotations

import threading
from contextlib import contextmanager

import pytest

from alex_platform.bus import QueryRejected
from alex_platform.memory_bus import MemoryBus
from devices.rover import LeftWheel, RightWheel
from devices.runtime import DeviceRunner
from schemas import decode, encode
from schemas.world import PhysicsCommand, Pose, WorldControl, WorldStatus, WorldTruth
from services.world.core import World, WorldConfig
from services.world.ending import EndRule
from services.world.service import WorldService


@contextmanager
def running_service(deadline_s: float):
    """A lock-step world service running its loop on an in-memory bus."""
    hub = MemoryBus()
    world = World()
    service = WorldService(
        world, hub.attach(), clock="lockstep", autostart=False, deadline_s=deadline_s
    ).start()
    stop = threading.Event()
    loop = threading.Thread(target=service.run, args=(stop,), daemon=True)
    loop.start()
    try:
        yield hub, service
    finally:
        stop.set()
        loop.join(5)
        world.close()
        hub.close()


@pytest.fixture
def rig():
    with running_service(deadline_s=5.0) as running:
        yield running


def test_the_layout_message_knows_every_obstacle_colour():
    from typing import get_args

    from schemas.world import WorldLayout
    from services.world.layout import OBSTACLE_COLOURS

    names = get_args(WorldLayout.model_fields["obstacle_colour"].annotation)
    assert set(names) == set(OBSTACLE_COLOURS)


@pytest.mark.parametrize("colour", ["grey", "yellow"])
def test_the_layout_says_the_obstacles_colour(colour):
    hub = MemoryBus()
    world = World(WorldConfig(obstacles=colour))
    try:
        WorldService(world, hub.attach(), clock="lockstep", autostart=False).start()
        [reply] = hub.attach().get("alex/world/layout")
        assert decode(reply.key, reply.payload).obstacle_colour == colour
    finally:
        world.close()
        hub.close()


def _control(client, **request) -> WorldStatus | None:
    replies = client.get("alex/world/control", encode(WorldControl(**request)))
    return decode(replies[0].key, replies[0].payload) if replies else None


def _episode(client, service, truths: list[WorldTruth], **reset) -> list[WorldTruth]:
    """Reset with `reset`, wait for the lock-step world to end the episode, and return
    the truths of it that `truths` (a subscriber's list) received."""
    _control(client, command="reset", **reset)
    with service._cond:
        assert service._cond.wait_for(lambda: service.ended, 10)
    threading.Event().wait(0.2)
    return [t for t in truths if t.episode == service.episode]


def test_malformed_control_is_rejected_and_counted(rig):
    hub, service = rig
    client = hub.attach()
    with pytest.raises(QueryRejected, match="command"):  # the asker hears why, at once
        client.get("alex/world/control", b'{"command": "explode"}')
    assert service.rejections.count.value == 1
    assert _control(client, command="status").paused  # and it still answers


def test_lockstep_steps_only_on_every_effectors_command(rig):
    hub, service = rig
    for device in (LeftWheel(), RightWheel()):
        DeviceRunner(device, hub.attach(), stale_after_s=0).start()
    client = hub.attach()
    truths: list[WorldTruth] = []
    got = threading.Condition()

    def on_truth(message):
        with got:
            truths.append(decode(message.key, message.payload))
            got.notify_all()

    client.subscribe("alex/world/truth", on_truth)
    for _ in range(200):  # the world describes the wheels on its own threads
        if set(_control(client, command="status").effectors) == {"left-wheel", "right-wheel"}:
            break
        threading.Event().wait(0.01)
    status = _control(client, command="reset", seed=7, max_ticks=50)
    assert not status.paused and status.seed == 7
    with got:
        assert got.wait_for(lambda: truths, 5)
    first = truths[-1]
    client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=80.0, tick=first.tick)))
    with got:
        assert not got.wait_for(lambda: truths[-1].tick > first.tick, 0.3)  # right is missing
    client.put(
        "alex/world/command/right-wheel", encode(PhysicsCommand(value=80.0, tick=first.tick))
    )
    with got:
        assert got.wait_for(lambda: truths[-1].tick == first.tick + 1, 5)
    assert service.world.commands["left-wheel"] == 80.0


def test_camera_frames_only_while_a_camera_lives(rig):
    hub, service = rig
    client = hub.attach()
    frames = []
    client.subscribe("alex/world/raw/camera", frames.append)
    _control(client, command="reset", seed=3, max_ticks=3)
    token = client.declare_token("alex/device/camera")
    _control(client, command="reset", seed=4, max_ticks=3)
    with service._cond:
        service._cond.wait_for(lambda: service.ended, 10)
    assert frames  # rendered once the camera device was alive
    token.close()
    count = len(frames)
    _control(client, command="reset", seed=5, max_ticks=3)
    with service._cond:
        service._cond.wait_for(lambda: service.ended and service.seed == 5, 10)
    assert len(frames) == count


def test_an_effector_that_leaves_gets_its_safe_default(rig):
    hub, service = rig
    wheel_bus = hub.attach()
    DeviceRunner(LeftWheel(), wheel_bus, stale_after_s=0).start()
    for _ in range(200):
        if "left-wheel" in service.effectors:
            break
        threading.Event().wait(0.01)
    wheel_bus.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=100.0)))
    assert service.commands["left-wheel"].value == 100.0
    wheel_bus.close()  # the device dies: its token goes, its watchdog with it
    assert service.commands["left-wheel"].value == 0.0 and "left-wheel" not in service.effectors


def test_the_world_ends_an_episode_on_the_very_tick_its_end_rule_holds(rig):
    hub, service = rig
    client = hub.attach()
    truths: list[WorldTruth] = []
    client.subscribe("alex/world/truth", lambda m: truths.append(decode(m.key, m.payload)))
    # no effector: lock-step steps at once, and the rover stands still
    _control(client, command="reset", seed=7, max_ticks=500, end_stuck_ticks=10)
    with service._cond:
        assert service._cond.wait_for(lambda: service.ended, 10)
    status = _control(client, command="status")
    assert status.paused and status.episode_tick == 9  # 10 truths: the reset's and 9 steps
    threading.Event().wait(0.2)
    episode = [t for t in truths if t.episode == status.episode]
    assert [t.sim_time for t in episode] == sorted({t.sim_time for t in episode})
    assert len(episode) == 10 and episode[-1].tick == status.tick  # nothing ran past it
    # the next reset without a rule runs to its length again
    _control(client, command="reset", seed=7, max_ticks=30)
    with service._cond:
        assert service._cond.wait_for(lambda: service.ended and service.world.tick == 30, 10)


def test_a_reset_with_a_start_pose_puts_the_rover_there_and_says_so_in_the_layout(rig):
    hub, service = rig
    client = hub.attach()
    layouts = []
    client.subscribe("alex/world/layout", lambda m: layouts.append(decode(m.key, m.payload)))
    _control(client, command="reset", seed=7, max_ticks=5, start=Pose(x=3.2, y=2.1, yaw=0.3))
    with service._cond:
        assert service._cond.wait_for(lambda: service.ended, 10)
    first = service.truths[0]
    assert (round(first.x, 2), round(first.y, 2), round(first.yaw, 2)) == (3.2, 2.1, 0.3)
    assert (layouts[-1].seed, layouts[-1].start) == (7, Pose(x=3.2, y=2.1, yaw=0.3))
    assert layouts[-1].obstacle_colour == "yellow"  # the default world's, for the page
    _control(client, command="reset", seed=7, max_ticks=5)  # without: the seed's own start
    with service._cond:
        assert service._cond.wait_for(lambda: service.ended, 10)
    assert layouts[-1].start != Pose(x=3.2, y=2.1, yaw=0.3)
    assert round(service.truths[0].x, 2) == round(layouts[-1].start.x, 2)
    # a start with no room for the rover (in a wall, outside the arena) is refused at once
    episode, refused = service.episode, service.rejections.count.value
    for x, y in ((4.0, 1.0), (-1.0, 2.0), (0.02, 2.0)):
        with pytest.raises(QueryRejected, match="needs 0.16 m of room"):
            client.get(
                "alex/world/control",
                encode(WorldControl(command="reset", seed=7, start=Pose(x=x, y=y, yaw=0.0))),
            )
    assert service.rejections.count.value == refused + 3 and service.episode == episode


def test_a_reset_with_nudges_nudges_that_episode_and_says_so_in_the_truth(rig):
    hub, service = rig
    client = hub.attach()
    truths: list[WorldTruth] = []
    client.subscribe("alex/world/truth", lambda m: truths.append(decode(m.key, m.payload)))
    first = _episode(client, service, truths, seed=7, max_ticks=60, nudges=0.2)
    # no effector commands: only nudges move it
    assert {t.episode for t in truths if t.nudging} == {first[0].episode}
    second = _episode(client, service, truths, seed=7, max_ticks=60)  # the next reset, none
    assert len(second) > 50 and not any(t.nudging for t in second)
    # a rate that is no chance per tick is refused at the door
    refused = service.rejections.count.value
    for rate in (1.0, -0.5):
        with pytest.raises(QueryRejected):
            client.get(
                "alex/world/control",
                encode(WorldControl.model_construct(command="reset", seed=7, nudges=rate)),
            )
    assert service.rejections.count.value == refused + 2


def test_control_queries_do_not_hold_back_a_tick_whose_effector_is_silent():
    with running_service(deadline_s=0.5) as (hub, _service):
        client = hub.attach()
        # an effector that is alive but never sends a command (no learner drives it)
        DeviceRunner(LeftWheel(), hub.attach(), stale_after_s=0).start()
        for _ in range(200):
            if "left-wheel" in _control(client, command="status").effectors:
                break
            threading.Event().wait(0.01)
        _control(client, command="reset", seed=2, max_ticks=100)
        for _ in range(15):  # a status query every 0.2 s, shorter than the deadline
            threading.Event().wait(0.2)
            status = _control(client, command="status")
        assert status.episode_tick >= 3  # each tick still stepped after 0.5 s


def test_a_request_the_loop_never_serves_is_refused_and_dropped(monkeypatch):
    """Asked while the loop is busy for longer than the timeout, the asker hears so, and
    the loop, once free, does not reset a world nobody is waiting for."""
    import time

    import services.world.service as world_service

    monkeypatch.setattr(world_service, "REQUEST_TIMEOUT_S", 0.3)
    hub, world = MemoryBus(), World()
    try:
        service = WorldService(world, hub.attach(), clock="lockstep", autostart=False).start()
        client = hub.attach()
        with pytest.raises(QueryRejected, match="did not serve 'reset' in 0.3 s"):
            client.get("alex/world/control", encode(WorldControl(command="reset", seed=7)))
        stop = threading.Event()
        loop = threading.Thread(target=service.run, args=(stop,), daemon=True)
        loop.start()
        status = _control(client, command="status")
        assert status is not None and status.seed != 7 and status.episode == 0
        stop.set()
        loop.join(5)
        started = time.monotonic()  # the loop has ended: a new request is refused at once
        with pytest.raises(QueryRejected, match="the world is stopping"):
            client.get("alex/world/control", encode(WorldControl(command="status")))
        assert time.monotonic() - started < REFUSED_AT_ONCE_S
    finally:
        world.close()
        hub.close()


REFUSED_AT_ONCE_S = 2.0  # against the 10 s a stopped world used to hold a query


def test_a_request_the_loop_has_taken_is_answered_even_past_the_timeout(monkeypatch):
    """The loop takes a reset just before the asker's time is up and is slow to carry it
    out: the asker gets the reset's answer, not a refusal for a reset that happened."""
    import services.world.service as world_service

    monkeypatch.setattr(world_service, "REQUEST_TIMEOUT_S", 0.3)
    hub, world = MemoryBus(), World()
    entered, release = threading.Event(), threading.Event()
    try:
        service = WorldService(world, hub.attach(), clock="lockstep", autostart=False).start()
        reset = service._reset

        def slow_reset(*args):
            entered.set()
            release.wait(5)  # past the asker's 0.3 s
            reset(*args)

        monkeypatch.setattr(service, "_reset", slow_reset)
        stop = threading.Event()
        loop = threading.Thread(target=service.run, args=(stop,), daemon=True)
        loop.start()
        threading.Timer(0.8, release.set).start()
        status = _control(hub.attach(), command="reset", seed=7)
        assert entered.is_set() and status is not None and status.seed == 7
        stop.set()
        loop.join(5)
    finally:
        world.close()
        hub.close()


def test_a_reset_to_a_negative_seed_is_refused_and_the_world_lives_on(rig):
    hub, service = rig
    client = hub.attach()
    with pytest.raises(QueryRejected, match="seed"):
        client.get("alex/world/control", b'{"command": "reset", "seed": -1}')
    with pytest.raises(QueryRejected, match="seed"):
        client.get("alex/world/control", b'{"command": "reset", "seed": 2147483648}')
    assert service.rejections.count.value == 2
    assert _control(client, command="reset", seed=2**31 - 1).seed == 2**31 - 1  # still alive


def test_a_request_that_fails_in_the_loop_is_answered_with_an_error_and_counted(rig, monkeypatch):
    hub, service = rig
    client = hub.attach()

    def broken(*_args, **_kwargs):
        raise RuntimeError("the arena cannot be drawn")

    monkeypatch.setattr(service.world, "reset", broken)
    with pytest.raises(QueryRejected, match="arena cannot be drawn"):
        client.get("alex/world/control", encode(WorldControl(command="reset", seed=3)))
    assert service.rejections.count.value == 1
    monkeypatch.undo()
    assert _control(client, command="reset", seed=4).seed == 4  # the loop lives on


def test_a_command_from_the_future_is_rejected_and_never_pins_a_wheel(rig):
    hub, service = rig
    client = hub.attach()
    _control(client, command="reset", seed=7, max_ticks=50)
    now = service.tick
    client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=80.0, tick=2**53 - 1)))
    assert "left-wheel" not in service.commands and service.rejections.count.value == 1
    client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=-40.0, tick=now)))
    assert service.commands["left-wheel"].value == -40.0  # the present one is taken
    client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=10.0, tick=now + 1)))
    assert service.commands["left-wheel"].value == 10.0  # a tick just ahead is within margin
    client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=10.0, tick=now + 99)))
    assert service.rejections.count.value == 2


def test_the_worlds_rejections_are_on_its_stats_queryable(rig):
    from schemas.world import WorldStats

    hub, _service = rig
    client = hub.attach()
    with pytest.raises(QueryRejected):
        client.get("alex/world/control", b'{"command": "reset", "seed": -1}')
    client.put("alex/world/command/left-wheel", b'{"value": 1e308}')
    [reply] = client.get("alex/world/stats")
    assert decode(reply.key, reply.payload) == WorldStats(rejected=2)


def test_a_watched_episode_ends_at_the_shut_door_or_stuck_until_a_reset_says_otherwise(rig):
    """Started by itself (no reset yet), an episode ends where its story does: at the door
    when no motor can open it, or once the rover is stuck; a reset's rule replaces that."""
    hub, service = rig
    assert service.ending() == EndRule(at_door=True, stuck_ticks=80)
    service.alive.add("door")
    assert service.ending() == EndRule(at_door=False, stuck_ticks=80)
    client = hub.attach()
    _control(client, command="reset", seed=7, max_ticks=30)
    assert service.ending() == EndRule()  # the reset gave no rule: to its length


def test_a_silent_effector_is_stepped_at_its_safe_default_until_it_speaks():
    """An effector alive but silent (frozen, cut off from the router) used to have its
    last command applied for the whole liveliness lease: the rover drove on blind."""
    from schemas.world import WorldStats

    hub, world, now = MemoryBus(), World(), [100.0]
    service = WorldService(
        world, hub.attach(), clock="realtime", autostart=False, silent_s=1.5, now=lambda: now[0]
    ).start()
    try:
        DeviceRunner(LeftWheel(), hub.attach(), stale_after_s=0).start()
        for _ in range(200):
            if "left-wheel" in service.effectors:
                break
            threading.Event().wait(0.01)
        client = hub.attach()
        client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=100.0)))
        service._step()
        assert world.commands["left-wheel"] == 100.0
        now[0] += 1.6  # its token is still up, but it says nothing
        service._step()
        service._step()
        assert world.commands["left-wheel"] == 0.0
        [reply] = client.get("alex/world/stats")
        assert decode(reply.key, reply.payload) == WorldStats(silences=1, silent=("left-wheel",))
        client.put("alex/world/command/left-wheel", encode(PhysicsCommand(value=50.0)))
        service._step()
        assert world.commands["left-wheel"] == 50.0 and service.stats().silent == ()
    finally:
        world.close()
        hub.close()


def test_a_real_time_world_that_fell_behind_goes_on_from_now_instead_of_rushing():
    """A world stopped for 15 s (SIGSTOP) used to step its 300 missed ticks back to
    back once it went on."""
    due = WorldService._next_tick_at
    assert due(10.0, 0.05, 10.03) == pytest.approx(10.05)  # on time: the next period
    assert due(10.0, 0.05, 10.09) == pytest.approx(10.05)  # a little late: catches up
    assert due(10.0, 0.05, 25.0) == 25.0  # far behind: from now, no burst
