"""Cost of one ``Alex.step`` against the object-per-agent reference, and the store's cost.

For 10 / 100 / 1,000 / 10,000 agents and 8 / 32 signals, median and p99 of one step in
three situations: ``exploit`` (no tutor, x inside some agent's box: the usual case),
``exploit-miss`` (no tutor, x uniform: no valid agent, the nearest-agent fallback) and
``tutor`` (a demonstration, random action among five: reductions, expansions, creations).
The learner state is built with ``alex_agent.synthetic.populate_random``; the measured call
is the real ``Alex.step``. In ``tutor`` mode both learners are reset to the populated state
every 20 steps (outside the timing) so the agent count stays put. ``store`` rows: the same
steps with ``Alex(..., store=path)`` (one SQLite transaction per step). ``default`` rows:
the same three situations for the product's default learner (``alex_agent.presets``,
``separating``: every new or grown box is cut clear of its 2000 remembered
demonstrations) against the specification's config, on 1,000 agents with a full window,
also as multiples of one vectorised validity scan of the same bounds.

    python -m benchmarks.bench_alex [--quick] [--out benchmarks/results/alex.json]
"""

from __future__ import annotations

import argparse
import copy
import gc
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from alex_agent import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from alex_agent.synthetic import point_inside, populate_random
from tests.oracle.reference_alex import RefAlex

ACTIONS = (-100.0, -50.0, 0.0, 50.0, 100.0)
RESET_EVERY = 20


def observations(alex: Alex, ids, rng, n: int, mode: str):
    if mode == "exploit-miss":
        return [dict(zip(ids, rng.random(len(ids)).tolist(), strict=True)) for _ in range(n)]
    return [dict(zip(ids, point_inside(alex, rng)[0].tolist(), strict=True)) for _ in range(n)]


def time_steps(learner, obs, tutor, budget_s: float, min_steps: int = 5) -> list[float]:
    """Seconds per step; stops early once ``budget_s`` is spent (after ``min_steps``)."""
    base, current, out = learner, learner, []
    if tutor is not None:
        current = copy.deepcopy(base)
    gc.collect()
    start = time.perf_counter()
    for i, x in enumerate(obs):
        if tutor is not None and i and i % RESET_EVERY == 0:
            current = copy.deepcopy(base)
        t = None if tutor is None else tutor[i]
        t0 = time.perf_counter()
        current.step(x, t)
        out.append(time.perf_counter() - t0)
        if len(out) >= min_steps and time.perf_counter() - start > budget_s:
            break
    return out


def summary(ts: list[float]) -> dict:
    a = np.asarray(ts) * 1e6
    return {
        "median_us": float(np.median(a)),
        "p99_us": float(np.percentile(a, 99)),
        "steps": int(a.size),
    }


def build(n: int, m: int, seed: int, config=None, demos: int | None = None):
    rng = np.random.default_rng(seed)
    alex = Alex(action_range=(-100.0, 100.0), config=config)
    ids = populate_random(alex, n, m, rng, demos=demos)
    return alex, ids, rng


def steps_per_mode(quick: bool) -> dict[str, int]:
    return {
        "exploit": 300 if quick else 2000,
        "exploit-miss": 100 if quick else 600,
        "tutor": 100 if quick else 600,
    }


def scan_us(alex: Alex, obs: list[dict], repeats: int = 2000) -> float:
    """Median microseconds of one vectorised validity scan of ``alex``'s bounds
    (``lo <= x <= hi`` over every agent and signal): the yardstick of a step's cost."""
    t = alex.agent_table
    lo, hi = t.lo[:, : t.n].copy(), t.hi[:, : t.n].copy()
    xs = [np.fromiter(o.values(), float)[:, None] for o in obs[:50]]
    out = []
    for i in range(repeats):
        x = xs[i % len(xs)]
        t0 = time.perf_counter()
        ((lo <= x) & (x <= hi)).all(axis=0)
        out.append(time.perf_counter() - t0)
    return float(np.median(out)) * 1e6


def run_default(quick: bool, seed: int) -> list[dict]:
    """The default learner's step against the specification's, 1,000 agents, full window,
    each also as a multiple of one validity scan of the same bounds (machines differ in
    numpy's speed; the ratio does not)."""
    k = steps_per_mode(quick)
    rows = []
    for m in (11, 32):  # 11: the paper's stage 3 signals
        for name in ("spec", DEFAULT_LEARNER):
            config = LEARNERS[name]
            alex, ids, rng = build(1000, m, seed, config, demos=config.window_capacity)
            scan = scan_us(alex, observations(alex, ids, rng, 50, "exploit"))
            for mode, n in k.items():
                obs = observations(alex, ids, rng, n, mode)
                tutor = rng.choice(ACTIONS, n).tolist() if mode == "tutor" else None
                t = summary(
                    time_steps(alex if tutor else copy.deepcopy(alex), obs, tutor, budget_s=1e9)
                )
                rows.append(
                    {
                        "learner": name,
                        "agents": 1000,
                        "signals": m,
                        "mode": mode,
                        "window": config.window_capacity,
                        "alex": t,
                        "scan_us": scan,
                        "scans_per_step": t["median_us"] / scan,
                    }
                )
                print(
                    f"default {name:<10} 1000 {m:>3} {mode:<13} window "
                    f"{config.window_capacity:>4}  median {t['median_us']:8.1f} us  "
                    f"p99 {t['p99_us']:8.1f} us  {t['median_us'] / scan:5.1f} scans"
                )
    return rows


def run(quick: bool, seed: int) -> list[dict]:
    steps = steps_per_mode(quick)
    ref_budget = 0.5 if quick else 3.0
    rows = []
    for n in (10, 100, 1000, 10000):
        for m in (8, 32):
            alex, ids, rng = build(n, m, seed)
            ref = RefAlex.from_alex(alex)
            short = RefAlex.from_alex(alex, short_circuit=True)
            for mode, k in steps.items():
                obs = observations(alex, ids, rng, k, mode)
                tutor = rng.choice(ACTIONS, k).tolist() if mode == "tutor" else None
                mine = summary(
                    time_steps(alex if tutor else copy.deepcopy(alex), obs, tutor, budget_s=1e9)
                )
                theirs = summary(time_steps(ref, obs, tutor, budget_s=ref_budget))
                sc = summary(time_steps(short, obs, tutor, budget_s=ref_budget))
                rows.append(
                    {
                        "agents": n,
                        "signals": m,
                        "mode": mode,
                        "alex": mine,
                        "reference": theirs,
                        "reference_short_circuit": sc,
                        "speedup": theirs["median_us"] / mine["median_us"],
                        "speedup_short_circuit": sc["median_us"] / mine["median_us"],
                    }
                )
                print_row(rows[-1])
    return rows


def run_store(quick: bool, seed: int) -> list[dict]:
    rows = []
    k = 100 if quick else 500
    for n, m in ((100, 8), (1000, 32)):
        for mode in ("exploit", "tutor"):
            with tempfile.TemporaryDirectory() as tmp:
                alex, ids, rng = build(n, m, seed)
                obs = observations(alex, ids, rng, k, mode)
                tutor = rng.choice(ACTIONS, k).tolist() if mode == "tutor" else None
                plain_t = summary(time_steps(copy.deepcopy(alex), obs, tutor, 1e9))
                alex.save(Path(tmp) / "s.sqlite")
                stored = Alex(action_range=(-100.0, 100.0), store=Path(tmp) / "s.sqlite")
                ts = []
                gc.collect()
                for i, x in enumerate(obs):  # no resets: a store follows one learner
                    t0 = time.perf_counter()
                    stored.step(x, None if tutor is None else tutor[i])
                    ts.append(time.perf_counter() - t0)
                stored.close()
                with_store = summary(ts)
                rows.append(
                    {
                        "agents": n,
                        "signals": m,
                        "mode": mode,
                        "without_store": plain_t,
                        "with_store": with_store,
                        "store_cost_us": with_store["median_us"] - plain_t["median_us"],
                    }
                )
                r = rows[-1]
                print(
                    f"store {n:>6} {m:>3} {mode:<8} without {plain_t['median_us']:8.1f} us"
                    f"  with {with_store['median_us']:8.1f} us (p99 {with_store['p99_us']:.0f})"
                    f"  cost {r['store_cost_us']:7.1f} us/step"
                )
    return rows


def print_row(r: dict) -> None:
    a, b, c = r["alex"], r["reference"], r["reference_short_circuit"]
    print(
        f"{r['agents']:>6} {r['signals']:>3} {r['mode']:<13} {a['median_us']:9.1f} "
        f"{a['p99_us']:9.1f} {b['median_us']:11.1f} {b['p99_us']:11.1f} {r['speedup']:8.1f}x "
        f"{c['median_us']:11.1f} {r['speedup_short_circuit']:8.1f}x"
    )


def targets(rows: list[dict], default: list[dict]) -> dict:
    cell = {(r["agents"], r["signals"], r["mode"]): r for r in rows}
    ex, tu = cell[(1000, 32, "exploit")], cell[(1000, 32, "tutor")]
    mine = {
        r["mode"]: r["scans_per_step"]
        for r in default
        if r["learner"] == DEFAULT_LEARNER and r["signals"] == 32
    }
    return {
        "exploit_1000x32_median_le_100us": ex["alex"]["median_us"] <= 100.0,
        "exploit_1000x32_speedup_ge_20": ex["speedup"] >= 20.0,
        "tutor_1000x32_median_le_300us": tu["alex"]["median_us"] <= 300.0,
        "default_without_tutor_le_2_scans": max(mine["exploit"], mine["exploit-miss"]) <= 2.0,
        "default_with_tutor_le_5_scans": mine["tutor"] <= 5.0,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer steps, shorter reference runs")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/alex.json"))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    print(
        f"{'agents':>6} {'sig':>3} {'mode':<13} {'alex med':>9} {'alex p99':>9} "
        f"{'ref med':>11} {'ref p99':>11} {'speedup':>9} {'ref-sc med':>11} {'speedup':>9}"
        "   (microseconds per step; ref-sc: short-circuit reference)"
    )
    rows = run(args.quick, args.seed)
    store = run_store(args.quick, args.seed)
    default = run_default(args.quick, args.seed)
    result = {
        "quick": args.quick,
        "seed": args.seed,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "machine": platform.platform(),
        "steps": rows,
        "store": store,
        "default_learner": default,
        "targets": targets(rows, default),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print("targets:", result["targets"])
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
