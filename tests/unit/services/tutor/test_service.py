"""The tutor service on the in-memory bus: one answer per tick, also when a tick's
truth comes before the layout of its episode (callbacks of two keys are not ordered)."""

from __future__ import annotations

import pytest

from alex_platform.bus import QueryRejected
from alex_platform.memory_bus import MemoryBus
from schemas import decode, encode
from schemas.actions import TutorAction
from services.tutor.service import TutorService
from services.world.core import World, WorldConfig
from services.world.messages import layout_message, truth_message


@pytest.fixture
def rig():
    world = World(WorldConfig())
    world.set_door_motor(True)
    hub = MemoryBus()
    tutor = TutorService(hub.attach(), mode="demonstrate").start()
    client = hub.attach()
    answers: list[TutorAction] = []
    client.subscribe("alex/tutor/left-wheel", lambda m: answers.append(decode(m.key, m.payload)))
    yield world, tutor, client, answers
    hub.close()
    world.close()


def _episode(world, client, seed: int, episode: int, tick: int, layout_first: bool) -> None:
    state = world.reset(seed)
    layout = encode(layout_message(world.layout, episode))
    truth = encode(truth_message(state, tick, episode, seed))
    messages = [("alex/world/layout", layout), ("alex/world/truth", truth)]
    for key_expr, payload in messages if layout_first else reversed(messages):
        client.put(key_expr, payload)


def test_answers_every_tick_of_an_episode(rig):
    world, _tutor, client, answers = rig
    _episode(world, client, seed=3, episode=0, tick=1, layout_first=True)
    assert [(a.tick, a.value is not None) for a in answers] == [(1, True)]


def test_a_truth_before_its_layout_is_answered_when_the_layout_comes(rig):
    world, _tutor, client, answers = rig
    _episode(world, client, seed=3, episode=0, tick=1, layout_first=False)
    assert [a.tick for a in answers] == [1]


def test_the_same_seed_again_is_a_new_episode_not_the_old_plan(rig):
    world, tutor, client, answers = rig
    _episode(world, client, seed=3, episode=0, tick=1, layout_first=True)
    old_planner = tutor.planner
    _episode(world, client, seed=3, episode=1, tick=2, layout_first=False)
    assert [a.tick for a in answers] == [1, 2]
    # tick 2 was answered by the new episode's plan, not by the old one
    assert tutor.planner is not old_planner and tutor.planner.ticks == old_planner.ticks == 1


def test_a_malformed_control_request_gets_an_error_reply(rig):
    _world, tutor, client, _answers = rig
    with pytest.raises(QueryRejected, match="mode"):
        client.get("alex/run/tutor", b'{"mode": "dance"}')
    assert tutor.rejections.count.value == 1 and tutor.coach.mode == "demonstrate"


def test_a_truth_older_than_one_answered_is_not_answered(rig):
    world, tutor, client, answers = rig
    _episode(world, client, seed=3, episode=0, tick=5, layout_first=True)
    stale = world.reset(3)  # the same episode's state, tagged with an older tick
    tutor._on_truth("", truth_message(stale, 4, 0, 3))  # e.g. a replay that came late
    assert [a.tick for a in answers] == [5]


def test_a_corrective_check_on_a_late_learner_action_is_counted(rig):
    world, tutor, client, _answers = rig
    client.get("alex/run/tutor", b'{"mode": "corrective"}')
    _episode(world, client, seed=3, episode=0, tick=1, layout_first=True)
    state = world.state()
    action = b'{"value": 0.0, "origin": "alex", "tick": %d}'
    client.put("alex/action/left-wheel", action % 1)  # the action for tick 1: in time
    client.put("alex/action/door", action % 0)  # the door learner's lag is not compared
    tutor._on_truth("", truth_message(state, 2, 0, 3))
    assert tutor.stale_action_ticks == 0
    tutor._on_truth("", truth_message(state, 3, 0, 3))  # tick 2's wheel action never came
    assert tutor.stale_action_ticks == 1 and tutor.status.stale_action_ticks == 1
    # a new episode: its first truth compares nothing, whatever the last actions were
    _episode(world, client, seed=4, episode=1, tick=4, layout_first=True)
    assert tutor.stale_action_ticks == 1


def test_a_reset_during_the_start_up_query_is_not_overwritten_by_its_stale_reply():
    """The tutor asks the world for its layout at start; if the world resets meanwhile,
    the newer layout (published) wins over the older one (the query's late reply)."""
    world = World(WorldConfig())
    hub = MemoryBus()
    server = hub.attach()
    try:
        world.reset(3)
        old = encode(layout_message(world.layout, 0))
        world.reset(4)
        new = encode(layout_message(world.layout, 1))

        def answer_after_a_reset(_key, _payload):
            server.put("alex/world/layout", new)  # the reset's layout arrives first
            return old

        server.declare_queryable("alex/world/layout", answer_after_a_reset)
        tutor = TutorService(hub.attach(), mode="demonstrate").start()
        assert (tutor.seed, tutor.episode) == (4, 1)
    finally:
        hub.close()
        world.close()


def test_the_tutors_rejections_are_on_its_stats_queryable(rig):
    from schemas.run import TutorStats

    _world, _tutor, client, _answers = rig
    with pytest.raises(QueryRejected):
        client.get("alex/run/tutor", b'{"mode": "dance"}')
    client.put("alex/action/left-wheel", b'{"value": 1e308, "origin": "alex"}')
    [reply] = client.get("alex/run/tutor/stats")
    assert decode(reply.key, reply.payload) == TutorStats(rejected=2, stale_action_ticks=0)


def test_the_door_token_lives_only_while_a_door_device_does():
    hub = MemoryBus()
    TutorService(hub.attach()).start()
    client = hub.attach()
    tokens = lambda: client.alive("alex/tutor/*")  # noqa: E731
    assert tokens() == ["alex/tutor/left-wheel", "alex/tutor/right-wheel"]
    door = client.declare_token("alex/device/door")
    assert tokens() == ["alex/tutor/door", "alex/tutor/left-wheel", "alex/tutor/right-wheel"]
    door.close()
    assert "alex/tutor/door" not in tokens()
    client.declare_token("alex/device/door")  # plugged in again
    assert "alex/tutor/door" in tokens()
    hub.close()


def test_a_door_device_alive_before_the_tutor_gets_its_token():
    hub = MemoryBus()
    client = hub.attach()
    client.declare_token("alex/device/door")
    TutorService(hub.attach()).start()
    assert "alex/tutor/door" in client.alive("alex/tutor/*")
    hub.close()
