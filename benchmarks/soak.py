"""`python -m benchmarks.soak`: a long lock-step run of many signals into three learners,
watching their memory, their stores and their late ticks.

One self-timed sensor of `--signals` signals (sines of a few periods, so that the
contexts come round again and what there is to learn is bounded) publishes at `--hz`;
a tutor in this process answers each of its ticks for three effectors (the wheels and
the door, their devices in this process too) with an action that depends on the
signals; the three learners run as processes (`python -m services.learner`, lock-step,
each with its store), on a router of their own, started by the launcher from
compose.yaml. Every 5 s it reads each learner's resident memory, store size and stats.

Passes when, after the warm-up (the first fifth of the run, at least 10 s): resident
memory grew by at most 10 % in every learner, the store by no more than its agents
(bytes per agent at most twice the warm-up's), and no lock-step tick was released late.
It also says what share of the sensor's ticks each learner acted on: one that falls
behind (its step costs more as its agents grow) skips to the newest tick. Prints the
figures and writes `--out` (JSON); exit 1 when a check fails.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from alex_platform.arguments import OneLineParser
from alex_platform.messaging import publish
from alex_platform.settings import BusSettings, free_port
from alex_platform.zenoh_bus import ZenohBus
from benchmarks.checks import print_checks, write_report
from devices.base import Sensor
from devices.rover import DoorMotor, LeftWheel, RightWheel
from devices.runtime import DeviceRunner
from schemas.actions import TutorAction
from schemas.devices import SignalSpec
from schemas.keyspace import decode
from services.launcher.compose import compose_file
from services.launcher.processes import Launcher

EFFECTORS = ("left-wheel", "right-wheel", "door")
PERIODS_S = (2.0, 3.0, 5.0)  # the sines' periods: the signals come round every 30 s


def soak_sensor(n: int, hz: float) -> Sensor:
    """A self-timed sensor of `n` signals, each a sine of one of `PERIODS_S`."""

    class Soak(Sensor):
        id = "soak"
        signals = tuple(SignalSpec(name=f"s{i}", min=-1.0, max=1.0) for i in range(n))
        rate_hz = hz

        def __init__(self) -> None:
            self.start = time.monotonic()

        def read(self, raw: object) -> dict[str, float]:
            t = time.monotonic() - self.start
            return {
                f"s{i}": math.sin(2 * math.pi * t / PERIODS_S[i % len(PERIODS_S)] + i)
                for i in range(n)
            }

    return Soak()


@dataclass
class Reading:
    t: float
    rss_kb: dict[str, int]
    store_bytes: dict[str, int]
    agents: dict[str, int]
    ticks: dict[str, int]
    late: dict[str, int]
    samples: int = 0  # the sensor's samples published so far


@dataclass
class SoakReport:
    seconds: float
    signals: int
    hz: float
    readings: list[Reading] = field(default_factory=list)
    checks: dict[str, str] = field(default_factory=dict)
    # after the warm-up: each learner's resident memory growth, and the share of the
    # sensor's ticks it acted on (a learner behind the sensor skips to the newest tick)
    rss_growth: dict[str, float] = field(default_factory=dict)
    acted: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return bool(self.readings) and not any(self.checks.values())


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def store_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.parent.glob(path.name + "*"))


class Tutor:
    """Answers every tick of the soak sensor for every effector: a wheel drives forward
    while its signal is positive and back while it is not; the door opens likewise."""

    def __init__(self, bus: ZenohBus, prefix: str) -> None:
        self.bus, self.prefix = bus, prefix
        self.tokens = [bus.declare_token(f"{prefix}/tutor/{e}") for e in EFFECTORS]
        bus.subscribe(f"{prefix}/signal/soak", self._on_sample)

    def _on_sample(self, message) -> None:
        sample = decode(message.key, message.payload, self.prefix)
        values = sample.values
        answers = {
            "left-wheel": 50.0 if values["s0"] > 0 else -50.0,
            "right-wheel": 50.0 if values["s1"] > 0 else -50.0,
            "door": 1.0 if values["s2"] > 0 else 0.0,
        }
        for effector, value in answers.items():
            publish(
                self.bus,
                f"{self.prefix}/tutor/{effector}",
                TutorAction(value=value, tick=sample.tick),
            )


def run(seconds: float, signals: int = 50, hz: float = 100.0, every_s: float = 5.0) -> SoakReport:
    report = SoakReport(seconds, signals, hz)
    with tempfile.TemporaryDirectory() as tmp:
        port, stores = free_port(), Path(tmp) / "stores"
        prefix = "alex"
        env = {
            **os.environ,
            "ALEX_ROUTER_PORT": str(port),
            "ALEX_ZENOH_CONNECT": f"tcp/127.0.0.1:{port}",
            "ALEX_RUN_DIR": str(Path(tmp) / "run"),
            "ALEX_STORE_DIR": str(stores),
            "ALEX_WORLD_CLOCK": "lockstep",
            "ALEX_INSECURE": "1",  # a private system on a free loopback port, as experiments
            "NO_COLOR": "1",
        }
        log = open(Path(tmp) / "services.log", "a", buffering=1)  # noqa: SIM115 - closed below
        launcher = Launcher(compose_file(env), env=env, out=log, colour=False)
        runners: list[DeviceRunner] = []
        bus = None
        try:
            launcher.up(["router"], with_deps=False)
            bus = ZenohBus(BusSettings(zenoh_connect=env["ALEX_ZENOH_CONNECT"], prefix=prefix))
            for device in (LeftWheel(), RightWheel(), DoorMotor()):
                runners.append(DeviceRunner(device, bus, prefix, stale_after_s=1.0).start())
            Tutor(bus, prefix)
            launcher.up([f"alex-{e}" for e in EFFECTORS], with_deps=False)
            wait_for(lambda: len(bus.alive(f"{prefix}/learner/*")) == len(EFFECTORS), 60)
            sensor = DeviceRunner(soak_sensor(signals, hz), bus, prefix).start()
            runners.insert(0, sensor)  # closed first: nothing to answer once the bus goes
            pids = {e: launcher.running_pid(f"alex-{e}") for e in EFFECTORS}
            began = time.monotonic()
            while True:
                elapsed = time.monotonic() - began
                report.readings.append(reading(bus, prefix, pids, stores, elapsed))
                report.readings[-1].samples = sensor.published.value
                print(line(report.readings[-1]), flush=True)
                if elapsed >= seconds:
                    break
                time.sleep(min(every_s, max(0.0, seconds - elapsed)))
        finally:
            for runner in runners:
                runner.close()
                time.sleep(0.2)  # the last sample's answers are out before the next goes
            if bus is not None:
                bus.close()
            launcher.stop()
            log.close()
    judge(report)
    return report


def wait_for(probe, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not probe():
        if time.monotonic() > deadline:
            raise TimeoutError(f"not ready after {timeout} s")
        time.sleep(0.2)


def reading(bus, prefix: str, pids: dict, stores: Path, elapsed: float) -> Reading:
    r = Reading(elapsed, {}, {}, {}, {}, {})
    for e in EFFECTORS:
        [reply] = bus.get(f"{prefix}/learner/{e}/stats", timeout=10.0)[:1]
        stats = decode(reply.key, reply.payload, prefix)
        r.rss_kb[e] = rss_kb(pids[e])
        r.store_bytes[e] = store_bytes(stores / f"{e}.sqlite")
        r.agents[e], r.ticks[e] = stats.agents, stats.ticks
        r.late[e] = stats.late_signal_ticks + stats.late_tutor_ticks
    return r


def judge(report: SoakReport) -> None:
    readings, checks = report.readings, report.checks
    warm_t = max(10.0, report.seconds / 5)
    warm = next((r for r in readings if r.t >= warm_t), readings[0])
    end = readings[-1]
    growth = {e: end.rss_kb[e] / max(warm.rss_kb[e], 1) - 1 for e in EFFECTORS}
    checks["resident memory grew by at most 10 % after the warm-up"] = ", ".join(
        f"{e} {g:+.1%}" for e, g in growth.items() if g > 0.10
    )

    def per_agent(r: Reading, e: str) -> float:
        return r.store_bytes[e] / max(r.agents[e], 1)

    checks["store bytes per agent at most twice the warm-up's"] = ", ".join(
        e for e in EFFECTORS if per_agent(end, e) > 2 * per_agent(warm, e)
    )
    late = {e: end.late[e] - warm.late[e] for e in EFFECTORS}
    checks["no late lock-step tick after the warm-up"] = ", ".join(
        f"{e} {n}" for e, n in late.items() if n
    )
    samples = max(end.samples - warm.samples, 1)  # what the sensor managed on this machine
    report.acted = {e: (end.ticks[e] - warm.ticks[e]) / samples for e in EFFECTORS}
    report.rss_growth = growth


def line(r: Reading) -> str:
    parts = [
        f"{e}: {r.rss_kb[e] / 1024:.0f} MB, store {r.store_bytes[e] / 1024:.0f} kB, "
        f"{r.agents[e]} agents, {r.ticks[e]} ticks, {r.late[e]} late"
        for e in EFFECTORS
    ]
    return f"t={r.t:5.0f} s  {r.samples} samples; " + "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m benchmarks.soak", description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--signals", type=int, default=50)
    parser.add_argument("--hz", type=float, default=100.0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.seconds < 20 or args.signals < 3 or args.hz <= 0:
        parser.error("need --seconds of at least 20, --signals of at least 3, --hz above 0")
    report = run(args.seconds, args.signals, args.hz)
    print_checks(report.checks)
    for e in EFFECTORS:
        print(
            f"{e}: memory {report.rss_growth[e]:+.1%} after the warm-up, "
            f"acted on {report.acted[e]:.0%} of the sensor's ticks"
        )
    write_report(args.out, report)
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
