"""ALEX instances as real processes in a running system: hot-plug, SIGKILL and restart."""

from __future__ import annotations

import dataclasses
import os
import signal
import threading

import pytest

from alex_agent import Alex
from schemas.learner import ContextsReply, LearnerStats
from schemas.learner import Snapshot as WireSnapshot
from services.runner.system import System
from tests.integration.conftest import free_port, poll_until

pytestmark = pytest.mark.integration

BASE = [
    "router",
    "world",
    "distance",
    "encoders",
    "left-wheel",
    "right-wheel",
    "alex-left-wheel",
    "alex-right-wheel",
    "tutor",
]
LEARNERS = ("left-wheel", "right-wheel")


def _ask(system: System, effector: str, topic: str):
    return system.query(f"learner/{effector}/{topic}")


def episode_while(system: System, hands, every_s: float, **episode):
    """Run an episode while `hands()` is called every `every_s` s on another thread: a
    person teaching during autonomy."""
    stop = threading.Event()

    def keep_on():
        while not stop.wait(every_s):
            hands()

    thread = threading.Thread(target=keep_on, daemon=True)
    thread.start()
    try:
        return system.run_episode(**episode)
    finally:
        stop.set()
        thread.join(2)


@pytest.fixture
def system(tmp_path):
    running = System(
        tmp_path / "run",
        free_port(),
        tmp_path / "services.log",
        env={"ALEX_STORE_DIR": str(tmp_path / "stores")},
    )
    try:
        running.up(BASE)
        running.wait_alive(["service/world", "service/tutor"] + [f"learner/{e}" for e in LEARNERS])
        running.wait_world_knows(set(LEARNERS), {"distance", "encoders"})
        yield running
    finally:
        running.close()
        print((tmp_path / "services.log").read_text()[-3000:])


def test_hot_plugged_camera_reaches_every_learner_and_nothing_restarts(system):
    system.tutor("demonstrate")
    system.run_episode(seed=11, max_ticks=120)
    before_pids = system.pids()
    agents = {e: _ask(system, e, "stats").agents for e in LEARNERS}
    assert all(n > 0 for n in agents.values())

    system.up(["camera"])
    system.wait_alive(["device/camera"])
    system.tutor("demonstrate")
    system.run_episode(seed=12, max_ticks=10)  # a few ticks suffice to see the camera
    for effector in LEARNERS:
        stats = _ask(system, effector, "stats")
        assert isinstance(stats, LearnerStats)
        assert {"camera/white_x", "camera/blue_y"} <= set(stats.signals)
        assert stats.agents >= agents[effector]  # not reset
        contexts = _ask(system, effector, "contexts")
        assert isinstance(contexts, ContextsReply)
        assert "camera/white_x" in {s.id for s in contexts.snapshot.signals}
    after = system.pids()
    assert {name: after[name] for name in before_pids} == before_pids


def test_killed_learner_restarts_from_its_store_and_the_rover_goes_on(system, tmp_path):
    system.tutor("demonstrate")
    done = threading.Event()
    episode = {}

    def drive():
        episode["run"] = system.run_episode(seed=21, max_ticks=300)
        done.set()

    driver = threading.Thread(target=drive, daemon=True)
    driver.start()
    poll_until(lambda: _ask(system, "left-wheel", "stats").demonstrations >= 40, timeout=60)
    pid = system.pids()["alex-left-wheel"]
    os.killpg(pid, signal.SIGKILL)  # mid-episode, mid-learning
    assert done.wait(120)
    first = episode["run"]
    assert first.final.sim_time > 40 / 20  # the world went on without the learner

    committed = Alex.load(tmp_path / "stores" / "left-wheel.sqlite").snapshot()
    assert committed.stats.demonstrations >= 40
    system.up(["alex-left-wheel"])
    system.wait_alive(["learner/left-wheel"])
    restored = _ask(system, "left-wheel", "contexts").snapshot
    assert restored == WireSnapshot.model_validate(dataclasses.asdict(committed))
    assert system.pids()["alex-left-wheel"] != pid

    system.tutor("demonstrate")
    second = system.run_episode(seed=22, max_ticks=100)
    assert len(second.truths) >= 90
    assert _ask(system, "left-wheel", "stats").demonstrations > committed.stats.demonstrations


def test_human_takeover_during_autonomy_overrides_and_teaches(system):
    from schemas import encode
    from schemas.actions import TutorAction

    system.tutor("demonstrate")
    system.run_episode(seed=31, max_ticks=60)
    before = _ask(system, "left-wheel", "stats").demonstrations
    system.tutor("silent")

    def person():  # a human at the keyboard: no tick, source human
        for effector in LEARNERS:
            system.bus.put(
                f"{system.prefix}/tutor/{effector}",
                encode(TutorAction(value=-50.0, source="human")),
            )

    episode = episode_while(system, person, 0.05, seed=32, max_ticks=60)
    taught = [a for a in episode.actions["left-wheel"] if a.origin == "tutor"]
    assert len(taught) >= 0.8 * len(episode.actions["left-wheel"])
    assert all(a.value == -50.0 for a in taught)
    after = _ask(system, "left-wheel", "stats").demonstrations
    assert after - before >= len(taught) - 1


def test_a_key_held_on_the_dashboard_overrides_alex_and_teaches(system, tmp_path):
    from tests.integration.conftest import http_json, spawn, stop

    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log = tmp_path / "dashboard.log"
    dashboard = spawn(
        ["-m", "services.dashboard"],
        {**system.env, "ALEX_PREFIX": system.prefix, "ALEX_DASHBOARD_PORT": str(port)},
        log,
    )

    def api(path: str, body: dict | None = None) -> dict | list:
        return http_json(url + path, body)

    def hold_forward():  # what the page does while the up arrow is held
        api("/api/hand", {"command": "forward"})

    try:
        system.wait_alive(["service/dashboard"])
        system.tutor("demonstrate")
        system.run_episode(seed=31, max_ticks=40)
        before = _ask(system, "left-wheel", "stats").demonstrations
        system.tutor("silent")
        hold_forward()
        episode = episode_while(system, hold_forward, 0.2, seed=32, max_ticks=60)
        taught = [a for a in episode.actions["left-wheel"] if a.origin == "tutor"]
        assert taught and all(a.value == 100.0 for a in taught)
        after = _ask(system, "left-wheel", "stats").demonstrations
        assert after > before
        learners = {s["effector"]: s for s in api("/api/learners")}
        assert set(learners) == set(LEARNERS)
        assert learners["left-wheel"]["demonstrations"] >= after  # (it may still be learning)
        assert {"distance/range", "encoders/left"} <= set(learners["left-wheel"]["relevance"])
        assert 0.0 <= learners["left-wheel"]["ambiguity"]["inconsistent_rate"] <= 1.0
        state = api("/api/state")
        assert state["layout"]["seed"] == state["truth"]["seed"] == 32
        assert {"distance", "encoders"} <= set(state["devices"])
        assert set(state["learners"]) == set(LEARNERS)
        agents = api("/api/agents/left-wheel")
        assert 1 <= len(agents["agents"]) <= min(12, agents["n_agents"])
        assert all(set(a["bounds"]) <= set(agents["signals"]) for a in agents["agents"])
        spans = [b["at"] for a in agents["agents"] for b in a["bounds"].values() if b["at"]]
        assert spans and all(0.0 <= lo <= hi <= 1.0 for lo, hi in spans)
        assert any(a["action"] == 100.0 for a in agents["agents"])  # forward, demonstrated
        assert {"distance/range", "encoders/left"} <= set(state["signals"])
    finally:
        assert stop(dashboard) == 0, log.read_text()
