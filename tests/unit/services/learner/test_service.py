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
from schemas.signals import DeviceSample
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


def _sample(client, device: str, values: dict[str, float], tick: int) -> None:
    sample = DeviceSample(device=device, tick=tick, sim_time=tick / 20, seq=tick, values=values)
    client.put(f"alex/signal/{device}", encode(sample))


def _signal(client, signal: str, value: float, tick: int) -> None:
    """A device sample of one signal, `<device>/<name>`."""
    device, name = signal.split("/")
    _sample(client, device, {name: value}, tick)


def _act_ready(service) -> Action | None:
    with service._cond:
        ready = service.barrier.next_ready()
    if ready is None:
        return None
    return service.act(ready.tick, ready.tutor_value, ready.values, ready.devices)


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
    head = '"device": "distance", "tick": 1, "sim_time": 0, "seq": 1'
    for bad in (
        b'{%s, "values": {"range": NaN}}' % head.encode(),  # non-finite
        b'{%s, "values": {"range": "far"}}' % head.encode(),  # wrong type
        b'{%s, "values": [1.0]}' % head.encode(),  # wrong type
        b'{%s, "values": {"Range!": 1.0}}' % head.encode(),  # not a signal name
        b'{"device": "distance", "tick": 1, "sim_time": 0, "values": {}}',  # no seq
        b"{}",
        b"\x00",
        b'{"device": "distance", "tick": 1',  # truncated JSON
    ):
        client.put("alex/signal/distance", bad)
    assert service.stats().rejected == 8 and service.latest == {}
    assert service.barrier._pending == {}  # nothing of it reached the barrier either


def test_a_sample_naming_an_undeclared_signal_is_rejected_whole(rig):
    _hub, service, client, _actions, _ = rig
    _sample(client, "distance", {"range": 1.0, "speed": 3.0}, tick=1)
    assert service.stats().rejected == 1 and service.latest == {}
    assert service.barrier._pending == {}


def test_a_sample_on_another_devices_key_is_rejected(rig):
    _hub, service, client, _actions, _ = rig
    forged = DeviceSample(device="light", tick=1, sim_time=0.0, seq=1, values={"range": 0.1})
    client.put("alex/signal/distance", encode(forged))
    assert service.stats().rejected == 1 and service.latest == {}


def test_a_declared_signal_missing_from_a_sample_is_absent_for_that_tick(rig):
    hub, service, client, _actions, _ = rig

    class Pair(Sensor):
        id = "pair"
        signals = (SignalSpec(name="a", min=0.0, max=1.0), SignalSpec(name="b", min=0.0, max=1.0))
        source = "rover"

        def read(self, raw):
            return {}

    DeviceRunner(Pair(), hub.attach()).start()
    _wait(lambda: "pair" in service.sensors)
    seen = []
    propose = service.alex.propose
    service.alex.propose = lambda obs, **kw: seen.append(dict(obs)) or propose(obs, **kw)
    for tick, values in ((1, {"a": 0.5, "b": 0.5}), (2, {"a": 0.25})):
        _signal(client, "distance/range", 1.0, tick)
        _sample(client, "pair", values, tick)
        assert _act_ready(service).tick == tick  # a sample with b missing is not waited on
    assert seen[-1] == {"distance/range": 1.0, "pair/a": 0.25}  # b absent, not its old 0.5
    assert "pair/b" not in service.latest and service.stats().rejected == 0


def test_a_late_device_counts_with_its_latest_values(rig):
    hub, service, client, _actions, _ = rig
    DeviceRunner(Light(), hub.attach()).start()
    _wait(lambda: "light" in service.sensors)
    service.barrier.deadline_s = 0.0
    _signal(client, "distance/range", 1.0, tick=1)
    _signal(client, "light/lux", 3.0, tick=1)
    _act_ready(service)
    seen = []
    propose = service.alex.propose
    service.alex.propose = lambda obs, **kw: seen.append(dict(obs)) or propose(obs, **kw)
    _signal(client, "distance/range", 0.5, tick=2)  # light's tick-2 sample never comes
    assert _act_ready(service).tick == 2
    assert seen == [{"distance/range": 0.5, "light/lux": 3.0}]


def test_a_sample_before_its_device_is_described_is_dropped():
    hub = MemoryBus()
    service = LearnerService(Alex(action_range=(-1.0, 1.0)), hub.attach(), "left-wheel")
    service.start()
    client = hub.attach()
    client.declare_token("alex/device/ghost")  # alive, but no describe queryable
    _wait(lambda: "ghost" in service.alive)
    _sample(client, "ghost", {"x": 1.0}, tick=1)
    assert service.latest == {} and service.stats().rejected == 0
    hub.close()


def test_late_sample_of_a_departed_sensor_is_dropped(rig):
    _hub, service, client, _actions, sensor_runner = rig
    sensor_runner.bus.close()
    _signal(client, "distance/range", 1.0, tick=9)  # arrives after the token went
    assert "distance/range" not in service.latest


def test_huge_values_never_reach_the_learner(rig):
    _hub, service, client, _actions, _ = rig
    client.put(
        "alex/signal/distance",
        b'{"device": "distance", "tick": 1, "sim_time": 0.0, "seq": 1, "values": {"range": 1e300}}',
    )
    assert service.stats().rejected == 1 and service.latest == {}
    with pytest.raises(ValueError, match="exceeds"):
        service.alex.step({"distance/range": 1e300}, tutor_action=1.0)
    assert service.alex.n_agents == 0


def test_in_real_time_it_acts_once_every_sensor_has_spoken_and_never_on_nothing_new():
    hub = MemoryBus()
    DeviceRunner(Range(), hub.attach()).start()
    DeviceRunner(Light(), hub.attach()).start()
    service = LearnerService(
        Alex(action_range=(-100.0, 100.0)), hub.attach(), "left-wheel", clock="realtime"
    ).start()
    client = hub.attach()
    _wait(lambda: len(service.sensors) == 2)
    period = 1.0 / service.rate_hz
    assert service.realtime_wait(100.0) == period  # nothing new: no act, however long
    _signal(client, "distance/range", 1.0, tick=1)
    assert service.realtime_wait(100.0) is None  # never acted yet: act on what there is
    service.fresh.clear()
    service.last_act = 100.0
    _signal(client, "distance/range", 1.0, tick=2)
    assert service.realtime_wait(100.01) == pytest.approx(period - 0.01)  # light not yet
    _signal(client, "light/lux", 3.0, tick=2)
    assert service.realtime_wait(100.01) == pytest.approx(period / 2 - 0.01)  # not too soon
    assert service.realtime_wait(100.0 + period / 2) is None  # every sensor spoke
    service.fresh.clear()
    _signal(client, "light/lux", 3.0, tick=3)
    assert service.realtime_wait(100.0 + period + 1e-9) is None  # a period on: act on what came
    hub.close()


def _world_tick(client, tick: int) -> None:
    from schemas.world import WorldTick

    client.put(
        "alex/world/tick",
        encode(WorldTick(tick=tick, sim_time=tick / 20, episode=0, clock="lockstep")),
    )


def test_a_sample_from_the_future_of_the_worlds_clock_is_rejected(rig):
    _hub, service, client, actions, _ = rig
    _world_tick(client, 10)
    _signal(client, "distance/range", 1.5, tick=99999999)
    assert service.stats().rejected == 1
    assert service.latest_tick == -1 and service.latest == {}
    assert _act_ready(service) is None  # the barrier never saw it
    _signal(client, "distance/range", 1.0, tick=11)  # just ahead of world/tick: in margin
    action = _act_ready(service)
    assert action.tick == 11 and service.latest_tick == 11


def test_a_tutor_message_from_the_future_is_rejected(rig):
    _hub, service, client, _actions, _ = rig
    token = client.declare_token("alex/tutor/left-wheel")
    _world_tick(client, 1)
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=50.0, tick=99999999)))
    assert service.stats().rejected == 1
    _signal(client, "distance/range", 1.5, tick=1)
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=100.0, tick=1)))
    assert _act_ready(service).tick == 1  # the barrier follows the world's clock
    token.close()


def test_before_any_world_tick_every_sample_tick_is_taken(rig):
    _hub, service, client, _actions, _ = rig  # a world-less system (self-timed sensors)
    _signal(client, "distance/range", 1.5, tick=5000)
    assert service.stats().rejected == 0 and service.latest_tick == 5000


@pytest.mark.parametrize("source", ["virtual", "human"])
def test_a_tutor_value_outside_the_action_range_is_refused_not_learnt(rig, source):
    _hub, service, client, _actions, _ = rig
    token = client.declare_token("alex/tutor/left-wheel")
    _signal(client, "distance/range", 1.5, tick=1)
    tick = 1 if source == "virtual" else None
    client.put("alex/tutor/left-wheel", encode(TutorAction(value=150.0, tick=tick, source=source)))
    assert service.stats().rejected == 1 and service.human is None
    assert _act_ready(service) is None  # no false demonstration of 100: still waiting
    assert service.alex.n_agents == 0
    token.close()


def test_the_start_up_line_says_what_the_learner_resumes(tmp_path):
    from services.learner.__main__ import resumes

    store = tmp_path / "left-wheel.sqlite"
    alex = Alex(action_range=(-100.0, 100.0), store=store)
    assert resumes("left-wheel", alex, str(store)) == (
        f"left-wheel: starts with no agents (store {store})"
    )
    alex.step({"distance/range": 1.0}, 50.0)
    alex.close()
    again = Alex(action_range=(-100.0, 100.0), store=store)
    assert resumes("left-wheel", again, str(store)) == (
        f"left-wheel: resumes 1 agent and 1 demonstration from {store} "
        "(alex forget left-wheel starts afresh)"
    )
    again.close()
    assert resumes("left-wheel", Alex(), None) == "left-wheel: no store, learning in memory only"


def test_in_real_time_a_silent_sensor_is_left_out_until_it_speaks():
    """A sensor alive but silent (frozen, its world stopped) used to leave its last
    values in every later observation: the learner commanded on frozen readings."""
    hub = MemoryBus()
    DeviceRunner(Range(), hub.attach()).start()
    DeviceRunner(Light(), hub.attach()).start()
    service = LearnerService(
        Alex(action_range=(-100.0, 100.0)),
        hub.attach(),
        "left-wheel",
        clock="realtime",
        silent_s=1.0,
    ).start()
    client = hub.attach()
    _wait(lambda: len(service.sensors) == 2)
    _signal(client, "distance/range", 1.0, tick=1)
    _signal(client, "light/lux", 3.0, tick=1)
    start = service.heard["light"]
    service.heard["distance"] = start + 2.0  # distance goes on, light falls silent
    with service._cond:
        service.notice_silence(start + 1.5)
    assert service.latest == {"distance/range": 1.0}
    assert service.stats().silent == ("light",) and service.stats().silences == 1
    service.fresh, service.last_act = {"distance"}, start + 1.5
    # distance alone is every sensor that speaks: no full period's wait for light
    assert service.realtime_wait(start + 1.5 + 0.5 / service.rate_hz + 1e-9) is None
    _signal(client, "light/lux", 4.0, tick=2)
    assert service.latest["light/lux"] == 4.0 and service.stats().silent == ()
    hub.close()
