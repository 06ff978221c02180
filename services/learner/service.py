"""The ALEX service: one learner for one effector, on the bus.

It sees every signal with no semantics (one `DeviceSample` per sensor and tick on
`signal/<device>`, each value by its id `<device>/<name>`), learns which devices exist
from liveliness (with history) and their signals and ranges from `describe`, hears the
tutor on `tutor/<effector>`, and publishes one `action/<effector>` per tick: the tutor's
action while the tutor speaks (a demonstration: the learner adapts), its own proposal
while the tutor is silent. A sensor that joins is used from its first sample after its
description (one before it is dropped: its names cannot be checked yet); one that leaves
is ignored. A sample naming a signal its device does not declare is rejected whole
(counted and logged); a declared signal missing from a sample is absent from that tick's
observation, and from the latest values until a sample carries it again. Inspection
queryables: `learner/<effector>/{contexts, ambiguities, relevance, stats}`. The bus is
passed in; this module has no Zenoh in it.

Lock-step: act on tick N once every live, described sensor device and the tutor (when
present) have delivered tick N (`TickBarrier`), on the values read at tick N. Real time:
act on the latest values once every live sensor has sent a sample since the last act, or
a period (`rate_hz`) on when some have; never on nothing new (`realtime_wait`).
A sample or tutor message whose tick is more than `FUTURE_TICKS` ahead of the world's
newest `world/tick` is rejected (counted, logged); before any world tick is heard every
tick is taken. A human tutor's message (no tick) counts for the ticks that follow it for
`human_hold_s`, so a person can take over at any moment, also in lock-step.

The bus callbacks (`on_sample`, `on_tutor`, `on_world_tick`, `on_tutor_presence`,
`device_joined`, `described`, `device_left`) and one lock-step decision (`step`) are
public, and every time is read on `now`: `alex relearn` (services/recorder/relearn.py)
feeds a recording through exactly these, on the recording's log time, to rebuild a
learner offline.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Literal

from alex_agent.learner import Alex
from alex_platform.bus import Bus
from alex_platform.discovery import describe
from alex_platform.messaging import Rejections, publish, subscribe_typed
from schemas.actions import Action, TutorAction
from schemas.base import MessageError, WireModel
from schemas.devices import DeviceDescription
from schemas.keyspace import encode, key
from schemas.learner import (
    AmbiguitiesReply,
    ContextsReply,
    LearnerStats,
    RelevanceReply,
)
from schemas.signals import DeviceSample
from schemas.world import WorldTick
from services.learner.replies import ambiguities_reply, contexts_reply, relevance_reply
from services.learner.tick_barrier import Ready, TickBarrier

log = logging.getLogger(__name__)


class LearnerService:
    def __init__(
        self,
        alex: Alex,
        bus: Bus,
        effector: str,
        prefix: str = "alex",
        clock: Literal["realtime", "lockstep"] = "lockstep",
        deadline_s: float = 0.5,
        rate_hz: float = 20.0,
        human_hold_s: float = 0.3,
        tutor_deadline_s: float = 1.5,
        beat: Callable[[], object] | None = None,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.now = now  # monotonic seconds: deadlines and a person's hold
        self.beat = beat or (lambda: None)  # every turn of the actor loop (a heartbeat)
        self.alex, self.bus, self.effector, self.prefix = alex, bus, effector, prefix
        self.clock, self.rate_hz, self.human_hold_s = clock, rate_hz, human_hold_s
        self.barrier = TickBarrier(deadline_s, tutor_deadline_s, now)
        self.late_signal_ticks = self.late_tutor_ticks = 0
        self.rejections = Rejections(log)
        self.alive: set[str] = set()  # devices whose liveliness token is up
        self.sensors: dict[str, tuple[str, ...]] = {}  # live device -> its signal ids
        self._names: dict[str, frozenset[str]] = {}  # live device -> its signal names
        self.latest: dict[str, float] = {}
        self.latest_tick = -1
        self.world_tick: int | None = None  # the world's newest tick (`world/tick`), if any
        self.human: tuple[float, float] | None = None  # (value, monotonic time)
        self.realtime_tutor: tuple[float | None, float] | None = None
        self.fresh: set[str] = set()  # real time: devices with a sample since the last act
        self.last_act = -float("inf")  # real time: when it last acted (monotonic s)
        self.published = 0
        self._cond = threading.Condition()
        self._alex_lock = threading.Lock()

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    def start(self) -> LearnerService:
        subscribe_typed(
            self.bus, self._key("signal/*"), self.on_sample, self.rejections, prefix=self.prefix
        )
        subscribe_typed(  # the clock only (never ground truth): to refuse future ticks
            self.bus,
            self._key("world/tick"),
            self.on_world_tick,
            self.rejections,
            prefix=self.prefix,
        )
        subscribe_typed(
            self.bus,
            self._key("tutor/{effector}", effector=self.effector),
            self.on_tutor,
            self.rejections,
            prefix=self.prefix,
        )
        self.bus.subscribe_liveliness(self._key("device/*"), self._on_device, history=True)
        self.bus.subscribe_liveliness(
            self._key("tutor/{effector}", effector=self.effector),
            self.on_tutor_presence,
            history=True,
        )
        base = self._key("learner/{effector}", effector=self.effector)
        for name, reply in (
            ("contexts", self._contexts),
            ("ambiguities", self._ambiguities),
            ("relevance", self._relevance),
            ("stats", self.stats),
        ):
            self.bus.declare_queryable(f"{base}/{name}", lambda _k, _p, r=reply: encode(r()))
        self.bus.declare_token(base)
        return self

    def close_store(self) -> None:
        """Close the learner's store once the bus is closed, under the learner's lock: a
        thread still writing (a device's description) finishes first, and one that comes
        later finds no store and changes the learner in memory only."""
        with self._alex_lock:
            self.alex.close()

    # inspection ----------------------------------------------------------------

    def _contexts(self) -> ContextsReply:
        with self._alex_lock:
            return contexts_reply(self.effector, self.alex)

    def _ambiguities(self) -> AmbiguitiesReply:
        with self._alex_lock:
            return ambiguities_reply(self.effector, self.alex)

    def _relevance(self) -> RelevanceReply:
        with self._alex_lock:
            return relevance_reply(self.effector, self.alex)

    def stats(self) -> LearnerStats:
        with self._alex_lock:
            c = self.alex.counters
            return LearnerStats(
                effector=self.effector,
                ticks=c.ticks,
                demonstrations=c.demonstrations,
                agreements=c.agreements,
                agents=self.alex.n_agents,
                created=c.agents_created,
                destroyed=c.agents_destroyed,
                rejected=self.rejections.count.value,
                signals=tuple(s.id for s in self.alex.signals),
                late_signal_ticks=self.late_signal_ticks,
                late_tutor_ticks=self.late_tutor_ticks,
            )

    # bus side --------------------------------------------------------------------

    def _on_device(self, device_key: str, alive: bool) -> None:
        device = device_key.rsplit("/", 1)[1]
        if alive:
            self.device_joined(device)
            threading.Thread(target=self._describe, args=(device,), daemon=True).start()
        else:
            self.device_left(device)

    def device_joined(self, device: str) -> None:
        """Its liveliness token is up: its samples count once it is `described`."""
        with self._cond:
            self.alive.add(device)

    def device_left(self, device: str) -> None:
        """Its token is gone: its signals are ignored, and no tick waits for it."""
        with self._cond:
            self.alive.discard(device)
            gone = self.sensors.pop(device, ())
            self._names.pop(device, None)
            for signal_id in gone:
                self.latest.pop(signal_id, None)
            self.barrier.forget((device,))
            self._cond.notify_all()
        if gone:
            log.info("sensor %s left: %s ignored from now on", device, ", ".join(gone))

    def _describe(self, device: str) -> None:
        description = describe(
            self.bus,
            self.prefix,
            device,
            self.rejections,
            still_wanted=lambda: device in self.alive,
        )
        if description is not None:
            self.described(device, description)

    def described(self, device: str, description: DeviceDescription) -> None:
        """A live device's description: a sensor's signals are declared to the learner
        and it joins the lock-step barrier from the next tick; other kinds are ignored."""
        if description.kind != "sensor":
            return
        ids = tuple(f"{device}/{s.name}" for s in description.signals)
        with self._alex_lock:
            for spec, signal_id in zip(description.signals, ids, strict=True):
                has_range = spec.min is not None and spec.max is not None
                self.alex.declare_signal(
                    signal_id, spec.min if has_range else None, spec.max if has_range else None
                )
        with self._cond:
            if device not in self.alive:
                return  # it left while we asked
            self.sensors[device] = ids
            self._names[device] = frozenset(s.name for s in description.signals)
            self.barrier.expect((device,))
            self._cond.notify_all()
        log.info("sensor %s joined: %s", device, ", ".join(ids))

    def on_world_tick(self, _key: str, message: WireModel) -> None:
        assert isinstance(message, WorldTick)
        self.world_tick = message.tick  # the newest, not the largest: a world may restart

    def on_sample(self, sample_key: str, sample: WireModel) -> None:
        assert isinstance(sample, DeviceSample)
        device = sample.device  # the key's own (`decode` checks it)
        if self.rejections.from_the_future(sample_key, sample.tick, self.world_tick):
            return
        with self._cond:
            names = self._names.get(device)
            if names is None or device not in self.alive:
                # a late sample of a device that left, or one not (yet) described as a
                # sensor: nothing to check its names against
                return
            unknown = sample.values.keys() - names
            if not unknown:
                values = sample.signal_ids()
                self.latest.update(values)
                if len(values) < len(names):  # a declared signal missing: absent
                    for signal_id in self.sensors[device]:
                        if signal_id not in values:
                            self.latest.pop(signal_id, None)
                self.latest_tick = max(self.latest_tick, sample.tick)
                self.fresh.add(device)
                self.barrier.sample(device, sample.tick, values)
                if self.clock != "lockstep" or self.barrier.due():
                    self._cond.notify_all()  # only then: a wake-up per sample costs CPU
        if unknown:
            self.rejections.reject(
                sample_key,
                MessageError(f"{device} declares no signal {', '.join(sorted(unknown))}"),
            )

    def on_tutor(self, tutor_key: str, message: WireModel) -> None:
        assert isinstance(message, TutorAction)
        if self.rejections.from_the_future(tutor_key, message.tick, self.world_tick):
            return
        lo, hi = self.alex.action_range  # the effector's, from its description
        if message.value is not None and not lo <= message.value <= hi:
            # clamped, it would be learnt as a demonstration of the range's end
            self.rejections.reject(
                tutor_key,
                MessageError(f"tutor value {message.value:g} is outside [{lo:g}, {hi:g}]"),
            )
            return
        with self._cond:
            now = self.now()
            if message.source == "human" and message.value is not None:
                self.human = (message.value, now)
            elif message.tick is not None:
                self.barrier.tutor(message.tick, message.value)
            self.realtime_tutor = (message.value, now)
            if self.clock != "lockstep" or message.tick is None or self.barrier.due():
                self._cond.notify_all()

    def on_tutor_presence(self, _key: str, alive: bool) -> None:
        with self._cond:
            self.barrier.tutor_present = alive
            self._cond.notify_all()

    # acting (the caller's thread) ---------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        period = 1.0 / self.rate_hz
        while not stop.is_set():
            self.beat()
            if self.clock == "lockstep":
                self.step(wait_s=0.1)
            else:
                with self._cond:
                    wait = self.realtime_wait(self.now())
                    if wait is not None:
                        self._cond.wait(min(wait, period))
                        continue
                    self.fresh.clear()
                    recent = self.realtime_tutor
                self.last_act = now = self.now()
                spoke = recent is not None and now - recent[1] < 2 * period
                self.act(self.latest_tick, recent[0] if spoke else None)

    def step(self, wait_s: float = 0.0) -> Ready | None:
        """Lock-step: act on the oldest tick the barrier releases now (complete, or at its
        deadline) and return it; else wait up to `wait_s` for a message and return None.
        The live loop and `alex relearn` both decide through this."""
        with self._cond:  # checked and waited on under one lock: no wake-up is lost
            ready = self.barrier.next_ready()
            if ready is None:
                if wait_s > 0:
                    self._cond.wait(min(wait_s, self.barrier.wait_hint() + 1e-3))
                return None
        if ready.signals_late or ready.tutor_late:
            log.debug(
                "tick %d acted on at its deadline (signals late: %s, tutor late: %s)",
                ready.tick,
                ready.signals_late,
                ready.tutor_late,
            )
        self.late_signal_ticks += ready.signals_late
        self.late_tutor_ticks += ready.tutor_late
        self.act(ready.tick, ready.tutor_value, ready.values, ready.devices)
        return ready

    def realtime_wait(self, now: float) -> float | None:
        """Real time: None when it is time to act, else how long to wait at most. It acts
        as soon as every live sensor has sent a sample since the last act (at most twice
        a period), or a period after the last act when some have; never on no new sample,
        so a paused or silent world gets no commands (the effectors' watchdogs act)."""
        period = 1.0 / self.rate_hz
        if not self.fresh:
            return period
        since = now - self.last_act
        if (self.fresh >= self.sensors.keys() and since >= period / 2) or since >= period:
            return None
        return (period / 2 if self.fresh >= self.sensors.keys() else period) - since

    def act(
        self,
        tick: int,
        tutor_value: float | None,
        values: dict[str, float] | None = None,
        devices: frozenset[str] = frozenset(),
    ) -> Action | None:
        """One decision: learn from the tutor if it spoke, else exploit; publish it.
        `values` are the signals of tick `tick` from the `devices` whose sample of it
        arrived: a signal such a sample lacks is absent; a device without a sample there
        counts with its latest values (it was late, or the clock is real time)."""
        values = values or {}
        with self._cond:
            observation = {
                k: values.get(k, v)
                for k, v in self.latest.items()
                if k in values or k.split("/", 1)[0] not in devices
            }
            for k, v in values.items():  # a value whose latest is gone since
                if k not in observation and k.split("/", 1)[0] in self.alive:
                    observation[k] = v
            human = self.human
        if human is not None and self.now() - human[1] <= self.human_hold_s:
            tutor_value = human[0]  # a person's takeover beats the virtual tutor
        if not observation:
            return None
        with self._alex_lock:
            try:
                value = self.alex.propose(observation, tutor_action=tutor_value)
            except ValueError as err:  # cannot happen for decoded samples; never crash
                self.rejections.reject(f"tick {tick}", err)
                return None
            decision = self.alex.last_decision
            origin = "tutor" if tutor_value is not None else "alex" if value is not None else "none"
            action = Action(
                value=value,
                origin=origin,
                tick=max(tick, 0),
                agent_id=decision.agent_id if decision else None,
                utility=decision.utility if decision else None,
                proposal=decision.proposal if decision else None,
                from_valid=decision.from_valid_agent if decision else None,
            )
            # published under the learner's lock (a put does not block on Zenoh; a
            # same-process subscriber must not query this learner from its callback)
            publish(self.bus, self._key("action/{effector}", effector=self.effector), action)
            self.published += 1
            # learnt and committed once the action is out: the world steps meanwhile. A
            # crash in between loses only this tick, never a committed one
            try:
                self.alex.settle()
            except ValueError as err:  # as for propose: counted, and the service goes on
                self.rejections.reject(f"tick {tick}", err)
        return action
