"""The world service: the PyBullet `World` on the bus, in real time or lock-step.

Each tick it publishes raw readings (`world/raw/rover`, and `world/raw/camera` only
while a camera device is alive), ground truth (`world/truth`) and `world/tick`; it
applies the latest `world/command/<effector>` of each effector. Ticks are counted
across episodes, so a late command of an old episode can never pass for a new one.

Lock-step: after publishing tick N it waits until every live effector has sent its
tick-N command (or `deadline_s` passes), then steps. Deterministic for a seed and a
command sequence. Real time: it steps at `control_hz` of wall clock with the latest
commands. The door motor exists exactly while the `door` device is alive. A command
whose tick is more than `FUTURE_TICKS` ahead of the world's is rejected (counted,
logged): it would stand over every real command of its effector until the next reset.
An effector that is alive but silent (frozen, or cut off from the router) for more than
`silent_s` gets its safe default, as one that died does, until it speaks again: its last
command must not drive the rover on for the whole of a liveliness lease.

`world/stats` (query): the world's rejection count, callback errors, and the effectors
it holds at their safe default for silence. `world/control` (query): reset to a
seed (with an episode length), pause, resume, status. An episode ends when complete, at
`max_ticks`, or on the tick the reset's end rule holds (`end_at_door`,
`end_stuck_ticks`: see `services.world.ending`), so no tick runs past the end. In
lock-step it then pauses; in real time, with `autostart`, the next episode (seed + 1) begins,
with the same length, end rule and nudge rate (a reset's `nudges`:
services/world/nudge.py).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from alex_platform.bus import Bus, QueryRejected
from alex_platform.discovery import describe
from alex_platform.messaging import Rejections, decode_request, publish, subscribe_typed
from schemas.base import MAX_SEED, WireModel
from schemas.frames import FrameHeader, encode_frame
from schemas.keyspace import encode, key
from schemas.world import (
    PhysicsCommand,
    WorldControl,
    WorldStats,
    WorldStatus,
    WorldTick,
)
from services.world.arena import generate_layout, min_gap
from services.world.core import World, WorldState
from services.world.ending import EndRule
from services.world.layout import ROVER_RADIUS
from services.world.messages import layout_message, readings_message, truth_message

log = logging.getLogger(__name__)
Clock = Literal["realtime", "lockstep"]


SILENT_S = 1.5  # an effector heard from longer ago is at its safe default (> its watchdog)
STUCK_S = 4.0  # a watched episode ends once the rover has moved < 3 cm in this long
REQUEST_TIMEOUT_S = 10.0  # a control query the loop has not served by then is dropped


@dataclass
class _Pending:
    """A control request on its way to the loop, and the loop's answer. The loop takes
    it or the asker abandons it, never both (under `lock`): a request the asker was told
    is refused is never carried out, and one the loop took is always answered."""

    request: WorldControl
    reply: queue.Queue = field(default_factory=queue.Queue)
    lock: threading.Lock = field(default_factory=threading.Lock)
    taken: bool = False
    abandoned: bool = False

    def take(self) -> bool:
        """The loop's side: whether to carry it out (False once abandoned)."""
        with self.lock:
            self.taken = not self.abandoned
            return self.taken

    def abandon(self) -> bool:
        """The asker's side: whether it gave up in time (False once the loop took it)."""
        with self.lock:
            self.abandoned = not self.taken
            return self.abandoned


class WorldService:
    def __init__(
        self,
        world: World,
        bus: Bus,
        prefix: str = "alex",
        clock: Clock = "realtime",
        seed: int = 0,
        episode_ticks: int = 1200,
        deadline_s: float = 2.0,
        autostart: bool = True,
        beat: Callable[[], object] | None = None,
        silent_s: float = SILENT_S,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.world, self.bus, self.prefix, self.clock = world, bus, prefix, clock
        self.silent_s, self.now = silent_s, now
        self.seed, self.episode_ticks, self.deadline_s = seed, episode_ticks, deadline_s
        self.rejections = Rejections(log)
        self.beat = beat or (lambda: None)  # every turn of the main loop (a heartbeat)
        self.effectors: set[str] = set()
        self.sensors: set[str] = set()
        self.alive: set[str] = set()
        self.commands: dict[str, PhysicsCommand] = {}
        self.heard: dict[str, float] = {}  # effector -> now() of its last command
        self.silenced: set[str] = set()  # effectors held at their safe default for silence
        self.silences = 0  # how often an effector fell silent (counted once per silence)
        self.safe_defaults: dict[str, float] = {}
        self.tick, self.episode = 0, 0
        self.paused = not autostart
        self.ended = False
        self.autostart = autostart
        self.state: WorldState | None = None
        # until a reset says otherwise: an episode that tells its story, ending at the shut
        # door when no door motor can open it, or once the rover is stuck (a watched system
        # then starts the next seed instead of ramming the door for the rest of the episode)
        self.end_rule: EndRule | None = None
        self.nudges = 0.0  # a reset's nudge rate (services/world/nudge.py)
        self.truths: list = []  # this episode's ground truths, for the end rule
        self._cond = threading.Condition()
        self._requests: queue.Queue[_Pending] = queue.Queue()
        self._stopped = threading.Event()  # the loop has ended: no request will be served

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    # bus side (Zenoh threads) ------------------------------------------------

    def start(self) -> WorldService:
        self.bus.subscribe_liveliness(self._key("device/*"), self._on_device, history=True)
        subscribe_typed(
            self.bus,
            self._key("world/command/*"),
            self._on_command,
            self.rejections,
            prefix=self.prefix,
        )
        self.bus.declare_queryable(self._key("world/control"), self._on_control)
        self.bus.declare_queryable(self._key("world/stats"), lambda _k, _p: encode(self.stats()))
        self._reset(self.seed)
        # once there is a layout: a query before the first reset used to raise in its handler
        self.bus.declare_queryable(
            self._key("world/layout"),
            lambda _k, _p: encode(
                layout_message(self.world.layout, self.episode, self.world.cfg.obstacles)
            ),
        )
        self.bus.declare_token(self._key("service/world"))
        return self

    def stats(self) -> WorldStats:
        with self._cond:
            silent = tuple(sorted(self.silenced))
        return WorldStats(
            rejected=self.rejections.count.value,
            callback_errors=self.bus.callback_errors,
            silences=self.silences,
            silent=silent,
        )

    def _on_device(self, device_key: str, alive: bool) -> None:
        device = device_key.rsplit("/", 1)[1]
        with self._cond:
            if alive:
                self.alive.add(device)
            else:
                self.alive.discard(device)
                self.sensors.discard(device)
                self.silenced.discard(device)
                if device in self.effectors:  # its watchdog died with it: stop its motor
                    self.effectors.discard(device)
                    self.commands[device] = PhysicsCommand(
                        value=self.safe_defaults.get(device, 0.0), origin="none"
                    )
            self._cond.notify_all()
        if alive:
            threading.Thread(target=self._describe, args=(device,), daemon=True).start()

    def _describe(self, device: str) -> None:
        description = describe(
            self.bus,
            self.prefix,
            device,
            self.rejections,
            still_wanted=lambda: device in self.alive,
        )
        if description is None:
            return
        with self._cond:
            if device in self.alive:
                target = self.effectors if description.kind == "effector" else self.sensors
                target.add(device)
                if description.safe_default is not None:
                    self.safe_defaults[device] = description.safe_default
        log.info("%s %s joined", description.kind, device)

    def _on_command(self, command_key: str, command: WireModel) -> None:
        assert isinstance(command, PhysicsCommand)
        effector = command_key.rsplit("/", 1)[1]
        if self.rejections.from_the_future(command_key, command.tick, self.tick):
            return  # kept, it would outrank every real command until a reset
        with self._cond:
            held = self.commands.get(effector)
            if (
                held is not None
                and None not in (held.tick, command.tick)
                and command.tick < held.tick
            ):
                return  # an older tick's command arriving late: the newer one stands
            self.commands[effector] = command
            self.heard[effector] = self.now()
            if effector in self.silenced:
                self.silenced.discard(effector)
                log.info("effector %s speaks again", effector)
            self._cond.notify_all()

    def _on_control(self, _key: str, payload: bytes | None) -> bytes | None:
        request = decode_request(
            self._key("world/control"), payload or b"", WorldControl, self.rejections, self.prefix
        )
        assert isinstance(request, WorldControl)
        if request.command == "reset" and request.start is not None:
            self._check_start(request)
        pending = _Pending(request)
        self._requests.put(pending)
        with self._cond:
            self._cond.notify_all()
        give_up_at = time.monotonic() + REQUEST_TIMEOUT_S
        while True:
            try:  # in slices: a world that stops must not hold its exit on this callback
                answer = pending.reply.get(timeout=0.1)
            except queue.Empty:
                pass
            else:
                if isinstance(answer, Exception):  # the loop failed it (and counted it)
                    raise QueryRejected(f"{request.command!r} failed: {answer}")
                return encode(answer)
            stopped = self._stopped.is_set()
            if (stopped or time.monotonic() >= give_up_at) and pending.abandon():
                raise QueryRejected(
                    "the world is stopping"
                    if stopped
                    else f"the world did not serve {request.command!r} in {REQUEST_TIMEOUT_S:g} s"
                )
            if stopped and pending.reply.empty():  # taken, and the loop ended without answer
                raise QueryRejected(f"the world stopped while serving {request.command!r}")
            # else the loop has taken it: its answer is on its way

    def _check_start(self, request: WorldControl) -> None:
        """A reset's start pose must leave the rover room on the seed's arena, or the
        asker hears why (and the loop never sees it)."""
        seed = self.seed if request.seed is None else request.seed
        start = request.start
        layout = generate_layout(seed)
        gap = min_gap(layout, start.x, start.y)
        x0, y0, x1, y1 = layout.bounds
        if not (x0 < start.x < x1 and y0 < start.y < y1) or gap < ROVER_RADIUS:
            err = ValueError(
                f"start ({start.x:g}, {start.y:g}): the rover needs "
                f"{ROVER_RADIUS:g} m of room inside the arena of seed {seed}, "
                f"it has {gap:.3f}"
            )
            self.rejections.reject(self._key("world/control"), err)
            raise QueryRejected(str(err))

    # loop side (the main thread owns PyBullet) -------------------------------

    def status(self) -> WorldStatus:
        with self._cond:
            return WorldStatus(
                episode=self.episode,
                seed=self.seed,
                tick=self.tick,
                episode_tick=self.world.tick,
                paused=self.paused,
                ended=self.ended,
                clock=self.clock,
                effectors=tuple(sorted(self.effectors)),
                sensors=tuple(sorted(self.sensors)),
            )

    def _serve_requests(self) -> None:
        while True:
            try:
                pending = self._requests.get_nowait()
            except queue.Empty:
                return
            if not pending.take():
                continue  # its asker has been told it was not served
            try:  # no request may raise in the loop: it would end the world
                pending.reply.put(self._serve(pending.request))
            except Exception as err:  # counted, logged and answered: the world goes on
                self.rejections.reject(self._key("world/control"), err)
                pending.reply.put(err)

    def _serve(self, request: WorldControl) -> WorldStatus:
        if request.command == "reset":
            if request.max_ticks is not None:
                self.episode_ticks = request.max_ticks
            self.end_rule = EndRule(
                request.end_at_door, request.end_stuck_ticks, request.end_stuck_m
            )
            self.nudges = request.nudges
            start = (
                None
                if request.start is None
                else (request.start.x, request.start.y, request.start.yaw)
            )
            self._reset(self.seed if request.seed is None else request.seed, start)
            self.paused = False
        elif request.command in ("pause", "resume"):
            self.paused = request.command == "pause"
        return self.status()

    def _reset(self, seed: int, start: tuple[float, float, float] | None = None) -> None:
        with self._cond:
            self.commands.clear()
        self.world.set_door_motor("door" in self.alive)
        self.state = self.world.reset(seed, start, self.nudges)
        self.seed, self.ended = seed, False  # once drawn: a reset that failed keeps the old
        self.truths = [self.state.truth]
        if self.tick or self.episode:
            self.episode += 1
        self.tick += 1
        publish(
            self.bus,
            self._key("world/layout"),
            layout_message(self.world.layout, self.episode, self.world.cfg.obstacles),
        )
        log.info("episode %d: seed %d", self.episode, seed)

    def run(self, stop: threading.Event, control_hz: int = 20) -> None:
        try:
            self._run(stop, control_hz)
        finally:
            self._stopped.set()  # a control query still waiting is answered at once

    def _run(self, stop: threading.Event, control_hz: int) -> None:
        period, next_at = 1.0 / control_hz, time.monotonic()
        published, deadline = -1, 0.0
        while not stop.is_set():
            self.beat()
            self._serve_requests()
            if self.paused:
                with self._cond:
                    self._cond.wait(0.1)
                next_at = time.monotonic()
                deadline = next_at + self.deadline_s  # a resumed tick waits its effectors anew
                continue
            if published != self.tick:
                self._publish_tick()
                published = self.tick
                deadline = time.monotonic() + self.deadline_s  # once per tick: a control
                # query that interrupts the wait must not restart it
            if self.clock == "lockstep":
                self._await_commands(self.tick, stop, deadline)
            else:
                next_at = self._next_tick_at(next_at, period, time.monotonic())
                stop.wait(max(0.0, next_at - time.monotonic()))
            self._step()

    @staticmethod
    def _next_tick_at(last: float, period: float, now: float) -> float:
        """Real time: when the next tick is due. A world that fell behind by more than a
        period (stopped, starved of CPU) goes on from now: it would otherwise rush
        through every tick it missed at full speed, the rover's physics with it."""
        due = last + period
        return now if due < now - period else due

    def _publish_tick(self) -> None:
        state, tick = self.state, self.tick
        assert state is not None
        publish(self.bus, self._key("world/raw/rover"), readings_message(state, tick))
        publish(
            self.bus, self._key("world/truth"), truth_message(state, tick, self.episode, self.seed)
        )
        publish(
            self.bus,
            self._key("world/tick"),
            WorldTick(tick=tick, sim_time=state.sim_time, episode=self.episode, clock=self.clock),
        )
        if "camera" in self.alive:  # last: the others' subscribers work while it renders
            frame = self.world.render_camera()
            header = FrameHeader(
                tick=tick,
                sim_time=state.sim_time,
                height=frame.shape[0],
                width=frame.shape[1],
                channels=frame.shape[2],
            )
            self.bus.put(self._key("world/raw/camera"), encode_frame(header, frame))

    def _await_commands(self, tick: int, stop: threading.Event, deadline: float) -> None:
        with self._cond:
            while not stop.is_set() and self._requests.empty():
                missing = [
                    e
                    for e in self.effectors
                    if (c := self.commands.get(e)) is None or c.tick != tick
                ]
                remaining = deadline - time.monotonic()
                if not missing or remaining <= 0:
                    if missing:
                        log.debug("tick %d: no command from %s", tick, ", ".join(missing))
                    return
                self._cond.wait(min(remaining, 0.1))  # slices: a stop is seen promptly

    def _step(self) -> None:
        if not self._requests.empty():
            return  # a reset or pause came in while waiting: serve it before stepping
        self.world.set_door_motor("door" in self.alive)
        with self._cond:
            commands = {name: c.value for name, c in self.commands.items()}
            for name in self._silent_effectors():
                commands[name] = self.safe_defaults.get(name, 0.0)
        self.state = self.world.step(commands)
        self.tick += 1
        self.truths.append(self.state.truth)
        reason = (
            "complete"
            if self.state.truth.complete
            else "length"
            if self.world.tick >= self.episode_ticks
            else self.ending().reason(self.truths)
        )
        if reason is not None:
            self._end_episode(reason)

    def _silent_effectors(self) -> list[str]:
        """Live effectors whose last command is older than `silent_s` (under `_cond`):
        each is stepped at its safe default; the first step of a silence is logged."""
        now, out = self.now(), []
        for name in self.effectors:
            if name in self.commands and now - self.heard.get(name, now) > self.silent_s:
                out.append(name)
                if name not in self.silenced:
                    self.silenced.add(name)
                    self.silences += 1
                    log.warning(
                        "effector %s silent for %.1f s: at its safe default until it speaks",
                        name,
                        now - self.heard[name],
                    )
        return out

    def ending(self) -> EndRule:
        """The end rule of the running episode: a reset's, or the watched system's."""
        if self.end_rule is not None:
            return self.end_rule
        stuck_ticks = round(STUCK_S * self.world.cfg.control_hz)
        return EndRule(at_door="door" not in self.alive, stuck_ticks=stuck_ticks)

    def _end_episode(self, reason: str) -> None:
        assert self.state is not None
        self._publish_tick()
        log.info("episode %d ends (%s) after %.1f s", self.episode, reason, self.state.sim_time)
        if self.clock == "realtime" and self.autostart:
            self._reset(self.seed + 1 if self.seed < MAX_SEED else 0)  # seeds stay in range
        else:
            with self._cond:
                self.paused, self.ended = True, True
                self._cond.notify_all()
