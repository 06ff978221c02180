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
    bus_probe.py locked LOGINS_JSON DASHBOARD_URL     the locked bus: no login refused, a
                                                      device's login cannot forge an action,
                                                      a tutor action or world control; the
                                                      dashboard's login drives
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
import urllib.request

from alex_platform.bus import BusUnreachable
from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import ZenohBus

FORGED = b'{"forged": true}'


def _as(settings: BusSettings, logins: dict, user: str | None) -> ZenohBus:
    password = logins[user]["password"] if user else None
    return ZenohBus(
        settings.model_copy(
            update={"zenoh_user": user, "zenoh_password": password, "connect_timeout_ms": 3000}
        )
    )


def locked(settings: BusSettings, logins_file: str, dashboard: str) -> int:
    """Each check prints one line; exit 1 at the first that fails."""
    prefix = settings.prefix
    logins = json.loads(open(logins_file).read())["logins"]
    try:
        _as(settings, logins, None).close()
        print("FAILED: a session without a login was taken", file=sys.stderr)
        return 1
    except BusUnreachable as err:
        print(f"ok: no login refused ({str(err)[:80]}...)")
    got: list[tuple[str, bytes]] = []
    probe_seen = threading.Event()
    probe = f"{prefix}/world/command/left-wheel"  # the wheel's own key: it arrives

    def on_message(message) -> None:
        got.append((message.key, message.payload))
        if message.key == probe and message.payload == FORGED:
            probe_seen.set()

    with _as(settings, logins, "user") as user, _as(settings, logins, "left-wheel") as wheel:
        handles = [user.subscribe(f"{prefix}/**", on_message)]
        forged = (f"{prefix}/action/right-wheel", f"{prefix}/tutor/left-wheel")
        deadline = time.monotonic() + 10
        while not probe_seen.is_set() and time.monotonic() < deadline:
            for k in (*forged, probe):
                wheel.put(k, FORGED)
            time.sleep(0.1)
        time.sleep(0.5)
        if not probe_seen.is_set():
            print("FAILED: not even the wheel's own key arrived", file=sys.stderr)
            return 1
        through = sorted({k for k, p in got if p == FORGED and k in forged})
        if through:
            print(f"FAILED: the wheel's login forged {through}", file=sys.stderr)
            return 1
        print(f"ok: the left-wheel login cannot put on {', '.join(forged)}")
        if wheel.get(f"{prefix}/world/control", b'{"command": "status"}', timeout=2):
            print("FAILED: the wheel's login reached the world's control", file=sys.stderr)
            return 1
        print("ok: the left-wheel login gets no answer from the world's control")
        got.clear()
        request = urllib.request.Request(
            f"{dashboard}/api/hand",
            data=json.dumps({"command": "forward"}).encode(),
            headers={"Content-Type": "application/json"},
        )
        deadline = time.monotonic() + 10
        human = []
        while not human and time.monotonic() < deadline:
            urllib.request.urlopen(request, timeout=5).read()
            time.sleep(0.2)
            human = [
                k for k, p in list(got) if k.startswith(f"{prefix}/tutor/") and b'"human"' in p
            ]
        urllib.request.urlopen(
            urllib.request.Request(
                f"{dashboard}/api/hand",
                data=json.dumps({"release": "all"}).encode(),
                headers={"Content-Type": "application/json"},
            ),
            timeout=5,
        ).read()
        for handle in handles:
            handle.close()
        if not human:
            print("FAILED: the dashboard's command did not reach the tutor keys", file=sys.stderr)
            return 1
        print(f"ok: the dashboard drives ({sorted(set(human))})")
    return 0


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
    p = sub.add_parser("locked")
    p.add_argument("logins")
    p.add_argument("dashboard")
    args = parser.parse_args()

    settings = BusSettings()
    prefix = settings.prefix
    if args.cmd == "locked":
        return locked(settings, args.logins, args.dashboard)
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
