"""The rover camera: real OpenCV colour detection on each rendered frame."""

from __future__ import annotations

import numpy as np
from pydantic import field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from alex_platform.settings import comma_list
from devices.base import Sensor, register
from devices.vision import COLOURS, THRESHOLDS, detect_colours
from schemas.devices import SignalSpec
from schemas.frames import FrameHeader


class CameraSettings(BaseSettings):
    """The frame size, shared with the world (`ALEX_CAMERA_WIDTH`, `ALEX_CAMERA_HEIGHT`),
    and the colours reported (`ALEX_CAMERA_COLOURS`, comma-separated names of
    `devices.vision.THRESHOLDS`; default blue, white, green, red and yellow, the
    obstacles' colour; without yellow for a world whose obstacles are grey,
    `ALEX_WORLD_OBSTACLES=grey`)."""

    model_config = SettingsConfigDict(env_prefix="ALEX_CAMERA_", extra="ignore")
    width: int = 160
    height: int = 120
    colours: str = ",".join(COLOURS)

    @field_validator("colours")
    @classmethod
    def _known(cls, text: str) -> str:
        names = comma_list(text)
        unknown = [c for c in names if c not in THRESHOLDS]
        if not names or unknown or len(set(names)) != len(names):
            raise ValueError(
                f"colours: distinct names among {', '.join(THRESHOLDS)}, "
                f"comma-separated; got {text!r}"
            )
        return ",".join(names)

    @property
    def colour_names(self) -> tuple[str, ...]:
        return tuple(self.colours.split(","))


def _summary(colours: tuple[str, ...]) -> str:
    return f"rover camera: blob centres of {', '.join(colours)}, or -1 when unseen"


@register
class Camera(Sensor):
    """Per colour, the (x, y) pixel centre of its largest blob, or (-1, -1) when unseen.
    Declared ranges are the frame's size, so learners normalise by the real image."""

    id = "camera"
    source = "camera"
    summary = _summary(COLOURS)

    def __init__(self, settings: CameraSettings | None = None) -> None:
        size = settings or CameraSettings()
        self.colours = size.colour_names
        self.summary = _summary(self.colours)
        self.signals = tuple(
            SignalSpec(name=f"{colour}_{axis}", min=-1.0, max=float(extent), unit="px")
            for colour in self.colours
            for axis, extent in (("x", size.width), ("y", size.height))
        )

    def read(self, raw: tuple[FrameHeader, np.ndarray]) -> dict[str, float]:
        _header, frame = raw
        values = {}
        for colour, (x, y) in detect_colours(frame, colours=self.colours).items():
            values[f"{colour}_x"], values[f"{colour}_y"] = float(x), float(y)
        return values
