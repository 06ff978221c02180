"""A command that starts services stops them all however it is ended: SIGTERM, SIGHUP and
SIGINT take the Ctrl-C path, and after a SIGKILL of the launcher its children notice
they have lost their parent and stop by themselves."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time

import pytest

from alex_platform.lifecycle import PARENT_POLL_S
from services.launcher.processes import pid_alive
from services.runner.schedule import STAGES
from tests.integration.conftest import ROOT, free_port, local_system_env, run_pids, spawn, stop

pytestmark = pytest.mark.integration

# a running child's own clean stop after it noticed (router and device: 1.5 s at most); a
# child still starting when its launcher dies gives up with its router connect timeout
ORPHAN_BOUND_S = PARENT_POLL_S + 3.0


def _start_toy_system(tmp_path):
    env, run_dir = local_system_env(tmp_path)
    log = tmp_path / "up.log"
    up = spawn(["-m", "services.cli", "up", "sine"], env, log)
    deadline = time.monotonic() + 40
    while time.monotonic() < deadline:
        pids = run_pids(run_dir)
        if set(pids) == {"router", "sine"} and "sensor sine is up" in log.read_text():
            return up, pids, log
        assert up.poll() is None, log.read_text()
        time.sleep(0.1)
    raise AssertionError(log.read_text())


def _gone_within(pids: dict[str, int], seconds: float) -> list[str]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not any(pid_alive(p) for p in pids.values()):
            return []
        time.sleep(0.05)
    return [name for name, pid in pids.items() if pid_alive(pid)]


def _kill_groups(pids: dict[str, int]) -> None:
    for pid in pids.values():
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)


STAGE_1A = set(STAGES[0][1])  # the services stage 1a starts


def _experiment(out) -> list[str]:
    """`alex experiment` at its smallest: stage 1a's system starts, then one demonstration."""
    return [
        "-m",
        "services.cli",
        "experiment",
        "paper",
        "--demos",
        "1",
        "--corrections",
        "0",
        "--trial-seeds",
        "1000",
        "--port",
        str(free_port()),
        "--out",
        str(out),
    ]


def _wait_for_stage_1a(out, process, log=None) -> dict[str, int]:
    """The pids of stage 1a's services once all run; `process` (that started them, its
    output in `log`) must not end meanwhile."""
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        pids = run_pids(out / "run") if (out / "run").exists() else {}
        if set(pids) >= STAGE_1A:
            return pids
        assert process.poll() is None, log.read_text() if log else ""
        time.sleep(0.2)
    raise AssertionError(f"stage 1a not started: {pids}")


def _start_experiment(tmp_path):
    out, log = tmp_path / "out", tmp_path / "experiment.log"
    run = spawn(_experiment(out), {**os.environ, "NO_COLOR": "1"}, log)
    pids = _wait_for_stage_1a(out, run, log)
    deadline = time.monotonic() + 60
    while "demo 1/1" not in log.read_text():
        assert run.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.2)
    return run, pids, log


STARTERS = {"alex up": _start_toy_system, "alex experiment": _start_experiment}
SIGNALS = [signal.SIGTERM, signal.SIGHUP, signal.SIGINT]


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
@pytest.mark.parametrize("command", list(STARTERS))
def test_a_signal_stops_every_service_the_command_started(tmp_path, command, signum):
    process, pids, log = STARTERS[command](tmp_path)
    try:
        os.kill(process.pid, signum)
        process.wait(timeout=30)
        assert _gone_within(pids, 1.0) == [], log.read_text()
    finally:
        stop(process, signal.SIGKILL)
        _kill_groups(pids)


def test_alex_up_forgets_what_it_stopped(tmp_path):
    up, pids, _ = _start_toy_system(tmp_path)
    try:
        os.kill(up.pid, signal.SIGTERM)
        up.wait(timeout=20)
        assert run_pids(tmp_path / "run") == {}  # no stale pid files
    finally:
        stop(up, signal.SIGKILL)
        _kill_groups(pids)


@pytest.mark.parametrize("command", list(STARTERS))
def test_services_outlive_a_killed_launcher_only_briefly(tmp_path, command):
    process, pids, log = STARTERS[command](tmp_path)
    try:
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=5)
        assert _gone_within(pids, ORPHAN_BOUND_S) == [], log.read_text()
    finally:
        _kill_groups(pids)


ORPHANED_EXPERIMENT = """
import os, subprocess, sys
from alex_platform.lifecycle import PARENT_PID_ENV
run = subprocess.Popen(sys.argv[1:], env={**os.environ, PARENT_PID_ENV: str(os.getpid())},
                       start_new_session=True)
print(run.pid, flush=True)
run.wait()
"""


def test_an_experiment_whose_supervisor_is_killed_stops_its_system(tmp_path):
    """A test process or script that started `alex experiment` (with ALEX_PARENT_PID, as
    the fixtures do) and is SIGKILLed: the experiment stops as on SIGTERM, and so does
    everything it started."""
    out = tmp_path / "out"
    args = [sys.executable, *_experiment(out)]
    supervisor = subprocess.Popen(
        [sys.executable, "-c", ORPHANED_EXPERIMENT, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    experiment = int(supervisor.stdout.readline())
    pids: dict[str, int] = {}
    try:
        pids = _wait_for_stage_1a(out, supervisor)
        supervisor.kill()
        supervisor.wait(5)
        assert _gone_within({"experiment": experiment, **pids}, 15.0) == []
    finally:
        _kill_groups({"experiment": experiment, **pids})
