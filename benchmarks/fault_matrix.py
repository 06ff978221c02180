"""`python -m benchmarks.fault_matrix` (`make faults`): every service of a running
real-time system killed, frozen and (the router) restarted in turn, and how the rest
copes, as a table.

The system (router, world, distance, encoders, both wheels, their learners, the tutor
demonstrating, the dashboard) runs in real time on a router of its own on loopback,
started by the launcher from compose.yaml and supervised as a foreground `alex up`
supervises it (its compose restart policy, `unless-stopped`). For each service and
fault (SIGKILL, then the supervisor restarts it; SIGSTOP for `--stop-s`, then SIGCONT;
for the router also a restart, SIGTERM) it measures, from the fault:

- noticed: until its liveliness token is gone (an observer's session, as every
  service's is);
- silence: a frozen sensor, until every learner leaves its values out; a frozen
  effector, until the world holds it at its safe default;
- safe: until every effector the fault leaves without its source has something else
  than that source: the world's safe default (a dead or silent effector), the device's
  watchdog, or the tutor taking over (a learner gone or silent);
- back: from the restart or the SIGCONT until the system is normal again (every token
  alive, world ticks, every learner acting, every effector forwarding);
- lost: committed learner steps lost (ticks in a learner's stats before the fault that
  it no longer has after);
- hand: services that did not come back by themselves within `--recover-s` (the matrix
  then restarts them, and says so).

Prints the table and writes `--out` (JSON); exit 1 if a step was lost or a service
needed a hand.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from alex_platform.arguments import OneLineParser
from alex_platform.messaging import Rejections, subscribe_typed
from alex_platform.settings import free_port
from alex_platform.zenoh_bus import ZenohBus
from benchmarks.checks import seconds
from services.runner.system import System

LEARNERS = ("left-wheel", "right-wheel")
SENSORS = ("distance", "encoders")
SERVICES = (
    "router",
    "world",
    *SENSORS,
    *LEARNERS,
    *(f"alex-{e}" for e in LEARNERS),
    "tutor",
    "dashboard",
)
TOKENS = {
    "router": "service/router",
    "world": "service/world",
    "tutor": "service/tutor",
    "dashboard": "service/dashboard",
    **{d: f"device/{d}" for d in (*SENSORS, *LEARNERS)},
    **{f"alex-{e}": f"learner/{e}" for e in LEARNERS},
}
FRESH_S = 0.5  # normal: a tick, an action and a command of each effector this recent
STEADY_S = 1.0  # back to normal: normal for this long without a break
log = logging.getLogger(__name__)


@dataclass
class Trial:
    service: str
    fault: str
    noticed_s: float | None = None
    silence_s: float | None = None
    safe_s: float | None = None
    back_s: float | None = None
    steps_lost: int = 0
    world_silences: int = 0  # effectors the world held at their safe default for silence
    hand: list[str] = field(default_factory=list)
    note: str = ""


class Observer:
    """What an outsider on the bus sees: tokens, world ticks, actions, commands."""

    def __init__(self, bus: ZenohBus, prefix: str) -> None:
        self.prefix, self.lock = prefix, threading.Lock()
        self.alive: dict[str, bool] = {}
        self.events: list[tuple[float, str, bool]] = []
        self.last_tick = 0.0
        self.last_action: dict[str, float] = {}
        self.commands: list[tuple[float, str, float, str]] = []  # time, effector, value, origin
        rejections = Rejections(log)
        bus.subscribe_liveliness(f"{prefix}/**", self._on_token, history=True)
        subscribe_typed(bus, f"{prefix}/world/tick", self._on_tick, rejections, prefix=prefix)
        subscribe_typed(bus, f"{prefix}/action/*", self._on_action, rejections, prefix=prefix)
        subscribe_typed(
            bus, f"{prefix}/world/command/*", self._on_command, rejections, prefix=prefix
        )

    def _on_token(self, key: str, alive: bool) -> None:
        name = key[len(self.prefix) + 1 :]
        with self.lock:
            self.alive[name] = alive
            self.events.append((time.monotonic(), name, alive))

    def _on_tick(self, _key: str, _tick) -> None:
        self.last_tick = time.monotonic()

    def _on_action(self, key: str, action) -> None:
        if action.origin != "none":
            self.last_action[key.rsplit("/", 1)[1]] = time.monotonic()

    def _on_command(self, key: str, command) -> None:
        with self.lock:
            self.commands.append(
                (time.monotonic(), key.rsplit("/", 1)[1], command.value, command.origin)
            )

    def gone_at(self, token: str, since: float) -> float | None:
        with self.lock:
            return next((t for t, k, a in self.events if k == token and not a and t >= since), None)

    def back_at(self, token: str, since: float) -> float | None:
        with self.lock:
            return next((t for t, k, a in self.events if k == token and a and t > since), None)

    def first_command(self, effector: str, since: float, origins: set[str]) -> float | None:
        with self.lock:
            return next(
                (
                    t
                    for t, e, _v, o in self.commands
                    if e == effector and t >= since and o in origins
                ),
                None,
            )

    def normal(self) -> bool:
        now = time.monotonic()
        with self.lock:
            tokens = all(self.alive.get(t) for t in TOKENS.values())
            commands = {e: t for t, e, _v, _o in self.commands[-200:]}
        return (
            tokens
            and now - self.last_tick < FRESH_S
            and all(now - self.last_action.get(e, 0.0) < FRESH_S for e in LEARNERS)
            and all(now - commands.get(e, 0.0) < FRESH_S for e in LEARNERS)
        )


class Poller:
    """Polls the learners' and the world's stats for what they hold silent, at 5 Hz."""

    def __init__(self, system: System) -> None:
        self.system = system
        self.silent_at: dict[tuple[str, str], float] = {}  # (who, source) -> first seen
        self.takeovers: dict[str, int] = {}  # effector -> its takeovers at the reset
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.2):
            sources = []
            try:
                for e in LEARNERS:
                    stats = self.system.query(f"learner/{e}/stats", timeout=1.0)
                    sources += [(f"alex-{e}", s) for s in stats.silent]
                sources += [
                    ("world", s) for s in self.system.query("world/stats", timeout=1.0).silent
                ]
            except Exception:  # noqa: BLE001 - a service (or the router) is away: try again
                continue
            now = time.monotonic()
            for source in sources:
                self.silent_at.setdefault(source, now)
            for e in LEARNERS:  # an effector taking the tutor's word from a silent learner
                try:
                    takeovers = self.system.query(f"device/{e}/stats", timeout=1.0).takeovers
                except Exception:  # noqa: BLE001 - away: next round
                    continue
                base = self.takeovers.setdefault(e, takeovers)
                if takeovers > base:
                    self.silent_at.setdefault(("takeover", e), now)

    def first(self, who: set[str], source: str, since: float) -> float | None:
        """When every one of `who` had `source` silent (first seen after `since`)."""
        times = [self.silent_at.get((w, source)) for w in who]
        if any(t is None or t < since for t in times):
            return None
        return max(times)  # type: ignore[type-var]

    def reset(self) -> None:
        self.silent_at.clear()
        self.takeovers.clear()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)


class Matrix:
    def __init__(self, tmp: Path, stop_s: float, recover_s: float) -> None:
        self.stop_s, self.recover_s = stop_s, recover_s
        self.log_path = tmp / "services.log"
        self.system = System(
            tmp / "run",
            free_port(),
            self.log_path,
            env={
                "ALEX_STORE_DIR": str(tmp / "stores"),
                "ALEX_WORLD_CLOCK": "realtime",
                "ALEX_WORLD_AUTOSTART": "true",
                "ALEX_TUTOR_MODE": "demonstrate",
                "ALEX_DASHBOARD_PORT": str(free_port()),
            },
        )
        self.prefix = self.system.prefix
        self._supervising = threading.Event()

    def start(self) -> None:
        s = self.system
        s.up(list(SERVICES))
        s.wait_alive(list(TOKENS.values()), timeout=120)
        self.observer_bus = ZenohBus(s.bus_settings())
        self.observer = Observer(self.observer_bus, self.prefix)
        self.poller = Poller(s)
        threading.Thread(target=self._supervise, daemon=True).start()
        self.wait_normal(60)

    def _supervise(self) -> None:
        """What a foreground `alex up` does: restart a service that exits by itself."""
        while not self._supervising.wait(0.1):
            try:
                self.system.launcher.supervise()
            except Exception:  # noqa: BLE001 - reported, and supervision goes on
                log.exception("supervising failed")

    def wait_normal(self, timeout: float) -> float | None:
        began = time.monotonic()
        while time.monotonic() - began < timeout:
            if self.observer.normal():
                return time.monotonic()
            time.sleep(0.05)
        return None

    def wait_back(self, service: str, fault: str, pid: int, t0: float) -> float | None:
        """When the system was back to normal after a fault at `t0`: normal for a whole
        `STEADY_S`, with the service's token back if it went (and, killed, a new
        process). A kill is first waited out until its token is seen gone."""
        token, obs = TOKENS[service], self.observer
        deadline = time.monotonic() + self.recover_s
        while fault != "SIGSTOP" and obs.gone_at(token, t0) is None:
            if time.monotonic() > deadline:
                return None
            time.sleep(0.02)
        since = None
        while time.monotonic() < deadline:
            gone = obs.gone_at(token, t0)
            ok = obs.normal() and (gone is None or obs.back_at(token, gone) is not None)
            if fault != "SIGSTOP":
                ok = ok and self.system.pids().get(service, pid) != pid
            now = time.monotonic()
            if not ok:
                since = None
            elif since is None:
                since = now
            elif now - since >= STEADY_S:
                return since
            time.sleep(0.05)
        return None

    def world_silences(self) -> int | None:
        try:
            return self.system.query("world/stats", timeout=2.0).silences
        except TimeoutError:
            return None

    def ticks(self) -> dict[str, int]:
        """Each learner's ticks, asking again while one is still starting."""
        deadline, out = time.monotonic() + 20, {}
        for e in LEARNERS:
            while e not in out:
                try:
                    out[e] = self.system.query(f"learner/{e}/stats", timeout=2.0).ticks
                except TimeoutError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
        return out

    def trial(self, service: str, fault: str) -> Trial:
        trial = Trial(service, fault)
        if self.wait_normal(30) is None:
            trial.note = "not normal before the fault"
        before = self.ticks()
        silences = self.world_silences()
        pid = self.system.pids()[service]
        self.poller.reset()
        t0 = time.monotonic()
        if fault == "SIGSTOP":
            os.killpg(pid, signal.SIGSTOP)
            time.sleep(self.stop_s)
            os.killpg(pid, signal.SIGCONT)
        else:
            os.killpg(pid, signal.SIGKILL if fault == "SIGKILL" else signal.SIGTERM)
        resumed = time.monotonic()
        back = self.wait_back(service, fault, pid, t0)
        if back is None:
            trial.hand = self.give_a_hand()
            back = self.wait_back(service, "SIGSTOP", pid, t0)
        trial.back_s = None if back is None else back - resumed
        time.sleep(0.3)  # the poller's last round
        self.measure(trial, t0)
        after = self.ticks()
        trial.steps_lost = sum(max(0, before[e] - after[e]) for e in LEARNERS)
        now_silences = self.world_silences()
        if None not in (silences, now_silences):  # a restarted world counts from 0
            trial.world_silences = max(0, now_silences - silences)  # type: ignore[operator]
        return trial

    def measure(self, trial: Trial, t0: float) -> None:
        obs, service = self.observer, trial.service
        gone = obs.gone_at(TOKENS[service], t0)
        trial.noticed_s = None if gone is None else gone - t0
        if service in SENSORS:
            silent = self.poller.first({f"alex-{e}" for e in LEARNERS}, service, t0)
            trial.silence_s = None if silent is None else silent - t0
        elif service in LEARNERS:
            silent = self.poller.first({"world"}, service, t0)
            trial.silence_s = None if silent is None else silent - t0
            # the world holds a dead effector at its safe default on its token's DELETE
            held = gone if trial.fault != "SIGSTOP" else silent
            trial.safe_s = None if held is None else held - t0
        if service.startswith("alex-"):
            # killed, its effector lets go of it on its token's DELETE (and follows the
            # tutor); frozen, its watchdog applies the safe default or it takes the
            # tutor's commands, whichever comes first
            effector = service[len("alex-") :]
            firsts = [obs.first_command(effector, t0, {"watchdog"})]
            firsts.append(self.poller.first({"takeover"}, effector, t0))
            if trial.fault != "SIGSTOP":
                firsts.append(gone)
            known = [t for t in firsts if t is not None]
            trial.safe_s = min(known) - t0 if known else None
        elif service == "world":
            firsts = [obs.first_command(e, t0, {"watchdog"}) for e in LEARNERS]
            if all(firsts):
                trial.safe_s = max(firsts) - t0  # type: ignore[type-var,operator]

    def give_a_hand(self) -> list[str]:
        """Restart whatever is not back (the matrix's hand, reported)."""
        missing = []
        running = self.system.pids()
        for service, token in TOKENS.items():
            if service not in running or not self.observer.alive.get(token):
                missing.append(service)
        for service in missing:
            self.system.launcher.restart(service)
        return missing

    def close(self) -> None:
        self._supervising.set()
        try:
            if hasattr(self, "poller"):
                self.poller.close()
            if hasattr(self, "observer_bus"):
                self.observer_bus.close()
        finally:
            self.system.close()


def plan(services: list[str], faults: list[str]) -> list[tuple[str, str]]:
    out = []
    for service in services:
        for fault in faults:
            out.append((service, fault))
        if service == "router" and "restart" not in faults:
            out.append((service, "restart"))
    return out


def run(
    faults: list[tuple[str, str]] | None = None,
    stop_s: float = 15.0,
    recover_s: float = 30.0,
) -> list[Trial]:
    """Each (service, fault) of `faults` (default: the whole matrix) in turn on one
    running system."""
    logging.getLogger("services.runner.system").setLevel(logging.ERROR)
    trials = []
    with tempfile.TemporaryDirectory() as tmp:
        matrix = Matrix(Path(tmp), stop_s, recover_s)
        try:
            matrix.start()
            for service, fault in faults or plan(list(SERVICES), ["SIGKILL", "SIGSTOP"]):
                trial = matrix.trial(service, fault)
                trials.append(trial)
                print(row(trial), flush=True)
        finally:
            matrix.close()
    return trials


HEADER = (
    "| service | fault | noticed s | silence noticed s | effectors safe s | back s "
    "| steps lost | world held | needed a hand |\n|---|---|---|---|---|---|---|---|---|"
)


def row(t: Trial) -> str:
    hand = ", ".join(t.hand) or "none"
    note = f" ({t.note})" if t.note else ""
    return (
        f"| {t.service} | {t.fault} | {seconds(t.noticed_s)} | {seconds(t.silence_s)} "
        f"| {seconds(t.safe_s)} | {seconds(t.back_s)} | {t.steps_lost} | {t.world_silences} "
        f"| {hand}{note} |"
    )


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m benchmarks.fault_matrix", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--services", default=",".join(SERVICES), help="comma-separated")
    parser.add_argument("--faults", default="SIGKILL,SIGSTOP", help="SIGKILL,SIGSTOP,restart")
    parser.add_argument("--stop-s", type=float, default=15.0, help="how long SIGSTOP lasts")
    parser.add_argument("--recover-s", type=float, default=30.0, help="wait this long for it")
    parser.add_argument("--out", type=Path, default=None, help="write the trials as JSON here")
    args = parser.parse_args(argv)
    services = [s for s in args.services.split(",") if s]
    faults = [f for f in args.faults.split(",") if f]
    unknown = [s for s in services if s not in SERVICES]
    if unknown:
        parser.error(f"--services: no service {', '.join(unknown)}; known: {', '.join(SERVICES)}")
    bad = [f for f in faults if f not in ("SIGKILL", "SIGSTOP", "restart")]
    if bad:
        parser.error(f"--faults: no fault {', '.join(bad)}; known: SIGKILL, SIGSTOP, restart")
    if args.stop_s <= 0 or args.recover_s <= 0:
        parser.error("--stop-s and --recover-s must be positive")
    print(HEADER, flush=True)
    trials = run(plan(services, faults), args.stop_s, args.recover_s)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps([asdict(t) for t in trials], indent=1))
    failed = [t for t in trials if t.steps_lost or t.hand or t.back_s is None]
    verdict = f"{len(failed)} did not" if failed else "every one recovered by itself"
    print(f"{len(trials)} faults: {verdict}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
