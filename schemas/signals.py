"""One sample of one sensor device: all its signals of one tick, in one message."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from schemas.base import Finite, Identifier, Tick, WireModel

MAX_SIGNAL = 1e9  # a physical reading beyond this is a bug or an attack: rejected
MAX_SIGNALS = 256  # signals in one device sample

SignalValue = Annotated[Finite, Field(ge=-MAX_SIGNAL, le=MAX_SIGNAL)]


class DeviceSample(WireModel):
    """`alex/signal/<device>`: every signal a sensor read at a world tick, by name.

    `device` must be the key's `<device>` (`schemas/keyspace.py` checks it), and a
    consumer holds `values`' names to the device's description: a name it does not
    declare rejects the whole sample. A declared signal may be missing (the sensor had
    no valid reading of it this tick): it is absent for that tick."""

    schema_name = "alex.device_sample"
    device: Identifier
    tick: Tick
    sim_time: Finite
    seq: Tick
    values: dict[Identifier, SignalValue] = Field(
        max_length=MAX_SIGNALS, json_schema_extra={"additionalProperties": False}
    )

    def signal_ids(self) -> dict[str, float]:
        """The values by signal id, `<device>/<name>`, as the learners see them."""
        return {f"{self.device}/{name}": value for name, value in self.values.items()}
