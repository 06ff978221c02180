"""A running system driven from outside: the launcher plus one client on the bus.

Used by the experiment runner and the benchmarks: start services from compose.yaml
(and hot-plug more later), reset the world to a seed, and run one lock-step episode
while recording what happened.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from alex_platform.bus import Bus
from alex_platform.messaging import Rejections, query_typed, subscribe_typed
from alex_platform.settings import BusSettings
from alex_platform.zenoh_bus import ZenohBus
from schemas.actions import Action
from schemas.base import WireModel
from schemas.keyspace import key
from schemas.run import TutorControl, TutorMode, TutorStatus
from schemas.world import Pose, WorldControl, WorldStatus, WorldTruth
from services.launcher.compose import PACKAGE_ROOT, compose_file
from services.launcher.processes import Launcher
from services.world.ending import EndRule

ROOT = PACKAGE_ROOT
QUIET_S = 1.0  # s without a new truth before asking the world whether the episode ended
logger = logging.getLogger(__name__)


@dataclass
class Episode:
    seed: int
    truths: list[WorldTruth] = field(default_factory=list)
    tutor: list[TutorStatus] = field(default_factory=list)
    actions: dict[str, list[Action]] = field(default_factory=dict)
    wall_s: float = 0.0
    after_tick: int = -1  # the last bus tick before this episode: older actions are not its

    @property
    def final(self) -> WorldTruth:
        return self.truths[-1]


class System:
    """Owns a launcher (its processes) and a client session on the same router."""

    def __init__(
        self,
        run_dir: Path,
        port: int,
        log_path: Path,
        prefix: str = "alex",
        env: dict[str, str] | None = None,
        compose: Path | None = None,
    ):
        self.prefix = prefix
        self.env = {
            **os.environ,
            "ALEX_ROUTER_PORT": str(port),
            "ALEX_ZENOH_CONNECT": f"tcp/127.0.0.1:{port}",
            "ALEX_PREFIX": prefix,
            "ALEX_WORLD_CLOCK": "lockstep",
            "ALEX_WORLD_AUTOSTART": "false",
            "ALEX_RUN_DIR": str(run_dir),
            "NO_COLOR": "1",
            **(env or {}),
        }
        # its private router takes the login its sessions give (ALEX_ZENOH_USER and
        # ALEX_ZENOH_PASSWORD from the shell), or any session when they give none: the
        # experiment's system is not locked (docs/security.md)
        user, password = self.env.get("ALEX_ZENOH_USER"), self.env.get("ALEX_ZENOH_PASSWORD")
        login = f"{user}:{password}" if user and password else ""
        if any(c == "," or c.isspace() for c in login):
            raise ValueError(
                "ALEX_ZENOH_USER / ALEX_ZENOH_PASSWORD: the experiment's own "
                "router takes logins with no comma or space in them"
            )
        self.env["ALEX_ROUTER_CREDENTIALS"] = login
        if not login:  # a private system on a free loopback port, open as before
            self.env.setdefault("ALEX_INSECURE", "1")
        self.log = open(log_path, "a", buffering=1)  # noqa: SIM115 - closed in close()
        self.launcher = Launcher(
            compose or compose_file(self.env), env=self.env, out=self.log, colour=False
        )
        self.control_hz = int(self.env.get("ALEX_WORLD_CONTROL_HZ", "20"))
        self.bus: ZenohBus | None = None
        self.rejections = Rejections(logger)
        self._episode: Episode | None = None
        self._last_tick = -1  # the latest bus tick of any truth seen
        self._cond = threading.Condition()

    def _key(self, pattern: str, **parts: str) -> str:
        return key(pattern, self.prefix, **parts)

    def up(self, services: list[str]) -> list[str]:
        started = self.launcher.up(services)
        if self.bus is None:
            self.attach(ZenohBus(self.bus_settings()))
        return started

    def bus_settings(self) -> BusSettings:
        """The runner's own session: on its private router, with its services' login."""
        return BusSettings(
            zenoh_connect=self.env["ALEX_ZENOH_CONNECT"],
            prefix=self.prefix,
            zenoh_user=self.env.get("ALEX_ZENOH_USER") or None,
            zenoh_password=self.env.get("ALEX_ZENOH_PASSWORD") or None,
            insecure=self._open_bus(),
        )

    def _open_bus(self) -> bool:
        """Its private router is open without a login of the shell, or when told to be."""
        told = self.env.get("ALEX_INSECURE", "").strip().lower() in ("1", "true", "yes", "on")
        return told or not self.env["ALEX_ROUTER_CREDENTIALS"]

    def attach(self, bus: Bus) -> None:
        """Ask on `bus` and follow the world's truths, the tutor's status and the actions."""
        self.bus = bus
        for pattern, callback in (
            ("world/truth", self._on_truth),
            ("run/tutor/status", self._on_tutor),
            ("action/*", self._on_action),
        ):
            subscribe_typed(bus, self._key(pattern), callback, self.rejections, prefix=self.prefix)

    def pids(self) -> dict[str, int]:
        return self.launcher.running()

    def wait_alive(self, tokens: list[str], timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        wanted = {self._key(t) for t in tokens}
        while True:
            alive = set(self.bus.alive(self._key("**")))
            if wanted <= alive:
                return
            if time.monotonic() > deadline:
                raise TimeoutError(f"not alive after {timeout} s: {sorted(wanted - alive)}")
            time.sleep(0.1)

    def world(self, **request) -> WorldStatus:
        return self.query("world/control", WorldControl(**request))

    def tutor(self, mode: TutorMode, **options) -> TutorStatus:
        return self.query("run/tutor", TutorControl(mode=mode, **options))

    def query(self, pattern: str, request: WireModel | None = None, timeout: float = 10.0):
        """Ask a queryable below the prefix and decode its first reply."""
        replies = query_typed(self.bus, self._key(pattern), request, timeout, self.prefix)
        if not replies:
            raise TimeoutError(f"no reply on {pattern}")
        return replies[0]

    def wait_world_knows(
        self, effectors: set[str], sensors: set[str], timeout: float = 30.0
    ) -> WorldStatus:
        deadline = time.monotonic() + timeout
        while True:
            status = self.world(command="status")
            if effectors <= set(status.effectors) and sensors <= set(status.sensors):
                return status
            if time.monotonic() > deadline:
                raise TimeoutError(f"world knows only {status}")
            time.sleep(0.1)

    def _on_truth(self, _key: str, truth: WireModel) -> None:
        with self._cond:
            self._last_tick = max(self._last_tick, truth.tick)
            if self._episode is not None and truth.seed == self._episode.seed:
                self._episode.truths.append(truth)
                self._cond.notify_all()

    def _on_action(self, action_key: str, action: WireModel) -> None:
        with self._cond:
            # the learners act on an episode's final tick after the runner has moved on:
            # those late actions belong to the episode before
            if self._episode is not None and action.tick > self._episode.after_tick:
                effector = action_key.rsplit("/", 1)[1]
                self._episode.actions.setdefault(effector, []).append(action)

    def _on_tutor(self, _key: str, status: WireModel) -> None:
        with self._cond:
            if self._episode is not None:
                self._episode.tutor.append(status)
                self._cond.notify_all()

    def run_episode(
        self,
        seed: int,
        max_ticks: int,
        stop_when: Callable[[Episode], bool] | None = None,
        end: EndRule | None = None,
        timeout_s: float = 600.0,
        start: tuple[float, float, float] | None = None,
        nudges: float = 0.0,
    ) -> Episode:
        """Reset to `seed` and run until the world ends the episode (complete, at
        `max_ticks`, or when `end` holds: the world pauses itself on that tick) or
        `stop_when(episode)` says so (then the world is paused, a tick or two later).
        `start` (x, y, yaw): the rover starts there instead of at the seed's start pose;
        `nudges`: the world nudges the wheels at that chance per tick (world/nudge.py)."""
        episode = Episode(seed)
        with self._cond:
            episode.after_tick = self._last_tick
            self._episode = episode
        began = time.monotonic()
        end = end or EndRule()
        self.world(
            command="reset",
            seed=seed,
            max_ticks=max_ticks,
            end_at_door=end.at_door,
            end_stuck_ticks=end.stuck_ticks,
            end_stuck_m=end.stuck_m,
            start=None if start is None else Pose(x=start[0], y=start[1], yaw=start[2]),
            nudges=nudges,
        )

        def over() -> bool:
            if not episode.truths:
                return False
            last = episode.truths[-1]
            ended = last.complete or last.sim_time * self.control_hz >= max_ticks - 0.5
            ended = ended or end.reason(episode.truths) is not None
            return ended or (stop_when is not None and stop_when(episode))

        finished, seen = False, -1
        while not finished and time.monotonic() - began < timeout_s:
            with self._cond:
                finished = self._cond.wait_for(over, QUIET_S)
                count = len(episode.truths)
            if not finished and count == seen and self.world(command="status").ended:
                # the world ended the episode, but its last truths never reached us (a
                # dropped sample): it will send no more, so end on what we have
                logger.warning(
                    "seed %d: the world ended the episode, but only %d of its "
                    "truths arrived; ending on the last of them",
                    seed,
                    count,
                )
                finished = True
            seen = count
        with self._cond:
            if finished and episode.tutor and episode.truths:
                # the tutor's status of the final tick comes by another route than its
                # truth: wait for it (what the tutor taught there counts), but not forever
                self._cond.wait_for(
                    lambda: episode.tutor[-1].tick >= episode.truths[-1].tick, QUIET_S
                )
            self._episode = None
        self.world(command="pause")
        episode.wall_s = time.monotonic() - began
        if not finished:
            raise TimeoutError(f"episode {seed} did not end in {timeout_s} s")
        if not episode.truths:
            raise RuntimeError(f"episode {seed} ended without one truth reaching the runner")
        return episode

    def close(self) -> None:
        try:
            if self.bus is not None:
                self.bus.close()
        finally:
            self.launcher.stop(list(self.launcher.services))
            self.log.close()
