"""Typed publish and subscribe on top of a `Bus`, with rejection counting.

A malformed payload is rejected with a `MessageError`, counted, and logged (the first
few, then every hundredth, so a flood cannot fill the log); the callback never sees it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from alex_platform.bus import Bus, Handle, Message, QueryRejected
from schemas.base import MessageError, WireModel
from schemas.keyspace import DEFAULT_PREFIX, decode, encode
from schemas.world import FUTURE_TICKS


def encoding_of(message: WireModel) -> str:
    return f"application/json;{message.encoding_schema()}"


def publish(bus: Bus, key: str, message: WireModel) -> None:
    bus.put(key, encode(message), encoding_of(message))


class Counter:
    """A thread-safe integer (callbacks arrive on several Zenoh threads)."""

    def __init__(self) -> None:
        self._value = 0
        self._lock = threading.Lock()

    def add(self, n: int = 1) -> int:
        with self._lock:
            self._value += n
            return self._value

    @property
    def value(self) -> int:
        return self._value


class Rejections:
    """Counts and logs rejected payloads, rate-limited."""

    def __init__(self, logger: logging.Logger, first: int = 5, every: int = 100) -> None:
        self.count = Counter()
        self._log, self._first, self._every = logger, first, every

    def reject(self, key: str, error: Exception) -> None:
        n = self.count.add()
        if n <= self._first or n % self._every == 0:
            self._log.warning("rejected message #%d on %s: %s", n, key, error)

    def from_the_future(self, key: str, tick: int | None, world_tick: int | None) -> bool:
        """Reject (count, log) a message whose `tick` is more than `FUTURE_TICKS` ahead of
        the world's: taken, it would outrank every later real one. True when rejected;
        with no tick, or no world tick known yet, nothing is."""
        if tick is None or world_tick is None or tick <= world_tick + FUTURE_TICKS:
            return False
        self.reject(key, MessageError(f"tick {tick} is ahead of the world's {world_tick}"))
        return True


def subscribe_typed(
    bus: Bus,
    key_expr: str,
    on_message: Callable[[str, WireModel], None],
    rejections: Rejections,
    received: Counter | None = None,
    prefix: str = DEFAULT_PREFIX,
) -> Handle:
    """Subscribe and deliver only payloads that decode against their key's model."""

    def on_raw(message: Message) -> None:
        if received is not None:
            received.add()
        try:
            model = decode(message.key, message.payload, prefix)
        except MessageError as err:
            rejections.reject(message.key, err)
            return
        on_message(message.key, model)

    return bus.subscribe(key_expr, on_raw)


def decode_request(
    key: str,
    payload: bytes,
    model: type[WireModel],
    rejections: Rejections,
    prefix: str = DEFAULT_PREFIX,
) -> WireModel:
    """A queryable's request, decoded; a malformed one is counted, logged and answered
    with an error reply (`QueryRejected`), and the service goes on."""
    try:
        return decode(key, payload, prefix, model=model)
    except MessageError as err:
        rejections.reject(key, err)
        raise QueryRejected(str(err)) from err


def query_typed(
    bus: Bus,
    selector: str,
    payload: WireModel | None = None,
    timeout: float = 2.0,
    prefix: str = DEFAULT_PREFIX,
    rejections: Rejections | None = None,
) -> list[WireModel]:
    """Query and decode every reply. A malformed reply raises `MessageError`; with
    `rejections`, it is counted and logged there and left out instead (one bad replier
    among several costs only its own reply)."""
    raw = bus.get(selector, encode(payload) if payload is not None else None, timeout)
    if rejections is None:
        return [decode(m.key, m.payload, prefix) for m in raw]
    out = []
    for m in raw:
        try:
            out.append(decode(m.key, m.payload, prefix))
        except MessageError as err:
            rejections.reject(m.key, err)
    return out
