"""`python -m devices <device-id>`: run one registered device on the bus until SIGINT/SIGTERM."""

from __future__ import annotations

import argparse
import time

from pydantic_settings import SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, shutdown_deadline, stop_event
from alex_platform.settings import BusSettings
from devices.catalog import load_all
from devices.runtime import DeviceRunner


class DeviceSettings(BusSettings):
    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")
    device_stale_after_s: float = 1.0


def main(argv: list[str] | None = None) -> None:
    registry = load_all()
    parser = argparse.ArgumentParser(prog="python -m devices", description=__doc__)
    parser.add_argument("device", choices=registry.ids())
    args = parser.parse_args(argv)
    log = setup_logging(f"device.{args.device}")
    settings = DeviceSettings()
    stop = stop_event()
    from alex_platform.zenoh_bus import ZenohBus

    with ZenohBus(settings) as bus:
        heartbeat = for_service(args.device, bus.connected)
        runner = DeviceRunner(
            registry.create(args.device),
            bus,
            settings.prefix,
            settings.device_stale_after_s,
            beat=heartbeat.beat,
        ).start()
        stop.wait()
        started = time.monotonic()
        deadline = shutdown_deadline(1.5, log)  # a prompt stop, whatever Zenoh does
        runner.close()
        heartbeat.clear()
    deadline.cancel()
    log.info("stopped in %.2f s", time.monotonic() - started)


if __name__ == "__main__":
    main()
