"""The device runtime on the in-memory bus: announce, publish, clamp, watchdog, rejections."""

from __future__ import annotations

import pytest

from alex_platform.memory_bus import MemoryBus
from devices.base import Effector, Sensor
from devices.runtime import DeviceRunner
from schemas import decode, encode
from schemas.actions import Action, TutorAction
from schemas.devices import DeviceDescription, DeviceStats, SignalSpec
from schemas.signals import DeviceSample
from schemas.world import PhysicsCommand, RoverReadings


class RangeSensor(Sensor):
    id = "ranger"
    signals = (SignalSpec(name="range", min=0.0, max=2.0),)
    source = "rover"

    def read(self, raw):
        return {"range": raw.distance}


class Wheel(Effector):
    id = "wheel"
    action_min, action_max, safe_default = -100.0, 100.0, 0.0


def _collect(bus, expr):
    got = []
    bus.subscribe(expr, lambda m: got.append(decode(m.key, m.payload)))
    return got


@pytest.fixture
def hub():
    bus = MemoryBus()
    yield bus
    bus.close()


def test_sensor_announces_describes_and_publishes(hub):
    runner = DeviceRunner(RangeSensor(), hub.attach()).start()
    client = hub.attach()
    assert client.alive("alex/device/*") == ["alex/device/ranger"]
    [reply] = client.get("alex/device/ranger/describe")
    assert decode(reply.key, reply.payload) == RangeSensor().describe()
    samples = _collect(client, "alex/signal/*")
    raw = RoverReadings(tick=7, sim_time=0.35, distance=1.25, wheel_left=0, wheel_right=0)
    client.put("alex/world/raw/rover", encode(raw))
    assert samples == [
        DeviceSample(device="ranger", tick=7, sim_time=0.35, seq=1, values={"range": 1.25})
    ]
    runner.close()


class Wheels(Sensor):
    id = "wheels"
    signals = (SignalSpec(name="left"), SignalSpec(name="right"), SignalSpec(name="slip"))
    source = "rover"

    def read(self, raw):
        values = {"right": raw.wheel_right, "left": raw.wheel_left}
        if raw.distance > 1.0:  # a reading the sensor cannot make: NaN, or nothing at all
            values["slip"] = float("nan") if raw.distance > 1.5 else values.pop("left")
        return values


def test_sensor_publishes_one_sample_per_tick_with_every_signal(hub):
    runner = DeviceRunner(Wheels(), hub.attach()).start()
    client = hub.attach()
    messages = []
    client.subscribe("alex/**", lambda m: messages.append(m.key))
    raw = RoverReadings(tick=2, sim_time=0.1, distance=0.5, wheel_left=3.0, wheel_right=-4.0)
    samples = _collect(client, "alex/signal/*")
    client.put("alex/world/raw/rover", encode(raw))
    [sample] = samples
    assert [m for m in messages if "/signal/" in m] == ["alex/signal/wheels"]
    assert list(sample.values.items()) == [("left", 3.0), ("right", -4.0)]  # described order
    assert runner.stats().published == 1
    runner.close()


def test_a_missing_or_non_finite_signal_is_left_out_of_the_sample(hub):
    runner = DeviceRunner(Wheels(), hub.attach()).start()
    client = hub.attach()
    samples = _collect(client, "alex/signal/*")
    for tick, distance in ((1, 1.2), (2, 1.8)):  # slip without left; then slip NaN
        raw = RoverReadings(
            tick=tick, sim_time=0.0, distance=distance, wheel_left=3.0, wheel_right=-4.0
        )
        client.put("alex/world/raw/rover", encode(raw))
    assert [s.values for s in samples] == [
        {"right": -4.0, "slip": 3.0},
        {"left": 3.0, "right": -4.0},
    ]
    runner.close()


def test_sensor_rejects_malformed_raw_and_keeps_going(hub):
    runner = DeviceRunner(RangeSensor(), hub.attach()).start()
    client = hub.attach()
    samples = _collect(client, "alex/signal/*")
    for bad in (
        b"{",
        b'{"tick": 1}',
        b'{"tick":1,"sim_time":0,"distance":NaN,"wheel_left":0,"wheel_right":0}',
    ):
        client.put("alex/world/raw/rover", bad)
    client.put(
        "alex/world/raw/rover",
        encode(RoverReadings(tick=1, sim_time=0.0, distance=0.5, wheel_left=0, wheel_right=0)),
    )
    assert runner.stats().rejected == 3 and runner.stats().received == 4
    assert [s.values for s in samples] == [{"range": 0.5}]
    runner.close()


def test_effector_refuses_commands_outside_its_range_instead_of_clamping(hub):
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=0).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    client.put("alex/tutor/wheel", encode(TutorAction(value=250.0, tick=3)))
    assert commands == [] and runner.stats().rejected == 1  # refused, not clamped to 100
    client.put("alex/tutor/wheel", encode(TutorAction(value=100.0, tick=3)))
    assert commands[-1] == PhysicsCommand(value=100.0, tick=3, origin="tutor")
    client.declare_token("alex/learner/wheel")
    client.put("alex/action/wheel", encode(Action(value=-300.0, origin="alex", tick=4)))
    assert len(commands) == 1 and runner.stats().rejected == 2
    assert runner.stats().applied == 2  # the start's safe default and the tick-3 command


def test_effector_applies_the_safe_default_for_a_silent_tutor(hub):
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=0).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    client.put("alex/tutor/wheel", encode(TutorAction(value=None, tick=4)))
    assert commands[-1] == PhysicsCommand(value=0.0, tick=4, origin="tutor")
    runner.close()


def test_effector_follows_its_learner_once_attached(hub):
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=0).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    learner_token = client.declare_token("alex/learner/wheel")
    assert runner.learner_attached
    client.put("alex/tutor/wheel", encode(TutorAction(value=50.0, tick=1)))
    assert commands == []  # the learner relays the tutor; the device must not double-apply
    client.put("alex/action/wheel", encode(Action(value=-30.0, origin="alex", tick=1)))
    client.put("alex/action/wheel", encode(Action(value=None, origin="none", tick=2)))
    assert [(c.value, c.origin) for c in commands] == [(-30.0, "alex"), (0.0, "none")]
    learner_token.close()
    assert not runner.learner_attached
    runner.close()


def test_effector_counts_rejections(hub):
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=0).start()
    client = hub.attach()
    for i in range(50):
        client.put("alex/action/wheel", b'{"value": "fast"}' if i % 2 else b"\xff")
    stats = runner.stats()
    assert stats.rejected == 50 and stats.received == 50 and stats.applied == 1
    [reply] = client.get("alex/device/wheel/stats")
    assert decode(reply.key, reply.payload) == DeviceStats(
        id="wheel", received=50, rejected=50, applied=1, last_applied=0.0
    )
    runner.close()


def test_watchdog_applies_safe_default_once_per_silence(hub):
    now = [100.0]
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=0.1, clock=lambda: now[0]).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    client.put("alex/tutor/wheel", encode(TutorAction(value=80.0)))
    now[0] += 0.09
    assert not runner.check_watchdog()  # not silent long enough yet
    now[0] += 0.02
    runner.check_watchdog()
    now[0] += 5.0
    assert not runner.check_watchdog()  # once per silence, however long
    assert runner.watchdog_trips.value == 1
    assert commands[-1] == PhysicsCommand(value=0.0, origin="watchdog")
    client.put("alex/tutor/wheel", encode(TutorAction(value=60.0)))  # re-armed
    assert not runner.check_watchdog()
    now[0] += 0.2
    runner.check_watchdog()
    assert runner.watchdog_trips.value == 2
    runner.close()


def test_description_of_effector():
    assert Wheel().describe() == DeviceDescription(
        id="wheel", kind="effector", action_min=-100, action_max=100, safe_default=0
    )


@pytest.mark.parametrize("device", [RangeSensor(), Wheel()], ids=["world-fed sensor", "effector"])
def test_a_running_device_beats_and_stops_beating_once_closed(hub, device):
    """The heartbeat (alex_platform/heartbeat.py) is called from the device's own loop:
    an effector's watchdog, a world-fed sensor's pulse; never after `close()`."""
    import threading

    beats = threading.Semaphore(0)
    runner = DeviceRunner(device, hub, beat=beats.release).start()
    try:
        assert all(beats.acquire(timeout=2.0) for _ in range(3))
    finally:
        runner.close()
    while beats.acquire(blocking=False):
        pass
    assert not beats.acquire(timeout=0.4)


def test_a_silent_learner_lets_the_tutor_take_over(hub):
    """A frozen learner keeps its token for a whole lease; its effector used to ignore
    the tutor all that time, so nobody could take over."""
    now = [100.0]
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=1.0, clock=lambda: now[0]).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    client.declare_token("alex/learner/wheel")
    client.put("alex/action/wheel", encode(Action(value=-30.0, origin="alex", tick=1)))
    client.put("alex/tutor/wheel", encode(TutorAction(value=50.0, source="human")))
    assert [c.value for c in commands] == [-30.0]  # the learner speaks: it relays the tutor
    now[0] += 1.1  # the learner says nothing any more, its token still up
    client.put("alex/tutor/wheel", encode(TutorAction(value=50.0, source="human")))
    assert [c.value for c in commands] == [-30.0, 50.0] and runner.stats().takeovers == 1
    client.put("alex/action/wheel", encode(Action(value=-10.0, origin="alex", tick=2)))
    client.put("alex/tutor/wheel", encode(TutorAction(value=50.0, source="human")))
    assert [c.value for c in commands] == [-30.0, 50.0, -10.0]  # it is back: it leads again
    runner.close()


def test_a_silent_tutor_never_takes_over_from_a_quiet_learner(hub):
    """In lock-step a learner says nothing while the world pauses (between episodes, while
    a stage's devices join); the tutor's first message after it, silent on an autonomous
    tick, used to reach the world as the effector's safe default for that tick."""
    now = [100.0]
    runner = DeviceRunner(Wheel(), hub.attach(), stale_after_s=1.0, clock=lambda: now[0]).start()
    client = hub.attach()
    commands = _collect(client, "alex/world/command/wheel")
    client.declare_token("alex/learner/wheel")
    client.put("alex/action/wheel", encode(Action(value=-30.0, origin="alex", tick=1)))
    now[0] += 5.0  # the world paused
    client.put("alex/tutor/wheel", encode(TutorAction(value=None, tick=2)))
    client.put("alex/action/wheel", encode(Action(value=-20.0, origin="alex", tick=2)))
    assert [(c.value, c.tick) for c in commands] == [(-30.0, 1), (-20.0, 2)]
    assert runner.stats().takeovers == 0
    runner.close()
