"""The virtual tutor on the bus: demonstrates through `alex/tutor/<effector>`.

It reads privileged ground truth (`world/truth`, `world/layout`) and answers every
world tick with one message per effector it teaches, so lock-step learners never
wait on it: the planner's command while it demonstrates, `None` while silent.

Modes (`alex/run/tutor` query): `demonstrate` (always), `silent` (never), and
`corrective` (silent, but takes over for `takeover_ticks` when the learners' actions
disagree with the planner's for `takeover_after` ticks in a row, or on a collision;
those ticks are demonstrations: whenever the tutor acts, the agents learn).
"""

from __future__ import annotations

import logging
import threading

from schemas.actions import Action, TutorAction
from schemas.base import MessageError, WireModel
from schemas.keyspace import decode, encode, key
from schemas.run import TutorControl, TutorMode, TutorStatus
from schemas.world import WorldLayout, WorldTruth
from services.common.bus import Bus
from services.common.messaging import Rejections, publish, subscribe_typed
from services.tutor.planner import TutorCommand, VirtualTutor
from services.world.wire import layout_from_message

log = logging.getLogger(__name__)
EFFECTORS = ("left-wheel", "right-wheel", "door")
TOLERANCE = {"left-wheel": 10.0, "right-wheel": 10.0, "door": 0.05}  # 5 % of each range


class TutorService:
    def __init__(self, bus: Bus, prefix: str = "alex", mode: TutorMode = "demonstrate",
                 takeover_after: int = 5, takeover_ticks: int = 20) -> None:
        self.bus, self.prefix, self.mode = bus, prefix, mode
        self.takeover_after, self.takeover_ticks = takeover_after, takeover_ticks
        self.rejections = Rejections(log)
        self.planner: VirtualTutor | None = None
        self.seed: int | None = None
        self.learned: dict[str, float | None] = {}
        self.last_taught: TutorCommand | None = None
        self.disagreements = 0
        self.takeover_left = 0
        self.takeovers = 0
        self.demonstrated = 0
        self.status = TutorStatus(tick=0, episode=0, mode=mode, phase="idle", finished=False,
                                  demonstrating=False)
        self._lock = threading.Lock()

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    def start(self) -> TutorService:
        subscribe_typed(self.bus, self._key("world/layout"), self._on_layout, self.rejections,
                        prefix=self.prefix)
        subscribe_typed(self.bus, self._key("world/truth"), self._on_truth, self.rejections,
                        prefix=self.prefix)
        subscribe_typed(self.bus, self._key("action/*"), self._on_action, self.rejections,
                        prefix=self.prefix)
        self.bus.declare_queryable(self._key("run/tutor"), self._on_control)
        for effector in EFFECTORS:
            self.bus.declare_token(self._key("tutor/{effector}", effector=effector))
        self.bus.declare_token(self._key("service/tutor"))
        for reply in self.bus.get(self._key("world/layout")):
            try:
                self._on_layout(reply.key, decode(reply.key, reply.payload, self.prefix))
            except MessageError as err:
                self.rejections.reject(reply.key, err)
        return self

    def _on_control(self, _key: str, payload: bytes | None) -> bytes:
        request = decode(self._key("run/tutor"), payload or b"{}", self.prefix,
                         model=TutorControl)
        assert isinstance(request, TutorControl)
        with self._lock:
            self.mode = request.mode or self.mode
            self.takeover_after = request.takeover_after or self.takeover_after
            self.takeover_ticks = request.takeover_ticks or self.takeover_ticks
            self.takeover_left = self.disagreements = 0
            self.status = self.status.model_copy(update={"mode": self.mode})
            return encode(self.status)

    def _on_layout(self, _key: str, message: WireModel) -> None:
        assert isinstance(message, WorldLayout)
        with self._lock:
            self.planner = VirtualTutor(layout_from_message(message))
            self.seed = message.seed
            self.takeover_left = self.disagreements = 0
            self.last_taught = None

    def _on_action(self, action_key: str, message: WireModel) -> None:
        assert isinstance(message, Action)
        with self._lock:
            self.learned[action_key.rsplit("/", 1)[1]] = message.value

    def _on_truth(self, _key: str, truth: WireModel) -> None:
        assert isinstance(truth, WorldTruth)
        with self._lock:
            if self.planner is None or truth.seed != self.seed:
                return
            command = self.planner.act(truth)
            teach = self._should_teach(command, truth)
            if teach:
                self.demonstrated += 1
            values = {"left-wheel": command.left, "right-wheel": command.right,
                      "door": command.door}
            self.last_taught = command
            self.status = TutorStatus(
                tick=truth.tick, episode=truth.episode, mode=self.mode, phase=command.phase,
                finished=self.planner.finished, demonstrating=teach, takeovers=self.takeovers,
                demonstrated_ticks=self.demonstrated)
            status = self.status
        for effector in EFFECTORS:
            value = values[effector] if teach else None
            publish(self.bus, self._key("tutor/{effector}", effector=effector),
                    TutorAction(value=value, tick=truth.tick))
        publish(self.bus, self._key("run/tutor/status"), status)

    def _should_teach(self, command: TutorCommand, truth: WorldTruth) -> bool:
        if self.planner is not None and self.planner.finished:
            return False  # end the demonstration the moment the task is done: no idling
        if self.mode == "demonstrate":
            return True
        if self.mode == "silent":
            return False
        if self.takeover_left > 0:
            self.takeover_left -= 1
            return True
        if self._disagrees(command):
            self.disagreements += 1
        else:
            self.disagreements = 0
        if truth.in_collision or self.disagreements >= self.takeover_after:
            self.takeovers += 1
            self.takeover_left, self.disagreements = self.takeover_ticks - 1, 0
            return True
        return False

    def _disagrees(self, command: TutorCommand) -> bool:
        """The learners' last actions against what the planner would have done then."""
        previous = self.last_taught
        if previous is None:
            return False
        wanted = {"left-wheel": previous.left, "right-wheel": previous.right}
        for effector, value in wanted.items():
            got = self.learned.get(effector)
            if value is not None and (got is None or abs(got - value) > TOLERANCE[effector]):
                return True
        return False
