"""Inspection replies of an ALEX instance (`alex/learner/<effector>/...`)."""

from __future__ import annotations

from pydantic import Field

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


class RelevanceReply(WireModel):
    """`alex/learner/<effector>/relevance`: how much each signal discriminates, 0..1."""

    schema_name = "alex.relevance"
    effector: Identifier
    scores: dict[str, Finite] = Field(default_factory=dict)
