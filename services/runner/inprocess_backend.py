"""The engine's in-process back end: the bus run's services in one process, no bus.

One `World`, the `VirtualTutor` and `Coach` the tutor service runs, one `Alex` per
effector, and the device classes the device services run (devices.catalog): each tick
the sensors read the world's raw readings exactly as their services do
(`DistanceSensor.read`, `WheelEncoders.read` on `readings_message`, `Camera.read` on the
rendered frame, from stage 2), and each effector applies its learner's action through
`Effector.apply` (None: its safe default). Tick by tick it keeps the bus run's order:

- the observation of tick N is the sensors' reading of state N; the tutor's command of
  tick N is `planner.act(truth N)`, and the Coach decides from the learners' actions of
  tick N-1 whether it is given;
- a learner is declared each sensor's signals when the sensor joins, in the order the
  sensors join (one created later, the door's in stage 3, declares all at once);
- an episode ends on completion, at its length, or (corrected runs and trials) by the
  end rule; the world publishes the tick it ends on, so the tutor and the learners act
  on that final state (a takeover teaches it) and the world steps no further. A
  demonstration ends as soon as the tutor is finished, before the learners act.

Deterministic: the same config gives the same run. `observers` are called with every
tick's `TickRecord` (benchmarks/trace_trial.py, benchmarks/shadow_knn.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from alex_agent.learner import Alex
from devices.base import Effector, Sensor
from devices.camera import Camera, CameraSettings
from devices.catalog import load_all, self_timed
from schemas.frames import FrameHeader
from schemas.learner import LearnerStats
from schemas.world import WorldTruth
from services.learner.replies import ambiguities_reply, contexts_reply, relevance_reply
from services.runner.engine import Episode, Inspection
from services.runner.schedule import (
    EFFECTORS,
    SENSORS,
    WHEELS,
    PaperConfig,
    end_rule,
    has_door_motor,
)
from services.tutor.coach import Coach
from services.tutor.planner import VirtualTutor
from services.tutor.reference_run import run_reference
from services.world.core import World, WorldConfig, WorldState
from services.world.messages import readings_message, truth_message

SENSORS_BY_STAGE = (("distance",), ("encoders",), ("camera",), ())
EFFECTORS_BY_STAGE = (WHEELS, (), (), ("door",))


@dataclass(frozen=True)
class LearnerStep:
    """One learner's part of a tick: the action it returned, the tutor's action it was given
    (None when silent), its decision, and the ids of the agents the step created."""

    value: float | None
    tutor_action: float | None
    decision: object  # alex_agent.learner.Decision
    born: range


@dataclass(frozen=True)
class TickRecord:
    """What an observer sees each tick: the episode, the state the learners acted on, the
    tutor's command and whether it was taught, and each learner's step; `learners` are the
    back end's learners themselves (to read, not to change)."""

    stage: int
    mode: str
    seed: int
    tick: int
    truth: object  # services.world.core.Truth
    obs: dict
    command: object  # services.tutor.planner.TutorCommand
    taught: bool
    steps: dict
    applied: bool = True  # False on the tick an episode ends on: acted on, never stepped
    learners: dict = field(default_factory=dict)


Observer = Callable[[TickRecord], None]


class InProcessBackend:
    """The engine's back end in one process. `policy(effector, alex)` may wrap a learner
    in what acts instead of it (a baseline, benchmarks/knn_baseline.py): it still learns,
    and it is what `inspect` reports. `plugged` hot-plugs more self-timed catalogue sensors
    at the start of a stage (stage index -> device ids; the toy `sine`: a signal that says
    nothing of the task), read each tick at the run's own clock (ticks / control rate)."""

    def __init__(
        self,
        cfg: PaperConfig,
        observers: Sequence[Observer] = (),
        policy: Callable[[str, Alex], object] | None = None,
        world: World | None = None,
        plugged: Mapping[int, Sequence[str]] | None = None,
    ) -> None:
        if observers and policy is not None:
            raise ValueError("observers trace ALEX's decisions: not with a baseline policy")
        self.cfg = cfg
        deg, rays = cfg.beam
        self.world = world or World(
            WorldConfig(
                control_hz=cfg.control_hz, beam_deg=deg, beam_rays=rays, obstacles=cfg.obstacles
            )
        )
        registry = load_all()
        camera = Camera(CameraSettings(colours=",".join(cfg.camera_colours)))
        self._catalogue: dict[str, Sensor | Effector] = {
            "distance": registry.create("distance"),
            "encoders": registry.create("encoders"),
            "camera": camera,
            **{e: registry.create(e) for e in EFFECTORS},
        }
        self._plugged = {i: tuple(ids) for i, ids in (plugged or {}).items()}
        for ids in self._plugged.values():
            for name in ids:
                self._catalogue[name] = self_timed(name, registry)
        self.sensors: dict[str, Sensor] = {}
        self.effectors: dict[str, Effector] = {}
        self.alex: dict[str, Alex] = {}  # the learners, by effector
        self.acting: dict[str, object] = {}  # what acts for each: the learner, or a policy
        self.policy = policy
        self.coach = Coach()
        self.observers = list(observers)
        self._references: dict[int, dict] = {}
        self._reference_world: World | None = None
        self._tick = -1  # counted across episodes, as the world service does
        self._episode = -1

    # the stage's devices ------------------------------------------------------------

    def _declare(self, alex: Alex, sensor: Sensor) -> None:
        for spec in sensor.signals:
            alex.declare_signal(f"{sensor.id}/{spec.name}", spec.min, spec.max)

    def start_stage(self, index: int) -> None:
        for name in (*SENSORS_BY_STAGE[index], *self._plugged.get(index, ())):
            sensor = self._catalogue[name]
            self.sensors[name] = sensor
            for alex in self.alex.values():
                self._declare(alex, sensor)
        for name in EFFECTORS_BY_STAGE[index]:
            effector = self._catalogue[name]
            self.effectors[name] = effector
            alex = Alex((effector.action_min, effector.action_max), config=self.cfg.learner)
            for sensor in self.sensors.values():
                self._declare(alex, sensor)
            self.alex[name] = alex
            self.acting[name] = alex if self.policy is None else self.policy(name, alex)

    def learners(self) -> list[str]:
        return list(self.alex)

    def devices(self) -> list[str]:
        return sorted([*self.sensors, *self.effectors])

    def processes_kept(self) -> bool:
        return True  # one process, never restarted

    # one tick, one episode --------------------------------------------------------------

    def observe(self, state: WorldState, tick: int) -> dict[str, float]:
        """The sensors' signals of a state, by id, as their device services publish them."""
        obs: dict[str, float] = {}
        for name, sensor in self.sensors.items():
            if name == "camera":
                frame = self.world.render_camera()
                raw = (
                    FrameHeader(
                        tick=tick,
                        sim_time=state.sim_time,
                        height=frame.shape[0],
                        width=frame.shape[1],
                        channels=frame.shape[2],
                    ),
                    frame,
                )
            elif sensor.source is None:  # self-timed: at the run's clock
                raw = tick / self.cfg.control_hz
            else:
                raw = readings_message(state, tick)
            for signal, value in sensor.read(raw).items():
                obs[f"{name}/{signal}"] = value
        return obs

    def _truth(self, state: WorldState, seed: int) -> WorldTruth:
        return truth_message(state, self._tick, self._episode, seed)

    def run_episode(self, seed: int, mode: str, stage: int) -> Episode:
        cfg, world, coach = self.cfg, self.world, self.coach
        began = time.monotonic()
        motor = has_door_motor(stage)
        world.set_door_motor(motor)
        state = world.reset(seed, None, cfg.nudges_in(mode, stage))
        self._tick += 1
        self._episode += 1
        planner = VirtualTutor(world.layout, control_hz=cfg.control_hz)
        coach.mode = mode
        coach.new_episode()
        takeovers = coach.takeovers
        episode = Episode(seed, truths=[self._truth(state, seed)])
        max_ticks, end = cfg.max_ticks(mode), end_rule(cfg, motor)
        learned: dict[str, float | None] = {}
        ended = False  # past the end: acted on (as on the bus), not stepped
        while True:
            truth = state.truth
            command = planner.act(truth)
            teach = coach.decide(command, planner.finished, truth.in_collision, learned)
            if mode == "demonstrate" and planner.finished:
                episode.demo_finished = True
                break  # the runner stops a demonstration when the tutor is finished
            obs = self.observe(state, self._tick)
            wanted = {
                "left-wheel": command.left,
                "right-wheel": command.right,
                "door": command.door,
            }
            applied: dict[str, float] = {}
            steps: dict[str, LearnerStep] = {}
            for name, acting in self.acting.items():
                given = wanted[name] if teach else None
                alex = self.alex[name]
                first = alex.next_agent_id
                value = acting.step(obs, tutor_action=given)
                learned[name] = value
                decision = alex.last_decision  # None: a policy acts and the learner is idle
                if given is None and name in WHEELS and value is not None and not ended:
                    if decision is not None:
                        episode.valid_flags.append(decision.from_valid_agent)
                effector = self.effectors[name]
                applied[name] = effector.apply(effector.safe_default if value is None else value)
                if self.observers:
                    steps[name] = LearnerStep(
                        value, given, alex.last_decision, range(first, alex.next_agent_id)
                    )
            episode.demonstrated_ticks += teach
            if self.observers:
                record = TickRecord(
                    stage,
                    mode,
                    seed,
                    world.tick,
                    truth,
                    obs,
                    command,
                    bool(teach),
                    steps,
                    applied=not ended,
                    learners=self.alex,
                )
                for observer in self.observers:
                    observer(record)
            if ended:
                break
            state = world.step(applied)
            self._tick += 1
            episode.truths.append(self._truth(state, seed))
            last = episode.truths[-1]
            if (
                last.complete
                or world.tick >= max_ticks
                or (mode != "demonstrate" and end.reason(episode.truths) is not None)
            ):
                ended = True
        episode.takeovers = coach.takeovers - takeovers
        episode.wall_s = time.monotonic() - began
        return episode

    # what a designer sees -------------------------------------------------------------

    def inspect(self, effector: str) -> Inspection:
        """The learner's inspection replies, as its service answers them."""
        alex = self.alex[effector]
        c = alex.counters
        return Inspection(
            stats=LearnerStats(
                effector=effector,
                ticks=c.ticks,
                demonstrations=c.demonstrations,
                agreements=c.agreements,
                agents=alex.n_agents,
                created=c.agents_created,
                destroyed=c.agents_destroyed,
                rejected=0,
                signals=tuple(s.id for s in alex.signals),
            ),
            contexts=contexts_reply(effector, alex),
            ambiguities=ambiguities_reply(effector, alex),
            relevance=relevance_reply(effector, alex),
        )

    def tutor_alone(self, seed: int) -> dict:
        """The tutor alone on `seed` (its time and its A* detour), on a world of its own as
        the bus run's."""
        if seed not in self._references:
            if self._reference_world is None:
                self._reference_world = World(WorldConfig(control_hz=self.cfg.control_hz))
            self._references[seed] = run_reference(seed, world=self._reference_world)
        return self._references[seed]

    def close(self) -> None:
        self.world.close()
        if self._reference_world is not None:
            self._reference_world.close()


__all__ = ["SENSORS", "InProcessBackend", "TickRecord"]
