"""Path smoothing and a keyboard-style pure-pursuit heading controller.

Commands come from a small set of discrete wheel speeds, as a person at a
keyboard would give them; hysteresis and a minimum hold time keep them from
flickering.
"""

from __future__ import annotations

import math

from services.world.grid import Grid

FORWARD, BACK, STOP = (100.0, 100.0), (-50.0, -50.0), (0.0, 0.0)
ARC_LEFT, ARC_RIGHT = (50.0, 100.0), (100.0, 50.0)
SPIN_LEFT, SPIN_RIGHT = (-50.0, 50.0), (50.0, -50.0)
KEYS = (FORWARD, ARC_LEFT, ARC_RIGHT, SPIN_LEFT, SPIN_RIGHT, BACK, STOP)

SPIN_ENTER, SPIN_EXIT = 0.7, 0.25  # rad: heading error to start / stop spinning
ARC_ENTER, ARC_EXIT = 0.2, 0.08  # rad: heading error to start / stop arcing
MIN_HOLD = 2  # ticks a command is held before it may change


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def smooth(grid: Grid, path: list[tuple[float, float]], safe: float) -> list[tuple[float, float]]:
    """Shortcut `path` with straight segments whose clearance is no worse than
    min(safe, the clearance of the part of the path they replace)."""
    if len(path) < 3:
        return list(path)
    clear = [grid.clearance[grid.to_cell(x, y)[1], grid.to_cell(x, y)[0]] for x, y in path]
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1:
            need = min(safe, min(clear[i : j + 1])) - 1e-9
            if _segment_clear(grid, path[i], path[j], need):
                break
            j -= 1
        out.append(path[j])
        i = j
    return out


def _segment_clear(grid: Grid, a, b, need: float) -> bool:
    n = max(2, int(math.dist(a, b) / (grid.cell / 2)))
    for k in range(n + 1):
        x, y = a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n
        i, j = grid.to_cell(x, y)
        if not (0 <= i < grid.nx and 0 <= j < grid.ny) or grid.clearance[j, i] < need:
            return False
    return True


def resample(points: list[tuple[float, float]], step: float = 0.05) -> list[tuple[float, float]]:
    out = [points[0]]
    for a, b in zip(points, points[1:], strict=False):
        n = max(1, int(math.ceil(math.dist(a, b) / step)))
        out += [
            (a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(1, n + 1)
        ]
    return out


class Pursuit:
    """Follows a dense polyline; `command(x, y, yaw)` returns one of KEYS."""

    def __init__(self, path: list[tuple[float, float]], lookahead: float = 0.3) -> None:
        self.path, self.lookahead, self.index = path, lookahead, 0
        self.last, self.held = STOP, MIN_HOLD

    def progress(self, x: float, y: float) -> tuple[int, float]:
        """Advance to the closest path index (looking ahead only); return it and the offset."""
        end = min(len(self.path), self.index + 40)
        best = min(range(self.index, end), key=lambda k: math.dist(self.path[k], (x, y)))
        self.index = best
        return best, math.dist(self.path[best], (x, y))

    def remaining(self) -> float:
        return (len(self.path) - 1 - self.index) * 0.05

    def target(self) -> tuple[float, float]:
        k = min(len(self.path) - 1, self.index + int(round(self.lookahead / 0.05)))
        return self.path[k]

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        self.progress(x, y)
        tx, ty = self.target()
        return self.steer(wrap(math.atan2(ty - y, tx - x) - yaw))

    def steer(self, err: float) -> tuple[float, float]:
        """Discrete key for a heading error (rad, positive = target to the left)."""
        last, a = self.last, abs(err)
        spinning = last in (SPIN_LEFT, SPIN_RIGHT)
        arcing = last in (ARC_LEFT, ARC_RIGHT)
        if a > SPIN_ENTER or (spinning and a > SPIN_EXIT):
            key = SPIN_LEFT if err > 0 else SPIN_RIGHT
        elif a > ARC_ENTER or (arcing and a > ARC_EXIT):
            key = ARC_LEFT if err > 0 else ARC_RIGHT
        else:
            key = FORWARD
        return self.hold(key)

    def hold(self, key: tuple[float, float]) -> tuple[float, float]:
        if key != self.last and self.held < MIN_HOLD and key != STOP:
            self.held += 1
            return self.last
        if key != self.last:
            self.last, self.held = key, 0
        self.held += 1
        return key
