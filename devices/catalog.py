"""Where registered devices live; importing a module registers its devices."""

from __future__ import annotations

import importlib

from devices.base import REGISTRY, Registry

DEVICE_MODULES = ("devices.demo", "devices.rover", "devices.camera")


def load_all() -> Registry:
    for name in DEVICE_MODULES:
        importlib.import_module(name)
    return REGISTRY
