"""One raw reading per sensor source, for the conformance check."""

import numpy as np

from schemas.frames import FrameHeader
from schemas.world import RoverReadings


def _frame() -> tuple[FrameHeader, np.ndarray]:
    pixels = np.zeros((120, 160, 3), np.uint8)
    pixels[40:80, 70:90] = (235, 235, 235)  # a white door-like patch
    pixels[10:30, 0:40] = (20, 40, 230)  # a blue wall patch
    return FrameHeader(tick=1, sim_time=0.05, height=120, width=160, channels=3), pixels


SAMPLE_RAW = {
    None: None,
    "rover": RoverReadings(tick=1, sim_time=0.05, distance=1.2, wheel_left=40.0, wheel_right=-20.0),
    "camera": _frame(),
}
