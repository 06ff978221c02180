"""The ALEX service on the in-memory bus: discovery, lock-step acting, hot-plug, takeover."""

from __future__ import annotations

import threading

import pytest

from alex_agent import Alex
from alex_platform.memory_bus import MemoryBus
from devices.base import Sensor
from devices.runtime import DeviceRunner
from schemas import decode, encode
from schemas.actions import Action, TutorAction
from schemas.devices import SignalSpec
from schemas.learner import ContextsReply, LearnerStats
from schemas.signals import SignalSample
from services.learner.service import LearnerService


class Range(Sensor):
    id = "distance"
    signals = (SignalSpec(name="range", min=0.0, max=2.0),)
    source = "rover"  # raw-driven, and the tests send no raw readings: signals come by hand

    def read(self, raw):
        return {}


class Light(Sensor):
    id = "light"
    signals = (SignalSpec(name="lux", min=0.0, max=10.0),)
    source = "rover"

    def read(self, raw):
        return {}


@pytest.fixture
def rig():
    hub = MemoryBus()
    sensor = DeviceRunner(Range(), hub.attach()).start()
    service = LearnerService(
        Alex(action_range=(-100.0, 100.0)), hub.attach(), "left-wheel", deadline_s=5.0
    )
    client = hub.attach()
    actions: list[Action] = []
    client.subscribe("alex/action/left-wheel", lambda m: actions.append(decode(m.key, m.payload)))
    service.start()
    _wait(lambda: service.sensors)  # describe runs on its own thread
    yield hub, service, client, actions, sensor
    hub.close()


def _wait(predicate, timeout: float = 5.0) -> None:
    done = threading.Event()
    for _ in range(int(timeout / 0.01)):
        if predicate():
            return
        done.wait(0.01)
    raise AssertionError("condition not met")


def _signal(client, signal: str, value: float, tick: int) -> None:
    client.put(
        f"alex/signal/{signal}",
        encode(SignalSample(value=value, tick=tick, sim_time=tick / 20, seq=tick)),
    )


def _act_ready(service) -> Action | None:
    with service._cond:
        ready = service.barrier.next_ready()
    return None if ready is None else service.act(ready.tick, ready.tutor_value, ready.values)


def test_declares_ranges_from_describe(rig):
    _hub, service, *_ = rig
    [signal] = service.alex.signals
    assert (signal.id, signal.declared_min, signal.declared_max) == ("distance/range", 0.0, 2.0)


def test_waits_for_tutor_then_learns_and_relays(rig):
    _hub, service, client, actions, _ = rig
    token = client.declare_token("alex/tutor/left-wheel")
    _signal(client, "distance/range", 1.5, tick=1)
    assert _act_ready(service) is None  # tutor present: the barrier waits for its tick-1 word
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=100.0, tick=1)))
    action = _act_ready(service)
    assert (action.value, action.origin, action.tick) == (100.0, "tutor", 1)
    assert service.alex.n_agents == 1 and actions[-1] == action
    token.close()


def test_acts_on_the_values_of_its_tick_not_the_latest(rig):
    _hub, service, client, _actions, _ = rig
    _signal(client, "distance/range", 1.5, tick=1)
    _signal(client, "distance/range", 0.2, tick=2)  # tick 2 arrives before tick 1 is acted on
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=100.0, tick=1)))
    assert _act_ready(service).tick == 1
    [agent] = service.alex.snapshot().agents
    bounds = agent.bounds["distance/range"]
    assert bounds.lo <= 1.5 <= bounds.hi and not bounds.lo <= 0.2 <= bounds.hi


def test_exploits_when_the_tutor_is_silent(rig):
    _hub, service, client, _actions, _ = rig
    client.declare_token("alex/tutor/left-wheel")
    for tick, (value, taught) in enumerate([(1.5, 100.0), (0.2, -50.0)], start=1):
        _signal(client, "distance/range", value, tick)
        client.put("alex/tutor/left-wheel", encode(TutorAction(value=taught, tick=tick)))
        _act_ready(service)
    _signal(client, "distance/range", 1.4, tick=3)
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=None, tick=3)))
    action = _act_ready(service)
    assert (action.value, action.origin) == (100.0, "alex")
    assert action.agent_id is not None and action.from_valid


def test_hot_plugged_sensor_is_used_and_agents_are_kept(rig):
    hub, service, client, _actions, _ = rig
    _signal(client, "distance/range", 1.5, tick=1)
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=100.0, tick=1)))
    _act_ready(service)
    DeviceRunner(Light(), hub.attach()).start()
    _wait(lambda: "light" in service.sensors)
    assert service.alex.n_agents == 1
    _signal(client, "distance/range", 1.5, tick=2)
    assert _act_ready(service) is None  # described before tick 2 began: waited for
    _signal(client, "light/lux", 3.0, tick=2)
    action = _act_ready(service)
    assert (action.tick, action.value) == (2, 100.0)  # the old agent, unbounded on lux
    [reply] = client.get("alex/learner/left-wheel/contexts")
    contexts = decode(reply.key, reply.payload)
    assert isinstance(contexts, ContextsReply)
    assert {s.id for s in contexts.snapshot.signals} == {"distance/range", "light/lux"}


def test_leaving_sensor_is_ignored(rig):
    _hub, service, client, _actions, sensor_runner = rig
    _signal(client, "distance/range", 1.5, tick=1)
    assert "distance/range" in service.latest
    sensor_runner.bus.close()  # the device's token goes: it left
    assert "distance/range" not in service.latest and not service.barrier.expected


def test_human_takeover_overrides_and_teaches(rig):
    _hub, service, client, _actions, _ = rig
    client.declare_token("alex/tutor/left-wheel")
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=-50.0, source="human")))
    _signal(client, "distance/range", 0.5, tick=1)
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=None, tick=1)))
    action = _act_ready(service)
    assert (action.value, action.origin) == (-50.0, "tutor")
    [reply] = client.get("alex/learner/left-wheel/stats")
    stats = decode(reply.key, reply.payload)
    assert isinstance(stats, LearnerStats) and stats.demonstrations == 1


def test_malformed_samples_are_counted_and_never_reach_the_learner(rig):
    _hub, service, client, _actions, _ = rig
    for bad in (b'{"value": NaN, "tick": 1, "sim_time": 0, "seq": 1}', b"{}", b"\x00"):
        client.put("alex/signal/distance/range", bad)
    assert service.stats().rejected == 3 and service.latest == {}


def test_late_sample_of_a_departed_sensor_is_dropped(rig):
    _hub, service, client, _actions, sensor_runner = rig
    sensor_runner.bus.close()
    _signal(client, "distance/range", 1.0, tick=9)  # arrives after the token went
    assert "distance/range" not in service.latest


def test_huge_values_never_reach_the_learner(rig):
    _hub, service, client, _actions, _ = rig
    client.put(
        "alex/signal/distance/range", b'{"value": 1e300, "tick": 1, "sim_time": 0.0, "seq": 1}'
    )
    assert service.stats().rejected == 1 and service.latest == {}
    with pytest.raises(ValueError, match="exceeds"):
        service.alex.step({"distance/range": 1e300}, tutor_action=1.0)
    assert service.alex.n_agents == 0
