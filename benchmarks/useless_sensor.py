"""What a useless sensor costs: a replicate set run without and with a hot-plugged one.

Issue 30's target: a sensor that says nothing of the task (the toy `sine` device, a
0.2 Hz sine and its phase on the run's own clock), hot-plugged mid-run, costs at most 3
points of stage-3 success and ranks last in relevance. Run the same set twice, the
second time with the sensor plugged (`paper_inprocess --plug sine@2`: at stage 2's
start, with the camera), then compare the two folders:

    .venv/bin/python -m benchmarks.paper_replicates --set validation --jobs 2 --out BASE
    .venv/bin/python -m benchmarks.paper_replicates --set validation --jobs 2 --out PLUGGED \\
        -- --plug sine@2
    .venv/bin/python -m benchmarks.useless_sensor BASE PLUGGED [--device sine]

It prints the paired change of stage 3's completions (benchmarks.paper_replicates'
compare) and, for every learner and stage from the plug on, where the plugged signals
rank: among all signals, and among those with a relevance above 0 (a signal no agent
ever bounds, such as a colour the camera never sees, reads 0 and ties for last).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from alex_platform.arguments import OneLineParser
from benchmarks.checks import print_checks
from benchmarks.paper_replicates import compare

MAX_LOSS_POINTS = 3.0


@dataclass
class Ranks:
    """Per (learner, stage): the plugged signals' worst-to-best positions, 1 = most
    relevant; `last` whether each is below every other signal with a relevance above 0."""

    rows: list[dict] = field(default_factory=list)


def ranks(results: dict, device: str) -> Ranks:
    """Where `device`'s signals rank in each learner's relevance (results.json's form)."""
    out = Ranks()
    prefix = device + "/"
    for stage in results["stages"]:
        for learner in stage["learners"]:
            scores: dict[str, float] = learner.get("relevance") or {}
            mine = {k: v for k, v in scores.items() if k.startswith(prefix)}
            if not mine:
                continue
            order = sorted(scores, key=lambda k: (-scores[k], k))
            others = [v for k, v in scores.items() if not k.startswith(prefix) and v > 0]
            out.rows.append(
                {
                    "stage": stage["stage"],
                    "effector": learner["effector"],
                    "ranks": {k: order.index(k) + 1 for k in mine},
                    "of": len(order),
                    "relevance": mine,
                    "lowest_other": min(others) if others else None,
                    "last": not others or max(mine.values()) < min(others),
                }
            )
    return out


def stage3_loss(base: dict, plugged: dict) -> float | None:
    """Stage 3's completions lost, in points of success, over the replicates both have."""
    a = {int(o): r for o, r in base["replicates"].items()}
    b = {int(o): r for o, r in plugged["replicates"].items()}
    shared = sorted(set(a) & set(b))
    n = sum(a[o].get("n3", 0) for o in shared)
    if not n:
        return None
    return (
        100.0
        * (
            sum(a[o]["stage3_complete"] for o in shared)
            - sum(b[o]["stage3_complete"] for o in shared)
        )
        / n
    )


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(prog="useless_sensor", description=__doc__.split("\n")[0])
    ap.add_argument("base", type=Path, help="paper_replicates --out folder, without the plug")
    ap.add_argument("plugged", type=Path, help="the same set's folder, with the plug")
    ap.add_argument("--device", default="sine", help="the plugged device's id (default sine)")
    args = ap.parse_args(argv)
    try:
        summaries = [read_summary(folder) for folder in (args.base, args.plugged)]
        print(compare(*summaries))
        loss = stage3_loss(*summaries)
        every: list[dict] = []
        for result in sorted(args.plugged.glob("replicate-*.json")):
            offset = result.stem.removeprefix("replicate-")
            for row in ranks(_json(result), args.device).rows:
                every.append(row | {"replicate": offset})
    except KeyError as err:
        ap.error(f"a result without {err.args[0]!r}: not of benchmarks.paper_replicates")
    except (OSError, ValueError, TypeError, AttributeError) as err:
        ap.error(str(err))
    print(
        f"\n| replicate | stage | learner | ranks of {args.device}'s signals | lowest other > 0 |"
    )
    print("|---|---|---|---|---|")
    for r in every:
        shown = ", ".join(
            f"{k} {n}/{r['of']} ({r['relevance'][k]:.3f})" for k, n in r["ranks"].items()
        )
        low = "-" if r["lowest_other"] is None else f"{r['lowest_other']:.3f}"
        print(f"| {r['replicate']} | {r['stage']} | {r['effector']} | {shown} | {low} |")
    last = sum(r["last"] for r in every)
    checks = {
        f"stage 3 loses at most {MAX_LOSS_POINTS:g} points": ""
        if loss is not None and loss <= MAX_LOSS_POINTS
        else f"{'no stage 3' if loss is None else f'{loss:.1f} points lost'}",
        f"{args.device} ranks last": ""
        if every and last == len(every)
        else f"last in {last} of {len(every)} (learner, stage) pairs",
    }
    print()
    print_checks(checks)
    return 1 if any(checks.values()) else 0


def _json(path: Path) -> dict:
    """A JSON object from `path`; ValueError naming the file when it is none."""
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not JSON ({err})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a JSON object")
    return data


def read_summary(folder: Path) -> dict:
    """A benchmarks.paper_replicates --out folder's summary.json."""
    path = folder / "summary.json"
    if not path.is_file():
        raise ValueError(
            f"no summary.json in {folder} (a benchmarks.paper_replicates --out folder)"
        )
    return _json(path)


if __name__ == "__main__":
    raise SystemExit(main())
