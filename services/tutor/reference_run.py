"""Run the virtual tutor in the world alone (no bus): the reference demonstration."""

from __future__ import annotations

import math

from services.tutor.planner import VirtualTutor
from services.world.core import World, WorldConfig

DETOUR_S = 2.0  # s of A* path following by the tutor alone: the seed needs a detour


def run_reference(
    seed: int,
    *,
    max_time_s: float = 60.0,
    door_motor: bool = True,
    control_hz: int = 20,
    trajectory: bool = False,
    world: World | None = None,
) -> dict:
    """Drive World + VirtualTutor from `seed` until the tutor is finished or time runs out.

    Returns {"seed", "complete", "sim_time", "collisions", "path_length",
    "door_reached", "ticks", "finished", "detour_s"} and, with `trajectory=True`,
    "trajectory" as a list of (x, y). `detour_s` is the simulated time the tutor spends
    following its A* path (phase "around") instead of heading straight for the door,
    because an obstacle blocks the straight line or it would meet the wall too far off
    the centre line: steering by the hidden map, which nothing the learners sense tells
    apart from searching for the door. Pass `world` to reuse one (its
    config must match `control_hz`).
    """
    own = world is None
    w = world or World(WorldConfig(control_hz=control_hz))
    try:
        w.set_door_motor(door_motor)
        state = w.reset(seed)
        tutor = VirtualTutor(w.layout, control_hz=w.cfg.control_hz)
        traj = [(state.truth.x, state.truth.y)]
        length = 0.0
        detour_ticks = 0
        while state.sim_time < max_time_s:
            cmd = tutor.act(state.truth)
            if tutor.finished:
                break
            detour_ticks += cmd.phase == "around"
            commands = {"left-wheel": cmd.left, "right-wheel": cmd.right}
            if cmd.door is not None:
                commands["door"] = cmd.door
            state = w.step(commands)
            length += math.dist(traj[-1], (state.truth.x, state.truth.y))
            traj.append((state.truth.x, state.truth.y))
        out = {
            "seed": seed,
            "complete": state.truth.complete,
            "sim_time": state.sim_time,
            "collisions": state.truth.collisions,
            "path_length": round(length, 4),
            "door_reached": state.truth.door_reached,
            "ticks": state.tick,
            "finished": tutor.finished,
            "detour_s": detour_ticks / w.cfg.control_hz,
        }
        if trajectory:
            out["trajectory"] = traj
        return out
    finally:
        if own:
            w.close()
