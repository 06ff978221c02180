#!/usr/bin/env python3
"""Small bus probe for scripts/compose-e2e.sh: waits and checks from the host.

Connects like every service (`ALEX_ZENOH_CONNECT`, `ALEX_PREFIX`), through
alex_platform.zenoh_bus.ZenohBus. Every wait polls with a bounded timeout and,
on failure, prints what it did see. Exit 0 on success, 1 on a failed check.

    bus_probe.py alive [--timeout S] TOKEN...        e.g. device/camera service/world
    bus_probe.py gone [--timeout S] TOKEN...         these tokens are no longer alive
    bus_probe.py list                                 every token under <prefix>/**
    bus_probe.py stats EFFECTOR                       print learner/<effector>/stats (JSON)
    bus_probe.py wait-signals [--timeout S] EFFECTOR SIGNAL...   signals include these
                                                      (SIGNAL may end in '*': a prefix)
    bus_probe.py wait-ticks [--timeout S] [--min-agents N] EFFECTOR MORE_THAN
                                                      ticks > MORE_THAN (and agents >= N)
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import ZenohBus


def _stats(bus: ZenohBus, prefix: str, effector: str) -> dict | None:
    for reply in bus.get(f"{prefix}/learner/{effector}/stats", timeout=2.0):
        try:
            return json.loads(reply.payload)
        except ValueError:
            continue
    return None


def _poll(timeout: float, probe, done, describe) -> int:
    """Call probe() until done(value) or timeout; print the last value either way."""
    deadline = time.monotonic() + timeout
    value = None
    while True:
        value = probe()
        if value is not None and done(value):
            print(describe(value))
            return 0
        if time.monotonic() >= deadline:
            print(f"TIMEOUT after {timeout:.0f} s; last seen: {describe(value)}", file=sys.stderr)
            return 1
        time.sleep(0.5)


def _short(stats: dict | None) -> str:
    if stats is None:
        return "no reply"
    keys = ("effector", "ticks", "demonstrations", "agents", "created", "rejected", "signals")
    return json.dumps({k: stats.get(k) for k in keys})


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("alive")
    p.add_argument("--timeout", type=float, default=90.0)
    p.add_argument("tokens", nargs="+")
    p = sub.add_parser("gone")
    p.add_argument("--timeout", type=float, default=30.0)
    p.add_argument("tokens", nargs="+")
    sub.add_parser("list")
    p = sub.add_parser("stats")
    p.add_argument("effector")
    p = sub.add_parser("wait-signals")
    p.add_argument("--timeout", type=float, default=30.0)
    p.add_argument("effector")
    p.add_argument("signals", nargs="+")
    p = sub.add_parser("wait-ticks")
    p.add_argument("--timeout", type=float, default=30.0)
    p.add_argument("--min-agents", type=int, default=0)
    p.add_argument("effector")
    p.add_argument("more_than", type=int)
    args = parser.parse_args()

    settings = BusSettings()
    prefix = settings.prefix
    with ZenohBus(settings) as bus:
        if args.cmd == "list":
            print("\n".join(bus.alive(f"{prefix}/**", timeout=2.0)))
            return 0
        if args.cmd == "alive":
            wanted = {f"{prefix}/{t}" for t in args.tokens}
            return _poll(
                args.timeout,
                lambda: set(bus.alive(f"{prefix}/**", timeout=1.0)),
                lambda seen: wanted <= seen,
                lambda seen: (
                    f"alive: {sorted(seen or ())}; missing: {sorted(wanted - (seen or set()))}"
                ),
            )
        if args.cmd == "gone":
            unwanted = {f"{prefix}/{t}" for t in args.tokens}
            return _poll(
                args.timeout,
                lambda: set(bus.alive(f"{prefix}/**", timeout=1.0)),
                lambda seen: not (unwanted & seen),
                lambda seen: (
                    f"alive: {sorted(seen or ())}; still there: "
                    f"{sorted(unwanted & (seen or set()))}"
                ),
            )
        if args.cmd == "stats":
            stats = _stats(bus, prefix, args.effector)
            if stats is None:
                print(f"no reply from {prefix}/learner/{args.effector}/stats", file=sys.stderr)
                return 1
            print(json.dumps(stats))
            return 0

        def has(stats: dict, pattern: str) -> bool:
            signals = stats.get("signals") or ()
            if pattern.endswith("*"):
                return any(s.startswith(pattern[:-1]) for s in signals)
            return pattern in signals

        probe = lambda: _stats(bus, prefix, args.effector)  # noqa: E731
        if args.cmd == "wait-signals":
            return _poll(
                args.timeout, probe, lambda s: all(has(s, p) for p in args.signals), _short
            )
        return _poll(
            args.timeout,
            probe,
            lambda s: s["ticks"] > args.more_than and s["agents"] >= args.min_agents,
            _short,
        )


if __name__ == "__main__":
    sys.exit(main())
