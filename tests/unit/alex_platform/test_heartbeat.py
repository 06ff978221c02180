"""The heartbeat file: rate-limited on an injected clock, only while the session is up,
and the shell one-liner of compose.yaml judging its age."""

from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path

import pytest

from alex_platform.heartbeat import (
    DEFAULT_HEALTH_DIR,
    MAX_AGE_S,
    Heartbeat,
    for_service,
    health_dir,
    heartbeat_path,
    shell_check,
)


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_first_beat_touches_the_file_then_at_most_once_per_interval(tmp_path: Path) -> None:
    clock = Clock()
    beat = Heartbeat("world", tmp_path, clock=clock, interval_s=1.0)
    assert not beat.path.exists()
    assert beat.beat()
    assert beat.path == tmp_path / "world" and beat.path.exists()
    os.utime(beat.path, (0, 0))  # mark it: a beat that touches it moves the mtime
    clock.now += 0.5
    assert not beat.beat()
    assert beat.path.stat().st_mtime == 0
    clock.now += 0.5
    assert beat.beat()
    assert beat.path.stat().st_mtime > 0
    assert beat.beats == 2


def test_no_beat_while_the_session_is_down_and_at_once_when_it_is_back(tmp_path: Path) -> None:
    clock, up = Clock(), [False]
    beat = Heartbeat("tutor", tmp_path, connected=lambda: up[0], clock=clock)
    assert not beat.beat()
    assert not beat.path.exists()
    up[0] = True
    assert beat.beat()
    up[0] = False
    clock.now += 1.0
    assert not beat.beat()
    up[0] = True
    clock.now += 0.01  # the session came back: no waiting for the interval
    assert beat.beat()


def test_a_file_of_an_earlier_run_is_removed_at_start_and_on_clear(tmp_path: Path) -> None:
    old = tmp_path / "router"
    old.touch()
    beat = Heartbeat("router", tmp_path, clock=Clock())
    assert not old.exists()
    beat.beat()
    beat.clear()
    assert not old.exists()


def test_an_unwritable_folder_never_raises(tmp_path: Path) -> None:
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("")
    beat = Heartbeat("door", blocker, clock=Clock())
    assert not beat.beat()
    assert not beat.beat()


def test_the_folder_comes_from_alex_health_dir(tmp_path: Path) -> None:
    assert health_dir({}) == Path(DEFAULT_HEALTH_DIR)
    assert health_dir({"ALEX_HEALTH_DIR": str(tmp_path)}) == tmp_path
    assert heartbeat_path("camera", {"ALEX_HEALTH_DIR": str(tmp_path)}) == tmp_path / "camera"
    beat = for_service("camera", env={"ALEX_HEALTH_DIR": str(tmp_path)})
    assert beat.path == tmp_path / "camera"


def test_pulse_beats_until_stopped_then_clears(tmp_path: Path) -> None:
    beat = Heartbeat("dashboard", tmp_path, interval_s=0.01)
    stop = threading.Event()
    seen: list[bool] = []

    def wait(timeout: float) -> bool:
        seen.append(beat.path.exists())
        if len(seen) >= 3:
            stop.set()
        return stop.wait(timeout)

    beat.pulse(wait)
    assert seen[0]  # it beat before its first wait
    assert not beat.path.exists()


def _check(service: str, env_dir: Path, max_age_s: int = MAX_AGE_S) -> int:
    env = {"PATH": os.environ["PATH"], "ALEX_HEALTH_DIR": str(env_dir)}
    return subprocess.run(["sh", "-c", shell_check(service, max_age_s)], env=env).returncode


@pytest.mark.parametrize(
    "age_s, healthy", [(0, True), (MAX_AGE_S - 2, True), (MAX_AGE_S + 1, False)]
)
def test_the_shell_check_passes_while_the_file_is_young(
    tmp_path: Path, age_s: int, healthy: bool
) -> None:
    path = tmp_path / "world"
    path.touch()
    then = time.time() - age_s
    os.utime(path, (then, then))
    assert (_check("world", tmp_path) == 0) is healthy


def test_the_shell_check_fails_without_a_file(tmp_path: Path) -> None:
    assert _check("world", tmp_path) != 0
    assert _check("world", tmp_path / "missing") != 0
