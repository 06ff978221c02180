"""`python -m services.tutor`: the virtual tutor on the bus."""

from __future__ import annotations

from pydantic_settings import SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings
from schemas.run import TutorMode


class TutorSettings(BusSettings):
    """`ALEX_TUTOR_MODE` demonstrate|silent|corrective, `ALEX_TUTOR_TAKEOVER_AFTER`,
    `ALEX_TUTOR_TAKEOVER_TICKS`."""

    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")
    tutor_mode: TutorMode = "demonstrate"
    tutor_takeover_after: int = 5
    tutor_takeover_ticks: int = 20


def main() -> None:
    log = setup_logging("tutor")
    settings = TutorSettings()
    stop = stop_event()
    from alex_platform.zenoh_bus import ZenohBus
    from services.tutor.service import TutorService

    with ZenohBus(settings) as bus:
        TutorService(
            bus,
            settings.prefix,
            settings.tutor_mode,
            settings.tutor_takeover_after,
            settings.tutor_takeover_ticks,
        ).start()
        log.info("virtual tutor up, mode %s", settings.tutor_mode)
        # its work is in the bus's callbacks: the main thread beats while the session is up
        for_service("tutor", bus.connected).pulse(stop.wait)
    log.info("stopped")


if __name__ == "__main__":
    main()
