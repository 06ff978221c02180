"""`alex echo`, `list`, `describe` against a real router, as a user runs them: echo piped
into `head` ends quietly, an unknown device is one line and exit 2."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import pytest

from schemas import encode
from schemas.devices import DeviceDescription, SignalSpec
from schemas.signals import DeviceSample
from tests.integration.conftest import ROOT, service_env

pytestmark = pytest.mark.integration

DISTANCE = DeviceDescription(
    id="distance", kind="sensor", signals=(SignalSpec(name="range", min=0.0, max=5.0, unit="m"),)
)


@pytest.fixture
def distance(bus, prefix):
    """A stand-in distance sensor on the bus: token, describe, 50 samples a second."""
    stop = threading.Event()
    handles = [
        bus.declare_queryable(f"{prefix}/device/distance/describe", lambda k, p: encode(DISTANCE)),
        bus.declare_token(f"{prefix}/device/distance"),
    ]

    def publish() -> None:
        tick = 0
        while not stop.wait(0.02):
            sample = DeviceSample(
                device="distance", tick=tick, sim_time=tick * 0.05, seq=tick, values={"range": 1.0}
            )
            bus.put(f"{prefix}/signal/distance", encode(sample))
            tick += 1

    publisher = threading.Thread(target=publish, daemon=True)
    publisher.start()
    yield
    stop.set()
    publisher.join(timeout=2)
    for handle in handles:
        handle.close()


def test_echo_into_head_ends_cleanly_on_the_closed_pipe(router, prefix, distance):
    alex = f"{sys.executable} -m services.cli"
    result = subprocess.run(
        [
            "bash",
            "-o",
            "pipefail",
            "-c",
            f"{alex} echo distance 2>err.txt | head -3; "
            "s=$?; cat err.txt >&2; rm -f err.txt; exit $s",
        ],
        cwd=ROOT,
        env=service_env(router, prefix),
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = result.stdout.splitlines()
    assert len(lines) == 3 and all(ln.endswith("range=1") for ln in lines), result.stdout
    assert "Traceback" not in result.stderr and "BrokenPipe" not in result.stderr, result.stderr
    assert result.returncode == 0, result.stderr


def test_list_and_describe_a_live_device_and_refuse_an_unknown_one(
    router, prefix, distance, tmp_path
):
    def alex(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "services.cli", *args],
            cwd=ROOT,
            env=service_env(router, prefix, ALEX_RUN_DIR=str(tmp_path / "run")),
            capture_output=True,
            text=True,
            timeout=60,
        )

    listed = alex("list")
    assert listed.returncode == 0, listed.stderr
    assert any(
        ln.split()[:3] == ["distance", "sensor", "alive"] for ln in listed.stdout.splitlines()
    )
    described = alex("describe", "distance")
    assert described.returncode == 0, described.stderr
    assert "  range  0 .. 5 m" in described.stdout.splitlines()
    unknown = alex("describe", "nosuch")
    assert unknown.returncode == 2 and unknown.stdout == ""
    assert unknown.stderr.splitlines() == [
        f"alex describe: no device 'nosuch' answered on {prefix}/device/nosuch/describe; "
        "alive: distance"
    ]


def test_hz_shows_the_rate_then_gone_once_the_token_left(router, bus, prefix):
    token = bus.declare_token(f"{prefix}/device/distance")
    hz = subprocess.Popen(
        [sys.executable, "-m", "services.cli", "hz", "distance", "--window", "1"],
        cwd=ROOT,
        env=service_env(router, prefix),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 4.0  # its session opens, then 50 samples a second
        tick = 0
        while time.monotonic() < deadline:
            sample = DeviceSample(
                device="distance", tick=tick, sim_time=0.0, seq=tick, values={"range": 1.0}
            )
            bus.put(f"{prefix}/signal/distance", encode(sample))
            tick += 1
            time.sleep(0.02)
        token.close()
        time.sleep(2.0)
    finally:
        hz.send_signal(signal.SIGINT)
        out, err = hz.communicate(timeout=15)
    assert hz.returncode == 0, err
    blocks = [b for b in out.split("--- ") if b.strip()]
    rates = [float(b.split("distance/range")[1].split()[0]) for b in blocks if "range" in b]
    assert rates and 30 < max(rates) < 70, out  # about 50 Hz
    assert "gone" in blocks[-1] and "Hz" not in blocks[-1], out
