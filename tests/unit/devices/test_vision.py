"""detect_colours on synthetic frames: thresholds, largest blob, minimum area, drawing."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.vision import COLOURS, MIN_AREA, NOT_SEEN, detect_colours, draw_detections

RGB = {
    "blue": (25, 50, 200),
    "white": (185, 185, 185),
    "green": (25, 190, 50),
    "red": (200, 25, 25),
    "yellow": (230, 190, 25),  # the obstacles (layout.OBSTACLE_COLOURS)
}


def blank(h=120, w=160):
    return np.zeros((h, w, 3), np.uint8)


def test_empty_frame_reports_nothing():
    assert detect_colours(blank()) == {c: NOT_SEEN for c in COLOURS}


def test_each_colour_at_its_rectangle_centre():
    img = blank()
    img[10:20, 10:30] = RGB["blue"]
    img[50:70, 60:100] = RGB["white"]
    img[90:100, 20:24] = RGB["green"]
    img[30:41, 120:151] = RGB["red"]
    det = detect_colours(img)
    assert det["blue"] == (19.5, 14.5)
    assert det["white"] == (79.5, 59.5)
    assert det["green"] == (21.5, 94.5)
    assert det["red"] == (135.0, 35.0)


def test_grey_floor_and_dim_white_are_not_white():
    img = np.full((120, 160, 3), 110, np.uint8)  # grey walls and floor
    img[:40] = 0
    img[60:70, 60:70] = (140, 140, 140)  # below the value threshold
    assert detect_colours(img)["white"] == NOT_SEEN
    img[60:70, 60:70] = (175, 175, 178)  # a shaded white door
    assert detect_colours(img)["white"] == (64.5, 64.5)


def test_largest_blob_wins_and_specks_are_ignored():
    img = blank()
    img[5:7, 5:7] = RGB["red"]  # 4 px, under MIN_AREA
    assert detect_colours(img)["red"] == NOT_SEEN
    img[50:60, 100:110] = RGB["red"]
    img[80:84, 10:14] = RGB["red"]
    assert detect_colours(img)["red"] == (104.5, 54.5)
    assert MIN_AREA > 4


def test_dark_red_hue_wrap():
    img = blank()
    img[20:30, 20:30] = (180, 20, 60)  # hue just below 180 (magenta side of red)
    assert detect_colours(img)["red"] == (24.5, 24.5)


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from(COLOURS),
    st.integers(0, 150),
    st.integers(0, 110),
    st.integers(3, 10),
    st.integers(3, 10),
)
def test_centre_of_any_rectangle(colour, x, y, w, h):
    img = blank()
    img[y : y + h, x : x + w] = RGB[colour]
    det = detect_colours(img)
    assert det[colour] == (x + (min(w, 160 - x) - 1) / 2, y + (min(h, 120 - y) - 1) / 2)
    assert all(det[c] == NOT_SEEN for c in COLOURS if c != colour)


def test_draw_detections_upscales_and_marks():
    img = blank()
    img[50:70, 60:100] = RGB["white"]
    out = draw_detections(img, detect_colours(img), scale=3)
    assert out.shape == (360, 480, 3)
    assert not np.array_equal(out[:, :, ::-1][::3, ::3], img)  # something was drawn
