"""What `alex record` subscribes to."""

from __future__ import annotations


def test_without_frames_the_default_keys_leave_the_camera_out_of_the_subscriptions():
    from services.recorder.record import subscriptions

    keys = subscriptions("alex", "alex/**", frames=False)
    assert "alex/signal/*" in keys and "alex/world/truth" in keys
    assert not any("camera" in k or "**" in k for k in keys)
    assert subscriptions("alex", "alex/**", frames=True) == ["alex/**"]
    assert subscriptions("alex", "alex/signal/*", frames=False) == ["alex/signal/*"]


def test_a_duration_ends_the_recording_with_a_complete_file_and_progress_lines(tmp_path):
    import io
    import threading
    import time

    from alex_platform.memory_bus import MemoryBus
    from services.recorder.mcap_file import Contents, read
    from services.recorder.record import Recorder

    hub = MemoryBus()
    path, progress = tmp_path / "d.mcap", io.StringIO()
    recorder = Recorder(hub.attach(), "alex", path)
    hub.attach().put("alex/world/raw/camera", b"\0" * 64)  # before it listens: not recorded
    began = time.monotonic()
    done = threading.Thread(target=recorder.run, args=(threading.Event(), 1.3, progress))
    done.start()
    time.sleep(0.3)
    hub.attach().put("alex/tutor/door", b'{"value": 1.0, "tick": 3}')
    hub.attach().put("alex/world/raw/camera", b"\0" * 64)  # frames are off: left out
    done.join(5)
    assert 1.2 < time.monotonic() - began < 3.0
    contents = Contents(path)
    assert [r.topic for r in read(path, contents)] == ["alex/tutor/door"]
    assert contents.complete
    assert progress.getvalue().startswith(f"recording {path}: 1 messages, ")


def test_frames_are_recorded_with_the_flag_and_replay_skips_a_broken_one(tmp_path):
    import threading
    import time

    import numpy as np

    from alex_platform.memory_bus import MemoryBus
    from schemas.frames import FrameHeader, encode_frame
    from services.recorder.mcap_file import FRAME, read
    from services.recorder.record import Recorder
    from services.recorder.replay import Replayer

    hub = MemoryBus()
    path = tmp_path / "frames.mcap"
    recorder = Recorder(hub.attach(), "alex", path, frames=True)
    stop = threading.Event()
    done = threading.Thread(target=recorder.run, args=(stop,))
    done.start()
    time.sleep(0.2)
    header = FrameHeader(tick=7, sim_time=0.35, height=2, width=3, channels=3)
    frame = encode_frame(header, np.zeros((2, 3, 3), dtype=np.uint8))
    hub.attach().put("alex/world/raw/camera", frame)
    hub.attach().put("alex/world/raw/camera", frame[:-1])  # a pixel short
    time.sleep(0.2)
    stop.set()
    done.join(5)
    records = list(read(path))
    assert [(r.encoding, r.sequence, r.publish_time) for r in records] == [
        (FRAME, 7, 350_000_000),
        (FRAME, 7, 350_000_000),
    ]
    seen = []
    replay_hub = MemoryBus()
    replay_hub.attach().subscribe("alex/world/raw/camera", lambda m: seen.append(m.payload))
    result = Replayer(replay_hub.attach(), "alex", speed=0).run(path, threading.Event())
    assert seen == [frame] and result.skipped == 1


def test_messages_from_several_threads_are_written_in_the_order_of_their_log_times(tmp_path):
    """The bus calls back on several threads; a thread that read the clock first must
    not queue its record after one stamped later."""
    import itertools
    import threading
    import time

    from alex_platform.memory_bus import MemoryBus
    from services.recorder.mcap_file import Contents, read
    from services.recorder.record import Recorder

    ticks = itertools.count(1)

    def clock() -> int:  # a clock read that lets another thread in before it returns
        now = next(ticks)
        time.sleep(0)
        return now

    hub = MemoryBus()
    path = tmp_path / "threads.mcap"
    recorder = Recorder(hub.attach(), "alex", path, clock=clock)
    stop = threading.Event()
    done = threading.Thread(target=recorder.run, args=(stop,))
    done.start()
    time.sleep(0.2)

    def publish(i: int) -> None:
        bus = hub.attach()
        for n in range(300):
            bus.put("alex/tutor/door", f'{{"value": {i}, "tick": {n}}}'.encode())

    threads = [threading.Thread(target=publish, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    done.join(5)
    times = [r.log_time for r in read(path, Contents(path)) if r.topic == "alex/tutor/door"]
    assert len(times) == 1800
    assert times == sorted(times)


def test_a_finished_replay_waits_for_a_late_listener_to_ask_a_description(tmp_path):
    """A short replay at full speed is over before a listener that asks a device's
    description when its token comes has asked: the replay stays until it has."""
    import threading
    import time

    from alex_platform.memory_bus import MemoryBus
    from schemas.devices import DeviceDescription, SignalSpec
    from schemas.keyspace import encode
    from services.recorder.mcap_file import LIVELINESS, LivelinessChange, RecordingWriter, stamp
    from services.recorder.replay import LINGER_S, Replayer

    path = tmp_path / "short.mcap"
    writer = RecordingWriter(path, "alex", "alex/**", frames=False)
    joined = LivelinessChange(key="alex/device/distance", alive=True)
    writer.write(stamp(LIVELINESS, joined.model_dump_json().encode(), 1))
    spec = SignalSpec(name="range", min=0.0, max=2.0)
    described = encode(DeviceDescription(id="distance", kind="sensor", signals=(spec,)))
    writer.write(stamp("alex/device/distance/describe", described, 2))
    writer.close()

    hub = MemoryBus()
    listener, answers = hub.attach(), []

    def ask_later(_token: str, alive: bool) -> None:
        def ask() -> None:
            time.sleep(0.3)  # as a busy recorder would, after the replay's last record
            answers.extend(m.payload for m in listener.get("alex/device/distance/describe"))

        if alive:
            threading.Thread(target=ask).start()

    listener.subscribe_liveliness("alex/device/*", ask_later)
    began = time.monotonic()
    Replayer(hub.attach(), "alex", speed=0).run(path, threading.Event())
    assert answers == [described]
    assert time.monotonic() - began < LINGER_S  # it went once the description was asked
