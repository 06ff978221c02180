"""Two small devices that need no world: they exercise the runtime on their own."""

from __future__ import annotations

import math
import time

from devices.base import Effector, Sensor, register
from schemas.devices import SignalSpec


@register
class SineSensor(Sensor):
    """A self-timed sensor: a 0.2 Hz sine and its phase, for demos and runtime tests."""

    id = "sine"
    signals = (
        SignalSpec(name="value", min=-1.0, max=1.0),
        SignalSpec(name="phase", min=0.0, max=1.0),
    )
    rate_hz = 10.0
    summary = "a 0.2 Hz sine wave, self-timed"

    def __init__(self) -> None:
        self._start = time.monotonic()

    def read(self, raw: object) -> dict[str, float]:
        """Self-timed on a bus (`raw` None: the wall clock since start); a run with a clock
        of its own passes its seconds since start (the in-process engine: its ticks)."""
        if isinstance(raw, int | float):
            elapsed = float(raw)
        else:
            elapsed = time.monotonic() - self._start
        phase = (elapsed * 0.2) % 1.0
        return {"value": math.sin(2 * math.pi * phase), "phase": phase}


@register
class LampEffector(Effector):
    """A dimmable lamp: brightness 0..1, off when commands go stale."""

    id = "lamp"
    action_min, action_max, safe_default = 0.0, 1.0, 0.0
    summary = "a dimmable lamp, brightness 0..1"
