"""A router that takes only the logins it was given (ALEX_ROUTER_CREDENTIALS), on loopback:
sessions, a device process, the health check and the zenoh CLI, with and without them."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from alex_platform.bus import BusUnreachable
from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from tests.integration.conftest import (
    ROOT,
    Router,
    login_session,
    poll_until,
    service_env,
    spawn,
    start_router,
    stop,
    wait_for_token,
)

pytestmark = pytest.mark.integration
LOGINS = {"alice": "s3cret", "bob": "with:colons"}
ZENOH_CLI = Path(sys.executable).parent / "zenoh"  # the venv's, as the README runs it


def _env(router: Router, prefix: str, user: str | None = None, **extra: str) -> dict[str, str]:
    """A service's environment (the shell's logins are kept out: tests/conftest.py), with
    `user`'s login."""
    login = {"ALEX_ZENOH_USER": user, "ALEX_ZENOH_PASSWORD": LOGINS[user]} if user else {}
    return service_env(router, prefix, **login, **extra)


def _session(
    router: Router, user: str | None, password: str | None = None, prefix: str = "alex"
) -> ZenohBus:
    return login_session(router, user, password or LOGINS.get(user or ""), prefix)


@pytest.fixture(scope="module")
def locked_router(tmp_path_factory):
    port = free_port()
    log = tmp_path_factory.mktemp("locked") / "router.log"
    logins = ",".join(f"{u}:{p}" for u, p in LOGINS.items())
    router = Router(port, None)  # type: ignore[arg-type]  # its process, once it answers
    env = _env(router, "alex", ALEX_ROUTER_CREDENTIALS=logins)
    router.process = start_router(env, log, lambda: _session(router, "alice"))
    yield router
    stop(router.process)


def test_only_sessions_that_log_in_are_taken_and_they_talk(locked_router, prefix):
    with (
        _session(locked_router, "alice", prefix=prefix) as alice,
        _session(locked_router, "bob", prefix=prefix) as bob,
    ):
        got = []
        handle = bob.subscribe(f"{prefix}/signal/*", lambda m: got.append(m.payload))
        deadline = time.monotonic() + 5
        while not got and time.monotonic() < deadline:
            alice.put(f"{prefix}/signal/probe", b"1")
            time.sleep(0.05)
        handle.close()
        assert got and got[0] == b"1"
        # the router declares its token a moment after it takes the first session
        poll_until(lambda: "alex/service/router" in alice.alive("alex/service/router"), 5)
    for user, password in (("alice", "wrong"), ("mallory", "s3cret"), ("bob", "with")):
        with pytest.raises(BusUnreachable, match=f"as user '{user}'"):
            _session(locked_router, user, password)
    with pytest.raises(BusUnreachable, match="without credentials.*ALEX_ZENOH_USER"):
        _session(locked_router, None)


def test_a_device_joins_with_a_login_and_is_refused_without(locked_router, prefix, tmp_path):
    with _session(locked_router, "alice", prefix=prefix) as bus:
        sine = spawn(
            ["-m", "devices", "sine"], _env(locked_router, prefix, "bob"), tmp_path / "sine.log"
        )
        try:
            wait_for_token(bus, f"{prefix}/device/sine")
        finally:
            stop(sine)
    stranger = spawn(
        ["-m", "devices", "sine"],
        _env(locked_router, prefix, ALEX_ZENOH_USER="mallory", ALEX_ZENOH_PASSWORD="guess"),
        tmp_path / "stranger.log",
    )
    assert stranger.wait(30) == 2  # said in one line, no traceback: compose restarts it
    said = (tmp_path / "stranger.log").read_text()
    assert "took the session as user 'mallory'" in said and "Traceback" not in said


def test_the_health_check_and_the_zenoh_cli_log_in_too(locked_router):
    def health(env):
        return subprocess.run(
            [sys.executable, "-m", "services.cli", "health", "router"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )

    ok = health(_env(locked_router, "alex", "alice"))
    assert ok.returncode == 0 and "alive" in ok.stdout, ok.stdout + ok.stderr
    refused = health(_env(locked_router, "alex"))
    assert refused.returncode == 1 and "without credentials" in refused.stdout

    cli = [
        str(ZENOH_CLI),
        "--mode",
        "client",
        "--connect",
        locked_router.endpoint,
        "--cfg",
        "scouting/multicast/enabled:false",
    ]
    login = [
        "--cfg",
        'transport/auth/usrpwd/user:"alice"',
        "--cfg",
        f'transport/auth/usrpwd/password:"{LOGINS["alice"]}"',
    ]
    listing = subprocess.run(
        [*cli, *login, "liveliness", "get", "-k", "alex/service/*"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert '"key": "alex/service/router"' in listing.stdout, listing.stderr
    refused = subprocess.run(
        [*cli, "liveliness", "get", "-k", "alex/service/*"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert refused.returncode != 0 and "Unable to connect" in refused.stderr
    assert "alex/service/router" not in refused.stdout


def test_the_logins_file_is_private_and_gone_once_the_router_is_open(monkeypatch):
    import json
    import stat

    import zenoh

    from services.router import __main__ as router_main

    seen = {}
    real_open = zenoh.open

    def open_and_look(config):
        path = Path(json.loads(config.get_json("transport/auth/usrpwd/dictionary_file")))
        seen.update(
            path=path,
            mode=stat.S_IMODE(path.stat().st_mode),
            folder=stat.S_IMODE(path.parent.stat().st_mode),
            text=path.read_text(),
        )
        return real_open(config)

    monkeypatch.setattr(router_main.zenoh, "open", open_and_look)
    port = free_port()
    settings = router_main.RouterSettings(port=port, credentials="alice:s3cret")
    session = router_main.open_router(settings)
    monkeypatch.undo()  # the client below opens as usual
    with session:
        assert (seen["mode"], seen["folder"]) == (0o600, 0o700)
        assert seen["text"] == "alice:s3cret\n" and not seen["path"].parent.exists()
        with _session(Router(port, process=None), "alice"):  # read once, still taken
            pass


def test_a_router_without_logins_takes_no_session_that_gives_one(router):
    """Zenoh's rule, which the README passes on: set both sides or neither."""
    with pytest.raises(BusUnreachable, match="as user 'alice'"):
        _session(router, "alice")
    with _session(router, None):
        pass
