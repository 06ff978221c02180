"""Occupancy grid of a layout and an A* search with a clearance cost.

The grid marks walls and obstacles occupied (the door passage free: the planner
plans as if the door were open). Cells closer than `radius` to anything
occupied are blocked (obstacles inflated by the rover's footprint); cells with
less than `radius + comfort` clearance cost extra, so paths keep away from
walls when there is room. Pure: numpy and OpenCV only.
"""

from __future__ import annotations

import heapq
import math

import cv2
import numpy as np

from services.world.layout import ROVER_RADIUS, WALL_T, Layout, wall_boxes

CELL = 0.05


class Grid:
    """Clearance map of `layout` at `cell` metres; `radius` is the inflation."""

    def __init__(
        self,
        layout: Layout,
        *,
        cell: float = CELL,
        radius: float = ROVER_RADIUS + 0.04,
        comfort: float = 0.15,
    ) -> None:
        x0, y0, x1, y1 = layout.bounds
        self.cell, self.origin = cell, (x0, y0)
        self.nx, self.ny = int(round((x1 - x0) / cell)), int(round((y1 - y0) / cell))
        occ = np.zeros((self.ny, self.nx), np.uint8)
        boxes = [b for _, b, _ in wall_boxes(layout)] + list(layout.obstacles)
        for cx, cy, hx, hy in boxes:
            i0, j0 = self.to_cell(cx - hx, cy - hy)
            i1, j1 = self.to_cell(cx + hx, cy + hy)
            occ[max(j0, 0) : j1 + 1, max(i0, 0) : i1 + 1] = 1
        occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 1
        free = (occ == 0).astype(np.uint8)
        self.clearance = cv2.distanceTransform(free, cv2.DIST_L2, 5).astype(np.float64) * cell
        self.blocked = self.clearance < radius
        extra = np.clip(radius + comfort - self.clearance, 0.0, None) / comfort
        self.cost = 1.0 + 4.0 * extra**2
        self.wall_t = WALL_T

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        return int((x - self.origin[0]) / self.cell), int((y - self.origin[1]) / self.cell)

    def to_point(self, i: int, j: int) -> tuple[float, float]:
        return self.origin[0] + (i + 0.5) * self.cell, self.origin[1] + (j + 0.5) * self.cell

    def free(self, x: float, y: float) -> bool:
        i, j = self.to_cell(x, y)
        return 0 <= i < self.nx and 0 <= j < self.ny and not self.blocked[j, i]

    def astar(
        self, start: tuple[float, float], goal: tuple[float, float]
    ) -> list[tuple[float, float]] | None:
        """Cell-centre path from start to goal (8-connected), or None if unreachable."""
        s, g = self.to_cell(*start), self.to_cell(*goal)
        if not (self.free(*start) and self.free(*goal)):
            return None
        moves = [
            (1, 0, 1.0),
            (-1, 0, 1.0),
            (0, 1, 1.0),
            (0, -1, 1.0),
            (1, 1, math.sqrt(2)),
            (1, -1, math.sqrt(2)),
            (-1, 1, math.sqrt(2)),
            (-1, -1, math.sqrt(2)),
        ]
        best = {s: 0.0}
        parent: dict[tuple[int, int], tuple[int, int]] = {}
        heap = [(0.0, 0, s)]
        n = 0
        while heap:
            _, _, cur = heapq.heappop(heap)
            if cur == g:
                path = [cur]
                while path[-1] in parent:
                    path.append(parent[path[-1]])
                return [self.to_point(i, j) for i, j in reversed(path)]
            gc = best[cur]
            for di, dj, step in moves:
                i, j = cur[0] + di, cur[1] + dj
                if not (0 <= i < self.nx and 0 <= j < self.ny) or self.blocked[j, i]:
                    continue
                if di and dj and (self.blocked[cur[1], i] or self.blocked[j, cur[0]]):
                    continue
                ng = gc + step * self.cost[j, i]
                if ng < best.get((i, j), math.inf):
                    best[(i, j)] = ng
                    parent[(i, j)] = cur
                    n += 1
                    heapq.heappush(heap, (ng + math.hypot(g[0] - i, g[1] - j), n, (i, j)))
        return None


def path_length(points: list[tuple[float, float]]) -> float:
    return float(sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False)))
