"""The learner's inspection views as frozen dataclasses (JSON-safe with
``dataclasses.asdict``: finite floats only, ``None`` where a bound is unbounded).

The wire models of the same names and fields, with their value constraints, are in
``schemas/learner.py``; the learner service converts one to the other.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Bound:
    """One signal's interval on one agent: values and AVT steps; None = unbounded."""

    lo: float | None
    hi: float | None
    step_lo: float | None = None
    step_hi: float | None = None


@dataclass(frozen=True, slots=True)
class AgentView:
    """One context agent. ``bounds`` has every known signal (unbounded ones as nulls)."""

    id: int
    action: float
    utility: float
    times_valid: int
    times_right: int
    times_wrong: int
    bounds: dict[str, Bound]


@dataclass(frozen=True, slots=True)
class SignalView:
    """A known signal: declared range (metadata), observed-and-declared extent, span."""

    id: str
    declared_min: float | None
    declared_max: float | None
    min: float | None
    max: float | None
    span: float


@dataclass(frozen=True, slots=True)
class Stats:
    """Counters since the learner was born (they survive save/load and the store).
    ``agreements``: demonstrations whose proposal equalled T; ``agreement_rate``:
    agreements / demonstrations (None before the first)."""

    ticks: int
    demonstrations: int
    agreements: int
    agents_created: int
    agents_destroyed: int
    n_agents: int
    n_signals: int
    agreement_rate: float | None
    agents_per_demonstration: float | None


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Everything a designer needs to see the learnt agents (the paper's figures 5 and 8)."""

    action_range: tuple[float, float]
    action_tolerance: float
    signals: list[SignalView]
    agents: list[AgentView]
    stats: Stats


@dataclass(frozen=True, slots=True)
class Overlap:
    """Two agents of different actions whose valid boxes intersect on every signal both
    bound; ``box`` is the intersection on the signals at least one of them bounds."""

    agent_a: int
    agent_b: int
    action_a: float
    action_b: float
    box: dict[str, Bound]
    demonstrations_inside: int


@dataclass(frozen=True, slots=True)
class Ambiguities:
    """Overlapping agents (most populated first, at most ``max_pairs``) and the
    inconsistent-demonstration rate over the demonstration window. ``n_overlaps``: all
    overlapping pairs, listed or not; ``window``: demonstrations the rate was measured on."""

    overlaps: list[Overlap]
    n_overlaps: int
    inconsistent_rate: float
    window: int
    radius: float
