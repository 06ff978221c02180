"""Real OpenCV detection on real rendered frames, against projections of the scene geometry."""

import math

import numpy as np
import pytest

from devices.vision import detect_colours
from services.world.arena import generate_layout
from services.world.core import World, WorldConfig
from services.world.layout import DOOR_OPEN, DOOR_Y, MARKER, WALL_H, WALL_T

TOL = 3.0  # pixels
NOT_SEEN = (-1.0, -1.0)


@pytest.fixture(scope="module")
def world():
    w = World(WorldConfig(camera_width=160, camera_height=120))
    # a seed with no obstacle between the test poses and the walls they look at
    views = [(0.0, DOOR_Y - 0.8, 1.2, DOOR_Y + 0.8), (1.3, 0.0, 2.7, 1.2)]  # xmin, ymin, xmax, ymax
    seed = next(
        s
        for s in range(200)
        if not any(
            cx + hx > x0 and cx - hx < x1 and cy + hy > y0 and cy - hy < y1
            for cx, cy, hx, hy in generate_layout(s).obstacles
            for x0, y0, x1, y1 in views
        )
    )
    w.reset(seed)
    yield w
    w.close()


def pixel(world, point):
    """Projection of a world point as a pixel index coordinate (pixel i spans [i, i+1))."""
    view, proj = world.camera_matrices()
    u, v, w = world.camera.project(view, proj, point)
    assert w > 0
    return u - 0.5, v - 0.5


def look(world, x, y, yaw, door=0.0):
    world.set_door_opening(door)
    world.place_rover(x, y, yaw)
    frame = world.render_camera()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    return frame, detect_colours(frame)


def test_background_is_black_and_floor_is_not_white(world):
    frame, det = look(world, 1.0, 3.0, math.pi)
    assert (frame[0] == 0).all()  # sky: far depth masked
    assert frame[-1].max() < 150  # plain floor stays below the white threshold
    assert det["white"] == NOT_SEEN


def test_closed_door_is_white_between_blue_and_red(world):
    lay = world.layout
    _, det = look(world, lay.wall_x - 1.5, lay.door_y, 0.0)
    face = (lay.wall_x - WALL_T / 2, lay.door_y, WALL_H / 2)
    assert det["white"] == pytest.approx(pixel(world, face), abs=TOL)
    assert det["green"] == NOT_SEEN
    assert 0 <= det["blue"][0] < det["white"][0] < det["red"][0]


def test_green_marker_through_the_open_door(world):
    lay = world.layout
    _, det = look(world, lay.wall_x - 1.0, lay.door_y, 0.0, door=DOOR_OPEN)
    mx, my, mhx, _, mhz = MARKER
    assert det["green"] == pytest.approx(pixel(world, (mx - mhx, my, 0.12 + mhz)), abs=TOL)
    _, det = look(world, lay.wall_x - 1.0, lay.door_y, 0.0, door=0.0)
    assert det["green"] == NOT_SEEN


def _visible_half(world, y_split, y_far, x_face):
    """Expected centre of a wall half from the split line to where the view frustum clips it."""
    u_split, v_mid = pixel(world, (x_face, y_split, WALL_H / 2))
    u_far, _ = pixel(world, (x_face, y_far, WALL_H / 2))
    edge = min(max(u_far, -0.5), world.cfg.camera_width - 0.5)
    return (u_split + edge) / 2, v_mid


def test_blue_and_red_halves_of_the_west_wall(world):
    lay = world.layout
    _, det = look(world, 1.0, lay.door_y, math.pi)  # facing west: north (blue) is on the right
    assert det["blue"] == pytest.approx(
        _visible_half(world, lay.door_y, lay.door_y + 3, WALL_T), abs=TOL
    )
    assert det["red"] == pytest.approx(
        _visible_half(world, lay.door_y, lay.door_y - 3, WALL_T), abs=TOL
    )
    assert det["white"] == NOT_SEEN and det["green"] == NOT_SEEN


def test_colours_out_of_view_are_absent(world):
    _, det = look(world, 5.0, 3.0, math.pi / 2)  # facing B's grey north wall
    assert det == {c: NOT_SEEN for c in ("blue", "white", "green", "red", "yellow")}
    _, det = look(world, 2.0, 1.0, -math.pi / 2)  # facing A's red south wall
    assert det["red"] == pytest.approx((79.5, pixel(world, (2.0, WALL_T, WALL_H / 2))[1]), abs=TOL)
    assert det["blue"] == NOT_SEEN and det["white"] == NOT_SEEN and det["green"] == NOT_SEEN


def test_render_is_deterministic(world):
    a, _ = look(world, 2.0, 2.0, 0.3)
    b, _ = look(world, 2.0, 2.0, 0.3)
    assert np.array_equal(a, b)


def test_pressed_against_the_shut_door_the_camera_sees_the_panel(world):
    # the chassis front face touching the panel: the camera must not be inside it
    from services.world.rover import CHASSIS_HALF

    lay = world.layout
    x = lay.wall_x - WALL_T / 2 - CHASSIS_HALF[0] - 0.001
    frame, det = look(world, x, lay.door_y, 0.0)
    assert det["green"] == NOT_SEEN
    assert det["white"] != NOT_SEEN
    assert (frame.min(axis=2) > 150).mean() > 0.5  # the panel fills most of the frame


def test_yellow_obstacles_are_seen_only_by_a_camera_asked_for_yellow():
    """Real frames: painted yellow (the default), the obstacle ahead is a yellow blob for
    the default camera; grey, it is none; a camera without yellow reports none at all."""
    from devices.camera import Camera, CameraSettings
    from schemas.frames import FrameHeader

    yellow_camera = Camera()
    no_yellow = Camera(CameraSettings(colours="blue,white,green,red"))
    assert "yellow" in yellow_camera.describe().summary and "yellow" not in no_yellow.summary
    seen = {}
    for obstacles in ("yellow", "grey"):
        w = World(WorldConfig(obstacles=obstacles))
        try:
            w.reset(1000)  # its start pose faces an obstacle
            frame = w.render_camera()
            header = FrameHeader(
                tick=0,
                sim_time=0.0,
                height=frame.shape[0],
                width=frame.shape[1],
                channels=frame.shape[2],
            )
            seen[obstacles] = yellow_camera.read((header, frame))
            if obstacles == "yellow":
                assert "yellow_x" not in no_yellow.read((header, frame))
        finally:
            w.close()
    assert seen["yellow"]["yellow_x"] > 100 and seen["yellow"]["yellow_y"] > 0
    assert (seen["grey"]["yellow_x"], seen["grey"]["yellow_y"]) == NOT_SEEN
    # the other colours read the same whatever the obstacles' colour
    assert {k: v for k, v in seen["yellow"].items() if not k.startswith("yellow")} == {
        k: v for k, v in seen["grey"].items() if not k.startswith("yellow")
    }


@pytest.mark.parametrize("bad", ["pink", "", "blue,blue", "white,purple"])
def test_a_camera_colour_it_cannot_detect_is_refused(bad):
    from pydantic import ValidationError

    from devices.camera import CameraSettings

    with pytest.raises(ValidationError, match="colours"):
        CameraSettings(colours=bad)
    with pytest.raises(ValueError, match="obstacles"):
        WorldConfig(obstacles=bad or "none")
