"""`alex watch` / `alex demo`: show devices joining and leaving, and their sample rates
(one sample per sensor device and tick, carrying all its signals)."""

from __future__ import annotations

import threading
import time
from collections import Counter as Tally
from pathlib import Path

from alex_platform.bus import Bus, Message
from alex_platform.discovery import describe
from alex_platform.settings import BusSettings
from schemas.devices import DeviceDescription


def _summary(description: DeviceDescription | None) -> str:
    if description is None:
        return "(no description)"
    if description.kind == "sensor":
        names = ", ".join(s.name for s in description.signals)
        return f"sensor: {names}"
    return (
        f"effector: {description.action_min}..{description.action_max}, "
        f"safe {description.safe_default}"
    )


def watch_bus(bus: Bus, prefix: str, stop: threading.Event, print_every_s: float = 5.0) -> None:
    tally: Tally[str] = Tally()
    lock = threading.Lock()

    def on_device(key: str, alive: bool) -> None:
        device = key.rsplit("/", 1)[1]
        if alive:
            threading.Thread(
                target=lambda: print(
                    f"+ device {device:<12} {_summary(describe(bus, prefix, device))}", flush=True
                ),
                daemon=True,
            ).start()
        else:
            print(f"- device {device:<12} left", flush=True)

    def on_sample(message: Message) -> None:
        with lock:
            tally[message.key.rsplit("/", 1)[-1]] += 1

    bus.subscribe_liveliness(f"{prefix}/device/*", on_device, history=True)
    bus.subscribe(f"{prefix}/signal/*", on_sample)
    last = time.monotonic()
    while not stop.wait(0.2):
        if time.monotonic() - last >= print_every_s:
            with lock:
                rates = (
                    ", ".join(
                        f"{d} {n / (time.monotonic() - last):.0f}/s"
                        for d, n in sorted(tally.items())
                    )
                    or "none"
                )
                tally.clear()
            last = time.monotonic()
            print(f"  device samples: {rates}", flush=True)


def watch(duration_s: float | None = None) -> int:
    from alex_platform.lifecycle import stop_event
    from alex_platform.zenoh_bus import ZenohBus

    settings = BusSettings()
    stop = stop_event()
    if duration_s is not None:
        _timer(duration_s, stop)
    with ZenohBus(settings) as bus:
        watch_bus(bus, settings.prefix, stop)
    return 0


def demo(compose_path: Path, duration_s: float = 20.0) -> int:
    """Start the default services, then hot-plug the camera a few seconds later, while
    printing what appears on the bus."""
    from alex_platform.lifecycle import stop_event
    from alex_platform.zenoh_bus import ZenohBus
    from services.launcher.processes import Launcher

    launcher = Launcher(compose_path)
    stop = stop_event()
    _timer(duration_s, stop)
    try:
        launcher.up(stop=stop)
        with ZenohBus(BusSettings()) as bus:
            watcher = threading.Thread(
                target=watch_bus, args=(bus, BusSettings().prefix, stop), daemon=True
            )
            watcher.start()
            if not stop.wait(min(5.0, duration_s / 3)):
                print("hot-plugging the camera (alex up camera) ...", flush=True)
                launcher.up(["camera"], stop=stop)
            stop.wait()
            watcher.join(timeout=2.0)
    finally:
        launcher.stop()
    return 0


def _timer(seconds: float, stop: threading.Event) -> None:
    """Set `stop` after `seconds`, without keeping the process alive after Ctrl-C."""
    timer = threading.Timer(seconds, stop.set)
    timer.daemon = True
    timer.start()
