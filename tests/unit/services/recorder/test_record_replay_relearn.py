"""Record, replay and relearn on the in-memory bus: a live learner taught in lock-step is
recorded; the recording replays the same messages, and relearns the same store."""

from __future__ import annotations

import threading
import time

import pytest

from alex_agent import Alex
from alex_agent.config import AlexConfig
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from alex_platform.memory_bus import MemoryBus
from devices.base import Sensor
from devices.runtime import DeviceRunner
from schemas.actions import TutorAction
from schemas.devices import DeviceDescription, SignalSpec
from schemas.keyspace import decode, encode
from schemas.signals import DeviceSample
from schemas.world import WorldTick
from services.learner.service import LearnerService
from services.recorder.mcap_file import LIVELINESS, Contents, read
from services.recorder.record import Recorder
from services.recorder.relearn import RelearnError, relearn
from services.recorder.replay import Replayer
from services.recorder.stores import compare_stores

EFFECTOR = "left-wheel"
CONFIG = LEARNERS[DEFAULT_LEARNER]  # what a live learner starts a new store with


class Range(Sensor):
    id = "distance"
    signals = (SignalSpec(name="range", min=0.0, max=2.0),)
    source = "rover"

    def read(self, raw):
        return {}


class Bearing(Sensor):
    id = "bearing"
    signals = (SignalSpec(name="angle", min=-3.2, max=3.2), SignalSpec(name="seen"))
    source = "rover"

    def read(self, raw):
        return {}


def _wait(predicate, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met")
        time.sleep(0.005)


def _effector(client: MemoryBus) -> None:
    description = DeviceDescription(
        id=EFFECTOR, kind="effector", action_min=-1.0, action_max=1.0, safe_default=0.0
    )
    client.declare_queryable(f"alex/device/{EFFECTOR}/describe", lambda _k, _p: encode(description))
    client.declare_token(f"alex/device/{EFFECTOR}")


def _recording(hub: MemoryBus, path, stop: threading.Event) -> threading.Thread:
    listening = len(hub.hub.liveliness)
    recorder = Recorder(hub.attach(), "alex", path)
    thread = threading.Thread(target=recorder.run, args=(stop,), daemon=True)
    thread.start()
    _wait(lambda: len(hub.hub.liveliness) > listening)  # the recorder listens
    return thread


def teach(tmp_path, ticks: int = 120, split: bool = False):
    """A lock-step session on one hub: recorder first, then the effector, a sensor, the
    tutor and the learner; a second sensor hot-plugged half-way. Returns the recording
    (with `split`, a second recorder takes over from the first at the hot-plug, as the
    experiment's stages are recorded), the live learner's store and service."""
    hub = MemoryBus()
    stop, stop_first = threading.Event(), threading.Event()
    path, live_store = tmp_path / "session.mcap", tmp_path / "live.sqlite"
    recording = _recording(hub, path, stop_first if split else stop)
    client = hub.attach()
    _effector(client)
    sensors = [DeviceRunner(Range(), hub.attach()).start()]
    client.declare_token(f"alex/tutor/{EFFECTOR}")
    alex = Alex(action_range=(-1.0, 1.0), config=CONFIG, store=live_store)
    service = LearnerService(alex, hub.attach(), EFFECTOR, deadline_s=5.0).start()
    acting = threading.Thread(target=service.run, args=(stop,), daemon=True)
    acting.start()
    _wait(lambda: "distance" in service.sensors)
    try:
        for tick in range(ticks):
            if tick == ticks // 2:
                if split:
                    stop_first.set()
                    recording.join(5)
                    recording = _recording(hub, path.with_name("second.mcap"), stop)
                sensors.append(DeviceRunner(Bearing(), hub.attach()).start())
                _wait(lambda: "bearing" in service.sensors)
            client.put(
                "alex/world/tick",
                encode(WorldTick(tick=tick, sim_time=tick / 20, episode=0, clock="lockstep")),
            )
            x = (tick % 40) / 20
            client.put(
                "alex/signal/distance",
                encode(
                    DeviceSample(
                        device="distance",
                        tick=tick,
                        sim_time=tick / 20,
                        seq=tick,
                        values={"range": x},
                    )
                ),
            )
            if len(sensors) > 1:
                client.put(
                    "alex/signal/bearing",
                    encode(
                        DeviceSample(
                            device="bearing",
                            tick=tick,
                            sim_time=tick / 20,
                            seq=tick,
                            values={"angle": x - 1.0, "seen": float(tick % 3 == 0)},
                        )
                    ),
                )
            value = (0.8 if x < 1.0 else -0.5) if tick % 4 else None  # silent every 4th
            client.put(f"alex/tutor/{EFFECTOR}", encode(TutorAction(value=value, tick=tick)))
            _wait(lambda t=tick: service.published > t)  # lock-step: acted on before the next
        client.put("alex/signal/distance", b'{"device": "distance", "tick": "bad"}')
    finally:
        stop.set()
        acting.join(5)
        recording.join(5)
        service.close_store()
        hub.close()
    if split:
        return [path, path.with_name("second.mcap")], live_store, service
    return path, live_store, service


@pytest.fixture
def session(tmp_path):
    return teach(tmp_path)


def test_the_recording_holds_liveliness_descriptions_and_every_sample(session):
    path, _, service = session
    contents = Contents(path)
    records = list(read(path, contents))
    assert contents.complete
    topics = {r.topic for r in records}
    assert {
        LIVELINESS,
        "alex/device/distance/describe",
        "alex/device/bearing/describe",
        f"alex/device/{EFFECTOR}/describe",
        "alex/signal/distance",
        "alex/signal/bearing",
        f"alex/action/{EFFECTOR}",
        f"alex/tutor/{EFFECTOR}",
    } <= topics
    actions = [r for r in records if r.topic == f"alex/action/{EFFECTOR}"]
    assert len(actions) == service.published == 120
    joins = [decode_liveliness(r) for r in records if r.topic == LIVELINESS]
    assert ("alex/device/bearing", True) in joins and ("alex/learner/left-wheel", True) in joins


def decode_liveliness(record):
    from services.recorder.mcap_file import LivelinessChange

    change = LivelinessChange.model_validate_json(record.data)
    return change.key, change.alive


def test_relearning_the_recording_gives_the_live_store(session, tmp_path):
    path, live_store, service = session
    out = tmp_path / "relearnt.sqlite"
    result = relearn(path, EFFECTOR, CONFIG, out)
    assert result.warnings == []
    assert result.ticks == 120
    assert result.skipped == 1  # the malformed sample: never fed
    assert compare_stores(out, live_store) == []
    assert result.agents == service.alex.n_agents > 0
    assert set(result.signals) == {"distance/range", "bearing/angle", "bearing/seen"}


def test_a_session_recorded_in_two_files_relearns_as_one(tmp_path):
    paths, live_store, _ = teach(tmp_path, split=True)
    out = tmp_path / "relearnt.sqlite"
    result = relearn(paths, EFFECTOR, CONFIG, out)
    assert result.warnings == [] and result.ticks == 120
    assert compare_stores(out, live_store) == []
    assert relearn(paths[1], EFFECTOR, CONFIG, tmp_path / "half.sqlite").warnings == [
        f"{EFFECTOR}'s learner was alive when the recording began: what it learnt before "
        "is not in the recording"
    ]


def test_another_config_gives_another_store_and_the_comparison_says_where(session, tmp_path):
    path, live_store, _ = session
    out = tmp_path / "other.sqlite"
    relearn(
        path, EFFECTOR, AlexConfig.from_dict({**CONFIG.to_dict(), "action_tolerance": 0.5}), out
    )
    differences = compare_stores(out, live_store)
    assert differences and differences[0].startswith("setup differs")


def test_relearn_refuses_an_unknown_effector_and_an_existing_store(session, tmp_path):
    path, live_store, _ = session
    with pytest.raises(RelearnError, match="effectors described: left-wheel"):
        relearn(path, "door", AlexConfig(), tmp_path / "door.sqlite")
    with pytest.raises(RelearnError, match="exists"):
        relearn(path, EFFECTOR, AlexConfig(), live_store)


def test_replay_publishes_the_same_messages_with_the_devices_alive(session, tmp_path):
    path, _, _ = session
    hub = MemoryBus()
    seen: list[tuple[str, bytes]] = []
    listener = hub.attach()
    listener.subscribe("alex/**", lambda m: seen.append((m.key, m.payload)))
    tokens: list[tuple[str, bool]] = []
    listener.subscribe_liveliness("alex/**", lambda k, a: tokens.append((k, a)))
    described = []

    def on_token(token, alive):  # a learner asks a device that joins what it is
        if alive and token == "alex/device/distance":
            described.extend(listener.get("alex/device/distance/describe"))

    listener.subscribe_liveliness("alex/device/*", on_token)
    result = Replayer(hub.attach(), "alex", speed=0).run(path, threading.Event())
    recorded = [
        (r.topic, r.data)
        for r in read(path)
        if r.topic != LIVELINESS and not r.topic.endswith("/describe")
    ]
    assert result.skipped == 1  # the malformed sample
    assert seen == [m for m in recorded if b'"bad"' not in m[1]]
    assert result.published == len(seen)
    assert ("alex/device/bearing", True) in tokens
    assert [decode(m.key, m.payload).id for m in described] == ["distance"]


def test_replay_onto_another_prefix_and_only_some_keys(session):
    path, _, _ = session
    hub = MemoryBus()
    seen = []
    hub.attach().subscribe("other/**", lambda m: seen.append(m.key))
    result = Replayer(hub.attach(), "other", speed=0, keys="other/signal/*").run(
        path, threading.Event()
    )
    assert set(seen) == {"other/signal/distance", "other/signal/bearing"}
    assert result.left_out > 0


def test_replay_keeps_the_recorded_pace(tmp_path):
    from services.recorder.mcap_file import RecordingWriter, stamp

    path = tmp_path / "paced.mcap"
    writer = RecordingWriter(path, "alex", "alex/**", frames=False)
    for i in range(3):
        tick = encode(WorldTick(tick=i, sim_time=i / 20, episode=0, clock="lockstep"))
        writer.write(stamp("alex/world/tick", tick, i * 200_000_000))  # 0.2 s apart
    writer.close()
    began = time.monotonic()
    Replayer(MemoryBus(), "alex", speed=2.0).run(path, threading.Event())
    assert 0.17 < time.monotonic() - began < 0.6  # 0.4 s recorded, at twice the pace


def test_a_decoded_recorded_sample_is_what_was_published(session):
    path, _, _ = session
    first = next(r for r in read(path) if r.topic == "alex/signal/distance")
    sample = decode(first.topic, first.data)
    assert isinstance(sample, DeviceSample) and first.sequence == sample.tick


def test_messages_the_recorder_heard_before_the_worlds_earlier_ticks_wait_for_them(
    session, tmp_path
):
    """The recorder hears each publisher on its own path through the router: under load
    a tutor message reached it several world ticks early, and relearn refused it as from
    the future where the live learner, which heard the ticks first, took it."""
    import dataclasses

    from services.recorder.mcap_file import RecordingWriter
    from services.recorder.relearn import effector_range

    path, live_store, _ = session
    records = list(read(path))
    tutor = next(
        r
        for r in records
        if r.topic == f"alex/tutor/{EFFECTOR}" and r.sequence is not None and r.sequence >= 100
    )
    late = [
        r
        for r in records
        if r.topic == "alex/world/tick"
        and tutor.sequence - 7 <= (r.sequence or -1) < tutor.sequence
    ]
    assert len(late) == 7
    moved = {id(r) for r in late}
    shifted = [dataclasses.replace(r, log_time=tutor.log_time + 1 + i) for i, r in enumerate(late)]
    reordered = [r for r in records if id(r) not in moved and r is not tutor]
    at = reordered.index(next(r for r in reordered if r.log_time > tutor.log_time))
    reordered[at:at] = [tutor, *shifted]
    early = tmp_path / "early.mcap"
    writer = RecordingWriter(early, "alex", "alex/**", frames=False)
    writer.alive_at_start(sorted(effector_range([path], EFFECTOR)[1].alive_at_start))
    for r in reordered:
        writer.write(r)
    writer.close()
    result = relearn(early, EFFECTOR, CONFIG, tmp_path / "relearnt.sqlite")
    assert result.rejected == 0
    assert compare_stores(tmp_path / "relearnt.sqlite", live_store) == []
