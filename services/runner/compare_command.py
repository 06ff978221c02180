"""`alex compare`: learners fitted on recordings, judged on the tutor's ticks of others
(services/recorder/compare.py) and, closed-loop, on silent stage-3 trials of the
in-process engine (services/runner/closed_loop.py), the same seeds for every learner.

It lives with the runner, not the recorder, because the closed loop runs the engine's
in-process back end, which the recorder's layer may not import.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from alex_platform.arguments import refuse, seeds
from services.recorder.commands import learner_names, names

# closed_loop.TRIAL_SEEDS, the paper's first five trial seeds: named here so that building
# the parser does not import the world (and PyBullet's banner on stderr)
TRIAL_SEEDS = tuple(range(1000, 1005))


def cmd_compare(args: argparse.Namespace) -> int:
    from services.recorder.mcap_file import RecordingError
    from services.recorder.relearn import RelearnError, effectors_described, tape

    train, held_out = [Path(f) for f in args.files], [Path(f) for f in args.held_out]
    from services.recorder.compare import BASELINES, compare, table, taught

    if any(n in BASELINES for n in args.learners):
        try:
            import sklearn  # noqa: F401
        except ImportError:
            refuse("alex compare", "the baselines need scikit-learn: pip install '.[compare]'")
    from services.runner.closed_loop import closed_loop, fit
    from services.runner.schedule import EFFECTORS

    tapes: dict[str, Any] = {}
    try:
        described = effectors_described(train)
        scores = compare(train, held_out, args.effectors or described, args.learners, tapes)
        if args.trials:
            absent = [e for e in EFFECTORS if e not in described]
            if absent:
                raise ValueError(
                    f"the closed loop drives {', '.join(EFFECTORS)}: the training recordings "
                    f"describe no {', '.join(absent)} (--offline compares agreement only)"
                )
            for effector in EFFECTORS:
                if effector not in tapes:
                    tapes[effector] = tape(train, effector)
            untaught = [e for e in EFFECTORS if not taught(tapes[e])]
            if untaught:
                raise ValueError(
                    f"the closed loop fits every effector: the training recordings hold no "
                    f"demonstration of {', '.join(untaught)} (--offline compares agreement "
                    "only)"
                )
    except (RecordingError, RelearnError, ValueError) as err:
        refuse("alex compare", str(err))
    success = None
    if args.trials:
        success, loops = {}, []
        for name in args.learners:
            loop = closed_loop(name, fit(name, tapes), args.trials)
            print(
                f"closed loop {name}: {sum(loop.complete)}/{len(loop.seeds)} complete, "
                f"{sum(loop.ticks)} ticks, {loop.wall_s:.1f} s",
                file=sys.stderr,
                flush=True,
            )
            success[name] = loop.cell()
            loops.append(loop)
    print(f"fitted on {', '.join(map(str, train))}; agreement with the tutor on its ticks of:")
    print("\n".join(table(scores, held_out, success)))
    if success is not None:
        print()
        print(
            "stage 3, silent trials in the in-process engine, every effector driven by the "
            "learner: how each ended (ticks)"
        )
        head = ["learner", *(f"seed {s}" for s in args.trials)]
        print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
        for loop in loops:
            cells = [f"{end} ({n})" for end, n in zip(loop.ends, loop.ticks, strict=True)]
            print("| " + " | ".join([loop.learner, *cells]) + " |")
    return 0


def add_parser(sub: argparse._SubParsersAction[Any]) -> None:
    from services.recorder.compare import DEFAULT_LEARNERS

    default_seeds = f"{TRIAL_SEEDS[0]}-{TRIAL_SEEDS[-1]}"
    compare = sub.add_parser(
        "compare",
        help="learners fitted on some recordings, judged on others and in stage-3 trials",
    )
    compare.add_argument("files", nargs="+", metavar="FILE", help="the recordings to fit on")
    compare.add_argument(
        "--held-out", nargs="+", required=True, metavar="FILE", help="the recordings to judge on"
    )
    compare.add_argument(
        "--effectors",
        type=names,
        default=None,
        help="comma-separated (default: every effector described in the recordings)",
    )
    compare.add_argument(
        "--learners",
        type=learner_names,
        default=list(DEFAULT_LEARNERS),
        help="comma-separated: presets and knn1, knn5, tree (default: "
        + ",".join(DEFAULT_LEARNERS)
        + ")",
    )
    loop = compare.add_mutually_exclusive_group()
    loop.add_argument(
        "--trials",
        type=seeds,
        default=TRIAL_SEEDS,
        metavar="SEEDS",
        help=f"the closed-loop stage-3 trial seeds, as 1000-1004 or 1000,1003 (default "
        f"{default_seeds})",
    )
    loop.add_argument(
        "--offline",
        dest="trials",
        action="store_const",
        const=(),
        help="agreement with the tutor only, no closed-loop trials",
    )
    compare.set_defaults(func=cmd_compare)
