"""The local launcher: run `compose.yaml` services as local processes, no Docker needed.

Each service runs in its own process group with its compose environment, in
`depends_on` order (waiting for `service_healthy` dependencies by running their
healthcheck command), its output prefixed and coloured. A pid file per service in the
run directory lets a second `alex up camera` hot-plug one more service into a running
system (dependencies already running are left alone) and `alex down` stop them.

A launcher in the foreground (`Launcher.wait`) also supervises what it started: a
service that exits by itself is started again when its compose `restart` policy says
so (`always`/`unless-stopped`: any exit, `on-failure`: a non-zero one), after a
back-off that doubles from 0.5 s to 10 s and starts over once a run lasted 30 s. A
service being stopped (`alex down`, Ctrl-C, `Launcher.stop`, `alex restart`) is marked
`stopping` in its pid file first and is never restarted. `alex up -d` leaves its
services unsupervised.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from alex_platform.heartbeat import HEALTH_DIR_ENV
from alex_platform.lifecycle import PARENT_PID_ENV
from alex_platform.settings import BusSettings, secrets_dir
from services.launcher.compose import (
    ComposeError,
    ServiceDef,
    default_set,
    load_compose,
    start_order,
)
from services.router.logins import ensure_store, store_path

COLOURS = ("36", "33", "35", "32", "34", "31", "96", "93", "95", "92", "94", "91")


class LaunchError(RuntimeError):
    pass


@dataclass(frozen=True)
class ServiceStatus:
    """What the run directory says of one service: `alive` False for a service whose
    pid file is left but whose process has ended (it crashed, or was killed)."""

    name: str
    pid: int
    alive: bool
    started: float | None  # wall-clock start time, from the pid file
    restarts: int  # how many times `alex restart` or the restart policy started it again
    restarting: bool = False  # it exited and waits out its back-off before it restarts


def resolve(command: tuple[str, ...]) -> list[str]:
    """Map the image's `python` and `alex` onto this interpreter."""
    head, rest = command[0], list(command[1:])
    if head in ("python", "python3"):
        return [sys.executable, *rest]
    if head == "alex":
        return [sys.executable, "-m", "services.cli", *rest]
    return [head, *rest]


def _stat_fields(pid: int) -> list[str] | None:
    """/proc/<pid>/stat from field 3 (state) on, or None where there is no /proc entry."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    fields = _stat_fields(pid)
    return fields is None or fields[0] != "Z"


def _cmdline(pid: int) -> list[str] | None:
    """The process's argv, or None where /proc cannot tell."""
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return None
    return raw.decode(errors="replace").split("\0")[:-1]


def start_ticks(pid: int) -> int | None:
    """When `pid` started (clock ticks since boot, /proc's field 22): with the pid, it
    tells our service from a process that was given the same pid after it ended."""
    fields = _stat_fields(pid)
    return int(fields[19]) if fields is not None and len(fields) > 19 else None


class Launcher:
    def __init__(
        self,
        compose_path: Path,
        env: Mapping[str, str] | None = None,
        run_dir: Path | None = None,
        out: TextIO | None = None,
        colour: bool | None = None,
        detach: bool = False,
    ) -> None:
        self.root = Path(compose_path).resolve().parent
        self.env = dict(os.environ if env is None else env)
        self.services = load_compose(compose_path, self.env)
        self.run_dir = Path(run_dir or self.env.get("ALEX_RUN_DIR") or self.root / ".alex/run")
        self.out = out or sys.stdout
        if colour is None:
            colour = self.out.isatty() and "NO_COLOR" not in self.env
        self.colour = colour
        self.detach = detach  # children outlive this launcher: their output goes to files
        # the services' heartbeat files, which their healthchecks read (the same env)
        self.health_dir = Path(self.env.get(HEALTH_DIR_ENV) or self.run_dir / "health")
        # a locked system (the default): its logins' store, made before the router starts
        self.insecure = BusSettings.model_validate(
            {"insecure": self.env.get("ALEX_INSECURE") or False}
        ).insecure
        self.locked = not self.insecure and not self.env.get("ALEX_ROUTER_CREDENTIALS")
        self.secrets = secrets_dir(self.env, self.root)
        self.children: dict[str, subprocess.Popen] = {}
        self._write_lock = threading.Lock()
        self._pumps: list[threading.Thread] = []
        # supervision (foreground only): the restart policy's back-off and its state
        self.clock = time.monotonic
        self.backoff_initial_s = 0.5
        self.backoff_max_s = 10.0
        self.backoff_reset_s = 30.0  # a run this long starts the back-off over
        self._supervise_lock = threading.RLock()
        self._stopping: set[str] = set()  # services being stopped: never restarted
        self._stopping_all = False  # stop() of everything: nothing is restarted any more
        self._started_at: dict[str, float] = {}  # clock() when each child started
        self._delay: dict[str, float] = {}  # the back-off each service last waited
        self._due: dict[str, float] = {}  # services waiting for their restart: clock() due

    # state -----------------------------------------------------------------

    def _pid_file(self, name: str) -> Path:
        return self.run_dir / f"{name}.json"

    def running_pid(self, name: str) -> int | None:
        """The pid of `name` if a launcher started it and it still runs."""
        record = self._record(name)
        if record is None:
            return None
        pid = int(str(record["pid"]))
        if not pid_alive(pid):
            return None
        started = record.get("start_ticks")
        if started is not None:
            return pid if start_ticks(pid) == started else None  # else reused: ours ended
        # a pid file of an older launcher, with no start time: the command must match
        return pid if _cmdline(pid) in (None, record.get("command")) else None

    def running(self) -> dict[str, int]:
        return {n: pid for n in self.services if (pid := self.running_pid(n)) is not None}

    def _record(self, name: str) -> dict[str, object] | None:
        """The pid file of `name`, or None when there is none or it is unreadable."""
        try:
            record = json.loads(self._pid_file(name).read_text())
            int(record["pid"])
            return record if isinstance(record, dict) else None
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def _write_record(self, name: str, record: dict[str, object]) -> None:
        self._pid_file(name).write_text(json.dumps(record))

    def status(self) -> list[ServiceStatus]:
        """Every service with a pid file in the run directory, dead ones included."""
        out = []
        for name in self.services:
            record = self._record(name)
            if record is None:
                continue
            started = record.get("started")
            out.append(
                ServiceStatus(
                    name=name,
                    pid=int(str(record["pid"])),
                    alive=self.running_pid(name) is not None,
                    started=float(started) if isinstance(started, int | float) else None,
                    restarts=_restarts(record),
                    restarting=bool(record.get("restarting")),
                )
            )
        return out

    def restart(self, name: str) -> None:
        """Stop `name` (if it runs) and start it again alone, counting the restart in
        its pid file (`alex list` shows it)."""
        if name not in self.services:
            known = ", ".join(sorted(self.services))
            raise ComposeError(f"no service {name!r}; known: {known}")
        before = self._record(name) or {}
        restarts = _restarts(before) + 1
        self.stop([name])
        self._pid_file(name).unlink(missing_ok=True)  # a dead one's record too
        self.up([name], with_deps=False)
        record = self._record(name)
        if record is not None:
            record["restarts"] = restarts
            self._write_record(name, record)

    # starting ----------------------------------------------------------------

    def service_env(self, service: ServiceDef) -> dict[str, str]:
        env = {**self.env, **service.environment, "PYTHONUNBUFFERED": "1"}
        env[HEALTH_DIR_ENV] = str(self.health_dir)
        if self.locked:  # each service reads its own password from the store
            env["ALEX_SECRETS_DIR"] = str(self.secrets)
            env["ALEX_ZENOH_LOGINS"] = str(store_path(self.secrets))
        env.pop(PARENT_PID_ENV, None)
        if not self.detach:  # supervised: a child stops by itself once this process is gone
            env[PARENT_PID_ENV] = str(os.getpid())
        return env

    def up(
        self,
        names: list[str] | None = None,
        with_deps: bool = True,
        profiles: tuple[str, ...] = (),
        health_timeout_s: float = 60.0,
        stop: threading.Event | None = None,
    ) -> list[str]:
        """Start `names` (default: the default set) and their dependencies; returns
        the services this call started. Already running ones are skipped. Setting
        `stop` (Ctrl-C) ends the start-up at once, also while a health check waits."""
        wanted = names or default_set(self.services, profiles)
        order = start_order(self.services, wanted, with_deps)  # an unknown name: refused here
        started = []
        self._prepare_bus()
        for name in order:
            if stop is not None and stop.is_set():
                break
            if self.running_pid(name) is not None:
                continue
            self._start(self.services[name])
            started.append(name)
            dependants = [s for s in self.services.values() if name in s.depends_on]
            if any(s.depends_on[name] == "service_healthy" for s in dependants):
                self.wait_healthy(name, health_timeout_s, stop)
        return started

    def _prepare_bus(self) -> None:
        """The logins of a locked system, made before its router starts, and a note in
        the run directory of how the `alex` tools log in (services/launcher/pairing.py)."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if self.locked:
            ensure_store(self.secrets)
        note = {"insecure": self.insecure, "logins": None}
        if self.locked:
            note["logins"] = str(store_path(self.secrets))
        (self.run_dir / "bus-login").write_text(json.dumps(note))

    def _start(self, service: ServiceDef, restarts: int = 0) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.health_dir.mkdir(parents=True, exist_ok=True)
        # a heartbeat left by an earlier run must not pass for this one's
        (self.health_dir / service.name).unlink(missing_ok=True)
        command = resolve(service.command)
        log_path = self.run_dir / f"{service.name}.log"
        output = open(log_path, "ab") if self.detach else subprocess.PIPE  # noqa: SIM115
        child = subprocess.Popen(
            command,
            cwd=self.root,
            env=self.service_env(service),
            stdout=output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            text=not self.detach,
            bufsize=1 if not self.detach else -1,
            errors=None if self.detach else "replace",
        )
        self.children[service.name] = child
        self._stopping.discard(service.name)  # started again (`restart`): supervised again
        self._started_at[service.name] = self.clock()
        record: dict[str, object] = {
            "pid": child.pid,
            "command": command,
            "started": time.time(),
            "start_ticks": start_ticks(child.pid),
        }
        if restarts:
            record["restarts"] = restarts
        self._write_record(service.name, record)
        if self.detach:
            output.close()  # the child holds its own descriptor
            self.say(service.name, f"started (pid {child.pid}), logging to {log_path}")
            return
        pump = threading.Thread(target=self._pump, args=(service.name, child), daemon=True)
        pump.start()
        self._pumps.append(pump)
        self.say(service.name, f"started (pid {child.pid}): {' '.join(service.command)}")

    def wait_healthy(
        self, name: str, timeout_s: float, stop: threading.Event | None = None
    ) -> None:
        """Run `name`'s healthcheck until it passes; returns early when `stop` is set."""
        service = self.services[name]
        if not service.healthcheck:
            return
        stop = stop or threading.Event()
        deadline = time.monotonic() + timeout_s
        command = resolve(service.healthcheck)
        while time.monotonic() < deadline and not stop.is_set():
            child = self.children.get(name)
            if child is not None and child.poll() is not None:
                raise LaunchError(f"{name} exited with {child.returncode} before it was healthy")
            try:
                result = subprocess.run(
                    command,
                    env=self.service_env(service),
                    cwd=self.root,
                    capture_output=True,
                    timeout=15,
                )
                if result.returncode == 0:
                    self.say(name, "healthy")
                    return
            except subprocess.TimeoutExpired:
                pass
            stop.wait(min(service.health_interval_s, 0.5))
        if stop.is_set():
            return
        raise LaunchError(f"{name} not healthy after {timeout_s:.0f} s")

    # output ------------------------------------------------------------------

    def say(self, name: str, line: str) -> None:
        width = max(len(n) for n in self.services)
        tag = f"{name:<{width}} |"
        if self.colour:
            code = COLOURS[list(self.services).index(name) % len(COLOURS)]
            tag = f"\x1b[{code}m{tag}\x1b[0m"
        with self._write_lock:
            self.out.write(f"{tag} {line.rstrip()}\n")
            self.out.flush()

    def _pump(self, name: str, child: subprocess.Popen) -> None:
        assert child.stdout is not None
        for line in child.stdout:
            self.say(name, line)
        self.say(name, f"exited with {child.wait()}")

    # stopping ----------------------------------------------------------------

    def stop(self, names: list[str] | None = None, timeout_s: float = 5.0) -> None:
        """Stop services (default: all this launcher started), dependants first:
        SIGINT to the process group, SIGKILL after `timeout_s`."""
        with self._supervise_lock:  # from here on, none of these is restarted
            if names is None:
                self._stopping_all = True
            targets = set(self.children if names is None else names)
            self._stopping |= targets
            for name in targets:
                self._mark_stopping(name)
            pids = {n: p for n, p in self.running().items() if n in targets}
        order = [n for n in reversed(start_order(self.services, list(self.services))) if n in pids]
        for name in order:
            _signal_group(pids[name], signal.SIGINT)
            deadline = time.monotonic() + timeout_s
            while pid_alive(pids[name]) and time.monotonic() < deadline:
                self._reap(name)
                time.sleep(0.05)
            if pid_alive(pids[name]):
                self.say(name, f"did not stop in {timeout_s:.0f} s; killing")
                _signal_group(pids[name], signal.SIGKILL)
                deadline = time.monotonic() + 5.0
                while pid_alive(pids[name]) and time.monotonic() < deadline:
                    self._reap(name)
                    time.sleep(0.02)
            self._reap(name)
            self._pid_file(name).unlink(missing_ok=True)
        for pump in self._pumps:
            pump.join(timeout=1.0)

    def _mark_stopping(self, name: str) -> None:
        """Tell any launcher supervising `name` (this one or another process) that it
        is being stopped; one waiting for its restart is not restarted: its pid file
        goes."""
        record = self._record(name)
        if record is None:
            return
        if record.get("restarting"):
            self._due.pop(name, None)
            self._pid_file(name).unlink(missing_ok=True)
            return
        record["stopping"] = True
        self._write_record(name, record)

    def _reap(self, name: str) -> None:
        child = self.children.get(name)
        if child is not None:
            child.poll()

    def wait(self, stop: threading.Event, tick_s: float = 0.2) -> None:
        """Block until `stop` is set or every child of this launcher has exited and
        none waits for a restart; meanwhile restart services as their policy says."""
        while not stop.wait(tick_s):
            self.supervise()
            if (
                self.children
                and not self._due
                and all(c.poll() is not None for c in self.children.values())
            ):
                return

    def supervise(self) -> None:
        """One round of supervision at `clock()`: schedule the restart of each child
        that exited by itself under a restarting policy, and start those now due."""
        with self._supervise_lock:
            now = self.clock()
            for name, child in list(self.children.items()):
                code = child.poll()
                if code is None or name in self._due:
                    continue
                if self._wants_restart(name, child, code):
                    self._schedule(name, code, now)
            for name, due in list(self._due.items()):
                if now >= due:
                    self._restart_now(name)

    def _wants_restart(self, name: str, child: subprocess.Popen, code: int) -> bool:
        policy = self.services[name].restart
        if self._stopping_all or name in self._stopping or policy == "no":
            return False
        if policy == "on-failure" and code == 0:
            return False
        record = self._record(name)  # gone, stopping or another pid: someone else's now
        return record is not None and record.get("pid") == child.pid and not record.get("stopping")

    def _schedule(self, name: str, code: int, now: float) -> None:
        ran = now - self._started_at.get(name, now)
        previous = self._delay.get(name)
        if previous is None or ran >= self.backoff_reset_s:
            delay = self.backoff_initial_s
        else:
            delay = min(previous * 2, self.backoff_max_s)
        self._delay[name] = delay
        self._due[name] = now + delay
        record = self._record(name) or {}
        record["restarting"] = True
        self._write_record(name, record)
        restarts = _restarts(record) + 1
        self.say(name, f"{name} exited with {code}; restarting in {delay:g} s (restart {restarts})")

    def _restart_now(self, name: str) -> None:
        del self._due[name]
        record = self._record(name)
        if record is None or not record.get("restarting") or record.get("stopping"):
            return  # stopped (or taken over) while it waited
        restarts = _restarts(record) + 1
        self._start(self.services[name], restarts=restarts)


def _restarts(record: Mapping[str, object]) -> int:
    """How often a pid file's service was restarted (0 in a file written before counts)."""
    return int(str(record.get("restarts", 0) or 0))


def _signal_group(pid: int, signum: int) -> None:
    """Signal the process group that `pid` leads (each service starts its own session);
    only `pid` itself if it leads none, never a group that is not ours."""
    try:
        if os.getpgid(pid) == pid:
            os.killpg(pid, signum)
        else:
            os.kill(pid, signum)
    except (ProcessLookupError, PermissionError):
        pass
