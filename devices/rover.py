"""The rover's devices: distance sensor, wheel encoders, the two wheels and the door motor."""

from __future__ import annotations

from devices.base import Effector, Sensor, register
from schemas.devices import SignalSpec
from schemas.world import RoverReadings


def _clamp(value: float, lo: float, hi: float) -> float:
    return float(min(max(value, lo), hi))


@register
class DistanceSensor(Sensor):
    id = "distance"
    signals = (SignalSpec(name="range", min=0.0, max=2.0, unit="m"),)
    source = "rover"
    summary = "forward distance ray, 0..2 m (2 = nothing in range)"

    def read(self, raw: RoverReadings) -> dict[str, float]:
        return {"range": _clamp(raw.distance, 0.0, 2.0)}


@register
class WheelEncoders(Sensor):
    id = "encoders"
    signals = (
        SignalSpec(name="left", min=-100.0, max=100.0),
        SignalSpec(name="right", min=-100.0, max=100.0),
    )
    source = "rover"
    summary = "current speed of each wheel, in the command scale -100..100"

    def read(self, raw: RoverReadings) -> dict[str, float]:
        return {
            "left": _clamp(raw.wheel_left, -100.0, 100.0),
            "right": _clamp(raw.wheel_right, -100.0, 100.0),
        }


class Wheel(Effector):
    action_min, action_max, safe_default = -100.0, 100.0, 0.0


@register
class LeftWheel(Wheel):
    id = "left-wheel"
    summary = "left wheel motor, speed -100..100, stops on stale commands"


@register
class RightWheel(Wheel):
    id = "right-wheel"
    summary = "right wheel motor, speed -100..100, stops on stale commands"


@register
class DoorMotor(Effector):
    id = "door"
    action_min, action_max, safe_default = 0.0, 1.0, 0.0
    summary = "door motor: 0 = closed .. 1 = open; closes on stale commands"
