"""Where a run ended, in the report's words (Layout.place): pure geometry, no physics."""

from __future__ import annotations

import pytest

from services.world.layout import DOOR_W, DOOR_Y, PLACES, WALL_X, Layout

LAYOUT = Layout(seed=0, obstacles=(), start=(1.0, 2.0, 0.0))


@pytest.mark.parametrize(
    ("x", "y", "place"),
    [
        (1.0, 2.0, "area A"),  # far before the door, on its line
        (WALL_X - 0.51, DOOR_Y, "area A"),
        (WALL_X - 0.3, DOOR_Y + 0.1, "before the door"),
        (WALL_X - 0.14, DOOR_Y - 0.30, "at a jamb"),  # pressed against the south jamb
        (WALL_X - 0.14, DOOR_Y + 0.45, "at a jamb"),
        (WALL_X - 0.14, DOOR_Y - 1.2, "along the wall"),
        (WALL_X + 0.05, DOOR_Y + 0.15, "in the doorway"),  # along the open panel
        (WALL_X + 0.05, DOOR_Y + DOOR_W / 2 + 0.05, "at a jamb"),  # straddling, off the opening
        (WALL_X + 0.16, DOOR_Y - 1.5, "along the wall"),  # in B but against the wall
        (WALL_X + 0.6, DOOR_Y, "area B"),
    ],
)
def test_each_place_and_its_edges(x, y, place):
    assert LAYOUT.place(x, y) == place


def test_every_place_is_a_listed_one():
    seen = {LAYOUT.place(x / 10, y / 10) for x in range(1, 60) for y in range(1, 40)}
    assert seen == set(PLACES)
