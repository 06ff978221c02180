"""What a device says about itself on its `describe` queryable."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from schemas.base import Finite, Identifier, Tick, WireModel


class SignalSpec(WireModel):
    """One signal a sensor publishes; the range is metadata for normalising only."""

    schema_name = "alex.signal_spec"
    name: Identifier
    min: Finite | None = None
    max: Finite | None = None
    unit: str = Field(default="", max_length=16)

    @model_validator(mode="after")
    def _ordered(self) -> SignalSpec:
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"signal {self.name}: min {self.min} must be below max {self.max}")
        return self


class DeviceDescription(WireModel):
    """A device's self-description: kind, signals (sensors), action range (effectors)."""

    schema_name = "alex.device"
    id: Identifier
    kind: Literal["sensor", "effector"]
    signals: tuple[SignalSpec, ...] = ()
    action_min: Finite | None = None
    action_max: Finite | None = None
    safe_default: Finite | None = None
    summary: str = Field(default="", max_length=200)

    @model_validator(mode="after")
    def _consistent(self) -> DeviceDescription:
        if self.kind == "sensor":
            if not self.signals:
                raise ValueError(f"sensor {self.id} declares no signal")
            names = [s.name for s in self.signals]
            if len(set(names)) != len(names):
                raise ValueError(f"sensor {self.id} declares a signal twice")
            if self.action_min is not None or self.safe_default is not None:
                raise ValueError(f"sensor {self.id} cannot have an action range")
            return self
        if self.signals:
            raise ValueError(f"effector {self.id} cannot declare signals")
        lo, hi, safe = self.action_min, self.action_max, self.safe_default
        if lo is None or hi is None or safe is None:
            raise ValueError(f"effector {self.id} needs action_min, action_max, safe_default")
        if not lo < hi or not lo <= safe <= hi:
            raise ValueError(f"effector {self.id}: need min < max and safe default inside")
        return self


class DeviceStats(WireModel):
    """Counters of a running device, answered on `alex/device/<id>/stats`."""

    schema_name = "alex.device_stats"
    id: Identifier
    received: Tick = 0
    rejected: Tick = 0
    published: Tick = 0
    applied: Tick = 0
    watchdog_trips: Tick = 0
    last_applied: Finite | None = None
    callback_errors: Tick = 0  # bus callbacks that raised (a bug: caught, counted, logged)
    # tutor commands applied while the attached learner was silent (frozen, cut off)
    takeovers: Tick = 0
