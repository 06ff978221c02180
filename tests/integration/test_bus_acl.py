"""Access control on a real router: the README's example ACL (docs/examples/) keeps the
"device" and "learner" logins from tutoring the effectors or resetting the world, and
lets everything else through, on loopback."""

from __future__ import annotations

import threading
import time

import pytest

from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from tests.integration.conftest import (
    ROOT,
    Router,
    login_session,
    poll_until,
    service_env,
    start_router,
    stop,
)

pytestmark = pytest.mark.integration
ACL = ROOT / "docs" / "examples" / "zenoh-acl-tutor.json5"
LOGINS = {"tutor": "t-pass", "device": "d-pass", "learner": "l-pass"}


def _session(router: Router, user: str) -> ZenohBus:
    return login_session(router, user, LOGINS[user])


@pytest.fixture(scope="module")
def acl_router(tmp_path_factory):
    port = free_port()
    log = tmp_path_factory.mktemp("acl") / "router.log"
    router = Router(port, None)  # type: ignore[arg-type]  # its process, once it answers
    env = service_env(
        router,
        "alex",
        ALEX_ZENOH_CONFIG=str(ACL),
        ALEX_ROUTER_CREDENTIALS=",".join(f"{u}:{p}" for u, p in LOGINS.items()),
    )
    router.process = start_router(env, log, lambda: _session(router, "tutor"))
    yield router
    stop(router.process)


def test_only_the_tutor_login_reaches_the_tutor_keys(acl_router):
    got: list[tuple[str, bytes]] = []
    signal_seen = threading.Event()

    def on_message(message) -> None:
        got.append((message.key, message.payload))
        if message.key.startswith("alex/signal/"):
            signal_seen.set()

    with (
        _session(acl_router, "tutor") as tutor,
        _session(acl_router, "device") as device,
        _session(acl_router, "learner") as learner,
    ):
        handle = tutor.subscribe("alex/**", on_message)
        deadline = time.monotonic() + 5
        while not signal_seen.is_set() and time.monotonic() < deadline:
            for who, bus in (("device", device), ("learner", learner)):
                bus.put("alex/tutor/left-wheel", who.encode())
                bus.put(f"alex/signal/{who}", b"1")
            time.sleep(0.05)
        assert signal_seen.is_set(), "the router dropped every put, not just the tutor keys"
        time.sleep(0.3)  # anything of theirs still in flight on alex/tutor/** arrives now
        assert not [m for m in got if m[0].startswith("alex/tutor/")], got
        tutor.put("alex/tutor/left-wheel", b"tutor")
        deadline = time.monotonic() + 5
        while ("alex/tutor/left-wheel", b"tutor") not in got and time.monotonic() < deadline:
            time.sleep(0.05)
        handle.close()
    assert ("alex/tutor/left-wheel", b"tutor") in got


def test_only_the_tutor_login_resets_the_world(acl_router):
    asked: list[str] = []

    def world_control(_key: str, _payload: bytes | None) -> bytes:
        asked.append("reset")
        return b"{}"

    with (
        _session(acl_router, "tutor") as world,
        _session(acl_router, "device") as device,
        _session(acl_router, "tutor") as tutor,
    ):
        control = world.declare_queryable("alex/world/control", world_control)
        layout = world.declare_queryable("alex/world/layout", lambda _k, _p: b"{}")
        # a queryable is known to the router a moment after it is declared
        poll_until(lambda: tutor.get("alex/world/control", b"{}", timeout=1), 10)
        asked.clear()
        assert device.get("alex/world/control", b"{}", timeout=1) == []
        assert tutor.get("alex/world/control", b"{}", timeout=5)  # still served
        asked.remove("reset")
        assert asked == [], "the device's query reached the world"
        assert device.get("alex/world/layout", timeout=5), "other queries are allowed"
        control.close()
        layout.close()
