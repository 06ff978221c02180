"""`python -m benchmarks.link_cut`: two hosts on one machine, and the link between them
cut for a while and restored; what the system does meanwhile and how soon it is back.

Two network namespaces made for the run, linked by a veth pair (10.77.0.1 and
10.77.0.2, inside the namespaces only), stand for two hosts, each with its own router:

- the **rover** host: its router (on the namespace's loopback and its veth address), the
  world and the rover's devices (distance, encoders, both wheels), started by the
  launcher as `services.runner.system.System` starts a private system;
- the **brain** host: its router, which connects to the rover's across the veth, the
  tutor (demonstrating) and both wheels' learners, started by `alex up --no-deps` in
  that namespace.

On an open bus (ALEX_INSECURE=1, as every private benchmark system runs): the routers'
link carries no login. Once the system runs normally (the learners' actions reach the
effectors) the rover side's veth is set down for `--cut-s` (10 s) and up again. From
the rover side it measures:

- safe: from the cut until every wheel has its safe default (the device's watchdog,
  as it hears neither learner nor tutor; the world holds a silent effector too);
- learner commands in the cut: commands of a learner or the tutor forwarded to the
  world during the cut, after its first 0.5 s (must be 0);
- tokens gone: from the cut until the learners' tokens went (the routers' session
  lease, 10 s), or none when the link was back first;
- back: from the restore until the learners' tokens are alive and each wheel forwards
  a learner's (or, through it, the tutor's) action again;
- crashed: services whose process ended or was replaced (must be none).

Needs root and `ip` (iproute2); without them it says why and exits 2. The namespaces
(and every process in them) go when it ends, however it ends.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from alex_platform.arguments import OneLineParser, refuse
from alex_platform.lifecycle import PARENT_PID_ENV
from alex_platform.zenoh_bus import ZenohBus
from benchmarks.checks import seconds
from benchmarks.fault_matrix import FRESH_S, STEADY_S, Observer
from services.launcher.compose import PACKAGE_ROOT, compose_file
from services.launcher.processes import Launcher
from services.runner.system import System

ROVER_ADDR, BRAIN_ADDR, PREFIX_LEN = "10.77.0.1", "10.77.0.2", 24
PORT = 7447  # each namespace has its own ports: no clash with anything on the host
WHEELS = ("left-wheel", "right-wheel")
ROVER = ["world", "distance", "encoders", *WHEELS]  # the router comes as their dependency
BRAIN = ["router", "tutor", *(f"alex-{w}" for w in WHEELS)]
TOKENS = [
    "service/router",
    "service/world",
    "service/tutor",
    "device/distance",
    "device/encoders",
    *(f"device/{w}" for w in WHEELS),
    *(f"learner/{w}" for w in WHEELS),
]
LEARNER_TOKENS = ["service/tutor", *(f"learner/{w}" for w in WHEELS)]
STRAY_S = 0.5  # commands already on their way when the link went: not the cut's
BACK_WAIT_S = 30.0


@dataclass
class Result:
    cut_s: float
    safe_s: float | None = None
    learner_commands_in_cut: int = 0
    tokens_gone_s: float | None = None
    back_s: float | None = None
    world_silences: int = 0
    watched: list[str] = field(default_factory=list)  # the processes checked for a crash
    crashed: list[str] = field(default_factory=list)
    listening: dict[str, list[str]] = field(default_factory=dict)  # host -> its TCP listeners

    def failures(self) -> list[str]:
        """What this cut did wrong, by the two-host test's rules (none: it passed)."""
        checks = {
            "a process crashed or was replaced": bool(self.crashed),
            "the effectors were not safe within 2 s": self.safe_s is None or self.safe_s >= 2.0,
            "a learner's or the tutor's command reached the world": bool(
                self.learner_commands_in_cut
            ),
            "the world held no silent wheel": self.world_silences < 1,
            "not back within 5 s of the restore": self.back_s is None or self.back_s >= 5.0,
        }
        return [what for what, failed in checks.items() if failed]


def why_not() -> str | None:
    """Why network namespaces cannot be made here, or None when they can."""
    if os.geteuid() != 0:
        return f"making network namespaces needs root (running as uid {os.geteuid()})"
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2) to make network namespaces with"
    probe = f"alexprobe{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip() or made.returncode}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {done.stderr.strip()}")


class Hosts:
    """Two network namespaces, `rover` and `brain`, linked by a veth pair; closed, they
    go with every process still in them."""

    def __init__(self) -> None:
        tag = os.getpid()
        self.rover, self.brain = f"alex-rover-{tag}", f"alex-brain-{tag}"
        self.rover_veth, self.brain_veth = f"ar{tag}", f"ab{tag}"  # at most 15 characters
        self.made: list[str] = []

    def make(self) -> Hosts:
        try:
            for ns in (self.rover, self.brain):
                _ip("netns", "add", ns)
                self.made.append(ns)
            _ip(
                "link",
                "add",
                self.rover_veth,
                "netns",
                self.rover,
                "type",
                "veth",
                "peer",
                "name",
                self.brain_veth,
                "netns",
                self.brain,
            )
            for ns, veth, addr in (
                (self.rover, self.rover_veth, ROVER_ADDR),
                (self.brain, self.brain_veth, BRAIN_ADDR),
            ):
                _ip("-n", ns, "addr", "add", f"{addr}/{PREFIX_LEN}", "dev", veth)
                _ip("-n", ns, "link", "set", veth, "up")
                _ip("-n", ns, "link", "set", "lo", "up")
        except BaseException:
            self.close()
            raise
        return self

    def exec(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def close(self) -> None:
        """Stop what still runs in the namespaces (all of it started by this run), then
        delete them (their veth ends go with them)."""
        for ns in self.made:
            pids = _pids_in(ns)
            for pid in pids:
                _signal(pid, signal.SIGTERM)
            deadline = time.monotonic() + 5
            while pids and time.monotonic() < deadline:
                time.sleep(0.1)
                pids = [p for p in pids if _alive(p)]
            for pid in pids:
                _signal(pid, signal.SIGKILL)
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        self.made.clear()

    def __enter__(self) -> Hosts:
        return self.make()

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _pids_in(ns: str) -> list[int]:
    done = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
    return [int(p) for p in done.stdout.split() if p.isdigit()]


def _signal(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def listeners(tables: str) -> list[str]:
    """`address:port` of each listening socket in /proc/net/tcp (and tcp6) text."""
    found = set()
    for line in tables.splitlines():
        fields = line.split()
        if len(fields) < 4 or fields[3] != "0A" or ":" not in fields[1]:  # 0A: LISTEN
            continue
        address, port = fields[1].split(":")
        raw = bytes.fromhex(address)  # 32-bit words in the host's (little-endian) order
        word = b"".join(raw[k : k + 4][::-1] for k in range(0, len(raw), 4))
        host = str(ipaddress.ip_address(word))
        host = host if len(raw) == 4 else f"[{host}]"
        found.add(f"{host}:{int(port, 16)}")
    return sorted(found)


def _tcp_tables(prefix: list[str]) -> str:
    done = subprocess.run(
        [*prefix, "cat", "/proc/net/tcp", "/proc/net/tcp6"], capture_output=True, text=True
    )
    return done.stdout


def run(hosts: Hosts, cut_s: float = 10.0, work: Path | None = None) -> Result:
    """The measurement, run inside the rover's namespace (its observer must be on that
    side of the link); returns what it found."""
    with tempfile.TemporaryDirectory(prefix="alex-link-cut-") as tmp:
        folder = work or Path(tmp)
        out, log = folder / "result.json", folder / "inside.log"
        command = [
            *hosts.exec(hosts.rover),
            sys.executable,
            "-m",
            "benchmarks.link_cut",
            "--inside",
            f"--brain={hosts.brain}",
            f"--veth={hosts.rover_veth}",
            f"--cut-s={cut_s}",
            f"--work={folder}",
        ]
        with open(log, "wb") as sink:
            inside = subprocess.run(
                command, cwd=PACKAGE_ROOT, stdout=sink, stderr=subprocess.STDOUT, timeout=600
            )
        if inside.returncode != 0 or not out.exists():
            tail = log.read_text(errors="replace")[-4000:]
            raise RuntimeError(f"the run in {hosts.rover} failed ({inside.returncode}):\n{tail}")
        return Result(**json.loads(out.read_text()))


class Inside:
    """Both hosts' services, and the observer on the rover's side."""

    def __init__(self, work: Path, brain_ns: str, veth: str) -> None:
        self.work, self.brain_ns, self.veth = work, brain_ns, veth
        common = {
            "ALEX_STORE_DIR": str(work / "stores"),
            "ALEX_WORLD_CLOCK": "realtime",
            "ALEX_INSECURE": "1",
        }
        self.rover = System(
            work / "run-rover",
            PORT,
            work / "rover.log",
            env={
                **common,
                "ALEX_WORLD_AUTOSTART": "true",
                "ALEX_ROUTER_LISTEN": f"tcp/{ROVER_ADDR}:{PORT}",  # also on the veth address
            },
        )
        router_config = work / "brain-router.json5"  # the brain's router dials the rover's
        router_config.write_text(
            json.dumps(
                {
                    "connect": {
                        "endpoints": [f"tcp/{ROVER_ADDR}:{PORT}"],
                        "retry": {"period_init_ms": 250, "period_max_ms": 1000},
                    }
                }
            )
        )
        self.brain_env = {
            **os.environ,
            **common,
            "ALEX_RUN_DIR": str(work / "run-brain"),
            "ALEX_ROUTER_PORT": str(PORT),
            "ALEX_ZENOH_CONNECT": f"tcp/127.0.0.1:{PORT}",
            "ALEX_ZENOH_CONFIG": str(router_config),  # its clients set their own endpoints
            "ALEX_TUTOR_MODE": "demonstrate",
            "NO_COLOR": "1",
            PARENT_PID_ENV: str(os.getpid()),
        }
        self.brain: subprocess.Popen | None = None

    def start(self) -> None:
        self.rover.up(ROVER)
        with open(self.work / "brain.log", "wb") as sink:
            self.brain = subprocess.Popen(
                [
                    "ip",
                    "netns",
                    "exec",
                    self.brain_ns,
                    sys.executable,
                    "-m",
                    "services.cli",
                    "up",
                    "--no-deps",
                    *BRAIN,
                ],
                cwd=PACKAGE_ROOT,
                env=self.brain_env,
                stdout=sink,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.rover.wait_alive(TOKENS, timeout=120)
        self.observer_bus = ZenohBus(self.rover.bus_settings())
        self.observer = Observer(self.observer_bus, self.rover.prefix)

    def brain_launcher(self) -> Launcher:
        """A view of the brain's run directory (its pid files), not a second launcher."""
        return Launcher(compose_file(self.brain_env), env=self.brain_env)

    def processes(self) -> dict[str, tuple[int, int]]:
        """Service -> (pid, restarts) on both hosts, the brain's `alex up` included."""
        found = {
            f"rover/{s.name}": (s.pid, s.restarts) for s in self.rover.launcher.status() if s.alive
        }
        found |= {
            f"brain/{s.name}": (s.pid, s.restarts)
            for s in self.brain_launcher().status()
            if s.alive
        }
        if self.brain is not None and self.brain.poll() is None:
            found["brain/alex up"] = (self.brain.pid, 0)
        return found

    def acting(self, since: float, origins: set[str]) -> float | None:
        """When every wheel had forwarded a command of `origins` after `since`."""
        firsts = [self.observer.first_command(w, since, origins) for w in WHEELS]
        return None if None in firsts else max(firsts)  # type: ignore[type-var]

    def wait_acting(self, since: float, timeout: float) -> float | None:
        """When every token was alive and every wheel forwarded a learner's (or the
        tutor's) command after `since`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            tokens = all(self.observer.alive.get(t) for t in TOKENS)
            at = self.acting(since, {"alex", "tutor"})
            if tokens and at is not None:
                return at
            time.sleep(0.02)
        return None

    def normal(self, now: float) -> bool:
        """Every token alive, and every wheel forwarding a learner's command within
        the last FRESH_S, each one since the last token came back."""
        with self.observer.lock:
            tokens = all(self.observer.alive.get(t) for t in TOKENS)
            returned = max((t for t, _k, alive in self.observer.events if alive), default=0.0)
        at = self.acting(max(now - FRESH_S, returned), {"alex", "tutor"})
        return tokens and at is not None

    def wait_back(self, restored: float, timeout: float) -> float | None:
        """From `restored`, the start of the first STEADY_S of normal running."""
        deadline, since = restored + timeout, None
        while time.monotonic() < deadline:
            now = time.monotonic()
            if not self.normal(now):
                since = None
            elif since is None:
                since = now
            elif now - since >= STEADY_S:
                return since
            time.sleep(0.02)
        return None

    def world_silences(self) -> int:
        return self.rover.query("world/stats", timeout=5.0).silences

    def link(self, up: bool) -> float:
        subprocess.run(["ip", "link", "set", self.veth, "up" if up else "down"], check=True)
        return time.monotonic()

    def measure(self, cut_s: float) -> Result:
        result = Result(cut_s)
        if self.wait_acting(time.monotonic(), 90) is None:
            raise RuntimeError("the learners' actions never reached the effectors")
        time.sleep(2.0)  # a while of normal running
        before, silences = self.processes(), self.world_silences()
        result.listening = {
            "rover": listeners(_tcp_tables([])),  # this process runs in the rover's namespace
            "brain": listeners(_tcp_tables(["ip", "netns", "exec", self.brain_ns])),
        }
        cut = self.link(up=False)
        time.sleep(cut_s)
        restored = self.link(up=True)
        safe = [self.observer.first_command(w, cut, {"watchdog"}) for w in WHEELS]
        if None not in safe:
            result.safe_s = max(safe) - cut  # type: ignore[type-var,operator]
        with self.observer.lock:
            result.learner_commands_in_cut = sum(
                1
                for t, _e, _v, origin in self.observer.commands
                if cut + STRAY_S <= t < restored and origin in ("alex", "tutor")
            )
        back = self.wait_back(restored, BACK_WAIT_S)
        gone = [self.observer.gone_at(t, cut) for t in LEARNER_TOKENS]
        known = [t for t in gone if t is not None]
        result.tokens_gone_s = min(known) - cut if known else None
        result.back_s = None if back is None else back - restored
        time.sleep(1.0)  # a crash soon after the restore counts too
        after = self.processes()
        result.watched = sorted(before)
        result.crashed = sorted(n for n, p in before.items() if after.get(n) != p)
        result.world_silences = max(0, self.world_silences() - silences)
        return result

    def close(self) -> None:
        try:
            if hasattr(self, "observer_bus"):
                self.observer_bus.close()
            if self.brain is not None and self.brain.poll() is None:
                os.killpg(self.brain.pid, signal.SIGINT)  # `alex up` stops its services
                try:
                    self.brain.wait(20)
                except subprocess.TimeoutExpired:
                    os.killpg(self.brain.pid, signal.SIGKILL)
        finally:
            self.rover.close()


def inside(work: Path, brain_ns: str, veth: str, cut_s: float) -> int:
    system = Inside(work, brain_ns, veth)
    try:
        system.start()
        result = system.measure(cut_s)
    finally:
        system.close()
    (work / "result.json").write_text(json.dumps(asdict(result)))
    return 0


HEADER = (
    "| link cut s | effectors safe s | learner commands in the cut | tokens gone s "
    "| back s | world held | crashed |\n|---|---|---|---|---|---|---|"
)


def row(r: Result) -> str:
    return (
        f"| {r.cut_s:g} | {seconds(r.safe_s)} | {r.learner_commands_in_cut} | "
        f"{seconds(r.tokens_gone_s)} | {seconds(r.back_s)} | {r.world_silences} | "
        f"{', '.join(r.crashed) or 'none'} |"
    )


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m benchmarks.link_cut", description=__doc__.split("\n")[0])
    parser.add_argument("--cut-s", type=float, default=10.0, help="how long the link is down")
    parser.add_argument("--runs", type=int, default=1, help="cuts, each on a fresh system")
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    parser.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--brain", help=argparse.SUPPRESS)
    parser.add_argument("--veth", help=argparse.SUPPRESS)
    parser.add_argument("--work", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if not 0 < args.cut_s <= 120:
        parser.error("--cut-s must be above 0 and at most 120")
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    if args.inside:
        return inside(args.work, args.brain, args.veth, args.cut_s)
    reason = why_not()
    if reason:
        refuse(parser.prog, reason)
    print(HEADER, flush=True)
    results = []
    for _ in range(args.runs):
        try:
            with Hosts() as hosts:
                results.append(run(hosts, args.cut_s))
        except (RuntimeError, OSError, subprocess.SubprocessError) as err:
            refuse(parser.prog, f"the two hosts could not be run: {err}")
        print(row(results[-1]), flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps([asdict(r) for r in results], indent=1))
    bad = [r for r in results if r.failures()]
    for r in bad:
        print("failed: " + "; ".join(r.failures()))
    print(
        f"{len(results)} cuts: {f'{len(bad)} failed' if bad else 'every one recovered within 5 s'}"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
