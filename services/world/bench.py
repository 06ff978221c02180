"""Measure the world: physics steps/s, control ticks/s, camera render and detection ms.

python -m services.world.bench [--ticks 400] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from devices.vision import detect_colours
from services.world.core import World, WorldConfig


def bench(ticks: int = 400, frames: int = 100, seed: int = 0) -> dict:
    out: dict = {}
    with World(WorldConfig()) as w:
        w.reset(seed)
        lay = w.layout
        w.place_rover(lay.wall_x - 2.0, lay.door_y, 0.0)
        t = time.perf_counter()
        for k in range(ticks):
            turn = 40.0 if (k // 40) % 2 else -40.0
            w.step({"left-wheel": 60.0 - turn, "right-wheel": 60.0 + turn})
        dt = time.perf_counter() - t
        out["tick_ms"] = dt / ticks * 1e3
        out["ticks_per_s"] = ticks / dt
        out["physics_steps_per_s"] = ticks * w.substeps / dt
        out["realtime_factor_no_camera"] = ticks / w.cfg.control_hz / dt
        imgs, spent = [], 0.0
        for k in range(frames):  # poses all over area A, facing every way
            w.place_rover(0.5 + 3.0 * (k % 10) / 10, 0.5 + 3.0 * (k // 10 % 10) / 10, 0.7 * k)
            t = time.perf_counter()
            imgs.append(w.render_camera())
            spent += time.perf_counter() - t
        out["render_ms_160x120"] = spent / frames * 1e3
        w.place_rover(lay.wall_x - 2.0, lay.door_y, 0.0)
        t = time.perf_counter()
        for img in imgs:
            detect_colours(img)
        out["detect_ms"] = (time.perf_counter() - t) / frames * 1e3
        t = time.perf_counter()
        for _ in range(ticks // 4):
            w.step({})
            detect_colours(w.render_camera())
        dt = time.perf_counter() - t
        out["realtime_factor_with_camera"] = ticks // 4 / w.cfg.control_hz / dt
    return {k: round(v, 3) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = bench(args.ticks)
    print(json.dumps(res) if args.json else "\n".join(f"{k:30s} {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
