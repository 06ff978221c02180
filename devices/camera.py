"""The rover camera: real OpenCV colour detection on each rendered frame."""

from __future__ import annotations

import numpy as np
from pydantic_settings import BaseSettings, SettingsConfigDict

from devices.base import Sensor, register
from devices.vision import COLOURS, detect_colours
from schemas.devices import SignalSpec
from schemas.frames import FrameHeader


class CameraSettings(BaseSettings):
    """The frame size, shared with the world (`ALEX_CAMERA_WIDTH`, `ALEX_CAMERA_HEIGHT`)."""

    model_config = SettingsConfigDict(env_prefix="ALEX_CAMERA_", extra="ignore")
    width: int = 160
    height: int = 120


@register
class Camera(Sensor):
    """Per colour, the (x, y) pixel centre of its largest blob, or (-1, -1) when unseen.
    Declared ranges are the frame's size, so learners normalise by the real image."""

    id = "camera"
    source = "camera"
    summary = "rover camera: blob centres of blue, white, green and red, or -1 when unseen"

    def __init__(self, settings: CameraSettings | None = None) -> None:
        size = settings or CameraSettings()
        self.signals = tuple(
            SignalSpec(name=f"{colour}_{axis}", min=-1.0, max=float(extent), unit="px")
            for colour in COLOURS for axis, extent in (("x", size.width), ("y", size.height)))

    def read(self, raw: tuple[FrameHeader, np.ndarray]) -> dict[str, float]:
        _header, frame = raw
        values = {}
        for colour, (x, y) in detect_colours(frame).items():
            values[f"{colour}_x"], values[f"{colour}_y"] = float(x), float(y)
        return values
