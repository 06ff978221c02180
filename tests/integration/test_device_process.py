"""A device as a real process on a real router: announce, describe, die, stop, survive abuse."""

from __future__ import annotations

import json
import signal
import subprocess
import threading
import time

import pytest

from schemas import decode
from schemas.devices import DeviceDescription, DeviceStats
from tests.integration.conftest import service_env, spawn, stop, wait_for_token

pytestmark = pytest.mark.integration


@pytest.fixture
def lamp(router, prefix, tmp_path):
    process = spawn(["-m", "devices", "lamp"], service_env(router, prefix), tmp_path / "lamp.log")
    yield process
    stop(process)


def test_late_joiner_sees_token_and_gets_description(bus, prefix, lamp):
    wait_for_token(bus, f"{prefix}/device/lamp")
    seen = threading.Event()  # a new subscriber, after the token: history must deliver it

    def on_token(key: str, alive: bool) -> None:
        if key == f"{prefix}/device/lamp" and alive:
            seen.set()

    bus.subscribe_liveliness(f"{prefix}/device/*", on_token, history=True)
    assert seen.wait(5.0), "liveliness history did not deliver the earlier token"
    [reply] = bus.get(f"{prefix}/device/lamp/describe")
    description = decode(reply.key, reply.payload, prefix)
    assert isinstance(description, DeviceDescription)
    assert (description.kind, description.action_min, description.action_max) == (
        "effector",
        0.0,
        1.0,
    )


def test_sigkill_gives_liveliness_delete_within_a_second(bus, prefix, lamp):
    key = f"{prefix}/device/lamp"
    wait_for_token(bus, key)
    gone, known = threading.Event(), threading.Event()
    # with history, the token's PUT proves the router holds this subscriber before the kill
    bus.subscribe_liveliness(key, lambda k, alive: (known if alive else gone).set(), history=True)
    assert known.wait(5.0), "liveliness history did not deliver the token"
    killed_at = time.monotonic()
    lamp.send_signal(signal.SIGKILL)
    assert gone.wait(1.0), "no liveliness DELETE within 1 s of SIGKILL"
    assert time.monotonic() - killed_at < 1.0


def test_sigterm_stops_within_two_seconds(bus, prefix, lamp, tmp_path):
    wait_for_token(bus, f"{prefix}/device/lamp")
    start = time.monotonic()
    lamp.send_signal(signal.SIGTERM)
    try:
        code = lamp.wait(timeout=2.0)
    except subprocess.TimeoutExpired:
        code = None
    log = (tmp_path / "lamp.log").read_text()[-2000:]
    assert code == 0, f"no clean exit within 2 s of SIGTERM; the device's log ends:\n{log}"
    assert time.monotonic() - start < 2.0
    assert "stopped in" in log


def test_thousand_malformed_actions_are_counted_and_survived(bus, prefix, lamp):
    wait_for_token(bus, f"{prefix}/device/lamp")
    key = f"{prefix}/action/lamp"
    bad = [
        b"",
        b"{",
        b"null",
        b'{"value": NaN, "origin": "alex"}',
        b'{"value": "on"}',
        b'{"value": 1, "origin": "alex", "extra": 1}',
        b"\xff\xfe",
        b"[1,2,3]",
    ]
    for i in range(1000):
        bus.put(key, bad[i % len(bad)])
    bus.put(key, json.dumps({"value": 0.7, "origin": "alex", "tick": 1}).encode())
    deadline = time.monotonic() + 10
    while True:
        [reply] = bus.get(f"{prefix}/device/lamp/stats")
        stats = decode(reply.key, reply.payload, prefix)
        assert isinstance(stats, DeviceStats)
        if stats.received >= 1001 or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert lamp.poll() is None
    assert stats.rejected == 1000 and stats.received == 1001
    assert stats.last_applied == pytest.approx(0.7)


def test_zenoh_cli_shows_signals_and_liveliness(router, bus, prefix, tmp_path):
    sine = spawn(["-m", "devices", "sine"], service_env(router, prefix), tmp_path / "sine.log")
    try:
        wait_for_token(bus, f"{prefix}/device/sine")
        cli = [
            str(_zenoh_cli()),
            "--mode",
            "client",
            "--connect",
            router.endpoint,
            "--cfg",
            "scouting/multicast/enabled:false",
        ]
        listing = subprocess.run(
            [*cli, "liveliness", "get", "-k", f"{prefix}/**"],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert f'"key": "{prefix}/device/sine"' in listing.stdout
        sub = subprocess.Popen(
            [
                *cli,
                "subscribe",
                "-k",
                f"{prefix}/signal/*",
                "--decoder",
                "json",
                "--line",
                "{key} {value}",
            ],
            stdout=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            line = sub.stdout.readline()
        finally:
            stop(sub, signal.SIGTERM)
        key, body = line.split(" ", 1)
        assert key == f"{prefix}/signal/sine"  # one sample a tick, every signal in it
        sample = json.loads(body)
        assert set(sample) == {"device", "tick", "sim_time", "seq", "values"}
        assert sample["device"] == "sine" and set(sample["values"]) == {"value", "phase"}
    finally:
        stop(sine)


def _zenoh_cli():
    import sys
    from pathlib import Path

    return Path(sys.executable).parent / "zenoh"
