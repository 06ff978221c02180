"""The runner's episode loop against a real world service on the in-memory bus."""

from __future__ import annotations

import threading

import pytest

from alex_platform.memory_bus import MemoryBus
from services.runner.system import System
from services.world.core import World
from services.world.ending import EndRule
from services.world.service import WorldService


class DroppingBus:
    """A bus client that loses the world's truths from tick `drop_from` on (a congested
    link dropping samples), and passes everything else through."""

    def __init__(self, bus, drop_from: int) -> None:
        self._bus, self.drop_from = bus, drop_from

    def __getattr__(self, name):
        return getattr(self._bus, name)

    def subscribe(self, key_expr, callback):
        if not key_expr.endswith("world/truth"):
            return self._bus.subscribe(key_expr, callback)

        def lossy(message):
            if b'"tick":' in message.payload:
                tick = int(message.payload.split(b'"tick":')[1].split(b",")[0])
                if tick >= self.drop_from:
                    return
            callback(message)

        return self._bus.subscribe(key_expr, lossy)


@pytest.fixture
def rig(tmp_path):
    hub = MemoryBus()
    world = World()
    service = WorldService(world, hub.attach(), clock="lockstep", autostart=False).start()
    stop = threading.Event()
    loop = threading.Thread(target=service.run, args=(stop,), daemon=True)
    loop.start()
    system = System(tmp_path / "run", 7447, tmp_path / "services.log")
    yield hub, service, system
    system.log.close()
    stop.set()
    loop.join(5)
    world.close()
    hub.close()


def test_an_episode_the_world_ends_is_recorded_to_its_last_tick(rig):
    hub, service, system = rig
    system.attach(hub.attach())
    episode = system.run_episode(3, 500, end=EndRule(stuck_ticks=10), timeout_s=20)
    assert len(episode.truths) == 10 and service.ended  # no effector: the rover stands


def test_an_end_whose_last_truths_were_lost_does_not_hang_the_runner(rig):
    hub, service, system = rig
    system.attach(DroppingBus(hub.attach(), drop_from=5))  # ticks 1-4 of the first episode
    episode = system.run_episode(3, 500, end=EndRule(stuck_ticks=10), timeout_s=20)
    assert service.ended and 0 < len(episode.truths) < 10
    assert episode.wall_s < 10  # it asked the world, not waited out its timeout


@pytest.mark.parametrize(
    "shell, takes",
    [
        ({"ALEX_ZENOH_USER": "alice", "ALEX_ZENOH_PASSWORD": "s3cret"}, "alice:s3cret"),
        ({"ALEX_ZENOH_USER": "alice"}, ""),  # no password: no login, any session
        ({"ALEX_ROUTER_CREDENTIALS": "bob:pw"}, ""),  # the shell's router logins are not its own
    ],
)
def test_the_private_router_takes_the_login_its_sessions_give(tmp_path, monkeypatch, shell, takes):
    for name in ("ALEX_ZENOH_USER", "ALEX_ZENOH_PASSWORD", "ALEX_ROUTER_CREDENTIALS"):
        monkeypatch.delenv(name, raising=False)
    for name, value in shell.items():
        monkeypatch.setenv(name, value)
    system = System(tmp_path / "run", 7447, tmp_path / "services.log")
    system.log.close()
    assert system.env["ALEX_ROUTER_CREDENTIALS"] == takes
    own = system.bus_settings()  # the runner's own session logs in as its services do
    assert (own.zenoh_user, own.zenoh_password) == (
        shell.get("ALEX_ZENOH_USER"),
        shell.get("ALEX_ZENOH_PASSWORD"),
    )
    assert own.zenoh_connect == "tcp/127.0.0.1:7447"


def test_a_login_the_private_router_cannot_take_is_refused_up_front(tmp_path, monkeypatch):
    monkeypatch.setenv("ALEX_ZENOH_USER", "alice")
    monkeypatch.setenv("ALEX_ZENOH_PASSWORD", "two words")
    with pytest.raises(ValueError, match="no comma or space"):
        System(tmp_path / "run", 7447, tmp_path / "services.log")
