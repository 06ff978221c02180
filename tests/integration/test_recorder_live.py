"""`alex record`, `replay` and `relearn` on a real router with the real services: a
lock-step teaching session (a sensor hot-plugged half-way) is recorded; relearnt
offline it gives the live learners' stores; replayed onto a router of its own and
recorded again it gives the same messages; a recorder killed outright leaves a file
readable up to its last chunk."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

from alex_platform.settings import free_port
from services.recorder.mcap_file import LIVELINESS, Contents, LivelinessChange, read
from services.recorder.record import Background, Recorder
from services.recorder.stores import compare_stores
from services.runner.system import System
from tests.integration.conftest import ROOT, service_env, spawn, stop

pytestmark = pytest.mark.integration

LEARNERS = ("left-wheel", "right-wheel")
FLUSH_S = Recorder.__init__.__defaults__[2]  # the recorder's default flush period
FIRST = ["router", "world", "distance", "left-wheel", "right-wheel", "tutor"]


def alex(*args: str, env: dict[str, str], log: Path) -> subprocess.Popen:
    return spawn(["-m", "services.cli", *args], env, log)


def wait_recording(log: Path, process: subprocess.Popen, timeout: float = 30.0) -> None:
    """Until the recorder's first progress line: it has subscribed by then."""
    deadline = time.monotonic() + timeout
    while "recording " not in (log.read_text() if log.exists() else ""):
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "the recorder never started"
        time.sleep(0.1)


def written(log: Path) -> int:
    """The messages the recorder's last progress line says it has written."""
    lines = [line for line in log.read_text().splitlines() if line.startswith("recording ")]
    return int(lines[-1].split(": ", 1)[1].split(" messages", 1)[0]) if lines else 0


def written_at_least(log: Path, process: subprocess.Popen, n: int, timeout: float = 30.0) -> int:
    """Until the recorder's progress says it has written at least `n` messages; how many."""
    deadline = time.monotonic() + timeout
    while (count := written(log)) < n:
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, f"the recorder wrote {count} messages in {timeout} s"
        time.sleep(0.1)
    return count


def by_topic(path: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = defaultdict(list)
    for record in read(path):
        if record.topic != LIVELINESS:
            out[record.topic].append(record.data)
    return dict(out)


def joined(path: Path) -> set[str]:
    return {
        change.key
        for change in (
            LivelinessChange.model_validate_json(r.data)
            for r in read(path)
            if r.topic == LIVELINESS
        )
        if change.alive
    }


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """The recorded session: the recording, the one cut by SIGKILL, the live stores."""
    tmp = tmp_path_factory.mktemp("session")
    system = System(
        tmp / "run", free_port(), tmp / "services.log", env={"ALEX_STORE_DIR": str(tmp / "stores")}
    )
    recorders, recording = [], None
    try:
        system.up(["router"])
        path, killed = tmp / "session.mcap", tmp / "killed.mcap"
        recording = Background(system.env, path)  # what `experiment paper --record` runs
        log = killed.with_suffix(".log")
        recorders.append((alex("record", "--out", str(killed), env=system.env, log=log), log))
        wait_recording(log, recorders[0][0])
        system.up(FIRST + [f"alex-{e}" for e in LEARNERS])
        system.wait_alive(["service/world", "service/tutor"] + [f"learner/{e}" for e in LEARNERS])
        system.wait_world_knows(set(LEARNERS), {"distance"})
        system.tutor("demonstrate")
        system.run_episode(seed=11, max_ticks=80)
        system.up(["encoders"])  # hot-plugged, as in stage 1b
        system.wait_alive(["device/encoders"])
        system.wait_world_knows(set(LEARNERS), {"distance", "encoders"})
        from services.runner.bus_backend import wait_learners_see

        wait_learners_see(system, list(LEARNERS), {"distance", "encoders"})
        # what it had written a flush period before the kill is in finished chunks
        before_kill = written_at_least(log, recorders[0][0], 100)
        time.sleep(FLUSH_S + 0.5)
        stop(recorders[0][0], signal.SIGKILL)  # mid-session: no summary, no footer
        system.run_episode(seed=12, max_ticks=80)
        system.tutor("silent")  # the learners drive on their own
        system.run_episode(seed=13, max_ticks=40)
        time.sleep(1.0)  # the last actions reach the recorder
        totals, recording = recording.stop(), None
        print(totals)
        assert " messages, " in totals
    finally:
        for process, _ in recorders:
            stop(process, signal.SIGKILL)
        if recording is not None:
            recording.stop()
        system.close()
    return path, (killed, before_kill), tmp / "stores"


def test_the_recording_is_complete_with_every_key_of_the_session(session):
    path, _, _ = session
    contents = Contents(path)
    list(read(path, contents))
    topics = by_topic(path)
    assert contents.complete
    assert {
        "alex/world/tick",
        "alex/world/truth",
        "alex/signal/distance",
        "alex/signal/encoders",
        "alex/action/left-wheel",
        "alex/tutor/left-wheel",
        "alex/world/command/right-wheel",
        "alex/device/encoders/describe",
    } <= topics.keys()
    assert "alex/world/raw/camera" not in topics
    assert {"alex/device/encoders", "alex/learner/left-wheel", "alex/service/world"} <= joined(path)


def test_relearning_the_recording_gives_each_live_store(session, tmp_path):
    path, _, stores = session
    for effector in LEARNERS:
        out = tmp_path / f"{effector}.sqlite"
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "services.cli",
                "relearn",
                str(path),
                "--effector",
                effector,
                "--out",
                str(out),
                "--compare",
                str(stores / f"{effector}.sqlite"),
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, result.stdout + result.stderr
        print(result.stdout)
        assert "every agent, every bound" in result.stdout
        assert compare_stores(out, stores / f"{effector}.sqlite") == []
        assert "0 ticks acted on" not in result.stdout


def test_a_recorder_killed_outright_leaves_its_chunks_readable(session):
    path, (killed, before_kill), _ = session
    contents = Contents(killed)
    list(read(killed, contents))
    cut = by_topic(killed)
    assert not contents.complete and "cut short" in contents.problem
    assert contents.messages >= before_kill  # at most the last flush period is lost
    whole = by_topic(path)
    for topic, messages in cut.items():  # each publisher's messages, in order, a prefix
        assert messages == whole[topic][: len(messages)], topic


def test_replay_recorded_again_gives_the_same_messages(session, router, tmp_path):
    path, _, _ = session
    env = service_env(router, "alex")  # a router of its own: nothing else is on it
    again = tmp_path / "again.mcap"
    log = tmp_path / "again.log"
    recorder = alex("record", "--out", str(again), env=env, log=log)
    try:
        wait_recording(log, recorder)
        replay = subprocess.run(
            [sys.executable, "-m", "services.cli", "replay", str(path), "--speed", "max"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert replay.returncode == 0, replay.stderr
        assert "0 skipped" in replay.stdout
        time.sleep(1.0)
    finally:
        assert stop(recorder, signal.SIGTERM, timeout=20) == 0  # closes it as Ctrl-C does
    contents = Contents(again)
    list(read(again, contents))
    assert contents.complete
    first, second = by_topic(path), by_topic(again)
    assert second == first  # every key, every payload, in order
    assert joined(path) <= joined(again)
