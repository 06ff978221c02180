"""What a device is: a tiny class with no Zenoh in it. The runtime owns the loop.

A `Sensor` turns one raw reading into named signal values. An `Effector` applies an
action and returns what it really applied (clamped to its range), like lerobot's
`send_action`. Both describe themselves with a `DeviceDescription`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import ClassVar

from schemas.devices import DeviceDescription, SignalSpec


class Sensor(ABC):
    """`source` names the raw stream it reads (`alex/world/raw/<source>`); `None`
    means self-timed: the runtime calls `read(None)` at `rate_hz`."""

    id: ClassVar[str]
    signals: ClassVar[tuple[SignalSpec, ...]]
    source: ClassVar[str | None] = None
    rate_hz: ClassVar[float] = 10.0
    summary: ClassVar[str] = ""

    def describe(self) -> DeviceDescription:
        return DeviceDescription(
            id=self.id, kind="sensor", signals=self.signals, summary=self.summary
        )

    @abstractmethod
    def read(self, raw: object) -> Mapping[str, float]:
        """Signal values by name, one per declared signal, finite."""


class Effector(ABC):
    id: ClassVar[str]
    action_min: ClassVar[float]
    action_max: ClassVar[float]
    safe_default: ClassVar[float]
    summary: ClassVar[str] = ""

    def describe(self) -> DeviceDescription:
        return DeviceDescription(
            id=self.id,
            kind="effector",
            action_min=self.action_min,
            action_max=self.action_max,
            safe_default=self.safe_default,
            summary=self.summary,
        )

    def apply(self, value: float) -> float:
        """Clamp to the range and return what is applied (non-finite: the safe default)."""
        if not math.isfinite(value):
            return self.safe_default
        return min(max(float(value), self.action_min), self.action_max)


Device = Sensor | Effector


class Registry:
    """Devices registered by id (Gymnasium's `register` idea, not an if/elif chain)."""

    def __init__(self) -> None:
        self._factories: dict[str, type[Sensor] | type[Effector]] = {}

    def register(self, cls: type[Sensor] | type[Effector]):
        if cls.id in self._factories:
            raise ValueError(f"device {cls.id!r} registered twice")
        self._factories[cls.id] = cls
        return cls

    def create(self, device_id: str) -> Device:
        try:
            return self._factories[device_id]()
        except KeyError:
            known = ", ".join(sorted(self._factories))
            raise KeyError(f"no device {device_id!r}; known: {known}") from None

    def ids(self) -> list[str]:
        return sorted(self._factories)


REGISTRY = Registry()
register = REGISTRY.register
