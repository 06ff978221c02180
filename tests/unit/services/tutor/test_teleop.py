"""`alex teleop`'s keys: a held command is sent until the next key, and `l` lets go."""

from __future__ import annotations

from alex_platform.memory_bus import MemoryBus
from schemas import decode
from services.tutor.teleop import Teleop


def _sent(bus: MemoryBus) -> list:
    got: list = []
    bus.attach().subscribe("alex/tutor/*", lambda m: got.append((m.key, decode(m.key, m.payload))))
    return got


def test_a_key_is_held_until_the_next_and_let_go_sends_nothing():
    bus = MemoryBus()
    got = _sent(bus)
    teleop = Teleop(bus.attach())
    teleop.press("w")
    teleop.publish()
    assert {k: m.value for k, m in got} == {
        "alex/tutor/left-wheel": 100.0,
        "alex/tutor/right-wheel": 100.0,
    }
    assert all(m.source == "human" for _, m in got)
    teleop.press("l")
    got.clear()
    teleop.publish()
    teleop.publish()
    assert got == []  # let go: the learners drive
    teleop.press(" ")
    teleop.publish()
    assert {k: m.value for k, m in got} == {
        "alex/tutor/left-wheel": 0.0,
        "alex/tutor/right-wheel": 0.0,
    }
