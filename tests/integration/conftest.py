"""Real processes on loopback: a Zenoh router on a free port and services as subprocesses."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from alex_platform.lifecycle import PARENT_PID_ENV
from alex_platform.settings import BusSettings, free_port
from alex_platform.zenoh_bus import ZenohBus

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class Router:
    port: int
    process: subprocess.Popen

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"


def service_env(router: Router, prefix: str = "alex", **extra: str) -> dict[str, str]:
    return {
        **os.environ,
        "ALEX_ZENOH_CONNECT": router.endpoint,
        "ALEX_ROUTER_PORT": str(router.port),
        "ALEX_PREFIX": prefix,
        "PYTHONUNBUFFERED": "1",
        **extra,
    }


def login_session(
    router: Router, user: str | None, password: str | None, prefix: str = "alex"
) -> ZenohBus:
    """A session on `router` that logs in as `user` (none: no login), quick to give up."""
    return ZenohBus(
        BusSettings(
            zenoh_connect=router.endpoint,
            prefix=prefix,
            zenoh_user=user,
            zenoh_password=password,
            connect_timeout_ms=1500,
        )
    )


def local_system_env(tmp_path: Path) -> tuple[dict[str, str], Path]:
    """The environment of an `alex up` system of a test's own: a free router port and a
    run directory under `tmp_path` (returned too: its pid files say what runs)."""
    port, run_dir = free_port(), tmp_path / "run"
    env = {
        **os.environ,
        "ALEX_ROUTER_PORT": str(port),
        "ALEX_ZENOH_CONNECT": f"tcp/127.0.0.1:{port}",
        "ALEX_RUN_DIR": str(run_dir),
        "ALEX_SECRETS_DIR": str(tmp_path / "secrets"),
        "ALEX_INSECURE": "1",  # the open bus these tests were written for (test_locked_*)
        "NO_COLOR": "1",
    }
    return env, run_dir


def run_pids(run_dir: Path) -> dict[str, int]:
    """Service -> pid, from the launcher's pid files in `run_dir`."""
    return {p.stem: json.loads(p.read_text())["pid"] for p in run_dir.glob("*.json")}


def spawn(args: list[str], env: dict[str, str], log: Path | None = None) -> subprocess.Popen:
    """A service or an `alex` command as a child of this test process, which it does not
    outlive: should pytest itself be killed, the child stops as on SIGTERM."""
    out = open(log, "wb") if log else subprocess.DEVNULL  # noqa: SIM115 - owned by the child
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=ROOT,
        env={**env, PARENT_PID_ENV: str(os.getpid())},
        stdout=out,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def stop(process: subprocess.Popen, signum: int = signal.SIGINT, timeout: float = 5.0) -> int:
    if process.poll() is None:
        os.killpg(process.pid, signum)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return process.returncode


def wait_for_token(bus: ZenohBus, key: str, alive: bool = True, timeout: float = 15.0) -> float:
    """Block on liveliness events until `key` is (not) alive; returns seconds waited."""
    seen = threading.Event()
    start = time.monotonic()

    def on_change(changed: str, is_alive: bool) -> None:
        if changed == key and is_alive == alive:
            seen.set()

    handle = bus.subscribe_liveliness(key, on_change, history=True)
    try:
        if not alive and key not in bus.alive(key):
            return 0.0
        if not seen.wait(timeout):
            raise AssertionError(f"{key} not {'alive' if alive else 'gone'} after {timeout} s")
        return time.monotonic() - start
    finally:
        handle.close()


def poll_until(probe, timeout: float, every: float = 0.05):
    """Call `probe` until it returns something truthy (for state only a query can tell)."""
    deadline = time.monotonic() + timeout
    while True:
        result = probe()
        if result or time.monotonic() > deadline:
            assert result, f"condition not met within {timeout} s"
            return result
        time.sleep(every)


def http_json(url: str, body: dict | None = None):
    """GET `url` (or POST `body` as JSON) on loopback and decode the JSON reply."""
    data = json.dumps(body).encode() if body is not None else None
    request = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=5) as reply:
        return json.loads(reply.read())


def start_router(env: dict[str, str], log: Path, session, locked: bool = False) -> subprocess.Popen:
    """Spawn `python -m services.router` with `env`; return once `session()` (a ZenohBus
    the caller can open on it) opens, or fail with the router's log. Unless `locked`
    or given logins (ALEX_ROUTER_CREDENTIALS) it runs open (ALEX_INSECURE=1)."""
    if not locked and not env.get("ALEX_ROUTER_CREDENTIALS"):
        env = {**env, "ALEX_INSECURE": "1"}
    process = spawn(["-m", "services.router"], env, log)
    deadline = time.monotonic() + 20
    while True:
        try:
            with session():
                return process
        except Exception:
            if time.monotonic() > deadline or process.poll() is not None:
                stop(process)
                raise AssertionError(f"router did not start: {log.read_text()}") from None
            time.sleep(0.2)


@pytest.fixture(scope="module")
def router(tmp_path_factory) -> Iterator[Router]:
    port = free_port()
    log = tmp_path_factory.mktemp("router") / "router.log"
    env = {
        **os.environ,
        "ALEX_ROUTER_PORT": str(port),
        "ALEX_ZENOH_CONNECT": f"tcp/127.0.0.1:{port}",
    }
    handle = Router(port, None)  # type: ignore[arg-type]  # its process, once it answers
    handle.process = start_router(
        env,
        log,
        lambda: ZenohBus(BusSettings(zenoh_connect=handle.endpoint, connect_timeout_ms=1000)),
    )
    yield handle
    stop(handle.process)


@pytest.fixture
def prefix() -> str:
    """A key prefix per test, so tests sharing a router cannot see each other."""
    return f"t{uuid.uuid4().hex[:10]}"


@pytest.fixture
def bus(router: Router, prefix: str) -> Iterator[ZenohBus]:
    with ZenohBus(BusSettings(zenoh_connect=router.endpoint, prefix=prefix)) as client:
        yield client
