"""The World: a Gymnasium-shaped PyBullet simulation of the paper's use case.

`World(cfg)` owns one DIRECT `BulletClient`, so several worlds can live in one
process. `reset(seed)` rebuilds the arena from `generate_layout(seed)`;
`step(commands)` applies one control tick (`physics_hz // control_hz`
substeps) and returns a `WorldState` with sensor readings (what devices may
publish) and ground truth (for the tutor and evaluation only). Commands are
keyed "left-wheel", "right-wheel" (-100..100) and "door" (0 closed..1 open);
a missing key keeps the last command; values are clamped. Same seed and same
commands give a bit-identical trajectory.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils import bullet_client

from services.world.arena import ArenaBodies, build_arena, generate_layout
from services.world.camera import CameraModel
from services.world.layout import (
    DEFAULT_OBSTACLES,
    DOOR_CLOSED_TOL,
    DOOR_OPEN,
    OBSTACLE_COLOURS,
    Layout,
    check_obstacles,
)
from services.world.nudge import Nudger
from services.world.pybullet_stdout import stdout_to_stderr
from services.world.rover import Rover, check_beam

DOOR_REACHED_DIST = 0.6  # m: the rover centre came this close to the door centre
DOOR_LOCK_FORCE = 5000.0  # no motor device: the door is held shut this hard
DOOR_MOTOR_FORCE = 20.0  # N: the panel weighs 2 kg; a rover in its way stops it
DOOR_MOTOR_SPEED = 0.6  # m/s: open in about a second


@dataclass(frozen=True)
class WorldConfig:
    control_hz: int = 20
    physics_hz: int = 240
    camera_width: int = 160
    camera_height: int = 120
    door_motor: bool = False  # initial presence of the door motor device
    beam_deg: float = 0.0  # the distance sensor's half-angle: 0 is one thin ray ...
    beam_rays: int = 1  # ... else the nearest hit of this many rays (odd) over +-beam_deg
    obstacles: str = DEFAULT_OBSTACLES  # their colour, a name of layout.OBSTACLE_COLOURS

    def __post_init__(self) -> None:
        check_beam(self.beam_deg, self.beam_rays)
        check_obstacles(self.obstacles)


@dataclass(frozen=True)
class Readings:
    distance: float  # forward ray or beam, metres from the rover's front, 0..2 (2 = nothing)
    wheel_left: float  # measured wheel speed, command scale -100..100
    wheel_right: float


@dataclass(frozen=True)
class Truth:
    x: float
    y: float
    yaw: float
    door_opening: float  # m the panel has slid, 0 shut, DOOR_OPEN open
    area: str  # "A" | "B" | "door"
    collisions: int  # collision onsets this episode (walls, obstacles, door, marker)
    in_collision: bool
    complete: bool  # rover in B and door closed
    door_motor: bool
    door_reached: bool  # latched: the rover came within DOOR_REACHED_DIST of the door
    nudging: bool = False  # this tick's wheels were driven by a nudge (services/world/nudge.py)


@dataclass(frozen=True)
class WorldState:
    tick: int
    sim_time: float
    readings: Readings
    truth: Truth


COMMAND_RANGES = {"left-wheel": (-100.0, 100.0), "right-wheel": (-100.0, 100.0), "door": (0.0, 1.0)}


class _Client(bullet_client.BulletClient):
    """A `BulletClient` that binds each pybullet function to its client once: the base
    class builds a new partial on every attribute access, several dozen times a tick."""

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        if name != "disconnect":  # the base class marks the client gone when it is asked
            self.__dict__[name] = attribute
        return attribute


class World:
    def __init__(self, cfg: WorldConfig | None = None) -> None:
        self.cfg = cfg or WorldConfig()
        if self.cfg.physics_hz % self.cfg.control_hz:
            raise ValueError("physics_hz must be a multiple of control_hz")
        self.substeps = self.cfg.physics_hz // self.cfg.control_hz
        self.dt = 1.0 / self.cfg.physics_hz
        with stdout_to_stderr():
            self.p = _Client(connection_mode=pybullet.DIRECT)
        self.camera = CameraModel(self.cfg.camera_width, self.cfg.camera_height)
        self.door_motor = self.cfg.door_motor
        self._layout: Layout | None = None
        self.bodies: ArenaBodies | None = None
        self.rover: Rover | None = None
        self.nudger = Nudger(0.0, 0)

    # --- episode -----------------------------------------------------------------
    def reset(
        self, seed: int, start: tuple[float, float, float] | None = None, nudges: float = 0.0
    ) -> WorldState:
        """New layout from `seed`; rover at its start pose (or at `start`, x, y, yaw, which
        the layout then records), door closed, commands zero; `nudges`, the chance per
        control tick that a nudge takes the wheels for a moment (services/world/nudge.py)."""
        nudger = Nudger(nudges, seed)
        p = self.p
        p.resetSimulation()
        p.setGravity(0, 0, -9.81)
        p.setTimeStep(self.dt)
        p.setPhysicsEngineParameter(numSolverIterations=50, deterministicOverlappingPairs=1)
        self._layout = generate_layout(seed)
        if start is not None:
            self._layout = dataclasses.replace(self._layout, start=tuple(map(float, start)))
        self.bodies = build_arena(p, self._layout, OBSTACLE_COLOURS[self.cfg.obstacles])
        self.rover = Rover(
            p, *self._layout.start, beam=(math.radians(self.cfg.beam_deg), self.cfg.beam_rays)
        )
        self._solid = self.bodies.solid
        self.commands = {"left-wheel": 0.0, "right-wheel": 0.0, "door": 0.0}
        self.tick, self.collisions, self.in_collision, self.door_reached = 0, 0, False, False
        self.nudger = nudger
        self._apply_door()
        for _ in range(24):  # settle onto the floor
            p.stepSimulation()
        self.rover.place(*self._layout.start)
        return self.state()

    @property
    def layout(self) -> Layout:
        if self._layout is None:
            raise RuntimeError("call reset(seed) first")
        return self._layout

    def step(self, commands: dict[str, float] | None = None) -> WorldState:
        """One control tick: clamp and latch commands, run the substeps, return the state."""
        for key, value in (commands or {}).items():
            if key in COMMAND_RANGES and value is not None:
                lo, hi = COMMAND_RANGES[key]
                v = float(value)
                self.commands[key] = lo if math.isnan(v) else min(hi, max(lo, v))
        self._apply_door()
        touching = False
        left, right = self.nudger.wheels(self.commands["left-wheel"], self.commands["right-wheel"])
        for _ in range(self.substeps):
            self.rover.drive(left, right, self.dt)
            self.p.stepSimulation()
            touching = touching or self._touching()
        if touching and not self.in_collision:
            self.collisions += 1
        self.in_collision = touching
        self.tick += 1
        return self.state()

    def state(self) -> WorldState:
        rover, lay = self.rover, self.layout
        x, y, _, yaw = rover.pose()
        door_opening = self.door_opening()
        if math.hypot(x - lay.wall_x, y - lay.door_y) < DOOR_REACHED_DIST:
            self.door_reached = True
        area = lay.area(x)
        wl, wr = rover.wheel_speeds()
        truth = Truth(
            x=x,
            y=y,
            yaw=yaw,
            door_opening=door_opening,
            area=area,
            collisions=self.collisions,
            in_collision=self.in_collision,
            complete=area == "B" and door_opening < DOOR_CLOSED_TOL,
            door_motor=self.door_motor,
            door_reached=self.door_reached,
            nudging=self.nudger.nudging,
        )
        return WorldState(
            tick=self.tick,
            sim_time=self.tick / self.cfg.control_hz,
            readings=Readings(distance=rover.distance(), wheel_left=wl, wheel_right=wr),
            truth=truth,
        )

    # --- door --------------------------------------------------------------------
    def set_door_motor(self, present: bool) -> None:
        """Plug or unplug the door motor device: without it the door is held shut."""
        self.door_motor = bool(present)
        if self.bodies is not None:
            self._apply_door()

    def door_opening(self) -> float:
        """How far (m) the panel has slid open: 0 shut, DOOR_OPEN fully open."""
        return float(self.p.getJointState(self.bodies.door, 0)[0])

    def _apply_door(self) -> None:
        if self.door_motor:
            self.p.setJointMotorControl2(
                self.bodies.door,
                0,
                self.p.POSITION_CONTROL,
                targetPosition=self.commands["door"] * DOOR_OPEN,
                force=DOOR_MOTOR_FORCE,
                maxVelocity=DOOR_MOTOR_SPEED,
            )
        else:
            self.p.setJointMotorControl2(
                self.bodies.door,
                0,
                self.p.POSITION_CONTROL,
                targetPosition=0.0,
                force=DOOR_LOCK_FORCE,
                positionGain=1.0,
                maxVelocity=DOOR_MOTOR_SPEED,
            )

    def set_door_opening(self, opening: float) -> None:
        """Test utility: put the door `opening` m open at rest, ignoring the motor."""
        self.p.resetJointState(self.bodies.door, 0, float(opening), 0.0)

    # --- utilities ---------------------------------------------------------------
    def place_rover(self, x: float, y: float, yaw: float) -> WorldState:
        """Test utility: teleport the rover to rest at (x, y, yaw); commands are kept."""
        self.rover.place(x, y, yaw)
        return self.state()

    def render_camera(self) -> np.ndarray:
        """HxWx3 uint8 RGB from the rover camera (TinyRenderer), background black."""
        pos, orn = self.rover.frame()
        return self.camera.render(self.p, pos, orn)

    def camera_matrices(self) -> tuple[list[float], list[float]]:
        """(view, projection) of the current rover camera, for projecting points."""
        pos, orn = self.rover.frame()
        return self.camera.matrices(self.p, pos, orn)

    def _touching(self) -> bool:
        for c in self.p.getContactPoints(bodyA=self.rover.body):
            if c[2] in self._solid:
                return True
        return False

    def close(self) -> None:
        if self.p is not None:
            self.p.disconnect()
            self.p = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
