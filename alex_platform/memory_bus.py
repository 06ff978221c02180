"""An in-process bus for unit tests: same semantics as `ZenohBus`, synchronous delivery.

Key expressions support Zenoh's `*` (one chunk) and `**` (any chunks). A `MemoryBus`
and its `attach()`ed siblings share one hub, as clients of one router would.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from functools import lru_cache
from typing import Any

from alex_platform.bus import (
    Bus,
    Handle,
    LivelinessCallback,
    Message,
    MessageCallback,
    QueryHandler,
    QueryRejected,
    answered_or_rejected,
)


@lru_cache(maxsize=512)
def _regex(key_expr: str) -> re.Pattern[str]:
    parts = []
    for chunk in key_expr.split("/"):
        parts.append({"**": "(?:[^/]+(?:/[^/]+)*)?", "*": "[^/]+"}.get(chunk, re.escape(chunk)))
    body = "/".join(parts).replace("/(?:[^/]+(?:/[^/]+)*)?", "(?:/[^/]+)*")
    return re.compile(f"^{body}$")


def intersects(key_expr: str, key: str) -> bool:
    return _regex(key_expr).match(key) is not None


class _Hub:
    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.subscribers: list[tuple[str, MessageCallback, Bus]] = []
        self.liveliness: list[tuple[str, LivelinessCallback, Bus]] = []
        self.queryables: list[tuple[str, QueryHandler, Bus]] = []
        self.tokens: dict[str, int] = {}


class _MemoryHandle(Handle):
    def __init__(self, on_close: Callable[[], None]) -> None:
        self._on_close = on_close
        self._closed = False

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._on_close()


class MemoryBus(Bus):
    def __init__(self, hub: _Hub | None = None) -> None:
        super().__init__()
        self.hub = hub or _Hub()
        self._handles: list[Handle] = []
        self.sent: list[Message] = []

    def attach(self) -> MemoryBus:
        """Another client on the same hub."""
        return MemoryBus(self.hub)

    def _register(self, table: list[Any], entry: tuple[Any, ...]) -> Handle:
        with self.hub.lock:
            table.append(entry)
        handle = _MemoryHandle(lambda: self._remove(table, entry))
        self._handles.append(handle)
        return handle

    def _remove(self, table: list[Any], entry: tuple[Any, ...]) -> None:
        with self.hub.lock:
            if entry in table:
                table.remove(entry)

    def put(self, key: str, payload: bytes, encoding: str = "") -> None:
        message = Message(key, bytes(payload), encoding)
        self.sent.append(message)
        with self.hub.lock:
            targets = [(cb, bus) for expr, cb, bus in self.hub.subscribers if intersects(expr, key)]
        for callback, bus in targets:
            bus._guard(callback, message)

    def subscribe(self, key_expr: str, callback: MessageCallback) -> Handle:
        return self._register(self.hub.subscribers, (key_expr, callback, self))

    def declare_token(self, key: str) -> Handle:
        self._token_change(key, +1)
        return self._track(_MemoryHandle(lambda: self._token_change(key, -1)))

    def _track(self, handle: Handle) -> Handle:
        self._handles.append(handle)
        return handle

    def _token_change(self, key: str, delta: int) -> None:
        with self.hub.lock:
            count = self.hub.tokens.get(key, 0) + delta
            if count > 0:
                self.hub.tokens[key] = count
            else:
                self.hub.tokens.pop(key, None)
            changed = (delta > 0 and count == 1) or (delta < 0 and count <= 0)
            targets = [(cb, bus) for expr, cb, bus in self.hub.liveliness if intersects(expr, key)]
        if changed:
            for callback, bus in targets:
                bus._guard(callback, key, delta > 0)

    def subscribe_liveliness(
        self, key_expr: str, callback: LivelinessCallback, history: bool = True
    ) -> Handle:
        handle = self._register(self.hub.liveliness, (key_expr, callback, self))
        if history:
            for alive_key in self.alive(key_expr):
                self._guard(callback, alive_key, True)
        return handle

    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        with self.hub.lock:
            return sorted(k for k in self.hub.tokens if intersects(key_expr, k))

    def declare_queryable(self, key_expr: str, handler: QueryHandler) -> Handle:
        return self._register(self.hub.queryables, (key_expr, handler, self))

    def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[Message]:
        key_expr = selector.split("?", 1)[0]
        with self.hub.lock:
            targets = [
                (e, h, b)
                for e, h, b in self.hub.queryables
                if intersects(key_expr, e) or intersects(e, key_expr)
            ]
        replies, errors = [], []
        for expr, handler, bus in targets:
            reply_key = key_expr if "*" not in key_expr else expr
            try:
                answer = bus._answer(handler, reply_key, payload)
            except QueryRejected as err:
                errors.append(str(err))
                continue
            if isinstance(answer, bytes):
                replies.append(Message(reply_key, answer))
        return answered_or_rejected(replies, errors)

    def close(self) -> None:
        for handle in reversed(self._handles):
            handle.close()
        self._handles.clear()
