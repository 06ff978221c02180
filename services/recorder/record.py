"""`alex record`: every sample under some keys, to an MCAP file (`mcap_file.py`).

A client of the router like any tool: it subscribes to the keys (`alex/**` by default)
and to liveliness with history (so the tokens alive when it starts are its first
records), asks every device that joins for its description, and writes all of it from
one thread, in arrival order. The camera's raw frames (`world/raw/camera`, about 60 KB a
tick) are left out unless `frames` is on: with the default keys it then subscribes to
each put key of the key-space table but the camera's (`subscriptions`), so the frames
never even reach it (a key outside the table, which every service refuses anyway, is
not recorded then). A progress line goes to `progress` every
second (messages, bytes, rate). On a stop (Ctrl-C, SIGTERM, SIGHUP, or `duration_s`) it
writes what is queued and closes the file with its summary and index; killed outright,
it leaves every chunk finished so far readable, a chunk being finished at least every
`flush_s`.
"""

from __future__ import annotations

import queue
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from alex_platform.bus import Bus, Message
from alex_platform.discovery import describe
from alex_platform.memory_bus import intersects
from schemas.keyspace import KEYSPACE, encode, key
from services.recorder.mcap_file import LIVELINESS, LivelinessChange, RecordingWriter, stamp

PROGRESS_S = 1.0
CAMERA = "world/raw/camera"


def subscriptions(prefix: str, keys: str, frames: bool) -> list[str]:
    """The key expressions to subscribe to for `keys`: the default `<prefix>/**` without
    frames is every put key of the table but the camera's, each `{part}` a `*`."""
    if frames or keys != f"{prefix}/**":
        return [keys]
    patterns = {
        re.sub(r"\{[a-z_]+\}", "*", spec.pattern)
        for spec in KEYSPACE
        if spec.use == "put" and spec.pattern != CAMERA
    }
    return [f"{prefix}/{p}" for p in sorted(patterns)]


@dataclass(frozen=True)
class Totals:
    messages: int
    bytes: int
    seconds: float
    path: Path
    cpu_s: float = 0.0  # the recording process's CPU time (every thread's) meanwhile

    def line(self) -> str:
        rate = self.messages / self.seconds if self.seconds > 0 else 0.0
        return (
            f"{self.messages} messages, {self.bytes / 1e6:.2f} MB of payloads, "
            f"{rate:.0f} msg/s, {self.bytes / 1e3 / max(self.seconds, 1e-9):.1f} kB/s "
            f"over {self.seconds:.1f} s, CPU {self.cpu_s:.1f} s"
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
        self.camera = key(CAMERA, prefix)
        self.writer = RecordingWriter(out, prefix, self.keys, frames)
        self._queue: queue.Queue[tuple[str, bytes, int]] = queue.Queue()
        # the bus calls back on several threads: stamping and queueing under one lock
        # keeps the log times in the order the records are written
        self._arrival = threading.Lock()
        self.skipped_frames = 0

    def _arrived(self, topic: str, data: bytes) -> None:
        with self._arrival:
            self._queue.put((topic, data, self.clock()))

    def _on_message(self, message: Message) -> None:
        if message.key == self.camera and not self.frames:
            self.skipped_frames += 1
            return
        self._arrived(message.key, message.payload)

    def _on_token(self, token: str, alive: bool) -> None:
        if not intersects(self.keys, token):
            return
        change = LivelinessChange(key=token, alive=alive)
        self._arrived(LIVELINESS, change.model_dump_json().encode())
        prefix = f"{self.prefix}/device/"
        if alive and token.startswith(prefix) and token.count("/") == self.prefix.count("/") + 2:
            device = token.removeprefix(prefix)
            threading.Thread(target=self._describe, args=(device,), daemon=True).start()

    def _describe(self, device: str) -> None:
        description = describe(self.bus, self.prefix, device)
        if description is not None:
            topic = key("device/{device}/describe", self.prefix, device=device)
            self._arrived(topic, encode(description))

    def run(
        self,
        stop: threading.Event,
        duration_s: float | None = None,
        progress: TextIO | None = None,
    ) -> Totals:
        """Record until `stop` is set or `duration_s` has passed; close the file."""
        began = time.monotonic()
        self._cpu = time.process_time()
        self.writer.alive_at_start(
            [t for t in self.bus.alive(f"{self.prefix}/**") if intersects(self.keys, t)]
        )
        self.bus.subscribe_liveliness(f"{self.prefix}/**", self._on_token, history=True)
        for key_expr in subscriptions(self.prefix, self.keys, self.frames):
            self.bus.subscribe(key_expr, self._on_message)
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
        cpu = time.process_time() - getattr(self, "_cpu", time.process_time())
        return Totals(w.messages, w.bytes, time.monotonic() - began, w.path, cpu)


class Background:
    """`alex record` as a process of its own (the recording costs the caller no CPU of
    its own process), stopped like Ctrl-C: what `alex experiment paper --record DIR`
    runs for each stage. `stop` returns its closing line (messages, bytes, rate)."""

    def __init__(self, env: dict[str, str], out: Path, timeout_s: float = 30.0) -> None:
        import os
        import subprocess
        import sys

        from alex_platform.lifecycle import PARENT_PID_ENV

        self.out, self._log = out, out.with_suffix(".log")
        self._process = subprocess.Popen(
            [sys.executable, "-m", "services.cli", "record", "--out", str(out)],
            env={**env, PARENT_PID_ENV: str(os.getpid())},  # it stops should we die
            stdout=self._log.open("wb"),
            stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + timeout_s
        while "recording " not in self._text():  # its first progress line: it listens
            if self._process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"alex record did not start: {self._text()[-500:]}")
            time.sleep(0.05)

    def _text(self) -> str:
        return self._log.read_text(errors="replace") if self._log.exists() else ""

    def stop(self) -> str:
        import signal
        import subprocess

        if self._process.poll() is None:
            self._process.send_signal(signal.SIGINT)
            try:
                self._process.wait(30)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        done = [line for line in self._text().splitlines() if line.startswith("recorded ")]
        return done[-1].split(": ", 1)[-1] if done else f"exit status {self._process.returncode}"
