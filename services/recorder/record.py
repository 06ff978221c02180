"""`alex record`: every sample under some keys, to an MCAP file (`mcap_file.py`).

A client of the router like any tool: it subscribes to the keys (`alex/**` by default)
and to liveliness with history (so the tokens alive when it starts are its first
records), asks every device that joins for its description, and writes all of it from
one thread, in arrival order. The camera's raw frames (`world/raw/camera`, about 60 KB a
tick) are left out unless `frames` is on. A progress line goes to `progress` every
second (messages, bytes, rate). On a stop (Ctrl-C, SIGTERM, SIGHUP, or `duration_s`) it
writes what is queued and closes the file with its summary and index; killed outright,
it leaves every chunk finished so far readable, a chunk being finished at least every
`flush_s`.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from alex_platform.bus import Bus, Message
from alex_platform.discovery import describe
from alex_platform.memory_bus import intersects
from schemas.keyspace import encode, key
from services.recorder.mcap_file import LIVELINESS, LivelinessChange, RecordingWriter, stamp

PROGRESS_S = 1.0


@dataclass(frozen=True)
class Totals:
    messages: int
    bytes: int
    seconds: float
    path: Path

    def line(self) -> str:
        rate = self.messages / self.seconds if self.seconds > 0 else 0.0
        return (
            f"{self.messages} messages, {self.bytes / 1e6:.2f} MB, "
            f"{rate:.0f} msg/s, {self.bytes / 1e3 / max(self.seconds, 1e-9):.1f} kB/s "
            f"over {self.seconds:.1f} s"
        )


class Recorder:
    def __init__(
        self,
        bus: Bus,
        prefix: str,
        out: Path,
        keys: str | None = None,
        frames: bool = False,
        flush_s: float = 1.0,
        clock: Callable[[], int] = time.time_ns,
    ) -> None:
        self.bus, self.prefix, self.frames, self.flush_s = bus, prefix, frames, flush_s
        self.keys = keys or f"{prefix}/**"
        self.clock = clock
        self.camera = key("world/raw/camera", prefix)
        self.writer = RecordingWriter(out, prefix, self.keys, frames)
        self._queue: queue.Queue[tuple[str, bytes, int]] = queue.Queue()
        self.skipped_frames = 0

    def _on_message(self, message: Message) -> None:
        if message.key == self.camera and not self.frames:
            self.skipped_frames += 1
            return
        self._queue.put((message.key, message.payload, self.clock()))

    def _on_token(self, token: str, alive: bool) -> None:
        if not intersects(self.keys, token):
            return
        change = LivelinessChange(key=token, alive=alive)
        self._queue.put((LIVELINESS, change.model_dump_json().encode(), self.clock()))
        prefix = f"{self.prefix}/device/"
        if alive and token.startswith(prefix) and token.count("/") == self.prefix.count("/") + 2:
            device = token.removeprefix(prefix)
            threading.Thread(target=self._describe, args=(device,), daemon=True).start()

    def _describe(self, device: str) -> None:
        description = describe(self.bus, self.prefix, device)
        if description is not None:
            topic = key("device/{device}/describe", self.prefix, device=device)
            self._queue.put((topic, encode(description), self.clock()))

    def run(
        self,
        stop: threading.Event,
        duration_s: float | None = None,
        progress: TextIO | None = None,
    ) -> Totals:
        """Record until `stop` is set or `duration_s` has passed; close the file."""
        began = time.monotonic()
        self.writer.alive_at_start(
            [t for t in self.bus.alive(f"{self.prefix}/**") if intersects(self.keys, t)]
        )
        self.bus.subscribe_liveliness(f"{self.prefix}/**", self._on_token, history=True)
        self.bus.subscribe(self.keys, self._on_message)
        last_flush = last_progress = began
        try:
            while not stop.is_set():
                now = time.monotonic()
                if duration_s is not None and now - began >= duration_s:
                    break
                self._drain(0.1)
                if now - last_flush >= self.flush_s:
                    self.writer.flush()
                    last_flush = now
                if progress is not None and now - last_progress >= PROGRESS_S:
                    progress.write(f"recording {self.writer.path}: {self.totals(began).line()}\n")
                    progress.flush()
                    last_progress = now
        finally:
            self._drain(0.0, at_most=self._queue.qsize() + 1)  # what came before the stop
            self.writer.close()
        return self.totals(began)

    def _drain(self, wait_s: float, at_most: int = 10_000) -> None:
        """Write what is queued (waiting up to `wait_s` for a first item), at most
        `at_most` items, so the loop still flushes and sees a stop under a flood."""
        for written in range(at_most):
            try:
                if written == 0 and wait_s:
                    item = self._queue.get(timeout=wait_s)
                else:
                    item = self._queue.get_nowait()
            except queue.Empty:
                return
            self.writer.write(stamp(*item))

    def totals(self, began: float) -> Totals:
        w = self.writer
        return Totals(w.messages, w.bytes, time.monotonic() - began, w.path)
