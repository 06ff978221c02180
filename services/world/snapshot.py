"""`alex world snapshot`: a top-down PNG of a seed's arena and the rover camera's view."""

from __future__ import annotations

from pathlib import Path

from devices.vision import detect_colours
from services.world.core import World
from services.world.topdown import render_topdown, save_camera_png


def snapshot(seed: int, out: Path, pose: tuple[float, float, float] | None = None,
             trajectory: list[tuple[float, float]] | None = None) -> dict[str, str]:
    """Write `arena-<seed>.png` and `camera-<seed>.png` (detections drawn) into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    with World() as world:
        state = world.reset(seed)
        if pose is not None:
            state = world.place_rover(*pose)
        truth = state.truth
        arena = render_topdown(world.layout, str(out / f"arena-{seed}.png"),
                               trajectories=[("tutor", trajectory)] if trajectory else (),
                               rover_pose=(truth.x, truth.y, truth.yaw),
                               title=f"seed {seed}")
        frame = world.render_camera()
        detections = detect_colours(frame)
        camera = save_camera_png(frame, detections, str(out / f"camera-{seed}.png"))
    return {"arena": arena, "camera": camera,
            **{c: f"{x:.1f},{y:.1f}" for c, (x, y) in detections.items()}}
