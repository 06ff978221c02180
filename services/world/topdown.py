"""PNG pictures: a top-down map of a layout, and a camera frame with detections."""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from services.world.layout import (  # noqa: E402
    DEFAULT_OBSTACLES,
    GREEN,
    MARKER,
    OBSTACLE_COLOURS,
    ROVER_RADIUS,
    WALL_T,
    Layout,
    wall_boxes,
)


def draw_arena(
    ax,
    layout: Layout,
    door_opening: float = 0.0,
    start: bool = True,
    obstacles: str = DEFAULT_OBSTACLES,
) -> None:
    """Walls in their colours, the door `door_opening` m open, obstacles in their colour
    (a name of OBSTACLE_COLOURS), marker, start, goal."""
    x0, y0, x1, y1 = layout.bounds
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=(0.85, 0.85, 0.86)))
    for _, (cx, cy, hx, hy), rgba in wall_boxes(layout):
        ax.add_patch(Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, color=rgba[:3], ec="k", lw=0.3))
    for cx, cy, hx, hy in layout.obstacles:
        ax.add_patch(
            Rectangle(
                (cx - hx, cy - hy),
                2 * hx,
                2 * hy,
                color=OBSTACLE_COLOURS[obstacles][:3],
                ec="k",
                lw=0.5,
            )
        )
    mx, my, mhx, mhy, _ = MARKER
    ax.add_patch(Rectangle((mx - mhx, my - mhy), 2 * mhx, 2 * mhy, color=GREEN[:3]))
    cx, cy = layout.door_centre
    half = layout.door_width / 2
    ends = ([cx, cx], [cy - half + door_opening, cy + half + door_opening])
    ax.plot(*ends, color="white", lw=5, solid_capstyle="butt", zorder=3)
    ax.plot(*ends, color="k", lw=0.6, zorder=4)
    if start:
        sx, sy, syaw = layout.start
        _rover(ax, sx, sy, syaw, face=(0.7, 0.7, 0.7), label="start")
    ax.plot(*layout.goal, marker="*", ms=14, color="gold", mec="k", zorder=5)
    ax.set_xlim(x0 - 0.05, x1 + 0.05)
    ax.set_ylim(y0 - 0.05, y1 + 0.05)
    ax.set_aspect("equal")


def draw_path(ax, points, color, label=None, lw: float = 1.4) -> None:
    if len(points):
        xs, ys = zip(*[(p[0], p[1]) for p in points], strict=True)
        ax.plot(xs, ys, lw=lw, label=label, color=color, zorder=6)


def render_topdown(
    layout: Layout,
    path_png: str,
    trajectories: Sequence = (),
    rover_pose=None,
    door_opening: float = 0.0,
    title: str | None = None,
    obstacles: str = DEFAULT_OBSTACLES,
    marks: Sequence = (),
) -> str:
    """Draw the arena (see `draw_arena`; `obstacles` names their colour), optional
    trajectories (sequences of (x, y), or (label, points) pairs), an optional rover
    pose (x, y, yaw) and optional marks ((label, points) pairs, red crosses); save a PNG."""
    x0, y0, x1, y1 = layout.bounds
    fig, ax = plt.subplots(figsize=(7, 7 * (y1 - y0) / (x1 - x0) + 0.4), dpi=100)
    draw_arena(ax, layout, door_opening, obstacles=obstacles)
    for k, traj in enumerate(trajectories):
        label, pts = traj if isinstance(traj, tuple) and isinstance(traj[0], str) else (None, traj)
        draw_path(ax, pts, f"C{k % 10}", label)
    if rover_pose is not None:
        _rover(ax, *rover_pose, face=(0.15, 0.15, 0.15))
    for label, points in marks:
        if len(points):
            ax.plot(
                [p[0] for p in points],
                [p[1] for p in points],
                "x",
                color="red",
                ms=9,
                mew=2,
                zorder=9,
                label=label,
            )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"seed {layout.seed}: area A | door | area B")
    if any(isinstance(t, tuple) and isinstance(t[0], str) for t in trajectories):
        ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path_png)
    plt.close(fig)
    return path_png


def _rover(ax, x, y, yaw, face, label=None) -> None:
    ax.add_patch(Circle((x, y), ROVER_RADIUS, color=face, ec="k", lw=0.8, zorder=7))
    r = ROVER_RADIUS
    tri = [
        (x + r * math.cos(yaw), y + r * math.sin(yaw)),
        (x + 0.5 * r * math.cos(yaw + 2.4), y + 0.5 * r * math.sin(yaw + 2.4)),
        (x + 0.5 * r * math.cos(yaw - 2.4), y + 0.5 * r * math.sin(yaw - 2.4)),
    ]
    ax.add_patch(Polygon(tri, color="white", zorder=8))
    if label:
        ax.annotate(label, (x, y + r + WALL_T), ha="center", fontsize=7, zorder=8)


def save_camera_png(frame, detections: dict, path_png: str, scale: int = 3) -> str:
    """Save an RGB camera frame, upscaled, with the detected colour centres drawn."""
    import cv2

    from devices.vision import draw_detections

    if not cv2.imwrite(path_png, draw_detections(frame, detections, scale=scale)):
        raise OSError(f"could not write {path_png}")
    return path_png
