"""Queries over a real router: a rejected request raises its reason, a slow one times out."""

from __future__ import annotations

import threading
import time

import pytest

from alex_platform.bus import QueryRejected
from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import ZenohBus

pytestmark = pytest.mark.integration


@pytest.fixture
def server(router, prefix):
    with ZenohBus(BusSettings(zenoh_connect=router.endpoint, prefix=prefix)) as bus:
        yield bus


def _refuse(_key, payload):
    raise QueryRejected(f"cannot do {payload!r}")


def _serve(server, bus, key_expr, handler) -> None:
    """Declare a queryable and wait until the router knows it: a token declared after it
    on the same session arrives after it (a get sent at once may find no queryable)."""
    server.declare_queryable(key_expr, handler)
    server.declare_token(f"{key_expr}/ready")
    deadline = time.monotonic() + 5
    while not bus.alive(f"{key_expr}/ready"):
        assert time.monotonic() < deadline, "the queryable never reached the router"
        time.sleep(0.02)


def test_a_rejected_request_raises_its_reason_at_once(server, bus, prefix):
    _serve(server, bus, f"{prefix}/q/refuse", _refuse)
    start = time.monotonic()
    with pytest.raises(QueryRejected, match="cannot do b'x'"):
        bus.get(f"{prefix}/q/refuse", b"x", timeout=10)
    assert time.monotonic() - start < 5.0  # not the 10 s timeout
    assert server.callback_errors == 0  # a refusal is an answer, not a failure


def test_a_query_that_times_out_returns_no_replies(server, bus, prefix):
    release = threading.Event()
    _serve(server, bus, f"{prefix}/q/slow", lambda _k, _p: release.wait(3) and b"{}")
    try:
        assert bus.get(f"{prefix}/q/slow", timeout=0.3) == []  # Zenoh's own "Timeout"
    finally:
        release.set()


def test_a_failing_handler_is_counted_and_the_asker_gets_nothing(server, bus, prefix):
    _serve(server, bus, f"{prefix}/q/broken", lambda _k, _p: 1 / 0)
    assert bus.get(f"{prefix}/q/broken", timeout=2) == []
    assert server.callback_errors == 1
