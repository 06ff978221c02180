"""The key space: every key expression paired with its message model, in one table.

Keys are written with `{placeholders}` below a configurable prefix (default `alex`).
`encode` and `decode` go through this table, so a payload is always checked against
the model of the key it travels on.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

from pydantic import ValidationError

from schemas.actions import Action, TutorAction
from schemas.base import MessageError, WireModel
from schemas.devices import DeviceDescription, DeviceStats
from schemas.learner import AmbiguitiesReply, ContextsReply, LearnerStats, RelevanceReply
from schemas.run import DashboardStats, TutorControl, TutorStats, TutorStatus
from schemas.signals import DeviceSample
from schemas.world import (
    PhysicsCommand,
    RoverReadings,
    WorldControl,
    WorldLayout,
    WorldStats,
    WorldStatus,
    WorldTick,
    WorldTruth,
)

DEFAULT_PREFIX = "alex"
MAX_MESSAGE_BYTES = 64 * 1024
MAX_REPLY_BYTES = 16 * 1024 * 1024

Use = Literal["put", "liveliness", "queryable"]


@dataclass(frozen=True)
class KeySpec:
    """One row: the pattern (below the prefix), its model (None: raw bytes), its use."""

    pattern: str
    model: type[WireModel] | None
    use: Use
    writer: str
    summary: str
    max_bytes: int = MAX_MESSAGE_BYTES
    query_model: type[WireModel] | None = None
    key_fields: tuple[str, ...] = ()
    """Placeholders of the key that the payload repeats in a field of the same name:
    `decode` rejects a payload whose field names another key's part (a device
    publishing on another device's key, or a sample copied to the wrong key)."""


KEYSPACE: tuple[KeySpec, ...] = (
    KeySpec("device/{device}", None, "liveliness", "each device", "the device is alive"),
    KeySpec(
        "device/{device}/describe",
        DeviceDescription,
        "queryable",
        "each device",
        "kind, signals with ranges, action range",
    ),
    KeySpec(
        "device/{device}/stats",
        DeviceStats,
        "queryable",
        "each device",
        "received, rejected, published and applied counters",
    ),
    KeySpec(
        "signal/{device}",
        DeviceSample,
        "put",
        "sensor devices",
        "one tick of one sensor: device, tick, sim time, seq, values by signal name",
        key_fields=("device",),
    ),
    KeySpec("tutor/{effector}", TutorAction, "put", "tutor", "the demonstrated action"),
    KeySpec("tutor/{effector}", None, "liveliness", "tutor", "a tutor is present"),
    KeySpec(
        "action/{effector}",
        Action,
        "put",
        "ALEX instance",
        "the action to apply, with origin, agent id, utility",
    ),
    KeySpec(
        "learner/{effector}",
        None,
        "liveliness",
        "ALEX instance",
        "an ALEX instance is attached to the effector",
    ),
    KeySpec(
        "learner/{effector}/stats",
        LearnerStats,
        "queryable",
        "ALEX instance",
        "ticks, demonstrations, agreements, agents created and destroyed",
    ),
    KeySpec(
        "learner/{effector}/relevance",
        RelevanceReply,
        "queryable",
        "ALEX instance",
        "relevance of every signal",
        MAX_REPLY_BYTES,
    ),
    KeySpec(
        "learner/{effector}/contexts",
        ContextsReply,
        "queryable",
        "ALEX instance",
        "every context agent: action, utility, bounds, AVT steps",
        MAX_REPLY_BYTES,
    ),
    KeySpec(
        "learner/{effector}/ambiguities",
        AmbiguitiesReply,
        "queryable",
        "ALEX instance",
        "overlapping agents and the inconsistent-demonstration rate",
        MAX_REPLY_BYTES,
    ),
    KeySpec("world/tick", WorldTick, "put", "world", "the world stepped to a tick"),
    KeySpec("world/raw/rover", RoverReadings, "put", "world", "raw rover readings"),
    KeySpec(
        "world/raw/camera",
        None,
        "put",
        "world",
        "camera frame: length-prefixed JSON header + uint8 pixels",
        4 * 1024 * 1024,
    ),
    KeySpec(
        "world/command/{effector}",
        PhysicsCommand,
        "put",
        "effector devices",
        "a clamped physics command",
    ),
    KeySpec("world/truth", WorldTruth, "put", "world", "ground truth, tutor/eval only"),
    KeySpec("world/layout", WorldLayout, "put", "world", "the arena of the episode"),
    KeySpec("world/layout", WorldLayout, "queryable", "world", "the arena of the episode"),
    KeySpec(
        "service/{service}",
        None,
        "liveliness",
        "router, world, tutor, dashboard",
        "a service is alive",
    ),
    KeySpec(
        "run/tutor",
        TutorStatus,
        "queryable",
        "tutor",
        "switch the virtual tutor's mode: demonstrate, silent, corrective",
        query_model=TutorControl,
    ),
    KeySpec(
        "run/tutor/status",
        TutorStatus,
        "put",
        "tutor",
        "what the tutor did this tick: phase, finished, demonstrating",
    ),
    KeySpec(
        "run/tutor/stats",
        TutorStats,
        "queryable",
        "tutor",
        "rejected payloads and requests, stale learner actions seen",
    ),
    KeySpec(
        "run/dashboard/stats",
        DashboardStats,
        "queryable",
        "dashboard",
        "rejected payloads, learner replies and HTTP requests, layout queries",
    ),
    KeySpec(
        "world/stats",
        WorldStats,
        "queryable",
        "world",
        "rejected payloads, requests and commands (malformed, out of bounds, future)",
    ),
    KeySpec(
        "world/control",
        WorldStatus,
        "queryable",
        "world",
        "reset to a seed, pause, resume, status",
        query_model=WorldControl,
    ),
)


def key(pattern: str, prefix: str = DEFAULT_PREFIX, **parts: str) -> str:
    """Build a concrete key: `key("signal/{device}", device="distance")`."""
    try:
        return f"{prefix}/{pattern.format(**parts)}"
    except KeyError as err:
        raise MessageError(f"key {pattern!r} needs part {err}") from err


@lru_cache(maxsize=64)
def _matchers(prefix: str) -> tuple[tuple[re.Pattern[str], KeySpec], ...]:
    out = []
    for spec in KEYSPACE:
        if spec.model is None and spec.use != "put":
            continue
        body = re.sub(
            r"\{([a-z_]+)\}",
            r"(?P<\1>[^/]+)",
            re.escape(spec.pattern).replace(r"\{", "{").replace(r"\}", "}"),
        )
        out.append((re.compile(f"^{re.escape(prefix)}/{body}$"), spec))
    return tuple(out)


@lru_cache(maxsize=1024)  # a live system uses a few dozen keys; each message asks again
def _match(key_expr: str, prefix: str) -> tuple[KeySpec, tuple[tuple[str, str], ...]]:
    for regex, spec in _matchers(prefix):
        found = regex.match(key_expr)
        if found:
            return spec, tuple(found.groupdict().items())
    raise MessageError(f"no message is defined for key {key_expr!r}")


def spec_for(key_expr: str, prefix: str = DEFAULT_PREFIX) -> KeySpec:
    """The table row whose model governs payloads on this concrete key."""
    return _match(key_expr, prefix)[0]


def encode(message: WireModel) -> bytes:
    """The JSON bytes of a message (its schema and version go in the encoding)."""
    return message.model_dump_json().encode()


def decode(
    key_expr: str,
    payload: bytes,
    prefix: str = DEFAULT_PREFIX,
    model: type[WireModel] | None = None,
) -> WireModel:
    """Check and parse a payload against the model of its key (or `model` if given,
    e.g. the query model of a queryable). Raises `MessageError` on anything wrong."""
    spec, parts = _match(key_expr, prefix)
    model = model or spec.model
    if model is None:
        raise MessageError(f"key {key_expr!r} carries raw bytes, not JSON")
    if len(payload) > spec.max_bytes:
        raise MessageError(f"{len(payload)} bytes on {key_expr!r} exceed {spec.max_bytes}")
    try:
        message = model.model_validate_json(payload)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(p) for p in first.get("loc", ())) or "payload"
        raise MessageError(f"{model.__name__} on {key_expr!r}: {where}: {first['msg']}") from err
    for name, part in parts:
        if name in spec.key_fields and getattr(message, name) != part:
            raise MessageError(
                f"{model.__name__} on {key_expr!r}: {name} {getattr(message, name)!r} "
                f"is not the key's {part!r}"
            )
    return message


def all_models() -> dict[str, type[WireModel]]:
    """Every model on the wire, by schema name (for JSON Schema export)."""
    models: dict[str, type[WireModel]] = {}
    for spec in KEYSPACE:
        for m in (spec.model, spec.query_model):
            if m is not None:
                models[m.schema_name] = m
    from schemas.frames import FrameHeader

    models[FrameHeader.schema_name] = FrameHeader
    return dict(sorted(models.items()))
