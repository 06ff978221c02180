"""Every key a running system listens on, its valid payload, and its listeners' rules.

A `Target` is one key (a put key or a queryable) with a valid `base` payload and, for
each listener that counts rejections (a stats queryable's `rejected`, or the dashboard's),
the rule saying whether that listener must reject a payload: True must, False must not,
None may either (a rule the service adds that the fuzzer cannot foresee). `harden`
rewrites a payload that a learner would take as real input (a sample, a tutor message,
a raw reading of a tick in reach) into one from the future, so that nothing the fuzzer
sends can be learnt: the learners' stores must come out unchanged.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from hypothesis import strategies as st

from benchmarks.fuzz_payloads import mutated, payloads
from schemas.base import MAX_TICK, MessageError, WireModel
from schemas.frames import MAX_FRAME_BYTES, decode_frame, encode_frame
from schemas.keyspace import decode, spec_for
from schemas.world import FUTURE_TICKS

Rule = Callable[[bytes], "int | None"]
"""How many rejections one payload must cost a listener (a bool counts as 0 or 1);
None: it may or may not reject it."""


@dataclass
class Context:
    """What the rules need of the running system, read before the fuzz."""

    prefix: str
    world_tick: int
    ranges: dict[str, tuple[float, float]]  # effector -> its action range
    signals: dict[str, frozenset[str]]  # sensor -> its signal names
    learners: tuple[str, ...]  # the effectors with a learner
    sensors_of_raw: dict[str, tuple[str, ...]]  # raw source -> sensors reading it

    def key(self, pattern: str) -> str:
        return f"{self.prefix}/{pattern}"

    def future(self, tick: int | None) -> bool:
        return tick is not None and tick > self.world_tick + FUTURE_TICKS

    @property
    def far_tick(self) -> int:
        return min(self.world_tick + 1000, MAX_TICK)


@dataclass
class Target:
    key: str  # below the prefix
    kind: str  # "put" or "query"
    strategy: st.SearchStrategy[bytes]
    rules: dict[str, Rule] = field(default_factory=dict)  # listener -> must it reject
    harden: Callable[[bytes], bytes] | None = None
    reply_check: bool = False  # a queryable that ignores its payload: it must still answer


def parsed(ctx: Context, key: str, payload: bytes, model: type[WireModel] | None = None):
    """The payload's model if it decodes on `key`, else None."""
    try:
        return decode(ctx.key(key), payload, ctx.prefix, model=model)
    except MessageError:
        return None


def _schema(ctx: Context, key: str, model: type[WireModel] | None = None) -> Rule:
    return lambda p: parsed(ctx, key, p, model) is None


def _retick(payload: bytes, tick: int) -> bytes:
    body = json.loads(payload)
    body["tick"] = tick
    return json.dumps(body).encode()


def _in_range(ctx: Context, effector: str, value: float | None) -> bool:
    lo, hi = ctx.ranges[effector]
    return value is None or lo <= value <= hi


def signal_target(ctx: Context, device: str) -> Target:
    key = f"signal/{device}"
    names = ctx.signals[device]
    base = {
        "device": device,
        "tick": ctx.world_tick,
        "sim_time": 1.0,
        "seq": 1,
        "values": dict.fromkeys(sorted(names), 0.5),
    }

    def learner_rejects(p: bytes) -> bool:
        sample = parsed(ctx, key, p)
        return sample is None or ctx.future(sample.tick) or not sample.values.keys() <= names

    def harden(p: bytes) -> bytes:
        return p if learner_rejects(p) else _retick(p, ctx.far_tick)

    rules: dict[str, Rule] = {f"alex-{e}": learner_rejects for e in ctx.learners}
    rules["dashboard"] = _schema(ctx, key)
    return Target(
        key, "put", payloads(base, spec_for(ctx.key(key), ctx.prefix).max_bytes), rules, harden
    )


def tutor_target(ctx: Context, effector: str) -> Target:
    key = f"tutor/{effector}"
    base = {"value": 0.0, "tick": ctx.world_tick, "source": "virtual"}

    def learner_rejects(p: bytes) -> bool:
        m = parsed(ctx, key, p)
        return m is None or ctx.future(m.tick) or not _in_range(ctx, effector, m.value)

    def device_rejects(p: bytes) -> bool:
        # the learner is silent (the world is paused): the device takes the tutor's word
        m = parsed(ctx, key, p)
        return m is None or not _in_range(ctx, effector, m.value)

    def world_rejects(p: bytes) -> bool:
        # what the device forwards keeps the message's tick: one from the future is the
        # world's to refuse; a silent tutor (no value) never takes over from the learner,
        # so nothing of it is forwarded
        m = parsed(ctx, key, p)
        return (
            m is not None
            and m.value is not None
            and _in_range(ctx, effector, m.value)
            and ctx.future(m.tick)
        )

    def harden(p: bytes) -> bytes:
        return p if learner_rejects(p) else _retick(p, ctx.far_tick)

    rules: dict[str, Rule] = {
        effector: device_rejects,
        "world": world_rejects,
        "dashboard": _schema(ctx, key),
    }
    if effector in ctx.learners:
        rules[f"alex-{effector}"] = learner_rejects
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(base, limit), rules, harden)


def action_target(ctx: Context, effector: str) -> Target:
    key = f"action/{effector}"
    base = {
        "value": 0.0,
        "origin": "alex",
        "agent_id": 1,
        "utility": 0.5,
        "proposal": 0.0,
        "from_valid": True,
        "tick": ctx.world_tick,
    }

    def device_rejects(p: bytes) -> bool:
        m = parsed(ctx, key, p)
        return m is None or not _in_range(ctx, effector, m.value)

    def world_rejects(p: bytes) -> bool:
        m = parsed(ctx, key, p)
        return m is not None and _in_range(ctx, effector, m.value) and ctx.future(m.tick)

    rules: dict[str, Rule] = {
        effector: device_rejects,
        "world": world_rejects,
        "tutor": _schema(ctx, key),
        "dashboard": _schema(ctx, key),
    }
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(base, limit), rules)


def command_target(ctx: Context, effector: str) -> Target:
    key = f"world/command/{effector}"
    base = {"value": 0.0, "tick": ctx.world_tick, "origin": "alex"}

    def world_rejects(p: bytes) -> bool:
        m = parsed(ctx, key, p)
        return m is None or ctx.future(m.tick)

    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(base, limit), {"world": world_rejects})


def tick_target(ctx: Context) -> Target:
    key = "world/tick"
    base = {"tick": ctx.world_tick, "sim_time": 1.0, "episode": 1, "clock": "lockstep"}
    rules: dict[str, Rule] = {f"alex-{e}": _schema(ctx, key) for e in ctx.learners}
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(base, limit), rules)


def truth_target(ctx: Context, truth: dict) -> Target:
    key = "world/truth"

    def harden(p: bytes) -> bytes:
        # an episode the tutor never has a layout of: it answers no forged truth
        if parsed(ctx, key, p) is None:
            return p
        body = json.loads(p)
        body["episode"] = MAX_TICK
        return json.dumps(body).encode()

    rules = {"tutor": _schema(ctx, key), "dashboard": _schema(ctx, key)}
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(truth, limit), rules, harden)


def layout_target(ctx: Context, layout: dict) -> Target:
    key = "world/layout"

    def tutor_rejects(p: bytes) -> bool | None:
        # a layout the schema takes may still be one its planner cannot use (counted)
        return True if parsed(ctx, key, p) is None else None

    def harden(p: bytes) -> bytes:
        if parsed(ctx, key, p) is None:
            return p
        body = json.loads(p)
        body["episode"] = MAX_TICK - 1  # no truth of it will come
        return json.dumps(body).encode()

    rules = {"tutor": tutor_rejects, "dashboard": _schema(ctx, key)}
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(layout, limit), rules, harden)


def rover_target(ctx: Context) -> Target:
    key = "world/raw/rover"
    base = {
        "tick": ctx.world_tick,
        "sim_time": 1.0,
        "distance": 1.0,
        "wheel_left": 0.0,
        "wheel_right": 0.0,
    }
    readers = ctx.sensors_of_raw.get("rover", ())

    def learner_rejects(p: bytes) -> bool:
        # each sensor turns a good reading into a sample of its tick, from the future
        return parsed(ctx, key, p) is not None

    def harden(p: bytes) -> bytes:
        return p if parsed(ctx, key, p) is None else _retick(p, ctx.far_tick)

    rules: dict[str, Rule] = {d: _schema(ctx, key) for d in readers}
    for e in ctx.learners:
        rules[f"alex-{e}"] = lambda p: len(readers) * learner_rejects(p)
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    return Target(key, "put", payloads(base, limit), rules, harden)


def _frame(header: dict, pixels: bytes) -> bytes:
    head = json.dumps(header).encode()
    return struct.pack(">I", len(head)) + head + pixels


def frame_strategy(header: dict) -> st.SearchStrategy[bytes]:
    """Bad camera frames: random bytes, a wrong length prefix, a bad header (the JSON
    mutations), too few or too many pixels, and a frame over the size limit."""
    size = header["height"] * header["width"] * header["channels"]
    pixels = bytes(size)
    good = _frame(header, pixels)
    return st.one_of(
        st.binary(max_size=256),
        st.integers(min_value=0, max_value=len(good) - 1).map(lambda n: good[:n]),
        st.integers(min_value=0, max_value=2**32 - 1).map(
            lambda n: struct.pack(">I", n) + good[4:]
        ),
        mutated(header).map(lambda head: struct.pack(">I", len(head)) + head + pixels),
        st.integers(min_value=-size, max_value=size)
        .filter(bool)
        .map(lambda d: _frame(header, bytes(max(size + d, 0)))),
        st.just(_frame(header, bytes(MAX_FRAME_BYTES))),
    )


def camera_target(ctx: Context) -> Target:
    header = {"tick": ctx.world_tick, "sim_time": 1.0, "height": 8, "width": 8, "channels": 3}

    def bad(p: bytes) -> bool:
        try:
            decode_frame(p)
        except MessageError:
            return True
        return False

    def harden(p: bytes) -> bytes:
        if bad(p):
            return p
        head, pixels = decode_frame(p)
        return encode_frame(head.model_copy(update={"tick": ctx.far_tick}), pixels)

    rules: dict[str, Rule] = {"camera": bad, "dashboard": bad}
    if "camera" in ctx.signals:
        for e in ctx.learners:
            rules[f"alex-{e}"] = lambda p: not bad(p)  # its sample is from the future
    return Target("world/raw/camera", "put", frame_strategy(header), rules, harden)


def control_target(ctx: Context) -> Target:
    from schemas.world import WorldControl

    key = "world/control"

    def harden(p: bytes) -> bytes:
        # a valid request is carried out: a reset or resume would start the world
        return p if parsed(ctx, key, p, WorldControl) is None else b'{"command": "status"}'

    rule = lambda p: parsed(ctx, key, p or b"", WorldControl) is None  # noqa: E731
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    strategy = payloads({"command": "status", "seed": 1, "max_ticks": 10}, limit)
    return Target(key, "query", strategy, {"world": rule}, harden)


def tutor_control_target(ctx: Context) -> Target:
    from schemas.run import TutorControl

    key = "run/tutor"
    rule = lambda p: parsed(ctx, key, p or b"{}", TutorControl) is None  # noqa: E731
    limit = spec_for(ctx.key(key), ctx.prefix).max_bytes
    strategy = payloads({"mode": "silent", "takeover_after": 5, "takeover_ticks": 20}, limit)
    return Target(key, "query", strategy, {"tutor": rule})


def passive_query_target(ctx: Context, key: str) -> Target:
    """A queryable that ignores its payload: it must answer every query all the same."""
    return Target(key, "query", payloads({"a": 1}, 4096), {}, reply_check=True)


def finite_everywhere(value) -> bool:
    """Whether every number in a JSON-like value is finite."""
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(finite_everywhere(v) for v in value.values())
    if isinstance(value, list | tuple):
        return all(finite_everywhere(v) for v in value)
    return True
