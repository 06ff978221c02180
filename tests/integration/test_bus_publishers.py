"""Puts through the publisher a bus declares for each key: over a real router, a subscriber
that joins after the key's first put still hears the next, each key keeps its encoding,
and a closed bus takes no put."""

from __future__ import annotations

import threading
import time

import pytest
import zenoh

from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import MAX_PUBLISHERS, ZenohBus

pytestmark = pytest.mark.integration


@pytest.fixture
def publisher_bus(router, prefix):
    with ZenohBus(BusSettings(zenoh_connect=router.endpoint, prefix=prefix)) as bus:
        yield bus


def _heard(bus: ZenohBus, key_expr: str) -> tuple[list, threading.Condition]:
    seen: list = []
    cond = threading.Condition()

    def on_message(message) -> None:
        with cond:
            seen.append(message)
            cond.notify_all()

    bus.subscribe(key_expr, on_message)
    return seen, cond


def _put_until_heard(publisher_bus, key, payload, encoding, seen, cond) -> None:
    """Put until the subscriber has it: a subscription takes a moment to reach the router."""
    deadline = time.monotonic() + 5
    while True:
        publisher_bus.put(key, payload, encoding)
        with cond:
            if cond.wait_for(lambda: seen, timeout=0.1):
                return
        assert time.monotonic() < deadline, "never heard"


def test_a_subscriber_that_joins_later_hears_the_next_put(publisher_bus, bus, prefix):
    key = f"{prefix}/pub/late"
    publisher_bus.put(key, b"before anyone listens", "application/json;alex.test/1")
    assert (key, "application/json;alex.test/1") in publisher_bus._publishers
    seen, cond = _heard(bus, key)
    _put_until_heard(publisher_bus, key, b"after", "application/json;alex.test/1", seen, cond)
    assert seen[0].payload == b"after"
    assert seen[0].encoding == "application/json;alex.test/1"


def test_each_key_and_encoding_has_its_own_publisher(publisher_bus, bus, prefix):
    seen, cond = _heard(bus, f"{prefix}/pub/enc/**")
    _put_until_heard(publisher_bus, f"{prefix}/pub/enc/a", b"1", "application/json;x/1", seen, cond)
    publisher_bus.put(f"{prefix}/pub/enc/a", b"2", "")
    publisher_bus.put(f"{prefix}/pub/enc/b", b"3", "application/json;y/1")
    with cond:
        assert cond.wait_for(lambda: len(seen) >= 3, timeout=5)
    by_payload = {m.payload: (m.key, m.encoding) for m in seen}
    assert by_payload[b"2"][0] == f"{prefix}/pub/enc/a"
    assert by_payload[b"2"][1] != "application/json;x/1"  # no encoding asked for: not x's
    assert by_payload[b"3"] == (f"{prefix}/pub/enc/b", "application/json;y/1")


def test_beyond_its_publishers_a_bus_puts_through_the_session(publisher_bus, bus, prefix):
    seen, cond = _heard(bus, f"{prefix}/pub/many/**")
    for n in range(MAX_PUBLISHERS + 5):
        publisher_bus.put(f"{prefix}/pub/many/{n}", str(n).encode())
    assert len(publisher_bus._publishers) == MAX_PUBLISHERS
    _put_until_heard(publisher_bus, f"{prefix}/pub/many/last", b"last", "", seen, cond)
    with cond:
        assert cond.wait_for(lambda: any(m.payload == b"last" for m in seen), timeout=5)


def test_a_closed_bus_takes_no_put(router, prefix):
    bus = ZenohBus(BusSettings(zenoh_connect=router.endpoint, prefix=prefix))
    bus.put(f"{prefix}/pub/closed", b"1")
    bus.close()
    assert bus._publishers == {}
    with pytest.raises(zenoh.ZError):
        bus.put(f"{prefix}/pub/closed", b"2")
