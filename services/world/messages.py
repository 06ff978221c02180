"""Conversions between the World's dataclasses and the wire models of `schemas.world`."""

from __future__ import annotations

from schemas.world import Obstacle, Pose, RoverReadings, WorldLayout, WorldTruth
from services.world.core import WorldState
from services.world.layout import DEFAULT_OBSTACLES, Layout


def layout_message(
    layout: Layout, episode: int = 0, obstacle_colour: str = DEFAULT_OBSTACLES
) -> WorldLayout:
    x0, y0, x1, y1 = layout.bounds
    return WorldLayout(
        seed=layout.seed,
        episode=episode,
        x_min=x0,
        x_max=x1,
        y_min=y0,
        y_max=y1,
        wall_x=layout.wall_x,
        door_y=layout.door_y,
        door_width=layout.door_width,
        obstacles=tuple(
            Obstacle(x=x, y=y, half_x=hx, half_y=hy) for x, y, hx, hy in layout.obstacles
        ),
        obstacle_colour=obstacle_colour,
        start=Pose(x=layout.start[0], y=layout.start[1], yaw=layout.start[2]),
        goal_x=layout.goal[0],
        goal_y=layout.goal[1],
    )


def layout_from_message(message: WorldLayout) -> Layout:
    return Layout(
        seed=message.seed,
        obstacles=tuple((o.x, o.y, o.half_x, o.half_y) for o in message.obstacles),
        start=(message.start.x, message.start.y, message.start.yaw),
        bounds=(message.x_min, message.y_min, message.x_max, message.y_max),
        wall_x=message.wall_x,
        door_y=message.door_y,
        door_width=message.door_width,
        goal=(message.goal_x, message.goal_y),
    )


def readings_message(state: WorldState, tick: int) -> RoverReadings:
    r = state.readings
    return RoverReadings(
        tick=tick,
        sim_time=state.sim_time,
        distance=min(max(r.distance, 0.0), 2.0),
        wheel_left=min(max(r.wheel_left, -150.0), 150.0),
        wheel_right=min(max(r.wheel_right, -150.0), 150.0),
    )


def truth_message(state: WorldState, tick: int, episode: int, seed: int) -> WorldTruth:
    t = state.truth
    return WorldTruth(
        tick=tick,
        sim_time=state.sim_time,
        episode=episode,
        seed=seed,
        x=t.x,
        y=t.y,
        yaw=t.yaw,
        door_opening=t.door_opening,
        area=t.area,
        collisions=t.collisions,
        in_collision=t.in_collision,
        complete=t.complete,
        door_motor=t.door_motor,
        door_reached=t.door_reached,
        nudging=t.nudging,
    )
