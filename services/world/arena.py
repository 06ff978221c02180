"""Seeded layouts and building the static arena (floor, walls, door, marker) in a client."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from services.world.grid import Grid
from services.world.layout import (
    ARENA_Y,
    DOOR_Y,
    FLOOR,
    GREEN,
    MARKER,
    OBSTACLE,
    ROVER_RADIUS,
    WALL_H,
    WALL_T,
    WALL_X,
    WHITE,
    Layout,
    wall_boxes,
)

DOOR_APPROACH = (WALL_X - 0.5, DOOR_Y)
OBSTACLE_H = 0.2


@functools.lru_cache(maxsize=64)
def generate_layout(seed: int) -> Layout:
    """Obstacles (3-5 boxes in area A) and a start pose in A, redrawn until the
    grid planner finds a path from the start through the door to the goal. Cached (a
    Layout is frozen): a world reset, the start check before it, the runner's
    trial records ask for the same seed's layout."""
    rng = np.random.default_rng(seed)
    for _ in range(200):
        obstacles: list[tuple[float, float, float, float]] = []
        for _ in range(int(rng.integers(3, 6))):
            for _ in range(50):
                hx, hy = (float(v) for v in rng.uniform(0.08, 0.22, 2))
                cx, cy = (
                    float(rng.uniform(0.5, WALL_X - 0.6)),
                    float(rng.uniform(0.35, ARENA_Y - 0.35)),
                )
                if math.hypot(cx - DOOR_APPROACH[0], cy - DOOR_APPROACH[1]) < 0.55 + max(hx, hy):
                    continue  # keep the door approach open
                if any(
                    abs(cx - ox) < hx + ohx + 0.1 and abs(cy - oy) < hy + ohy + 0.1
                    for ox, oy, ohx, ohy in obstacles
                ):
                    continue
                obstacles.append((round(cx, 3), round(cy, 3), round(hx, 3), round(hy, 3)))
                break
        sx, sy = float(rng.uniform(0.3, 1.8)), float(rng.uniform(0.3, ARENA_Y - 0.3))
        yaw = float(rng.uniform(-math.pi, math.pi))
        layout = Layout(
            seed=seed, obstacles=tuple(obstacles), start=(round(sx, 3), round(sy, 3), round(yaw, 4))
        )
        if min_gap(layout, sx, sy) < ROVER_RADIUS + 0.1:
            continue
        grid = Grid(layout)
        if grid.astar((sx, sy), DOOR_APPROACH) and grid.astar(DOOR_APPROACH, layout.goal):
            return layout
    raise RuntimeError(f"no feasible layout for seed {seed}")


def min_gap(layout: Layout, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest wall or obstacle box."""
    boxes = [b for _, b, _ in wall_boxes(layout)] + list(layout.obstacles)
    return min(
        math.hypot(max(abs(x - cx) - hx, 0.0), max(abs(y - cy) - hy, 0.0))
        for cx, cy, hx, hy in boxes
    )


@dataclass
class ArenaBodies:
    floor: int
    walls: dict[str, int]
    obstacles: list[int]
    door: int
    marker: int

    @property
    def solid(self) -> set[int]:
        """Bodies whose contact with the rover counts as a collision."""
        return {*self.walls.values(), *self.obstacles, self.door, self.marker}


def _box(p, centre, half, rgba, mass: float = 0.0) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
    return p.createMultiBody(mass, col, vis, basePosition=centre)


def build_arena(p, layout: Layout, obstacle_rgba=OBSTACLE) -> ArenaBodies:
    """Create the static bodies and the sliding door in client `p`."""
    x0, y0, x1, y1 = layout.bounds
    floor = _box(
        p,
        [(x0 + x1) / 2, (y0 + y1) / 2, -0.01],
        [(x1 - x0) / 2 + 0.2, (y1 - y0) / 2 + 0.2, 0.01],
        FLOOR,
    )
    p.changeDynamics(floor, -1, lateralFriction=1.0)
    walls = {
        name: _box(p, [cx, cy, WALL_H / 2], [hx, hy, WALL_H / 2], rgba)
        for name, (cx, cy, hx, hy), rgba in wall_boxes(layout)
    }
    obstacles = [
        _box(p, [cx, cy, OBSTACLE_H / 2], [hx, hy, OBSTACLE_H / 2], obstacle_rgba)
        for cx, cy, hx, hy in layout.obstacles
    ]
    mx, my, mhx, mhy, mhz = MARKER
    marker = _box(p, [mx, my, 0.12 + mhz], [mhx, mhy, mhz], GREEN)
    door = _build_door(p, layout)
    for name in ("div_n", "div_s"):
        p.setCollisionFilterPair(door, walls[name], 0, -1, 0)
        p.setCollisionFilterPair(door, walls[name], -1, -1, 0)
    return ArenaBodies(floor, walls, obstacles, door, marker)


def _build_door(p, layout: Layout) -> int:
    """A fixed base (no collision) at the opening's centre with one prismatic panel link
    that slides north (+y) along the dividing wall. The panel is 5 mm proud of the wall on
    either side, so that, open, it is seen in front of the wall it slides along."""
    cx, cy = layout.door_centre
    w = layout.door_width - 0.02
    half = [WALL_T / 2 + 0.005, w / 2, WALL_H / 2 - 0.01]
    offset = [0, 0, WALL_H / 2]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, collisionFramePosition=offset)
    vis = p.createVisualShape(
        p.GEOM_BOX, halfExtents=half, rgbaColor=WHITE, visualFramePosition=offset
    )
    door = p.createMultiBody(
        baseMass=0,
        baseCollisionShapeIndex=-1,
        baseVisualShapeIndex=-1,
        basePosition=[cx, cy, 0.0],
        linkMasses=[2.0],
        linkCollisionShapeIndices=[col],
        linkVisualShapeIndices=[vis],
        linkPositions=[[0, 0, 0]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[offset],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[p.JOINT_PRISMATIC],
        linkJointAxis=[[0, 1, 0]],
    )
    return door
