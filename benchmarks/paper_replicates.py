"""In-process runs over independent teaching replicates: the figures the README cites.

One run of `make demo` is one sample of the teaching phase on 10 seeds. This runs the
engine's in-process back end (`python -m benchmarks.paper_inprocess`) once per replicate
(its `--demo-offset`: other demonstration and correction seeds, the same trial seeds), a
few at a time, and adds the trials up per stage. Four seed sets:

- `validation` (default): 8 replicates x trial seeds 3000-3019 (stages 1a and 1b on
  3000-3009), kept out of choosing settings but for those docs/experiment-log.md names,
  whose teaching seeds are pairwise disjoint (`teaching_seeds`): an offset shifts seeds
  100 * (stage + 1) + k for demonstrations and + 50 + k for corrections, and each
  replicate's offset (0, 500, 4000, 4500, ..., 6500) starts a block of 500 seeds of its
  own, which holds the whole default schedule (its seeds run from the offset + 100 to
  + 500) and meets no trial seed;
- `validation-16`: the same trial seeds, those 8 replicates and 8 more (7000 to 10500 in
  steps of 500): twice the time, an interval about 30 % narrower for the same spread
  between replicates;
- `tuning`: 4 replicates (0, 7, 13, 21) x seeds 1000-1009 and 2000-2009; under today's
  schedule neighbouring replicates share a few teaching seeds (0 and 7 share 6);
- `confirmation`: 16 replicates (20000 to 27500 in steps of 500) x trial seeds
  3500-3519, none of which any other set uses: to check, once, a setting chosen on the
  sets above;
- `held-out` (16 replicates from 40000, trial seeds 5000-5019) and `held-out-2` (16 from
  60000, trial seeds 59000-59019): declared before tuning, each run once at the end of
  the steps it was declared for.

Usage (about 8 minutes for validation on 2 cores with `--jobs 2`, 16 for validation-16
and confirmation):

    .venv/bin/python -m benchmarks.paper_replicates
        [--set validation|validation-16|tuning|confirmation]
        [--offsets 0,7] [--jobs 2] [--out DIR] [-- any paper_inprocess arguments]

e.g. `-- --learner memory` or `-- --baseline knn:1`. `--compare BEFORE AFTER` runs
nothing and compares two runs of one set (their `--out` folders) replicate by replicate,
with a paired interval of the change. Each replicate's results (results.json's form) and
log go to `--out` (default results/replicates/<set>). Deterministic, as the in-process
run is. The summary gives a 95 % interval, over the teaching replicates, for stage 3's
completions and stage 2's doors reached: a bootstrap confidence interval of the share
these teachings give; and, per expectation of the paper's pattern
(`services/runner/expected_pattern.py`, what `make demo`'s report checks its one run
against), in how many replicates it is shown.
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.inprocess_args import given_options, split_at_dashes
from services.launcher.compose import PACKAGE_ROOT
from services.runner.expected_pattern import pattern_checks
from services.runner.results import CLEAN_DRIVE_M, PaperResults, Trial, clean_drive
from services.runner.schedule import STAGE_NAMES
from services.tutor.reference_run import DETOUR_S

ROOT = PACKAGE_ROOT
SETS = {
    "validation": {
        "offsets": (0, 500, *range(4000, 7000, 500)),
        "trial_seeds": "3000-3009",
        "extra_seeds": "3010-3019",
    },
    "validation-16": {
        "offsets": (0, 500, *range(4000, 11000, 500)),
        "trial_seeds": "3000-3009",
        "extra_seeds": "3010-3019",
    },
    "tuning": {"offsets": (0, 7, 13, 21), "trial_seeds": "1000-1009", "extra_seeds": "2000-2009"},
    # to confirm a setting chosen on the sets above: teaching and trial seeds of its own
    "confirmation": {
        "offsets": tuple(range(20000, 28000, 500)),
        "trial_seeds": "3500-3509",
        "extra_seeds": "3510-3519",
    },
    # declared before any tuning of the learner that generalises (issue 30): teaching and
    # trial seeds of its own; nothing is chosen on it, and it is run once, at the end
    "held-out": {
        "offsets": tuple(range(40000, 48000, 500)),
        "trial_seeds": "5000-5009",
        "extra_seeds": "5010-5019",
    },
    # declared before the variants tried after `held-out` had been run (issue 30, its
    # later steps): teaching seeds in blocks no other set uses (60000 to 67999) and trial
    # seeds outside every block; nothing is chosen on it, and it is run once, at the end
    "held-out-2": {
        "offsets": tuple(range(60000, 68000, 500)),
        "trial_seeds": "59000-59009",
        "extra_seeds": "59010-59019",
    },
}
RESERVED = ("--trial-seeds", "--extra-seeds", "--demo-offset", "--json", "--quiet")


def tally(trials: list[Trial]) -> dict:
    """Counts over trials: n, complete, door reached, collision-free, clean drives
    (CLEAN_DRIVE_M m without a collision); and complete / door reached on straight-way and
    detour seeds."""
    straight = [t for t in trials if t.tutor_detour_s < DETOUR_S]
    detour = [t for t in trials if t.tutor_detour_s >= DETOUR_S]

    def outcome(group: list[Trial]) -> tuple[int, int, int]:
        return (sum(t.complete for t in group), sum(t.door_reached for t in group), len(group))

    return {
        "n": len(trials),
        "complete": sum(t.complete for t in trials),
        "door": sum(t.door_reached for t in trials),
        "collision_free": sum(t.collisions == 0 for t in trials),
        "driving": sum(clean_drive(t.collisions, t.path_length) for t in trials),
        "straight": outcome(straight),
        "detour": outcome(detour),
    }


def aggregate(replicates: dict[int, PaperResults]) -> dict:
    """Per stage the tally over every replicate's trials, and per replicate (by offset)
    stage 3's completions and stage 2's doors reached."""
    stages = {}
    for name in STAGE_NAMES:
        trials = [
            t for r in replicates.values() for s in r.stages if s.stage == name for t in s.trials
        ]
        if trials:
            stages[name] = tally(trials)
    per = {}
    for offset, r in sorted(replicates.items()):
        by = {s.stage: tally(s.trials) for s in r.stages}
        per[offset] = {
            "stage3_complete": by.get("3", {}).get("complete"),
            "stage2_door": by.get("2", {}).get("door"),
            "n3": by.get("3", {}).get("n"),
            "n2": by.get("2", {}).get("n"),
        }
    return {
        "stages": stages,
        "replicates": per,
        "intervals": intervals(per),
        "pattern": pattern_shown(replicates),
    }


def pattern_shown(replicates: dict[int, PaperResults]) -> list[dict]:
    """Per expectation of the paper's pattern (services/runner/expected_pattern.py), in how
    many replicates one teaching shows it: a replicate's stage 3, for one, shows it when it
    completes at least 80 % of its trial seeds."""
    rows: dict[tuple[str, str], list[int]] = {}
    for r in replicates.values():
        for c in pattern_checks(r):
            row = rows.setdefault((c.stage, c.expected), [0, 0])
            row[0] += c.met
            row[1] += 1
    return [
        {"stage": st, "expected": ex, "shown": k, "replicates": n}
        for (st, ex), (k, n) in rows.items()
    ]


def teaching_seeds(offset: int) -> set[int]:
    """Every layout seed a replicate at `offset` teaches on with the default schedule
    (PaperConfig's demonstrations and corrections, shifted by the offset)."""
    from services.runner.schedule import PaperConfig

    cfg = PaperConfig(demo_offset=offset)
    return {s for i in range(len(STAGE_NAMES)) for s in cfg.demo_seeds(i) + cfg.correction_seeds(i)}


BOOTSTRAP_DRAWS = 10_000
BOOTSTRAP_SEED = 1
# the two figures the targets name: aggregate's per-replicate key, its trial count, words
TARGETS = (
    ("stage3_complete", "n3", "stage 3 complete"),
    ("stage2_door", "n2", "stage 2 door reached"),
)


def _bootstrap(items: list, statistic, level: float, draws: int) -> tuple[float, float]:
    """The middle `level` of `statistic` over `draws` resamplings of `items` with
    replacement (whole replicates), with the fixed BOOTSTRAP_SEED."""
    rng = random.Random(BOOTSTRAP_SEED)
    values = sorted(statistic(rng.choices(items, k=len(items))) for _ in range(draws))
    tail = (1.0 - level) / 2
    return values[int(tail * (draws - 1))], values[int((1.0 - tail) * (draws - 1))]


def replicate_interval(
    per: list[tuple[int, int]], level: float = 0.95, draws: int = BOOTSTRAP_DRAWS
) -> tuple[float, float] | None:
    """The share k/n summed over replicates, as a bootstrap confidence interval over
    the teaching replicates: `per` is each replicate's (k, n); the
    replicates are drawn with replacement (a cluster bootstrap: trials of one replicate
    share its teaching, so they are not independent samples) and the interval holds the
    middle `level` of the resampled shares. Fixed seed, so a summary reads the same on
    every run. None with fewer than 2 replicates."""
    per = [(k, n) for k, n in per if n]
    if len(per) < 2:
        return None
    return _bootstrap(
        per, lambda pick: sum(k for k, _ in pick) / sum(n for _, n in pick), level, draws
    )


def intervals(per_replicate: dict) -> dict:
    """The bootstrap interval (replicate_interval) of the two figures the targets name,
    stage 3 complete and stage 2 door reached, from aggregate's per-replicate counts."""
    reps = per_replicate.values()
    out = {}
    for k, n, _ in TARGETS:
        ci = replicate_interval([(r[k], r[n]) for r in reps if r[n]])
        if ci is not None:
            out[k] = [round(ci[0], 3), round(ci[1], 3)]
    return out


def paired_interval(
    pairs: list[tuple[int, int, int]], level: float = 0.95, draws: int = BOOTSTRAP_DRAWS
) -> tuple[float, float] | None:
    """How much a change moved a share, as a bootstrap interval over the teaching
    replicates both runs share: `pairs` is each replicate's (k before, k after, n). The
    replicates are drawn with replacement, the pair of a replicate together (its two runs
    share its teaching and trial seeds), and the interval holds the middle `level` of the
    resampled differences (after - before) / n. An interval that holds 0 does not tell the
    change from the reshuffling a change of teaching brings (README, what limits it).
    Fixed seed; None with fewer than 2 replicates."""
    pairs = [(a, b, n) for a, b, n in pairs if n]
    if len(pairs) < 2:
        return None
    return _bootstrap(
        pairs,
        lambda pick: sum(b - a for a, b, _ in pick) / sum(n for _, _, n in pick),
        level,
        draws,
    )


def compare(before: dict, after: dict) -> str:
    """Two summaries (summary.json) of runs over the same replicates, replicate by
    replicate: the two target figures before and after, how many replicates gained or
    lost, and the paired interval (paired_interval) of the change. Replicates only one
    run has are named and left out; a figure neither run has (a run of fewer stages) is
    said so. ValueError for runs that cannot be compared."""
    if not all(
        isinstance(r, dict) and isinstance(r.get("replicates"), dict) for r in (before, after)
    ):
        raise ValueError("not a summary of benchmarks.paper_replicates (no 'replicates')")
    sets = {before.get("set"), after.get("set")} - {None}
    if len(sets) > 1:
        raise ValueError(f"runs of two sets ({', '.join(sorted(sets))}): their trial seeds differ")
    reps = [{int(o): r for o, r in run["replicates"].items()} for run in (before, after)]
    shared = sorted(set(reps[0]) & set(reps[1]))
    if len(shared) < 2:
        raise ValueError(
            f"the runs share {len(shared)} replicate(s); comparing needs 2 or more of the same set"
        )
    lines = []
    if len(sets) < 2 and None in (before.get("set"), after.get("set")):
        lines.append(
            "(a summary without its set's name, written before the set was "
            "recorded: check that both runs are of one set)"
        )
    only = sorted(set(reps[0]) ^ set(reps[1]))
    if only:
        lines.append("replicates in one run only, left out: " + ", ".join(map(str, only)))
    for k, n, name in TARGETS:
        pairs = []
        for o in shared:
            a, b = reps[0][o], reps[1][o]
            if a.get(n) != b.get(n):
                raise ValueError(
                    f"replicate {o}: {a.get(n)} trials before, {b.get(n)} "
                    "after; compare runs of the same trial seeds and stages"
                )
            if a.get(n):
                pairs.append((o, a[k], b[k], a[n]))
        if not pairs:
            lines.append(f"{name}: not in these runs")
            continue
        total = sum(n for *_, n in pairs)
        ka, kb = sum(a for _, a, _, _ in pairs), sum(b for _, _, b, _ in pairs)
        up = sum(b > a for _, a, b, _ in pairs)
        down = sum(b < a for _, a, b, _ in pairs)
        ci = paired_interval([(a, b, m) for _, a, b, m in pairs])
        span = (
            ""
            if ci is None
            else (f"; 95 % paired interval of the change {ci[0]:+.1%} to {ci[1]:+.1%}")
        )
        lines.append(
            f"{name}: {ka}/{total} -> {kb}/{total} ({(kb - ka) / total:+.1%}); "
            f"{up} replicates gained, {down} lost{span}"
        )
        lines.append("  per replicate: " + " ".join(f"{o}:{a}->{b}" for o, a, b, _ in pairs))
    return "\n".join(lines)


def fmt(summary: dict) -> str:
    def frac(k, n):
        return f"{k}/{n} ({k / n:.0%})" if n else "-"

    rows = [
        "| stage | trials | success | door reached | collision-free "
        f"| drove {CLEAN_DRIVE_M:g} m collision-free | straight-way seeds: complete/door "
        "| detour seeds: complete/door |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, t in summary["stages"].items():
        st, dt = t["straight"], t["detour"]
        rows.append(
            f"| {name} | {t['n']} | {frac(t['complete'], t['n'])} | "
            f"{frac(t['door'], t['n'])} | {frac(t['collision_free'], t['n'])} | "
            f"{frac(t['driving'], t['n'])} | {st[0]}/{st[1]} of {st[2]} | "
            f"{dt[0]}/{dt[1]} of {dt[2]} |"
        )
    per = ", ".join(
        f"{o}: {r['stage3_complete']}/{r['n3']} ({r['stage2_door']}/{r['n2']})"
        for o, r in summary["replicates"].items()
    )
    text = "\n".join(rows) + f"\n\nper replicate (offset: stage 3 complete, stage 2 door): {per}"
    ci = summary.get("intervals", {})
    if ci:
        words = {k: name for k, _, name in TARGETS}
        text += "\n95 % interval over the teaching replicates (bootstrap): " + "; ".join(
            f"{words[k]} {lo:.0%}-{hi:.0%}" for k, (lo, hi) in ci.items()
        )
    pattern = summary.get("pattern", [])  # not in summaries written before it
    if pattern:
        text += (
            "\n\n| stage | expected (services/runner/expected_pattern.py) "
            "| replicates showing it |\n|---|---|---|\n"
            + "\n".join(
                f"| {p['stage']} | {p['expected']} | {p['shown']}/{p['replicates']} |"
                for p in pattern
            )
        )
    return text


def run_replicate(offset: int, seeds: dict, passthrough: list[str], out: Path) -> PaperResults:
    path = out / f"replicate-{offset}.json"
    cmd = [
        sys.executable,
        "-m",
        "benchmarks.paper_inprocess",
        "--trial-seeds",
        seeds["trial_seeds"],
        "--extra-seeds",
        seeds["extra_seeds"],
        "--demo-offset",
        str(offset),
        "--quiet",
        "--json",
        str(path),
        *passthrough,
    ]
    with open(out / f"replicate-{offset}.log", "w") as log:
        done = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    if done.returncode != 0:
        raise RuntimeError(
            f"replicate {offset} failed (exit {done.returncode}); see "
            f"{out / f'replicate-{offset}.log'}"
        )
    return PaperResults.model_validate_json(path.read_text())


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    own, passthrough = split_at_dashes(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", choices=tuple(SETS), default="validation")
    ap.add_argument(
        "--offsets", default="", help="comma-separated demo offsets (default: the set's)"
    )
    ap.add_argument("--jobs", type=int, default=2, help="replicates run at once")
    ap.add_argument("--out", default="", help="folder for each replicate's JSON and log")
    ap.add_argument(
        "--compare",
        nargs=2,
        metavar=("BEFORE", "AFTER"),
        default=None,
        help="run nothing: compare two runs' folders (or summary.json files), "
        "replicate by replicate",
    )
    args = ap.parse_args(own)
    if args.compare:
        runs = []
        for given in args.compare:
            path = Path(given)
            path = path / "summary.json" if path.is_dir() else path
            if not path.is_file():
                ap.error(f"--compare: no summary at {path}")
            try:
                runs.append(json.loads(path.read_text()))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
                ap.error(f"--compare: {path} is not a readable summary: {err}")
        try:
            print(compare(*runs))
        except ValueError as err:
            ap.error(f"--compare: {err}")
        return 0
    seeds = SETS[args.set]
    try:
        offsets = (
            [int(o) for o in args.offsets.split(",")] if args.offsets else list(seeds["offsets"])
        )
    except ValueError:
        ap.error(f"--offsets: comma-separated integers, got {args.offsets!r}")
    if len(set(offsets)) != len(offsets):
        ap.error(f"--offsets: each replicate once, got {args.offsets!r}")
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    taken = sorted(given_options(passthrough) & set(RESERVED))
    if taken:
        ap.error(f"after --: {', '.join(taken)} are this script's to set (see --set, --out)")
    out = Path(args.out or ROOT / "results" / "replicates" / args.set)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    print(
        f"{len(offsets)} replicates of the {args.set} set, {args.jobs} at a time; "
        f"paper_inprocess {' '.join(passthrough) or '(defaults)'}; output in {out}",
        flush=True,
    )

    def one(offset):
        result = run_replicate(offset, seeds, passthrough, out)
        t = {s.stage: tally(s.trials) for s in result.stages}
        print(
            f"  replicate {offset:>3} done at {time.monotonic() - t0:5.0f} s: stage 3 "
            f"complete {t['3']['complete']}/{t['3']['n']}, stage 2 door "
            f"{t['2']['door']}/{t['2']['n']}"
            if "3" in t and "2" in t
            else f"  replicate {offset} done",
            flush=True,
        )
        return offset, result

    with ThreadPoolExecutor(args.jobs) as pool:
        replicates = dict(pool.map(one, offsets))
    summary = {"set": args.set, "args": passthrough, **aggregate(replicates)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print()
    print(fmt(summary))
    print(f"\n{time.monotonic() - t0:.0f} s; summary in {out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
