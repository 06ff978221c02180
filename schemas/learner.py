"""Inspection replies of an ALEX instance (`alex/learner/<effector>/...`), and the wire form
of the learner's inspection views (``alex_agent.views``: the same names and fields, here with
their value constraints; the learner service converts one into the other)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from schemas.base import Finite, Identifier, Tick, WireModel


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Bound(_Frozen):
    """One signal's interval on one agent: values and AVT steps; None = unbounded."""

    lo: float | None
    hi: float | None
    step_lo: float | None = None
    step_hi: float | None = None


class AgentView(_Frozen):
    """One context agent. ``bounds`` has every known signal (unbounded ones as nulls)."""

    id: int = Field(ge=0)
    action: float
    utility: float = Field(ge=0.0, le=1.0)
    times_valid: int = Field(ge=0)
    times_right: int = Field(ge=0)
    times_wrong: int = Field(ge=0)
    bounds: dict[str, Bound]


class SignalView(_Frozen):
    """A known signal: declared range (metadata), observed-and-declared extent, span."""

    id: str
    declared_min: float | None
    declared_max: float | None
    min: float | None
    max: float | None
    span: float = Field(gt=0.0)


class Stats(_Frozen):
    """Counters since the learner was born (they survive save/load and the store)."""

    ticks: int = Field(ge=0)
    demonstrations: int = Field(ge=0)
    agreements: int = Field(ge=0, description="demonstrations whose proposal equalled T")
    agents_created: int = Field(ge=0)
    agents_destroyed: int = Field(ge=0)
    n_agents: int = Field(ge=0)
    n_signals: int = Field(ge=0)
    agreement_rate: float | None = Field(description="agreements / demonstrations")
    agents_per_demonstration: float | None


class Snapshot(_Frozen):
    """Everything a designer needs to see the learnt agents (the paper's figures 5 and 8)."""

    action_range: tuple[float, float]
    action_tolerance: float
    signals: list[SignalView]
    agents: list[AgentView]
    stats: Stats


class Overlap(_Frozen):
    """Two agents of different actions whose valid boxes intersect on every signal both
    bound; ``box`` is the intersection on the signals at least one of them bounds."""

    agent_a: int
    agent_b: int
    action_a: float
    action_b: float
    box: dict[str, Bound]
    demonstrations_inside: int = Field(ge=0)


class Ambiguities(_Frozen):
    """Overlapping agents (most populated first, at most ``max_pairs``) and the
    inconsistent-demonstration rate over the demonstration window."""

    overlaps: list[Overlap]
    n_overlaps: int = Field(ge=0, description="all overlapping pairs, listed or not")
    inconsistent_rate: float = Field(ge=0.0, le=1.0)
    window: int = Field(ge=0, description="demonstrations the rate was measured on")
    radius: float


class LearnerStats(WireModel):
    """`alex/learner/<effector>/stats`: counters of one learner service."""

    schema_name = "alex.learner_stats"
    effector: Identifier
    ticks: Tick
    demonstrations: Tick
    agreements: Tick
    agents: Tick
    created: Tick
    destroyed: Tick
    rejected: Tick
    signals: tuple[str, ...] = ()
    # lock-step ticks acted on at a deadline: with a sensor's sample missing, or with
    # the present tutor's message missing (that tick was autonomous, not a demonstration)
    late_signal_ticks: Tick = 0
    late_tutor_ticks: Tick = 0
    # bus callbacks that raised (a bug: caught, counted, logged, the service goes on)
    callback_errors: Tick = 0
    # real time: how often a live sensor fell silent for longer than `silent_s` (its
    # values are then left out, as a departed sensor's are), and the ones silent now
    silences: Tick = 0
    silent: tuple[str, ...] = ()


class RelevanceReply(WireModel):
    """`alex/learner/<effector>/relevance`: how much each signal discriminates, 0..1."""

    schema_name = "alex.relevance"
    effector: Identifier
    scores: dict[str, Finite] = Field(default_factory=dict)


class ContextsReply(WireModel):
    """`alex/learner/<effector>/contexts`: every context agent (the learner's snapshot)."""

    schema_name = "alex.contexts"
    effector: Identifier
    snapshot: Snapshot


class AmbiguitiesReply(WireModel):
    """`alex/learner/<effector>/ambiguities`: overlaps and the inconsistent-demo rate."""

    schema_name = "alex.ambiguities"
    effector: Identifier
    ambiguities: Ambiguities
