"""What the dashboard shows, kept up to date from the bus.

Every payload goes through the key space's models (`subscribe_typed`): a malformed one
is counted in `rejections` and logged, and never reaches the page. A device that
leaves has its signals marked gone for DEPARTED_S, then taken off the page; a new
episode (its layout) clears the trail; a layout that never came (the view joined
mid-episode, or it was put while the router was away) is asked of the world. Each
signal keeps HISTORY_S of values (one every HISTORY_STEP_S) for the page's longer
history, asked for on demand.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from alex_platform.bus import Bus
from alex_platform.messaging import Rejections, query_typed, subscribe_typed
from schemas.base import MessageError
from schemas.frames import decode_frame
from schemas.keyspace import key

log = logging.getLogger(__name__)
TRAIL = 600  # rover positions kept for the map (30 s at 20 Hz)
TUTOR_FRESH_S = 1.0  # a tutor message older than this is no longer shown
FRAME_FRESH_S = 2.0  # nor a camera frame (the world puts one per tick while a camera lives)
DEPARTED_S = 10.0  # a departed device's signals are shown greyed this long, then dropped
HISTORY_S = 300.0  # seconds of each signal's values kept for the page's longer history ...
HISTORY_STEP_S = 0.2  # ... at most one value per this many seconds
LAYOUT_ASK_S = 2.0  # a missing layout is asked for at most this often


def _age(now: float, at: float | None) -> float | None:
    """Seconds from `at` to `now`, to the tenth (None for never)."""
    return None if at is None else round(max(0.0, now - at), 1)


class LiveView:
    """Latest signals, actions, tutor messages, ground truth, layout and who is alive."""

    def __init__(
        self, bus: Bus, prefix: str = "alex", clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.clock = clock  # monotonic seconds: what freshness is measured with
        self.bus, self.prefix = bus, prefix
        self.rejections = Rejections(log)
        self._lock = threading.Lock()
        self._signals: dict[str, dict] = {}  # "device/name" -> value, tick
        self._heard: dict[str, float] = {}  # "device/name" -> when its last value came
        self._history: dict[str, deque[tuple[float, float]]] = {}  # -> (when, value)
        self._departed: dict[str, float] = {}  # device -> when its token went
        self._tutor_status: tuple[dict, float] | None = None  # the virtual tutor's, when
        self._when: dict[str, float] = {}  # "truth" | "actions" -> when it last came
        self._actions: dict[str, dict] = {}  # effector -> the learner's last Action
        self._tutor: dict[str, dict] = {}  # effector -> source -> (value, when heard)
        self._truth: dict | None = None
        self._layout: dict | None = None
        self._trail: deque[tuple[float, float]] = deque(maxlen=TRAIL)
        self._devices: set[str] = set()
        self._learners: set[str] = set()
        self._asked = -1e9  # when the layout was last queried
        self.layout_queries = 0  # how often it was
        self._frame: tuple[int, np.ndarray, float] | None = None  # tick, RGB, when heard
        self._png: tuple[tuple, bytes] | None = None  # (the frame, its PNG), made on demand
        p = prefix
        self._handles = [
            subscribe_typed(bus, f"{p}/signal/*", self._on_sample, self.rejections, prefix=p),
            subscribe_typed(bus, f"{p}/action/*", self._on_action, self.rejections, prefix=p),
            subscribe_typed(bus, f"{p}/tutor/*", self._on_tutor, self.rejections, prefix=p),
            subscribe_typed(bus, key("world/truth", p), self._on_truth, self.rejections, prefix=p),
            subscribe_typed(
                bus, key("world/layout", p), self._on_layout, self.rejections, prefix=p
            ),
            subscribe_typed(
                bus, key("run/tutor/status", p), self._on_status, self.rejections, prefix=p
            ),
            bus.subscribe(key("world/raw/camera", p), self._on_frame),
            bus.subscribe_liveliness(f"{p}/device/*", self._on_device, history=True),
            bus.subscribe_liveliness(f"{p}/learner/*", self._on_learner, history=True),
        ]

    # --- bus callbacks -------------------------------------------------------------
    def _tail(self, key_expr: str, part: str) -> str:
        return key_expr[len(f"{self.prefix}/{part}/") :]

    def _on_sample(self, _key: str, sample) -> None:
        """A device's sample replaces its signals on the page: one it lacks is absent."""
        now = self.clock()
        with self._lock:
            for name in [n for n in self._signals if n.split("/")[0] == sample.device]:
                if name.split("/", 1)[1] not in sample.values:
                    self._forget(name)
            for name, value in sample.values.items():
                name = f"{sample.device}/{name}"
                self._signals[name] = {"value": value, "tick": sample.tick}
                self._heard[name] = now
                kept = self._history.get(name)
                if kept is None:
                    kept = self._history[name] = deque()
                if not kept or now - kept[-1][0] >= HISTORY_STEP_S:
                    kept.append((now, value))
                    while now - kept[0][0] > HISTORY_S:
                        kept.popleft()

    def _forget(self, name: str) -> None:
        """A signal off the page (the caller holds the lock)."""
        self._signals.pop(name, None)
        self._heard.pop(name, None)
        self._history.pop(name, None)

    def tutor_status(self, status) -> None:
        """The virtual tutor's status, as it puts it each tick or answers a mode change."""
        with self._lock:
            self._tutor_status = (
                status.model_dump(include={"mode", "phase", "finished", "demonstrating"}),
                self.clock(),
            )

    def _on_status(self, _key: str, status) -> None:
        self.tutor_status(status)

    def _on_action(self, key_expr: str, action) -> None:
        with self._lock:
            self._actions[self._tail(key_expr, "action")] = action.model_dump(
                include={"value", "origin", "agent_id", "utility", "tick"}
            )
            self._when["actions"] = self.clock()

    def _on_tutor(self, key_expr: str, message) -> None:
        with self._lock:
            self._tutor.setdefault(self._tail(key_expr, "tutor"), {})[message.source] = (
                message.value,
                self.clock(),
            )

    def _on_truth(self, _key: str, truth) -> None:
        with self._lock:
            self._truth = truth.model_dump()
            self._when["truth"] = self.clock()
            self._trail.append((round(truth.x, 3), round(truth.y, 3)))

    def _on_layout(self, _key: str, layout, asked: bool = False) -> None:
        """The arena of a new episode. `asked`: a query's reply, taken only while the view
        has no layout or one of another episode than the truths' (a layout put meanwhile
        may have overtaken it)."""
        with self._lock:
            if asked and not self._layout_missing():
                return
            new = self._layout is None or (layout.seed, layout.episode) != (
                self._layout["seed"],
                self._layout["episode"],
            )
            self._layout = layout.model_dump()
            if new:
                self._trail.clear()

    def _layout_missing(self) -> bool:
        """No layout, or truths of an episode whose layout never came (put while the
        router was away, say). The caller holds the lock."""
        if self._layout is None:
            return True
        if self._truth is None:
            return False
        return (self._truth["seed"], self._truth["episode"]) != (
            self._layout["seed"],
            self._layout["episode"],
        )

    def _on_frame(self, message) -> None:
        """The world's camera frame (put only while a camera device is alive)."""
        try:
            header, pixels = decode_frame(message.payload)
        except MessageError as err:
            self.rejections.reject(message.key, err)
            return
        with self._lock:
            self._frame = (header.tick, pixels, self.clock())

    def camera_png(self) -> bytes | None:
        """The latest camera frame as PNG (encoded once per frame); None before any, and
        once none came for FRAME_FRESH_S (the camera left, or the world stopped). The
        camera device's detections are the page's `camera/*` signals."""
        with self._lock:
            frame, png = self._frame, self._png
        if frame is None or self.clock() - frame[2] > FRAME_FRESH_S:
            return None
        if png is None or png[0] is not frame:  # (ticks restart with the world: not a key)
            import cv2

            pixels = frame[1]
            if pixels.shape[2] >= 3:  # RGB(A) from the world; OpenCV writes BGR
                pixels = cv2.cvtColor(np.ascontiguousarray(pixels[:, :, :3]), cv2.COLOR_RGB2BGR)
            elif pixels.shape[2] == 2:  # grey + alpha: no PNG layout for it, show the grey
                pixels = np.ascontiguousarray(pixels[:, :, 0])
            ok, data = cv2.imencode(".png", pixels)
            if not ok:
                return None
            png = (frame, data.tobytes())
            with self._lock:
                self._png = png
        return png[1]

    def _on_device(self, key_expr: str, alive: bool) -> None:
        device = self._tail(key_expr, "device")
        with self._lock:
            if alive:
                self._devices.add(device)
                self._departed.pop(device, None)
            else:
                self._devices.discard(device)
                self._departed[device] = self.clock()  # its signals are greyed, then dropped

    def _on_learner(self, key_expr: str, alive: bool) -> None:
        effector = self._tail(key_expr, "learner")
        with self._lock:
            (self._learners.add if alive else self._learners.discard)(effector)

    def live_learners(self) -> list[str]:
        """The learners whose liveliness token is up."""
        with self._lock:
            return sorted(self._learners)

    # --- queries -------------------------------------------------------------------
    def fetch_layout(self, timeout: float = 1.0) -> bool:
        """Ask the world for the current arena (it is put only when an episode starts)."""
        try:
            replies = query_typed(
                self.bus, key("world/layout", self.prefix), timeout=timeout, prefix=self.prefix
            )
        except Exception as err:  # no world yet, or a malformed reply: the page waits
            log.info("no layout yet: %s", err)
            return False
        if replies:
            self._on_layout("", replies[0], asked=True)
        return bool(replies)

    def last_action(self, effector: str) -> dict:
        """The learner's last published action (empty before any)."""
        with self._lock:
            return dict(self._actions.get(effector) or {})

    def snapshot(self) -> dict:
        """Everything the page draws, as JSON-ready values. `ages` says, per panel, how
        many seconds ago its latest message came (None: never); `departed`, the devices
        that left within DEPARTED_S and how long ago (their signals are still listed);
        `camera`, the tick of a fresh frame or None (the page asks for none then)."""
        now = self.clock()
        with self._lock:
            missing = self._layout_missing()
        if missing and now - self._asked > LAYOUT_ASK_S:
            self._asked = now
            self.layout_queries += 1
            self.fetch_layout(0.5)  # joined mid-episode, or its layout was lost on the way
        with self._lock:
            for device in [d for d, at in self._departed.items() if now - at > DEPARTED_S]:
                del self._departed[device]
                for name in [n for n in self._signals if n.split("/")[0] == device]:
                    self._forget(name)
            frame = self._frame
            fresh = frame is not None and now - frame[2] <= FRAME_FRESH_S
            status = self._tutor_status
            heard = {
                **self._when,
                "signals": max(self._heard.values(), default=None),
                "camera": frame[2] if frame is not None else None,
                "tutor_status": status[1] if status is not None else None,
            }
            return {
                "signals": dict(sorted(self._signals.items())),
                "signal_ages": {n: _age(now, at) for n, at in sorted(self._heard.items())},
                "actions": dict(sorted(self._actions.items())),
                "tutor": self._tutor_now(),
                "tutor_status": status[0] if status is not None else None,
                "truth": self._truth,
                "layout": self._layout,
                "trail": list(self._trail),
                "devices": sorted(self._devices),
                "departed": {d: _age(now, at) for d, at in sorted(self._departed.items())},
                "learners": sorted(self._learners),
                "camera": {"tick": frame[0]} if fresh and frame is not None else None,
                "ages": {panel: _age(now, at) for panel, at in sorted(heard.items())},
                "rejected": self.rejections.count.value,
            }

    def history(self, seconds: float) -> dict[str, list[list[float]]]:
        """Per signal, its kept values of the last `seconds` as [seconds ago, value],
        oldest first, ending with its latest."""
        now = self.clock()
        out: dict[str, list[list[float]]] = {}
        with self._lock:
            for name, kept in sorted(self._history.items()):
                points = [(at, value) for at, value in kept if now - at <= seconds]
                if self._heard[name] > kept[-1][0]:
                    points.append((self._heard[name], self._signals[name]["value"]))
                out[name] = [[_age(now, at), value] for at, value in points]
        return out

    def _tutor_now(self) -> dict[str, dict]:
        """Per effector, the last message of each tutor source heard within TUTOR_FRESH_S
        (a person and the virtual tutor may both speak; the person's command wins)."""
        now = self.clock()
        fresh = {
            effector: {
                source: value
                for source, (value, at) in sources.items()
                if now - at <= TUTOR_FRESH_S
            }
            for effector, sources in sorted(self._tutor.items())
        }
        return {effector: sources for effector, sources in fresh.items() if sources}

    def close(self) -> None:
        for handle in self._handles:
            handle.close()
