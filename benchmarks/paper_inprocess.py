"""The paper's experiment on the engine's in-process back end: one teaching, no bus.

The engine (services/runner/engine.py) runs the schedule of `alex experiment paper` on
the in-process back end (services/runner/inprocess_backend.py): the same trials as the
bus run, tick for tick, in a fraction of its time. Usage:

    .venv/bin/python -m benchmarks.paper_inprocess [--demos 4] [--corrections 4,8,12,4]
        [--trial-seeds 1000-1009] [--extra-seeds 2000-2009] [--stage-trials none]
        [--demo-offset 0] [--stages 4] [--learner separating] [--alex-set FIELD=VALUE]
        [--baseline knn:K] [--beam 0:1] [--obstacles yellow] [--plug sine@2]
        [--json out.json] [--quiet]

`--extra-seeds` runs more silent trials in stages 2 and 3, after the trial seeds;
`--stage-trials` gives stages 1a and 1b other trial seeds ('none': no trials there).
No learning happens in a silent trial, so neither changes what a later stage learns.
`--demo-offset` shifts every demonstration and correction seed: an independent teaching
replicate on the same trial seeds (benchmarks/paper_replicates.py). `--baseline knn:K`
applies, whenever the tutor is silent, the majority action of the K nearest
demonstrations instead of ALEX's proposal (benchmarks/knn_baseline.py; ALEX still learns,
so agents and ambiguities are its own). `--plug sine@2` hot-plugs the toy `sine` sensor
at stage 2's start, a signal that says nothing of the task. `--json` writes the run's results as
`alex experiment paper` writes results.json. Deterministic: the same arguments give the
same numbers. `main(argv, observers=[f])` calls each `f` with every tick's `TickRecord`
(benchmarks/trace_trial.py, benchmarks/shadow_knn.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from alex_agent.config import AlexConfig
from alex_platform.arguments import OneLineParser
from benchmarks.knn_baseline import KnnPolicy
from devices.catalog import self_timed
from services.runner.cli import parse_beam, parse_counts, parse_rate, parse_rates, parse_seeds
from services.runner.engine import run_experiment
from services.runner.results import PaperResults
from services.runner.schedule import DEFAULT_LEARNER, LEARNERS, STAGES, PaperConfig
from services.world.layout import OBSTACLE_COLOURS

if TYPE_CHECKING:
    from services.runner.inprocess_backend import Observer


def changed_fields(config: AlexConfig) -> dict:
    """The fields of `config` that differ from the specification's defaults."""
    spec = AlexConfig().to_dict()
    return {k: v for k, v in config.to_dict().items() if spec[k] != v}


def alex_fields(pairs: list[str]) -> dict:
    """`FIELD=VALUE` pairs as AlexConfig fields (numbers as numbers)."""
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        kinds = {f.name: f.type for f in dataclasses.fields(AlexConfig)}
        if not sep or name not in kinds:
            raise ValueError(f"--alex-set: FIELD=VALUE with a field of AlexConfig, not {pair!r}")
        kind = {"int": int, "float": float}.get(str(kinds[name]))
        out[name] = kind(value) if kind else value
    return out


def parser() -> argparse.ArgumentParser:
    base = PaperConfig()
    # no abbreviations: benchmarks/trace_trial.py adds options the user did not give
    ap = OneLineParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    ap.add_argument("--demos", type=int, default=base.demos, help="demonstrations per stage")
    ap.add_argument(
        "--corrections",
        type=parse_counts,
        default=base.corrections,
        help="corrected runs: N for every stage, or N1a,N1b,N2,N3",
    )
    ap.add_argument("--trial-seeds", type=parse_seeds, default=base.trial_seeds)
    ap.add_argument(
        "--extra-seeds", type=parse_seeds, default=(), help="more silent trials in stages 2 and 3"
    )
    ap.add_argument(
        "--stage-trials",
        default="",
        help="trial seeds for 1a/1b (default: the trial seeds; 'none' skips them)",
    )
    ap.add_argument(
        "--nudges",
        type=parse_rate,
        default=base.nudges,
        metavar="RATE",
        help="in the demonstrations, the chance per tick of a nudge (services/world/nudge.py)",
    )
    ap.add_argument(
        "--correction-nudges",
        type=parse_rates,
        default=base.correction_nudges,
        metavar="RATES",
        help="in the corrected runs: one rate, or R1a,R1b,R2,R3",
    )
    ap.add_argument(
        "--learner",
        choices=tuple(LEARNERS),
        default=DEFAULT_LEARNER,
        help="the learners' config, as `alex experiment paper --learner`; "
        "--alex-set applies on top",
    )
    ap.add_argument(
        "--alex-set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="any AlexConfig field for every learner, e.g. utility_rate=0.5 (repeatable)",
    )
    ap.add_argument(
        "--demo-offset",
        type=int,
        default=0,
        help="add this to every demonstration and correction seed: an "
        "independent replicate of the teaching (the trial seeds stay)",
    )
    ap.add_argument(
        "--stages",
        type=int,
        default=len(STAGES),
        choices=range(1, 5),
        help="run only the first N stages",
    )
    ap.add_argument(
        "--baseline",
        default="",
        metavar="knn:K",
        help="act by the K nearest demonstrations instead of ALEX's proposal "
        "(benchmarks/knn_baseline.py; ALEX still learns, for the figures)",
    )
    ap.add_argument(
        "--beam",
        type=parse_beam,
        default=base.beam,
        metavar="DEG:RAYS",
        help="the distance sensor as a beam: the nearest of RAYS rays over +-DEG",
    )
    ap.add_argument(
        "--obstacles",
        choices=tuple(OBSTACLE_COLOURS),
        default=base.obstacles,
        help="the obstacles' colour: yellow, which the camera reports, or grey, "
        f"which it does not see (default {base.obstacles})",
    )
    ap.add_argument(
        "--plug",
        type=parse_plug,
        action="append",
        default=[],
        metavar="DEVICE@STAGE",
        help="hot-plug a self-timed sensor at a stage's start, e.g. sine@2 (a useless "
        "signal: benchmarks/useless_sensor.py); repeatable",
    )
    ap.add_argument("--json", default="", help="write the results here (results.json's form)")
    ap.add_argument("--quiet", action="store_true", help="no line per episode")
    return ap


def parse_plug(text: str) -> tuple[int, str]:
    """`DEVICE@STAGE` (a stage name, 1a to 3) as (stage index, device id)."""
    device, sep, stage = text.partition("@")
    names = [name for name, _ in STAGES]
    if not sep or not device or stage not in names:
        raise argparse.ArgumentTypeError(
            f"DEVICE@STAGE with a stage among {', '.join(names)}, not {text!r}"
        )
    try:
        self_timed(device)
    except (KeyError, ValueError) as err:
        raise argparse.ArgumentTypeError(str(err.args[0] if err.args else err)) from None
    return names.index(stage), device


def plugged(pairs: list[tuple[int, str]]) -> dict[int, list[str]]:
    out: dict[int, list[str]] = {}
    for index, device in pairs:
        out.setdefault(index, []).append(device)
    return out


def config(args: argparse.Namespace, ap: argparse.ArgumentParser) -> PaperConfig:
    try:
        learner = AlexConfig.from_dict(
            {**LEARNERS[args.learner].to_dict(), **alex_fields(args.alex_set)}
        )
        early = (
            None
            if not args.stage_trials
            else ()
            if args.stage_trials == "none"
            else parse_seeds(args.stage_trials)
        )
        return PaperConfig(
            demos=args.demos,
            corrections=args.corrections,
            trial_seeds=args.trial_seeds,
            learner=learner,
            beam=args.beam,
            obstacles=args.obstacles,
            nudges=args.nudges,
            correction_nudges=args.correction_nudges,
            demo_offset=args.demo_offset,
            early_trial_seeds=early,
            extra_trial_seeds=args.extra_seeds,
        )
    except (ValueError, argparse.ArgumentTypeError) as err:
        ap.error(str(err))


def knn_policy(text: str, ap: argparse.ArgumentParser):
    """`--baseline knn:K` as the back end's policy (None without it)."""
    if not text:
        return None
    kind, _, k = text.partition(":")
    if kind != "knn" or not k.isdigit() or int(k) < 1:
        ap.error(f"--baseline takes knn:K with K >= 1, not {text!r}")
    return lambda _effector, alex: KnnPolicy(alex, k=int(k))


def trial_tags(results: PaperResults) -> list[str]:
    """Per stage, each trial as seed:end and valid-agent rate in %, e.g. 1000:s87."""

    def tag(t):
        return f"{t.seed}:{t.end[0]}" + (
            "" if t.valid_rate is None else str(int(100 * t.valid_rate))
        )

    return [
        f"stage {s.stage:<2} trials: " + " ".join(tag(t) for t in s.trials) for s in results.stages
    ]


def main(argv: Sequence[str] | None = None, observers: Sequence[Observer] = ()) -> int:
    """The command line; `observers` are called with every tick's `TickRecord`."""
    ap = parser()
    args = ap.parse_args(argv)
    cfg = config(args, ap)
    # imported once the command line is read: they load PyBullet, whose banner would
    # come before a bad command line's one line
    from services.runner.inprocess_backend import InProcessBackend
    from services.runner.report import beam_words

    backend = InProcessBackend(
        cfg, observers=observers, policy=knn_policy(args.baseline, ap), plugged=plugged(args.plug)
    )
    print(
        f"demos {cfg.demos} corrections {list(cfg.corrections_per_stage)} demo offset "
        f"{cfg.demo_offset} learner {args.learner} "
        f"{changed_fields(cfg.learner)} distance {beam_words(cfg.beam)} "
        f"nudges {cfg.nudges:g} corrections nudged "
        f"{','.join(f'{r:g}' for r in cfg.correction_nudges)}",
        flush=True,
    )
    t0 = time.monotonic()

    def progress(line: str) -> None:
        if not args.quiet or line.startswith("stage"):
            print(line, flush=True)

    try:
        results, _ = run_experiment(cfg, backend, progress, stages=args.stages)
    finally:
        backend.close()
    if not args.quiet:
        print("\n".join(trial_tags(results)))
    print(
        f"total ticks {sum(s.ticks for s in results.stages)}, wall {time.monotonic() - t0:.0f} s",
        flush=True,
    )
    if args.json:
        Path(args.json).write_text(results.model_dump_json(indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
