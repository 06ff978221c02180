"""`python -m services.world`: the PyBullet world on the bus (settings from `ALEX_*`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic_settings import SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings
from services.world.layout import DEFAULT_OBSTACLES

if TYPE_CHECKING:
    from services.world.core import WorldConfig


class WorldSettings(BusSettings):
    """`ALEX_WORLD_CLOCK` realtime|lockstep, `ALEX_WORLD_SEED`, `ALEX_WORLD_EPISODE_S`,
        `ALEX_WORLD_DEADLINE_S` (lock-step barrier), `ALEX_WORLD_SILENT_S` (an effector silent
    this long is stepped at its safe default), `ALEX_WORLD_AUTOSTART`,
        `ALEX_CAMERA_WIDTH` / `ALEX_CAMERA_HEIGHT`, `ALEX_WORLD_BEAM_DEG` /
        `ALEX_WORLD_BEAM_RAYS` (the distance sensor's beam; default one thin ray),
        `ALEX_WORLD_OBSTACLES` (their colour: yellow, which the camera reports, or grey)."""

    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")
    world_clock: Literal["realtime", "lockstep"] = "realtime"
    world_seed: int = 0
    world_control_hz: int = 20
    world_episode_s: float = 60.0
    world_deadline_s: float = 2.0  # > a learner's wait for its tutor (1.5 s)
    world_silent_s: float = 1.5  # an effector silent this long is at its safe default
    world_autostart: bool = True
    camera_width: int = 160
    camera_height: int = 120
    world_beam_deg: float = 0.0
    world_beam_rays: int = 1
    world_obstacles: str = DEFAULT_OBSTACLES


def world_config(settings: WorldSettings) -> WorldConfig:
    from services.world.core import WorldConfig

    return WorldConfig(
        control_hz=settings.world_control_hz,
        camera_width=settings.camera_width,
        camera_height=settings.camera_height,
        beam_deg=settings.world_beam_deg,
        beam_rays=settings.world_beam_rays,
        obstacles=settings.world_obstacles,
    )


def main() -> None:
    log = setup_logging("world")
    settings = WorldSettings()
    stop = stop_event()
    from alex_platform.zenoh_bus import ZenohBus
    from services.world.core import World
    from services.world.service import WorldService

    with World(world_config(settings)) as world, ZenohBus(settings) as bus:
        heartbeat = for_service("world", bus.connected)
        service = WorldService(
            world,
            bus,
            settings.prefix,
            settings.world_clock,
            settings.world_seed,
            episode_ticks=int(settings.world_episode_s * settings.world_control_hz),
            deadline_s=settings.world_deadline_s,
            autostart=settings.world_autostart,
            beat=heartbeat.beat,
            silent_s=settings.world_silent_s,
        ).start()
        log.info("world up: %s clock, seed %d", settings.world_clock, settings.world_seed)
        service.run(stop, settings.world_control_hz)
        heartbeat.clear()
    log.info("stopped")


if __name__ == "__main__":
    main()
