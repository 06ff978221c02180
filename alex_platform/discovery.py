"""Asking a device what it is: the `describe` query every discovering service makes."""

from __future__ import annotations

from collections.abc import Callable

from alex_platform.bus import Bus
from alex_platform.messaging import Rejections
from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.keyspace import decode, key


def describe(
    bus: Bus,
    prefix: str,
    device: str,
    rejections: Rejections | None = None,
    timeout: float = 2.0,
    attempts: int = 3,
    still_wanted: Callable[[], bool] = lambda: True,
) -> DeviceDescription | None:
    """The device's description, or None if it did not answer `attempts` times (a
    garbage answer is counted in `rejections`). Asking again matters: a device missed
    at start-up, under load, would otherwise never join the lock-step barrier."""
    for attempt in range(attempts):
        if attempt and not still_wanted():
            return None
        selector = key("device/{device}/describe", prefix, device=device)
        for reply in bus.get(selector, timeout=timeout * (attempt + 1)):
            try:
                description = decode(reply.key, reply.payload, prefix)
            except MessageError as err:
                if rejections is not None:
                    rejections.reject(reply.key, err)
                continue
            if isinstance(description, DeviceDescription):
                return description
    return None
