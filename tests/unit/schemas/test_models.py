"""Wire models: round trips, and every kind of bad input rejected with MessageError."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas import MessageError, decode, encode
from schemas.actions import Action, TutorAction
from schemas.devices import DeviceDescription, SignalSpec
from schemas.frames import FrameHeader, decode_frame, encode_frame
from schemas.keyspace import MAX_MESSAGE_BYTES
from schemas.signals import MAX_SIGNALS, DeviceSample
from schemas.world import PhysicsCommand, RoverReadings, WorldControl, WorldTruth

SIGNAL_KEY = "alex/signal/distance"

EXAMPLES = [
    (
        "alex/signal/distance",
        DeviceSample(device="distance", tick=3, sim_time=0.15, seq=3, values={"range": 0.8}),
    ),
    (
        "alex/signal/camera",
        DeviceSample(
            device="camera", tick=3, sim_time=0.15, seq=3, values={"white_x": 80.0, "white_y": -1.0}
        ),
    ),
    ("alex/signal/camera", DeviceSample(device="camera", tick=4, sim_time=0.2, seq=4, values={})),
    ("alex/tutor/left-wheel", TutorAction(value=50.0, tick=3)),
    ("alex/tutor/left-wheel", TutorAction(value=None, tick=4)),
    (
        "alex/action/left-wheel",
        Action(value=-50.0, origin="alex", agent_id=7, utility=0.9, proposal=-50.0, tick=3),
    ),
    (
        "alex/world/raw/rover",
        RoverReadings(tick=1, sim_time=0.05, distance=2.0, wheel_left=0.0, wheel_right=-3.5),
    ),
    ("alex/world/command/door", PhysicsCommand(value=1.0, tick=9, origin="tutor")),
    (
        "alex/world/truth",
        WorldTruth(
            tick=1,
            sim_time=0.05,
            episode=0,
            seed=4,
            x=0.1,
            y=0.2,
            yaw=0.0,
            door_opening=0.0,
            area="A",
            collisions=0,
            in_collision=False,
            complete=False,
            door_motor=False,
        ),
    ),
]


@pytest.mark.parametrize(("key", "message"), EXAMPLES, ids=lambda x: getattr(x, "schema_name", x))
def test_round_trip(key, message):
    assert decode(key, encode(message)) == message


def test_device_description_round_trip_and_rules():
    sensor = DeviceDescription(
        id="camera", kind="sensor", signals=(SignalSpec(name="white_x", min=-1, max=160.0),)
    )
    assert decode("alex/device/camera/describe", encode(sensor)) == sensor
    with pytest.raises(ValueError, match="declares no signal"):
        DeviceDescription(id="camera", kind="sensor")
    with pytest.raises(ValueError, match="safe default"):
        DeviceDescription(id="door", kind="effector", action_min=0, action_max=1, safe_default=2)
    with pytest.raises(ValueError, match="below max"):
        SignalSpec(name="x", min=1.0, max=1.0)


def _sample(**override) -> bytes:
    """A distance sample; `value` is its one signal's (`range`) value."""
    value = override.pop("value", 1.0)
    body = {"device": "distance", "tick": 1, "sim_time": 0.0, "seq": 0, **override}
    body.setdefault("values", {"range": value})
    return json.dumps(body, allow_nan=True).encode()


@given(st.sampled_from([math.nan, math.inf, -math.inf]), st.sampled_from(["value", "sim_time"]))
@settings(max_examples=20, deadline=None)
def test_non_finite_rejected(bad, field):
    with pytest.raises(MessageError, match="finite"):
        decode(SIGNAL_KEY, _sample(**{field: bad}))


@given(
    st.one_of(
        st.text(max_size=8),
        st.booleans(),
        st.lists(st.integers(), max_size=2),
        st.none(),
        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    )
)
@settings(max_examples=60, deadline=None)
def test_wrong_type_rejected(bad):
    with pytest.raises(MessageError):
        decode(SIGNAL_KEY, _sample(value=bad))


@given(
    st.text(min_size=1, max_size=12).filter(
        lambda s: s not in {"device", "tick", "sim_time", "seq", "values"}
    )
)
@settings(max_examples=40, deadline=None)
def test_unknown_field_rejected(name):
    with pytest.raises(MessageError):
        decode(SIGNAL_KEY, _sample(**{name: 1}))


@given(st.binary(max_size=64))
@settings(max_examples=80, deadline=None)
def test_garbage_rejected(blob):
    with pytest.raises(MessageError):
        decode(SIGNAL_KEY, blob)


def test_negative_tick_and_missing_field_rejected():
    with pytest.raises(MessageError, match="tick"):
        decode(SIGNAL_KEY, _sample(tick=-1))
    with pytest.raises(MessageError, match="seq"):
        decode(SIGNAL_KEY, b'{"device": "distance", "tick": 1, "sim_time": 0.0, "values": {}}')


def test_device_sample_on_another_devices_key_rejected():
    with pytest.raises(MessageError, match="not the key's 'distance'"):
        decode(SIGNAL_KEY, _sample(device="camera"))
    assert decode("alex/signal/camera", _sample(device="camera", values={})).device == "camera"


@pytest.mark.parametrize("name", ["Range", "a/b", "", "1x", "x" * 64, "r ange"])
def test_device_sample_bad_signal_name_rejected(name):
    with pytest.raises(MessageError, match="values"):
        decode(SIGNAL_KEY, _sample(values={name: 1.0}))


def test_device_sample_values_bounded():
    with pytest.raises(MessageError, match="values"):
        decode(SIGNAL_KEY, _sample(value=1e300))
    with pytest.raises(MessageError, match="values"):
        decode(SIGNAL_KEY, _sample(values={"range": "1.0"}))  # strict: no strings
    many = {f"s{i}": 0.0 for i in range(MAX_SIGNALS + 1)}
    with pytest.raises(MessageError, match="values"):
        decode(SIGNAL_KEY, _sample(values=many))


def test_device_sample_signal_ids():
    sample = DeviceSample(device="camera", tick=1, sim_time=0.0, seq=1, values={"white_x": 3.0})
    assert sample.signal_ids() == {"camera/white_x": 3.0}


def test_oversize_rejected_before_parsing():
    payload = _sample()[:-1] + b"," + b" " * MAX_MESSAGE_BYTES + b"}"
    with pytest.raises(MessageError, match="exceed"):
        decode(SIGNAL_KEY, payload)


def test_out_of_bounds_rejected():
    with pytest.raises(MessageError, match="distance"):
        decode(
            "alex/world/raw/rover",
            b'{"tick":1,"sim_time":0,"distance":3.0,"wheel_left":0,"wheel_right":0}',
        )
    with pytest.raises(MessageError, match="utility"):
        decode("alex/action/door", b'{"value":1,"origin":"alex","utility":1.5}')
    with pytest.raises(MessageError, match="origin"):
        decode("alex/action/door", b'{"value":1,"origin":"someone"}')


def test_query_model_and_unknown_key():
    control = WorldControl(command="reset", seed=3)
    assert decode("alex/world/control", encode(control), model=WorldControl) == control
    with pytest.raises(MessageError, match="no message"):
        decode("alex/nowhere/at/all", b"{}")
    with pytest.raises(MessageError, match="raw bytes"):
        decode("alex/world/raw/camera", b"{}")


def test_frame_round_trip_and_rejections():
    pixels = np.arange(6 * 4 * 3, dtype=np.uint8).reshape(6, 4, 3)
    header = FrameHeader(tick=2, sim_time=0.1, height=6, width=4, channels=3)
    got_header, got_pixels = decode_frame(encode_frame(header, pixels))
    assert got_header == header and np.array_equal(got_pixels, pixels)
    blob = encode_frame(header, pixels)
    for broken in (blob[:-1], blob[:3], b"\x00\x00\x10\x00{}", blob[:4] + b"x" * 40):
        with pytest.raises(MessageError):
            decode_frame(broken)
    with pytest.raises(MessageError):
        encode_frame(header, pixels.astype(np.float32))


def test_ticks_are_bounded_below_2_to_the_53():
    ok = b'{"value": 1.0, "tick": 9007199254740991}'  # 2^53 - 1: an exact JSON number
    assert decode("alex/world/command/left-wheel", ok).tick == 2**53 - 1
    with pytest.raises(MessageError, match="tick"):
        decode("alex/world/command/left-wheel", b'{"value": 1.0, "tick": 9007199254740992}')


@pytest.mark.parametrize("seed", [-1, 2**31])
def test_reset_seeds_are_bounded(seed):
    with pytest.raises(MessageError, match="seed"):
        decode(
            "alex/world/control",
            json.dumps({"command": "reset", "seed": seed}).encode(),
            model=WorldControl,
        )


@pytest.mark.parametrize(
    ("key", "payload"),
    [
        ("alex/tutor/left-wheel", b'{"value": 1e308, "tick": 1}'),
        ("alex/tutor/left-wheel", b'{"value": -1000001.0, "tick": 1}'),
        ("alex/action/left-wheel", b'{"value": -1e308, "origin": "alex"}'),
        ("alex/action/left-wheel", b'{"value": 1.0, "origin": "alex", "proposal": 1e7}'),
        ("alex/world/command/left-wheel", b'{"value": 1e308}'),
    ],
)
def test_action_values_are_bounded(key, payload):
    with pytest.raises(MessageError, match="value|proposal"):
        decode(key, payload)
    assert decode(
        key, payload.replace(b"1e308", b"1e6").replace(b"1000001.0", b"1e6").replace(b"1e7", b"1e6")
    )
