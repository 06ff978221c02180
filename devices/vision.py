"""Colour-blob detection on RGB frames with OpenCV (pure functions, no bus).

`detect_colours(rgb)` thresholds in HSV and returns, per colour, the centroid
(x right, y down, pixels) of the largest 8-connected blob of at least
`MIN_AREA` pixels, or (-1.0, -1.0) when that colour is not seen. White is low
saturation with value above ~150 (a lit white door renders at 175-190; the
background is black after the world's far-depth mask; the floor and the grey
walls stay below the value threshold).
"""

from __future__ import annotations

import cv2
import numpy as np

# OpenCV's own worker threads spin (sched_yield) waiting for work between the small calls
# below; on a machine whose cores the other services need, that is CPU taken from them
# for no gain on a 160x120 frame. One thread gives the same results.
cv2.setNumThreads(1)

# what the camera reports by default: the paper's blue, white and green, red, and yellow,
# the obstacles' colour (services.world.layout.OBSTACLE_COLOURS)
COLOURS = ("blue", "white", "green", "red", "yellow")
MIN_AREA = 6
NOT_SEEN = (-1.0, -1.0)

# OpenCV HSV: hue 0..179, saturation and value 0..255; (lower, upper) inclusive ranges
THRESHOLDS: dict[str, list[tuple[tuple[int, int, int], tuple[int, int, int]]]] = {
    "blue": [((100, 120, 60), (130, 255, 255))],
    "green": [((40, 120, 60), (85, 255, 255))],
    "red": [((0, 120, 60), (8, 255, 255)), ((172, 120, 60), (179, 255, 255))],
    "white": [((0, 0, 150), (179, 45, 255))],
    "yellow": [((15, 120, 60), (35, 255, 255))],  # the obstacles
}
DRAW_BGR = {
    "blue": (255, 128, 0),
    "white": (200, 200, 200),
    "green": (0, 200, 0),
    "red": (0, 0, 255),
    "yellow": (0, 220, 255),
}


def colour_mask(hsv: np.ndarray, colour: str) -> np.ndarray:
    mask = np.zeros(hsv.shape[:2], np.uint8)
    for lo, hi in THRESHOLDS[colour]:
        mask |= cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
    return mask


def largest_blob(mask: np.ndarray, min_area: int = MIN_AREA) -> tuple[float, float]:
    """Centroid of the largest connected component of `mask`, or NOT_SEEN."""
    if cv2.countNonZero(mask) < min_area:
        return NOT_SEEN  # no blob can be large enough: skip the labelling
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return NOT_SEEN
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[k, cv2.CC_STAT_AREA] < min_area:
        return NOT_SEEN
    return float(centroids[k][0]), float(centroids[k][1])


def detect_colours(
    rgb: np.ndarray, min_area: int = MIN_AREA, colours: tuple[str, ...] = COLOURS
) -> dict[str, tuple[float, float]]:
    """Per colour in `colours` (names of THRESHOLDS), the (x, y) pixel centre of its
    largest blob or (-1, -1)."""
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV)
    return {c: largest_blob(colour_mask(hsv, c), min_area) for c in colours}


def draw_detections(
    rgb: np.ndarray, detections: dict[str, tuple[float, float]], scale: int = 3
) -> np.ndarray:
    """BGR image (upscaled by `scale`) with a labelled cross at each detected centre."""
    bgr = cv2.resize(
        cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
        None,
        fx=scale,
        fy=scale,
        interpolation=cv2.INTER_NEAREST,
    )
    for colour, (x, y) in detections.items():
        if x < 0:
            continue
        c = (int(round((x + 0.5) * scale)), int(round((y + 0.5) * scale)))
        cv2.drawMarker(bgr, c, (0, 0, 0), cv2.MARKER_CROSS, 16, 4)
        cv2.drawMarker(bgr, c, DRAW_BGR[colour], cv2.MARKER_CROSS, 14, 2)
        cv2.putText(
            bgr, colour, (c[0] + 6, c[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, DRAW_BGR[colour], 1
        )
    return bgr
