"""Can stage 1b's "drives without hitting obstacles" be done on the distance signal at all?

Stage 1b's learners see the distance sensor and the encoders. This drives the rover on
the simplest policy of the distance reading alone, with the hidden map never consulted:
forward (100, 100) until the reading is under `--near` m, then spin left (-50, 50) until it
is over `--near` + `--clear` m. If even this policy hits something within a trial's 40 s,
no learner of these signals can be taught to avoid it: the sensor limits the stage.

It runs the policy on each sensor in `--sensors` (DEG:RAYS, the world's `beam_deg` /
`beam_rays`; 0:1 is the default single thin ray) over the trial seeds, and prints per
sensor how many runs touched something, how many drove DRIVING_M m collision-free (the
experiment's own rule) and the mean distance driven before the first contact or the end.

    .venv/bin/python benchmarks/reactive_wander.py [--seeds 3000-3029]
        [--sensors 0:1,15:5,20:5,30:7] [--near 0.3] [--clear 0.2] [--json out.json]

About 1 s per run on one core. Deterministic.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.runner.cli import parse_beam, parse_seeds  # noqa: E402
from services.runner.paper import PaperConfig  # noqa: E402
from services.runner.report import beam_words  # noqa: E402
from services.runner.results import is_clean_drive  # noqa: E402
from services.tutor.pursuit import FORWARD, SPIN_LEFT  # noqa: E402
from services.world.core import World, WorldConfig  # noqa: E402


def wander(world: World, seed: int, ticks: int, near: float, clear: float) -> dict:
    """One run of the reactive policy; stops at the first contact."""
    state = world.reset(seed)
    turning, driven = False, 0.0
    last = (state.truth.x, state.truth.y)
    for _ in range(ticks):
        d = state.readings.distance
        turning = d < near or (turning and d <= near + clear)
        left, right = SPIN_LEFT if turning else FORWARD
        state = world.step({"left-wheel": left, "right-wheel": right})
        here = (state.truth.x, state.truth.y)
        driven, last = driven + math.dist(last, here), here
        if state.truth.collisions:
            break
    return {"seed": seed, "collisions": state.truth.collisions, "driven_m": round(driven, 3),
            "sim_time": state.sim_time}


def sensor_row(beam: tuple[float, int], seeds: list[int], ticks: int, near: float,
               clear: float) -> dict:
    with World(WorldConfig(beam_deg=beam[0], beam_rays=beam[1])) as world:
        runs = [wander(world, s, ticks, near, clear) for s in seeds]
    contacts = [r["sim_time"] for r in runs if r["collisions"]]
    return {
        "beam": beam, "runs": runs, "n": len(runs),
        "touched": sum(r["collisions"] > 0 for r in runs),
        "clean_drives": sum(is_clean_drive(r["collisions"], r["driven_m"]) for r in runs),
        "mean_driven_m": round(sum(r["driven_m"] for r in runs) / len(runs), 2),
        "mean_time_to_contact_s": round(sum(contacts) / len(contacts), 1) if contacts else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="3000-3029")
    ap.add_argument("--sensors", default="0:1,15:5,20:5,30:7")
    ap.add_argument("--near", type=float, default=0.3)
    ap.add_argument("--clear", type=float, default=0.2)
    ap.add_argument("--json", default="")
    args = ap.parse_args(argv)
    cfg = PaperConfig()
    seeds = list(parse_seeds(args.seeds))
    ticks = int(cfg.trial_max_s * cfg.control_hz)
    print(f"reactive wander on the distance reading alone: forward, spin left under "
          f"{args.near:g} m until over {args.near + args.clear:g} m; {len(seeds)} seeds, "
          f"{cfg.trial_max_s:g} s each", flush=True)
    print("| distance sensor | touched something | drove 1 m collision-free | "
          "mean driven | mean time to contact |\n|---|---|---|---|---|", flush=True)
    rows = []
    t0 = time.monotonic()
    try:
        beams = [parse_beam(spec) for spec in args.sensors.split(",")]
    except argparse.ArgumentTypeError as err:
        ap.error(f"--sensors: {err}")
    for beam in beams:
        row = sensor_row(beam, seeds, ticks, args.near, args.clear)
        rows.append(row)
        n, contact = row["n"], row["mean_time_to_contact_s"]
        contact_s = "-" if contact is None else f"{contact} s"
        print(f"| {beam_words(beam)} | {row['touched']}/{n} | {row['clean_drives']}/{n} | "
              f"{row['mean_driven_m']} m | {contact_s} |", flush=True)
    print(f"{time.monotonic() - t0:.0f} s", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "sensors": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
