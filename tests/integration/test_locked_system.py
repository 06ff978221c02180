"""`alex up` locked by default, as a user runs it: the launcher makes the logins before
the router starts, every service logs in as itself, the `alex` tools log in as the
user on their own, a session without a login is refused, and a device that was never
paired says in one line why it is refused, and the router's log names the refusal."""

from __future__ import annotations

import stat
import subprocess
import sys

import pytest

from alex_platform.bus import BusUnreachable
from tests.integration.conftest import (
    ROOT,
    Router,
    local_system_env,
    login_session,
    poll_until,
    spawn,
)

pytestmark = pytest.mark.integration


def _alex(env, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "services.cli", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_alex_up_is_locked_and_the_tools_log_in_as_the_user(tmp_path):
    env, run_dir = local_system_env(tmp_path)
    env.pop("ALEX_INSECURE")
    secrets = tmp_path / "secrets"
    port = int(env["ALEX_ROUTER_PORT"])
    up = _alex(env, "up", "-d", "sine", "lamp")
    try:
        assert up.returncode == 0, up.stdout + up.stderr
        assert stat.S_IMODE((secrets / "logins.json").stat().st_mode) == 0o600
        listing = _alex(env, "list")
        assert listing.returncode == 0, listing.stdout + listing.stderr
        assert "sine" in listing.stdout and "lamp" in listing.stdout, listing.stdout
        assert "locked:" in (run_dir / "router.log").read_text()
        with pytest.raises(BusUnreachable, match="without credentials"):
            login_session(Router(port, None), None, None)  # type: ignore[arg-type]
        ghost = spawn(
            ["-m", "devices", "sine"],
            {**env, "ALEX_ZENOH_USER": "ghost", "ALEX_ZENOH_LOGINS": str(secrets / "logins.json")},
            tmp_path / "ghost.log",
        )
        assert ghost.wait(60) == 2
        said = (tmp_path / "ghost.log").read_text()
        assert "no password for 'ghost'" in said and "not paired" in said, said
        assert "Traceback" not in said
        router_log = run_dir / "router.log"  # the refusal seen from the router's side too
        poll_until(lambda: ": no login (" in router_log.read_text(), 5)
        assert "refused a session from 127.0.0.1:" in router_log.read_text()
    finally:
        down = _alex(env, "down")
        assert down.returncode == 0, down.stderr


def test_an_open_bus_is_said_and_the_tools_do_not_log_in(tmp_path):
    env, run_dir = local_system_env(tmp_path)  # ALEX_INSECURE=1
    up = _alex(env, "up", "-d", "sine")
    try:
        assert up.returncode == 0, up.stdout + up.stderr
        env_without = {k: v for k, v in env.items() if k != "ALEX_INSECURE"}
        listing = _alex(env_without, "list")  # the run directory says the bus is open
        assert listing.returncode == 0 and "sine" in listing.stdout, listing.stderr
        assert "the bus is OPEN" in (run_dir / "router.log").read_text()
        assert not (tmp_path / "secrets").exists()
    finally:
        _alex(env, "down")
