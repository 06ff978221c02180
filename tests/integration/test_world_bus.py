"""The world and every rover device as real processes on a real router, in lock-step."""

from __future__ import annotations

import threading
import time

import pytest

from alex_platform.bus import Message, QueryRejected
from schemas import decode, encode
from schemas.world import WorldControl, WorldStatus, WorldTruth
from tests.integration.conftest import poll_until, service_env, spawn, stop, wait_for_token

pytestmark = pytest.mark.integration

DEVICES = ("distance", "encoders", "camera", "left-wheel", "right-wheel", "door")
SIGNALS = {"distance/range", "encoders/left", "encoders/right"} | {
    f"camera/{c}_{a}" for c in ("blue", "white", "green", "red", "yellow") for a in "xy"
}


class Recorder:
    """Collects truth, signal ids (one device sample per device and tick carries them
    all) and camera frame ticks; wakes waiters on truth."""

    def __init__(self, bus, prefix):
        self.prefix, self.truths, self.signal_keys, self.frames = prefix, [], set(), []
        self.cond = threading.Condition()
        bus.subscribe(f"{prefix}/world/truth", self._on_truth)
        bus.subscribe(f"{prefix}/signal/*", self._on_sample)
        bus.subscribe(f"{prefix}/world/raw/camera", lambda m: self.frames.append(m))

    def _on_sample(self, message: Message) -> None:
        sample = decode(message.key, message.payload, self.prefix)
        self.signal_keys.update(sample.signal_ids())

    def _on_truth(self, message: Message) -> None:
        truth = decode(message.key, message.payload, self.prefix)
        with self.cond:
            self.truths.append(truth)
            self.cond.notify_all()

    def wait(self, predicate, timeout: float) -> WorldTruth:
        with self.cond:
            ok = self.cond.wait_for(lambda: self.truths and predicate(self.truths[-1]), timeout)
            assert ok, f"timed out; last truth: {self.truths[-1] if self.truths else None}"
            return self.truths[-1]


def _known(status: WorldStatus) -> WorldStatus | None:
    ready = set(status.effectors) == {"left-wheel", "right-wheel", "door"}
    return status if ready and {"distance", "encoders", "camera"} <= set(status.sensors) else None


def _control(bus, prefix, **request) -> WorldStatus:
    [reply] = bus.get(f"{prefix}/world/control", encode(WorldControl(**request)), timeout=10)
    return decode(reply.key, reply.payload, prefix)


@pytest.fixture
def system(router, prefix, bus, tmp_path):
    env = service_env(
        router,
        prefix,
        ALEX_WORLD_CLOCK="lockstep",
        ALEX_WORLD_AUTOSTART="false",
        ALEX_TUTOR_MODE="demonstrate",
    )
    processes = {"world": spawn(["-m", "services.world"], env, tmp_path / "world.log")}
    for device in DEVICES:
        processes[device] = spawn(["-m", "devices", device], env, tmp_path / f"{device}.log")
    processes["tutor"] = spawn(["-m", "services.tutor"], env, tmp_path / "tutor.log")
    try:
        wait_for_token(bus, f"{prefix}/service/world", timeout=60)
        wait_for_token(bus, f"{prefix}/service/tutor", timeout=60)
        for device in DEVICES:
            wait_for_token(bus, f"{prefix}/device/{device}", timeout=60)
        yield processes
    finally:
        for process in processes.values():
            stop(process)


def test_tutor_drives_through_the_door_over_the_bus(system, bus, prefix):
    recorder = Recorder(bus, prefix)
    # the world describes devices as they join: poll its status until it knows them all
    status = poll_until(lambda: _known(_control(bus, prefix, command="status")), timeout=20)
    assert set(status.effectors) == {"left-wheel", "right-wheel", "door"}
    started = time.monotonic()
    with pytest.raises(QueryRejected, match="command"):  # an error reply, not a timeout
        bus.get(f"{prefix}/world/control", b'{"command": "explode"}', timeout=10)
    assert time.monotonic() - started < 5.0  # not the 10 s timeout
    assert _control(bus, prefix, command="reset", seed=3, max_ticks=900).paused is False

    final = recorder.wait(lambda t: t.complete or t.sim_time >= 45.0, timeout=240)
    assert final.complete, final
    assert final.area == "B" and final.door_opening < 0.05
    assert final.door_reached and final.collisions == 0
    assert SIGNALS <= recorder.signal_keys
    assert len(recorder.frames) > 50  # rendered every tick while the camera lives

    stop(system["camera"])
    wait_for_token(bus, f"{prefix}/device/camera", alive=False, timeout=5)
    frames_before = len(recorder.frames)
    _control(bus, prefix, command="reset", seed=4, max_ticks=900)
    start = recorder.wait(lambda t: t.seed == 4, timeout=30).tick
    recorder.wait(lambda t: t.seed == 4 and t.tick >= start + 40, timeout=60)
    assert len(recorder.frames) == frames_before  # no camera device: no rendering
    assert all(p.poll() is None for name, p in system.items() if name != "camera")
