"""Camera frames travel as raw bytes: a 4-byte length, a JSON header, then the pixels.

The header is a `FrameHeader`; the pixel block must be exactly height*width*channels
bytes of uint8, row-major. JSON for pixels would be 20x larger and slower to parse.
"""

from __future__ import annotations

import struct

import numpy as np
from pydantic import Field, ValidationError

from schemas.base import Finite, MessageError, Tick, WireModel

MAX_FRAME_BYTES = 4 * 1024 * 1024


class FrameHeader(WireModel):
    schema_name = "alex.frame"
    tick: Tick
    sim_time: Finite
    height: int = Field(ge=1, le=2048)
    width: int = Field(ge=1, le=2048)
    channels: int = Field(ge=1, le=4)


def encode_frame(header: FrameHeader, pixels: np.ndarray) -> bytes:
    expected = (header.height, header.width, header.channels)
    if pixels.dtype != np.uint8 or pixels.shape != expected:
        raise MessageError(f"frame must be uint8 {expected}, got {pixels.dtype} {pixels.shape}")
    head = header.model_dump_json().encode()
    return struct.pack(">I", len(head)) + head + np.ascontiguousarray(pixels).tobytes()


def decode_frame(payload: bytes) -> tuple[FrameHeader, np.ndarray]:
    if len(payload) > MAX_FRAME_BYTES:
        raise MessageError(f"frame of {len(payload)} bytes exceeds {MAX_FRAME_BYTES}")
    if len(payload) < 4:
        raise MessageError("frame too short for its header length")
    (n,) = struct.unpack(">I", payload[:4])
    if n > len(payload) - 4:
        raise MessageError("frame header length exceeds the payload")
    try:
        header = FrameHeader.model_validate_json(payload[4 : 4 + n])
    except ValidationError as err:
        raise MessageError(f"bad frame header: {err.errors()[0]['msg']}") from err
    pixels = payload[4 + n :]
    size = header.height * header.width * header.channels
    if len(pixels) != size:
        raise MessageError(f"frame has {len(pixels)} pixel bytes, header says {size}")
    array = np.frombuffer(pixels, dtype=np.uint8).reshape(header.height, header.width, -1)
    return header, array
