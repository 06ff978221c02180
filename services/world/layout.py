"""Arena geometry: fixed dimensions and colours, and the per-seed `Layout`.

Frame: x east, y north, z up, metres, floor at z = 0. The arena is
`[0, ARENA_X] x [0, ARENA_Y]`; a dividing wall at `x = WALL_X` splits area A
(west, obstacles, start) from area B (east, goal). The only passage is a door
centred at `y = DOOR_Y`, a panel that slides north along the wall to open, so that
nothing of it stands in the way into B. Area A's walls north of the door line are
blue, south of it red; the door is white; a green marker sits on B's east wall; the
obstacles are yellow (or grey); everything else is a grey too dark to read as
white. Pure module: no pybullet here.
"""

from __future__ import annotations

from dataclasses import dataclass

ARENA_X = 6.0
ARENA_Y = 4.0
WALL_X = 4.0
WALL_T = 0.05  # wall thickness
WALL_H = 0.4  # wall height
DOOR_Y = 2.0
DOOR_W = 0.6  # opening width
# The door slides: its opening is how far (m) the panel has run north of shut, and open is
# a little past the opening's width, so that the panel clears the north jamb. A hinged
# panel, opening into B, left rovers pressed against it (docs/experiment-log.md).
DOOR_OPEN = DOOR_W + 0.02
DOOR_CLOSED_TOL = 0.05  # m: the door counts as closed below this opening
GOAL = (WALL_X + 1.35, DOOR_Y)
MARKER = (ARENA_X - WALL_T / 2 - 0.03, DOOR_Y, 0.03, 0.2, 0.15)  # x, y, half_x, half_y, half_z
ROVER_RADIUS = 0.16  # footprint radius used for planning and start sampling
NEAR_WALL = 0.5  # m before the wall: a run ending here ended at the wall (Layout.place)
DOOR_AXIS_OFF = 0.15  # m off the door's centre line: still straight before the opening
JAMB_OFF = 0.5  # m off it: at a jamb (the opening's edges are DOOR_W / 2 = 0.3 m off)

BLUE = (0.1, 0.2, 0.9, 1.0)
RED = (0.9, 0.1, 0.1, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)
GREEN = (0.1, 0.8, 0.2, 1.0)
GREY = (0.45, 0.45, 0.45, 1.0)
OBSTACLE = (0.35, 0.33, 0.3, 1.0)
# the obstacles' colour by name (WorldConfig.obstacles): yellow by default, which the
# camera reports (devices.vision.COLOURS), so that the learners see what the tutor steers
# round; grey, which no camera colour matches (the first experiments' obstacles)
OBSTACLE_COLOURS = {"grey": OBSTACLE, "yellow": (0.9, 0.75, 0.1, 1.0)}
DEFAULT_OBSTACLES = "yellow"


def check_obstacles(name: str) -> None:
    """Raise ValueError unless `name` is one of OBSTACLE_COLOURS."""
    if name not in OBSTACLE_COLOURS:
        raise ValueError(f"obstacles: one of {', '.join(OBSTACLE_COLOURS)}, not {name!r}")


FLOOR = (0.3, 0.3, 0.32, 1.0)

PLACES = ("area A", "along the wall", "at a jamb", "before the door", "in the doorway", "area B")
Box = tuple[float, float, float, float]  # centre x, y, half_x, half_y


@dataclass(frozen=True)
class Layout:
    """One episode's arena: fixed walls and door, seeded obstacles and start pose."""

    seed: int
    obstacles: tuple[Box, ...]
    start: tuple[float, float, float]  # x, y, yaw
    bounds: tuple[float, float, float, float] = (
        0.0,
        0.0,
        ARENA_X,
        ARENA_Y,
    )  # xmin, ymin, xmax, ymax
    wall_x: float = WALL_X
    door_y: float = DOOR_Y
    door_width: float = DOOR_W
    goal: tuple[float, float] = GOAL

    @property
    def door_centre(self) -> tuple[float, float]:
        return (self.wall_x, self.door_y)

    def area(self, x: float) -> str:
        """'B' when the whole footprint is past the wall; 'A' when the centre is at least
        0.1 m before the wall (pressed against the shut door is still A); else 'door'."""
        if x < self.wall_x - WALL_T / 2 - 0.1:
            return "A"
        if x > self.wall_x + WALL_T / 2 + ROVER_RADIUS:
            return "B"
        return "door"

    def place(self, x: float, y: float) -> str:
        """Where the rover's centre is, in the words a report uses for where a run ended:
        'area B'; 'in the doorway' (straddling the wall, centre within the opening); within
        NEAR_WALL before the wall 'before the door' (within DOOR_AXIS_OFF of its centre
        line), 'at a jamb' (off it, within JAMB_OFF) or 'along the wall' (farther off);
        else 'area A'."""
        area, off = self.area(x), abs(y - self.door_y)
        if area == "B":
            return "area B"
        if area == "door" and off < self.door_width / 2:
            return "in the doorway"
        if area == "A" and self.wall_x - x >= NEAR_WALL:
            return "area A"
        if off < DOOR_AXIS_OFF:
            return "before the door"
        return "at a jamb" if off < JAMB_OFF else "along the wall"


def wall_boxes(layout: Layout) -> list[tuple[str, Box, tuple[float, float, float, float]]]:
    """Static walls as (name, (cx, cy, hx, hy), rgba); full height WALL_H."""
    t, x0, y0, x1, y1 = WALL_T / 2, *layout.bounds
    wx, dy, dw = layout.wall_x, layout.door_y, layout.door_width
    door_n, door_s = dy + dw / 2, dy - dw / 2
    walls = [
        ("a_north", ((x0 + wx) / 2, y1 - t, (wx - x0) / 2, t), BLUE),
        ("a_south", ((x0 + wx) / 2, y0 + t, (wx - x0) / 2, t), RED),
        ("a_west_n", (x0 + t, (dy + y1) / 2, t, (y1 - dy) / 2), BLUE),
        ("a_west_s", (x0 + t, (y0 + dy) / 2, t, (dy - y0) / 2), RED),
        ("div_n", (wx, (door_n + y1) / 2, t, (y1 - door_n) / 2), BLUE),
        ("div_s", (wx, (y0 + door_s) / 2, t, (door_s - y0) / 2), RED),
        ("b_north", ((wx + x1) / 2, y1 - t, (x1 - wx) / 2, t), GREY),
        ("b_south", ((wx + x1) / 2, y0 + t, (x1 - wx) / 2, t), GREY),
        ("b_east", (x1 - t, (y0 + y1) / 2, t, (y1 - y0) / 2), GREY),
    ]
    return walls
