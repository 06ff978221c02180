"""The locked default on a real router, on loopback: the router makes one login per
service on its first start (services/router/logins.py), takes only those, and its
access control lets each login write only its own keys; `alex pair` adds a device
the router then takes; `ALEX_INSECURE=1` opens the bus and says so."""

from __future__ import annotations

import json
import signal
import stat
import subprocess
import sys
import threading
import time

import pytest

from alex_platform.bus import BusUnreachable
from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from services.router.logins import read_store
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


@pytest.fixture(scope="module")
def locked(tmp_path_factory):
    """A router in its default mode, its store in a folder of its own."""
    folder = tmp_path_factory.mktemp("locked")
    secrets = folder / "secrets"
    router = Router(free_port(), None)  # type: ignore[arg-type]  # its process, once it answers
    env = service_env(router, "alex", ALEX_SECRETS_DIR=str(secrets))
    router.process = start_router(
        env, folder / "router.log", lambda: _as(router, secrets, "user"), locked=True
    )
    yield router, secrets, folder / "router.log", env
    stop(router.process)


def _as(router: Router, secrets, user: str) -> ZenohBus:
    return login_session(router, user, read_store(secrets)[user].password)


def _delivered(listener: ZenohBus, talker: ZenohBus, key: str, probe: str) -> bool:
    """Whether `talker`'s puts on `key` reach `listener`, told apart from a slow route
    by `probe`, a key `talker` may write: once a probe arrives, whatever `talker` put
    on `key` before it has arrived too (one session, one route, in order)."""
    got: list[str] = []
    seen = threading.Event()

    def on_message(message) -> None:
        got.append(message.key)
        if message.key == probe:
            seen.set()

    handles = [listener.subscribe(key, on_message), listener.subscribe(probe, on_message)]
    try:
        deadline = time.monotonic() + 5
        while not seen.is_set() and time.monotonic() < deadline:
            talker.put(key, b"{}")
            talker.put(probe, b"{}")
            time.sleep(0.05)
        assert seen.is_set(), f"not even {probe} arrived"
        talker.put(key, b"{}")
        talker.put(probe, b"{}")
        time.sleep(0.3)
        return key in got
    finally:
        for handle in handles:
            handle.close()


def test_the_store_is_made_once_readable_by_its_owner_only(locked):
    _, secrets, log, _ = locked
    logins = read_store(secrets)
    assert {"world", "tutor", "dashboard", "user", "distance", "alex-left-wheel"} <= set(logins)
    assert len({x.password for x in logins.values()}) == len(logins)  # each its own
    assert stat.S_IMODE((secrets / "logins.json").stat().st_mode) == 0o600
    assert stat.S_IMODE(secrets.stat().st_mode) == 0o700
    poll_until(lambda: "locked:" in log.read_text(), 5)


def test_a_session_without_a_login_or_with_a_wrong_one_is_refused(locked):
    router, secrets, _, _ = locked
    with pytest.raises(BusUnreachable, match="without credentials"):
        login_session(router, None, None)
    with pytest.raises(BusUnreachable, match="as user 'left-wheel'"):
        login_session(router, "left-wheel", "guess")
    with pytest.raises(BusUnreachable, match="as user 'mallory'"):
        login_session(router, "mallory", read_store(secrets)["user"].password)


def test_a_device_writes_only_its_own_keys_and_the_dashboard_tutors(locked):
    router, secrets, _, _ = locked
    with (
        _as(router, secrets, "user") as listener,
        _as(router, secrets, "left-wheel") as wheel,
        _as(router, secrets, "alex-left-wheel") as learner,
        _as(router, secrets, "dashboard") as dashboard,
    ):
        own = "alex/world/command/left-wheel"
        assert not _delivered(listener, wheel, "alex/action/right-wheel", own)
        assert not _delivered(listener, wheel, "alex/tutor/left-wheel", own)
        assert not _delivered(listener, wheel, "alex/signal/distance", own)
        assert not _delivered(
            listener, learner, "alex/action/right-wheel", "alex/action/left-wheel"
        )
        assert not _delivered(listener, learner, "alex/tutor/left-wheel", "alex/action/left-wheel")
        assert _delivered(listener, dashboard, "alex/tutor/left-wheel", "alex/tutor/right-wheel")


def test_only_the_control_logins_reach_the_worlds_control(locked):
    router, secrets, _, _ = locked
    asked: list[bytes | None] = []

    def control(_key: str, payload: bytes | None) -> bytes:
        asked.append(payload)
        return b"{}"

    with (
        _as(router, secrets, "world") as world,
        _as(router, secrets, "distance") as device,
        _as(router, secrets, "dashboard") as dashboard,
    ):
        handles = [
            world.declare_queryable("alex/world/control", control),
            world.declare_queryable("alex/world/layout", lambda _k, _p: b"{}"),
        ]
        poll_until(lambda: dashboard.get("alex/world/control", b"{}", timeout=1), 10)
        asked.clear()
        for selector in ("alex/world/control", "alex/world/*", "alex/**"):
            assert device.get(selector, b'{"command": "reset"}', timeout=1) == [], selector
        assert asked == [], "a device's query reached the world's control"
        assert device.get("alex/world/layout", timeout=5), "reading the layout is allowed"
        assert dashboard.get("alex/world/control", b"{}", timeout=5)
        # a device cannot serve the world's keys either
        with _as(router, secrets, "left-wheel") as impostor:
            fake = impostor.declare_queryable("alex/world/stats", lambda _k, _p: b"fake")
            time.sleep(0.5)
            assert not [m for m in dashboard.get("alex/world/stats", timeout=1)]
            fake.close()
        for handle in handles:
            handle.close()


def test_the_dashboards_login_serves_its_stats_and_a_devices_cannot(locked):
    router, secrets, _, _ = locked
    stats = "alex/run/dashboard/stats"
    with _as(router, secrets, "user") as person, _as(router, secrets, "dashboard") as dashboard:
        handle = dashboard.declare_queryable(stats, lambda _k, _p: b'{"rejected": 0}')
        poll_until(lambda: person.get(stats, timeout=1), 10)
        handle.close()
        with _as(router, secrets, "distance") as impostor:
            fake = impostor.declare_queryable(stats, lambda _k, _p: b"fake")
            time.sleep(0.5)
            assert not [m for m in person.get(stats, timeout=1)]
            fake.close()


def test_alex_pair_lets_a_new_device_in_and_the_router_takes_it(locked, tmp_path):
    router, secrets, log, env = locked
    with pytest.raises(BusUnreachable):
        login_session(router, "thermo", "anything")
    paired = subprocess.run(
        [sys.executable, "-m", "services.cli", "pair", "thermo"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert paired.returncode == 0, paired.stderr
    assert "ALEX_ZENOH_USER=thermo" in paired.stdout
    password = read_store(secrets)["thermo"].password
    assert password not in paired.stdout, "the password is not printed"
    # the router opens again with the new login (its clients reconnect)
    thermo = poll_until(lambda: _try(router, "thermo", password), 20, every=0.3)
    with thermo, _as(router, secrets, "user") as listener:
        assert _delivered(listener, thermo, "alex/action/left-wheel", "alex/signal/thermo") is False
    poll_until(lambda: "opening again" in log.read_text(), 5)
    again = subprocess.run(
        [sys.executable, "-m", "services.cli", "pair", "Bad Name"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert again.returncode == 2 and "bad device id" in again.stderr
    assert "Traceback" not in again.stderr


def _try(router: Router, user: str, password: str) -> ZenohBus | None:
    try:
        return login_session(router, user, password)
    except BusUnreachable:
        return None


def test_alex_insecure_opens_the_bus_and_says_so(tmp_path):
    router = Router(free_port(), None)  # type: ignore[arg-type]
    env = service_env(router, "alex", ALEX_INSECURE="1", ALEX_SECRETS_DIR=str(tmp_path / "s"))
    log = tmp_path / "router.log"
    router.process = start_router(env, log, lambda: login_session(router, None, None))
    try:
        poll_until(lambda: "ALEX_INSECURE=1: the bus is OPEN" in log.read_text(), 5)
        assert not (tmp_path / "s").exists(), "an open bus makes no logins"
    finally:
        stop(router.process)


def test_the_zenoh_cli_logs_in_with_the_users_config_file(locked):
    router, secrets, _, _ = locked
    config = json.loads((secrets / "user.json5").read_text())
    assert config["transport"]["auth"]["usrpwd"]["user"] == "user"
    cli = [
        str(ROOT / ".venv/bin/zenoh") if (ROOT / ".venv/bin/zenoh").exists() else "zenoh",
        "--config",
        str(secrets / "user.json5"),
        "--mode",
        "client",
        "--connect",
        router.endpoint,
        "--cfg",
        "scouting/multicast/enabled:false",
    ]
    listing = subprocess.run(
        [*cli, "liveliness", "get", "-k", "alex/service/*"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert '"key": "alex/service/router"' in listing.stdout, listing.stderr


def test_one_setting_turns_tls_on_with_certificates_made_on_the_first_start(tmp_path, monkeypatch):
    import shutil

    from alex_platform.settings import BusSettings

    if not shutil.which("openssl"):
        pytest.skip("needs openssl (.ci/run installs it)")
    secrets = tmp_path / "secrets"
    monkeypatch.setenv("ALEX_SECRETS_DIR", str(secrets))  # where a client finds the CA
    router = Router(free_port(), None)  # type: ignore[arg-type]

    def session(tls: bool = True, user: str | None = "user") -> ZenohBus:
        password = read_store(secrets)[user].password if user else None
        return ZenohBus(
            BusSettings(
                zenoh_connect=router.endpoint,
                tls=tls,
                zenoh_user=user,
                zenoh_password=password,
                connect_timeout_ms=1500,
            )
        )

    env = service_env(router, "alex", ALEX_SECRETS_DIR=str(secrets), ALEX_TLS="1")
    router.process = start_router(env, tmp_path / "router.log", session, locked=True)
    try:
        assert (secrets / "tls" / "ca.pem").exists()
        assert stat.S_IMODE((secrets / "tls" / "router.key").stat().st_mode) == 0o600
        with session() as bus:  # its token comes a moment after it opens
            poll_until(lambda: "alex/service/router" in bus.alive("alex/service/router"), 5)
        with pytest.raises(BusUnreachable):  # plain TCP is not served any more
            session(tls=False)
        with pytest.raises(BusUnreachable, match="without credentials"):
            session(user=None)  # TLS does not replace the login
        poll_until(lambda: "TLS on" in (tmp_path / "router.log").read_text(), 5)
        poll_until(lambda: ": no login (" in (tmp_path / "router.log").read_text(), 5)
    finally:
        stop(router.process)


def test_each_refused_session_is_a_line_in_the_routers_log(locked):
    router, secrets, log, _ = locked

    def refusals() -> list[str]:
        return [x for x in log.read_text().splitlines() if "refused a session from" in x]

    cases = ((None, None, "no login"), ("mallory", "guess", "a login it does not know"))
    for user, password, reason in (*cases, ("left-wheel", "guess", "a wrong password")):
        before = len(refusals())
        with pytest.raises(BusUnreachable):  # (a session tries more than once)
            login_session(router, user, password)
        new = poll_until(lambda b=before: refusals()[b:], 5)
        assert all(x.endswith("so far)") and f": {reason} (" in x for x in new), new
        assert all("WARNING router: refused a session from 127.0.0.1:" in x for x in new), new
    before = len(refusals())
    with _as(router, secrets, "user"):  # a good login is not one of them
        time.sleep(0.3)
    assert len(refusals()) == before
    assert "guess" not in log.read_text()  # no password in the log


def _session_recording(path) -> None:
    """A small recording as `alex record` writes one: a device, a learner, the tutor
    and the world joining, the device's description, and ticks of every kind of put."""
    from schemas.actions import Action, TutorAction
    from schemas.devices import DeviceDescription, SignalSpec
    from schemas.keyspace import encode
    from schemas.signals import DeviceSample
    from schemas.world import WorldTick
    from services.recorder.mcap_file import LIVELINESS, LivelinessChange, RecordingWriter, stamp

    writer = RecordingWriter(path, "alex", "alex/**", frames=False)
    at = iter(range(1, 10**6))

    def put(topic: str, data: bytes) -> None:
        writer.write(stamp(topic, data, next(at) * 1_000_000))

    for token in ("device/distance", "learner/left-wheel", "tutor/left-wheel", "service/world"):
        put(
            LIVELINESS, LivelinessChange(key=f"alex/{token}", alive=True).model_dump_json().encode()
        )
    spec = SignalSpec(name="range", min=0.0, max=2.0)
    put(
        "alex/device/distance/describe",
        encode(DeviceDescription(id="distance", kind="sensor", signals=(spec,))),
    )
    for tick in range(20):
        put(
            "alex/world/tick",
            encode(WorldTick(tick=tick, sim_time=tick / 20, episode=0, clock="lockstep")),
        )
        sample = DeviceSample(
            device="distance", tick=tick, sim_time=tick / 20, seq=tick, values={"range": 1.0}
        )
        put("alex/signal/distance", encode(sample))
        put("alex/tutor/left-wheel", encode(TutorAction(value=0.5, tick=tick)))
        put("alex/action/left-wheel", encode(Action(value=0.5, origin="tutor", tick=tick)))
    writer.close()


def _replayed(env: dict[str, str], path, tmp_path, name: str, **login: str):
    """`alex record` (as `user`) of `alex replay FILE` on the locked bus; the replay logs
    in as `alex` chooses unless `login` says otherwise."""
    from tests.integration.conftest import spawn
    from tests.integration.test_recorder_live import wait_recording

    out, log = tmp_path / f"{name}.mcap", tmp_path / f"{name}.log"
    logins = ("ALEX_ZENOH_USER", "ALEX_ZENOH_PASSWORD", "ALEX_ZENOH_LOGINS")
    quiet = {k: v for k, v in env.items() if k not in logins}  # the tools choose
    recorder = spawn(["-m", "services.cli", "record", "--out", str(out)], quiet, log)
    try:
        wait_recording(log, recorder)
        replay = subprocess.run(
            [sys.executable, "-m", "services.cli", "replay", str(path), "--speed", "max"],
            cwd=ROOT,
            env={**quiet, **login},
            capture_output=True,
            text=True,
            timeout=120,
        )
        time.sleep(1.0)
    finally:
        assert stop(recorder, signal.SIGTERM, timeout=20) == 0
    return replay, out


def test_replay_publishes_a_recording_on_the_locked_bus_as_its_own_login(locked, tmp_path):
    from tests.integration.test_recorder_live import by_topic, joined

    router, secrets, _, env = locked
    env = {**env, "ALEX_RUN_DIR": str(tmp_path / "run")}
    original = tmp_path / "session.mcap"
    _session_recording(original)
    replay, again = _replayed(env, original, tmp_path, "again")
    assert replay.returncode == 0, replay.stderr
    assert "0 skipped" in replay.stdout
    assert by_topic(again) == by_topic(original)  # every put and the description delivered
    assert joined(original) <= joined(again)  # and every token
    # as `user`, the same replay is dropped by the router: the login is what lets it in
    store = str(secrets / "logins.json")
    replay, dropped = _replayed(
        env, original, tmp_path, "as-user", ALEX_ZENOH_USER="user", ALEX_ZENOH_LOGINS=store
    )
    assert replay.returncode == 0, replay.stderr
    assert set(by_topic(dropped)) == {"alex/tutor/left-wheel"}  # the person's own keys only
    # and the replay login may not use the world's control
    with _as(router, secrets, "world") as world, _as(router, secrets, "replay") as player:
        handle = world.declare_queryable("alex/world/control", lambda _k, _p: b"{}")
        with _as(router, secrets, "dashboard") as dashboard:
            poll_until(lambda: dashboard.get("alex/world/control", b"{}", timeout=1), 10)
        assert player.get("alex/world/control", b'{"command": "reset"}', timeout=1) == []
        handle.close()
