"""`alex watch` / `alex demo`: show devices joining and leaving, and their sample rates
(one sample per sensor device and tick, carrying all its signals), and the windowed
rates `alex hz` reports too (`Rates`)."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from alex_platform.bus import Bus, Handle, Message
from alex_platform.discovery import describe
from alex_platform.settings import BusSettings
from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.keyspace import decode
from schemas.signals import DeviceSample


@dataclass
class Rates:
    """Arrival times per device and per signal, over a sliding window."""

    window_s: float
    clock: Callable[[], float] = time.monotonic
    devices: dict[str, deque[float]] = field(default_factory=dict)
    signals: dict[str, dict[str, deque[float]]] = field(default_factory=dict)
    gone: set[str] = field(default_factory=set)
    first: dict[str, float] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def sample(self, device: str, names: list[str]) -> None:
        now = self.clock()
        with self.lock:
            self.first.setdefault(device, now)
            self.devices.setdefault(device, deque()).append(now)
            per_signal = self.signals.setdefault(device, {})
            for signal in names:
                per_signal.setdefault(signal, deque()).append(now)
            self.gone.discard(device)

    def liveliness(self, device: str, alive: bool) -> None:
        with self.lock:
            if alive:
                self.gone.discard(device)
            else:
                self.gone.add(device)
                self.devices.pop(device, None)  # its old rate is no rate of now
                self.signals.pop(device, None)
                self.first.pop(device, None)

    def per_device(self) -> dict[str, float | None]:
        """Each device's rate now (samples a second over the window), None once gone."""
        now = self.clock()
        with self.lock:
            out: dict[str, float | None] = {d: None for d in self.gone}
            for device, times in self.devices.items():
                out[device] = self._rate(times, self.first[device], now)
            return dict(sorted(out.items()))

    def forget_gone(self) -> None:
        """Departed devices said once: not listed again until they come back."""
        with self.lock:
            self.gone.clear()

    def _rate(self, times: deque[float], since: float, now: float) -> float:
        while times and times[0] < now - self.window_s:
            times.popleft()
        span = min(self.window_s, now - since)
        return len(times) / span if span > 0 else 0.0

    def report(self, wanted: list[str] | None = None) -> list[str]:
        now = self.clock()
        with self.lock:
            names = sorted(set(self.devices) | self.gone | set(wanted or ()))
            if wanted:
                names = [n for n in names if n in wanted]
            rows = []
            for device in names:
                if device in self.gone:
                    rows.append(f"{device:<24} gone")
                    continue
                if device not in self.devices:
                    rows.append(f"{device:<24} no samples")
                    continue
                since = self.first[device]
                rows.append(f"{device:<24} {self._rate(self.devices[device], since, now):7.1f} Hz")
                for signal, times in sorted(self.signals.get(device, {}).items()):
                    ident = f"{device}/{signal}"
                    rows.append(f"  {ident:<22} {self._rate(times, since, now):7.1f} Hz")
            return rows


def follow_rates(
    bus: Bus, prefix: str, rates: Rates, devices: Sequence[str] = (), history: bool = False
) -> list[Handle]:
    """Feed `rates` with the samples of `devices` (all when empty) and their departures."""

    def on_sample(message: Message) -> None:
        try:
            sample = decode(message.key, message.payload, prefix)
        except MessageError:
            return
        if isinstance(sample, DeviceSample):
            rates.sample(sample.device, list(sample.values))

    def on_device(key: str, alive: bool) -> None:
        device = key.rsplit("/", 1)[1]
        if alive or not devices or device in devices:
            rates.liveliness(device, alive)

    keys = [f"{prefix}/signal/{d}" for d in devices] or [f"{prefix}/signal/*"]
    handles = [bus.subscribe(k, on_sample) for k in keys]
    handles.append(bus.subscribe_liveliness(f"{prefix}/device/*", on_device, history=history))
    return handles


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


def watch_bus(
    bus: Bus,
    prefix: str,
    stop: threading.Event,
    print_every_s: float = 5.0,
    clock: Callable[[], float] = time.monotonic,
) -> None:
    """Print devices as they come and go, and every `print_every_s` each one's sample
    rate over that window (a device gone since is said to be, not given its old rate)."""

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

    rates = Rates(print_every_s, clock)
    handles = follow_rates(bus, prefix, rates)
    handles.append(bus.subscribe_liveliness(f"{prefix}/device/*", on_device, history=True))
    last = clock()
    try:
        while not stop.wait(0.2):
            if clock() - last >= print_every_s:
                last = clock()
                shown = ", ".join(
                    f"{d} gone" if rate is None else f"{d} {rate:.1f}/s"
                    for d, rate in rates.per_device().items()
                )
                rates.forget_gone()
                print(f"  device samples: {shown or 'none'}", flush=True)
    finally:
        for handle in handles:
            handle.close()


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
