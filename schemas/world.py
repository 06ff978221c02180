"""Messages of the world service: ticks, raw readings, physics commands, ground truth.

Ground truth (`WorldTruth`, `WorldLayout`) is privileged: for the tutor and for
evaluation only. No learner reads them; a learner hears `WorldTick` only, for its clock.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.base import ActionValue, Finite, Identifier, Seed, Tick, WireModel

FUTURE_TICKS = 5
"""A command (at the world) or a sample or tutor message (at a learner) may name a tick
at most this many ahead of the world's newest tick; one further ahead is from the
future (forged or broken) and rejected: kept, it would stand over every real message
until the next reset. In step, ticks are never ahead: the margin covers a message that
overtakes the world's own `world/tick`."""


class WorldTick(WireModel):
    """`alex/world/tick`: the world has stepped to `tick` (lock-step barrier start)."""

    schema_name = "alex.world_tick"
    tick: Tick
    sim_time: Finite
    episode: Tick
    clock: Literal["realtime", "lockstep"]


class RoverReadings(WireModel):
    """`alex/world/raw/rover`: the rover's raw sensor readings at a tick."""

    schema_name = "alex.rover_readings"
    tick: Tick
    sim_time: Finite
    distance: Finite = Field(ge=0.0, le=2.0)
    wheel_left: Finite = Field(ge=-150.0, le=150.0)
    wheel_right: Finite = Field(ge=-150.0, le=150.0)


class PhysicsCommand(WireModel):
    """`alex/world/command/<effector>`: a clamped command for the world to apply."""

    schema_name = "alex.physics_command"
    value: ActionValue
    tick: Tick | None = None
    origin: Literal["tutor", "alex", "none", "watchdog"] = "none"


MAX_ARENA_M = 20.0
"""Every coordinate of a layout is within +/-20 m (the arena is 6 m by 4 m): the tutor
builds its planning grid over the layout's bounds, and a forged layout of unbounded
size used to make it allocate without end."""
MAX_OBSTACLES = 64
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_ARENA_M, le=MAX_ARENA_M)]
HalfSize = Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=MAX_ARENA_M)]


class Obstacle(WireModel):
    schema_name = "alex.obstacle"
    x: Coordinate
    y: Coordinate
    half_x: HalfSize
    half_y: HalfSize


class Pose(WireModel):
    schema_name = "alex.pose"
    x: Finite
    y: Finite
    yaw: Finite


class WorldLayout(WireModel):
    """`alex/world/layout`: the arena drawn from a seed (for the tutor and plots)."""

    schema_name = "alex.world_layout"
    seed: int
    episode: Tick = 0  # the world's episode counter (a seed may be run again)
    x_min: Coordinate
    x_max: Coordinate
    y_min: Coordinate
    y_max: Coordinate
    wall_x: Coordinate
    door_y: Coordinate
    door_width: HalfSize
    obstacles: tuple[Obstacle, ...] = Field(max_length=MAX_OBSTACLES)
    # WorldConfig.obstacles (the names of layout.OBSTACLE_COLOURS); grey for a layout from
    # a world older than the field, whose obstacles were grey
    obstacle_colour: Literal["grey", "yellow"] = "grey"
    start: Pose
    goal_x: Coordinate
    goal_y: Coordinate

    @model_validator(mode="after")
    def _ordered(self) -> WorldLayout:
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError("the bounds must have x_min < x_max and y_min < y_max")
        return self


class WorldTruth(WireModel):
    """`alex/world/truth`: privileged ground truth at a tick."""

    schema_name = "alex.world_truth"
    tick: Tick
    sim_time: Finite
    episode: Tick
    seed: int
    x: Finite
    y: Finite
    yaw: Finite
    door_opening: Finite  # m the sliding panel has run open: 0 shut
    area: Literal["A", "B", "door"]
    collisions: Tick
    in_collision: bool
    complete: bool
    door_motor: bool
    door_reached: bool = False
    nudging: bool = False  # the wheels were driven by a nudge this tick, not by their commands


class WorldControl(WireModel):
    """Query payload on `alex/world/control`: reset to a seed, pause or resume."""

    schema_name = "alex.world_control"
    command: Literal["reset", "pause", "resume", "status"]
    seed: Seed | None = None  # 0 to 2^31 - 1 (MAX_SEED): numpy refuses a negative one
    max_ticks: Tick | None = None
    # reset only: also end the episode at the door, or when the rover moved less than
    # end_stuck_m between the first and the last of its last end_stuck_ticks truths (the
    # world pauses itself on that tick; autostart's next episodes keep the rule)
    end_at_door: bool = False
    end_stuck_ticks: Tick | None = Field(default=None, ge=2)
    end_stuck_m: Finite = Field(default=0.03, ge=0.0)
    # reset only: start the rover here instead of at the seed's start pose (the seed's
    # obstacles stay; a tutor practising one part of the task, as the door practice does)
    start: Pose | None = None
    # reset only: the chance per control tick that a nudge drives the wheels for 4 to 12
    # ticks instead of their commands (services/world/nudge.py; the runner's demonstrations,
    # and its corrected runs when asked)
    nudges: Finite = Field(default=0.0, ge=0.0, lt=1.0)


class WorldStatus(WireModel):
    """Reply of `alex/world/control`."""

    schema_name = "alex.world_status"
    episode: Tick
    seed: int
    tick: Tick
    episode_tick: Tick
    paused: bool
    ended: bool
    clock: Literal["realtime", "lockstep"]
    effectors: tuple[str, ...]
    sensors: tuple[str, ...]


class WorldStats(WireModel):
    """Reply of `alex/world/stats`: the world's counters. `rejected` counts every
    payload, request and command it refused (malformed, out of bounds, from the future,
    a control request that failed in its loop), which its log shows only in part;
    `callback_errors` the bus callbacks that raised (a bug: caught, counted, logged);
    `silences` how often a live effector fell silent for longer than the world waits,
    and `silent` those it holds at their safe default for that now."""

    schema_name = "alex.world_stats"
    rejected: Tick = 0
    callback_errors: Tick = 0
    silences: Tick = 0
    silent: tuple[Identifier, ...] = ()
