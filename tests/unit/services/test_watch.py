"""`alex watch` on the in-memory bus: a rate per device, one count per device sample."""

from __future__ import annotations

import threading

from alex_platform.memory_bus import MemoryBus
from schemas import encode
from schemas.signals import DeviceSample
from services.watch import watch_bus


def test_rates_count_samples_per_device_not_signals(capsys):
    hub = MemoryBus()
    stop = threading.Event()
    watcher = threading.Thread(target=watch_bus, args=(hub.attach(), "alex", stop, 0.3))
    watcher.start()
    client = hub.attach()
    values = {f"white_{axis}": 1.0 for axis in "xy"}
    for tick in range(3):
        sample = DeviceSample(device="camera", tick=tick, sim_time=0.0, seq=tick, values=values)
        client.put("alex/signal/camera", encode(sample))
    stop.wait(0.7)
    stop.set()
    watcher.join(timeout=2.0)
    hub.close()
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "device samples" in ln]
    assert lines and "camera" in lines[0] and "white" not in lines[0]
    rate = float(lines[0].split("camera ")[1].split("/s")[0])
    assert 0 < rate <= 3 / 0.3 + 0.5  # 3 samples (not 6 signals) over at least 0.3 s
