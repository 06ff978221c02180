"""`python -m services.learner`: one ALEX instance for one effector, on the bus.

Settings (`ALEX_*`): `LEARNER_EFFECTOR` (required), `LEARNER_STORE` (SQLite path; the
learner carries on from it after a restart), `LEARNER` (a named config of
`alex_agent.presets`: separating, consistent, memory or spec), `LEARNER_CONFIG` (a JSON object of
`AlexConfig` fields set on top of it). With neither set, a new store gets the default
preset (separating) and an existing one carries on with the config it was written with;
with either set, a store written with another config is refused before the service
touches the bus. `WORLD_CLOCK` realtime|lockstep,
`LEARNER_DEADLINE_S`, `LEARNER_SILENT_S` (real time: a sensor silent this long counts as
gone until it speaks again). The action range comes from the effector's `describe`.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

from pydantic_settings import SettingsConfigDict

from alex_agent.presets import DEFAULT_LEARNER, LEARNERS, preset_name
from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings


class LearnerSettings(BusSettings):
    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")
    learner_effector: str
    learner_store: str | None = None
    world_clock: Literal["realtime", "lockstep"] = "realtime"
    learner_deadline_s: float = 0.5  # lock-step: wait this long for a late sensor
    learner_tutor_deadline_s: float = 1.5  # ... and this long for a present tutor
    learner_rate_hz: float = 20.0
    learner_silent_s: float = 1.0  # real time: a sensor silent this long counts as gone
    learner: str = ""  # a name of alex_agent.presets.LEARNERS; empty: see choose_config
    learner_config: str = ""  # JSON object of AlexConfig fields set on top of it


def learner_config(text: str, preset: str = DEFAULT_LEARNER):
    """The AlexConfig of the `LEARNER` and `LEARNER_CONFIG` settings: the named preset's
    fields, with those of the JSON object `text` (may be empty) on top. Raises ValueError
    with the setting's name on an unknown preset, bad JSON or a bad field."""
    import json

    from alex_agent.config import AlexConfig

    if preset not in LEARNERS:
        raise ValueError(f"ALEX_LEARNER must be one of {', '.join(LEARNERS)}, got {preset!r}")
    try:
        fields = json.loads(text) if text.strip() else {}
        if not isinstance(fields, dict):
            raise ValueError("not a JSON object")
        return AlexConfig.from_dict({**LEARNERS[preset].to_dict(), **fields})
    except ValueError as e:
        raise ValueError(f"ALEX_LEARNER_CONFIG is not a valid AlexConfig: {e}") from None


def choose_config(settings: LearnerSettings):
    """The config to open the learner with, or None to carry on with the store's own.
    Raises ValueError, naming both, when the settings ask for another config than the
    store's, and on bad settings."""
    from alex_agent.store import stored_config

    explicit = bool(settings.learner.strip() or settings.learner_config.strip())
    stored = stored_config(settings.learner_store) if settings.learner_store else None
    if not explicit:
        return None if stored is not None else learner_config("")
    config = learner_config(settings.learner_config, settings.learner.strip() or DEFAULT_LEARNER)
    if stored is not None and stored != config:
        raise ValueError(
            f"store {settings.learner_store} holds a learner of config "
            f"'{preset_name(stored)}', but ALEX_LEARNER / ALEX_LEARNER_CONFIG ask for "
            f"'{preset_name(config)}': set them to match it, or unset both to carry on "
            "with the store's, or remove the store to start a new learner"
        )
    return config


def effector_range(
    bus, prefix: str, effector: str, timeout_s: float = 60.0, stop=None
) -> tuple[float, float]:
    """Ask the effector device for its action range, waiting for it to appear."""
    from alex_platform.discovery import describe

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not (stop and stop.is_set()):
        description = describe(bus, prefix, effector, timeout=1.0)
        if description is not None and description.kind == "effector":
            return description.action_min, description.action_max
        time.sleep(0.2)
    raise TimeoutError(f"effector {effector} did not describe itself in {timeout_s} s")


def resumes(effector: str, alex, store: str | None) -> str:
    """The start-up line that says what the learner carries on from."""
    if not store:
        return f"{effector}: no store, learning in memory only"
    if alex.n_agents == 0:
        return f"{effector}: starts with no agents (store {store})"
    agents, demos = alex.n_agents, alex.counters.demonstrations
    return (
        f"{effector}: resumes {agents} agent{'s' * (agents != 1)} and {demos} "
        f"demonstration{'s' * (demos != 1)} from {store} (alex forget {effector} starts afresh)"
    )


def main() -> None:
    settings = LearnerSettings()
    log = setup_logging(f"alex.{settings.learner_effector}")
    config = choose_config(settings)  # fail before touching the bus
    stop = stop_event()
    from alex_agent.learner import Alex
    from alex_platform.zenoh_bus import ZenohBus
    from services.learner.service import LearnerService

    with ZenohBus(settings) as bus:
        try:
            lo, hi = effector_range(bus, settings.prefix, settings.learner_effector, stop=stop)
        except TimeoutError:
            if stop.is_set():
                return  # asked to stop while waiting for the effector: not an error
            raise
        store = settings.learner_store
        if store:
            Path(store).parent.mkdir(parents=True, exist_ok=True)
        alex = Alex(action_range=(lo, hi), config=config, store=store)
        log.info(
            "learning %s in [%s, %s] as '%s'",
            settings.learner_effector,
            lo,
            hi,
            preset_name(alex.config),
        )
        log.info("%s", resumes(settings.learner_effector, alex, store))
        service = None
        heartbeat = for_service(f"alex-{settings.learner_effector}", bus.connected)
        try:
            service = LearnerService(
                alex,
                bus,
                settings.learner_effector,
                settings.prefix,
                settings.world_clock,
                settings.learner_deadline_s,
                settings.learner_rate_hz,
                tutor_deadline_s=settings.learner_tutor_deadline_s,
                silent_s=settings.learner_silent_s,
                beat=heartbeat.beat,
            ).start()
            service.run(stop)
            heartbeat.clear()
        finally:
            try:
                bus.close()  # no new callbacks: then the store
            finally:
                if service is None:
                    alex.close()
                else:
                    service.close_store()
    log.info("stopped")


if __name__ == "__main__":
    main()
