"""`alex watch` on the in-memory bus: a rate per device, one count per device sample,
over a window (`Rates`, which `alex hz` shares), and a departed device said to be gone."""

from __future__ import annotations

import threading

from alex_platform.memory_bus import MemoryBus
from schemas import encode
from schemas.signals import DeviceSample
from services.watch import Rates, watch_bus


def test_rates_are_windowed_and_a_departed_device_is_gone_not_stale():
    now = [100.0]
    rates = Rates(window_s=2.0, clock=lambda: now[0])
    for _ in range(40):  # 20 Hz for 2 s, the camera sends two signals a sample
        rates.sample("camera", ["white_x", "white_y"])
        now[0] += 0.05
    report = rates.report()
    assert report[0].split() == ["camera", "20.0", "Hz"]
    assert report[1].split() == ["camera/white_x", "20.0", "Hz"]
    now[0] += 1.0  # a second of silence: half the window is empty
    assert rates.report()[0].split() == ["camera", "10.0", "Hz"]
    rates.liveliness("camera", False)
    assert rates.report() == [f"{'camera':<24} gone"]
    rates.sample("camera", ["white_x"])  # back
    assert "gone" not in rates.report()[0]


def test_watch_counts_samples_per_device_and_a_departed_one_is_gone_not_stale(capsys):
    hub = MemoryBus()
    now = [100.0]
    stop = threading.Event()
    watcher = threading.Thread(
        target=watch_bus, args=(hub.attach(), "alex", stop, 1.0, lambda: now[0])
    )
    watcher.start()
    client = hub.attach()
    token = client.declare_token("alex/device/camera")
    while len(hub.hub.liveliness) < 2:  # its rates' and its own
        stop.wait(0.01)
    stop.wait(0.1)  # its window starts now[0]
    values = {f"white_{axis}": 1.0 for axis in "xy"}
    for tick in range(8):  # 8 samples (16 signals) in the 1 s window
        sample = DeviceSample(device="camera", tick=tick, sim_time=0.0, seq=tick, values=values)
        client.put("alex/signal/camera", encode(sample))
        now[0] += 0.125

    def printed() -> list[str]:
        for _ in range(50):
            stop.wait(0.05)
            lines = [ln for ln in capsys.readouterr().out.splitlines() if "device samples" in ln]
            if lines:
                return lines
        raise AssertionError("watch printed no rates")

    assert printed()[-1].split(": ")[1] == "camera 8.0/s"
    token.close()  # the camera leaves: the next report says so, with no rate from before
    now[0] += 1.0
    assert printed()[-1].split(": ")[1] == "camera gone"
    now[0] += 1.0
    assert printed()[-1].split(": ")[1] == "none"  # said once
    stop.set()
    watcher.join(timeout=2.0)
    hub.close()
