"""Inspection replies of an ALEX instance (`alex/learner/<effector>/...`)."""

from __future__ import annotations

from pydantic import Field

from alex_agent.models import Ambiguities, Snapshot
from schemas.base import Finite, Identifier, Tick, WireModel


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
