"""Asking a device what it is: the `describe` query every discovering service makes."""

from __future__ import annotations

from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.keyspace import decode, key
from services.common.bus import Bus
from services.common.messaging import Rejections


def describe(bus: Bus, prefix: str, device: str, rejections: Rejections | None = None,
             timeout: float = 2.0) -> DeviceDescription | None:
    """The device's description, or None if it did not answer (or answered garbage,
    which is counted in `rejections`)."""
    for reply in bus.get(key("device/{device}/describe", prefix, device=device), timeout=timeout):
        try:
            description = decode(reply.key, reply.payload, prefix)
        except MessageError as err:
            if rejections is not None:
                rejections.reject(reply.key, err)
            continue
        if isinstance(description, DeviceDescription):
            return description
    return None
