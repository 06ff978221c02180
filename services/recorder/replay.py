"""`alex replay`: publish a recording back onto a bus, so a dashboard or a learner sees
it as live.

Every recorded put is published on its key (under the bus's prefix: a recording made
under `alex` replays under `ALEX_PREFIX`), at its recorded pace divided by `speed`
(0: as fast as the bus takes it). The devices, learners and services alive in the
recording are alive again while the replay runs: each recorded liveliness join declares
the token and each leave undeclares it, and a device's recorded description answers its
`describe` queryable (from the start: the recorder asked after the device joined, a
learner asks as it joins), so a learner uses the replayed samples as it would a live
device's. After the last record the replay stays up to LINGER_S for a listener that
has not yet asked a replayed device's description (it asks when the token comes, and a
short replay at full speed can be over by then). A payload that fails its key's model
(or a frame that is not a frame) is never published: it is counted in `skipped` and the
replay goes on.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from alex_platform.bus import Bus, Handle
from alex_platform.memory_bus import intersects
from alex_platform.messaging import encoding_of
from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.frames import decode_frame
from schemas.keyspace import decode
from services.recorder.mcap_file import (
    FRAME,
    LIVELINESS,
    Contents,
    LivelinessChange,
    Record,
    read,
)

LINGER_S = 2.0  # the longest a finished replay waits for a description to be asked


@dataclass
class Replayed:
    contents: Contents
    published: int = 0
    skipped: int = 0  # failed its key's model: never published
    left_out: int = 0  # not under the keys asked for
    tokens: int = 0
    reasons: list[str] = field(default_factory=list)  # the first few skips, for the log

    def line(self) -> str:
        return (
            f"{self.published} messages published, {self.skipped} skipped (invalid), "
            f"{self.left_out} not under the keys, {self.tokens} liveliness tokens"
        )


def _moved(text: str, old: str, new: str) -> str:
    return new + text[len(old) :] if text == old or text.startswith(old + "/") else text


class Replayer:
    def __init__(self, bus: Bus, prefix: str, speed: float = 1.0, keys: str | None = None) -> None:
        self.bus, self.prefix, self.speed = bus, prefix, speed
        self.keys = keys
        self._tokens: dict[str, Handle] = {}
        self._descriptions: dict[str, bytes] = {}
        self._queryables: dict[str, Handle] = {}
        self._asked: set[str] = set()  # the descriptions a listener asked for
        self._lock = threading.Lock()

    def run(self, path: Path, stop: threading.Event) -> Replayed:
        """Publish `path`'s records until the end or `stop`; what was published."""
        result = Replayed(Contents(path))
        self._describe_all(path)
        began, first = time.monotonic(), None
        try:
            for record in read(path, result.contents):
                old = result.contents.prefix
                if first is None:
                    first = record.log_time
                if self.speed > 0:
                    due = began + (record.log_time - first) / 1e9 / self.speed
                    if stop.wait(max(0.0, due - time.monotonic())):
                        break
                elif stop.is_set():
                    break
                self._one(record, old, result)
            else:
                self._linger(stop)
        finally:
            for handle in [*self._tokens.values(), *self._queryables.values()]:
                handle.close()
        return result

    def _linger(self, stop: threading.Event) -> None:
        """Wait, at most LINGER_S, until the description of every device still alive in the
        replay was asked for."""
        deadline = time.monotonic() + LINGER_S
        while time.monotonic() < deadline and not stop.is_set():
            with self._lock:
                alive = {t for t in self._queryables if t.removesuffix("/describe") in self._tokens}
                if alive <= self._asked:
                    return
            stop.wait(0.05)

    def _skip(self, result: Replayed, topic: str, error: Exception) -> None:
        result.skipped += 1
        if len(result.reasons) < 5:
            result.reasons.append(f"{topic}: {error}")

    def _one(self, record: Record, old: str, result: Replayed) -> None:
        if record.topic == LIVELINESS:
            try:
                change = LivelinessChange.model_validate_json(record.data)
            except ValueError as err:
                self._skip(result, record.topic, err)
                return
            token = _moved(change.key, old, self.prefix)
            if self.keys is not None and not intersects(self.keys, token):
                result.left_out += 1
                return
            self._token(token, change.alive, result)
            return
        topic = _moved(record.topic, old, self.prefix)
        if self.keys is not None and not intersects(self.keys, topic):
            result.left_out += 1
            return
        message = None
        try:
            if record.encoding == FRAME:
                decode_frame(record.data)
                encoding = "application/octet-stream"
            else:
                message = decode(record.topic, record.data, old)
                encoding = encoding_of(message)
        except MessageError as err:
            self._skip(result, record.topic, err)
            return
        if isinstance(message, DeviceDescription) and topic.endswith("/describe"):
            self._describe(topic, record.data)
            return
        self.bus.put(topic, record.data, encoding)
        result.published += 1

    def _token(self, token: str, alive: bool, result: Replayed) -> None:
        if alive and token not in self._tokens:
            self._tokens[token] = self.bus.declare_token(token)
            result.tokens += 1
        elif not alive and token in self._tokens:
            self._tokens.pop(token).close()

    def _describe_all(self, path: Path) -> None:
        """Answer every recorded device's `describe` from the start, with its first valid
        recorded description."""
        contents = Contents(path)
        for record in read(path, contents):
            if not record.topic.endswith("/describe"):
                continue
            topic = _moved(record.topic, contents.prefix, self.prefix)
            if topic in self._queryables or (
                self.keys is not None and not intersects(self.keys, topic)
            ):
                continue
            try:
                decode(record.topic, record.data, contents.prefix)
            except MessageError:
                continue
            self._describe(topic, record.data)

    def _describe(self, topic: str, payload: bytes) -> None:
        with self._lock:
            self._descriptions[topic] = payload
        if topic not in self._queryables:
            self._queryables[topic] = self.bus.declare_queryable(
                topic, lambda _k, _p, t=topic: self._answer(t)
            )

    def _answer(self, topic: str) -> bytes:
        with self._lock:
            self._asked.add(topic)
            return self._descriptions[topic]
