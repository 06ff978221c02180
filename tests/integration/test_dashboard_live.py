"""The dashboard as a process on a real Zenoh router, and its page in a real browser
(headless Debian Chromium through Selenium; CI installs both)."""

from __future__ import annotations

import shutil
import threading
import time

import pytest

from alex_platform.settings import free_port
from schemas.actions import Action, TutorAction
from schemas.keyspace import decode, encode
from schemas.signals import DeviceSample
from tests.integration.conftest import (
    http_json,
    poll_until,
    service_env,
    spawn,
    stop,
    wait_for_token,
)

pytestmark = pytest.mark.integration
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture
def dashboard(router, prefix, bus, tmp_path):
    port = free_port()
    env = service_env(router, prefix, ALEX_DASHBOARD_PORT=str(port))
    process = spawn(["-m", "services.dashboard"], env, tmp_path / "dashboard.log")
    try:
        wait_for_token(bus, f"{prefix}/service/dashboard")
        yield f"http://127.0.0.1:{port}"
    finally:
        assert stop(process) == 0, (tmp_path / "dashboard.log").read_text()


class TutorLog:
    """Human tutor messages seen on the bus, with their arrival times."""

    def __init__(self, bus, prefix: str) -> None:
        self.items: list[tuple[float, str, float]] = []
        self._lock = threading.Lock()
        self.handle = bus.subscribe(f"{prefix}/tutor/*", self._on)
        self.prefix = prefix

    def _on(self, message) -> None:
        action = decode(message.key, message.payload, self.prefix)
        if action.source == "human":
            with self._lock:
                self.items.append((time.monotonic(), message.key.rsplit("/", 1)[1], action.value))

    def since(self, t: float) -> list[tuple[str, float]]:
        with self._lock:
            return [(e, v) for at, e, v in self.items if at >= t]


def publish_range(bus, prefix: str, value: float, tick: int) -> None:
    bus.put(
        f"{prefix}/signal/distance",
        encode(
            DeviceSample(
                device="distance", tick=tick, sim_time=tick / 20, seq=tick, values={"range": value}
            )
        ),
    )


def publish_frame(bus, prefix: str, tick: int = 1) -> None:
    import numpy as np

    from schemas.frames import FrameHeader, encode_frame

    pixels = np.full((120, 160, 3), 90, np.uint8)
    header = FrameHeader(tick=tick, sim_time=tick / 20, height=120, width=160, channels=3)
    bus.put(f"{prefix}/world/raw/camera", encode_frame(header, pixels))


def serve_a_learner(bus, prefix: str) -> list:
    """`stats` and `contexts` queryables of a learner with three agents: the most often
    valid is the newest, the highest utility the oldest."""
    from schemas.learner import (
        AgentView,
        Bound,
        ContextsReply,
        LearnerStats,
        SignalView,
        Snapshot,
        Stats,
    )

    stats = LearnerStats(
        effector="left-wheel",
        ticks=9,
        demonstrations=9,
        agreements=8,
        agents=3,
        created=3,
        destroyed=0,
        rejected=0,
    )
    signal = SignalView(
        id="distance/range", declared_min=0.0, declared_max=2.0, min=0.0, max=2.0, span=2.0
    )
    agents = [
        AgentView(
            id=k,
            action=100.0,
            utility=1.0 / k,
            times_valid=10 * k,
            times_right=k,
            times_wrong=0,
            bounds={"distance/range": Bound(lo=0.2 * k, hi=1.0)},
        )
        for k in (1, 2, 3)
    ]
    counters = Stats(
        ticks=9,
        demonstrations=9,
        agreements=8,
        agents_created=3,
        agents_destroyed=0,
        n_agents=3,
        n_signals=1,
        agreement_rate=0.9,
        agents_per_demonstration=0.2,
    )
    contexts = ContextsReply(
        effector="left-wheel",
        snapshot=Snapshot(
            action_range=(-100.0, 100.0),
            action_tolerance=1.0,
            signals=[signal],
            agents=agents,
            stats=counters,
        ),
    )
    base = f"{prefix}/learner/left-wheel"
    return [
        bus.declare_queryable(f"{base}/stats", lambda _k, _p: encode(stats)),
        bus.declare_queryable(f"{base}/contexts", lambda _k, _p: encode(contexts)),
    ]


def test_the_live_signals_show_and_a_held_command_drives_until_released(dashboard, bus, prefix):
    seen = TutorLog(bus, prefix)

    def signals():  # published until seen: the dashboard's subscription may still be new
        publish_range(bus, prefix, 0.75, 1)
        return http_json(dashboard + "/api/state")["signals"]

    assert poll_until(signals, 10) == {"distance/range": {"value": 0.75, "tick": 1}}
    bus.put(f"{prefix}/signal/distance", b'{"device": "distance", "values": {"range": "far"}}')
    poll_until(lambda: http_json(dashboard + "/api/state")["rejected"] == 1, 10)

    start = time.monotonic()
    http_json(dashboard + "/api/hand", {"command": "forward"})
    poll_until(lambda: {("left-wheel", 100.0), ("right-wheel", 100.0)} <= set(seen.since(start)), 5)
    http_json(dashboard + "/api/hand", {"release": "wheels"})
    time.sleep(0.3)  # a message already on its way may still land
    quiet = time.monotonic()
    time.sleep(0.5)
    assert seen.since(quiet) == []


def test_an_unrepeated_command_stops_by_itself(dashboard, bus, prefix):
    seen = TutorLog(bus, prefix)
    http_json(dashboard + "/api/hand", {"command": "spin_left"})
    time.sleep(1.2)  # HOLD_S is 0.6 s: the page stopped repeating (closed, lost)
    quiet = time.monotonic()
    time.sleep(0.5)
    assert seen.since(0.0) and seen.since(quiet) == []


def assert_let_go(dashboard: str, seen) -> None:
    """The page let go: the hand soon holds nothing (a page still repeating the key would
    keep it held), and, once what was on its way has landed, nothing more is sent."""
    poll_until(lambda: http_json(dashboard + "/api/state")["held"] == {}, 3)
    time.sleep(0.2)
    quiet = time.monotonic()
    time.sleep(0.5)
    assert seen.since(quiet) == []


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    if not (shutil.which(CHROMIUM) and shutil.which(CHROMEDRIVER)):
        pytest.skip("needs Debian's chromium and chromium-driver (.ci/run installs them)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1300,900",
    ):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})  # the console's errors
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def set_width(browser, width: int, height: int = 800) -> None:
    """The page's viewport `width` CSS pixels wide, as a phone's or a small laptop's
    (headless Chromium's windows are never narrower than 500 px, its emulation is)."""
    browser.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 500},
    )


def agent_ids(browser) -> list[str]:
    """The agents listed, read at once (the table may be redrawn between two reads)."""
    return browser.execute_script(
        "return [...document.querySelectorAll('#agents tr[data-agent]')].map(r => r.dataset.agent)"
    )


def test_in_a_browser_the_page_shows_signals_and_a_held_arrow_key_teaches(dashboard, bus, prefix):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    seen = TutorLog(bus, prefix)
    browser = _browser()
    try:
        browser.get(dashboard)
        for tick in range(1, 100):  # a sensor publishing while the page loads
            publish_range(bus, prefix, 1.25, tick)
            cells = browser.find_elements(
                By.CSS_SELECTOR, '#signals tr[data-key="distance/range"] td'
            )
            if cells:
                break
            time.sleep(0.1)
        assert [c.text for c in cells[:2]] == ["distance/range", "1.25"]
        assert browser.find_elements(
            By.CSS_SELECTOR, '#signals tr[data-key="distance/range"] canvas.spark'
        )
        assert browser.find_element(By.ID, "status").text == "live"
        assert browser.find_element(By.ID, "camera").get_attribute("hidden") is not None
        publish_frame(bus, prefix)
        poll_until(lambda: browser.find_element(By.ID, "camera").get_attribute("hidden") is None, 5)

        start = time.monotonic()
        ActionChains(browser).key_down(Keys.ARROW_UP).perform()
        # past HOLD_S (0.6 s), only the page's repeats can keep the command held
        held = poll_until(lambda: [v for e, v in seen.since(start + 0.8) if e == "left-wheel"], 5)
        assert set(held) == {100.0}
        assert "left-wheel 100" in browser.find_element(By.ID, "held").text
        ActionChains(browser).key_up(Keys.ARROW_UP).perform()
        assert_let_go(dashboard, seen)

        # a shortcut is not driving: Ctrl+S holds nothing
        start = time.monotonic()
        ActionChains(browser).key_down(Keys.CONTROL).key_down("s").perform()
        time.sleep(0.5)
        ActionChains(browser).key_up("s").key_up(Keys.CONTROL).perform()
        assert seen.since(start) == []

        # the window losing focus lets go, even with no key-up ever seen
        ActionChains(browser).key_down(Keys.ARROW_LEFT).perform()
        poll_until(lambda: ("left-wheel", -50.0) in seen.since(start), 5)
        browser.execute_script("window.dispatchEvent(new Event('blur'))")
        assert_let_go(dashboard, seen)
        ActionChains(browser).key_up(Keys.ARROW_LEFT).perform()

        # a learner answering on the bus: click it, and its agents are drawn
        handles = serve_a_learner(bus, prefix)
        row = poll_until(
            lambda: browser.find_elements(By.CSS_SELECTOR, '#learners tr[data-key="left-wheel"]'),
            10,
        )
        row[0].click()
        agents = poll_until(lambda: agent_ids(browser), 10)
        assert agents == ["3", "2", "1"]  # most valid first
        assert browser.find_elements(By.CSS_SELECTOR, '#agents tr[data-agent="2"] .span i')
        # the learner acts with agent 2: its row is marked, and the note says so
        bus.put(
            f"{prefix}/action/left-wheel",
            encode(Action(value=100.0, origin="alex", agent_id=2, utility=0.5, tick=1)),
        )
        poll_until(
            lambda: browser.find_elements(By.CSS_SELECTOR, '#agents tr.proposer[data-agent="2"]'),
            10,
        )
        assert "agent 2 chose its last action" in browser.find_element(By.ID, "agents").text
        # another order, chosen on the page
        Select(browser.find_element(By.ID, "agentsorder")).select_by_value("utility")
        poll_until(lambda: agent_ids(browser) == ["1", "2", "3"], 10)
        for handle in handles:
            handle.close()
    finally:
        browser.quit()


def cell_text(browser, signal: str) -> str | None:
    from selenium.webdriver.common.by import By

    cells = browser.find_elements(By.CSS_SELECTOR, f'#signals tr[data-key="{signal}"] td')
    return cells[1].text if len(cells) > 1 else None


def test_in_a_browser_updates_are_pushed_fresh_or_marked_stale_at_any_width(dashboard, bus, prefix):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    from schemas.run import TutorStatus

    browser = _browser()
    handles: list = []
    try:
        device = bus.declare_token(f"{prefix}/device/distance")
        poll_until(
            lambda: (
                publish_range(bus, prefix, 0.25, 1),
                http_json(dashboard + "/api/history?seconds=60")["signals"],
            )[1],
            10,
        )  # values from before the page opened
        time.sleep(0.5)
        browser.get(dashboard)
        # pushed: each new value shows within a push or two, and the page polls nothing
        for value in (0.5, 1.5):
            poll_until(
                lambda v=value: (
                    publish_range(bus, prefix, v, 2),
                    cell_text(browser, "distance/range") == f"{v:.2f}",
                )[1],
                10,
            )
        assert browser.execute_script("return events.readyState") == 1  # an open EventSource
        asked = browser.execute_script(
            "return performance.getEntriesByType('resource').map(e => new URL(e.name).pathname)"
        )
        assert asked == ["/api/config"], asked  # no /api/state, /api/learners, camera.png
        assert browser.find_element(By.CSS_SELECTOR, '.age[data-panel="signals"]').text == "live"

        # the longer history, on demand: the server's values from before the page opened
        Select(browser.find_element(By.ID, "window")).select_by_value("300")
        poll_until(
            lambda: browser.execute_script(
                "return history['distance/range'][0][0] < 0"  # seconds since the page opened
            ),
            5,
        )
        assert browser.find_element(By.ID, "windowhead").text == "5 min"

        # the tutor's mode, shown as its status says, and why its door says nothing
        for tick in range(3, 100):
            status = TutorStatus(
                tick=tick,
                episode=0,
                mode="demonstrate",
                phase="to_door",
                finished=False,
                demonstrating=True,
            )
            bus.put(f"{prefix}/run/tutor/status", encode(status))
            bus.put(f"{prefix}/tutor/door", encode(TutorAction(value=None, tick=tick)))
            if "virtual: no command" in browser.find_element(By.ID, "actions").text:
                break
            time.sleep(0.1)
        assert "demonstrate" in browser.find_element(By.ID, "mode").text
        assert "silent" not in browser.find_element(By.ID, "actions").text
        assert browser.find_element(By.CSS_SELECTOR, "button.on[data-mode]").text == "demonstrate"

        # every colour the camera reports is ringed, yellow too
        def camera_marks() -> str | None:
            tick = int(time.monotonic() * 20)
            bus.put(
                f"{prefix}/signal/camera",
                encode(
                    DeviceSample(
                        device="camera",
                        tick=tick,
                        sim_time=tick / 20,
                        seq=tick,
                        values={
                            "yellow_x": 40.0,
                            "yellow_y": 30.0,
                            "blue_x": -1.0,
                            "blue_y": -1.0,
                            "white_x": 90.0,
                            "white_y": 60.0,
                        },
                    )
                ),
            )
            publish_frame(bus, prefix, tick)
            return browser.find_element(By.ID, "camera").get_attribute("data-marked")

        assert poll_until(camera_marks, 10) == "white,yellow"

        # a learner answers, then stops (its queries time out) while its token says it
        # lives: its row stays, the same element, greyed, and the panel says stale
        handles = serve_a_learner(bus, prefix)
        handles.append(bus.declare_token(f"{prefix}/learner/left-wheel"))
        row = poll_until(
            lambda: browser.find_elements(By.CSS_SELECTOR, '#learners tr[data-key="left-wheel"]'),
            10,
        )[0]
        assert browser.find_element(By.ID, "learnersage").text == "live"
        for handle in handles[:2]:
            handle.close()
        poll_until(lambda: "stale" in row.get_attribute("class"), 10)  # no stale element error
        assert "stale" in browser.find_element(By.ID, "learnersage").text
        assert [c.text for c in row.find_elements(By.TAG_NAME, "td")][:2] == ["left-wheel", "3"]

        # a device that leaves: its signals greyed (dropped later: the unit tests)
        device.close()
        poll_until(
            lambda: browser.find_elements(
                By.CSS_SELECTOR, '#signals tr.gone[data-key="distance/range"]'
            ),
            10,
        )
        assert "gone" in browser.find_element(By.ID, "devices").text

        # the layout: nothing off-screen sideways at a small laptop's width or a phone's;
        # at 1024 px the signals and camera column is on the first screen beside the arena
        for width in (1024, 375):
            set_width(browser, width)
            time.sleep(0.3)
            inner, scroll, side, arena = browser.execute_script(
                "return [innerWidth, document.documentElement.scrollWidth,"
                " document.getElementById('side').getBoundingClientRect().toJSON(),"
                " document.getElementById('map').getBoundingClientRect().toJSON()]"
            )
            assert inner == width and scroll <= width, (width, scroll)
            assert side["right"] <= width and arena["right"] <= width
            if width == 1024:
                assert side["left"] >= arena["right"] and side["top"] < 200
        # 1024 and 375 px: the camera's ring, the stale learner and no console errors
        errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == [], errors  # no 404s (camera.png, favicon) nor script errors
    finally:
        for handle in handles:
            handle.close()
        browser.quit()
