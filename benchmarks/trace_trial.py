"""Why did the learners do that? One in-process run, with every decision of the chosen
trials traced back to the teaching that made the deciding agent.

    .venv/bin/python -m benchmarks.trace_trial --seeds 3504,3509 [--stage 3] \\
        [--out results/trace] [--before 8] -- --demo-offset 20000 [paper_inprocess arguments]

The in-process run (benchmarks/paper_inprocess.py) runs as the arguments after `--` say.
Where they do not say: its trial seeds are `--seeds`, the trials of stages 1a and 1b are
skipped unless the traced stage is one of them, and it stops after the traced stage. No
learning happens in silent trials, so a trial traced here is the trial of the same seed in
the full run. For each traced trial it writes, in `--out`:

- `trace-<stage>-<seed>.txt`, one line per tick: the pose, `c` while touching something,
  the distance and encoder readings, each wheel's action and the key the tutor would have
  given, and for each wheel the deciding agent (its id, `*` when valid) with where it was
  made: stage, demonstration or corrected run, seed, tick, the rover's pose and the
  distance read there, the tutor's phase and the action it taught;
- `trace-<stage>-<seed>.png`, the trial's path and the tutor's own on that seed, its
  contacts marked;

and it prints each trial's outcome and where the deciding agents were made, counted by
stage, episode kind and tutor phase, over the whole trial and over the `--before` ticks
before each contact onset.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from benchmarks import paper_inprocess
from benchmarks.inprocess_args import given_options, split_at_dashes
from services.runner.cli import parse_seeds
from services.runner.inprocess_backend import TickRecord
from services.runner.schedule import STAGE_NAMES, WHEELS
from services.world.layout import DEFAULT_OBSTACLES, OBSTACLE_COLOURS

KINDS = {"demonstrate": "demo", "corrective": "corrected"}


@dataclass(frozen=True)
class Birth:
    """Where an agent was made: the episode, its tick, the rover there, what was taught."""

    stage: int
    mode: str
    seed: int
    tick: int
    x: float
    y: float
    yaw: float
    distance: float | None
    phase: str
    action: float | None

    @property
    def origin(self) -> str:
        return f"{STAGE_NAMES[self.stage]} {KINDS.get(self.mode, self.mode)} {self.phase or '-'}"

    def words(self) -> str:
        d = "-" if self.distance is None else f"{self.distance:.2f}"
        a = "-" if self.action is None else f"{self.action:g}"
        return (
            f"{STAGE_NAMES[self.stage]} {KINDS.get(self.mode, self.mode)} s{self.seed} "
            f"t{self.tick} ({self.x:.2f},{self.y:.2f},{math.degrees(self.yaw):.0f}) "
            f"d={d} {self.phase or '-'} a={a}"
        )


class Tracer:
    """An in-process run's observer: records every agent's birth, and the ticks of the silent
    trials of `stage` on `seeds` (one list per trial, in the order they ran)."""

    def __init__(self, stage: int, seeds) -> None:
        self.stage, self.seeds = stage, set(seeds)
        self.births: dict[tuple[str, int], Birth] = {}
        self.trials: dict[int, list[list[TickRecord]]] = {}

    def __call__(self, r: TickRecord) -> None:
        for effector, step in r.steps.items():
            for agent_id in step.born:
                self.births[(effector, agent_id)] = Birth(
                    r.stage,
                    r.mode,
                    r.seed,
                    r.tick,
                    r.truth.x,
                    r.truth.y,
                    r.truth.yaw,
                    r.obs.get("distance/range"),
                    r.command.phase,
                    step.tutor_action,
                )
        if r.mode == "silent" and r.stage == self.stage and r.seed in self.seeds:
            runs = self.trials.setdefault(r.seed, [])
            if r.tick == 0 or not runs:
                runs.append([])
            runs[-1].append(r)

    def birth(self, effector: str, record: TickRecord) -> Birth | None:
        agent = record.steps[effector].decision.agent_id
        return None if agent is None else self.births.get((effector, agent))


def contact_onsets(ticks: list[TickRecord]) -> list[int]:
    """Indices of the ticks on which the rover starts touching something."""
    return [
        i
        for i, r in enumerate(ticks)
        if r.truth.in_collision and (i == 0 or not ticks[i - 1].truth.in_collision)
    ]


def origins(tracer: Tracer, ticks: list[TickRecord]) -> Counter:
    """Where the wheels' deciding agents of `ticks` were made (one count per wheel), but
    for the tick an episode ends on, whose actions the world never applies."""
    return Counter(
        b.origin if b else "no agent"
        for r in ticks
        if r.applied
        for e in WHEELS
        for b in (tracer.birth(e, r),)
    )


def line(tracer: Tracer, k: int, r: TickRecord) -> str:
    t, obs = r.truth, r.obs
    readings = " ".join(
        f"{name.split('/')[1]}={obs[name]:.2f}"
        for name in ("distance/range", "encoders/left", "encoders/right")
        if name in obs
    )
    actions = " ".join(
        "-" if r.steps[e].value is None else f"{r.steps[e].value:4.0f}" for e in WHEELS
    )
    tutor = " ".join("-" if v is None else f"{v:4.0f}" for v in (r.command.left, r.command.right))
    agents = []
    for e in WHEELS:
        d, b = r.steps[e].decision, tracer.birth(e, r)
        star = "*" if d.from_valid_agent else ""
        agents.append(f"#{d.agent_id}{star} " + (b.words() if b else "-"))
    contact = "c" if t.in_collision else " "
    end = "" if r.applied else " | the end: acted on, not applied"
    return (
        f"{k:4} ({t.x:.2f},{t.y:.2f},{math.degrees(t.yaw):4.0f}) {contact} {readings} | "
        f"wheels {actions} tutor {tutor} | " + " | ".join(agents) + end
    )


def draw(path_png: Path, seed: int, ticks: list[TickRecord], title: str, obstacles: str) -> None:
    from services.tutor.reference_run import run_reference
    from services.world.arena import generate_layout
    from services.world.topdown import render_topdown

    hits = [(ticks[i].truth.x, ticks[i].truth.y) for i in contact_onsets(ticks)]
    render_topdown(
        generate_layout(seed),
        str(path_png),
        [
            ("the tutor alone", run_reference(seed, trajectory=True)["trajectory"]),
            ("the learners", [(r.truth.x, r.truth.y) for r in ticks]),
        ],
        title=title,
        obstacles=obstacles,
        marks=[("contact", hits)],
    )


def run_args(rest: list[str], seeds: tuple[int, ...], stage: int) -> list[str]:
    """The in-process run's arguments: `rest`, and where it does not say, the traced seeds as the
    trial seeds of `stage`, no trials in stages 1a and 1b unless traced there, and no stage
    after `stage`."""
    given = given_options(rest)
    listed = ",".join(map(str, seeds))
    out = list(rest)
    if "--trial-seeds" not in given:
        out += ["--trial-seeds", listed]
    if "--stage-trials" not in given:
        out += ["--stage-trials", listed if stage < 2 else "none"]
    if "--stages" not in given:
        out += ["--stages", str(stage + 1)]
    return out + ["--quiet"] * ("--quiet" not in given)


def run_trace(rest: list[str], seeds: tuple[int, ...], stage: int) -> Tracer:
    """Run in process with `rest` (see `run_args`), tracing `stage`'s trials on `seeds`."""
    tracer = Tracer(stage, seeds)
    paper_inprocess.main(run_args(rest, seeds, stage), observers=[tracer])
    return tracer


def report_trial(
    tracer: Tracer, seed: int, out: Path, before: int = 8, obstacles: str = DEFAULT_OBSTACLES
) -> str:
    """Write the first traced trial on `seed` to `out` (the .txt and the .png); return the
    summary to print."""
    runs = tracer.trials.get(seed)
    stage = STAGE_NAMES[tracer.stage]
    if not runs:
        return f"seed {seed}: no stage-{stage} trial ran on it"
    ticks = runs[0]
    again = (
        (
            f" (it ran {len(runs)} times in the stage, as a trial seed and an extra seed; "
            "the first is traced)"
        )
        if len(runs) > 1
        else ""
    )
    out.mkdir(parents=True, exist_ok=True)
    name = f"trace-{stage}-{seed}"
    (out / f"{name}.txt").write_text(
        "\n".join(line(tracer, k, r) for k, r in enumerate(ticks)) + "\n"
    )
    final = ticks[-1].truth
    outcome = (
        "complete" if final.complete else f"not complete, ended at ({final.x:.2f}, {final.y:.2f})"
    )
    title = f"stage {stage}, seed {seed}: {outcome}, {final.collisions} contact(s)"
    draw(out / f"{name}.png", seed, ticks, title, obstacles)
    lines = [
        f"\n{title} in {len(ticks) - 1} ticks; {out / name}.txt and .png{again}",
        "  deciding agents over the trial, made in (the 6 most frequent):",
    ]
    lines += [f"    {n:4}  {origin}" for origin, n in origins(tracer, ticks).most_common(6)]
    onsets = contact_onsets(ticks)
    if onsets:
        near = [r for i in onsets for r in ticks[max(0, i - before) : i]]
        lines.append(
            f"  over the {before} ticks before each of the {len(onsets)} contact "
            f"onsets (ticks {', '.join(map(str, onsets))}), made in:"
        )
        lines += [f"    {n:4}  {origin}" for origin, n in origins(tracer, near).most_common(6)]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=" ".join(__doc__.split("\n\n")[0].split()),
        usage="%(prog)s --seeds LIST [options] -- [paper_inprocess arguments]",
    )
    ap.add_argument(
        "--seeds",
        type=parse_seeds,
        required=True,
        help="the trial seeds to trace, e.g. 3504,3509 or 3500-3503",
    )
    ap.add_argument(
        "--stage",
        choices=STAGE_NAMES,
        default="3",
        help="the stage whose trials are traced (default 3)",
    )
    ap.add_argument(
        "--out",
        default="results/trace",
        help="where the .txt and .png of each trial go (default results/trace)",
    )
    ap.add_argument(
        "--before",
        type=int,
        default=8,
        metavar="TICKS",
        help="count the deciding agents of this many ticks before each contact",
    )
    argv = list(sys.argv[1:] if argv is None else argv)
    own, rest = split_at_dashes(argv)
    args = ap.parse_args(own)
    options = given_options(rest)
    if "--baseline" in options:
        ap.error("--baseline: a k-NN baseline has no agents to trace")
    if args.before < 0:
        ap.error(f"--before: ticks >= 0, got {args.before}")
    stage = STAGE_NAMES.index(args.stage)
    known = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    known.add_argument("--obstacles", default=DEFAULT_OBSTACLES)
    known.add_argument("--stages", type=int, default=stage + 1)
    extra, _ = known.parse_known_args(rest)
    if extra.obstacles not in OBSTACLE_COLOURS:
        ap.error(f"--obstacles: one of {', '.join(OBSTACLE_COLOURS)}")
    if stage >= extra.stages:
        ap.error(f"--stage {args.stage}: the run has only {extra.stages} stages")
    seeds = tuple(dict.fromkeys(args.seeds))  # each once, in the order given
    tracer = run_trace(rest, seeds, stage)
    for seed in seeds:
        print(report_trial(tracer, seed, Path(args.out), args.before, extra.obstacles))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
