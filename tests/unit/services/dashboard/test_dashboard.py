"""The dashboard without Zenoh: the hand tutor's held keys, the live view's bookkeeping
and the HTTP API's rules, on the in-memory bus and a real HTTP server on loopback."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest

from alex_platform.memory_bus import MemoryBus
from schemas.actions import Action, TutorAction
from schemas.keyspace import decode, encode
from schemas.run import TutorStatus
from schemas.signals import DeviceSample
from schemas.world import Obstacle, Pose, WorldLayout, WorldTruth
from services.dashboard.hand_tutor import HOLD_S, HandTutor, UnknownCommand
from services.dashboard.live import LAYOUT_ASK_S, LiveView
from services.dashboard.queries import LearnerQueries
from services.dashboard.server import MAX_BODY, DashboardServer


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def tutor_messages(bus: MemoryBus) -> list[tuple[str, TutorAction]]:
    got: list = []
    bus.subscribe("alex/tutor/*", lambda m: got.append((m.key, decode(m.key, m.payload))))
    return got


# --- the hand tutor ------------------------------------------------------------------
def test_a_held_key_is_sent_to_both_wheels_as_a_human_demonstration():
    bus = MemoryBus()
    got = tutor_messages(bus)
    hand = HandTutor(bus, clock=Clock())
    hand.press("arc_left")
    assert hand.publish_once() == 2
    assert sorted((k, m.value, m.source) for k, m in got) == [
        ("alex/tutor/left-wheel", 50.0, "human"),
        ("alex/tutor/right-wheel", 100.0, "human"),
    ]


def test_nothing_held_sends_nothing_so_the_learners_act():
    bus = MemoryBus()
    got = tutor_messages(bus)
    assert HandTutor(bus, clock=Clock()).publish_once() == 0
    assert got == []


def test_a_key_not_repeated_expires_and_a_repeat_keeps_it():
    clock = Clock()
    hand = HandTutor(MemoryBus(), clock=clock)
    hand.press("forward")
    clock.now += HOLD_S * 0.8
    hand.press("forward")  # the page repeats a held key
    clock.now += HOLD_S * 0.8
    assert hand.held() == {"left-wheel": 100.0, "right-wheel": 100.0}
    clock.now += HOLD_S * 0.5  # no repeat: a closed tab, a lost network
    assert hand.held() == {}


def test_wheels_and_door_are_held_and_released_apart():
    hand = HandTutor(MemoryBus(), clock=Clock())
    hand.press("spin_right")
    hand.press("door_open")
    assert hand.held() == {"left-wheel": 50.0, "right-wheel": -50.0, "door": 1.0}
    hand.release("wheels")
    assert hand.held() == {"door": 1.0}
    hand.press("stop")  # a demonstrated stop is a command, not a release
    hand.release()
    assert hand.held() == {}


def test_an_unknown_command_is_refused():
    with pytest.raises(UnknownCommand, match="fly"):
        HandTutor(MemoryBus()).press("fly")


# --- the live view -------------------------------------------------------------------
def layout(seed: int, episode: int) -> WorldLayout:
    return WorldLayout(
        seed=seed,
        episode=episode,
        x_min=0.0,
        x_max=6.0,
        y_min=0.0,
        y_max=4.0,
        wall_x=4.0,
        door_y=2.0,
        door_width=0.6,
        obstacles=(Obstacle(x=1.0, y=1.0, half_x=0.1, half_y=0.2),),
        start=Pose(x=0.5, y=0.5, yaw=0.0),
        goal_x=5.35,
        goal_y=2.0,
    )


def truth(seed: int, episode: int, tick: int = 1) -> WorldTruth:
    return WorldTruth(
        tick=tick,
        sim_time=tick / 20,
        episode=episode,
        seed=seed,
        x=1.0,
        y=1.0,
        yaw=0.0,
        door_opening=0.0,
        area="A",
        collisions=0,
        in_collision=False,
        complete=False,
        door_motor=False,
    )


def sample(signal: str, value: float, tick: int = 1, **more: float) -> bytes:
    """One device sample: `signal` is `<device>/<name>`; `more`, its other signals."""
    device, name = signal.split("/")
    return encode(
        DeviceSample(
            device=device, tick=tick, sim_time=tick / 20, seq=tick, values={name: value, **more}
        )
    )


def test_signals_and_actions_show_and_bad_payloads_are_counted_not_shown():
    bus = MemoryBus()
    view = LiveView(bus)
    bus.put("alex/signal/distance", sample("distance/range", 0.8, 3))
    bus.put(
        "alex/signal/distance",
        b'{"device": "distance", "tick": 4, "sim_time": 0, "seq": 4, "values": {"range": NaN}}',
    )
    bus.put("alex/signal/camera", b"not json")
    bus.put("alex/signal/camera", sample("distance/range", 0.1))  # on another device's key
    bus.put(
        "alex/action/left-wheel",
        encode(Action(value=100.0, origin="alex", agent_id=7, utility=0.5, tick=3)),
    )
    snap = view.snapshot()
    assert snap["signals"] == {"distance/range": {"value": 0.8, "tick": 3}}
    assert snap["actions"]["left-wheel"]["origin"] == "alex"
    assert snap["actions"]["left-wheel"]["agent_id"] == 7
    assert snap["rejected"] == 3
    json.dumps(snap)  # JSON-ready as it is


def test_a_device_that_leaves_is_greyed_then_dropped_with_its_signals():
    import services.dashboard.live as live

    bus = MemoryBus()
    clock = Clock()
    view = LiveView(bus, clock=clock)
    camera = bus.attach()
    token = camera.declare_token("alex/device/camera")
    camera.put("alex/signal/camera", sample("camera/white_x", 80.0))
    bus.put("alex/signal/distance", sample("distance/range", 1.0))
    assert view.snapshot()["devices"] == ["camera"]
    token.close()
    clock.now += 1.0
    snap = view.snapshot()
    assert snap["devices"] == [] and snap["departed"] == {"camera": 1.0}
    assert list(snap["signals"]) == ["camera/white_x", "distance/range"]  # still listed, gone
    clock.now += live.DEPARTED_S
    snap = view.snapshot()
    assert snap["departed"] == {} and list(snap["signals"]) == ["distance/range"]
    assert list(view.history(300)) == ["distance/range"]


def test_a_device_back_before_it_is_dropped_is_no_longer_departed():
    bus = MemoryBus()
    view = LiveView(bus, clock=Clock())
    camera = bus.attach()
    camera.declare_token("alex/device/camera").close()
    assert view.snapshot()["departed"] == {"camera": 0.0}
    camera.declare_token("alex/device/camera")
    assert view.snapshot()["departed"] == {} and view.snapshot()["devices"] == ["camera"]


def test_each_panel_says_how_old_its_latest_message_is():
    bus = MemoryBus()
    clock = Clock()
    view = LiveView(bus, clock=clock)
    ages = view.snapshot()["ages"]
    assert ages == {"camera": None, "signals": None, "tutor_status": None}  # nothing heard yet
    bus.put("alex/signal/distance", sample("distance/range", 1.0))
    clock.now += 2.5
    bus.put(
        "alex/action/left-wheel",
        encode(Action(value=100.0, origin="alex", agent_id=7, utility=0.5, tick=3)),
    )
    snap = view.snapshot()
    assert snap["ages"]["signals"] == 2.5 and snap["ages"]["actions"] == 0.0
    assert snap["signal_ages"] == {"distance/range": 2.5}
    assert snap["camera"] is None  # no frame: the page asks for none


def test_signal_history_keeps_minutes_at_a_bounded_rate():
    import services.dashboard.live as live

    bus = MemoryBus()
    clock = Clock()
    view = LiveView(bus, clock=clock)
    for tick in range(1, 20 * 400):  # 400 s at 20 Hz
        clock.now += 0.05
        bus.put("alex/signal/distance", sample("distance/range", tick / 1000, tick))
    kept = view.history(300)["distance/range"]
    assert 300 / live.HISTORY_STEP_S / 2 < len(kept) <= 300 / live.HISTORY_STEP_S + 1
    assert kept[0][0] >= 299 and kept[-1] == [0.0, 7.999]  # oldest first, seconds ago
    assert len(view.history(10)["distance/range"]) <= 10 / live.HISTORY_STEP_S + 1


def test_the_virtual_tutors_mode_is_shown_from_its_status():
    bus = MemoryBus()
    view = LiveView(bus, clock=Clock())
    assert view.snapshot()["tutor_status"] is None
    status = TutorStatus(
        tick=3, episode=0, mode="demonstrate", phase="done", finished=True, demonstrating=False
    )
    bus.put("alex/run/tutor/status", encode(status))
    assert view.snapshot()["tutor_status"] == {
        "mode": "demonstrate",
        "phase": "done",
        "finished": True,
        "demonstrating": False,
    }


def test_a_signal_missing_from_a_devices_sample_leaves_the_panel():
    bus = MemoryBus()
    view = LiveView(bus)
    bus.put("alex/signal/camera", sample("camera/white_x", 80.0, 1, white_y=60.0))
    assert list(view.snapshot()["signals"]) == ["camera/white_x", "camera/white_y"]
    bus.put("alex/signal/camera", sample("camera/white_y", 50.0, 2))
    assert view.snapshot()["signals"] == {"camera/white_y": {"value": 50.0, "tick": 2}}


def test_a_new_episode_clears_the_trail_and_a_late_view_asks_for_the_layout():
    bus = MemoryBus()
    bus.declare_queryable("alex/world/layout", lambda _k, _p: encode(layout(5, 0)))
    view = LiveView(bus)
    assert view.snapshot()["layout"]["seed"] == 5  # queried: it was put before the view came
    bus.put("alex/world/truth", encode(truth(seed=5, episode=0)))
    assert view.snapshot()["trail"] == [(1.0, 1.0)]
    bus.put("alex/world/layout", encode(layout(6, 1)))
    snap = view.snapshot()
    assert snap["layout"]["seed"] == 6 and snap["trail"] == []


def test_truths_of_an_episode_whose_layout_never_came_make_the_view_ask_for_it():
    """A layout put while the router was away is lost; the truths of its episode still
    come, and the view asks the world for the layout, at most every LAYOUT_ASK_S."""
    bus, clock = MemoryBus(), Clock()
    current = {"layout": layout(5, 0)}
    bus.declare_queryable("alex/world/layout", lambda _k, _p: encode(current["layout"]))
    view = LiveView(bus, clock=clock)
    assert view.snapshot()["layout"]["seed"] == 5 and view.layout_queries == 1
    current["layout"] = layout(6, 1)  # a new episode, its put lost
    bus.put("alex/world/truth", encode(truth(seed=6, episode=1)))
    assert view.snapshot()["layout"]["seed"] == 5  # asked too recently: waits
    clock.now += LAYOUT_ASK_S + 1
    snap = view.snapshot()
    assert snap["layout"]["seed"] == 6 and view.layout_queries == 2
    clock.now += LAYOUT_ASK_S + 1
    view.snapshot()
    assert view.layout_queries == 2  # the truths' episode has its layout: nothing asked


def test_the_dashboards_refusals_are_on_its_stats_queryable(server):
    srv, bus = server
    bus.put("alex/signal/distance", b"not json")
    assert call(srv.url + "/api/hand", b'{"command": "fly"}')[0] == 400
    [reply] = bus.get("alex/run/dashboard/stats")
    stats = decode("alex/run/dashboard/stats", reply.payload)
    assert (stats.rejected, stats.bad_requests, stats.callback_errors) == (1, 1, 0)
    srv.dashboard.close()
    assert bus.get("alex/run/dashboard/stats") == []


def test_a_person_and_the_virtual_tutor_are_shown_apart_while_they_speak(monkeypatch):
    import services.dashboard.live as live

    bus = MemoryBus()
    now = [10.0]
    view = LiveView(bus, clock=lambda: now[0])
    bus.put("alex/tutor/left-wheel", encode(TutorAction(value=None, source="virtual")))
    bus.put("alex/tutor/left-wheel", encode(TutorAction(value=-50.0, source="human")))
    bus.put("alex/tutor/left-wheel", encode(TutorAction(value=None, source="virtual")))
    assert view.snapshot()["tutor"] == {"left-wheel": {"virtual": None, "human": -50.0}}
    now[0] += live.TUTOR_FRESH_S + 0.01
    bus.put("alex/tutor/left-wheel", encode(TutorAction(value=100.0, source="virtual")))
    assert view.snapshot()["tutor"] == {"left-wheel": {"virtual": 100.0}}


def test_each_learner_says_what_matters_and_where_it_is_ambiguous():
    from schemas.learner import Ambiguities, AmbiguitiesReply, LearnerStats, RelevanceReply

    bus = MemoryBus()
    for effector, agents in (("right-wheel", 4), ("left-wheel", 9)):
        bus.declare_queryable(
            f"alex/learner/{effector}/stats",
            lambda _k, _p, e=effector, n=agents: encode(
                LearnerStats(
                    effector=e,
                    ticks=50,
                    demonstrations=40,
                    agreements=30,
                    agents=n,
                    created=n,
                    destroyed=0,
                    rejected=0,
                )
            ),
        )
    bus.declare_queryable(
        "alex/learner/left-wheel/relevance",
        lambda _k, _p: encode(
            RelevanceReply(
                effector="left-wheel", scores={"distance/range": 0.2, "camera/white_x": 0.9}
            )
        ),
    )
    bus.declare_queryable("alex/learner/right-wheel/relevance", lambda _k, _p: b"garbage")
    bus.declare_queryable(
        "alex/learner/left-wheel/ambiguities",
        lambda _k, _p: encode(
            AmbiguitiesReply(
                effector="left-wheel",
                ambiguities=Ambiguities(
                    overlaps=[], n_overlaps=3, inconsistent_rate=0.25, window=40, radius=0.01
                ),
            )
        ),
    )
    view = LiveView(bus)
    learners = LearnerQueries(bus, "alex", view.rejections, view.last_action).learners()
    assert view.snapshot()["rejected"] == 1  # the garbage reply
    assert [(x["effector"], x["agents"]) for x in learners] == [
        ("left-wheel", 9),
        ("right-wheel", 4),
    ]
    assert list(learners[0]["relevance"]) == ["camera/white_x", "distance/range"]  # most first
    assert learners[0]["ambiguity"] == {"overlaps": 3, "inconsistent_rate": 0.25, "window": 40}
    assert "relevance" not in learners[1] and "ambiguity" not in learners[1]


def test_the_camera_frame_is_served_as_png_with_its_colours_and_bad_frames_counted(monkeypatch):
    import cv2
    import numpy as np

    import services.dashboard.live as live
    from schemas.frames import FrameHeader, encode_frame

    bus = MemoryBus()
    now = [10.0]
    view = LiveView(bus, clock=lambda: now[0])
    assert view.camera_png() is None
    rgb = np.zeros((12, 16, 3), np.uint8)
    rgb[:, :8] = (255, 0, 0)  # red on the left, as the world renders RGB
    header = FrameHeader(tick=4, sim_time=0.2, height=12, width=16, channels=3)
    bus.put("alex/world/raw/camera", encode_frame(header, rgb))
    bus.put("alex/world/raw/camera", b"\x00\x00\x00\x09not a header")
    png = view.camera_png()
    back = cv2.cvtColor(
        cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB
    )
    assert (back == rgb).all()
    assert view.camera_png() is png  # encoded once per frame
    assert view.snapshot()["rejected"] == 1
    rgb[:] = (0, 0, 255)  # the next frame, with the same tick (as after a world reset)
    bus.put("alex/world/raw/camera", encode_frame(header, rgb))
    back = cv2.imdecode(np.frombuffer(view.camera_png(), np.uint8), cv2.IMREAD_COLOR)
    assert (back == (255, 0, 0)).all()  # blue, as BGR
    grey = FrameHeader(tick=5, sim_time=0.25, height=12, width=16, channels=2)
    bus.put("alex/world/raw/camera", encode_frame(grey, np.full((12, 16, 2), 7, np.uint8)))
    assert cv2.imdecode(np.frombuffer(view.camera_png(), np.uint8), cv2.IMREAD_GRAYSCALE).max() == 7
    now[0] += live.FRAME_FRESH_S + 0.01  # no frame since: the camera left, its last is stale
    assert view.camera_png() is None


def contexts_reply(effector: str, n_agents: int) -> bytes:
    from schemas.learner import AgentView, Bound, ContextsReply, SignalView, Snapshot, Stats

    signals = [
        SignalView(
            id="distance/range", declared_min=0.0, declared_max=2.0, min=0.0, max=2.0, span=2.0
        ),
        SignalView(
            id="camera/white_x",
            declared_min=-1.0,
            declared_max=160.0,
            min=-1.0,
            max=159.0,
            span=160.0,
        ),
        SignalView(
            id="encoders/left", declared_min=None, declared_max=None, min=None, max=None, span=1.0
        ),
    ]  # no extent yet
    agents = [
        AgentView(
            id=k,
            action=100.0,
            utility=k * 7 % 20 / 20,
            times_valid=k,
            times_right=k,
            times_wrong=0,
            bounds={
                "distance/range": Bound(lo=0.5, hi=1.0 + k / 20),
                "camera/white_x": Bound(lo=None, hi=None)
                if k < 19
                else Bound(lo=200.0, hi=None),  # beyond its extent, one-sided
                "encoders/left": Bound(lo=None, hi=None) if k < 19 else Bound(lo=-5.0, hi=5.0),
            },
        )
        for k in range(n_agents)
    ]
    stats = Stats(
        ticks=1,
        demonstrations=1,
        agreements=1,
        agents_created=n_agents,
        agents_destroyed=0,
        n_agents=n_agents,
        n_signals=2,
        agreement_rate=1.0,
        agents_per_demonstration=1.0,
    )
    return encode(
        ContextsReply(
            effector=effector,
            snapshot=Snapshot(
                action_range=(-100.0, 100.0),
                action_tolerance=1.0,
                signals=signals,
                agents=agents,
                stats=stats,
            ),
        )
    )


def test_a_learners_agents_come_most_valid_first_with_bounds_as_fractions(server):
    srv, bus = server
    bus.declare_queryable(
        "alex/learner/left-wheel/contexts", lambda _k, _p: contexts_reply("left-wheel", 20)
    )
    status, reply = call(srv.url + "/api/agents/left-wheel")
    assert status == 200 and reply["n_agents"] == 20
    assert [a["id"] for a in reply["agents"]] == list(range(19, 7, -1))  # 12 shown
    first = reply["agents"][0]
    assert first["bounds"] == {
        "distance/range": {"lo": 0.5, "hi": 1.95, "at": [0.25, 0.975]},  # of 0..2
        "camera/white_x": {"lo": 200.0, "hi": None, "at": [1.0, 1.0]},  # past its extent
        "encoders/left": {"lo": -5.0, "hi": 5.0, "at": None},  # no extent: no bar
    }
    assert reply["agents"][-1]["bounds"] == {  # white_x and encoders unbounded: "any"
        "distance/range": {"lo": 0.5, "hi": 1.4, "at": [0.25, 0.7]}
    }
    assert call(srv.url + "/api/agents/right-wheel")[0] == 404  # no such learner answers
    for bad in ("*", "left-wheel%2Fstats", "left-wheel/", "left-wheel?x=1", ""):
        assert call(srv.url + "/api/agents/" + bad)[0] == 400, bad
    bus.declare_queryable("alex/learner/door/contexts", lambda _k, _p: b"{}")
    assert call(srv.url + "/api/agents/door")[0] == 502  # answered, unreadable


def test_a_learners_agents_come_in_the_order_asked_with_the_one_behind_its_last_action(server):
    srv, bus = server
    bus.declare_queryable(
        "alex/learner/left-wheel/contexts", lambda _k, _p: contexts_reply("left-wheel", 20)
    )
    ids = lambda reply: [a["id"] for a in reply["agents"]]  # noqa: E731
    status, reply = call(srv.url + "/api/agents/left-wheel?top=3&order=utility")
    assert status == 200 and ids(reply) == [17, 14, 11]  # utilities 0.95, 0.9, 0.85
    assert reply["proposer"] is None and not any(a["proposer"] for a in reply["agents"])
    assert ids(call(srv.url + "/api/agents/left-wheel?order=newest&top=2")[1]) == [19, 18]
    assert len(call(srv.url + "/api/agents/left-wheel?top=500")[1]["agents"]) == 20

    # the learner last acted with agent 2, far down the most-often-valid order: listed last
    bus.put(
        "alex/action/left-wheel",
        encode(Action(value=100.0, origin="alex", agent_id=2, utility=0.3, tick=9)),
    )  # (synchronous)
    reply = call(srv.url + "/api/agents/left-wheel?top=3")[1]
    assert ids(reply) == [19, 18, 17, 2] and reply["listed"] == 3
    assert [a["proposer"] for a in reply["agents"]] == [False, False, False, True]
    assert (reply["proposer"], reply["proposer_origin"]) == (2, "alex")
    bus.put(
        "alex/action/left-wheel",
        encode(Action(value=50.0, origin="tutor", agent_id=18, utility=0.3, tick=10)),
    )
    reply = call(srv.url + "/api/agents/left-wheel?top=3")[1]  # among them: not twice
    assert ids(reply) == [19, 18, 17] and reply["proposer_origin"] == "tutor"
    assert [a["proposer"] for a in reply["agents"]] == [False, True, False]

    for bad in (
        "top=0",
        "top=501",
        "top=-1",
        "top=2.5",
        "top=",
        "order=best",
        "top=3&top=4",
        "sort=valid",
        "top=3&x=1",
        "&&",
    ):
        status, reply = call(srv.url + "/api/agents/left-wheel?" + bad)
        assert status == 400 and reply["error"], bad


# --- the HTTP API --------------------------------------------------------------------
@pytest.fixture
def server():
    bus = MemoryBus()
    with DashboardServer(bus, port=0) as srv:
        yield srv, bus


def call(url: str, body: bytes | None = None, **headers: str) -> tuple[int, dict | str]:
    headers = {"Content-Type": "application/json", **headers} if body is not None else headers
    request = urllib.request.Request(
        url, data=body, method="POST" if body is not None else "GET", headers=headers
    )
    try:
        with urllib.request.urlopen(request, timeout=5) as reply:
            status, text, ctype = reply.status, reply.read().decode(), reply.headers["Content-Type"]
    except urllib.error.HTTPError as err:
        status, text, ctype = err.code, err.read().decode(), err.headers["Content-Type"]
    return status, json.loads(text) if ctype == "application/json" else text


def test_the_page_and_the_api_are_served_on_loopback(server):
    srv, _ = server
    assert srv.url.startswith("http://127.0.0.1:")
    status, page = call(srv.url + "/")
    assert status == 200 and "Teach by hand" in page
    status, config = call(srv.url + "/api/config")
    assert status == 200 and "forward" in config["commands"]
    assert call(srv.url + "/nowhere")[0] == 404
    assert call(srv.url + "/api/camera.png?t=1")[0] == 404  # no camera yet


def test_a_command_posted_is_held_and_reaches_the_bus(server):
    srv, bus = server
    got = tutor_messages(bus)
    status, reply = call(srv.url + "/api/hand", b'{"command": "back"}')
    assert status == 200 and reply["held"] == {"left-wheel": -50.0, "right-wheel": -50.0}
    srv.dashboard.hand.publish_once()
    assert {m.value for _, m in got} == {-50.0}
    status, reply = call(srv.url + "/api/hand", b'{"release": "all"}')
    assert status == 200 and reply["held"] == {}


@pytest.mark.parametrize(
    "body, status",
    [
        (b"{not json", 400),
        (b"[1, 2]", 400),
        (b'{"command": "fly"}', 400),
        (b'{"command": ["forward"]}', 400),
        (b'{"command": "forward", "speed": 9}', 400),
        (b'{"release": "everything"}', 400),
        (b"x" * (MAX_BODY + 1), 413),
    ],
)
def test_a_bad_request_is_refused_counted_and_sends_nothing(server, body, status):
    srv, bus = server
    got = tutor_messages(bus)
    code, reply = call(srv.url + "/api/hand", body)
    assert code == status and reply["error"]
    srv.dashboard.hand.publish_once()
    assert got == []
    assert call(srv.url + "/api/state")[1]["bad_requests"] == 1


def raw_post(url: str, length: str, body: bytes) -> int:
    """A POST with a Content-Length of our choosing (urllib would set it right)."""
    import http.client
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=5)
    try:
        conn.putrequest("POST", parts.path)
        conn.putheader("Content-Type", "application/json")
        conn.putheader("Content-Length", length)
        conn.endheaders()
        conn.send(body)
        return conn.getresponse().status
    finally:
        conn.close()


def test_a_negative_or_garbled_length_or_deep_json_is_refused_not_read(server):
    srv, bus = server
    got = tutor_messages(bus)
    assert raw_post(srv.url + "/api/hand", "-1", b'{"command": "forward"}' + b" " * 5000) == 400
    assert raw_post(srv.url + "/api/hand", "many", b'{"command": "forward"}') == 400
    deep = b"[" * 1500
    assert raw_post(srv.url + "/api/hand", str(len(deep)), deep) == 400
    srv.dashboard.hand.publish_once()
    assert got == []
    assert call(srv.url + "/api/state")[1]["bad_requests"] == 3


def test_another_site_in_the_browser_cannot_drive_or_read(server):
    srv, bus = server
    got = tutor_messages(bus)
    port = srv.url.rsplit(":", 1)[1]
    forward = b'{"command": "forward"}'
    # a cross-site form or text post needs no preflight: refused for its type
    assert call(srv.url + "/api/hand", forward, **{"Content-Type": "text/plain"})[0] == 415
    assert call(srv.url + "/api/hand", forward, Origin="http://evil.example")[0] == 403
    # DNS rebinding: the evil name resolving to 127.0.0.1 still says its own Host
    assert call(srv.url + "/api/state", Host=f"evil.example:{port}")[0] == 403
    assert call(srv.url + "/api/hand", forward, Host=f"evil.example:{port}")[0] == 403
    srv.dashboard.hand.publish_once()
    assert got == []
    # the page itself: its own origin, and the loopback names
    assert call(srv.url + "/api/hand", forward, Origin=srv.url)[0] == 200
    assert call(srv.url + "/api/state", Host=f"localhost:{port}")[0] == 200


def test_nothing_is_sent_once_the_dashboard_has_closed():
    bus = MemoryBus()
    got = tutor_messages(bus)
    srv = DashboardServer(bus, port=0).start()
    srv.dashboard.hand.press("forward")
    srv.close()
    n = len(got)
    time.sleep(0.3)
    assert len(got) == n
    DashboardServer(bus, port=0).close()  # closing one never started does not hang


def test_the_dashboard_listens_on_loopback_unless_told(monkeypatch):
    from services.dashboard.__main__ import DashboardSettings

    monkeypatch.delenv("ALEX_DASHBOARD_HOST", raising=False)
    assert DashboardSettings().dashboard_host == "127.0.0.1"
    monkeypatch.setenv("ALEX_DASHBOARD_HOSTS", "rover-lab, rover-lab.local")
    assert DashboardSettings().extra_hosts == ("rover-lab", "rover-lab.local")


def test_the_virtual_tutor_mode_is_switched_or_its_absence_said(server):
    srv, bus = server
    assert call(srv.url + "/api/tutor-mode", b'{"mode": "silent"}')[0] == 503
    assert call(srv.url + "/api/tutor-mode", b'{"mode": "asleep"}')[0] == 400
    modes = []

    def tutor(_key, payload):
        modes.append(json.loads(payload)["mode"])
        return encode(
            TutorStatus(
                tick=0, episode=0, mode=modes[-1], phase="", finished=False, demonstrating=False
            )
        )

    bus.declare_queryable("alex/run/tutor", tutor)
    status, reply = call(srv.url + "/api/tutor-mode", b'{"mode": "silent"}')
    assert status == 200 and reply["mode"] == "silent" and modes == ["silent"]


# --- the learners' panel and the pushed events ----------------------------------------
def serve_stats(bus: MemoryBus, effector: str, agents: int):
    from schemas.learner import LearnerStats

    stats = LearnerStats(
        effector=effector,
        ticks=5,
        demonstrations=4,
        agreements=3,
        agents=agents,
        created=agents,
        destroyed=0,
        rejected=0,
    )
    return bus.declare_queryable(f"alex/learner/{effector}/stats", lambda _k, _p: encode(stats))


def test_a_learner_that_stops_answering_is_kept_stale_not_emptied_then_dropped():
    import services.dashboard.learners as learners
    from schemas.learner import RelevanceReply
    from services.dashboard.learners import LearnerPanel

    bus = MemoryBus()
    clock = Clock()
    view = LiveView(bus, clock=clock)
    queries = LearnerQueries(bus, "alex", view.rejections, view.last_action)
    panel = LearnerPanel(queries, view.live_learners, clock=clock, timeout=0.05)
    assert panel.view() == {"learners": [], "age": None, "rounds": 0}
    left, right = serve_stats(bus, "left-wheel", 9), serve_stats(bus, "right-wheel", 4)
    token = bus.declare_token("alex/learner/right-wheel")  # right is alive, left has no token
    relevance = bus.declare_queryable(
        "alex/learner/left-wheel/relevance",
        lambda _k, _p: encode(
            RelevanceReply(effector="left-wheel", scores={"distance/range": 0.5})
        ),
    )
    panel.refresh()
    relevance.close()  # its relevance times out, its stats do not: the last relevance stays
    panel.refresh()
    assert panel.view()["learners"][0]["relevance"] == {"distance/range": 0.5}
    rows = panel.view()["learners"]
    assert [(r["effector"], r["agents"], r["stale"]) for r in rows] == [
        ("left-wheel", 9, False),
        ("right-wheel", 4, False),
    ]
    left.close(), right.close()  # both stop answering (timed out under load, or gone)
    clock.now += 3.0
    panel.refresh()
    view = panel.view()
    assert [(r["effector"], r["agents"], r["stale"], r["age"]) for r in view["learners"]] == [
        ("left-wheel", 9, True, 3.0),
        ("right-wheel", 4, True, 3.0),
    ]
    assert view["age"] == 0.0 and view["rounds"] == 3
    clock.now += learners.DROP_S
    panel.refresh()
    assert [r["effector"] for r in panel.view()["learners"]] == ["right-wheel"]  # token up
    token.close()
    panel.refresh()
    assert panel.view()["learners"] == []


def read_events(url: str, wanted: set[str], timeout: float = 5.0) -> dict[str, dict]:
    """The first event of each name in `wanted` from a Server-Sent Events stream."""
    import http.client
    from urllib.parse import urlsplit

    where = urlsplit(url)
    conn = http.client.HTTPConnection(where.hostname, where.port, timeout=timeout)
    conn.request("GET", where.path)
    reply = conn.getresponse()
    assert reply.status == 200 and reply.headers["Content-Type"] == "text/event-stream"
    got: dict[str, dict] = {}
    name = None
    try:
        while not wanted <= set(got):
            line = reply.fp.readline().decode().rstrip("\n")
            if line.startswith("event: "):
                name = line[len("event: ") :]
            elif line.startswith("data: ") and name is not None:
                got.setdefault(name, json.loads(line[len("data: ") :]))
    finally:
        conn.close()
    return got


def test_the_state_and_the_learners_are_pushed_as_events(server):
    srv, bus = server
    serve_stats(bus, "left-wheel", 7)
    bus.put("alex/signal/distance", sample("distance/range", 0.5, 2))
    events = read_events(srv.url + "/api/events", {"state", "learners"})
    assert events["state"]["signals"] == {"distance/range": {"value": 0.5, "tick": 2}}
    assert "held" in events["state"] and "ages" in events["state"]
    first = events["learners"]
    if not first["learners"]:  # the first event may come before the first round
        first = poll_events_until(srv.url, lambda e: e["learners"])
    assert [(r["effector"], r["agents"]) for r in first["learners"]] == [("left-wheel", 7)]


def poll_events_until(url: str, check, timeout: float = 5.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        event = read_events(url + "/api/events", {"learners"})["learners"]
        if check(event):
            return event
        time.sleep(0.2)
    raise AssertionError("no such learners event")


def test_an_event_stream_ends_when_the_dashboard_closes():
    bus = MemoryBus()
    srv = DashboardServer(bus, port=0).start()
    import http.client
    from urllib.parse import urlsplit

    where = urlsplit(srv.url)
    conn = http.client.HTTPConnection(where.hostname, where.port, timeout=5)
    conn.request("GET", "/api/events")
    reply = conn.getresponse()
    assert reply.fp.readline().startswith(b"event: state")
    started = time.monotonic()
    srv.close()
    while reply.fp.readline():  # the stream ends (no hanging thread keeps writing)
        pass
    assert time.monotonic() - started < 2.0
    conn.close()


def test_the_signal_history_is_asked_for_in_seconds(server):
    srv, bus = server
    bus.put("alex/signal/distance", sample("distance/range", 0.5, 2))
    status, reply = call(srv.url + "/api/history?seconds=300")
    assert status == 200 and reply["seconds"] == 300
    assert [v for _, v in reply["signals"]["distance/range"]] == [0.5]
    assert call(srv.url + "/api/history")[1]["seconds"] == 300
    for bad in ("seconds=0", "seconds=301", "seconds=abc", "x=1", "seconds=1&seconds=2"):
        assert call(srv.url + "/api/history?" + bad)[0] == 400, bad
