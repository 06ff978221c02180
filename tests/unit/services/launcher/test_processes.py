"""The launcher's pid files and child output, with real child processes (no bus)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time

import pytest

from alex_platform.heartbeat import shell_check
from services.launcher.processes import Launcher, LaunchError, start_ticks


# these services are no bus clients: no logins to make (the locked default: test_locked_*)
def _env() -> dict[str, str]:
    return {**os.environ, "ALEX_INSECURE": "1"}


def _launcher(tmp_path, command: str) -> Launcher:
    compose = tmp_path / "compose.yaml"
    compose.write_text(f"services:\n  svc: {{command: {json.dumps(command)}}}\n")
    return Launcher(compose, env=_env(), run_dir=tmp_path / "run", out=io.StringIO(), colour=False)


def test_a_pid_file_whose_pid_was_reused_names_no_running_service(tmp_path):
    launcher = _launcher(tmp_path, "true")
    stranger = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        pid_file = launcher.run_dir / "svc.json"
        pid_file.parent.mkdir(parents=True)
        pid_file.write_text(
            json.dumps({"pid": stranger.pid, "start_ticks": start_ticks(stranger.pid)})
        )
        assert launcher.running_pid("svc") == stranger.pid  # the process it started
        pid_file.write_text(
            json.dumps({"pid": stranger.pid, "start_ticks": start_ticks(stranger.pid) - 1})
        )
        assert launcher.running_pid("svc") is None  # another process under the same pid
        launcher.stop(["svc"], timeout_s=0.5)  # so `alex down` leaves it alone
        assert stranger.poll() is None
    finally:
        stranger.kill()
        stranger.wait()


def test_output_that_is_not_utf8_is_shown_and_the_child_still_stops(tmp_path):
    code = (
        "import sys, time; sys.stdout.buffer.write(b'bad \\xff byte\\n'); "
        "sys.stdout.flush(); print('A' * 5, flush=True); time.sleep(30)"
    )
    launcher = _launcher(tmp_path, f"python -c {json.dumps(code)}")
    launcher.up(["svc"])
    deadline = time.monotonic() + 10
    while "| AAAAA" not in launcher.out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.05)
    launcher.stop(timeout_s=2.0)
    shown = launcher.out.getvalue()
    assert "| bad \ufffd byte" in shown and "| AAAAA" in shown, shown
    assert launcher.running_pid("svc") is None


def test_an_older_pid_file_without_a_start_time_needs_the_same_command(tmp_path):
    launcher = _launcher(tmp_path, "true")
    command = [sys.executable, "-c", "import time; time.sleep(30)"]
    process = subprocess.Popen(command)
    try:
        pid_file = launcher.run_dir / "svc.json"
        pid_file.parent.mkdir(parents=True)
        pid_file.write_text(json.dumps({"pid": process.pid, "command": command}))
        assert launcher.running_pid("svc") == process.pid
        pid_file.write_text(json.dumps({"pid": process.pid, "command": ["python", "other"]}))
        assert launcher.running_pid("svc") is None
    finally:
        process.kill()
        process.wait()


BEATING = (
    "import time; from alex_platform.heartbeat import for_service; time.sleep({delay}); "
    "beat = for_service('svc'); [beat.beat() or time.sleep(0.1) for _ in range(300)]"
)


def _with_heartbeat_check(tmp_path, code: str) -> Launcher:
    """`svc` runs `code` and has the heartbeat healthcheck of compose.yaml (CMD-SHELL);
    `after` waits for it to be healthy."""
    compose = tmp_path / "compose.yaml"
    check = shell_check("svc").replace("$", "$$")  # compose's escape, as in compose.yaml
    compose.write_text(
        "services:\n"
        f"  svc:\n    command: {json.dumps(['python', '-c', code])}\n"
        f"    healthcheck: {{test: {json.dumps(['CMD-SHELL', check])}, interval: 1s}}\n"
        "  after: {command: 'python -c \"import time; time.sleep(30)\"', "
        "depends_on: {svc: {condition: service_healthy}}}\n"
    )
    env = {k: v for k, v in _env().items() if k != "ALEX_HEALTH_DIR"}
    return Launcher(compose, env=env, run_dir=tmp_path / "run", out=io.StringIO(), colour=False)


def test_up_waits_for_the_heartbeat_healthcheck_run_by_sh_in_the_service_env(tmp_path):
    launcher = _with_heartbeat_check(tmp_path, BEATING.format(delay=1.0))
    try:
        started = time.monotonic()
        assert launcher.up(["after"], health_timeout_s=30) == ["svc", "after"]
        assert time.monotonic() - started >= 1.0  # not before its first beat
        assert "svc   | healthy" in launcher.out.getvalue()
        # the run's own folder, given to the service and to its healthcheck alike
        assert (tmp_path / "run" / "health" / "svc").exists()
        assert launcher.service_env(launcher.services["svc"])["ALEX_HEALTH_DIR"] == str(
            tmp_path / "run" / "health"
        )
    finally:
        launcher.stop(timeout_s=2.0)


def test_a_heartbeat_left_by_an_earlier_run_does_not_pass_for_this_one(tmp_path):
    launcher = _with_heartbeat_check(tmp_path, "import time; time.sleep(30)")  # never beats
    stale = tmp_path / "run" / "health" / "svc"
    stale.parent.mkdir(parents=True)
    stale.touch()
    try:
        with pytest.raises(LaunchError, match="not healthy"):
            launcher.up(["after"], health_timeout_s=2)
    finally:
        launcher.stop(timeout_s=2.0)


def test_restart_starts_a_new_process_counted_and_status_shows_a_dead_one(tmp_path):
    launcher = _launcher(tmp_path, "sleep 30")
    try:
        launcher.up(["svc"])
        first = launcher.running_pid("svc")
        launcher.restart("svc")
        [status] = launcher.status()
        assert status.alive and status.pid != first and status.restarts == 1
        os.killpg(status.pid, 9)  # it crashes: its pid file stays, dead
        launcher.children["svc"].wait(5)
        [status] = launcher.status()
        assert not status.alive and status.restarts == 1
        launcher.restart("svc")
        assert launcher.status()[0].alive and launcher.status()[0].restarts == 2
    finally:
        launcher.stop()


CRASH = 'python -c "import sys; sys.exit(3)"'


def _policy_launcher(tmp_path, command: str, restart: str) -> tuple[Launcher, list[float]]:
    """A launcher of one service `svc` under `restart`, on a clock the test moves."""
    compose = tmp_path / "compose.yaml"
    compose.write_text(
        f"services:\n  svc: {{command: {json.dumps(command)}, restart: {json.dumps(restart)}}}\n"
    )
    launcher = Launcher(
        compose, env=_env(), run_dir=tmp_path / "run", out=io.StringIO(), colour=False
    )
    now = [0.0]
    launcher.clock = lambda: now[0]
    return launcher, now


def _exited(launcher: Launcher) -> int:
    return launcher.children["svc"].wait(10)


@pytest.mark.parametrize("restart", ["unless-stopped", "always", "on-failure"])
def test_a_service_that_exits_is_restarted_with_a_growing_back_off_and_counted(tmp_path, restart):
    launcher, now = _policy_launcher(tmp_path, CRASH, restart)
    try:
        launcher.up(["svc"])
        delays = []
        for restarts in range(1, 7):
            assert _exited(launcher) == 3
            first = launcher.children["svc"]
            launcher.supervise()  # it exited: its restart is scheduled
            [status] = launcher.status()
            assert status.restarting and not status.alive and status.restarts == restarts - 1
            due = launcher._due["svc"]
            delays.append(due - now[0])
            now[0] = due - 0.01
            launcher.supervise()  # not yet due
            assert launcher.children["svc"] is first
            now[0] = due
            launcher.supervise()
            assert launcher.children["svc"] is not first
            [status] = launcher.status()
            assert not status.restarting and status.restarts == restarts
            now[0] += 0.1  # it ran 0.1 s
        assert delays == [0.5, 1.0, 2.0, 4.0, 8.0, 10.0]
        shown = launcher.out.getvalue()
        assert "svc | svc exited with 3; restarting in 0.5 s (restart 1)" in shown, shown
        assert "restarting in 10 s (restart 6)" in shown
        _exited(launcher)
        now[0] += 30.0  # a run of 30 s: the back-off starts over
        launcher.supervise()
        assert launcher._due["svc"] - now[0] == 0.5
    finally:
        launcher.stop(timeout_s=2.0)


@pytest.mark.parametrize(("restart", "command"), [("no", CRASH), ("on-failure", "true")])
def test_a_service_is_not_restarted_without_a_policy_for_its_exit(tmp_path, restart, command):
    launcher, now = _policy_launcher(tmp_path, command, restart)
    try:
        launcher.up(["svc"])
        first = launcher.children["svc"]
        _exited(launcher)
        for _ in range(3):
            launcher.supervise()
            now[0] += 20.0
        assert launcher.children["svc"] is first and not launcher._due
        [status] = launcher.status()
        assert not status.alive and not status.restarting and status.restarts == 0
        assert "restarting" not in launcher.out.getvalue()
    finally:
        launcher.stop(timeout_s=2.0)


def test_stop_during_the_back_off_cancels_the_restart_and_wait_returns(tmp_path):
    import threading

    launcher, _ = _policy_launcher(tmp_path, CRASH, "unless-stopped")
    launcher.clock = time.monotonic
    launcher.backoff_initial_s = 60.0
    stop = threading.Event()
    launcher.up(["svc"])
    first = launcher.children["svc"]
    waiter = threading.Thread(target=launcher.wait, args=(stop, 0.02))
    waiter.start()
    try:
        deadline = time.monotonic() + 10
        while "svc" not in launcher._due and time.monotonic() < deadline:
            time.sleep(0.02)
        assert launcher.status()[0].restarting
        launcher.stop(timeout_s=2.0)
        waiter.join(5)
        assert not waiter.is_alive()  # nothing runs or waits any more: wait() is done
        assert launcher.children["svc"] is first and launcher.status() == []
    finally:
        stop.set()
        waiter.join(5)


def test_a_service_stopped_by_another_launcher_is_not_restarted(tmp_path):
    """`alex down svc` from another process while this launcher supervises it: running,
    or waiting for its restart."""
    launcher, now = _policy_launcher(tmp_path, "sleep 30", "always")
    other = Launcher(
        tmp_path / "compose.yaml", env=_env(), run_dir=tmp_path / "run", out=io.StringIO()
    )
    try:
        launcher.up(["svc"])
        first = launcher.children["svc"]
        other.stop(["svc"], timeout_s=2.0)
        _exited(launcher)
        launcher.supervise()
        now[0] += 20.0
        launcher.supervise()
        assert launcher.children["svc"] is first and launcher.status() == []

        launcher.up(["svc"])  # started again, and now it crashes:
        os.killpg(launcher.children["svc"].pid, 9)
        assert _exited(launcher) == -9
        launcher.supervise()
        assert launcher.status()[0].restarting
        other.stop(["svc"], timeout_s=2.0)  # during the back-off
        now[0] += 20.0
        launcher.supervise()
        assert launcher.status() == [] and launcher.children["svc"].returncode == -9
    finally:
        launcher.stop(timeout_s=2.0)
