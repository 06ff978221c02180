"""compose.yaml's healthchecks on real processes: healthy while a service works, unhealthy
once it is stuck (SIGSTOP) or has lost its router, healthy again when it recovers."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest

from alex_platform.heartbeat import MAX_AGE_S
from alex_platform.settings import BusSettings, free_port
from alex_platform.zenoh_bus import ZenohBus
from services.launcher.compose import load_compose
from tests.integration.conftest import (
    ROOT,
    poll_until,
    service_env,
    spawn,
    start_router,
    stop,
)

pytestmark = pytest.mark.integration

SERVICES = load_compose(ROOT / "compose.yaml", {})
UNHEALTHY_WITHIN_S = MAX_AGE_S + 3.0  # the file's age bound, `stat`'s whole seconds, slack


def healthy(service: str, env: dict[str, str]) -> bool:
    """compose.yaml's healthcheck of `service`, run as the launcher runs it (sh -c)."""
    check = SERVICES[service].healthcheck
    assert check[:2] == ("sh", "-c"), check
    return subprocess.run(list(check), env=env, capture_output=True, timeout=5).returncode == 0


@pytest.mark.parametrize(
    "service, args",
    [
        ("lamp", ["-m", "devices", "lamp"]),  # an effector: its watchdog loop beats
        ("sine", ["-m", "devices", "sine"]),  # a self-timed sensor: its publish loop
        ("tutor", ["-m", "services.tutor"]),  # callbacks only: its main thread
    ],
)
def test_a_stuck_service_turns_unhealthy_and_back(router, prefix, tmp_path, service, args):
    env = service_env(router, prefix, ALEX_HEALTH_DIR=str(tmp_path / "health"))
    process = spawn(args, env, tmp_path / f"{service}.log")
    try:
        poll_until(lambda: healthy(service, env), timeout=30, every=0.2)
        os.killpg(process.pid, signal.SIGSTOP)
        poll_until(lambda: not healthy(service, env), timeout=UNHEALTHY_WITHIN_S, every=0.2)
        os.killpg(process.pid, signal.SIGCONT)
        poll_until(lambda: healthy(service, env), timeout=10, every=0.2)
    finally:
        os.killpg(process.pid, signal.SIGCONT)
        stop(process)
    assert not (tmp_path / "health" / service).exists()  # a clean stop removes it


def test_a_service_without_its_router_turns_unhealthy(tmp_path: Path):
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    env = {
        **os.environ,
        "ALEX_ROUTER_PORT": str(port),
        "ALEX_ZENOH_CONNECT": endpoint,
        "ALEX_HEALTH_DIR": str(tmp_path / "health"),
    }
    router = start_router(
        env,
        tmp_path / "router.log",
        lambda: ZenohBus(BusSettings(zenoh_connect=endpoint, connect_timeout_ms=1000)),
    )
    lamp = spawn(["-m", "devices", "lamp"], env, tmp_path / "lamp.log")
    try:
        poll_until(lambda: healthy("router", env) and healthy("lamp", env), timeout=30, every=0.2)
        stop(router)
        poll_until(lambda: not healthy("lamp", env), timeout=UNHEALTHY_WITHIN_S, every=0.2)
        assert lamp.poll() is None  # alive, waiting for its router: only not healthy
    finally:
        stop(lamp)
        stop(router)
