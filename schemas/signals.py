"""One sample of one signal, as sensors publish it."""

from __future__ import annotations

from schemas.base import Finite, Tick, WireModel


class SignalSample(WireModel):
    """`alex/signal/<device>/<name>`: a finite value at a world tick."""

    schema_name = "alex.signal"
    value: Finite
    tick: Tick
    sim_time: Finite
    seq: Tick
