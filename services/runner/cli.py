"""`alex experiment paper`: arguments to a `PaperConfig`, a run, and the table at the end."""

from __future__ import annotations

import argparse
from pathlib import Path

from alex_platform.arguments import seeds
from alex_platform.settings import free_port
from services.runner.schedule import LEARNERS, PaperConfig
from services.world.nudge import check_rate
from services.world.rover import check_beam


def parse_seeds(text: str) -> tuple[int, ...]:
    """Seeds as `1000-1009`, `1000,1003` or both; see alex_platform.arguments.seeds."""
    return seeds(text)


def parse_counts(text: str) -> int | tuple[int, ...]:
    """`--corrections`: one count for every stage, or four (1a, 1b, 2, 3)."""
    try:
        counts = tuple(int(p) for p in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a count or a list of counts: {text!r}") from None
    if len(counts) not in (1, 4) or min(counts) < 0:
        raise argparse.ArgumentTypeError("give N, or N1a,N1b,N2,N3 (counts >= 0)")
    return counts[0] if len(counts) == 1 else counts


def parse_beam(text: str) -> tuple[float, int]:
    """`--beam DEG:RAYS`: the distance sensor as the nearest of RAYS rays over +-DEG."""
    deg, sep, rays = text.partition(":")
    try:
        beam = (float(deg), int(rays))
        check_beam(*beam)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"DEG:RAYS, e.g. 20:5 (0:1 is one thin ray), not {text!r}" + (f": {err}" if sep else "")
        ) from None
    return beam


def parse_rate(text: str) -> float:
    """`--nudges RATE`: a chance per tick, 0 <= RATE < 1."""
    try:
        return check_rate(float(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"a chance per tick in [0, 1), not {text!r}") from err


def parse_rates(text: str) -> float | tuple[float, ...]:
    """`--correction-nudges`: one rate for every stage, or four (1a, 1b, 2, 3)."""
    try:
        rates = tuple(check_rate(float(p)) for p in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"a chance per tick in [0, 1), or four of them (1a, 1b, 2, 3), not {text!r}"
        ) from err
    if len(rates) not in (1, 4):
        raise argparse.ArgumentTypeError(
            f"give RATE, or R1a,R1b,R2,R3 (each in [0, 1)), not {len(rates)} rates: {text!r}"
        )
    return rates[0] if len(rates) == 1 else rates


def paper_config(args: argparse.Namespace) -> PaperConfig:
    """The experiment `alex experiment paper` arguments describe."""
    return PaperConfig(
        demos=args.demos,
        corrections=args.corrections,
        trial_seeds=args.trial_seeds,
        learner=LEARNERS[args.learner],
        beam=args.beam,
        obstacles=args.obstacles,
        nudges=args.nudges,
        correction_nudges=args.correction_nudges,
    )


def run_paper_command(args: argparse.Namespace) -> int:
    from services.runner.bus_backend import run_paper
    from services.runner.expected_pattern import pattern_summary
    from services.runner.report import table

    cfg = paper_config(args)
    out = Path(args.out)
    results = run_paper(
        cfg,
        out,
        args.port or free_port(),
        progress=lambda line: print(line, flush=True),
        record=Path(args.record) if args.record else None,
    )
    print()
    print(table(results))
    print(pattern_summary(results))
    print(f"report: {out / 'report.md'}   results: {out / 'results.json'}")
    if args.record:
        print(f"recordings: {Path(args.record)}/stage-*.mcap")
    return 0
