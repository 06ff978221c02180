"""Where registered devices live; importing a module registers its devices."""

from __future__ import annotations

import importlib

from devices.base import REGISTRY, Registry, Sensor

DEVICE_MODULES = ("devices.demo", "devices.rover", "devices.camera")


def load_all() -> Registry:
    for name in DEVICE_MODULES:
        importlib.import_module(name)
    return REGISTRY


def self_timed(name: str, registry: Registry | None = None) -> Sensor:
    """A new instance of the registered device `name`, which must be a self-timed sensor
    (one that reads no world key, as `sine` does): only those plug into an in-process
    run. KeyError for a name not registered, ValueError for a device of another kind."""
    device = (registry or load_all()).create(name)
    if not isinstance(device, Sensor) or device.source is not None:
        raise ValueError(f"{name!r} is not a self-timed sensor; only those plug in")
    return device
