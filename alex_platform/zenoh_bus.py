"""The real bus: one Zenoh session (a client of the router, by default)."""

from __future__ import annotations

import logging
import threading
from typing import Any

import zenoh

from alex_platform.bus import (
    REJECTED_SCHEMA,
    Bus,
    BusUnreachable,
    Handle,
    LivelinessCallback,
    Message,
    MessageCallback,
    QueryHandler,
    QueryRejected,
    answered_or_rejected,
)
from alex_platform.settings import BusSettings, zenoh_config

log = logging.getLogger(__name__)
MAX_PUBLISHERS = 256  # keys a bus keeps a publisher for; puts on any further key go direct
_REJECTED = zenoh.Encoding.TEXT_PLAIN.with_schema(REJECTED_SCHEMA)  # our error replies


class _ZenohHandle(Handle):
    def __init__(self, entity: Any) -> None:
        self._entity = entity
        self._lock = threading.Lock()

    def close(self) -> None:
        with self._lock:
            entity, self._entity = self._entity, None
        if entity is not None:
            try:
                entity.undeclare()
            except zenoh.ZError:
                log.debug("undeclare after session close", exc_info=True)


class ZenohBus(Bus):
    """Use as a context manager, or call `close()`: a process with declared callbacks
    does not exit until they are undeclared (platform notes). Raises `BusUnreachable`
    when no router takes the session within `connect_timeout_ms`."""

    def __init__(self, settings: BusSettings | None = None, config: zenoh.Config | None = None):
        super().__init__()
        self.settings = s = settings or BusSettings()
        config = config or zenoh_config(s)  # a bad config file fails here, as itself
        try:
            self.session = zenoh.open(config)
        except zenoh.ZError as err:
            login = s.login()
            who = f" as user {login[0]!r}" if login else " without credentials"
            if not login and s.zenoh_user and not s.insecure:  # a device never paired
                who += f" (no password for {s.zenoh_user!r} in ALEX_ZENOH_LOGINS: not paired?)"
            tls = (
                ", and is its certificate signed by the root_ca_certificate of ALEX_ZENOH_CONFIG"
                if any(e.startswith("tls/") for e in s.endpoints)
                else ""
            )
            raise BusUnreachable(
                f"no router at {s.zenoh_connect} took the session{who} within "
                f"{s.connect_timeout_ms} ms: is it running, does it accept these "
                f"credentials (ALEX_ZENOH_USER, ALEX_ZENOH_PASSWORD){tls}? ({err})"
            ) from None
        self._handles: list[_ZenohHandle] = []
        self._closed = False
        # one declared publisher per (key, encoding), made on its first put: a put through
        # it skips parsing the key and the encoding and resolving the route each time
        self._publishers: dict[tuple[str, str], Any] = {}
        self._publishers_lock = threading.Lock()

    def _track(self, entity: Any) -> Handle:
        handle = _ZenohHandle(entity)
        self._handles.append(handle)
        return handle

    def put(self, key: str, payload: bytes, encoding: str = "") -> None:
        publisher = self._publishers.get((key, encoding)) or self._publisher(key, encoding)
        if publisher is not None:
            publisher.put(payload)
        elif encoding:
            self.session.put(key, payload, encoding=zenoh.Encoding(encoding))
        else:
            self.session.put(key, payload)

    def _publisher(self, key: str, encoding: str) -> Any:
        """The publisher of (key, encoding), declared now; None once the bus is closed or
        holds `MAX_PUBLISHERS` (a put then goes through the session, as it would anyway)."""
        with self._publishers_lock:
            publisher = self._publishers.get((key, encoding))
            if publisher is not None or self._closed or len(self._publishers) >= MAX_PUBLISHERS:
                return publisher
            publisher = self.session.declare_publisher(
                key, encoding=zenoh.Encoding(encoding) if encoding else None
            )
            self._publishers[(key, encoding)] = publisher
            return publisher

    def subscribe(self, key_expr: str, callback: MessageCallback) -> Handle:
        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                message = Message(
                    str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding)
                )
                self._guard(callback, message)

        return self._track(self.session.declare_subscriber(key_expr, on_sample))

    def declare_token(self, key: str) -> Handle:
        return self._track(self.session.liveliness().declare_token(key))

    def subscribe_liveliness(
        self, key_expr: str, callback: LivelinessCallback, history: bool = True
    ) -> Handle:
        def on_sample(sample: zenoh.Sample) -> None:
            self._guard(callback, str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        subscriber = self.session.liveliness().declare_subscriber(
            key_expr, on_sample, history=history
        )
        return self._track(subscriber)

    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        keys = []
        for reply in self.session.liveliness().get(key_expr, timeout=timeout):
            if reply.ok is not None:
                keys.append(str(reply.ok.key_expr))
        return sorted(set(keys))

    def declare_queryable(self, key_expr: str, handler: QueryHandler) -> Handle:
        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else None
            try:
                answer = self._answer(handler, key_expr, payload)
            except QueryRejected as err:
                query.reply_err(str(err), encoding=_REJECTED)
                return
            if isinstance(answer, bytes):
                query.reply(key_expr, answer, encoding=zenoh.Encoding.APPLICATION_JSON)

        return self._track(self.session.declare_queryable(key_expr, on_query))

    def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[Message]:
        replies = self.session.get(selector, payload=payload, timeout=timeout)
        out, errors = [], []
        for reply in replies:
            if reply.ok is not None:
                sample = reply.ok
                out.append(
                    Message(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))
                )
            elif reply.err is not None and str(reply.err.encoding) == str(_REJECTED):
                errors.append(reply.err.payload.to_bytes().decode("utf-8", "replace"))
        return answered_or_rejected(out, errors)

    def connected(self) -> bool:
        """The session is up while it has a router (every service is a client of one;
        Zenoh reconnects on its own, so this turns True again once the router is back)."""
        return not self._closed and bool(self.session.info.routers_zid())

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        with self._publishers_lock:
            publishers, self._publishers = list(self._publishers.values()), {}
        for publisher in publishers:
            _ZenohHandle(publisher).close()
        for handle in reversed(self._handles):
            handle.close()
        self._handles.clear()
        self.session.close()  # type: ignore[no-untyped-call]
