"""Lock-step ticks per second through the bus with every device running.

Starts router, world (lock-step), distance, encoders, camera (160x120), both wheels,
the door motor and the virtual tutor as real processes via the launcher, runs a few
tutor episodes, and reports ticks/s as a multiple of real time (20 Hz control).
Then splits a tick's cost: physics, rendering and OpenCV measured in-process; the
rest of the tick period is messaging and process scheduling.

    python -m benchmarks.bench_lockstep [--episodes 3] [--out benchmarks/results/lockstep.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from alex_platform.settings import free_port
from services.runner.system import System

SERVICES = [
    "router",
    "world",
    "distance",
    "encoders",
    "camera",
    "left-wheel",
    "right-wheel",
    "door",
    "tutor",
]


def through_bus(episodes: int, max_ticks: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        system = System(Path(tmp) / "run", free_port(), Path(tmp) / "services.log")
        try:
            system.up(SERVICES)
            system.wait_alive(
                ["service/world", "service/tutor"] + [f"device/{d}" for d in SERVICES[2:-1]]
            )
            system.wait_world_knows(
                {"left-wheel", "right-wheel", "door"}, {"distance", "encoders", "camera"}
            )
            rows = []
            for seed in range(1, episodes + 1):
                episode = system.run_episode(seed, max_ticks)
                ticks = len(episode.truths)
                rows.append(
                    {
                        "seed": seed,
                        "ticks": ticks,
                        "wall_s": round(episode.wall_s, 3),
                        "ticks_per_s": round(ticks / episode.wall_s, 1),
                        "complete": episode.final.complete,
                    }
                )
                print(
                    f"  seed {seed}: {ticks} ticks in {episode.wall_s:.2f} s "
                    f"({ticks / episode.wall_s:.0f}/s), complete={episode.final.complete}",
                    flush=True,
                )
        finally:
            system.close()
    total_ticks = sum(r["ticks"] for r in rows)
    total_s = sum(r["wall_s"] for r in rows)
    return {
        "episodes": rows,
        "ticks_per_s": round(total_ticks / total_s, 1),
        "realtime_factor": round(total_ticks / total_s / 20.0, 2),
    }


def in_process(ticks: int = 200) -> dict:
    from devices.vision import detect_colours
    from services.world.core import World

    with World() as world:
        world.reset(1)
        t0 = time.perf_counter()
        for k in range(ticks):
            world.step({"left-wheel": 60.0 if k % 40 < 20 else 20.0, "right-wheel": 60.0})
        physics = (time.perf_counter() - t0) / ticks
        t0 = time.perf_counter()
        frames = [world.render_camera() for _ in range(ticks // 2)]
        render = (time.perf_counter() - t0) / len(frames)
        t0 = time.perf_counter()
        for frame in frames:
            detect_colours(frame)
        vision = (time.perf_counter() - t0) / len(frames)
    return {
        "physics_ms": round(physics * 1e3, 3),
        "render_ms": round(render * 1e3, 3),
        "opencv_ms": round(vision * 1e3, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--max-ticks", type=int, default=600)
    parser.add_argument("--out", default="benchmarks/results/lockstep.json")
    args = parser.parse_args()
    print("lock-step through the bus, every device running:", flush=True)
    bus = through_bus(args.episodes, args.max_ticks)
    parts = in_process()
    period_ms = 1e3 / bus["ticks_per_s"]
    parts["messaging_and_scheduling_ms"] = round(
        period_ms - parts["physics_ms"] - parts["render_ms"] - parts["opencv_ms"], 3
    )
    result = {**bus, "tick_period_ms": round(period_ms, 3), "split": parts}
    print(f"\n{'ticks/s':<28}{bus['ticks_per_s']:>10}")
    print(f"{'x real time (20 Hz)':<28}{bus['realtime_factor']:>10}")
    print(f"{'tick period ms':<28}{period_ms:>10.2f}")
    for name, value in parts.items():
        print(f"  {name:<26}{value:>10.2f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
