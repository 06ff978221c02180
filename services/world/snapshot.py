"""`alex world snapshot`: a top-down PNG of a seed's arena and the rover camera's view."""

from __future__ import annotations

from pathlib import Path

from devices.vision import detect_colours
from services.world.core import World, WorldConfig
from services.world.layout import DEFAULT_OBSTACLES
from services.world.topdown import render_topdown, save_camera_png


def snapshot(
    seed: int,
    out: Path,
    pose: tuple[float, float, float] | None = None,
    trajectory: list[tuple[float, float]] | None = None,
    obstacles: str = DEFAULT_OBSTACLES,
) -> dict[str, str]:
    """Write `arena-<seed>.png` and `camera-<seed>.png` (detections drawn) into `out`, the
    obstacles painted `obstacles` (a name of layout.OBSTACLE_COLOURS) in both."""
    out.mkdir(parents=True, exist_ok=True)
    with World(WorldConfig(obstacles=obstacles)) as world:
        state = world.reset(seed)
        if pose is not None:
            state = world.place_rover(*pose)
        truth = state.truth
        arena = render_topdown(
            world.layout,
            str(out / f"arena-{seed}.png"),
            trajectories=[("tutor", trajectory)] if trajectory else (),
            rover_pose=(truth.x, truth.y, truth.yaw),
            title=f"seed {seed}",
            obstacles=obstacles,
        )
        frame = world.render_camera()
        detections = detect_colours(frame)
        camera = save_camera_png(frame, detections, str(out / f"camera-{seed}.png"))
    return {
        "arena": arena,
        "camera": camera,
        **{c: f"{x:.1f},{y:.1f}" for c, (x, y) in detections.items()},
    }
