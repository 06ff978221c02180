"""The base of every message on the bus: frozen, strict, finite, versioned.

Every payload is the JSON of one `WireModel`. Floats must be finite (NaN and inf are
rejected), unknown fields are rejected, types are strict (no "1.5" -> 1.5), and a
payload above its key's size limit is rejected before it is parsed. All of these
raise one error type, `MessageError`, so a service has exactly one thing to catch,
count and log.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

from pydantic import BaseModel, ConfigDict, Field

SCHEMA_VERSION = 1
"""Bumped on any incompatible change of a model; carried in the encoding's schema."""

Finite = Annotated[float, Field(allow_inf_nan=False)]
MAX_TICK = 2**53 - 1
"""The largest tick (and counter): the largest integer a JSON number (a double) holds
exactly. A tick that is merely in range can still be from the future: the world and
the learners hold ticks to the world's clock (`schemas.world.FUTURE_TICKS`)."""
Tick = Annotated[int, Field(ge=0, le=MAX_TICK)]
MAX_ACTION = 1e6
"""An action or command value beyond +/-1e6 is a bug or an attack: no effector's range
comes near it. Each effector's own range is stricter, held by the learner (a tutor's
value) and the device runtime (a command) against its description."""
ActionValue = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_ACTION, le=MAX_ACTION)]
MAX_SEED = 2**31 - 1
"""Seeds feed numpy's and Python's generators: a whole number from 0 to 2^31 - 1, as
`alex_platform/arguments.py` takes them on the command line."""
Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]
Identifier = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_-]{0,62}$")]
"""Device, effector and signal names: lower case, digits, '-' and '_', no '/'."""


class MessageError(ValueError):
    """A payload that is not a valid message for its key (malformed, out of bounds,
    non-finite, unknown field, wrong type, wrong schema or too large)."""


class WireModel(BaseModel):
    """A message on the bus. Subclasses set `schema_name`, used in the encoding."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)
    schema_name: ClassVar[str] = "alex.message"

    @classmethod
    def encoding_schema(cls) -> str:
        return f"{cls.schema_name}/{SCHEMA_VERSION}"
