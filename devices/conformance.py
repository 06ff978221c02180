"""A conformance check for devices (Gymnasium's `check_env` idea), run over the registry.

It checks what the runtime relies on: a valid description, sensors returning exactly
their declared signals as finite floats within any declared range, effectors
clamping to their range and mapping non-finite input to the safe default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from devices.base import Device, Effector, Sensor


class ConformanceError(AssertionError):
    pass


def check_device(device: Device, sample_raw: Mapping[str | None, object]) -> None:
    """Raise `ConformanceError` on the first broken promise. `sample_raw` gives one raw
    reading per source name (`None` for self-timed sensors)."""
    description = device.describe()
    if description.id != device.id:
        raise ConformanceError(f"{device.id}: describe() names {description.id}")
    if isinstance(device, Sensor):
        _check_sensor(device, sample_raw)
    elif isinstance(device, Effector):
        _check_effector(device)
    else:
        raise ConformanceError(f"{device!r} is neither a Sensor nor an Effector")


def _check_sensor(sensor: Sensor, sample_raw: Mapping[str | None, object]) -> None:
    if sensor.source not in sample_raw:
        raise ConformanceError(f"{sensor.id}: no sample raw reading for {sensor.source!r}")
    values = sensor.read(sample_raw[sensor.source])
    declared = {s.name: s for s in sensor.signals}
    if set(values) != set(declared):
        raise ConformanceError(
            f"{sensor.id}: read() gave {sorted(values)}, declared {sorted(declared)}"
        )
    for name, value in values.items():
        if not isinstance(value, float) or not math.isfinite(value):
            raise ConformanceError(f"{sensor.id}/{name}: {value!r} is not a finite float")
        spec = declared[name]
        if (spec.min is not None and value < spec.min) or (
            spec.max is not None and value > spec.max
        ):
            raise ConformanceError(f"{sensor.id}/{name}: {value} outside [{spec.min}, {spec.max}]")


def _check_effector(effector: Effector) -> None:
    lo, hi = effector.action_min, effector.action_max
    span = hi - lo
    cases = {
        lo - span: lo,
        hi + span: hi,
        (lo + hi) / 2: (lo + hi) / 2,
        math.nan: effector.safe_default,
        math.inf: effector.safe_default,
    }
    for given, expected in cases.items():
        applied = effector.apply(given)
        if not math.isclose(applied, expected, abs_tol=1e-9 * max(1.0, span)):
            raise ConformanceError(
                f"{effector.id}: apply({given}) gave {applied}, expected {expected}"
            )
