"""The tools a ROS 2 user reaches for, as `alex` subcommands: `echo`, `hz`, `list`,
`describe` on the bus (each logs in like any service), and `ps`, `logs`, `restart`,
`forget` on the local launcher's run directory.

The bus tools take a `Bus` and write to a text stream, so the unit tests run them on
`MemoryBus`; `services/cli.py` only parses the arguments and opens the session.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from alex_platform.arguments import NAME, name
from alex_platform.bus import Bus, Message
from alex_platform.discovery import describe
from schemas.base import MessageError
from schemas.devices import DeviceDescription
from schemas.keyspace import decode
from schemas.signals import DeviceSample
from services.watch import Rates, follow_rates

if TYPE_CHECKING:
    from services.launcher.processes import Launcher


# arguments -------------------------------------------------------------------


@dataclass(frozen=True)
class EchoTarget:
    key_expr: str
    mode: str  # "device", "signal" or "raw"
    device: str = ""
    signal: str = ""


def echo_target(text: str, prefix: str) -> EchoTarget:
    """`DEVICE`, `DEVICE/SIGNAL`, or a key (expression) under the prefix."""
    if text.startswith(f"{prefix}/") or "*" in text:
        if "" not in text.split("/") and not set(text) & set("?#$ "):
            return EchoTarget(text, "raw")
    parts = text.split("/")
    if len(parts) <= 2 and all(NAME.match(p) for p in parts):
        if len(parts) == 1:
            return EchoTarget(f"{prefix}/signal/{text}", "device", device=text)
        return EchoTarget(f"{prefix}/signal/{parts[0]}", "signal", *parts)
    raise argparse.ArgumentTypeError(
        f"a device (distance), a signal (distance/range) or a key under {prefix}/ "
        f"({prefix}/world/tick, {prefix}/action/*), not {text!r}"
    )


# output ------------------------------------------------------------------------


class PipeClosed(Exception):
    """The reader of our output went away (`alex echo distance | head -3`)."""


def write_line(out: TextIO, line: str) -> None:
    try:
        out.write(line + "\n")
        out.flush()
    except BrokenPipeError:
        raise PipeClosed from None


def quiet_closed_stdout() -> None:
    """After a closed pipe, point stdout at /dev/null so the interpreter's final flush
    does not print a BrokenPipeError of its own (the recipe of Python's signal docs)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _number(value: float) -> str:
    return f"{value:.6g}"


# echo ------------------------------------------------------------------------------


def echo_lines(message: Message, target: EchoTarget, prefix: str) -> str | None:
    """One message as one line, or None when it has nothing for this target."""
    if target.mode == "raw":
        try:
            body = json.dumps(json.loads(message.payload), separators=(", ", ": "))
        except (ValueError, UnicodeDecodeError):
            body = f"<{len(message.payload)} bytes>"
        return body if message.key == target.key_expr else f"{message.key} {body}"
    try:
        sample = decode(message.key, message.payload, prefix)
    except MessageError as err:
        return f"# rejected: {err}"
    if not isinstance(sample, DeviceSample):
        return None
    head = f"tick={sample.tick} t={sample.sim_time:.2f}"
    if target.mode == "signal":
        value = sample.values.get(target.signal)
        shown = "absent" if value is None else _number(value)
        return f"{head} {target.device}/{target.signal}={shown}"
    values = " ".join(f"{n}={_number(v)}" for n, v in sample.values.items())
    return f"{head} {values}"


def echo_bus(
    bus: Bus,
    prefix: str,
    target: EchoTarget,
    out: TextIO,
    stop: threading.Event,
    count: int | None = None,
) -> int:
    """Print what arrives on `target` until `count` lines, `stop`, or a closed pipe."""
    lines: queue.Queue[str] = queue.Queue()

    def on_message(message: Message) -> None:
        line = echo_lines(message, target, prefix)
        if line is not None:
            lines.put(line)

    handle = bus.subscribe(target.key_expr, on_message)
    printed = 0
    try:
        while not stop.is_set() and (count is None or printed < count):
            try:
                line = lines.get(timeout=0.1)
            except queue.Empty:
                continue
            write_line(out, line)
            printed += 1
    finally:
        handle.close()
    return 0


# hz --------------------------------------------------------------------------------


def hz_bus(
    bus: Bus,
    prefix: str,
    devices: list[str],
    window_s: float,
    out: TextIO,
    stop: threading.Event,
    every_s: float = 1.0,
) -> int:
    """Print every `every_s` the sample rate of each device and signal over `window_s`."""
    rates = Rates(window_s)
    handles = follow_rates(bus, prefix, rates, devices)
    try:
        while not stop.wait(every_s):
            rows = rates.report(devices or None) or ["(no samples yet)"]
            write_line(out, f"--- {time.strftime('%H:%M:%S')}  window {window_s:g} s")
            for row in rows:
                write_line(out, row)
    finally:
        for handle in handles:
            handle.close()
    return 0


# describe and list -------------------------------------------------------------


def describe_text(description: DeviceDescription) -> list[str]:
    """A device's description as lines a person reads."""
    head = f"{description.id}: {description.kind}"
    lines = [head + (f" - {description.summary}" if description.summary else "")]
    if description.kind == "sensor":
        width = max(len(s.name) for s in description.signals)
        lines.append("signals:")
        for spec in description.signals:
            lo = "?" if spec.min is None else _number(spec.min)
            hi = "?" if spec.max is None else _number(spec.max)
            unit = f" {spec.unit}" if spec.unit else ""
            lines.append(f"  {spec.name:<{width}}  {lo} .. {hi}{unit}")
    else:
        assert description.action_min is not None and description.action_max is not None
        assert description.safe_default is not None
        lines.append(
            f"action: {_number(description.action_min)} .. {_number(description.action_max)}"
        )
        lines.append(f"safe default: {_number(description.safe_default)}")
    return lines


@dataclass(frozen=True)
class Entry:
    name: str
    kind: str  # sensor, effector, learner, service, or "?" (a device that did not answer)
    health: str  # alive or gone
    uptime_s: float | None = None
    restarts: int | None = None
    service: str = ""  # the launcher's service, where it knows one


@dataclass(frozen=True)
class Known:
    """What the local launcher knows of one of its services."""

    service: str
    alive: bool
    started: float | None
    restarts: int


def bus_name(service: str, environment: dict[str, str]) -> tuple[str, str]:
    """The (group, name) under which a launcher's service shows on the bus."""
    effector = environment.get("ALEX_LEARNER_EFFECTOR")
    if effector:
        return "learner", effector
    if service in ("router", "world", "tutor", "dashboard"):
        return "service", service
    return "device", service


def list_bus(
    bus: Bus,
    prefix: str,
    known: dict[tuple[str, str], Known] | None = None,
    now: float | None = None,
    timeout: float = 1.0,
) -> list[Entry]:
    """Every device, learner and service alive on the bus, and those the launcher
    started that are not (gone)."""
    known = known or {}
    now = time.time() if now is None else now
    alive: dict[tuple[str, str], str] = {}
    for group in ("device", "learner", "service"):
        for key in bus.alive(f"{prefix}/{group}/*", timeout=timeout):
            alive[(group, key.rsplit("/", 1)[1])] = "alive"
    kinds: dict[str, str] = {}

    def ask(device: str) -> None:
        found = describe(bus, prefix, device, timeout=timeout, attempts=1)
        kinds[device] = found.kind if found is not None else "?"

    askers = [
        threading.Thread(target=ask, args=(n,), daemon=True) for g, n in alive if g == "device"
    ]
    for asker in askers:
        asker.start()
    for asker in askers:
        asker.join(timeout * 3)
    entries = []
    for group, entity in sorted(set(alive) | set(known)):
        launched = known.get((group, entity))
        health = "alive" if (group, entity) in alive else "gone"
        if group == "device":
            kind = kinds.get(entity, "?")
        else:
            kind = group
        uptime = None
        if launched is not None and launched.alive and launched.started is not None:
            uptime = max(0.0, now - launched.started)
        entries.append(
            Entry(
                name=entity,
                kind=kind,
                health=health,
                uptime_s=uptime if health == "alive" else None,
                restarts=launched.restarts if launched is not None else None,
                service=launched.service if launched is not None else "",
            )
        )
    return entries


def duration(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    seconds = int(seconds)
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"


def list_text(entries: list[Entry]) -> list[str]:
    rows = [f"{'NAME':<16} {'KIND':<9} {'HEALTH':<7} {'UPTIME':>8} {'RESTARTS':>8}  SERVICE"]
    for e in entries:
        restarts = "-" if e.restarts is None else str(e.restarts)
        rows.append(
            f"{e.name:<16} {e.kind:<9} {e.health:<7} {duration(e.uptime_s):>8} "
            f"{restarts:>8}  {e.service or '-'}"
        )
    return rows


# the launcher's run directory -------------------------------------------------------


def launcher_known(launcher: Launcher) -> dict[tuple[str, str], Known]:
    out = {}
    for status in launcher.status():
        group_name = bus_name(status.name, dict(launcher.services[status.name].environment))
        out[group_name] = Known(status.name, status.alive, status.started, status.restarts)
    return out


def ps_text(launcher: Launcher) -> list[str]:
    rows = [f"{'SERVICE':<20} {'PID':>7} {'HEALTH':<10} {'UPTIME':>8} {'RESTARTS':>8}"]
    now = time.time()
    for s in launcher.status():
        uptime = now - s.started if s.alive and s.started is not None else None
        health = "alive" if s.alive else "restarting" if s.restarting else "dead"
        rows.append(f"{s.name:<20} {s.pid:>7} {health:<10} {duration(uptime):>8} {s.restarts:>8}")
    return rows


def follow(path: Path, out: TextIO, stop: threading.Event, tail: bool) -> None:
    """Copy `path` to `out`; with `tail`, then what is appended, until `stop`."""
    with open(path, "rb") as log:
        while True:
            chunk = log.read(65536)
            if chunk:
                try:
                    out.write(chunk.decode(errors="replace"))
                    out.flush()
                except BrokenPipeError:
                    raise PipeClosed from None
                continue
            if not tail or stop.wait(0.2):
                return


def learner_stores(launcher: Launcher) -> dict[str, tuple[str, Path]]:
    """effector -> (launcher service, store path) of every learner in the compose file."""
    out = {}
    for service in launcher.services.values():
        env = service.environment
        effector, store = env.get("ALEX_LEARNER_EFFECTOR"), env.get("ALEX_LEARNER_STORE")
        if effector and store:
            out[effector] = (service.name, launcher.root / store)
    return out


def store_files(store: Path) -> list[Path]:
    """The store and SQLite's side files next to it, those that exist."""
    candidates = [store, *(store.with_name(store.name + s) for s in ("-wal", "-shm", "-journal"))]
    return [p for p in candidates if p.exists()]


@contextmanager
def closed_pipe_is_the_end() -> Iterator[None]:
    """A tool's output piped into `head`: stop quietly once the reader is gone."""
    try:
        yield
    except PipeClosed:
        quiet_closed_stdout()


# the commands (`services/cli.py` adds the parsers) -----------------------------------


def _session() -> tuple[Bus, str]:
    from alex_platform.settings import BusSettings
    from alex_platform.zenoh_bus import ZenohBus

    settings = BusSettings()
    return ZenohBus(settings), settings.prefix


def _launcher(args: argparse.Namespace) -> Launcher:
    from services.launcher.compose import compose_file
    from services.launcher.processes import Launcher

    return Launcher(Path(args.file) if args.file else compose_file(), detach=True)


def cmd_echo(args: argparse.Namespace) -> int:
    from alex_platform.arguments import refuse
    from alex_platform.lifecycle import stop_event
    from alex_platform.settings import BusSettings

    try:
        target = echo_target(args.target, BusSettings().prefix)
    except argparse.ArgumentTypeError as err:
        refuse("alex echo", f"argument target: {err}")
    stop = stop_event()
    bus, prefix = _session()
    with bus, closed_pipe_is_the_end():
        return echo_bus(bus, prefix, target, sys.stdout, stop, args.count)
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    from alex_platform.lifecycle import stop_event

    stop = stop_event()
    bus, prefix = _session()
    with bus, closed_pipe_is_the_end():
        return hz_bus(bus, prefix, args.devices, args.window, sys.stdout, stop)
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from services.launcher.compose import ComposeError

    try:
        known = launcher_known(_launcher(args))
    except ComposeError:
        known = {}  # no compose file here: only what the bus says
    bus, prefix = _session()
    with bus, closed_pipe_is_the_end():
        for row in list_text(list_bus(bus, prefix, known)):
            write_line(sys.stdout, row)
    return 0


def cmd_describe(args: argparse.Namespace) -> int:
    from alex_platform.arguments import refuse

    bus, prefix = _session()
    with bus:
        found = describe(bus, prefix, args.device, attempts=1)
        if found is None:
            alive = sorted(k.rsplit("/", 1)[1] for k in bus.alive(f"{prefix}/device/*"))
            refuse(
                "alex describe",
                f"no device {args.device!r} answered on {prefix}/device/{args.device}/describe;"
                f" alive: {', '.join(alive) or 'none'}",
            )
    with closed_pipe_is_the_end():
        for line in describe_text(found):
            write_line(sys.stdout, line)
    return 0


def cmd_ps(args: argparse.Namespace) -> int:
    with closed_pipe_is_the_end():
        for row in ps_text(_launcher(args)):
            write_line(sys.stdout, row)
    return 0


def _known_service(launcher: Launcher, service: str, command: str) -> None:
    from alex_platform.arguments import refuse

    if service not in launcher.services:
        known = ", ".join(sorted(launcher.services))
        refuse(f"alex {command}", f"no service {service!r}; known: {known}")


def cmd_logs(args: argparse.Namespace) -> int:
    from alex_platform.arguments import refuse
    from alex_platform.lifecycle import stop_event

    launcher = _launcher(args)
    _known_service(launcher, args.service, "logs")
    path = launcher.run_dir / f"{args.service}.log"
    if not path.exists():
        refuse(
            "alex logs",
            f"no log {path} (only `alex up -d` writes one; `alex up` prints it instead)",
        )
    with closed_pipe_is_the_end():
        follow(path, sys.stdout, stop_event(), tail=args.follow)
    return 0


def cmd_restart(args: argparse.Namespace) -> int:
    from services.launcher.processes import LaunchError

    launcher = _launcher(args)
    _known_service(launcher, args.service, "restart")
    try:
        launcher.restart(args.service)
    except LaunchError as err:  # it started but never became healthy: one line
        print(f"alex restart: {err}", file=sys.stderr)
        return 1
    return 0


def cmd_forget(args: argparse.Namespace) -> int:
    from alex_platform.arguments import refuse

    launcher = _launcher(args)
    stores = learner_stores(launcher)
    if args.all == (args.effector is not None):
        refuse("alex forget", "name one EFFECTOR or give --all, not both or neither")
    if args.effector is not None and args.effector not in stores:
        refuse(
            "alex forget",
            f"no learner for {args.effector!r}; learners: {', '.join(sorted(stores))}",
        )
    chosen = sorted(stores) if args.all else [args.effector]
    running = [e for e in chosen if launcher.running_pid(stores[e][0]) is not None]
    if running:
        names = ", ".join(stores[e][0] for e in running)
        refuse("alex forget", f"stop {names} first (`alex down {names}`): it uses its store")
    files = [p for e in chosen for p in store_files(stores[e][1])]
    if not files:
        print(f"nothing to forget: no store of {', '.join(chosen)}")
        return 0
    for path in files:
        print(f"  {path}")
    if not args.yes:
        try:
            answer = input(f"delete these {len(files)} file(s), what was learnt? [y/N] ")
        except EOFError:
            answer = ""
        if answer.strip().lower() not in ("y", "yes"):
            print("kept")
            return 1
    for path in files:
        path.unlink(missing_ok=True)
    print(f"forgot {', '.join(chosen)}")
    return 0


def add_parsers(sub: argparse._SubParsersAction[Any]) -> None:
    """The inspection tools' subcommands, on `alex`'s subparsers."""
    from alex_platform import arguments as types

    echo = sub.add_parser("echo", help="print a device's, a signal's or a key's messages")
    echo.add_argument("target", help="DEVICE, DEVICE/SIGNAL, or a key (expression) alex/...")
    echo.add_argument("-n", "--count", type=types.count, default=None, help="stop after N")
    echo.set_defaults(func=cmd_echo)

    hz = sub.add_parser("hz", help="sample rates per device and signal, every second")
    hz.add_argument("devices", nargs="*", type=name, help="devices (default: all)")
    hz.add_argument("--window", type=types.seconds, default=5.0, help="seconds (default 5)")
    hz.set_defaults(func=cmd_hz)

    listing = sub.add_parser("list", help="devices, learners and services: kind, health")
    listing.set_defaults(func=cmd_list)

    desc = sub.add_parser("describe", help="what a device says it is")
    desc.add_argument("device", type=name)
    desc.set_defaults(func=cmd_describe)

    logs = sub.add_parser("logs", help="a service's log of `alex up -d`")
    logs.add_argument("service", type=name)
    logs.add_argument("-f", "--follow", action="store_true", help="then what is appended")
    logs.set_defaults(func=cmd_logs)

    restart = sub.add_parser("restart", help="stop then start one service")
    restart.add_argument("service", type=name)
    restart.set_defaults(func=cmd_restart)

    forget = sub.add_parser("forget", help="delete what a learner has learnt (its store)")
    forget.add_argument("effector", nargs="?", type=name, default=None)
    forget.add_argument("--all", action="store_true", help="every learner's store")
    forget.add_argument("-y", "--yes", action="store_true", help="do not ask")
    forget.set_defaults(func=cmd_forget)
