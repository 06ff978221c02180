"""`alex up` runs compose.yaml services locally; a second `alex up X` hot-plugs one more."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import ZenohBus
from services.launcher.processes import pid_alive
from tests.integration.conftest import (
    local_system_env,
    run_pids,
    spawn,
    stop,
    wait_for_token,
)

pytestmark = pytest.mark.integration


def _alive(pid: int) -> bool:
    return pid_alive(pid)  # a zombie waiting for its reaper counts as gone


def test_up_then_hot_plug_another_service(tmp_path):
    env, run_dir = local_system_env(tmp_path)
    first = spawn(["-m", "services.cli", "up", "sine"], env, tmp_path / "first.log")
    second = None
    try:
        bus = _connect(env, first, tmp_path / "first.log")
        with bus:
            wait_for_token(bus, "alex/device/sine", timeout=30)
            before = run_pids(run_dir)
            assert set(before) == {"router", "sine"}

            second = spawn(["-m", "services.cli", "up", "lamp"], env, tmp_path / "second.log")
            wait_for_token(bus, "alex/device/lamp", timeout=30)
            after = run_pids(run_dir)
            assert {k: after[k] for k in before} == before  # nothing restarted
            second_log = (tmp_path / "second.log").read_text()
            assert re.search(r"^lamp +\| started", second_log, re.M)
            assert not re.search(r"^router +\| started", second_log, re.M)

            assert stop(second, signal.SIGINT, timeout=10) == 0
            wait_for_token(bus, "alex/device/lamp", alive=False, timeout=5)
            assert all(_alive(before[name]) for name in before)
        assert stop(first, signal.SIGINT, timeout=15) == 0
        assert not any(_alive(pid) for pid in before.values())
        assert list(run_dir.glob("*.json")) == []
    finally:
        for process in (second, first):
            if process is not None:
                stop(process, signal.SIGKILL)
        for pid in run_pids(run_dir).values():  # children live in their own process groups
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)


def _connect(env, process, log) -> ZenohBus:
    import time

    deadline = time.monotonic() + 30
    settings = BusSettings(zenoh_connect=env["ALEX_ZENOH_CONNECT"], connect_timeout_ms=1000)
    while True:
        try:
            return ZenohBus(settings)
        except Exception:
            if time.monotonic() > deadline or process.poll() is not None:
                raise AssertionError(log.read_text()) from None
            time.sleep(0.2)


def test_detached_up_then_ps_and_down(tmp_path):
    env, run_dir = local_system_env(tmp_path)

    def alex(*args: str) -> str:
        result = subprocess.run(
            [sys.executable, "-m", "services.cli", *args],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 0, result.stdout + result.stderr
        return result.stdout

    try:
        alex("up", "-d", "sine")  # returns once started; the services keep running
        pids = run_pids(run_dir)
        assert set(pids) == {"router", "sine"} and all(_alive(p) for p in pids.values())
        rows = {ln.split()[0]: ln.split() for ln in alex("ps").splitlines()[1:]}
        assert set(rows) == {"router", "sine"} and {r[2] for r in rows.values()} == {"alive"}
        assert "alive" in alex("health", "device", "sine")
        alex("restart", "sine")  # a new process, counted, logging to the same file
        assert run_pids(run_dir)["sine"] != pids["sine"] and not _alive(pids["sine"])
        assert (run_dir / "sine.log").stat().st_size <= len(alex("logs", "sine").encode())
        rows = {ln.split()[0]: ln.split() for ln in alex("ps").splitlines()[1:]}
        assert rows["sine"][2] == "alive" and rows["sine"][4] == "1"
        pids = run_pids(run_dir)
        alex("down")
        assert not any(_alive(p) for p in pids.values())
        assert alex("ps").splitlines()[1:] == []
    finally:
        for pid in run_pids(run_dir).values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)


def test_ctrl_c_during_a_health_check_stops_the_start_up(tmp_path):
    compose = tmp_path / "compose.yaml"
    compose.write_text(
        "services:\n"
        "  slow:\n"
        '    command: ["python", "-c", "import time; time.sleep(120)"]\n'
        "    healthcheck:\n"
        '      test: ["CMD", "python", "-c", "raise SystemExit(1)"]\n'
        "  after:\n"
        '    command: ["python", "-c", "import time; time.sleep(120)"]\n'
        "    depends_on: {slow: {condition: service_healthy}}\n"
    )
    run_dir = tmp_path / "run"
    # no bus clients, so no logins to make (ALEX_INSECURE): none left for later tests' tools
    env = {**os.environ, "ALEX_RUN_DIR": str(run_dir), "NO_COLOR": "1", "ALEX_INSECURE": "1"}
    log = tmp_path / "up.log"
    up = spawn(["-m", "services.cli", "-f", str(compose), "up", "after"], env, log)
    try:
        deadline = time.monotonic() + 30
        while "slow" not in run_pids(run_dir) and time.monotonic() < deadline:
            time.sleep(0.1)
        slow = run_pids(run_dir)["slow"]
        time.sleep(1.0)  # inside the health-check loop now
        interrupted = time.monotonic()
        assert stop(up, signal.SIGINT, timeout=10) == 130
        assert time.monotonic() - interrupted < 8  # not the 60 s health timeout
        assert not _alive(slow) and "after" not in log.read_text().split("slow", 1)[-1]
    finally:
        stop(up)


def test_a_killed_service_comes_back_under_a_foreground_up(tmp_path):
    """compose.yaml's `restart: unless-stopped`: sine killed with SIGKILL under a
    foreground `alex up sine` is started again, counted, and is back on the bus."""
    env, run_dir = local_system_env(tmp_path)
    log = tmp_path / "up.log"
    up = spawn(["-m", "services.cli", "up", "sine"], env, log)
    try:
        bus = _connect(env, up, log)
        with bus:
            wait_for_token(bus, "alex/device/sine", timeout=30)
            first = run_pids(run_dir)["sine"]
            os.killpg(first, signal.SIGKILL)
            wait_for_token(bus, "alex/device/sine", alive=False, timeout=10)
            wait_for_token(bus, "alex/device/sine", timeout=30)
            record = json.loads((run_dir / "sine.json").read_text())
            assert record["pid"] != first and record["restarts"] == 1
            assert _alive(record["pid"])
            assert re.search(
                r"^sine +\| sine exited with -9; restarting in 0\.5 s \(restart 1\)",
                log.read_text(),
                re.M,
            ), log.read_text()
        assert stop(up, signal.SIGINT, timeout=15) == 0
        assert not _alive(record["pid"])
        assert list(run_dir.glob("*.json")) == []
    finally:
        stop(up, signal.SIGKILL)
        for pid in run_pids(run_dir).values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
