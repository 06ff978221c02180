"""The device runtime: everything a device needs on the bus, so device classes stay tiny.

For every device: a liveliness token `<prefix>/device/<id>`, a `describe` and a `stats`
queryable. For a sensor: read raw readings (or run self-timed) and publish all its
signals of a tick in one `DeviceSample` on `<prefix>/signal/<id>`. For an effector: take
actions from its ALEX instance on `<prefix>/action/<id>`, or, while no ALEX instance is
attached (liveliness `<prefix>/learner/<id>`), the tutor's commands directly (also
while an attached learner is silent for `learner_silent_s`: frozen or cut off, it holds
its token for a whole lease, and a person must be able to take over meanwhile);
refuse (count, log) a value outside the declared action range rather than clamp it;
forward them to the world on `<prefix>/world/command/<id>`; apply the safe default when
commands go stale (watchdog). Malformed messages are rejected, counted and logged.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

from alex_platform.bus import Bus, Message
from alex_platform.messaging import Counter, Rejections, publish, subscribe_typed
from devices.base import Device, Effector, Sensor
from schemas.actions import Action, TutorAction
from schemas.base import MessageError, WireModel
from schemas.devices import DeviceStats
from schemas.frames import decode_frame
from schemas.keyspace import decode, encode, key
from schemas.signals import MAX_SIGNAL, DeviceSample
from schemas.world import PhysicsCommand

log = logging.getLogger(__name__)

RAW_DECODERS = {"camera": decode_frame}


class DeviceRunner:
    """Runs one device on a bus until `close()`. `stale_after_s` arms the watchdog;
    `clock` (monotonic seconds) is what the watchdog measures silence with. `beat`, if
    given, is called from the loop that does the device's work (an effector's watchdog,
    a self-timed sensor's publish loop, else a pulse that takes the device's lock), so
    that a stuck device stops calling it (alex_platform/heartbeat.py)."""

    def __init__(
        self,
        device: Device,
        bus: Bus,
        prefix: str = "alex",
        stale_after_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        beat: Callable[[], object] | None = None,
    ) -> None:
        self.device, self.bus, self.prefix = device, bus, prefix
        self.beat = beat or (lambda: None)
        self.stale_after_s = stale_after_s
        self.clock = clock
        self.description = device.describe()
        self.received, self.published, self.applied = Counter(), Counter(), Counter()
        self.watchdog_trips = Counter()
        self.rejections = Rejections(log)
        self.learner_attached = False
        # an attached learner that has not acted for this long is taken as gone
        self.learner_silent_s = stale_after_s if stale_after_s > 0 else 1.0
        self._learner_heard: float | None = None  # clock() of its attach or last action
        self.takeovers = Counter()
        self.last_applied: float | None = None
        self._last_command: float | None = None  # of the last command from outside
        self._tripped = False  # the watchdog has acted on the current silence
        self._seq = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    def start(self) -> DeviceRunner:
        dev_id = self.device.id
        self.bus.declare_queryable(
            self._key("device/{device}/describe", device=dev_id),
            lambda _k, _p: encode(self.description),
        )
        self.bus.declare_queryable(
            self._key("device/{device}/stats", device=dev_id), lambda _k, _p: encode(self.stats())
        )
        if isinstance(self.device, Sensor):
            self._start_sensor(self.device)
        else:
            self._start_effector(self.device)
        self.bus.declare_token(self._key("device/{device}", device=dev_id))
        log.info("%s %s is up", self.description.kind, dev_id)
        return self

    def stats(self) -> DeviceStats:
        return DeviceStats(
            id=self.device.id,
            received=self.received.value,
            rejected=self.rejections.count.value,
            published=self.published.value,
            applied=self.applied.value,
            watchdog_trips=self.watchdog_trips.value,
            last_applied=self.last_applied,
            callback_errors=self.bus.callback_errors,
            takeovers=self.takeovers.value,
        )

    # sensors ---------------------------------------------------------------

    def _start_sensor(self, sensor: Sensor) -> None:
        if sensor.source is None:
            self._spawn(self._self_timed, sensor)
            return
        self._spawn(self._pulse)  # its work is in callbacks: no loop of its own to beat
        raw_key = self._key("world/raw/{source}", source=sensor.source)
        decoder = RAW_DECODERS.get(sensor.source)

        def on_raw(message: Message) -> None:
            self.received.add()
            try:
                raw = (
                    decoder(message.payload)
                    if decoder
                    else decode(message.key, message.payload, self.prefix)
                )
            except MessageError as err:
                self.rejections.reject(message.key, err)
                return
            header = raw[0] if isinstance(raw, tuple) else raw
            self.publish_signals(sensor.read(raw), header.tick, header.sim_time)

        self.bus.subscribe(raw_key, on_raw)

    def _self_timed(self, sensor: Sensor) -> None:
        start, tick = time.monotonic(), 0
        period = 1.0 / sensor.rate_hz
        while not self._stop.wait(max(0.0, start + tick * period - time.monotonic())):
            self.publish_signals(sensor.read(None), tick, time.monotonic() - start)
            self.beat()
            tick += 1

    def _pulse(self) -> None:
        """A device with no loop of its own: beat while its lock is not held for good."""
        while not self._stop.wait(0.25):
            with self._lock:
                pass
            self.beat()

    def publish_signals(self, values, tick: int, sim_time: float) -> None:
        """Publish one tick of a sensor's values as one sample, in the order of its
        description. A missing or bad value is a device bug: logged, and left out of the
        sample (the learners take that signal as absent for the tick); the sample goes
        out all the same, so the learners' barrier does not wait for it."""
        with self._lock:
            self._seq += 1
            seq = self._seq
        good: dict[str, float] = {}
        for spec in self.description.signals:
            value = values.get(spec.name)
            if value is None or not math.isfinite(value) or abs(value) > MAX_SIGNAL:
                log.error(
                    "sensor %s produced %r for %s; not published", self.device.id, value, spec.name
                )
                continue
            good[spec.name] = float(value)
        sample = DeviceSample(
            device=self.device.id, tick=tick, sim_time=sim_time, seq=seq, values=good
        )
        publish(self.bus, self._key("signal/{device}", device=self.device.id), sample)
        self.published.add()

    # effectors -------------------------------------------------------------

    def _start_effector(self, effector: Effector) -> None:
        dev_id = effector.id
        subscribe_typed(
            self.bus,
            self._key("action/{effector}", effector=dev_id),
            self._on_action,
            self.rejections,
            self.received,
            self.prefix,
        )
        subscribe_typed(
            self.bus,
            self._key("tutor/{effector}", effector=dev_id),
            self._on_tutor,
            self.rejections,
            self.received,
            self.prefix,
        )
        self.bus.subscribe_liveliness(
            self._key("learner/{effector}", effector=dev_id), self._on_learner, history=True
        )
        self.apply(effector.safe_default, None, "none")
        if self.stale_after_s > 0:
            self._spawn(self._watchdog)
        else:
            self._spawn(self._pulse)

    def _on_learner(self, _key: str, alive: bool) -> None:
        with self._lock:
            self.learner_attached = alive
            self._learner_heard = self.clock()
        log.info("%s: ALEX instance %s", self.device.id, "attached" if alive else "gone")

    def learner_silent(self) -> bool:
        """Whether the attached learner has neither attached nor acted for
        `learner_silent_s`: alive by its token, but not there."""
        with self._lock:
            heard = self._learner_heard
        return heard is not None and self.clock() - heard > self.learner_silent_s

    def _in_range(self, message_key: str, value: float | None) -> bool:
        """Whether a command's value is within the effector's declared range (or None:
        the safe default). One outside is refused, counted and logged, not clamped: a
        value beyond the range is a bug or an attack, not noise."""
        lo, hi = self.description.action_min, self.description.action_max
        assert lo is not None and hi is not None  # an effector's description has both
        if value is None or lo <= value <= hi:
            return True
        self.rejections.reject(
            message_key, MessageError(f"value {value:g} is outside [{lo:g}, {hi:g}]")
        )
        return False

    def _on_action(self, action_key: str, action: WireModel) -> None:
        assert isinstance(action, Action)
        if not self._in_range(action_key, action.value):
            return
        with self._lock:
            self._learner_heard = self.clock()
        value = self.device.safe_default if action.value is None else action.value
        self.apply(value, action.tick, action.origin, external=True)

    def _on_tutor(self, tutor_key: str, command: WireModel) -> None:
        assert isinstance(command, TutorAction)
        if self.learner_attached and (command.value is None or not self.learner_silent()):
            # the learner hears the tutor too and forwards its decision; a silent tutor
            # never takes over (a lock-step learner is quiet through every pause of the
            # world; a frozen one's effector the world holds at its safe default)
            return
        if not self._in_range(tutor_key, command.value):
            return
        if self.learner_attached:
            self.takeovers.add()
        value = self.device.safe_default if command.value is None else command.value
        self.apply(value, command.tick, "tutor", external=True)

    def apply(self, value: float, tick: int | None, origin: str, external: bool = False) -> float:
        """Clamp, remember and forward one command; `external` ones feed the watchdog."""
        applied = self.device.apply(value)
        with self._lock:
            if external:
                self._last_command = self.clock()
            self.last_applied = applied
        command = PhysicsCommand(value=applied, tick=tick, origin=origin)
        publish(self.bus, self._key("world/command/{effector}", effector=self.device.id), command)
        self.applied.add()
        return applied

    def _watchdog(self) -> None:
        while not self._stop.wait(min(0.05, self.stale_after_s / 4)):
            self.check_watchdog()
            self.beat()

    def check_watchdog(self) -> bool:
        """Once per silence: after `stale_after_s` without an outside command, apply the
        safe default; re-armed by the next outside command. True when it acted now."""
        with self._lock:
            last = self._last_command
            stale = last is not None and self.clock() - last > self.stale_after_s
            act = stale and not self._tripped
            self._tripped = stale
        if act:
            self.watchdog_trips.add()
            log.warning(
                "%s: no command for %.2f s, applying safe default %s",
                self.device.id,
                self.stale_after_s,
                self.device.safe_default,
            )
            self.apply(self.device.safe_default, None, "watchdog")
        return act

    # lifecycle -------------------------------------------------------------

    def _spawn(self, target, *args) -> None:
        thread = threading.Thread(
            target=target, args=args, daemon=True, name=f"{self.device.id}-{target.__name__}"
        )
        thread.start()
        self._threads.append(thread)

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=1.0)
