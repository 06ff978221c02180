"""The user's tools: `alex tutor run --json`, `alex world snapshot`, `alex teleop` in a terminal."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import pytest

from schemas import decode
from schemas.actions import TutorAction
from tests.integration.conftest import ROOT, service_env

pytestmark = pytest.mark.integration


def _alex(*args: str, env=None, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "services.cli", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        **kwargs,
    )


def test_tutor_run_prints_only_json():
    result = _alex("tutor", "run", "--seed", "3", "--json")
    assert result.returncode == 0, result.stderr
    outcome = json.loads(result.stdout)
    assert outcome["complete"] is True and outcome["collisions"] == 0
    assert {"sim_time", "path_length", "seed"} <= set(outcome)


def test_world_snapshot_writes_two_pngs(tmp_path):
    result = _alex(
        "world", "snapshot", "--seed", "2", "--out", str(tmp_path), "--pose", "2.8,2.0,0.0"
    )
    assert result.returncode == 0, result.stderr
    for name in ("arena-2.png", "camera-2.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "white" in result.stdout and "-1.0,-1.0" not in result.stdout.split("white")[1][:12]


def test_teleop_keys_become_human_tutor_commands(router, bus, prefix):
    received: dict[str, list[TutorAction]] = {}
    seen = threading.Condition()

    def on_tutor(message):
        with seen:
            received.setdefault(message.key.rsplit("/", 1)[1], []).append(
                decode(message.key, message.payload, prefix)
            )
            seen.notify_all()

    bus.subscribe(f"{prefix}/tutor/*", on_tutor)
    primary, secondary = os.openpty()
    process = subprocess.Popen(
        [sys.executable, "-m", "services.cli", "teleop"],
        cwd=ROOT,
        env=service_env(router, prefix),
        stdin=secondary,
        stdout=secondary,
        stderr=subprocess.DEVNULL,
    )
    os.close(secondary)
    try:
        shown = b""
        while b"q: quit" not in shown:  # the help line comes once the terminal is in cbreak
            chunk = os.read(primary, 1024)
            assert chunk, "teleop closed its terminal"
            shown += chunk

        def wait_for(effector, value):
            with seen:
                assert seen.wait_for(
                    lambda: any(
                        a.value == value and a.source == "human" for a in received.get(effector, [])
                    ),
                    timeout=30,
                ), received.get(effector)

        os.write(primary, b"\x1b[A")  # up arrow: forward
        wait_for("left-wheel", 100.0)
        wait_for("right-wheel", 100.0)
        os.write(primary, b"o")
        wait_for("door", 1.0)
        os.write(primary, b"\x1b[D")  # left arrow: spin left
        wait_for("left-wheel", -50.0)
        os.write(primary, b"q")
        assert process.wait(timeout=10) == 0
        with seen:  # stops the wheels on the way out (the last message may still be on its way)
            assert seen.wait_for(lambda: received["left-wheel"][-1].value == 0.0, timeout=5), (
                received["left-wheel"][-3:]
            )
    finally:
        if process.poll() is None:
            process.kill()
        os.close(primary)
