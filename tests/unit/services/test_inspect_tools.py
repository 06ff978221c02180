"""`alex echo`, `hz`, `list`, `describe`, `ps`, `logs`, `forget` on the in-memory bus
and a run directory of their own (no router, no real services)."""

from __future__ import annotations

import argparse
import io
import json
import os
import threading

import pytest

from alex_platform.memory_bus import MemoryBus
from schemas import encode
from schemas.devices import DeviceDescription, SignalSpec
from schemas.signals import DeviceSample
from services.cli import main
from services.inspect_tools import (
    Known,
    describe_text,
    echo_bus,
    echo_target,
    hz_bus,
    list_bus,
    list_text,
)
from services.launcher.processes import start_ticks

DISTANCE = DeviceDescription(
    id="distance",
    kind="sensor",
    signals=(SignalSpec(name="range", min=0.0, max=5.0, unit="m"),),
)
WHEEL = DeviceDescription(
    id="left-wheel", kind="effector", action_min=-1.0, action_max=1.0, safe_default=0.0
)


def _sample(tick: int, **values: float) -> bytes:
    return encode(
        DeviceSample(device="distance", tick=tick, sim_time=tick * 0.05, seq=tick, values=values)
    )


def _echo(target: str, puts: list[tuple[str, bytes]], count: int) -> list[str]:
    hub = MemoryBus()
    out = io.StringIO()
    stop = threading.Event()
    done = threading.Thread(
        target=echo_bus,
        args=(hub.attach(), "alex", echo_target(target, "alex"), out, stop, count),
    )
    subscribed = hub.hub.subscribers
    done.start()
    while not subscribed:
        stop.wait(0.01)
    client = hub.attach()
    for key, payload in puts:
        client.put(key, payload)
    done.join(timeout=5)
    stop.set()
    assert not done.is_alive()
    return out.getvalue().splitlines()


def test_echo_a_device_prints_one_line_a_sample_and_stops_after_count():
    puts = [("alex/signal/distance", _sample(t, range=1.5 + t)) for t in range(3)]
    assert _echo("distance", puts, 2) == ["tick=0 t=0.00 range=1.5", "tick=1 t=0.05 range=2.5"]


def test_echo_a_signal_prints_its_value_per_tick_absent_when_missing():
    puts = [
        ("alex/signal/distance", _sample(0, range=0.25)),
        ("alex/signal/distance", _sample(1)),
    ]
    assert _echo("distance/range", puts, 2) == [
        "tick=0 t=0.00 distance/range=0.25",
        "tick=1 t=0.05 distance/range=absent",
    ]


def test_echo_a_key_expression_prints_each_message_as_json_with_its_key():
    puts = [("alex/world/tick", b'{"tick": 3}'), ("alex/world/raw/camera", b"\x00\x01")]
    lines = _echo("alex/world/**", puts, 2)
    assert lines[0] == 'alex/world/tick {"tick": 3}'
    assert lines[1] == "alex/world/raw/camera <2 bytes>"


def test_echo_refuses_a_sample_that_fails_its_model_in_one_line():
    lines = _echo("distance", [("alex/signal/distance", b'{"device": 1}')], 1)
    assert lines[0].startswith("# rejected: DeviceSample")


@pytest.mark.parametrize(
    "text", ["a/b/c", "Distance", "distance/", "/x", "alex//signal", "alex/signal/"]
)
def test_echo_target_names_what_it_expects(text):
    with pytest.raises(argparse.ArgumentTypeError, match="a device .distance., a signal"):
        echo_target(text, "alex")


def test_hz_prints_every_period_and_shows_a_departed_device_as_gone():
    hub = MemoryBus()
    out = io.StringIO()
    stop = threading.Event()
    watcher = threading.Thread(target=hz_bus, args=(hub.attach(), "alex", [], 5.0, out, stop, 0.2))
    device = hub.attach()
    token = device.declare_token("alex/device/distance")
    watcher.start()
    while len(hub.hub.subscribers) < 1 or len(hub.hub.liveliness) < 1:
        stop.wait(0.01)
    for tick in range(5):
        device.put("alex/signal/distance", _sample(tick, range=1.0))
    stop.wait(0.5)
    token.close()
    stop.wait(0.5)
    stop.set()
    watcher.join(timeout=3)
    blocks = out.getvalue().split("---")
    assert any("distance/range" in b and "Hz" in b for b in blocks)
    assert "gone" in blocks[-1] and "Hz" not in blocks[-1].split("\n", 1)[1]


def test_list_shows_kinds_health_and_what_the_launcher_knows():
    hub = MemoryBus()
    for description in (DISTANCE, WHEEL):
        device = hub.attach()
        device.declare_token(f"alex/device/{description.id}")
        device.declare_queryable(
            f"alex/device/{description.id}/describe", lambda k, p, d=description: encode(d)
        )
    hub.attach().declare_token("alex/learner/left-wheel")
    hub.attach().declare_token("alex/service/world")
    known = {
        ("device", "distance"): Known("distance", True, 1000.0, 2),
        ("device", "camera"): Known("camera", False, 900.0, 0),
    }
    entries = {e.name: e for e in list_bus(hub.attach(), "alex", known, now=1065.0, timeout=0.2)}
    assert (entries["distance"].kind, entries["distance"].health) == ("sensor", "alive")
    assert entries["distance"].uptime_s == 65.0 and entries["distance"].restarts == 2
    assert entries["left-wheel"].kind in ("effector", "learner")
    assert {(e.kind, e.health) for e in entries.values() if e.name == "camera"} == {("?", "gone")}
    rows = list_text(list(entries.values()))
    assert any(r.split()[:5] == ["distance", "sensor", "alive", "1m05s", "2"] for r in rows)
    kinds = sorted(e.kind for e in list_bus(hub.attach(), "alex", timeout=0.2))
    assert kinds == ["effector", "learner", "sensor", "service"]


def test_describe_reads_ranges_units_and_an_effectors_safe_default():
    assert describe_text(DISTANCE) == ["distance: sensor", "signals:", "  range  0 .. 5 m"]
    assert describe_text(WHEEL)[1:] == ["action: -1 .. 1", "safe default: 0"]


# the launcher's run directory ---------------------------------------------------------


@pytest.fixture
def project(tmp_path, monkeypatch):
    compose = tmp_path / "compose.yaml"
    compose.write_text(
        "services:\n"
        "  svc: {command: ['sleep', '30']}\n"
        "  alex-door:\n"
        "    command: ['sleep', '30']\n"
        "    environment: {ALEX_LEARNER_EFFECTOR: door, ALEX_LEARNER_STORE: stores/door.sqlite}\n"
    )
    monkeypatch.setenv("ALEX_COMPOSE_FILE", str(compose))
    monkeypatch.setenv("ALEX_RUN_DIR", str(tmp_path / "run"))
    (tmp_path / "run").mkdir()
    return tmp_path


def _me() -> dict:
    """A pid file record naming this very process: a service that runs."""
    return {"pid": os.getpid(), "start_ticks": start_ticks(os.getpid())}


def _run(argv, capsys):
    with pytest.raises(SystemExit) as ended:
        main(argv)
    out, err = capsys.readouterr()
    return ended.value.code, out, err


def test_ps_shows_a_dead_service_too(project, capsys):
    (project / "run" / "svc.json").write_text(json.dumps({"pid": 2**22 + 7, "started": 0}))
    (project / "run" / "alex-door.json").write_text(
        json.dumps({**_me(), "started": 0, "restarts": 1})
    )
    code, out, _ = _run(["ps"], capsys)
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert code == 0 and rows["svc"][2] == "dead"
    assert rows["alex-door"][2] == "alive" and rows["alex-door"][4] == "1"


def test_ps_shows_a_service_waiting_for_its_restart(project, capsys):
    (project / "run" / "svc.json").write_text(
        json.dumps({"pid": 2**22 + 7, "started": 0, "restarts": 2, "restarting": True})
    )
    code, out, _ = _run(["ps"], capsys)
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert code == 0 and rows["svc"][2] == "restarting" and rows["svc"][4] == "2"


def test_logs_prints_the_services_log_and_refuses_a_missing_one(project, capsys):
    (project / "run" / "svc.log").write_text("one\ntwo\n")
    assert _run(["logs", "svc"], capsys)[:2] == (0, "one\ntwo\n")
    code, out, err = _run(["logs", "alex-door"], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "only `alex up -d`" in err


def test_forget_asks_first_deletes_on_yes_and_refuses_while_the_learner_runs(
    project, capsys, monkeypatch
):
    store = project / "stores" / "door.sqlite"
    store.parent.mkdir()
    store.write_bytes(b"x")
    store.with_name("door.sqlite-wal").write_bytes(b"x")
    monkeypatch.setattr("builtins.input", lambda prompt: "n")
    assert _run(["forget", "door"], capsys)[0] == 1 and store.exists()
    monkeypatch.setattr("builtins.input", lambda prompt: "y")
    assert _run(["forget", "door"], capsys)[0] == 0
    assert list(store.parent.iterdir()) == []
    store.write_bytes(b"x")
    (project / "run" / "alex-door.json").write_text(json.dumps(_me()))
    code, _, err = _run(["forget", "--all", "--yes"], capsys)
    assert code == 2 and "stop alex-door first" in err and store.exists()


def test_logs_follow_prints_what_is_appended_until_stopped(tmp_path):
    from services.inspect_tools import follow

    log = tmp_path / "svc.log"
    log.write_text("one\n")
    out = io.StringIO()
    stop = threading.Event()
    follower = threading.Thread(target=follow, args=(log, out, stop, True))
    follower.start()
    with log.open("a") as more:
        more.write("two\n")
    for _ in range(50):
        if out.getvalue() == "one\ntwo\n":
            break
        stop.wait(0.05)
    stop.set()
    follower.join(timeout=2)
    assert out.getvalue() == "one\ntwo\n" and not follower.is_alive()
