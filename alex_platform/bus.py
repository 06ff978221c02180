"""The bus interface every service is written against.

Two implementations: `ZenohBus` (the real one) and `MemoryBus` (unit tests). Services
receive a bus; they never build one, so tests pass in whichever they need.

Callbacks run on the bus's own threads. An exception raised in a callback is caught,
counted in `Bus.callback_errors` and logged: it never kills the bus (Zenoh would
print and swallow it silently).
"""

from __future__ import annotations

import logging
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Message:
    key: str
    payload: bytes
    encoding: str = ""


class Handle(ABC):
    """A declared subscriber, token or queryable; `close()` undeclares it."""

    @abstractmethod
    def close(self) -> None: ...

    def connected(self) -> bool:
        """Whether the session reaches the key space now (a heartbeat beats only then)."""
        return True


MessageCallback = Callable[[Message], None]
LivelinessCallback = Callable[[str, bool], None]
"""Called with (key, alive): alive is False when the token was undeclared or lost."""
QueryHandler = Callable[[str, bytes | None], bytes]
"""Called with (key, query payload); returns the reply payload (JSON bytes), or raises
`QueryRejected` to answer with an error."""


class QueryRejected(Exception):
    """A query handler refuses the request; the asker's `get` raises it with the reason
    (when no other queryable answered) instead of finding no reply. Only these error
    replies raise (Zenoh ends a query that times out with an error reply of its own:
    `get` returns no replies for that, as before)."""


class BusUnreachable(ConnectionError):
    """No router took the session: none listens there, or it refused the credentials.
    Here, beside the bus interface, so that catching it does not import Zenoh."""


REJECTED_SCHEMA = "alex-rejected"  # the encoding schema that marks our error replies


def answered_or_rejected(replies: list[Message], rejections: list[str]) -> list[Message]:
    """What `get` returns: the replies, or, when only refusals came, `QueryRejected`."""
    if rejections and not replies:
        raise QueryRejected("; ".join(rejections))
    return replies


class Bus(ABC):
    """Publish/subscribe, liveliness and queries on one key space."""

    def __init__(self) -> None:
        self.callback_errors = 0
        self._errors_lock = threading.Lock()

    @abstractmethod
    def put(self, key: str, payload: bytes, encoding: str = "") -> None: ...

    @abstractmethod
    def subscribe(self, key_expr: str, callback: MessageCallback) -> Handle: ...

    @abstractmethod
    def declare_token(self, key: str) -> Handle: ...

    @abstractmethod
    def subscribe_liveliness(
        self, key_expr: str, callback: LivelinessCallback, history: bool = True
    ) -> Handle: ...

    @abstractmethod
    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        """Keys of the liveliness tokens alive now that match `key_expr`."""

    @abstractmethod
    def declare_queryable(self, key_expr: str, handler: QueryHandler) -> Handle: ...

    @abstractmethod
    def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[Message]: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _answer(self, handler: QueryHandler, key: str, payload: bytes | None) -> object:
        """A query handler's answer, guarded; its `QueryRejected` passes through (it is an
        answer, not a failure: the queryable replies with the error)."""
        try:
            return handler(key, payload)
        except QueryRejected:
            raise
        except Exception:  # noqa: BLE001 - a handler must never take the bus down
            self._failed(handler)
            return None

    def _guard(self, callback: Callable[..., object], *args: object) -> object:
        try:
            return callback(*args)
        except Exception:  # noqa: BLE001 - a callback must never take the bus down
            self._failed(callback)
            return None

    def _failed(self, callback: Callable[..., object]) -> None:
        with self._errors_lock:  # callbacks run on several Zenoh threads
            self.callback_errors += 1
        log.exception("callback %s failed", getattr(callback, "__name__", callback))
