"""The system under real Docker Compose: start-up to healthy, CPU, watchdog trips.

    python -m benchmarks.bench_compose [--compose-file compose.yaml] [--seconds 60]

With a built image (scripts/build-image.sh) and an engine (scripts/docker-env.sh; its
DOCKER_HOST is read from `scripts/docker-env.sh env` when unset), on a free router port
and its own project name, so that it never meets a system on 7447:

1. `docker compose up -d`, then polls `docker compose ps` until every service of the
   default set is healthy: the seconds from the start of `up`, and each service's.
2. The running system (episodes, the virtual tutor demonstrating) for `--seconds`: the
   CPU of every container (cgroup usage from the engine's stats, healthcheck probes
   included, since they run in the container) and of the engine's own processes
   (dockerd and containerd, and the containerd shims without the processes they
   reaped), in % of one core; the watchdog trips ("no command for") in the logs of that window.
3. The idle system: the world paused (`world/control` pause, so no episode runs), the
   same figures over another `--seconds`.

Then `docker compose down -v`. Prints a table and, with `--json`, writes the figures.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import shlex
import socket
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TRIP = re.compile(r"no command for [0-9.]+ s")
ENGINE_PROCESSES = ("dockerd", "containerd", "containerd-shim", "containerd-shim-runc-v2")


class _UnixHTTP(http.client.HTTPConnection):
    """HTTP over the engine's unix socket (the standard library has no such client)."""

    def __init__(self, path: str) -> None:
        super().__init__("localhost", timeout=30)
        self.path = path

    def connect(self) -> None:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(30)
        sock.connect(self.path)
        self.sock = sock


def docker_env() -> dict[str, str]:
    env = dict(os.environ)
    if not env.get("DOCKER_HOST"):
        out = subprocess.run(
            ["bash", str(ROOT / "scripts/docker-env.sh"), "env"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for line in out.splitlines():
            for word in shlex.split(line.removeprefix("export ")):
                name, sep, value = word.partition("=")
                if sep:
                    env[name] = value
    env.setdefault("COMPOSE_BAKE", "false")
    env.setdefault("DOCKER_BUILDKIT", "0")
    return env


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Compose:
    def __init__(self, compose_file: Path, project: str, env: dict[str, str]) -> None:
        self.base = ["docker", "compose", "-f", str(compose_file), "-p", project]
        self.env = env
        socket_path = env["DOCKER_HOST"].removeprefix("unix://")
        self.socket_path = socket_path

    def run(self, *args: str, timeout: float = 180, check: bool = True) -> str:
        result = subprocess.run(
            [*self.base, *args], env=self.env, capture_output=True, text=True, timeout=timeout
        )
        if check and result.returncode != 0:
            raise RuntimeError(f"docker compose {' '.join(args)}: {result.stderr.strip()}")
        return result.stdout

    def services(self) -> list[str]:
        return self.run("config", "--services").split()

    def ps(self) -> list[dict]:
        out = self.run("ps", "-a", "--format", "json")
        rows = []
        for line in out.splitlines():
            line = line.strip()
            if line.startswith("["):
                rows.extend(json.loads(line))
            elif line:
                rows.append(json.loads(line))
        return rows

    def api(self, path: str) -> dict:
        conn = _UnixHTTP(self.socket_path)
        try:
            conn.request("GET", path)
            return json.loads(conn.getresponse().read())
        finally:
            conn.close()

    def cpu_ns(self, ids: dict[str, str]) -> dict[str, int]:
        """Each container's total CPU time so far (cgroup usage), nanoseconds."""
        out = {}
        for service, cid in ids.items():
            stats = self.api(f"/containers/{cid}/stats?stream=false&one-shot=true")
            out[service] = int(stats["cpu_stats"]["cpu_usage"]["total_usage"])
        return out


def engine_cpu_s() -> float:
    """CPU seconds of dockerd and containerd (with the children they reaped) and of the
    containerd shims themselves. Not the shims' reaped children: those are the probes
    `docker exec` ran, already in their container's figure, and `runc`, which cannot be
    told apart from them."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        comm = text[text.index("(") + 1 : text.rindex(")")]
        if comm in ENGINE_PROCESSES or comm.startswith("containerd-shim"):
            fields = text.rsplit(")", 1)[1].split()
            own = comm.startswith("containerd-shim")
            total += sum(int(f) for f in fields[11 : 13 if own else 15])  # utime stime [cu cs]
    return total / tick


def wait_healthy(compose: Compose, wanted: list[str], t0: float, timeout: float) -> dict:
    """Poll until every wanted service is healthy; each one's seconds since t0."""
    healthy: dict[str, float] = {}
    unhealthy_seen: set[str] = set()
    last: dict[str, str] = {}
    while time.monotonic() - t0 < timeout:
        for row in compose.ps():
            name, health, state = row.get("Service"), row.get("Health", ""), row.get("State")
            last[name] = f"{state}/{health or '-'}"
            if health == "unhealthy":
                unhealthy_seen.add(name)
            if (
                name in wanted
                and name not in healthy
                and state == "running"
                and health
                in (
                    "healthy",
                    "",
                )
            ):
                healthy[name] = time.monotonic() - t0
        if all(n in healthy for n in wanted):
            return {"healthy": healthy, "unhealthy_seen": sorted(unhealthy_seen), "last": last}
        time.sleep(0.25)
    return {
        "healthy": healthy,
        "unhealthy_seen": sorted(unhealthy_seen),
        "last": last,
        "timeout": True,
    }


def container_ids(compose: Compose) -> dict[str, str]:
    return {row["Service"]: row["ID"] for row in compose.ps() if row.get("State") == "running"}


def measure(compose: Compose, seconds: float) -> dict:
    """CPU of every container and of the engine, and watchdog trips, over `seconds`."""
    ids = container_ids(compose)
    since = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    cpu0, engine0, t0 = compose.cpu_ns(ids), engine_cpu_s(), time.monotonic()
    time.sleep(seconds)
    cpu1, engine1, t1 = compose.cpu_ns(ids), engine_cpu_s(), time.monotonic()
    wall = t1 - t0
    per = {s: 100.0 * (cpu1[s] - cpu0[s]) / 1e9 / wall for s in ids if s in cpu1}
    logs = compose.run("logs", "--no-color", "--since", since, check=False)
    trips = [line for line in logs.splitlines() if TRIP.search(line)]
    return {
        "seconds": round(wall, 1),
        "loadavg_1m_at_end": round(os.getloadavg()[0], 2),  # other work on the machine
        "containers_pct": round(sum(per.values()), 2),
        "engine_pct": round(100.0 * (engine1 - engine0) / wall, 2),
        "per_container_pct": {s: round(v, 2) for s, v in sorted(per.items())},
        "watchdog_trips": len(trips),
        "trip_lines": trips[:10],
    }


def user_password(compose: Compose) -> str | None:
    """The `user` login's password, from the store the router made in its volume (none
    on an open bus, ALEX_INSECURE=1)."""
    if compose.env.get("ALEX_INSECURE"):
        return None
    store = compose.run("exec", "-T", "router", "cat", ".alex/secrets/logins.json")
    return str(json.loads(store)["logins"]["user"]["password"])


def pause_world(connect: str, password: str | None = None) -> str:
    """Pause the world over the bus, so that no episode runs; its status reply."""
    from alex_platform.settings import BusSettings
    from alex_platform.zenoh_bus import ZenohBus

    settings = BusSettings(
        zenoh_connect=connect, zenoh_user="user" if password else None, zenoh_password=password
    )
    with ZenohBus(settings) as bus:
        request = json.dumps({"command": "pause"}).encode()
        replies = bus.get(f"{settings.prefix}/world/control", request, timeout=5.0)
    return replies[0].payload.decode()[:200] if replies else "no reply"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--compose-file", type=Path, default=ROOT / "compose.yaml")
    parser.add_argument("--project", default=f"alex-bench-{os.getpid()}")
    parser.add_argument("--seconds", type=float, default=60.0, help="each CPU window")
    parser.add_argument("--timeout", type=float, default=300.0, help="for every service healthy")
    parser.add_argument("--no-idle", action="store_true", help="skip the paused-world window")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)

    env = docker_env()
    port = free_port()
    env.update(
        ALEX_ROUTER_HOST="127.0.0.1",
        ALEX_ROUTER_PORT=str(port),
        ALEX_ZENOH_CONNECT=f"tcp/127.0.0.1:{port}",
        ALEX_DASHBOARD_PORT=str(free_port()),
    )
    compose = Compose(args.compose_file, args.project, env)
    wanted = compose.services()
    figures: dict = {"project": args.project, "services": wanted}
    compose.run("down", "-v", "--remove-orphans", check=False)
    try:
        t0 = time.monotonic()
        compose.run("up", "-d")
        figures["up_returned_s"] = round(time.monotonic() - t0, 1)
        figures["loadavg_1m_at_up"] = round(os.getloadavg()[0], 2)
        ready = wait_healthy(compose, wanted, t0, args.timeout)
        figures["all_healthy_s"] = (
            None if ready.get("timeout") else round(max(ready["healthy"].values()), 1)
        )
        figures["healthy_s"] = {s: round(v, 1) for s, v in sorted(ready["healthy"].items())}
        figures["unhealthy_seen"] = ready["unhealthy_seen"]
        if ready.get("timeout"):
            figures["last_state"] = ready["last"]
        print(f"up -d to every service healthy: {figures['all_healthy_s']} s", flush=True)
        figures["running"] = measure(compose, args.seconds)
        print(f"running: {json.dumps(figures['running'])}", flush=True)
        if not args.no_idle:
            figures["pause_reply"] = pause_world(env["ALEX_ZENOH_CONNECT"], user_password(compose))
            time.sleep(2.0)
            figures["idle"] = measure(compose, args.seconds)
            print(f"idle: {json.dumps(figures['idle'])}", flush=True)
        figures["health_failing_streaks"] = {
            s: compose.api(f"/containers/{cid}/json")["State"]
            .get("Health", {})
            .get("FailingStreak")
            for s, cid in container_ids(compose).items()
        }
    finally:
        compose.run("down", "-v", "--remove-orphans", "--timeout", "10", check=False)
    report(figures)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if figures.get("all_healthy_s") is not None else 1


def report(f: dict) -> None:
    rows = [("docker compose up -d returned", f"{f.get('up_returned_s')} s")]
    rows.append(("every service healthy", f"{f.get('all_healthy_s')} s (target <= 20 s)"))
    rows.append(("services ever unhealthy", ", ".join(f.get("unhealthy_seen", [])) or "none"))
    rows.append(("load average (1 min) at up", str(f.get("loadavg_1m_at_up"))))
    for phase in ("running", "idle"):
        m = f.get(phase)
        if not m:
            continue
        rows.append((f"{phase}: CPU of all containers", f"{m['containers_pct']} % of one core"))
        rows.append((f"{phase}: CPU of the engine", f"{m['engine_pct']} % of one core"))
        rows.append((f"{phase}: watchdog trips in {m['seconds']} s", str(m["watchdog_trips"])))
        rows.append((f"{phase}: load average (1 min) at its end", str(m["loadavg_1m_at_end"])))
    width = max(len(r[0]) for r in rows)
    print()
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    for phase in ("running", "idle"):
        if f.get(phase):
            per = ", ".join(f"{s} {v}" for s, v in f[phase]["per_container_pct"].items())
            print(f"{phase} per container (%): {per}")


if __name__ == "__main__":
    sys.exit(main())
