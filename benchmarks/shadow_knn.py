"""Where do the agents and the nearest demonstration part ways? One in-process run, with
a 1-NN shadow beside the wheel learners on their own trials.

    .venv/bin/python -m benchmarks.shadow_knn [--json FILE] -- [paper_inprocess arguments]

The in-process run (benchmarks/paper_inprocess.py) runs as the arguments after `--` say
(`--quiet` unless given). An observer keeps every taught tick, as the 1-NN baseline does
(benchmarks/knn_baseline.py: declared spans, only demonstrations that saw every signal
seen now), and on each silent trial tick compares three actions per wheel: the agents'
proposal, the 1-NN's, and the tutor's command there (what the tutor would have done; the
same within the learner's action tolerance). It prints per stage and per decision path
(a valid agent decided, or the fallback):

- the wheel-ticks, and how often the agents and the 1-NN each did what the tutor would;
- how often the two differ, and how often only one of them is right;
- where only the 1-NN is right, how often its nearest demonstration lies inside a
  deciding agent of the same action ("kept"): seldom means the agents did not keep what
  was demonstrated there, often that another agent outranked the one that did.

Its measurements so far: docs/experiment-log.md.

The shadow only reads: the run is the one without it, figure for figure.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from alex_agent import decide
from benchmarks import paper_inprocess
from benchmarks.inprocess_args import given_options, split_at_dashes
from benchmarks.knn_baseline import KnnPolicy
from services.runner.inprocess_backend import TickRecord
from services.runner.schedule import STAGE_NAMES, WHEELS

COUNTS = (
    "ticks",
    "agents_right",
    "knn_right",
    "differ",
    "only_agents_right",
    "only_knn_right",
    "only_knn_right_kept",
)


class _NoLearner:
    """What KnnPolicy wraps: here nothing, the shadow only remembers."""

    def __init__(self, tolerance: float) -> None:
        self.tolerance = tolerance

    def step(self, observation, tutor_action=None) -> None:
        return None

    def declare_signal(self, signal_id, lo, hi) -> None:
        return None


def kept_by_a_decider(alex, values: dict[str, float], action: float) -> bool:
    """Whether a deciding agent of `action` (within the learner's tolerance) is valid at the
    demonstration `values` (signal id -> value), with the deciders of the current tick."""
    agents, sig = alex.agent_table, alex.signal_table
    if agents.n == 0:
        return False
    rows = decide.deciders(agents, sig, alex.config.deciders)
    if rows is None:
        rows = np.arange(agents.n)
    rows = rows[np.abs(agents.action[rows] - action) <= alex.tolerance]
    cols = [sig.index[k] for k in values if k in sig.index]
    if rows.size == 0 or not cols:
        return False
    v = np.array([values[k] for k in values if k in sig.index])[:, None]
    lo, hi = agents.lo[np.ix_(cols, rows)], agents.hi[np.ix_(cols, rows)]
    return bool(((lo <= v) & (v <= hi)).all(axis=0).any())


class Shadow:
    """An in-process run's observer: a 1-NN per wheel over the taught ticks (the spans each
    wheel's learner declares, its action tolerance), compared with the agents and the tutor
    on every silent trial tick. `counts[(stage, path)]` is a Counter of COUNTS."""

    def __init__(self) -> None:
        self.knn: dict[str, KnnPolicy] = {}
        self.counts: dict[tuple[str, str], Counter] = {}

    def _policy(self, wheel: str, record: TickRecord) -> KnnPolicy:
        alex = record.learners[wheel]
        policy = self.knn.get(wheel)
        if policy is None:
            policy = self.knn[wheel] = KnnPolicy(_NoLearner(alex.tolerance), k=1)
        if any(sid not in policy.span for sid in record.obs):
            for view in alex.signals:
                if view.id not in policy.span and view.declared_min is not None:
                    policy.declare_signal(view.id, view.declared_min, view.declared_max)
        return policy

    def __call__(self, record: TickRecord) -> None:
        policies = {wheel: self._policy(wheel, record) for wheel in WHEELS}
        if record.taught:
            for wheel, policy in policies.items():
                policy.step(record.obs, record.steps[wheel].tutor_action)
            return
        if record.mode != "silent" or not record.applied:
            return
        tutor = {"left-wheel": record.command.left, "right-wheel": record.command.right}
        for wheel, policy in policies.items():
            decision = record.steps[wheel].decision
            nearest = policy.nearest_demonstration(record.obs)
            if decision.proposal is None or nearest is None:
                continue
            values, knn_action = nearest
            tol = policy.tolerance
            agents_ok = abs(decision.proposal - tutor[wheel]) <= tol
            knn_ok = abs(knn_action - tutor[wheel]) <= tol
            path = "valid agent" if decision.from_valid_agent else "fallback"
            c = self.counts.setdefault((STAGE_NAMES[record.stage], path), Counter())
            c["ticks"] += 1
            c["agents_right"] += agents_ok
            c["knn_right"] += knn_ok
            c["differ"] += abs(decision.proposal - knn_action) > tol
            c["only_agents_right"] += agents_ok and not knn_ok
            if knn_ok and not agents_ok:
                c["only_knn_right"] += 1
                c["only_knn_right_kept"] += kept_by_a_decider(
                    record.learners[wheel], values, knn_action
                )


def report(shadow: Shadow) -> str:
    """The counts as a markdown table, one row per stage and decision path."""
    lines = [
        "| stage | decided by | wheel-ticks | agents as the tutor | 1-NN as the tutor | "
        "differ | only the agents right | only 1-NN right | of those, kept |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    order = {name: i for i, name in enumerate(STAGE_NAMES)}

    def row_order(item):
        (stage, path), _ = item
        return order[stage], path != "valid agent"

    for (stage, path), c in sorted(shadow.counts.items(), key=row_order):
        n = c["ticks"]
        lines.append(
            f"| {stage} | {path} | {n} | {c['agents_right'] / n:.1%} | "
            f"{c['knn_right'] / n:.1%} | {c['differ'] / n:.1%} | "
            f"{c['only_agents_right']} | {c['only_knn_right']} | "
            f"{c['only_knn_right_kept']} |"
        )
    return "\n".join(lines)


def run_shadow(rest: list[str]) -> Shadow:
    """Run in process with `rest` (and `--quiet` unless given), the shadow observing."""
    given = given_options(rest)
    if "--baseline" in given:
        raise SystemExit("shadow_knn.py: the shadow is the 1-NN; run the agents, not --baseline")
    shadow = Shadow()
    paper_inprocess.main(rest + ["--quiet"] * ("--quiet" not in given), observers=[shadow])
    return shadow


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    own, rest = split_at_dashes(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", default="", help="write the counts here too")
    args = ap.parse_args(own)
    shadow = run_shadow(rest)
    print(report(shadow))
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                [
                    {"stage": s, "decided_by": p, **{k: c[k] for k in COUNTS}}
                    for (s, p), c in shadow.counts.items()
                ],
                indent=1,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
