"""`python -m benchmarks.fuzz_keys`: hypothesis-made garbage on every key a running
system listens on, and on the dashboard's HTTP API.

It starts a real system on a router of its own on loopback (world, distance, encoders,
camera, both wheels, their learners, the tutor and the dashboard, started by the
launcher from compose.yaml, lock-step), teaches one short episode, and, with the world
paused, sends `--per-key` payloads (`benchmarks/fuzz_payloads.py`) to every put key and
queryable the services listen on (`benchmarks/fuzz_targets.py`) and as many requests to
the dashboard (`benchmarks/fuzz_http.py`). It then checks:

- every listener counted exactly the rejections its rules call for, in its stats;
- no service died, restarted, lost its token or had a callback raise (`callback_errors`),
  and no traceback is in their log;
- every physics command a device forwarded was finite and within its range;
- the learners' stores (stats and every context agent) are unchanged, and finite;
- the dashboard answered every request, never with a 500;
- afterwards the system still learns (one more short episode).

Prints a table per key, writes `--out` (JSON); exit 1 when a check fails.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from alex_platform.arguments import OneLineParser
from alex_platform.bus import QueryRejected
from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from benchmarks import fuzz_http
from benchmarks import fuzz_targets as targets
from benchmarks.checks import print_checks, write_report
from benchmarks.fuzz_payloads import draw
from schemas.keyspace import decode
from services.runner.system import System

LEARNERS = ("left-wheel", "right-wheel")
SENSORS = ("distance", "encoders", "camera")
DEVICES = (*SENSORS, *LEARNERS)
SERVICES = [
    "router",
    "world",
    *DEVICES,
    *(f"alex-{e}" for e in LEARNERS),
    "tutor",
    "dashboard",
]
LEARNER_QUERIES = ("contexts", "ambiguities", "relevance", "stats")
ENCODINGS = ("", "application/json", "text/plain", "application/octet-stream", "zenoh/bytes")


@dataclass
class KeyResult:
    key: str
    kind: str
    sent: int
    seconds: float
    distinct: int = 0  # of the payloads sent, how many differ
    counted: dict[str, tuple[int, int, int]] = field(default_factory=dict)  # min, max, got
    answered: int | None = None  # queryables: replies (ok or refusal) received

    @property
    def ok(self) -> bool:
        counts_ok = all(lo <= got <= hi for lo, hi, got in self.counted.values())
        return counts_ok and (self.answered is None or self.answered == self.sent)


@dataclass
class FuzzReport:
    per_key: int
    keys: list[KeyResult] = field(default_factory=list)
    http: dict = field(default_factory=dict)
    checks: dict[str, str] = field(default_factory=dict)  # name -> "" (passed) or why not
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(k.ok for k in self.keys) and not any(self.checks.values())

    @property
    def sent(self) -> int:
        return sum(k.sent for k in self.keys) + sum(self.http.get("statuses", {}).values())


class Rig:
    """The running system, the fuzzer's own session, and the counters it reads."""

    def __init__(self, tmp: Path) -> None:
        self.http_port = free_port()
        self.log_path = tmp / "services.log"
        self.system = System(
            tmp / "run",
            free_port(),
            self.log_path,
            env={
                "ALEX_STORE_DIR": str(tmp / "stores"),
                "ALEX_DASHBOARD_PORT": str(self.http_port),
                "ALEX_CAMERA_WIDTH": "32",
                "ALEX_CAMERA_HEIGHT": "24",
            },
        )
        self.prefix = self.system.prefix

    def start(self) -> None:
        s = self.system
        s.up(SERVICES)
        s.wait_alive(
            ["service/world", "service/tutor", "service/dashboard"]
            + [f"device/{d}" for d in DEVICES]
            + [f"learner/{e}" for e in LEARNERS],
            timeout=120,
        )
        s.wait_world_knows(set(LEARNERS), set(SENSORS), timeout=60)
        for e in LEARNERS:  # every learner has described every sensor
            targets_known = set(SENSORS)
            deadline = time.monotonic() + 60
            while {sig.split("/")[0] for sig in s.query(f"learner/{e}/stats").signals} < (
                targets_known
            ):
                if time.monotonic() > deadline:
                    raise TimeoutError(f"learner {e} does not know every sensor")
                time.sleep(0.2)
        self.fuzzer = ZenohBus(s.bus_settings())

    def counters(self) -> dict[str, int]:
        s, out = self.system, {}
        for e in LEARNERS:
            out[f"alex-{e}"] = s.query(f"learner/{e}/stats").rejected
        for d in DEVICES:
            out[d] = s.query(f"device/{d}/stats").rejected
        out["world"] = s.query("world/stats").rejected
        out["tutor"] = s.query("run/tutor/stats").rejected
        dashboard = s.query("run/dashboard/stats")
        out["dashboard"], out["dashboard-http"] = dashboard.rejected, dashboard.bad_requests
        return out

    def callback_errors(self) -> dict[str, int]:
        s = self.system
        out = {f"alex-{e}": s.query(f"learner/{e}/stats").callback_errors for e in LEARNERS}
        out.update({d: s.query(f"device/{d}/stats").callback_errors for d in DEVICES})
        out["world"] = s.query("world/stats").callback_errors
        out["tutor"] = s.query("run/tutor/stats").callback_errors
        out["dashboard"] = s.query("run/dashboard/stats").callback_errors
        return out

    def learners(self) -> dict[str, tuple]:
        """Each learner's counters and its every context agent (what its store holds)."""
        out = {}
        for e in LEARNERS:
            stats = self.system.query(f"learner/{e}/stats")
            snapshot = self.system.query(f"learner/{e}/contexts").snapshot.model_dump()
            out[e] = (stats.ticks, stats.demonstrations, stats.agents, snapshot)
        return out

    def context(self) -> targets.Context:
        s = self.system
        ranges, signals = {}, {}
        for d in DEVICES:
            description = s.query(f"device/{d}/describe")
            if description.kind == "effector":
                ranges[d] = (description.action_min, description.action_max)
            else:
                signals[d] = frozenset(sig.name for sig in description.signals)
        return targets.Context(
            prefix=self.prefix,
            world_tick=s.world(command="status").tick,
            ranges=ranges,
            signals=signals,
            learners=LEARNERS,
            sensors_of_raw={"rover": ("distance", "encoders"), "camera": ("camera",)},
        )

    def close(self) -> None:
        try:
            if hasattr(self, "fuzzer"):
                self.fuzzer.close()
        finally:
            self.system.close()


def settle(read, expected_max: dict[str, int], timeout: float = 20.0) -> dict[str, int]:
    """Counters once they reach `expected_max` or stop moving for a second."""
    deadline, last, still_since = time.monotonic() + timeout, None, time.monotonic()
    while True:
        now_counts = read()
        if all(now_counts.get(k, 0) >= v for k, v in expected_max.items()):
            time.sleep(0.3)  # and nothing beyond
            return read()
        if now_counts != last:
            last, still_since = now_counts, time.monotonic()
        elif time.monotonic() - still_since > 1.0 or time.monotonic() > deadline:
            return now_counts
        time.sleep(0.1)


def expectation(target: targets.Target, sent: list[bytes]) -> dict[str, tuple[int, int]]:
    out = {}
    for listener, rule in target.rules.items():
        lo = hi = 0
        for payload in sent:
            verdict = rule(payload)
            if verdict is None:
                hi += 1
            else:
                lo, hi = lo + int(verdict), hi + int(verdict)
        out[listener] = (lo, hi)
    return out


def fuzz_put(rig: Rig, target: targets.Target, sent: list[bytes], rate: float) -> None:
    session, key = rig.fuzzer.session, f"{rig.prefix}/{target.key}"
    start = time.monotonic()
    for i, payload in enumerate(sent):
        encoding = ENCODINGS[i % len(ENCODINGS)]
        options = {"congestion_control": zenoh.CongestionControl.BLOCK}
        if encoding:
            options["encoding"] = zenoh.Encoding(encoding)
        session.put(key, payload, **options)
        ahead = (i + 1) / rate - (time.monotonic() - start)
        if ahead > 0.005:
            time.sleep(ahead)


def fuzz_query(rig: Rig, target: targets.Target, sent: list[bytes]) -> int:
    """Send every payload as a query (8 at a time); returns how many were answered
    (a reply, or a refusal with its reason)."""
    selector = f"{rig.prefix}/{target.key}"

    def ask(indexed: tuple[int, bytes]) -> int:
        i, payload = indexed
        try:
            replies = rig.fuzzer.get(selector, payload, timeout=5.0)
        except QueryRejected:
            return 1
        if replies and target.reply_check and i % 50 == 0:
            decode(replies[0].key, replies[0].payload, rig.prefix)  # a good reply, still
        return int(bool(replies))

    with ThreadPoolExecutor(8) as pool:
        return sum(pool.map(ask, enumerate(sent)))


def fuzz_target(rig: Rig, target: targets.Target, n: int, seed: int, rate: float) -> KeyResult:
    sent = draw(target.strategy, n, seed)
    if target.harden is not None:
        sent = [target.harden(p) for p in sent]
    expected = expectation(target, sent)
    before = rig.counters()
    began = time.monotonic()
    answered = None
    if target.kind == "put":
        fuzz_put(rig, target, sent, rate)
    else:
        answered = fuzz_query(rig, target, sent)
    after = settle(rig.counters, {k: before[k] + hi for k, (_lo, hi) in expected.items()})
    result = KeyResult(target.key, target.kind, len(sent), time.monotonic() - began, len(set(sent)))
    result.answered = answered
    for name in before:
        lo, hi = expected.get(name, (0, 0))
        result.counted[name] = (lo, hi, after[name] - before[name])
    return result


def fuzz_dashboard(rig: Rig, n: int, seed: int) -> dict:
    requests = draw(fuzz_http.requests(rig.http_port), n, seed)
    before = rig.counters()["dashboard-http"]
    outcome = fuzz_http.HttpOutcome()
    with ThreadPoolExecutor(4) as pool:
        for status in pool.map(lambda r: fuzz_http.send(rig.http_port, r), requests):
            outcome.statuses[status] += 1
    time.sleep(0.5)
    counted = rig.counters()["dashboard-http"] - before
    return {
        "sent": len(requests),
        "statuses": {str(k): v for k, v in sorted(outcome.statuses.items())},
        "counted": counted,
        "counted_min": outcome.counted_min,
        "counted_max": outcome.counted_max,
        "server_errors": outcome.server_errors,
        "ok": outcome.server_errors == 0 and outcome.counted_min <= counted <= outcome.counted_max,
    }


def all_targets(rig: Rig, ctx: targets.Context) -> list[targets.Target]:
    # a real layout and a real truth as the valid bases
    layout = json.loads(rig.system.query("world/layout").model_dump_json())
    last_truth = rig.last_truth
    put = [
        *(targets.signal_target(ctx, d) for d in SENSORS),
        *(targets.tutor_target(ctx, e) for e in LEARNERS),
        *(targets.action_target(ctx, e) for e in LEARNERS),
        *(targets.command_target(ctx, e) for e in LEARNERS),
        targets.truth_target(ctx, last_truth),
        targets.layout_target(ctx, layout),
        targets.rover_target(ctx),
        targets.camera_target(ctx),
        targets.tick_target(ctx),  # last of the puts: it moves the learners' clock
    ]
    passive = [
        "world/layout",
        "world/stats",
        "run/tutor/stats",
        "run/dashboard/stats",
        *(f"device/{d}/{q}" for d in DEVICES for q in ("describe", "stats")),
        *(
            f"learner/{e}/{q}"
            for e in LEARNERS
            for q in ("contexts", "ambiguities", "relevance", "stats")
        ),
    ]
    return [
        *put,
        targets.control_target(ctx),
        targets.tutor_control_target(ctx),
        *(targets.passive_query_target(ctx, k) for k in passive),
    ]


def run(per_key: int, seed: int = 0, rate: float = 3000.0, only: str = "") -> FuzzReport:
    # the runner's own session hears the fuzzed actions too: its log is not the services'
    logging.getLogger("services.runner.system").setLevel(logging.ERROR)
    began = time.monotonic()
    report = FuzzReport(per_key)
    with tempfile.TemporaryDirectory() as tmp:
        rig = Rig(Path(tmp))
        try:
            rig.start()
            system = rig.system
            system.tutor("demonstrate")
            episode = system.run_episode(seed=1, max_ticks=40)
            rig.last_truth = json.loads(episode.final.model_dump_json())
            time.sleep(1.5)  # the learners fall silent: their effectors take the tutor's word
            ctx = rig.context()
            pids, tokens = system.pids(), set(system.bus.alive(f"{rig.prefix}/**"))
            stores = rig.learners()
            commands: list[tuple[str, str, bytes]] = []
            phase = ["setup"]
            spy = ZenohBus(system.bus_settings())
            spy.subscribe(
                f"{rig.prefix}/world/command/*",
                lambda m: commands.append((phase[0], m.key, m.payload)),
            )
            for i, target in enumerate(all_targets(rig, ctx)):
                if only and only not in target.key:
                    continue
                phase[0] = target.key
                result = fuzz_target(rig, target, per_key, seed + i, rate)
                report.keys.append(result)
                print(row(result), flush=True)
            phase[0] = "http"
            report.http = fuzz_dashboard(rig, per_key, seed + 1000)
            print(f"dashboard HTTP: {report.http}", flush=True)
            spy.close()
            checks = report.checks
            checks["no service died or restarted"] = (
                "" if system.pids() == pids else f"{pids} -> {system.pids()}"
            )
            lost = tokens - set(system.bus.alive(f"{rig.prefix}/**"))
            checks["every token still alive"] = ", ".join(sorted(lost))
            errors = {k: v for k, v in rig.callback_errors().items() if v}
            checks["no callback raised"] = str(errors) if errors else ""
            checks["the dashboard answered, never with a 500"] = (
                "" if report.http.get("ok") else json.dumps(report.http)
            )
            checks["physics commands finite and in range"] = bad_commands(commands, ctx)
            after = rig.learners()
            changed = [e for e in LEARNERS if after[e] != stores[e]]
            checks["learners' stores unchanged"] = ", ".join(changed)
            finite = all(targets.finite_everywhere(after[e][3]) for e in LEARNERS)
            checks["learners' agents finite"] = "" if finite else "a non-finite value"
            system.tutor("demonstrate")
            system.run_episode(seed=2, max_ticks=20)
            learnt = rig.learners()
            stuck = [e for e in LEARNERS if learnt[e][0] <= after[e][0]]
            checks["the system still learns afterwards"] = ", ".join(stuck)
            log = rig.log_path.read_text(errors="replace")
            checks["no traceback in the services' log"] = (
                "" if "Traceback" not in log else log[log.index("Traceback") :][:2000]
            )
        finally:
            rig.close()
    report.seconds = time.monotonic() - began
    return report


def bad_commands(commands: list[tuple[str, str, bytes]], ctx: targets.Context) -> str:
    """What the devices forwarded to the world, outside the phases that fuzz those keys
    themselves: every command finite and within its effector's range."""
    bad = []
    for phase, key, payload in commands:
        if phase.startswith("world/command/"):
            continue
        effector = key.rsplit("/", 1)[1]
        try:
            value = decode(key, payload, ctx.prefix).value
        except Exception as err:  # noqa: BLE001 - reported
            bad.append(f"{phase}: {err}")
            continue
        lo, hi = ctx.ranges[effector]
        if not (math.isfinite(value) and lo <= value <= hi):
            bad.append(f"{phase}: {effector} {value}")
    return "; ".join(bad[:5])


def row(r: KeyResult) -> str:
    counted = ", ".join(
        f"{name} {got}" + ("" if lo <= got <= hi else f" (expected {lo}..{hi})")
        for name, (lo, hi, got) in r.counted.items()
        if got or hi
    )
    answered = "" if r.answered is None else f", answered {r.answered}"
    verdict = "ok" if r.ok else "FAIL"
    return (
        f"{verdict:4} {r.key:32} {r.kind:5} sent {r.sent:6} ({r.distinct} distinct){answered} "
        f"in {r.seconds:5.1f} s; rejected: {counted}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m benchmarks.fuzz_keys", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--per-key", type=int, default=10000, help="payloads per key and queryable")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate", type=float, default=3000.0, help="puts per second at most")
    parser.add_argument("--only", default="", help="fuzz only the keys containing this")
    parser.add_argument("--out", type=Path, default=None, help="write the report as JSON here")
    args = parser.parse_args(argv)
    if args.per_key < 1:
        parser.error("--per-key must be at least 1")
    report = run(args.per_key, args.seed, args.rate, args.only)
    print()
    print_checks(report.checks)
    print(
        f"{report.sent} payloads on {len(report.keys)} keys and the dashboard's API "
        f"in {report.seconds:.0f} s: {'all checks passed' if report.ok else 'FAILED'}"
    )
    write_report(args.out, report)
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
