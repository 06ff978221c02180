"""The virtual tutor on the bus: demonstrates through `alex/tutor/<effector>`.

It reads privileged ground truth (`world/truth`, `world/layout`) and answers every
world tick with one message per effector it teaches, so lock-step learners never
wait on it: the planner's command while it demonstrates, `None` while silent.

Modes (`alex/run/tutor` query): `demonstrate` (always), `silent` (never), and
`corrective` (silent, but takes over for `takeover_ticks` when the learners' actions
disagree with the planner's for `takeover_after` ticks in a row, or on a collision;
those ticks are demonstrations: whenever the tutor acts, the agents learn).
`alex/run/tutor/stats` (query): its rejection count and stale learner actions.
Its liveliness token `alex/tutor/<effector>` says a learner of that effector may wait
for it; the door's is declared only while a door device (`alex/device/door`) is alive.
"""

from __future__ import annotations

import logging
import threading

from alex_platform.bus import Bus, Handle
from alex_platform.messaging import (
    Rejections,
    decode_request,
    publish,
    query_typed,
    subscribe_typed,
)
from schemas.actions import Action, TutorAction
from schemas.base import WireModel
from schemas.keyspace import encode, key
from schemas.run import TutorControl, TutorMode, TutorStats, TutorStatus
from schemas.world import WorldLayout, WorldTruth
from services.tutor.coach import WATCHED, Coach
from services.tutor.planner import TutorCommand, VirtualTutor
from services.world.messages import layout_from_message

log = logging.getLogger(__name__)
EFFECTORS = ("left-wheel", "right-wheel", "door")
DOOR = "door"  # the effector taught only while its device lives


class TutorService:
    def __init__(
        self,
        bus: Bus,
        prefix: str = "alex",
        mode: TutorMode = "demonstrate",
        takeover_after: int = 5,
        takeover_ticks: int = 20,
    ) -> None:
        self.bus, self.prefix = bus, prefix
        self.coach = Coach(mode, takeover_after, takeover_ticks)
        self.rejections = Rejections(log)
        self.planner: VirtualTutor | None = None
        self.seed: int | None = None
        self.episode = -1
        self.answered = -1  # the last tick answered in this episode
        self.learned: dict[str, float | None] = {}
        self.learned_tick: dict[str, int | None] = {}  # the tick each learned value is for
        self.stale_action_ticks = 0
        self.status = TutorStatus(
            tick=0, episode=0, mode=mode, phase="idle", finished=False, demonstrating=False
        )
        self._early_truth: WorldTruth | None = None
        self._lock = threading.Lock()
        self._door_token: Handle | None = None

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    def start(self) -> TutorService:
        subscribe_typed(
            self.bus,
            self._key("world/layout"),
            self._on_layout,
            self.rejections,
            prefix=self.prefix,
        )
        subscribe_typed(
            self.bus, self._key("world/truth"), self._on_truth, self.rejections, prefix=self.prefix
        )
        subscribe_typed(
            self.bus, self._key("action/*"), self._on_action, self.rejections, prefix=self.prefix
        )
        self.bus.declare_queryable(self._key("run/tutor"), self._on_control)
        self.bus.declare_queryable(
            self._key("run/tutor/stats"), lambda _k, _p: encode(self.stats())
        )
        for effector in EFFECTORS:
            if effector != DOOR:
                self.bus.declare_token(self._key("tutor/{effector}", effector=effector))
        self.bus.subscribe_liveliness(
            self._key("device/{device}", device=DOOR), self._on_door_device, history=True
        )
        layouts = query_typed(
            self.bus, self._key("world/layout"), prefix=self.prefix, rejections=self.rejections
        )  # the world's current layout
        for layout in layouts:
            self._on_layout("", layout, only_if_none=True)
        self.bus.declare_token(self._key("service/tutor"))  # ready: a runner may reset now
        return self

    def _on_door_device(self, _key: str, alive: bool) -> None:
        with self._lock:
            token, self._door_token = self._door_token, None
            if alive:
                self._door_token = token or self.bus.declare_token(
                    self._key("tutor/{effector}", effector=DOOR)
                )
            elif token is not None:
                token.close()

    def stats(self) -> TutorStats:
        return TutorStats(
            rejected=self.rejections.count.value, stale_action_ticks=self.stale_action_ticks
        )

    def _on_control(self, _key: str, payload: bytes | None) -> bytes | None:
        request = decode_request(
            self._key("run/tutor"), payload or b"{}", TutorControl, self.rejections, self.prefix
        )
        assert isinstance(request, TutorControl)
        with self._lock:
            coach = self.coach
            coach.mode = request.mode or coach.mode
            coach.takeover_after = request.takeover_after or coach.takeover_after
            coach.takeover_ticks = request.takeover_ticks or coach.takeover_ticks
            coach.new_episode()
            self.status = self.status.model_copy(update={"mode": coach.mode})
            return encode(self.status)

    def _on_layout(self, _key: str, message: WireModel, only_if_none: bool = False) -> None:
        """A new episode's layout. `only_if_none`: the reply to the start-up query, which a
        layout published meanwhile (a reset) has overtaken if one has arrived."""
        assert isinstance(message, WorldLayout)
        with self._lock:
            if only_if_none and self.planner is not None:
                return
            self.planner = VirtualTutor(layout_from_message(message))
            self.seed, self.episode = message.seed, message.episode
            self.coach.new_episode()
            self.answered = -1
            early, self._early_truth = self._early_truth, None
            if early is not None and (early.seed, early.episode) != (self.seed, self.episode):
                early = None
        if early is not None:
            self._on_truth("", early)  # its tick was waiting for us: answer it now

    def _on_action(self, action_key: str, message: WireModel) -> None:
        assert isinstance(message, Action)
        with self._lock:
            effector = action_key.rsplit("/", 1)[1]
            self.learned[effector], self.learned_tick[effector] = message.value, message.tick

    def _stale(self, tick: int) -> bool:
        """Whether a watched learner's latest action is for another tick than `tick`
        (lock-step: the learners tag each action with the tick they acted on)."""
        return any(self.learned_tick.get(e, tick) not in (None, tick) for e in WATCHED)

    def _on_truth(self, _key: str, truth: WireModel) -> None:
        assert isinstance(truth, WorldTruth)
        with self._lock:
            if self.planner is None or (truth.seed, truth.episode) != (self.seed, self.episode):
                # callbacks of different keys are not ordered: the new episode's first
                # truth can come before its layout; answer it when the layout comes
                self._early_truth = truth
                return
            if truth.tick <= self.answered:
                return  # a replayed early truth overtaken by its successor: too late
            previous, self.answered = self.answered, truth.tick  # coach.last's tick
            try:
                command = self.planner.act(truth)
            except Exception:  # noqa: BLE001 - the learners must not wait on a broken tutor
                log.exception("planner failed at tick %d; silent this tick", truth.tick)
                command = TutorCommand(left=None, right=None, door=None, phase="error")
            coach = self.coach
            teach = coach.decide(command, self.planner.finished, truth.in_collision, self.learned)
            if coach.compared and self._stale(previous):
                self.stale_action_ticks += 1  # it compared with what it had
            values = {
                "left-wheel": command.left,
                "right-wheel": command.right,
                "door": command.door,
            }
            self.status = TutorStatus(
                tick=truth.tick,
                episode=truth.episode,
                mode=coach.mode,
                phase=command.phase,
                finished=self.planner.finished,
                demonstrating=teach,
                takeovers=coach.takeovers,
                demonstrated_ticks=coach.demonstrated,
                stale_action_ticks=self.stale_action_ticks,
            )
            status = self.status
        for effector in EFFECTORS:
            value = values[effector] if teach else None
            publish(
                self.bus,
                self._key("tutor/{effector}", effector=effector),
                TutorAction(value=value, tick=truth.tick),
            )
        publish(self.bus, self._key("run/tutor/status"), status)
