"""The in-memory bus keeps Zenoh's semantics that services rely on."""

from __future__ import annotations

from alex_platform.bus import Message
from alex_platform.memory_bus import MemoryBus, intersects


def test_key_expression_wildcards():
    assert intersects("alex/signal/**", "alex/signal/camera/white_x")
    assert intersects("alex/**", "alex")
    assert intersects("alex/device/*", "alex/device/lamp")
    assert not intersects("alex/device/*", "alex/device/lamp/describe")
    assert not intersects("alex/signal/*", "alex/signals/x")


def test_put_reaches_sibling_subscribers_only_on_matching_keys():
    bus = MemoryBus()
    other = bus.attach()
    got: list[Message] = []
    other.subscribe("alex/signal/**", got.append)
    bus.put("alex/signal/a/b", b"1")
    bus.put("alex/action/a", b"2")
    assert [m.key for m in got] == ["alex/signal/a/b"]


def test_liveliness_history_and_delete():
    bus = MemoryBus()
    token = bus.declare_token("alex/device/lamp")
    events: list[tuple[str, bool]] = []
    bus.attach().subscribe_liveliness("alex/device/*", lambda k, a: events.append((k, a)))
    assert events == [("alex/device/lamp", True)]
    token.close()
    assert events[-1] == ("alex/device/lamp", False)
    assert bus.alive("alex/device/*") == []


def test_failing_callback_is_counted_not_raised():
    bus = MemoryBus()
    listener = bus.attach()

    def explode(message: Message) -> None:
        raise RuntimeError("boom")

    listener.subscribe("k/**", explode)
    bus.put("k/x", b"")
    assert listener.callback_errors == 1


def test_query_and_close_undeclares():
    bus = MemoryBus()
    handle = bus.declare_queryable("alex/device/lamp/describe", lambda k, p: b"{}")
    assert [m.key for m in bus.attach().get("alex/device/*/describe")] == [
        "alex/device/lamp/describe"
    ]
    handle.close()
    assert bus.get("alex/device/*/describe") == []
