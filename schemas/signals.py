"""One sample of one signal, as sensors publish it."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Finite, Tick, WireModel

MAX_SIGNAL = 1e9  # a physical reading beyond this is a bug or an attack: rejected


class SignalSample(WireModel):
    """`alex/signal/<device>/<name>`: a finite value at a world tick."""

    schema_name = "alex.signal"
    value: Finite = Field(ge=-MAX_SIGNAL, le=MAX_SIGNAL)
    tick: Tick
    sim_time: Finite
    seq: Tick
