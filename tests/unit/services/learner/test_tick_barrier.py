"""The lock-step barrier: readiness, deadlines, clock restarts, bounded memory."""

from __future__ import annotations

from services.learner.tick_barrier import MAX_PENDING, RESTART_GAP, TickBarrier


def test_ready_when_every_device_and_the_tutor_arrived():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"a", "b"})
    barrier.tutor_present = True
    barrier.sample("a", 5, {"a/x": 0.0})
    barrier.sample("b", 5, {"b/y": 0.0})
    assert barrier.next_ready() is None
    barrier.tutor(5, 40.0)
    ready = barrier.next_ready()
    assert (ready.tick, ready.tutor_value, ready.values) == (5, 40.0, {"a/x": 0.0, "b/y": 0.0})
    assert not (ready.signals_late or ready.tutor_late)
    barrier.sample("a", 4)  # older than what was acted on: ignored
    assert barrier.next_ready() is None


def test_due_says_whether_the_oldest_tick_would_be_released_now():
    barrier = TickBarrier(deadline_s=60)
    assert not barrier.due()
    barrier.expect({"a", "b"})
    barrier.tutor_present = True
    barrier.sample("a", 5)
    barrier.sample("a", 6)
    barrier.sample("b", 6)
    barrier.tutor(6, 1.0)
    assert not barrier.due()  # tick 6 is complete, but tick 5 comes first
    barrier.sample("b", 5)
    assert not barrier.due()  # still the tutor's tick-5 message
    barrier.tutor(5, 2.0)
    assert barrier.due()
    assert barrier.next_ready().tick == 5
    assert barrier.due() and barrier.next_ready().tick == 6
    assert not barrier.due()


def test_late_tick_is_released_by_the_deadline():
    barrier = TickBarrier(deadline_s=0.0)
    barrier.expect({"a", "b"})
    barrier.sample("a", 0, {"a/x": 0.6})
    barrier.sample("b", 0, {"b/y": 0.1})
    assert not barrier.next_ready().signals_late
    barrier.sample("a", 1, {"a/x": 0.7})  # b's tick-1 sample never comes
    ready = barrier.next_ready()
    assert (ready.tick, ready.values, ready.signals_late) == (1, {"a/x": 0.7}, True)


def test_a_sensor_is_waited_for_from_the_tick_after_it_joined():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"a"})
    barrier.sample("a", 1)
    barrier.expect({"cam"})  # described in the middle of tick 1
    assert barrier.next_ready().tick == 1  # tick 1 does not wait for it
    barrier.sample("a", 2)
    assert barrier.next_ready() is None  # tick 2 does
    barrier.sample("cam", 2)
    assert barrier.next_ready().tick == 2
    barrier.expect({"lux"})  # described between ticks (the world waits): tick 3 waits
    barrier.sample("a", 3)
    barrier.sample("cam", 3)
    assert barrier.next_ready() is None
    barrier.forget({"lux"})  # it left
    assert barrier.next_ready().tick == 3


def test_each_tick_keeps_its_own_values():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"a"})
    barrier.sample("a", 1, {"a/x": 1.5})
    barrier.sample("a", 2, {"a/x": 0.2})
    assert barrier.next_ready().values == {"a/x": 1.5}
    assert barrier.next_ready().values == {"a/x": 0.2}


def test_a_present_tutor_is_waited_for_longer_than_a_sensor():
    clock = [100.0]  # the barrier's clock: the live learner's monotonic one, or log time
    barrier = TickBarrier(deadline_s=0.5, tutor_deadline_s=1.5, clock=lambda: clock[0])
    barrier.expect({"a"})
    barrier.tutor_present = True
    barrier.sample("a", 1, {"a/x": 1.0})
    clock[0] += 1.0  # past the sensor deadline, not the tutor's
    assert barrier.next_ready() is None
    assert 0.4 < barrier.wait_hint() <= 0.5
    clock[0] += 0.6
    ready = barrier.next_ready()
    assert (ready.tick, ready.tutor_value, ready.tutor_late, ready.signals_late) == (
        1,
        None,
        True,
        False,
    )


def test_a_restarted_clock_is_followed_not_ignored():
    barrier = TickBarrier(deadline_s=0.0)
    barrier.sample("a", 10**12)  # a bogus future tick (or the old world's clock)
    assert barrier.next_ready().tick == 10**12
    barrier.sample("a", 3)
    assert barrier.next_ready().tick == 3
    barrier.sample("a", 4)
    assert barrier.next_ready().tick == 4
    assert RESTART_GAP < 10**12


def test_after_a_restart_every_sensor_is_waited_for_again():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"a", "b"})
    for device in ("a", "b"):
        barrier.sample(device, 5000)
    assert barrier.next_ready().tick == 5000
    barrier.sample("a", 1)  # the world restarted its clock
    barrier.sample("b", 1)
    assert barrier.next_ready().tick == 1
    barrier.sample("a", 2)
    assert barrier.next_ready() is None  # both bound again by the new clock: b/y awaited


def test_pending_ticks_are_bounded():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"never"})
    for tick in range(1, 10 * MAX_PENDING):
        barrier.sample("a", tick)
    assert len(barrier._pending) == MAX_PENDING


def test_a_tick_waits_for_devices_not_signals():
    barrier = TickBarrier(deadline_s=60)
    barrier.expect({"camera", "distance"})
    barrier.sample("camera", 1, {"camera/white_x": 80.0})  # its white_y missing: still whole
    assert barrier.next_ready() is None  # distance's sample not yet
    barrier.sample("distance", 1, {"distance/range": 1.2})
    ready = barrier.next_ready()
    assert ready.values == {"camera/white_x": 80.0, "distance/range": 1.2}
    assert ready.devices == {"camera", "distance"} and not ready.signals_late


def test_a_late_device_is_named_by_what_arrived():
    barrier = TickBarrier(deadline_s=0.0)
    barrier.expect({"camera", "distance"})
    barrier.sample("distance", 1, {"distance/range": 1.2})
    ready = barrier.next_ready()
    assert ready.devices == {"distance"} and ready.signals_late
