"""Top-down maps and camera PNGs are written and are real images."""

import cv2

from devices.vision import detect_colours
from services.world.arena import generate_layout
from services.world.core import World, WorldConfig
from services.world.topdown import render_topdown, save_camera_png


def test_topdown_png_with_trajectory_and_pose(tmp_path):
    lay = generate_layout(3)
    path = render_topdown(
        lay,
        str(tmp_path / "map.png"),
        trajectories=[("tutor", [(1, 1), (2, 2), (3, 2)]), [(1, 3), (2, 3)]],
        rover_pose=(2.0, 2.0, 0.5),
        door_opening=0.3,
    )
    img = cv2.imread(path)
    assert img is not None and img.shape[0] > 200 and img.shape[1] > 300


def test_topdown_marks_are_red_crosses_where_given(tmp_path):
    lay = generate_layout(3)
    plain = cv2.imread(render_topdown(lay, str(tmp_path / "plain.png")))
    marked = cv2.imread(
        render_topdown(
            lay, str(tmp_path / "marked.png"), marks=[("contact", [(2.5, 3.5)]), ("none", [])]
        )
    )

    def red(img) -> int:  # pure red pixels (BGR); the walls of area A are red too
        return int(((img[..., 2] > 200) & (img[..., 1] < 60) & (img[..., 0] < 60)).sum())

    assert red(marked) > red(plain) + 50


def test_camera_png(tmp_path):
    with World(WorldConfig()) as w:
        w.reset(3)
        w.place_rover(w.layout.wall_x - 1.2, w.layout.door_y, 0.0)
        frame = w.render_camera()
    path = save_camera_png(frame, detect_colours(frame), str(tmp_path / "cam.png"))
    assert cv2.imread(path).shape == (360, 480, 3)


def test_snapshot_paints_the_obstacles_in_the_colour_asked(tmp_path):
    """`alex world snapshot --obstacles grey` draws and renders grey obstacles, and the
    default yellow ones: the map shows the yellow of the layout's colour table."""
    import numpy as np

    from services.world.arena import generate_layout
    from services.world.layout import OBSTACLE_COLOURS
    from services.world.snapshot import snapshot

    cx, cy, hx, _ = generate_layout(3).obstacles[0]
    facing = (cx - hx - 0.6, cy, 0.0)  # the rover 0.6 m before an obstacle, facing it
    shares, seen = {}, {}
    for colour in ("grey", "yellow"):
        paths = snapshot(3, tmp_path / colour, pose=facing, obstacles=colour)
        seen[colour] = paths["yellow"]  # what the camera's yellow detector found
        img = cv2.imread(paths["arena"])[:, :, ::-1].astype(int)  # RGB
        shares[colour] = {
            c: float(np.mean(np.abs(img - np.array(OBSTACLE_COLOURS[c][:3]) * 255).max(axis=2) < 6))
            for c in ("grey", "yellow")
        }
    assert shares["yellow"]["yellow"] > 0.01 and shares["yellow"]["grey"] < 0.001
    assert shares["grey"]["grey"] > 0.01 and shares["grey"]["yellow"] < 0.001
    assert seen["grey"] == "-1.0,-1.0" and seen["yellow"] != "-1.0,-1.0"  # the camera too
