"""The lock-step barrier: readiness, deadlines, clock restarts, bounded memory."""

from __future__ import annotations

from alex_agent.barrier import MAX_PENDING, RESTART_GAP, TickBarrier


def test_ready_when_every_signal_and_the_tutor_arrived():
    barrier = TickBarrier(deadline_s=60)
    barrier.expected = {"a/x", "b/y"}
    barrier.tutor_present = True
    barrier.sample("a/x", 5)
    barrier.sample("b/y", 5)
    assert barrier.next_ready() is None
    barrier.tutor(5, 40.0)
    assert barrier.next_ready() == (5, 40.0)
    barrier.sample("a/x", 4)  # older than what was acted on: ignored
    assert barrier.next_ready() is None


def test_late_tick_is_released_by_the_deadline():
    barrier = TickBarrier(deadline_s=0.0)
    barrier.expected = {"a/x", "b/y"}
    barrier.sample("a/x", 1)
    assert barrier.next_ready() == (1, None)


def test_a_restarted_clock_is_followed_not_ignored():
    barrier = TickBarrier(deadline_s=0.0)
    barrier.sample("a/x", 10**12)  # a bogus future tick (or the old world's clock)
    assert barrier.next_ready() == (10**12, None)
    barrier.sample("a/x", 3)
    assert barrier.next_ready() == (3, None)
    barrier.sample("a/x", 4)
    assert barrier.next_ready() == (4, None)
    assert RESTART_GAP < 10**12


def test_pending_ticks_are_bounded():
    barrier = TickBarrier(deadline_s=60)
    barrier.expected = {"never/comes"}
    for tick in range(1, 10 * MAX_PENDING):
        barrier.sample("a/x", tick)
    assert len(barrier._pending) == MAX_PENDING
