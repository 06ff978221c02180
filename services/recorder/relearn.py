"""`alex relearn`: build a learner from a recording alone, offline.

The recorded signals, tutor messages, world ticks, liveliness and descriptions are fed,
in the order they were recorded and on the recording's log time as the clock, into a
`LearnerService` (services/learner/service.py) through the very callbacks its bus calls
and the very lock-step decision (`step`) its live loop makes, over an in-memory bus
nobody listens to. So with the config the live learner had, a lock-step session gives
the store the live learner wrote, agent for agent and bound for bound
(`stores.compare_stores` says where two stores differ).

The learner exists from the moment its liveliness token (`learner/<effector>`) joins in
the recording: it then knows the devices and the tutor alive at that moment, as the live
one learns them from liveliness history; it stops when the token leaves and carries on
(the same learner, as from its store) when it joins again. A recording that starts with
the learner already alive misses what it learnt before: `Relearnt.warnings` says so. The
action range is the effector's recorded description. Only lock-step sessions are
reproduced tick for tick: a real-time learner acts on its own timer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from alex_agent.config import AlexConfig
from alex_agent.learner import Alex
from alex_platform.memory_bus import MemoryBus
from schemas.actions import TutorAction
from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.keyspace import decode, key
from schemas.signals import DeviceSample
from schemas.world import FUTURE_TICKS, WorldTick
from services.learner.service import LearnerService
from services.recorder.mcap_file import LIVELINESS, Contents, LivelinessChange, Record, read


class RelearnError(Exception):
    """The recording cannot give this learner (no such effector, no description)."""


@dataclass
class Relearnt:
    contents: Contents
    ticks: int = 0
    demonstrations: int = 0
    agents: int = 0
    signals: tuple[str, ...] = ()
    rejected: int = 0
    late_ticks: int = 0
    skipped: int = 0  # records that failed their key's model
    warnings: list[str] = field(default_factory=list)

    def line(self) -> str:
        return (
            f"{self.ticks} ticks acted on, {self.demonstrations} demonstrations, "
            f"{self.agents} agents over {len(self.signals)} signals; {self.rejected} "
            f"rejected, {self.late_ticks} ticks released at a deadline, {self.skipped} "
            "records skipped (invalid)"
        )


def effector_range(
    paths: list[Path], effector: str
) -> tuple[tuple[float, float], Contents, Contents]:
    """The action range the effector described in the first recording that has it, the
    first recording's contents (its prefix and the tokens alive at its start) and that
    one's."""
    first = None
    for path in paths:
        found = _effector_range(path, effector)
        first = first or found[1]
        if found[0] is not None:
            return found[0], first, found[1]
    assert first is not None
    raise RelearnError(
        f"{', '.join(map(str, paths))}: no description of an effector {effector!r} in the "
        f"recording (effectors described: {', '.join(effectors_described(paths)) or 'none'})"
    )


def _effector_range(path: Path, effector: str) -> tuple[tuple[float, float] | None, Contents]:
    contents = Contents(path)
    for record in read(path, contents):
        if record.topic == key("device/{device}/describe", contents.prefix, device=effector):
            try:
                description = decode(record.topic, record.data, contents.prefix)
            except MessageError:
                continue
            if isinstance(description, DeviceDescription) and description.kind == "effector":
                assert description.action_min is not None and description.action_max is not None
                return (description.action_min, description.action_max), contents
    return None, contents


def effectors_described(paths: list[Path]) -> list[str]:
    found = []
    for path in paths:
        for record in read(path):
            if record.topic.endswith("/describe") and b'"effector"' in record.data:
                found.append(record.topic.split("/")[-2])
    return sorted(set(found))


class _Feed:
    """The recording, fed into a learner service as its bus would have."""

    def __init__(
        self,
        alex: Alex,
        effector: str,
        prefix: str,
        deadline_s: float,
        tutor_deadline_s: float,
        result: Relearnt,
    ) -> None:
        self.alex, self.effector, self.prefix = alex, effector, prefix
        self.deadline_s, self.tutor_deadline_s = deadline_s, tutor_deadline_s
        self.result = result
        self.now = 0.0  # the clock: the current record's log time, in seconds
        self.alive: set[str] = set()  # tokens alive in the recording
        self.descriptions: dict[str, DeviceDescription] = {}
        self.service: LearnerService | None = None
        self.learner_token = key("learner/{effector}", prefix, effector=effector)
        self.tutor_token = key("tutor/{effector}", prefix, effector=effector)
        self.device_prefix = key("device/", prefix)
        self.records = 0
        # samples and tutor messages heard by the recorder before the world's tick that
        # preceded them (it hears each publisher on its own path through the router);
        # the live learner heard them after it, so they wait for it here
        self.early: list[tuple[str, DeviceSample | TutorAction]] = []

    def _start(self) -> None:
        service = LearnerService(
            self.alex,
            MemoryBus(),
            self.effector,
            self.prefix,
            "lockstep",
            self.deadline_s,
            tutor_deadline_s=self.tutor_deadline_s,
            now=lambda: self.now,
        )
        self.service = service
        for token in sorted(self.alive):  # what liveliness history tells a new learner
            self._token(token, True)

    def _ahead(self, tick: int | None) -> bool:
        """Whether a message of `tick` is further ahead of the world than a live
        learner takes (``Rejections.from_the_future``)."""
        world = None if self.service is None else self.service.world_tick
        return tick is not None and world is not None and tick > world + FUTURE_TICKS

    def _deliver(self, topic: str, message: DeviceSample | TutorAction) -> None:
        assert self.service is not None
        if isinstance(message, DeviceSample):
            self.service.on_sample(topic, message)
        else:
            self.service.on_tutor(topic, message)

    def _release_early(self) -> None:
        waiting, self.early = self.early, []
        for topic, message in waiting:
            if self._ahead(message.tick):
                self.early.append((topic, message))
            else:
                self._deliver(topic, message)

    def stop(self) -> None:
        if self.service is not None:  # what never caught up is judged as it stands
            for topic, message in self.early:
                self._deliver(topic, message)
        self.early = []
        service, self.service = self.service, None
        if service is not None:
            self.result.rejected += service.rejections.count.value
            self.result.late_ticks += service.late_signal_ticks + service.late_tutor_ticks

    def _token(self, token: str, alive: bool) -> None:
        service = self.service
        if service is None:
            return
        if token == self.tutor_token:
            service.on_tutor_presence(token, alive)
        elif token.startswith(self.device_prefix) and "/" not in token[len(self.device_prefix) :]:
            device = token[len(self.device_prefix) :]
            if not alive:
                service.device_left(device)
                return
            service.device_joined(device)
            if device in self.descriptions:
                service.described(device, self.descriptions[device])

    def drain(self) -> None:
        if self.service is not None:
            while self.service.step() is not None:
                self.result.ticks += 1

    def feed(self, record: Record) -> None:
        self.now = record.log_time / 1e9
        self.drain()  # the ticks whose deadline passed before this record arrived
        if record.topic == LIVELINESS:
            self._liveliness(record)
        else:
            self._message(record)
        self.drain()

    def _liveliness(self, record: Record) -> None:
        try:
            change = LivelinessChange.model_validate_json(record.data)
        except ValueError:
            self.result.skipped += 1
            return
        token, alive = change.key, change.alive
        if alive and token in self.alive:
            return  # the next recording of a series: its tokens alive at the start again
        if alive:
            self.alive.add(token)
        else:
            self.alive.discard(token)
        if token == self.learner_token:
            if alive and self.service is None:
                self._start()
            elif not alive:
                self.stop()
            return
        self._token(token, alive)

    def _message(self, record: Record) -> None:
        self.records += 1
        topic = record.topic
        if topic.endswith("/raw/camera"):
            return
        try:
            message = decode(topic, record.data, self.prefix)
        except MessageError:
            self.result.skipped += 1
            return
        service = self.service
        if isinstance(message, DeviceDescription):
            known = self.descriptions.get(message.id)
            self.descriptions[message.id] = message
            token = key("device/{device}", self.prefix, device=message.id)
            if known == message and service is not None and message.id in service.sensors:
                return  # asked again by the next recording of a series: nothing new
            if service is not None and token in self.alive:
                service.described(message.id, message)
            return
        if service is None:
            return
        if isinstance(message, DeviceSample) or (
            isinstance(message, TutorAction) and topic == self.tutor_token
        ):
            if self._ahead(message.tick):
                self.early.append((topic, message))
            else:
                self._deliver(topic, message)
        elif isinstance(message, WorldTick):
            service.on_world_tick(topic, message)
            self._release_early()


def relearn(
    paths: Path | list[Path],
    effector: str,
    config: AlexConfig,
    out: Path,
    deadline_s: float = 0.5,
    tutor_deadline_s: float = 1.5,
) -> Relearnt:
    """Feed the recording(s) at `paths`, one after the other (the stages of one
    experiment), into a new learner of `effector` with `config`, stored at `out` (which
    must not exist yet). `Relearnt.contents` is the last file read: a cut file ends the
    series there."""
    paths = [paths] if isinstance(paths, Path) else list(paths)
    if out.exists():
        raise RelearnError(f"{out} exists: remove it, or give another --out")
    action_range, found, _ = effector_range(paths, effector)
    result = Relearnt(Contents(paths[0]))
    if key("learner/{effector}", found.prefix, effector=effector) in found.alive_at_start:
        result.warnings.append(
            f"{effector}'s learner was alive when the recording began: what it learnt "
            "before is not in the recording"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    alex = Alex(action_range=action_range, config=config, store=out)
    try:
        _feed_all(paths, _Feed(alex, effector, found.prefix, deadline_s, tutor_deadline_s, result))
    finally:
        alex.close()
    c = alex.counters
    result.demonstrations = c.demonstrations
    result.agents = alex.n_agents
    result.signals = tuple(s.id for s in alex.signals)
    return result


def _feed_all(paths: list[Path], feed: _Feed) -> None:
    result = feed.result
    for path in paths:
        result.contents = Contents(path)
        for record in read(path, result.contents):
            feed.feed(record)
        if result.contents.problem:
            break
    feed.stop()
    if not feed.records:
        result.warnings.append("the recording holds no messages")


@dataclass
class Tape:
    """What a learner was asked, tick by tick: the observation and the tutor's value
    (None: silent), and the index of the recording it came from; and each signal it was
    told of (id, declared min, max) with the number of ticks before it."""

    action_range: tuple[float, float]
    ticks: list[tuple[dict[str, float], float | None, int]]
    result: Relearnt
    declared: list[tuple[int, str, float | None, float | None]] = field(default_factory=list)

    def replay(self, alex: Alex) -> None:
        """Teach `alex` what the taped learner was taught, in the same order."""
        pending = iter(self.declared)
        declaration = next(pending, None)
        for i, (observation, value, _) in enumerate(self.ticks):
            while declaration is not None and declaration[0] <= i:
                alex.declare_signal(*declaration[1:])
                declaration = next(pending, None)
            alex.step(observation, value)


class _Taping(Alex):
    """A learner that keeps every question the service asks it."""

    def __init__(self, action_range: tuple[float, float]) -> None:
        super().__init__(action_range=action_range)
        self.tape: list[tuple[dict[str, float], float | None, int]] = []
        self.declared: list[tuple[int, str, float | None, float | None]] = []
        self.file = 0

    def declare_signal(self, signal_id, min=None, max=None):  # type: ignore[no-untyped-def]  # noqa: A002
        self.declared.append((len(self.tape), signal_id, min, max))
        super().declare_signal(signal_id, min, max)

    def propose(self, observation, tutor_action=None):  # type: ignore[no-untyped-def]
        self.tape.append((dict(observation), tutor_action, self.file))
        return super().propose(observation, tutor_action)


def tape(paths: list[Path], effector: str) -> Tape:
    """Every observation and tutor value the learner of `effector` was given over the
    recordings, through the same service and barrier as `relearn` (what it learns from
    them does not change them: the barrier decides what it sees)."""
    action_range, found, _ = effector_range(paths, effector)
    alex = _Taping(action_range)
    result = Relearnt(Contents(paths[0]))
    feed = _Feed(alex, effector, found.prefix, 0.5, 1.5, result)
    for index, path in enumerate(paths):
        alex.file = index
        result.contents = Contents(path)
        for record in read(path, result.contents):
            feed.feed(record)
        if result.contents.problem:
            break
    feed.stop()
    return Tape(action_range, alex.tape, result, alex.declared)
