"""The whole system's speed: lock-step rate with a stage-3 system, and real-time latency.

1. Lock-step: router, world, distance, encoders, camera, both wheels, the door motor, the
   virtual tutor and the three learners, each learner holding a stage-3-sized set of
   agents over stage 3's signals (random boxes, as `alex_agent.synthetic` builds them),
   run a few demonstrated episodes. Prints ticks/s and each process's CPU per tick (from
   /proc, user + system), which says where a tick's time goes.
2. Real time: the world steps at 20 Hz; for every tick, the latency from the distance
   sensor's sample to the left wheel's physics command of the same tick (sensor, learner,
   wheel device, each a hop through the router), against a raw Zenoh chain of the same
   hops between plain processes (publish, relay, relay) measured in the same run. Both are
   seen by one observer session, on one clock. Prints p50 and p99 and their ratio.

`--profile DIR` samples every service with py-spy (`pip install py-spy`) during the first
measured lock-step episode, without stopping them (so Python frames only, and by wall
clock: a thread waiting for a core counts where it waits), writes one raw file per
service to DIR and prints each one's busiest functions. The sampling slows the run: its
rate is not the benchmark's.

    python -m benchmarks.bench_system [--episodes 2] [--max-ticks 400] [--latency-s 20]
        [--profile DIR]
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from alex_agent.learner import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from alex_agent.synthetic import populate_boxes
from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from services.runner.schedule import STAGES
from services.runner.system import System

DEVICES = ["distance", "encoders", "camera", "left-wheel", "right-wheel", "door"]
LEARNER_OF = {
    "left-wheel": "alex-left-wheel",
    "right-wheel": "alex-right-wheel",
    "door": "alex-door",
}
SERVICES = ["router", "world", *DEVICES, *LEARNER_OF.values(), "tutor"]
# about the agents `make demo`'s stage 3 ends with (left wheel, right wheel, door)
STAGE3_AGENTS = {"left-wheel": 3200, "right-wheel": 3200, "door": 1100}
ACTIONS = {"left-wheel": (-100.0, 100.0), "right-wheel": (-100.0, 100.0), "door": (0.0, 1.0)}
COLOURS = ("blue", "white", "green", "red", "yellow")
CLK_TCK = os.sysconf("SC_CLK_TCK")


def stage3_signals() -> dict[str, tuple[float, float]]:
    signals = {
        "distance/range": (0.0, 2.0),
        "encoders/left": (-100.0, 100.0),
        "encoders/right": (-100.0, 100.0),
    }
    for colour in COLOURS:
        signals[f"camera/{colour}_x"] = (-1.0, 160.0)
        signals[f"camera/{colour}_y"] = (-1.0, 120.0)
    return signals


def write_stores(directory: Path, seed: int = 0) -> None:
    """A store per learner with a stage-3-sized set of random agents on stage 3's signals."""
    rng = np.random.default_rng(seed)
    directory.mkdir(parents=True, exist_ok=True)
    for effector, n_agents in STAGE3_AGENTS.items():
        lo, hi = ACTIONS[effector]
        alex = Alex((lo, hi), LEARNERS[DEFAULT_LEARNER])
        populate_boxes(alex, n_agents, stage3_signals(), rng, tuple(np.linspace(lo, hi, 5)))
        alex.save(directory / f"{effector}.sqlite")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of `pid` so far (0 when it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def start_profiles(pids: dict[str, int], out: Path, seconds: float) -> list[subprocess.Popen]:
    """py-spy record of every service for `seconds`, one raw file each in `out`."""
    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy).exists():
        raise SystemExit("--profile needs py-spy: pip install py-spy")
    out.mkdir(parents=True, exist_ok=True)
    return [
        subprocess.Popen(
            [
                spy,
                "record",
                "--pid",
                str(pid),
                "--duration",
                str(int(seconds)),
                "--rate",
                "200",
                "--format",
                "raw",
                "--nonblocking",
                "--output",
                str(out / f"{name}.txt"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for name, pid in pids.items()
    ]


def profile_summary(out: Path, top: int = 6) -> dict[str, list[tuple[str, float]]]:
    """Per service, the functions most often on top of a sampled stack (share of its
    samples); samples with no Python frame (Zenoh's own threads) are left out."""
    summary = {}
    for path in sorted(out.glob("*.txt")):
        leaves: collections.Counter[str] = collections.Counter()
        for line in path.read_text().splitlines():
            stack, _, count = line.rpartition(" ")
            if stack and count.isdigit():
                leaves[stack.split(";")[-1].split(" (")[0]] += int(count)
        total = sum(leaves.values()) or 1
        summary[path.stem] = [(f, round(n / total, 3)) for f, n in leaves.most_common(top)]
    return summary


def lockstep(episodes: int, max_ticks: int, profile: Path | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        stores = Path(tmp) / "stores"
        write_stores(stores)
        system = System(
            Path(tmp) / "run",
            free_port(),
            Path(tmp) / "services.log",
            env={"ALEX_STORE_DIR": str(stores)},
        )
        try:
            system.up(SERVICES)
            system.wait_alive(
                ["service/world", "service/tutor"]
                + [f"device/{d}" for d in DEVICES]
                + [f"learner/{e}" for e in LEARNER_OF],
                timeout=120,
            )
            system.wait_world_knows(
                {"left-wheel", "right-wheel", "door"}, {"distance", "encoders", "camera"}
            )
            system.tutor("demonstrate")
            system.run_episode(999, 40)  # warm-up: learners see every signal once
            pids = system.pids()
            before = {name: cpu_s(pid) for name, pid in pids.items()}
            ticks, wall = 0, 0.0
            spies = start_profiles(pids, profile, max_ticks / 40) if profile else []
            for seed in range(1, episodes + 1):
                episode = system.run_episode(seed, max_ticks)
                ticks += len(episode.truths)
                wall += episode.wall_s
                print(
                    f"  seed {seed}: {len(episode.truths)} ticks in {episode.wall_s:.2f} s "
                    f"({len(episode.truths) / episode.wall_s:.0f}/s)",
                    flush=True,
                )
            after = {name: cpu_s(pid) for name, pid in pids.items()}
            for spy in spies:
                spy.wait()
            agents = {e: system.query(f"learner/{e}/stats").agents for e in LEARNER_OF}
        finally:
            system.close()
    per_tick = {name: round((after[name] - before[name]) / ticks * 1e3, 3) for name in pids}
    return {
        "ticks": ticks,
        "wall_s": round(wall, 2),
        "ticks_per_s": round(ticks / wall, 1),
        "realtime_factor": round(ticks / wall / 20.0, 2),
        "agents": agents,
        "cpu_ms_per_tick": dict(sorted(per_tick.items(), key=lambda kv: -kv[1])),
        "cpu_ms_per_tick_total": round(sum(per_tick.values()), 3),
    }


class Stamps:
    """Arrival times (monotonic s) of the first sample of each tick on each watched key."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.seen: dict[str, dict[int, float]] = {}

    def add(self, name: str, payload: bytes) -> None:
        now = time.monotonic()
        try:
            tick = json.loads(payload)["tick"]
        except (ValueError, KeyError, TypeError):
            return
        if isinstance(tick, int):
            with self.lock:
                self.seen.setdefault(name, {}).setdefault(tick, now)

    def latencies_ms(self, first: str, last: str) -> list[float]:
        with self.lock:
            a, b = self.seen.get(first, {}), self.seen.get(last, {})
            return [(b[t] - a[t]) * 1e3 for t in a if t in b and b[t] >= a[t]]


def percentiles(values: list[float]) -> dict:
    if len(values) < 10:
        return {"n": len(values), "p50_ms": None, "p99_ms": None}
    q = statistics.quantiles(values, n=100)
    return {
        "n": len(values),
        "p50_ms": round(statistics.median(values), 3),
        "p99_ms": round(q[98], 3),
    }


RELAY = """
import json, sys, time, zenoh
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps([sys.argv[1]]))
conf.insert_json5("scouting/multicast/enabled", "false")
session = zenoh.open(conf)
role, src, dst = sys.argv[2], sys.argv[3], sys.argv[4]
if role == "source":
    pub = session.declare_publisher(dst)
    tick, period, start = 0, 1.0 / float(sys.argv[5]), time.monotonic()
    while True:
        pub.put(json.dumps({"tick": tick, "value": 1.0}))
        tick += 1
        time.sleep(max(0.0, start + tick * period - time.monotonic()))
else:
    pub = session.declare_publisher(dst)
    session.declare_subscriber(src, lambda s: pub.put(s.payload.to_bytes()))
    while True:
        time.sleep(1)
"""


def raw_chain(endpoint: str, seconds: float, stamps: Stamps, observer: ZenohBus) -> list[float]:
    """The same three hops between plain processes: a source at 20 Hz and two relays."""
    keys = ["raw/hop0", "raw/hop1", "raw/hop2"]
    for k in (keys[0], keys[2]):
        observer.subscribe(k, lambda m, k=k: stamps.add(k, m.payload))
    procs = [
        subprocess.Popen([sys.executable, "-c", RELAY, endpoint, "relay", keys[i], keys[i + 1]])
        for i in (0, 1)
    ]
    procs.append(
        subprocess.Popen([sys.executable, "-c", RELAY, endpoint, "source", "", keys[0], "20"])
    )
    try:
        time.sleep(seconds)
    finally:
        for p in procs:
            p.terminate()
            p.wait(5)
    return stamps.latencies_ms(keys[0], keys[2])


def realtime(seconds: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        stores = Path(tmp) / "stores"
        write_stores(stores)
        port = free_port()
        system = System(
            Path(tmp) / "run",
            port,
            Path(tmp) / "services.log",
            env={
                "ALEX_STORE_DIR": str(stores),
                "ALEX_WORLD_CLOCK": "realtime",
                "ALEX_WORLD_AUTOSTART": "true",
            },
        )
        try:
            system.up(list(STAGES[0][1]))  # stage 1a: distance, wheels, their learners
            system.wait_alive(
                ["service/world", "device/distance", "learner/left-wheel", "learner/right-wheel"],
                timeout=120,
            )
            system.tutor("silent")  # the learners drive: sample -> learner -> wheel
            stamps = Stamps()
            observer = system.bus
            observer.subscribe("alex/signal/distance/**", lambda m: stamps.add("sample", m.payload))
            observer.subscribe("alex/signal/distance", lambda m: stamps.add("sample", m.payload))
            observer.subscribe(
                "alex/world/command/left-wheel", lambda m: stamps.add("command", m.payload)
            )
            system.world(command="reset", seed=1, max_ticks=int(seconds * 20) + 100)
            time.sleep(seconds)
            through_learner = stamps.latencies_ms("sample", "command")
            system.world(command="pause")
            chain = raw_chain(f"tcp/127.0.0.1:{port}", seconds, Stamps(), observer)
        finally:
            system.close()
    system_p, raw_p = percentiles(through_learner), percentiles(chain)
    ratio = {
        k: round(system_p[k] / raw_p[k], 2) if system_p[k] and raw_p[k] else None
        for k in ("p50_ms", "p99_ms")
    }
    return {"through_learner": system_p, "raw_chain": raw_p, "ratio": ratio}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--max-ticks", type=int, default=400)
    parser.add_argument("--latency-s", type=float, default=20.0)
    parser.add_argument("--out", default="benchmarks/results/system.json")
    parser.add_argument("--profile", type=Path, help="py-spy every service into this folder")
    args = parser.parse_args(argv)
    print("lock-step, stage 3 with three learners of stage-3 size:", flush=True)
    lock = lockstep(args.episodes, args.max_ticks, args.profile)
    print(
        f"  {lock['ticks_per_s']} ticks/s ({lock['realtime_factor']}x real time); "
        f"agents {lock['agents']}"
    )
    print(f"  CPU per tick, {lock['cpu_ms_per_tick_total']} ms in all:")
    for name, ms in lock["cpu_ms_per_tick"].items():
        print(f"    {name:<18}{ms:>8.2f} ms")
    if args.profile:
        lock["profile"] = profile_summary(args.profile)
        print(f"  busiest functions (py-spy, {args.profile}):")
        for name, leaves in lock["profile"].items():
            print(f"    {name:<18}" + "; ".join(f"{f} {share:.0%}" for f, share in leaves[:4]))
    print("real time, sensor sample -> learner -> wheel command:", flush=True)
    real = realtime(args.latency_s)
    for name in ("through_learner", "raw_chain"):
        r = real[name]
        print(f"  {name:<16} p50 {r['p50_ms']} ms  p99 {r['p99_ms']} ms  (n={r['n']})")
    print(f"  ratio            p50 {real['ratio']['p50_ms']}x  p99 {real['ratio']['p99_ms']}x")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"lockstep": lock, "realtime": real}, indent=2) + "\n")


if __name__ == "__main__":
    main()
