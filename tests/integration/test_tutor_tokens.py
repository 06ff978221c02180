"""The tutor as a process on a real Zenoh router: it says it teaches the door only while
a door device lives (a door learner would otherwise wait on a tutor of nothing)."""

from __future__ import annotations

import pytest

from tests.integration.conftest import service_env, spawn, stop, wait_for_token

pytestmark = pytest.mark.integration


def test_the_tutors_door_token_follows_the_door_device(router, prefix, bus, tmp_path):
    log = tmp_path / "tutor.log"
    process = spawn(["-m", "services.tutor"], service_env(router, prefix), log)
    try:
        wait_for_token(bus, f"{prefix}/service/tutor")
        assert bus.alive(f"{prefix}/tutor/*") == [
            f"{prefix}/tutor/left-wheel",
            f"{prefix}/tutor/right-wheel",
        ]
        door = bus.declare_token(f"{prefix}/device/door")
        wait_for_token(bus, f"{prefix}/tutor/door", timeout=5)
        door.close()
        wait_for_token(bus, f"{prefix}/tutor/door", alive=False, timeout=5)
        bus.declare_token(f"{prefix}/device/door")  # plugged in again
        wait_for_token(bus, f"{prefix}/tutor/door", timeout=5)
    finally:
        assert stop(process) == 0, log.read_text()
