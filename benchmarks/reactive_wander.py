"""How far does the distance signal alone get stage 1b's "drives without hitting obstacles"?

Stage 1b's learners see the distance sensor and the encoders. This drives the rover on
the simplest policy of the distance reading alone, with the hidden map never consulted:
forward (100, 100) until the reading is under NEAR m, then spin left (-50, 50) until it is
over NEAR + CLEAR m; for every NEAR in `--near` and CLEAR in `--clear`. Such a policy is
what a tutor could demonstrate and a learner of these signals could copy; one that
touches something on most seeds behind a sensor and not behind another says how much
that sensor limits the stage. (It bounds nothing: a cleverer policy may do better.)

Per sensor in `--sensors` (DEG:RAYS, the world's `beam_deg` / `beam_rays`; 0:1 is the
default single thin ray) and per policy it prints how many runs touched something, how
many drove CLEAN_DRIVE_M m collision-free (the experiment's own rule), the mean distance
driven before the first contact or the end, and the mean time to that contact; then,
per sensor, its best policy.

    .venv/bin/python -m benchmarks.reactive_wander [--seeds 3000-3029]
        [--sensors 0:1,20:5] [--near 0.3,0.6,1.0] [--clear 0.2,0.5] [--json out.json]
        [--png wander.png --png-seed 3000]

`--png` draws one seed's run per sensor side by side on the top-down map, with the first
policy (a cross where the rover first touched something).

About 4 minutes with the defaults (360 runs of 40 s, 0.4-1.7 s each). Deterministic.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from services.runner.cli import parse_beam, parse_seeds
from services.runner.report import beam_words
from services.runner.results import clean_drive
from services.runner.schedule import PaperConfig
from services.tutor.pursuit import FORWARD, SPIN_LEFT
from services.world.core import World, WorldConfig


def wander(world: World, seed: int, ticks: int, near: float, clear: float) -> dict:
    """One run of the reactive policy; stops at the first contact."""
    state = world.reset(seed)
    turning, driven = False, 0.0
    last = (state.truth.x, state.truth.y)
    path = [last]
    for _ in range(ticks):
        d = state.readings.distance
        turning = d < near or (turning and d <= near + clear)
        left, right = SPIN_LEFT if turning else FORWARD
        state = world.step({"left-wheel": left, "right-wheel": right})
        here = (state.truth.x, state.truth.y)
        driven, last = driven + math.dist(last, here), here
        path.append(here)
        if state.truth.collisions:
            break
    return {
        "seed": seed,
        "collisions": state.truth.collisions,
        "driven_m": round(driven, 3),
        "sim_time": state.sim_time,
        "path": path,
    }


def policy_row(
    world: World, beam: tuple[float, int], seeds: list[int], ticks: int, near: float, clear: float
) -> dict:
    runs = [wander(world, s, ticks, near, clear) for s in seeds]
    contacts = [r["sim_time"] for r in runs if r["collisions"]]
    return {
        "beam": beam,
        "near": near,
        "clear": clear,
        "runs": runs,
        "n": len(runs),
        "touched": sum(r["collisions"] > 0 for r in runs),
        "clean_drives": sum(clean_drive(r["collisions"], r["driven_m"]) for r in runs),
        "mean_driven_m": round(sum(r["driven_m"] for r in runs) / len(runs), 2),
        "mean_time_to_contact_s": round(sum(contacts) / len(contacts), 1) if contacts else None,
    }


def draw(rows: list[dict], seed: int, png: str) -> None:
    """One panel per sensor: the run on `seed`, a cross at its first contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from services.world.arena import generate_layout
    from services.world.topdown import draw_arena, draw_path

    layout = generate_layout(seed)
    fig, axes = plt.subplots(1, len(rows), figsize=(4.6 * len(rows), 3.6), dpi=100, squeeze=False)
    for ax, row in zip(axes[0], rows, strict=True):
        run = next(r for r in row["runs"] if r["seed"] == seed)
        draw_arena(ax, layout)
        draw_path(ax, run["path"], "C0")
        if run["collisions"]:
            ax.plot(*run["path"][-1], marker="x", ms=12, mew=3, color="red", zorder=9)
        end = (
            f"touched something after {run['sim_time']:.1f} s"
            if run["collisions"]
            else f"{run['sim_time']:.0f} s, nothing touched"
        )
        ax.set_title(f"{beam_words(row['beam'])}\n{run['driven_m']:.1f} m, {end}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    near, clear = rows[0]["near"], rows[0]["clear"]
    fig.suptitle(
        f"seed {seed}: forward, spin left from under {near:g} m until over {near + clear:g} m",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(png)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="3000-3029")
    ap.add_argument("--sensors", default="0:1,20:5")
    ap.add_argument("--near", default="0.3,0.6,1.0", help="m, comma-separated")
    ap.add_argument("--clear", default="0.2,0.5", help="m, comma-separated")
    ap.add_argument("--json", default="")
    ap.add_argument("--png", default="", help="draw one seed's run per sensor here")
    ap.add_argument("--png-seed", type=int, default=None, help="default: the first seed")
    args = ap.parse_args(argv)
    cfg = PaperConfig()
    seeds = list(parse_seeds(args.seeds))
    png_seed = seeds[0] if args.png_seed is None else args.png_seed
    if args.png and png_seed not in seeds:
        ap.error(f"--png-seed {png_seed} is not one of --seeds")
    try:
        beams = [parse_beam(spec) for spec in args.sensors.split(",")]
        policies = [
            (float(n), float(c)) for n in args.near.split(",") for c in args.clear.split(",")
        ]
    except (argparse.ArgumentTypeError, ValueError) as err:
        ap.error(f"--sensors, --near, --clear: {err}")
    ticks = int(cfg.trial_max_s * cfg.control_hz)
    print(
        f"reactive wander on the distance reading alone: forward, spin left from under "
        f"NEAR m until over NEAR + CLEAR m; {len(seeds)} seeds, {cfg.trial_max_s:g} s each",
        flush=True,
    )
    print(
        "| distance sensor | NEAR, CLEAR | touched something | drove 1 m collision-free | "
        "mean driven | mean time to contact |\n|---|---|---|---|---|---|",
        flush=True,
    )
    rows = []
    t0 = time.monotonic()
    for beam in beams:
        config = WorldConfig(control_hz=cfg.control_hz, beam_deg=beam[0], beam_rays=beam[1])
        with World(config) as world:
            for near, clear in policies:
                row = policy_row(world, beam, seeds, ticks, near, clear)
                rows.append(row)
                n, contact = row["n"], row["mean_time_to_contact_s"]
                contact_s = "-" if contact is None else f"{contact} s"
                print(
                    f"| {beam_words(beam)} | {near:g}, {clear:g} | {row['touched']}/{n} | "
                    f"{row['clean_drives']}/{n} | {row['mean_driven_m']} m | {contact_s} |",
                    flush=True,
                )
    for beam in beams:
        best = min((r for r in rows if r["beam"] == beam), key=lambda r: r["touched"])
        print(
            f"{beam_words(beam)}: at best {best['touched']}/{best['n']} touched something "
            f"(NEAR {best['near']:g}, CLEAR {best['clear']:g})",
            flush=True,
        )
    print(f"{time.monotonic() - t0:.0f} s", flush=True)
    if args.png:
        first = policies[0]
        draw([r for r in rows if (r["near"], r["clear"]) == first], png_seed, args.png)
        print(f"picture: {args.png}", flush=True)
    if args.json:
        for row in rows:  # the paths stay out of the JSON: they are for the picture
            row["runs"] = [{k: v for k, v in r.items() if k != "path"} for r in row["runs"]]
        Path(args.json).write_text(json.dumps({"args": vars(args), "sensors": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
