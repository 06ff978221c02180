"""Bounds beyond the types: values a model takes as finite that would still harm a
service that uses them."""

from __future__ import annotations

import json

import pytest

from schemas.base import MessageError
from schemas.keyspace import decode

LAYOUT = {
    "seed": 3,
    "episode": 0,
    "x_min": 0.0,
    "x_max": 6.0,
    "y_min": 0.0,
    "y_max": 4.0,
    "wall_x": 4.0,
    "door_y": 2.0,
    "door_width": 0.6,
    "obstacles": [{"x": 1.0, "y": 1.0, "half_x": 0.2, "half_y": 0.2}],
    "start": {"x": 0.5, "y": 0.5, "yaw": 0.0},
    "goal_x": 5.0,
    "goal_y": 2.0,
}


def test_a_layout_of_unbounded_size_is_refused():
    """The tutor builds its planning grid over a layout's bounds: one forged with bounds
    of 1e300 m (finite, so the schema took it) made it allocate without end."""
    assert decode("alex/world/layout", json.dumps(LAYOUT).encode()).seed == 3
    for field, value in (("x_max", 1e300), ("y_min", -21.0), ("door_width", 0.0)):
        with pytest.raises(MessageError):
            decode("alex/world/layout", json.dumps({**LAYOUT, field: value}).encode())
    with pytest.raises(MessageError, match="x_min < x_max"):
        decode("alex/world/layout", json.dumps({**LAYOUT, "x_min": 5.0, "x_max": 1.0}).encode())
    many = [LAYOUT["obstacles"][0]] * 65
    with pytest.raises(MessageError):
        decode("alex/world/layout", json.dumps({**LAYOUT, "obstacles": many}).encode())
